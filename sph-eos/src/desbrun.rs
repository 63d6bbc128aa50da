//! Desbrun's linear equation of state.

use sph_core::registry::{MethodSpec, ParamValues, Registered};
use sph_core::{require_positive, EquationOfState, Result};

use crate::{AnyEos, EosContext};

/// Linear ("modified ideal gas") equation of state, Desbrun & Gascuel
/// (1996), Proc. Eurographics Workshop on Computer Animation and Simulation;
/// seed eq. (21):
///
/// ```text
/// p(rho) = k (rho - rho0),   c = sqrt(k)
/// ```
///
/// Cheap, but far more compressible than Tait for the same time step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Desbrun {
    rho0: f64,
    k: f64,
}

impl Registered for Desbrun {
    const SPEC: MethodSpec = MethodSpec {
        name: "desbrun",
        description: "Desbrun & Gascuel (1996) linear p = c0^2 (rho - rho0) (seed eq. 21)",
        params: &[],
    };
}

impl Desbrun {
    /// From checked scene parameters (registry constructor).
    pub(crate) fn build(_p: &ParamValues, ctx: &EosContext) -> Result<AnyEos> {
        Ok(AnyEos::Desbrun(Self::with_sound_speed(ctx.rho0, ctx.c0)?))
    }

    /// With stiffness `k` (Pa m^3/kg = m^2/s^2).
    pub fn new(rho0: f64, k: f64) -> Result<Self> {
        require_positive("rho0", rho0)?;
        require_positive("k", k)?;
        Ok(Self { rho0, k })
    }

    /// With the stiffness that gives sound speed `c0`: `k = c0^2`.
    pub fn with_sound_speed(rho0: f64, c0: f64) -> Result<Self> {
        require_positive("c0", c0)?;
        Self::new(rho0, c0 * c0)
    }
}

impl EquationOfState for Desbrun {
    fn name(&self) -> &'static str {
        Self::SPEC.name
    }

    fn rest_density(&self) -> f64 {
        self.rho0
    }

    #[inline]
    fn pressure(&self, rho: f64) -> f64 {
        self.k * (rho - self.rho0)
    }

    fn density_from_pressure(&self, p: f64) -> f64 {
        self.rho0 + p / self.k
    }

    #[inline]
    fn sound_speed(&self, _rho: f64) -> f64 {
        self.k.sqrt()
    }
}
