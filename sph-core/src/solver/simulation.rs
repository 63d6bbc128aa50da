//! The simulation loop: a system, its integrator and its state, stepped
//! with the time step from the stability limits, rolled back to the last
//! good state when a step goes bad.

use super::{SphState, SphSystem};
use crate::integrate::{DynamicalSystem, Integrator, OdeState};
use crate::{require_positive, Boundary, EquationOfState, Kernel, Particles, Result, SphError, Vector};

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

/// A fluid particle taken out of a run ([`crate::OutOfBounds::Remove`]):
/// where and when it left, and the mass that left with it.
#[derive(Debug, Clone, PartialEq)]
pub struct Removed<const D: usize> {
    /// Simulated time at the end of the step it left in (s).
    pub time: f64,
    /// That step.
    pub step: u64,
    /// Its index in the initial state.
    pub id: usize,
    /// Its position then (outside the bounds).
    pub pos: Vector<D>,
    /// Its velocity then.
    pub vel: Vector<D>,
    /// Its mass.
    pub mass: f64,
}

/// What a run carries from one step into the next besides its state, the
/// pressure model's carried values and the particles taken out: the
/// integrator's stored rate (with the time it was evaluated at), what
/// the neighbour lists were built from, and the drift's shift that the
/// last incompressible solve predicted. A checkpoint saves it
/// ([`Simulation::continuation`]) and a resumed run takes it back
/// ([`Simulation::resume_with`]), so that a checkpoint changes nothing in
/// the run that writes it, and the output interval (which sets the
/// checkpoints) does not change the trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Continuation<const D: usize> {
    /// The integrator's stored rate and its time ([`Integrator::stored_rate`]).
    pub rate: Option<(f64, SphState<D>)>,
    /// Every particle's position at the last neighbour search (empty: no
    /// list is valid) ([`SphSystem::neighbour_reference`]).
    pub neighbour_pos: Vec<Vector<D>>,
    /// The boundary's sources at that search.
    pub neighbour_source: Vec<u32>,
    /// The drift's shift the last pressure solve predicted (empty: none)
    /// ([`SphSystem::drift_shift`]).
    pub shift: Vec<Vector<D>>,
    /// The time step of the last step taken (0: none yet): shorter than
    /// `Simulation::dt` within the last steps of a run (they share the
    /// time left), and the step its last evaluation saw (an incompressible
    /// scheme's pressure depends on it).
    pub step_dt: f64,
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
    /// The particles taken out so far, in the order they left (by index
    /// within a step).
    pub removed: Vec<Removed<D>>,
    /// The initial index of each fluid row of the state.
    ids: Vec<usize>,
    last_good: SphState<D>,
    /// The time step of the last step taken (0: none yet).
    step_dt: f64,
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
    ///
    /// The start goes through the guard ([`SphSystem::check`]); under
    /// summation density it is evaluated first, so that its summed
    /// densities are checked too.
    pub fn new(
        mut system: SphSystem<D, K, E, B>,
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
        if let Some(&i) = system.outside(&state).first() {
            return Err(SphError::invalid(
                format!("position of fluid particle {i}"),
                format!("{:?}", state.pos[i].as_slice()),
                "starts outside the bounds",
            ));
        }
        if system.guard_reads_summed_density() {
            // the guard reads summed densities from the last evaluation,
            // and the start has had none: evaluate it, so that a start
            // whose sums are already over the limit stops here rather than
            // running on if the first step happens to even them out
            system.refresh(0.0, dt, &state)?;
            system.check(0.0, 0, &state)?;
        }
        let last_good = state.clone();
        let ids = (0..state.pos.len()).collect();
        Ok(Self {
            system,
            integrator,
            state,
            time: 0.0,
            step: 0,
            dt,
            adaptive,
            removed: Vec::new(),
            ids,
            last_good,
            step_dt: 0.0,
        })
    }

    /// The initial index of each fluid row of the state (the identity
    /// until particles are taken out).
    pub fn ids(&self) -> &[usize] {
        &self.ids
    }

    /// Under [`crate::OutOfBounds::Remove`], take the fluid particles
    /// outside the bounds out of the system and the state, recording each
    /// in [`Simulation::removed`]. Past the limit, the first particle over
    /// it is the guard's error and nothing is taken out; so is the last of
    /// the fluid leaving.
    fn take_out_of_bounds(&mut self, t: f64, step: u64) -> Result<()> {
        let crate::OutOfBounds::Remove { limit } = self.system.config.out_of_bounds else {
            return Ok(());
        };
        let out = self.system.outside(&self.state);
        if out.is_empty() {
            return Ok(());
        }
        if out.len() == self.ids.len() {
            return Err(SphError::Unstable {
                time: t,
                step,
                particle: self.ids[out[0]],
                quantity: "position outside the domain",
                value: format!(
                    "{:?} (every fluid particle left the bounds)",
                    self.state.pos[out[0]].as_slice()
                ),
            });
        }
        if let Some(limit) = limit {
            if self.removed.len() + out.len() > limit {
                let i = out[limit.saturating_sub(self.removed.len())];
                let (lo, hi) = self.system.config.bounds.as_ref().expect("a particle outside has bounds");
                return Err(SphError::Unstable {
                    time: t,
                    step,
                    particle: self.ids[i],
                    quantity: "position outside the domain",
                    value: format!(
                        "{:?} (bounds {:?} to {:?}; {} particles out of the run, the limit)",
                        self.state.pos[i].as_slice(),
                        lo.as_slice(),
                        hi.as_slice(),
                        self.removed.len()
                    ),
                });
            }
        }
        for &i in &out {
            self.removed.push(Removed {
                time: t,
                step,
                id: self.ids[i],
                pos: self.state.pos[i],
                vel: self.state.vel[i],
                mass: self.system.fluid_mass()[i],
            });
        }
        self.drop_rows(&out);
        Ok(())
    }

    /// Remove the fluid rows `rows` (ascending) from the system, the state
    /// and the ids, and let the integrator start afresh.
    fn drop_rows(&mut self, rows: &[usize]) {
        let mut k = 0;
        self.ids.retain(|_| {
            let keep = rows.binary_search(&k).is_err();
            k += 1;
            keep
        });
        self.system.remove_fluid(&mut self.state, rows);
        self.integrator.reset();
    }

    /// Take out of a run just set up the particles that a run resumed from
    /// a checkpoint had taken out (`removed`, as [`Simulation::removed`]
    /// recorded them), so that its state fits; the state itself is then
    /// the checkpoint's. Refused for an id that is not in the state.
    pub fn restore_removed(&mut self, removed: Vec<Removed<D>>) -> Result<()> {
        let mut rows = Vec::with_capacity(removed.len());
        for r in &removed {
            match self.ids.binary_search(&r.id) {
                Ok(i) => rows.push(i),
                Err(_) => {
                    return Err(SphError::invalid("removed.id", r.id, "is no fluid particle of this run"))
                }
            }
        }
        rows.sort_unstable();
        rows.dedup();
        if rows.len() != removed.len() {
            return Err(SphError::invalid("removed", removed.len(), "names a particle twice"));
        }
        self.drop_rows(&rows);
        self.last_good = self.state.clone();
        self.removed.extend(removed);
        Ok(())
    }

    /// One step of `dt`. On a bad state the state is rolled back to the
    /// last good one and the error returned.
    pub fn advance(&mut self) -> Result<()> {
        self.advance_toward(f64::INFINITY)
    }

    /// One step of the stability-limited `dt`, or shorter where `remaining`
    /// seconds are left to the end of the run (see [`step_toward`]). `dt`
    /// itself is left as the stability-limited step.
    fn advance_toward(&mut self, remaining: f64) -> Result<()> {
        if self.adaptive {
            let (max, _) = self.system.time_step_limits(self.time, &self.state).min();
            if max.is_finite() && max > 0.0 {
                self.dt = max;
            }
        }
        let dt = step_toward(self.dt, remaining);
        self.last_good.assign(&self.state);
        self.system.step = self.step + 1;
        let t = self.time;
        let result = self
            .integrator
            .step(&mut self.system, t, dt, &mut self.state)
            .and_then(|_| self.system.check(t + dt, self.step + 1, &self.state))
            .and_then(|_| self.take_out_of_bounds(t + dt, self.step + 1));
        match result {
            Ok(()) => {
                self.step += 1;
                self.time = t + dt;
                self.step_dt = dt;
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
    /// (up to four) steps share the time left to `t_end` evenly, so that
    /// none is a sliver. If a step fails, `output` gets the last good state
    /// (`OutputReason::LastGood`) and the step's error is returned.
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
            if let Err(e) = self.advance_toward(t_end - self.time) {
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

    /// What this run carries into its next step (see [`Continuation`]).
    pub fn continuation(&self) -> Continuation<D> {
        let (pos, source) = self.system.neighbour_reference();
        Continuation {
            rate: self.integrator.stored_rate().map(|(t, r)| (t, r.clone())),
            neighbour_pos: pos.to_vec(),
            neighbour_source: source.to_vec(),
            shift: self.system.drift_shift().to_vec(),
            step_dt: self.step_dt,
        }
    }

    /// Go on from a checkpoint: `state`, `time`, `step` and `dt` already
    /// set to the checkpoint's, `continuation` and the pressure model's
    /// `carried` values as the run that wrote it had them. The neighbour
    /// lists are built again from their reference; the evaluation that
    /// ended the last step, and the output's refresh after it, are done
    /// again at the same state, for the lists and the particle arrays
    /// that the next step reads before it evaluates; then the pressure
    /// model takes back its carried values (which that evaluation's solve
    /// changed), the system the drift's shift (which that evaluation
    /// computed from the state's velocities, not the half-step ones of the
    /// run's) and the integrator its stored rate. So the next step starts
    /// from what the run left alone had.
    pub fn resume_with(&mut self, continuation: Continuation<D>, carried: &[f64]) -> Result<()> {
        let Continuation { rate, neighbour_pos, neighbour_source, shift, step_dt } = continuation;
        self.system.restore_neighbour_reference(neighbour_pos, neighbour_source)?;
        let mut r = self.state.zeros_like();
        // the last step's own dt: a step that shared the time left to the
        // end was shorter than `dt`
        self.step_dt = step_dt;
        let dt = if step_dt > 0.0 { step_dt } else { self.dt };
        self.system.kick_rate(self.time, dt, &self.state, &mut r)?;
        self.system.refresh(self.time, self.dt, &self.state)?;
        self.system.eos.restore_carried(carried);
        self.system.restore_drift_shift(shift);
        match rate {
            Some((t, rate)) => self.integrator.restore_rate(t, &rate),
            None => self.integrator.reset(),
        }
        Ok(())
    }

    /// Refresh densities and pressures of all particles for the current
    /// state (for output).
    pub fn refresh(&mut self) -> Result<&Particles<D>> {
        self.system.refresh(self.time, self.dt, &self.state)?;
        Ok(self.system.particles())
    }
}

/// How many of the last steps share the time left to the end of a run.
const SHARED_LAST_STEPS: f64 = 4.0;

/// The step to take at stability limit `dt` with `remaining` seconds left to
/// the end of the run (`INFINITY`: no end in sight). Within
/// [`SHARED_LAST_STEPS`] steps of the end, the `n = ceil(remaining / dt)`
/// steps left each take `remaining / n`, so the run lands on its end with
/// every step at least 3/4 of the limit (a constant limit; within round-off
/// of it, the limit itself). A sliver of a last step would be harmless
/// under a weakly compressible EOS, but an incompressible scheme's pressure
/// is a function of the step (its density-invariant source goes as
/// `1 / dt^2`), so a sliver would spoil the final state's pressure.
fn step_toward(dt: f64, remaining: f64) -> f64 {
    let n = (remaining / dt - 1e-9).ceil().max(1.0);
    if n > SHARED_LAST_STEPS {
        return dt;
    }
    let even = remaining / n;
    if even >= dt * (1.0 - 1e-9) {
        dt
    } else {
        even
    }
}

#[cfg(test)]
mod tests {
    use super::step_toward;

    /// Takes steps from `t` to `t_end` at a constant limit `dt`.
    fn steps(dt: f64, t_end: f64) -> Vec<f64> {
        let (mut t, mut out) = (0.0, Vec::new());
        while t < t_end - 1e-9 * dt {
            let s = step_toward(dt, t_end - t);
            out.push(s);
            t += s;
        }
        out
    }

    #[test]
    fn the_last_steps_share_the_time_left_without_a_sliver() {
        for (dt, t_end) in [(1.0, 10.01), (1.0, 10.5), (1.0, 10.99), (0.3, 1.0), (1e-3, 0.6773), (1.0, 0.2)] {
            let s = steps(dt, t_end);
            let total: f64 = s.iter().sum();
            assert!((total - t_end).abs() <= 1e-9 * t_end, "{dt} to {t_end}: ends at {total}");
            assert_eq!(s.len() as f64, (t_end / dt).ceil(), "{dt} to {t_end}: {} steps", s.len());
            assert!(s.iter().all(|&x| x <= dt), "{dt} to {t_end}: a step over the limit");
            let shortest = s.iter().cloned().fold(f64::INFINITY, f64::min);
            if t_end > 4.0 * dt {
                assert!(shortest >= 0.75 * dt, "{dt} to {t_end}: step {shortest}");
            }
        }
    }

    #[test]
    fn whole_steps_stay_whole() {
        // t_end a multiple of dt (up to round-off): every step is dt itself
        for (dt, n) in [(0.1, 10), (5e-4, 4000), (1.0 / 3.0, 7)] {
            let s = steps(dt, dt * n as f64);
            assert_eq!(s.len(), n);
            assert!(s.iter().all(|&x| x == dt), "{dt} x {n}");
        }
    }
}
