//! The simulation loop: a system, its integrator and its state, stepped
//! with the time step from the stability limits, rolled back to the last
//! good state when a step goes bad.

use super::{SphState, SphSystem};
use crate::integrate::{Integrator, OdeState};
use crate::{require_positive, Boundary, EquationOfState, Kernel, Particles, Result, SphError};

/// Why the output callback of [`Simulation::run_until`] is called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputReason {
    /// The initial state.
    Initial,
    /// A scheduled output time.
    Scheduled,
    /// The end time was reached.
    Final,
    /// The run went bad: this is the last good state, the error follows.
    LastGood,
    /// The run was asked to stop (a signal): this is the state after the
    /// last completed step, [`SphError::Interrupted`] follows.
    Interrupted,
}

/// A system, its integrator and its state, advanced with a fixed time step.
pub struct Simulation<const D: usize, K, E, B, I> {
    /// The particle system.
    pub system: SphSystem<D, K, E, B>,
    /// The time integrator.
    pub integrator: I,
    /// The current state.
    pub state: SphState<D>,
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Time step (s): the last one taken (see `adaptive`).
    pub dt: f64,
    /// Re-evaluate `dt` from the stability limits before every step (set
    /// for a projection without a user dt: its velocity CFL follows the
    /// flow speed, which a WCSPH sound speed dwarfs).
    pub adaptive: bool,
    last_good: SphState<D>,
}

impl<const D: usize, K, E, B, I> Simulation<D, K, E, B, I>
where
    K: Kernel<D>,
    E: EquationOfState,
    B: Boundary<D>,
    I: Integrator<SphState<D>>,
{
    /// Set up a run. `dt = None` takes the smallest stability limit; a
    /// given `dt` above it is refused with an error naming the limit. For a
    /// projection (ISPH) with `dt = None` the limit is taken again before
    /// every step, with the current largest speed (`adaptive`): the
    /// velocity CFL `0.25 h / (v_ref + |v|max)` at the start would be
    /// exceeded twice over once the dam-break surge runs at 2 sqrt(g H).
    /// The step then depends on the state only (a maximum over particles),
    /// so runs stay the same for any thread count.
    pub fn new(
        system: SphSystem<D, K, E, B>,
        integrator: I,
        state: SphState<D>,
        dt: Option<f64>,
    ) -> Result<Self> {
        let (max, limit) = system.time_step_limits(0.0, &state).min();
        let adaptive = dt.is_none() && system.eos.incompressible();
        let dt = match dt {
            None => max,
            Some(dt) => {
                require_positive("dt", dt)?;
                if dt > max {
                    return Err(SphError::TimeStepTooLarge { dt, limit, max });
                }
                dt
            }
        };
        if !dt.is_finite() {
            return Err(SphError::invalid(
                "dt",
                dt,
                "no stability limit applies (no sound speed, viscosity or gravity): give dt explicitly",
            ));
        }
        system.check(0.0, 0, &state)?;
        let last_good = state.clone();
        Ok(Self { system, integrator, state, time: 0.0, step: 0, dt, adaptive, last_good })
    }

    /// One step of `dt`. On a bad state the state is rolled back to the
    /// last good one and the error returned.
    pub fn advance(&mut self) -> Result<()> {
        self.advance_at_most(f64::INFINITY)
    }

    /// One step of `min(dt, max_dt)`: [`Simulation::run_until`] clips the
    /// last step so that the run ends at `t_end`. `dt` itself is left as
    /// the stability-limited step.
    fn advance_at_most(&mut self, max_dt: f64) -> Result<()> {
        if self.adaptive {
            let (max, _) = self.system.time_step_limits(self.time, &self.state).min();
            if max.is_finite() && max > 0.0 {
                self.dt = max;
            }
        }
        let dt = self.dt.min(max_dt);
        self.last_good.assign(&self.state);
        self.system.step = self.step + 1;
        let t = self.time;
        let result = self
            .integrator
            .step(&mut self.system, t, dt, &mut self.state)
            .and_then(|_| self.system.check(t + dt, self.step + 1, &self.state));
        match result {
            Ok(()) => {
                self.step += 1;
                self.time = t + dt;
                Ok(())
            }
            Err(e) => {
                self.state.assign(&self.last_good);
                self.integrator.reset();
                let e = match e {
                    SphError::Unstable { particle, quantity, value, .. } => {
                        SphError::Unstable { time: t + dt, step: self.step + 1, particle, quantity, value }
                    }
                    other => other,
                };
                Err(e)
            }
        }
    }

    /// Advance to `t_end`, calling `output` at the start, every
    /// `output_every` seconds of simulated time, and at the end. The last
    /// step is shortened to end at `t_end`. If a step fails, `output` gets
    /// the last good state (`OutputReason::LastGood`) and the step's error
    /// is returned.
    pub fn run_until(
        &mut self,
        t_end: f64,
        output_every: f64,
        output: impl FnMut(&mut Self, OutputReason) -> Result<()>,
    ) -> Result<()> {
        self.run_until_or_stop(t_end, output_every, || None, output)
    }

    /// [`Simulation::run_until`] that asks `stop` after every step: when it
    /// answers with a reason, `output` gets the current state
    /// (`OutputReason::Interrupted`) and [`SphError::Interrupted`] with
    /// that reason is returned. `stop` is how a signal handler ends a run
    /// cleanly between two steps.
    pub fn run_until_or_stop(
        &mut self,
        t_end: f64,
        output_every: f64,
        stop: impl Fn() -> Option<String>,
        mut output: impl FnMut(&mut Self, OutputReason) -> Result<()>,
    ) -> Result<()> {
        require_positive("output_every", output_every)?;
        require_positive("t_end", t_end)?;
        output(self, OutputReason::Initial)?;
        // the next multiple of output_every after the start, as after every
        // output below (a run resumed at an output time keeps the schedule)
        let mut next_output = ((self.time / output_every + 1e-9).floor() + 1.0) * output_every;
        // round-off allowance on the times; a step larger than t_end (a
        // weak limit) must not make it swallow the whole run
        let eps = 1e-9 * self.dt.min(t_end).min(output_every);
        while self.time < t_end - eps {
            // a last step within round-off of dt is taken whole
            let remaining = t_end - self.time;
            let max_dt = if remaining < self.dt - eps { remaining } else { f64::INFINITY };
            if let Err(e) = self.advance_at_most(max_dt) {
                output(self, OutputReason::LastGood)?;
                return Err(e);
            }
            if let Some(reason) = stop() {
                output(self, OutputReason::Interrupted)?;
                return Err(SphError::Interrupted { time: self.time, step: self.step, reason });
            }
            if self.time >= next_output - eps && self.time < t_end - eps {
                output(self, OutputReason::Scheduled)?;
                next_output = ((self.time / output_every + 1e-9).floor() + 1.0) * output_every;
            }
        }
        output(self, OutputReason::Final)
    }

    /// Refresh densities and pressures of all particles for the current
    /// state (for output).
    pub fn refresh(&mut self) -> Result<&Particles<D>> {
        self.system.refresh(self.time, self.dt, &self.state)?;
        Ok(self.system.particles())
    }
}
