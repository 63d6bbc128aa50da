//! Truncated Gaussian kernel.

use sph_core::{Kernel, MethodSpec, Registered};

/// erf(3), to double precision (Abramowitz & Stegun, Table 7.1).
const ERF_3: f64 = 0.999_977_909_503_001_4;

/// Gaussian kernel truncated at 3h, Gingold & Monaghan (1977), MNRAS
/// 181:375; eq. (3) of the seed report:
///
/// ```text
/// W(r, h) = sigma_D / h^D * exp(-q^2),  q = r / h < 3,   0 beyond
/// ```
///
/// Renormalised to the truncated support, so that it integrates to exactly
/// one (codes such as PySPH keep the untruncated `pi^(-D/2)` and lose
/// 2e-5 (1D) to 4.4e-4 (3D) of the mass):
///
/// ```text
/// sigma_1 = 1 / (sqrt(pi) erf 3)
/// sigma_2 = 1 / (pi (1 - e^-9))
/// sigma_3 = 1 / (pi^(3/2) erf 3 - 6 pi e^-9)
/// ```
///
/// W jumps by `sigma_D e^-9 / h^D` (about 1e-4 of W(0)) at the cut. Usual
/// h/dx 1.0-1.3.
#[derive(Debug, Clone, Copy, Default)]
pub struct Gaussian;

impl Registered for Gaussian {
    const SPEC: MethodSpec = MethodSpec {
        name: "gaussian",
        description: "Gaussian truncated at 3h and renormalised, Gingold & Monaghan (1977)",
        params: &[],
    };
}

impl<const D: usize> Kernel<D> for Gaussian {
    fn name(&self) -> &'static str {
        <Self as Registered>::SPEC.name
    }

    fn support_factor(&self) -> f64 {
        3.0
    }

    fn sigma(&self) -> f64 {
        use std::f64::consts::PI;
        let e9 = (-9.0f64).exp();
        match D {
            1 => 1.0 / (PI.sqrt() * ERF_3),
            2 => 1.0 / (PI * (1.0 - e9)),
            3 => 1.0 / (PI.powf(1.5) * ERF_3 - 6.0 * PI * e9),
            _ => unreachable!("kernels are defined for D = 1, 2, 3"),
        }
    }

    #[inline]
    fn shape(&self, q: f64) -> f64 {
        (-q * q).exp()
    }

    #[inline]
    fn shape_derivative(&self, q: f64) -> f64 {
        -2.0 * q * (-q * q).exp()
    }

    #[inline]
    fn shape_and_derivative(&self, q: f64) -> (f64, f64) {
        let e = (-q * q).exp();
        (e, -2.0 * q * e)
    }
}
