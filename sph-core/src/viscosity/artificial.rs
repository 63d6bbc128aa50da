//! Monaghan artificial viscosity.

use super::{PairForm, ViscosityModel};
use crate::pair::RadialPair;
use crate::registry::{MethodSpec, ParamSpec, ParamValues, Registered};
use crate::{require_non_negative, Result};

/// Monaghan artificial viscosity, seed eqs. (16)-(19) (Monaghan 1992,
/// Annu. Rev. Astron. Astrophys. 30:543):
///
/// ```text
/// mu_ij = h v_ij . r_ij / (|r_ij|^2 + 0.01 h^2)
/// Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij   if v_ij . r_ij < 0, else 0
/// dv_i/dt = - sum_j m_j Pi_ij grad W_ij
/// ```
/// with `c_ij`, `rho_ij` the pair means of the EOS's viscosity speed and
/// the density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArtificialViscosity {
    /// Linear coefficient.
    pub alpha: f64,
    /// Quadratic coefficient.
    pub beta: f64,
}

impl ArtificialViscosity {
    /// `Pi_ij` for `vr = v_ij . r_ij`, `r2 = |r_ij|^2`, `eta2 = 0.01 h^2`.
    #[inline(always)]
    pub fn pi(&self, h: f64, eta2: f64, c_mean: f64, rho_mean: f64, vr: f64, r2: f64) -> f64 {
        // branch-free (the sign of v.r is a coin toss per pair in a calm
        // fluid): a receding pair gets mu = 0 and so Pi = 0
        let vr = vr.min(0.0);
        // one division: t = mu / rho_mean
        let t = h * vr / ((r2 + eta2) * rho_mean);
        let mu = t * rho_mean;
        (-self.alpha * c_mean + self.beta * mu) * t
    }
}

impl Registered for ArtificialViscosity {
    const SPEC: MethodSpec = MethodSpec {
        name: "artificial",
        description: "Monaghan (1992) artificial viscosity Pi_ij (seed eqs. 16-19)",
        params: &[
            ParamSpec::number("alpha", "1", "linear coefficient", 0.1, 0.0, 10.0),
            ParamSpec::number("beta", "1", "quadratic coefficient", 0.0, 0.0, 10.0),
        ],
    };
}

impl ViscosityModel for ArtificialViscosity {
    const FORM: PairForm = PairForm::Radial;
    const NEEDS_SOUND_SPEED: bool = true;

    fn from_params(p: &ParamValues) -> Result<Self> {
        Ok(Self { alpha: p.number("alpha"), beta: p.number("beta") })
    }

    fn artificial_alpha(&self) -> f64 {
        self.alpha
    }

    fn check(&self) -> Result<()> {
        require_non_negative("alpha", self.alpha)?;
        require_non_negative("beta", self.beta).map(|_| ())
    }

    #[inline(always)]
    fn radial(&self, p: &RadialPair) -> f64 {
        let pi = self.pi(p.h, p.eta2, 0.5 * (p.c_i + p.c_j), 0.5 * (p.rho_i + p.rho_j), p.vr, p.r2);
        -(p.m_j * pi)
    }
}
