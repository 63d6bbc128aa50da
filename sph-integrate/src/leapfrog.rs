//! Leapfrog in kick-drift-kick form.

use sph_core::{DynamicalSystem, Integrator, MethodSpec, OdeState, Registered, Result};

/// Leapfrog / velocity Verlet in kick-drift-kick form, second order and
/// symplectic (for forces that depend on positions only):
///
/// ```text
/// v_{n+1/2} = v_n + dt/2 a(x_n, v_{n-1/2})          (kick)
/// x_{n+1}   = x_n + dt (v_{n+1/2} + XSPH(v_{n+1/2}))  (drift, seed eq. 29)
/// v_{n+1}   = v_{n+1/2} + dt/2 a(x_{n+1}, v_{n+1/2})  (kick)
/// ```
///
/// Integrated densities drift with the positions (their rate, like
/// `dx/dt`, depends on the velocity): the drift rate is evaluated at the
/// half-step velocity. The acceleration of the second kick is kept and
/// reused as the first kick of the next step, so there is one force
/// evaluation per step (plus the drift rate: for SPH a light pass for
/// continuity and XSPH on the same neighbour lists).
///
/// Unlike the seed report's code (its eqs. 25-27 as coded: after the first
/// step `v_{n+1} = v_{n+1/2} + dt/2 a_n`, which extrapolates the full-step
/// velocity with the *old* acceleration), the full-step velocity here uses the
/// acceleration at the *new* positions, which is what makes the scheme
/// time-reversible and second order. Velocity-dependent terms (viscosity)
/// are evaluated with the half-step velocity.
#[derive(Debug, Clone)]
pub struct Leapfrog<S> {
    acc: Option<S>,
    drift: Option<S>,
    /// Time at which `acc` was evaluated, if it is valid.
    acc_time: Option<f64>,
}

impl<S> Registered for Leapfrog<S> {
    const SPEC: MethodSpec = MethodSpec {
        name: "leapfrog",
        description:
            "kick-drift-kick leapfrog (velocity Verlet), second order, symplectic, one evaluation a step",
        params: &[],
    };
}

impl<S> Leapfrog<S> {
    /// Order of accuracy (checked on the harmonic oscillator by the conformance suite).
    pub const ORDER: u32 = 2;
}

impl<S: OdeState> Integrator<S> for Leapfrog<S> {
    fn name(&self) -> &'static str {
        <Self as Registered>::SPEC.name
    }

    fn step<Sys: DynamicalSystem<State = S>>(
        &mut self,
        sys: &mut Sys,
        t: f64,
        dt: f64,
        s: &mut S,
    ) -> Result<()> {
        let acc = sph_core::integrate::buffer_like(&mut self.acc, s);
        let drift = sph_core::integrate::buffer_like(&mut self.drift, s);
        if self.acc_time != Some(t) {
            sys.kick_rate(t, dt, s, acc)?;
        }
        self.acc_time = None;
        s.kick(0.5 * dt, acc);
        sys.drift_rate(t + 0.5 * dt, dt, s, drift)?;
        s.drift(dt, drift);
        sys.kick_rate(t + dt, dt, s, acc)?;
        s.kick(0.5 * dt, acc);
        self.acc_time = Some(t + dt);
        Ok(())
    }

    fn rate_evaluations_per_step(&self) -> usize {
        1
    }

    fn reset(&mut self) {
        self.acc_time = None;
    }

    fn stored_rate(&self) -> Option<(f64, &S)> {
        Some((self.acc_time?, self.acc.as_ref()?))
    }

    fn restore_rate(&mut self, t: f64, rate: &S) {
        self.acc = Some(rate.clone());
        self.acc_time = Some(t);
    }
}

impl<S> Default for Leapfrog<S> {
    fn default() -> Self {
        Self { acc: None, drift: None, acc_time: None }
    }
}
