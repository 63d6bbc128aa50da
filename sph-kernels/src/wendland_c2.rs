//! Wendland C2 kernel.

use sph_core::{Kernel, MethodSpec, Registered};

/// Wendland C2 kernel, Wendland (1995), Adv. Comput. Math. 4:389; in SPH
/// form from Dehnen & Aly (2012), MNRAS 425:1068, Table 1 (support 2h):
///
/// ```text
/// W(r, h) = sigma_D / h^D * f(q),  q = r / h,  0 <= q < 2
/// D = 2, 3:  f(q) = (1 - q/2)^4 (2 q + 1),     f'(q) = -5 q (1 - q/2)^3
/// D = 1:     f(q) = (1 - q/2)^3 (3/2 q + 1),   f'(q) = -3 q (1 - q/2)^2
/// sigma_1 = 5/8, sigma_2 = 7/(4 pi), sigma_3 = 21/(16 pi)
/// ```
///
/// Positive Fourier transform, so no pairing instability at large h/dx;
/// usual h/dx 1.3-2.0. At h = 1.3 dx its lattice sum is about 1 % off one.
#[derive(Debug, Clone, Copy, Default)]
pub struct WendlandC2;

impl Registered for WendlandC2 {
    const SPEC: MethodSpec = MethodSpec {
        name: "wendland_c2",
        description: "Wendland C2, Wendland (1995), Dehnen & Aly (2012) form, support 2h",
        params: &[],
    };
}

impl<const D: usize> Kernel<D> for WendlandC2 {
    fn name(&self) -> &'static str {
        <Self as Registered>::SPEC.name
    }

    fn support_factor(&self) -> f64 {
        2.0
    }

    fn sigma(&self) -> f64 {
        match D {
            1 => 5.0 / 8.0,
            2 => 7.0 / (4.0 * std::f64::consts::PI),
            3 => 21.0 / (16.0 * std::f64::consts::PI),
            _ => unreachable!("kernels are defined for D = 1, 2, 3"),
        }
    }

    #[inline]
    fn shape(&self, q: f64) -> f64 {
        let t = 1.0 - 0.5 * q;
        if D == 1 {
            t * t * t * (1.5 * q + 1.0)
        } else {
            let t2 = t * t;
            t2 * t2 * (2.0 * q + 1.0)
        }
    }

    #[inline]
    fn shape_derivative(&self, q: f64) -> f64 {
        let t = 1.0 - 0.5 * q;
        if D == 1 {
            -3.0 * q * t * t
        } else {
            -5.0 * q * t * t * t
        }
    }
}
