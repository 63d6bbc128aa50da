//! Quintic B-spline (M6) kernel.

use sph_core::{Kernel, MethodSpec, Registered};

/// Quintic B-spline kernel (M6), Morris (1996), PhD thesis, Monash
/// University; Morris, Fox & Zhu (1997), J. Comput. Phys. 136:214, eq. (5):
///
/// ```text
/// W(r, h) = sigma_D / h^D * f(q),  q = r / h
/// f(q) = (3 - q)^5 - 6 (2 - q)^5 + 15 (1 - q)^5   0 <= q < 1
///      = (3 - q)^5 - 6 (2 - q)^5                  1 <= q < 2
///      = (3 - q)^5                                2 <= q < 3
///      = 0                                        q >= 3
/// sigma_1 = 1/120, sigma_2 = 7/(478 pi), sigma_3 = 1/(120 pi)
/// ```
///
/// Support 3h; usual h/dx 1.0-1.3. Smooth to the fourth derivative; the
/// reference kernel for viscous (Poiseuille) flows.
#[derive(Debug, Clone, Copy, Default)]
pub struct QuinticSpline;

impl Registered for QuinticSpline {
    const SPEC: MethodSpec = MethodSpec {
        name: "quintic_spline",
        description: "quintic B-spline M6, Morris (1996), support 3h",
        params: &[],
    };
}

impl<const D: usize> Kernel<D> for QuinticSpline {
    fn name(&self) -> &'static str {
        <Self as Registered>::SPEC.name
    }

    fn support_factor(&self) -> f64 {
        3.0
    }

    fn sigma(&self) -> f64 {
        match D {
            1 => 1.0 / 120.0,
            2 => 7.0 / (478.0 * std::f64::consts::PI),
            3 => 1.0 / (120.0 * std::f64::consts::PI),
            _ => unreachable!("kernels are defined for D = 1, 2, 3"),
        }
    }

    #[inline]
    fn shape(&self, q: f64) -> f64 {
        let p5 = |t: f64| {
            let t2 = t * t;
            t2 * t2 * t
        };
        let mut f = p5(3.0 - q);
        if q < 2.0 {
            f -= 6.0 * p5(2.0 - q);
        }
        if q < 1.0 {
            f += 15.0 * p5(1.0 - q);
        }
        f
    }

    #[inline]
    fn shape_derivative(&self, q: f64) -> f64 {
        let p4 = |t: f64| {
            let t2 = t * t;
            t2 * t2
        };
        let mut f = -5.0 * p4(3.0 - q);
        if q < 2.0 {
            f += 30.0 * p4(2.0 - q);
        }
        if q < 1.0 {
            f -= 75.0 * p4(1.0 - q);
        }
        f
    }
}
