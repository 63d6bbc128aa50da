//! The Tait equation of state (WCSPH).

use sph_core::registry::{MethodSpec, ParamSpec, ParamValues, Registered};
use sph_core::{require_positive, EquationOfState, Result, SphError};

use crate::{AnyEos, EosContext};

/// Tait equation of state, Monaghan (1994), J. Comput. Phys. 110:399;
/// seed eqs. (22)-(23) and (19):
///
/// ```text
/// p(rho) = B ((rho / rho0)^gamma - 1),   B = rho0 c0^2 / gamma
/// c(rho) = c0 (rho / rho0)^((gamma - 1) / 2)
/// ```
///
/// With `gamma = 7` and `c0` about ten times the largest flow speed
/// (`c0 = 10 sqrt(2 g H)`, seed eq. 24) density varies by about 1 %.
///
/// An optional background pressure `p_b` is added (`p = B(...) + p_b`),
/// the usual remedy against tensile instability in flows without a free
/// surface (Morris et al. 1997; Adami et al. 2013).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tait {
    rho0: f64,
    c0: f64,
    gamma: f64,
    b: f64,
    background: f64,
}

impl Registered for Tait {
    const SPEC: MethodSpec = MethodSpec {
        name: "tait",
        description:
            "Tait (Monaghan 1994) weakly compressible, p = B((rho/rho0)^gamma - 1) + p_b (seed eqs. 22-23)",
        params: &[
            ParamSpec::number("gamma", "1", "exponent", 7.0, 1.0, 20.0),
            ParamSpec::number(
                "background_pressure",
                "Pa",
                "background pressure p_b, against tensile instability",
                0.0,
                0.0,
                1e12,
            ),
        ],
    };
}

impl Tait {
    /// From checked scene parameters (registry constructor).
    pub(crate) fn build(p: &ParamValues, ctx: &EosContext) -> Result<AnyEos> {
        let t = Self::with_gamma(ctx.rho0, ctx.c0, p.number("gamma"))?;
        Ok(AnyEos::Tait(t.with_background(p.number("background_pressure"))?))
    }

    /// Tait with `gamma = 7`.
    pub fn new(rho0: f64, c0: f64) -> Result<Self> {
        Self::with_gamma(rho0, c0, 7.0)
    }

    /// Tait with a given exponent.
    pub fn with_gamma(rho0: f64, c0: f64, gamma: f64) -> Result<Self> {
        require_positive("rho0", rho0)?;
        require_positive("c0", c0)?;
        require_positive("gamma", gamma)?;
        if gamma > 20.0 {
            return Err(SphError::invalid("gamma", gamma, "exponents above 20 are not water-like"));
        }
        Ok(Self { rho0, c0, gamma, b: rho0 * c0 * c0 / gamma, background: 0.0 })
    }

    /// The same EOS with background pressure `p_b` (Pa, >= 0).
    pub fn with_background(mut self, p_b: f64) -> Result<Self> {
        if !(p_b.is_finite() && p_b >= 0.0) {
            return Err(SphError::invalid("background_pressure", p_b, "must be finite and >= 0"));
        }
        self.background = p_b;
        Ok(self)
    }

    /// The pressure scale `B = rho0 c0^2 / gamma`.
    pub fn b(&self) -> f64 {
        self.b
    }

    /// The reference sound speed `c0`.
    pub fn c0(&self) -> f64 {
        self.c0
    }
}

impl EquationOfState for Tait {
    fn name(&self) -> &'static str {
        Self::SPEC.name
    }

    fn rest_density(&self) -> f64 {
        self.rho0
    }

    #[inline]
    fn pressure(&self, rho: f64) -> f64 {
        let x = rho / self.rho0;
        if self.gamma == 7.0 {
            let x2 = x * x;
            let x3 = x2 * x;
            self.b * (x3 * x3 * x - 1.0) + self.background
        } else {
            self.b * (x.powf(self.gamma) - 1.0) + self.background
        }
    }

    fn density_from_pressure(&self, p: f64) -> f64 {
        self.rho0 * (1.0 + (p - self.background) / self.b).max(0.0).powf(1.0 / self.gamma)
    }

    #[inline]
    fn sound_speed(&self, rho: f64) -> f64 {
        let x = (rho / self.rho0).max(0.0);
        if self.gamma == 7.0 {
            self.c0 * x * x * x
        } else {
            self.c0 * x.powf(0.5 * (self.gamma - 1.0))
        }
    }
}
