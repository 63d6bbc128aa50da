//! The transport-velocity formulation.

use crate::registry::{MethodSpec, ParamSpec, ParamValues, Registered};
use crate::{require_positive, Result};

/// The transport-velocity formulation of Adami, Hu & Adams (2013), J.
/// Comput. Phys. 241:292, for confined flows. Particles are advected with
/// the transport velocity `v~ = v + dv~` instead of their momentum
/// velocity `v`, where a constant background pressure `p_b` pushes them
/// towards a uniform distribution (their eq. 13, over the half step of
/// their leapfrog):
///
/// ```text
/// dv~_i = -(dt/2) (p_b / m_i) sum_j (V_i^2 + V_j^2) grad W_ij,    V = m / rho,
/// ```
///
/// and the momentum equation gains the divergence of the extra stress
/// `A = rho v (v~ - v)^T` that the difference between the two velocities
/// carries (their eq. 8):
///
/// ```text
/// dv_i/dt += (1 / m_i) sum_j (V_i^2 + V_j^2) (A_i + A_j)/2 . grad W_ij .
/// ```
///
/// The background pressure acts on positions only; a uniform `p_b` adds
/// nothing to the momentum. `dt` is the step of the evaluation. Wall and
/// mirror particles take part in the background-pressure sum but carry no
/// extra stress. Meant for confined flows (a periodic box, a channel): at
/// a free surface the truncated sum pulls particles out of the fluid,
/// which is why the free-surface variants of Zhang, Hu & Adams (2017)
/// switch it off there; this one has no such switch, and the cases with a
/// free surface refuse it. Their counterpart is
/// [`super::DeltaPlusShifting`], a shifting-based transport velocity with
/// a free-surface treatment (and no extra stress). It runs in passes of
/// its own, not in the drift loop, since both the momentum equation and
/// `dx/dt` need it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransportVelocity {
    /// The background pressure `p_b` (Pa); `None`: twice the `rho0 c0^2`
    /// of Adami et al. (see [`TransportVelocity::pressure`]).
    pub background_pressure: Option<f64>,
}

impl Registered for TransportVelocity {
    const SPEC: MethodSpec = MethodSpec {
        name: "transport_velocity",
        description: "transport-velocity formulation, Adami, Hu & Adams (2013), J. Comput. Phys. 241:292: background pressure and extra stress; confined flows only",
        params: &[ParamSpec::derived(
            "background_pressure",
            "Pa",
            "background pressure p_b",
            "2 rho0 c0^2",
            1e-6,
            1e12,
        )],
    };
}

impl TransportVelocity {
    /// The background pressure in use: the scene's, else `2 rho0 c0^2`.
    ///
    /// Adami et al. take `rho0 c0^2`. The choice is the validation's
    /// (the Taylor-Green rows of the report, at `c0 = 10 U`): at
    /// Re = 1000 the vortex under `rho0 c0^2` decays too fast, outside
    /// issue #17's 5 % at 50^2, and under `2 rho0 c0^2` within it; at
    /// Re = 100 the larger `p_b` slows the decay, and the errors, larger
    /// than under `rho0 c0^2`, still meet that issue's targets and fall
    /// with refinement. Larger still, `p_b` slows the Re = 100 decay past
    /// those targets.
    pub fn pressure(&self, rho0: f64, c0: f64) -> f64 {
        self.background_pressure.unwrap_or(2.0 * rho0 * c0 * c0)
    }

    /// The term from its checked scene parameters.
    pub fn from_params(p: &ParamValues) -> Result<Self> {
        Ok(Self { background_pressure: p.optional("background_pressure") })
    }

    /// Check the parameters of a term built in code.
    pub fn check(&self) -> Result<()> {
        match self.background_pressure {
            Some(p) => require_positive("transport_velocity.background_pressure", p).map(|_| ()),
            None => Ok(()),
        }
    }
}
