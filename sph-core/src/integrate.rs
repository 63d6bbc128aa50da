//! Time integration of a generic dynamical system.
//!
//! Integrators know nothing about SPH: they advance a [`DynamicalSystem`]
//! whose state is an [`OdeState`], and are tested on ODEs with exact
//! solutions. For the leapfrog the state is split into a *drift* part
//! (positions) and a *kick* part (velocities, and densities when they are
//! integrated).

use crate::Result;

/// A state vector that integrators can combine.
pub trait OdeState: Clone + Send + Sync {
    /// `self += a * rate` on every component.
    fn axpy(&mut self, a: f64, rate: &Self);
    /// `self += a * rate` on the kick components only (velocities, ...).
    fn kick(&mut self, a: f64, rate: &Self);
    /// `self += a * rate` on the drift components only (positions).
    fn drift(&mut self, a: f64, rate: &Self);
    /// A buffer of the same shape (values irrelevant).
    fn zeros_like(&self) -> Self;
    /// Copy `other` into `self`, reusing allocations.
    fn assign(&mut self, other: &Self);
    /// Whether `self` has the shape of `other` (a buffer made by
    /// [`OdeState::zeros_like`] before a change of shape, such as
    /// particles taken out of a run, does not). Default: always.
    fn same_shape(&self, _other: &Self) -> bool {
        true
    }
}

/// The integrator's buffer in `slot`, made (again) from `s` when it is
/// missing or no longer of `s`'s shape.
pub fn buffer_like<'a, S: OdeState>(slot: &'a mut Option<S>, s: &S) -> &'a mut S {
    if !slot.as_ref().is_some_and(|b| b.same_shape(s)) {
        *slot = Some(s.zeros_like());
    }
    slot.as_mut().expect("just filled")
}

/// `ds/dt = f(t, s)`.
pub trait DynamicalSystem {
    /// The state.
    type State: OdeState;

    /// The full rate `f(t, s)` into `rate`. `dt` is the step being taken
    /// (a pressure projection needs it; others ignore it).
    fn rate(&mut self, t: f64, dt: f64, s: &Self::State, rate: &mut Self::State) -> Result<()>;

    /// Only the kick components of the rate (accelerations); the drift
    /// components of `rate` may be left stale. Default: the full rate.
    fn kick_rate(&mut self, t: f64, dt: f64, s: &Self::State, rate: &mut Self::State) -> Result<()> {
        self.rate(t, dt, s, rate)
    }

    /// Only the drift components of the rate (`dx/dt`), evaluated at a state
    /// whose drift components equal those of the last `rate` call. Default:
    /// the full rate.
    fn drift_rate(&mut self, t: f64, dt: f64, s: &Self::State, rate: &mut Self::State) -> Result<()> {
        self.rate(t, dt, s, rate)
    }
}

/// A one-step time integrator.
pub trait Integrator<S: OdeState>: Send {
    /// The name used in scene files.
    fn name(&self) -> &'static str;

    /// Advance `s` from `t` to `t + dt`.
    fn step<Sys: DynamicalSystem<State = S>>(
        &mut self,
        sys: &mut Sys,
        t: f64,
        dt: f64,
        s: &mut S,
    ) -> Result<()>;

    /// Full rate evaluations per step, after the first (for cost accounting).
    fn rate_evaluations_per_step(&self) -> usize;

    /// Forget cached rates (call after changing the state from outside).
    fn reset(&mut self) {}

    /// The rate kept for the next step and the time it was evaluated at
    /// (a leapfrog's second kick, the next step's first), if any. A
    /// checkpoint saves it, so that a resumed run takes the step that the
    /// run left alone takes, without evaluating anew. Default: none.
    fn stored_rate(&self) -> Option<(f64, &S)> {
        None
    }

    /// Take back a rate that [`Self::stored_rate`] gave (a resumed run).
    /// Default: nothing is stored.
    fn restore_rate(&mut self, _t: f64, _rate: &S) {}
}
