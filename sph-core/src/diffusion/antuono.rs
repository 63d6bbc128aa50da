//! delta-SPH with the renormalised density gradient (Antuono et al.).

use super::{molteni_colagrossi_psi, DiffusionModel};
use crate::pair::DriftPair;
use crate::registry::{MethodSpec, ParamSpec, ParamValues, Registered};
use crate::{require_non_negative, Result};

/// delta-SPH density diffusion with the renormalised density gradient,
/// Antuono, Colagrossi, Marrone & Molteni (2010), Comput. Phys. Commun.
/// 181:532, eq. (7), and Antuono, Colagrossi & Marrone (2012), Comput.
/// Phys. Commun. 183:2570:
///
/// ```text
/// drho_i/dt += delta h c0 sum_j psi_ij . grad W_ij (m_j / rho_j),
/// psi_ij = 2 (rho_j - rho_i) r_ji / (|r_ij|^2 + 0.01 h^2) - (<grad rho>^L_i + <grad rho>^L_j)
/// <grad rho>^L_i = L_i sum_j (rho_j - rho_i) grad W_ij (m_j / rho_j),
/// L_i = (sum_j (m_j / rho_j) grad W_ij (x_j - x_i)^T)^-1
/// ```
///
/// The gradient terms remove what the Molteni & Colagrossi term leaves for
/// a linear density field: for `rho` linear the two parts of `psi_ij`
/// cancel pair by pair (up to the `0.01 h^2` regularisation), in the
/// interior and where the support is cut by a free surface alike, so a
/// hydrostatic column is not diffused.
///
/// Walls. Mirror ghosts and walls whose density is set from the fluid (the
/// generalized wall condition) take no part: the papers' walls are ghost
/// fluid. Wall layers that carry their own density by continuity
/// ([`DriftPair::wall_density_evolves`]) diffuse with their fluid
/// neighbours both ways, with the fluid particle's renormalised gradient
/// standing in for the wall's, which has none: for fluid row `i` and wall
/// `w`, `psi_iw = 2 (rho_w - rho_i) r_wi / (|r_iw|^2 + 0.01 h^2) - 2 <grad rho>^L_i`,
/// and for wall row `w` and fluid `j` the same with `j`'s gradient. This
/// is zero where the wall's density continues the fluid's linear profile
/// (a hydrostatic column), and otherwise pulls the wall's density towards
/// that continuation: the role of the hydrostatic correction in the
/// fluid-boundary diffusion of Fourtakas et al. (2019), Comput. Fluids
/// 190:346, without needing the gravity or the equation of state. Without
/// it the wall layers' densities follow continuity alone and drift.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Antuono {
    /// The coefficient delta (0.1 usual).
    pub delta: f64,
}

impl Registered for Antuono {
    const SPEC: MethodSpec = MethodSpec {
        name: "antuono",
        description: "delta-SPH with the renormalised density gradient, Antuono et al. (2010, 2012), Comput. Phys. Commun. 181:532, 183:2570",
        params: &[ParamSpec::number("delta", "1", "diffusion coefficient", 0.1, 0.0, 1.0)],
    };
}

impl DiffusionModel for Antuono {
    const NEEDS_DENSITY_GRADIENT: bool = true;

    fn from_params(p: &ParamValues) -> Result<Self> {
        Ok(Self { delta: p.number("delta") })
    }

    fn check(&self) -> Result<()> {
        require_non_negative("density_diffusion.delta", self.delta).map(|_| ())
    }

    #[inline(always)]
    fn pair<const D: usize>(&self, p: &DriftPair<'_, D>, c0: f64) -> f64 {
        let gradients = if p.b_is_fluid {
            p.grad_rho_i + p.grad_rho_j
        } else if p.b_is_wall && p.wall_density_evolves {
            p.grad_rho_i * 2.0
        } else {
            return 0.0;
        };
        self.term(p, gradients, c0)
    }

    #[inline(always)]
    fn wall_row_pair<const D: usize>(&self, p: &DriftPair<'_, D>, c0: f64) -> f64 {
        if !p.wall_density_evolves {
            return 0.0;
        }
        self.term(p, p.grad_rho_j * 2.0, c0)
    }
}

impl Antuono {
    /// `delta h c0 (psi_ij . grad W_ij) V_j` (the volume `V_j = m_j / rho_j`
    /// of [`crate::pair::PairData::vol`]) with the renormalised
    /// gradient part of `psi_ij` given (`<grad rho>^L_i + <grad rho>^L_j`).
    #[inline(always)]
    fn term<const D: usize>(&self, p: &DriftPair<'_, D>, gradients: crate::Vector<D>, c0: f64) -> f64 {
        let grad = p.grad();
        let psi_dot_grad =
            molteni_colagrossi_psi(p.h, p.a.rho, p.b.rho, &p.r_ij, p.r2(), &grad) - gradients.dot(&grad);
        self.delta * p.h * c0 * psi_dot_grad * p.b.vol
    }
}
