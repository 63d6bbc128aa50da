//! The stability limits on the time step.

use super::{SphState, SphSystem};
use crate::{Boundary, EquationOfState, Kernel};

/// The stability limits on the time step, in seconds (`INFINITY` where a
/// term is off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeStepLimits {
    /// Acoustic CFL, seed eq. (28): `0.25 h / (c_max + |v|_max)`.
    pub acoustic: f64,
    /// Viscous diffusion (Morris et al. 1997): `0.125 h^2 / nu`.
    pub viscous: f64,
    /// Body force (Monaghan 1992): `0.25 sqrt(h / |g|)`.
    pub body_force: f64,
    /// Velocity CFL of a scheme that has one
    /// ([`EquationOfState::velocity_cfl`]): `C h / |v|max`; the acoustic
    /// CFL is then `INFINITY`.
    pub velocity: f64,
    /// Artificial viscosity as a diffusion, `nu = alpha c h / 8`
    /// (Monaghan 2005, Rep. Prog. Phys. 68:1703, sec. 4.4; `c` the EOS's
    /// viscosity speed), with the viscous limit: `h / (alpha c)`. It binds
    /// only where the acoustic CFL does not (a velocity CFL) or
    /// `alpha > 4`.
    pub artificial: f64,
}

impl TimeStepLimits {
    /// The smallest limit and its name.
    pub fn min(&self) -> (f64, &'static str) {
        let mut best = (self.acoustic, "acoustic CFL (0.25 h / (c + |v|))");
        if self.viscous < best.0 {
            best = (self.viscous, "viscous (0.125 h^2 / nu)");
        }
        if self.body_force < best.0 {
            best = (self.body_force, "body-force (0.25 sqrt(h / |g|))");
        }
        if self.velocity < best.0 {
            best = (self.velocity, "velocity CFL (C h / |v|)");
        }
        if self.artificial < best.0 {
            best = (self.artificial, "artificial viscosity (h / (alpha c))");
        }
        best
    }
}

impl<const D: usize, K: Kernel<D>, E: EquationOfState, B: Boundary<D>> SphSystem<D, K, E, B> {
    /// The time-step limits for state `s` at time `t`.
    pub fn time_step_limits(&self, t: f64, s: &SphState<D>) -> TimeStepLimits {
        let h = self.config.h;
        let rho0 = self.eos.rest_density();
        let c_max =
            s.rho.iter().fold(self.eos.sound_speed(rho0), |c, &r| c.max(self.eos.sound_speed(r.max(rho0))));
        let v_max = s.vel.iter().fold(0.0f64, |m, v| m.max(v.norm())).max(self.boundary.max_wall_speed(t));
        let (acoustic, velocity) = match self.eos.velocity_cfl() {
            Some(c) if v_max > 0.0 => (f64::INFINITY, c * h / v_max),
            Some(_) => (f64::INFINITY, f64::INFINITY),
            None if c_max + v_max > 0.0 => (0.25 * h / (c_max + v_max), f64::INFINITY),
            None => (f64::INFINITY, f64::INFINITY),
        };
        let alpha = self.config.viscosity.artificial_alpha();
        let artificial =
            if alpha > 0.0 { h / (alpha * self.eos.viscosity_speed(rho0)) } else { f64::INFINITY };
        let viscous = if self.config.viscous_solve.is_implicit() {
            f64::INFINITY
        } else {
            self.config.viscosity.time_step_limit(h, rho0)
        };
        let g = self.config.gravity.norm();
        let body_force = if g > 0.0 { 0.25 * (h / g).sqrt() } else { f64::INFINITY };
        TimeStepLimits { acoustic, viscous, body_force, velocity, artificial }
    }
}
