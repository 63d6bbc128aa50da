//! Cubic B-spline (M4) kernel.

use sph_core::{Kernel, MethodSpec, Registered};

/// Cubic B-spline kernel (M4), Monaghan & Lattanzio (1985), A&A 149:135,
/// eq. (4) of the seed report:
///
/// ```text
/// W(r, h) = sigma_D / h^D * f(q),  q = r / h
/// f(q) = 1 - 3/2 q^2 + 3/4 q^3     0 <= q < 1
///      = 1/4 (2 - q)^3             1 <= q < 2
///      = 0                         q >= 2
/// sigma_1 = 2/3, sigma_2 = 10/(7 pi), sigma_3 = 1/pi
/// ```
///
/// Support 2h; usual h/dx 1.2-1.5 (1.3 in the seed). Its second derivative is
/// only piecewise linear, so it is prone to pairing at large h/dx.
#[derive(Debug, Clone, Copy, Default)]
pub struct CubicSpline;

impl Registered for CubicSpline {
    const SPEC: MethodSpec = MethodSpec {
        name: "cubic_spline",
        description: "cubic B-spline M4, Monaghan & Lattanzio (1985), support 2h",
        params: &[],
    };
}

impl<const D: usize> Kernel<D> for CubicSpline {
    fn name(&self) -> &'static str {
        <Self as Registered>::SPEC.name
    }

    fn support_factor(&self) -> f64 {
        2.0
    }

    fn sigma(&self) -> f64 {
        match D {
            1 => 2.0 / 3.0,
            2 => 10.0 / (7.0 * std::f64::consts::PI),
            3 => 1.0 / std::f64::consts::PI,
            _ => unreachable!("kernels are defined for D = 1, 2, 3"),
        }
    }

    #[inline]
    fn shape(&self, q: f64) -> f64 {
        if q < 1.0 {
            1.0 - 1.5 * q * q + 0.75 * q * q * q
        } else {
            let t = 2.0 - q;
            0.25 * t * t * t
        }
    }

    #[inline]
    fn shape_derivative(&self, q: f64) -> f64 {
        if q < 1.0 {
            -3.0 * q + 2.25 * q * q
        } else {
            let t = 2.0 - q;
            -0.75 * t * t
        }
    }

    #[inline]
    fn shape_and_derivative(&self, q: f64) -> (f64, f64) {
        if q < 1.0 {
            (1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q)
        } else {
            let t = 2.0 - q;
            let t2 = t * t;
            (0.25 * t2 * t, -0.75 * t2)
        }
    }
}
