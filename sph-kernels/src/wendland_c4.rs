//! Wendland C4 kernel.

use sph_core::{Kernel, MethodSpec, Registered};

/// Wendland C4 kernel, Wendland (1995), Adv. Comput. Math. 4:389; in SPH
/// form from Dehnen & Aly (2012), MNRAS 425:1068, Table 1 (support 2h):
///
/// ```text
/// W(r, h) = sigma_D / h^D * f(q),  q = r / h,  0 <= q < 2
/// D = 2, 3:  f(q) = (1 - q/2)^6 (35/12 q^2 + 3 q + 1)
///            f'(q) = -14/3 q (1 + 5/2 q) (1 - q/2)^5
/// D = 1:     f(q) = (1 - q/2)^5 (2 q^2 + 5/2 q + 1)
///            f'(q) = -7/2 q (1 + 2 q) (1 - q/2)^4
/// sigma_1 = 3/4, sigma_2 = 9/(4 pi), sigma_3 = 495/(256 pi)
/// ```
///
/// Smoother than C2; usual h/dx 1.5-2.2.
#[derive(Debug, Clone, Copy, Default)]
pub struct WendlandC4;

impl Registered for WendlandC4 {
    const SPEC: MethodSpec = MethodSpec {
        name: "wendland_c4",
        description: "Wendland C4, Wendland (1995), Dehnen & Aly (2012) form, support 2h",
        params: &[],
    };
}

impl<const D: usize> Kernel<D> for WendlandC4 {
    fn name(&self) -> &'static str {
        <Self as Registered>::SPEC.name
    }

    fn support_factor(&self) -> f64 {
        2.0
    }

    fn sigma(&self) -> f64 {
        match D {
            1 => 3.0 / 4.0,
            2 => 9.0 / (4.0 * std::f64::consts::PI),
            3 => 495.0 / (256.0 * std::f64::consts::PI),
            _ => unreachable!("kernels are defined for D = 1, 2, 3"),
        }
    }

    #[inline]
    fn shape(&self, q: f64) -> f64 {
        let t = 1.0 - 0.5 * q;
        let t2 = t * t;
        if D == 1 {
            t2 * t2 * t * (2.0 * q * q + 2.5 * q + 1.0)
        } else {
            t2 * t2 * t2 * (35.0 / 12.0 * q * q + 3.0 * q + 1.0)
        }
    }

    #[inline]
    fn shape_derivative(&self, q: f64) -> f64 {
        let t = 1.0 - 0.5 * q;
        let t2 = t * t;
        if D == 1 {
            -3.5 * q * (1.0 + 2.0 * q) * t2 * t2
        } else {
            -14.0 / 3.0 * q * (1.0 + 2.5 * q) * t2 * t2 * t
        }
    }
}
