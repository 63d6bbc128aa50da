//! Morris laminar viscosity.

use super::{PairForm, ViscosityModel};
use crate::pair::ForcePair;
use crate::registry::{MethodSpec, ParamSpec, ParamValues, Registered};
use crate::{require_positive, Result, Vector};

/// Laminar viscosity of Morris, Fox & Zhu (1997), J. Comput. Phys.
/// 136:214, eq. (8), with dynamic viscosities `mu = rho nu`:
///
/// ```text
/// dv_i/dt = sum_j m_j (mu_i + mu_j) / (rho_i rho_j) * (r_ij . grad W_ij) / (|r_ij|^2 + eta^2) * v_ij
/// ```
///
/// with the guard `eta^2` of [`super::MORRIS_ETA2_OVER_H2`] (not Morris'
/// `0.01 h^2`, which weakens the term by 1-2 %). Walls are no-slip: a
/// wall particle's velocity in this term is `2 v_w - v~` (Adami, Hu &
/// Adams 2012, J. Comput. Phys. 231:7057, eqs. 22-23). The explicit step is limited to `0.125 h^2 / nu`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaminarViscosity {
    /// Kinematic viscosity (m^2/s).
    pub nu: f64,
}

/// The Morris pair term (see [`LaminarViscosity`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn morris_pair<const D: usize>(
    m_j: f64,
    nu: f64,
    rho_i: f64,
    rho_j: f64,
    r_ij: &Vector<D>,
    r2: f64,
    h: f64,
    grad: &Vector<D>,
    v_ij: &Vector<D>,
) -> Vector<D> {
    let mu_sum = nu * (rho_i + rho_j);
    v_ij * (m_j * mu_sum / (rho_i * rho_j) * r_ij.dot(grad) / (r2 + super::MORRIS_ETA2_OVER_H2 * h * h))
}

impl Registered for LaminarViscosity {
    const SPEC: MethodSpec = MethodSpec {
        name: "laminar",
        description: "Morris, Fox & Zhu (1997) laminar viscosity, J. Comput. Phys. 136:214",
        params: &[
            ParamSpec::required("nu", "m^2/s", "kinematic viscosity", 1e-12, 1e6),
            super::SOLVE_PARAM,
            super::SOLVE_TOLERANCE_PARAM,
        ],
    };
}

impl ViscosityModel for LaminarViscosity {
    const FORM: PairForm = PairForm::Vector;
    const NO_SLIP_WALLS: bool = true;

    fn from_params(p: &ParamValues) -> Result<Self> {
        Ok(Self { nu: p.number("nu") })
    }

    fn check(&self) -> Result<()> {
        require_positive("nu", self.nu).map(|_| ())
    }

    #[inline(always)]
    fn vector<const D: usize>(&self, p: &ForcePair<'_, D>) -> Vector<D> {
        let v_ij = p.a.v - p.b.v;
        morris_pair(p.b.m, self.nu, p.a.rho, p.b.rho, &p.r_ij, p.r2, p.h, &p.grad, &v_ij)
    }

    fn time_step_limit(&self, h: f64, _rho0: f64) -> f64 {
        0.125 * h * h / self.nu
    }

    fn kinematic_viscosity(&self) -> Option<f64> {
        Some(self.nu)
    }
}

/// Morris laminar viscosity plus Monaghan artificial viscosity: a fluid's
/// own viscosity `nu` ([`LaminarViscosity`]) with the stabilising term of
/// [`ArtificialViscosity`](super::ArtificialViscosity) beside it,
///
/// ```text
/// dv_i/dt = [Morris term with nu] - sum_j m_j Pi_ij grad W_ij
/// ```
///
/// for a thin fluid (water) at resolutions where its own viscosity leaves
/// the particle scale undamped (cell Reynolds number `U dx / nu` in the
/// hundreds). Walls are no-slip in both parts (`2 v_w - v~`, Adami, Hu &
/// Adams 2012). The artificial part adds a numerical viscosity of about
/// `alpha h c / 8` (2D), so the model has no single kinematic viscosity
/// ([`ViscosityModel::kinematic_viscosity`] is `None`: an analytic
/// viscous case refuses it). Explicit only; the step is limited to
/// `0.125 h^2 / nu`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaminarArtificialViscosity {
    /// The fluid's kinematic viscosity (m^2/s).
    pub nu: f64,
    /// The artificial term.
    pub artificial: super::ArtificialViscosity,
}

impl Registered for LaminarArtificialViscosity {
    const SPEC: MethodSpec = MethodSpec {
        name: "laminar_artificial",
        description: "Morris, Fox & Zhu (1997) laminar viscosity nu plus Monaghan (1992) artificial viscosity (alpha, beta) as a stabiliser, both with no-slip walls",
        params: &[
            ParamSpec::required("nu", "m^2/s", "kinematic viscosity", 1e-12, 1e6),
            ParamSpec::number("alpha", "1", "artificial: linear coefficient", 0.1, 0.0, 10.0),
            ParamSpec::number("beta", "1", "artificial: quadratic coefficient", 0.0, 0.0, 10.0),
        ],
    };
}

impl ViscosityModel for LaminarArtificialViscosity {
    const FORM: PairForm = PairForm::Vector;
    const NEEDS_SOUND_SPEED: bool = true;
    const NO_SLIP_WALLS: bool = true;

    fn from_params(p: &ParamValues) -> Result<Self> {
        Ok(Self {
            nu: p.number("nu"),
            artificial: super::ArtificialViscosity { alpha: p.number("alpha"), beta: p.number("beta") },
        })
    }

    fn check(&self) -> Result<()> {
        require_positive("nu", self.nu)?;
        self.artificial.check()
    }

    #[inline(always)]
    fn vector<const D: usize>(&self, p: &ForcePair<'_, D>) -> Vector<D> {
        let v_ij = p.a.v - p.b.v;
        let eta2 = 0.01 * p.h * p.h;
        let pi = self.artificial.pi(
            p.h,
            eta2,
            0.5 * (p.a.c + p.b.c),
            0.5 * (p.a.rho + p.b.rho),
            v_ij.dot(&p.r_ij),
            p.r2,
        );
        morris_pair(p.b.m, self.nu, p.a.rho, p.b.rho, &p.r_ij, p.r2, p.h, &p.grad, &v_ij)
            - p.grad * (p.b.m * pi)
    }

    fn time_step_limit(&self, h: f64, _rho0: f64) -> f64 {
        0.125 * h * h / self.nu
    }

    fn artificial_alpha(&self) -> f64 {
        self.artificial.alpha
    }
}
