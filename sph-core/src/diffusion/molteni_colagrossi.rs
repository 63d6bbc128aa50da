//! The delta-SPH density diffusion of Molteni & Colagrossi.

use super::DiffusionModel;
use crate::pair::DriftPair;
use crate::registry::{MethodSpec, ParamSpec, ParamValues, Registered};
use crate::{require_non_negative, Result, Vector};

/// delta-SPH density diffusion, Molteni & Colagrossi (2009), Comput. Phys.
/// Commun. 180:861, eq. (9):
///
/// ```text
/// drho_i/dt += delta h c0 sum_j psi_ij . grad W_ij (m_j / rho_j),
/// psi_ij = 2 (rho_j - rho_i) r_ji / (|r_ij|^2 + 0.01 h^2)
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MolteniColagrossi {
    /// The coefficient delta (0.1 usual).
    pub delta: f64,
}

/// `psi_ij . grad W_ij` of Molteni & Colagrossi,
/// `2 (rho_j - rho_i) r_ji . grad W_ij / (|r_ij|^2 + 0.01 h^2)`: the part
/// every delta-SPH variant here starts from.
#[inline(always)]
pub fn molteni_colagrossi_psi<const D: usize>(
    h: f64,
    rho_i: f64,
    rho_j: f64,
    r_ij: &Vector<D>,
    r2: f64,
    grad: &Vector<D>,
) -> f64 {
    // r_ji = -r_ij
    -2.0 * (rho_j - rho_i) * r_ij.dot(grad) / (r2 + 0.01 * h * h)
}

/// The pair term of [`MolteniColagrossi`], `delta h c0 (psi_ij . grad W_ij) V_j`
/// with the neighbour's volume `V_j = m_j / rho_j` given (the drift loop's
/// [`crate::pair::PairData::vol`], so that no pair divides by `rho_j`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn molteni_colagrossi_pair<const D: usize>(
    delta: f64,
    h: f64,
    c0: f64,
    v_j: f64,
    rho_i: f64,
    rho_j: f64,
    r_ij: &Vector<D>,
    r2: f64,
    grad: &Vector<D>,
) -> f64 {
    let psi_dot_grad = molteni_colagrossi_psi(h, rho_i, rho_j, r_ij, r2, grad);
    delta * h * c0 * psi_dot_grad * v_j
}

impl Registered for MolteniColagrossi {
    const SPEC: MethodSpec = MethodSpec {
        name: "molteni_colagrossi",
        description:
            "delta-SPH density diffusion, Molteni & Colagrossi (2009), Comput. Phys. Commun. 180:861",
        params: &[ParamSpec::number("delta", "1", "diffusion coefficient", 0.1, 0.0, 1.0)],
    };
}

impl DiffusionModel for MolteniColagrossi {
    fn from_params(p: &ParamValues) -> Result<Self> {
        Ok(Self { delta: p.number("delta") })
    }

    fn check(&self) -> Result<()> {
        require_non_negative("density_diffusion.delta", self.delta).map(|_| ())
    }

    #[inline(always)]
    fn pair<const D: usize>(&self, p: &DriftPair<'_, D>, c0: f64) -> f64 {
        molteni_colagrossi_pair(self.delta, p.h, c0, p.b.vol, p.a.rho, p.b.rho, &p.r_ij, p.r2(), &p.grad())
    }
}
