//! The generic run: build the solver from a [`Setup`], advance it, hand
//! each output time to the case's [`Observer`], write diagnostics, VTK and
//! CSV snapshots, and show a progress bar.

use std::io::IsTerminal;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use sph_boundary::{build_boundary, BoundaryContext, WallGeometry};
use sph_core::{
    methods, Boundary, DensityDiffusion, EquationOfState, Kernel, OutputReason, ParticleKind, Particles,
    PressureGradient, Regularisation, Result, Simulation, SphConfig, SphError, SphState, SphSystem, Vector,
    Viscosity,
};
use sph_eos::{AnyEos, EosContext};
use sph_integrate::AnyIntegrator;
use sph_kernels::{with_kernel, KernelVisitor};

use crate::checkpoint;
use crate::output::{num, Csv, CsvLog, Manifest, Summary};
use crate::scene::Scene;
use crate::vtk::VtkSeries;

/// Everything a case hands to the runner.
pub struct Setup<const D: usize> {
    /// Initial fluid positions.
    pub pos: Vec<Vector<D>>,
    /// Initial fluid velocities.
    pub vel: Vec<Vector<D>>,
    /// Initial fluid densities.
    pub rho: Vec<f64>,
    /// Initial density of a wall particle at a position.
    pub wall_rho: Box<dyn Fn(&Vector<D>) -> f64>,
    /// Mass of each fluid particle.
    pub mass: f64,
    /// The wall model.
    pub boundary: Box<dyn Boundary<D>>,
    /// Terms and parameters.
    pub config: SphConfig<D>,
    /// Equation of state.
    pub eos: AnyEos,
    /// The files the build read besides the scene (keyframe CSVs, masks,
    /// contours): a checkpoint records a digest of each, and a resume
    /// whose files differ is refused.
    pub inputs: Vec<std::path::PathBuf>,
}

/// A case's view of the run: its diagnostics columns and snapshot hooks.
pub trait Observer<const D: usize> {
    /// Names of the diagnostics columns after `step,time`.
    fn columns(&self) -> Vec<String>;
    /// One diagnostics row at time `t`; `particles` holds fluid (the first
    /// `n_fluid`), walls and ghosts with density and pressure.
    fn row(&mut self, t: f64, particles: &Particles<D>, n_fluid: usize) -> Vec<f64>;
    /// Called at each snapshot time (for snapshot plots); default nothing.
    fn snapshot(&mut self, _t: f64, _particles: &Particles<D>, _n_fluid: usize) {}
    /// What the observer carries from row to row that its later rows or
    /// the case's metrics depend on, for a checkpoint; default none. A
    /// number the rows depend on is saved as its bits (`f64::to_bits`).
    fn save(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
    /// Take back what [`Observer::save`] gave, in a resumed run.
    fn restore(&mut self, _saved: &serde_json::Value) -> Result<()> {
        Ok(())
    }
    /// The fluid particles taken out of the run so far (they left the
    /// bounds, see `numerics.max_particles_out`), in the order they left,
    /// told before each row: a case that counts particles outside its
    /// walls counts these too. Default: ignored.
    fn taken_out(&mut self, _removed: &[sph_core::Removed<D>]) {}
}

/// Options that do not change the physics.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// No progress bar.
    pub quiet: bool,
    /// Asked after every step: once set, the run writes a last snapshot
    /// and its summary and returns [`SphError::Interrupted`].
    pub stop: Option<StopSignal>,
    /// Replace an output folder's files even where the rule of
    /// [`crate::output::Manifest`] refuses (`--overwrite`; `cargo xtask`
    /// sets it for the folders under its own output folder).
    pub overwrite: bool,
    /// Go on from the output folder's checkpoint (`--resume`).
    pub resume: bool,
    /// Called after every step of the time loop, before the output of that
    /// time (if any): between two calls with no output between them, only
    /// the step itself ran. For tools that look at a step alone (the test
    /// that a step allocates nothing).
    pub after_step: Option<StepHook>,
}

impl RunOptions {
    /// No progress bar, no stop signal: for runs inside tests and tools.
    pub fn quiet() -> Self {
        Self { quiet: true, stop: None, overwrite: false, resume: false, after_step: None }
    }
}

/// A function [`RunOptions::after_step`] calls after every step.
#[derive(Clone)]
pub struct StepHook(pub Arc<dyn Fn() + Send + Sync>);

impl std::fmt::Debug for StepHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("StepHook")
    }
}

/// A request to end a run between two steps, holding the number of the
/// signal that asked (0: none). [`StopSignal::install`] ties it to SIGINT
/// and SIGTERM; [`StopSignal::request`] sets it by hand.
#[derive(Debug, Clone)]
pub struct StopSignal {
    signal: Arc<AtomicUsize>,
    /// Whether the next signal ends the process at once: outside the time
    /// loop (in set-up, which does not ask), and after a first signal.
    immediate: Arc<AtomicBool>,
}

impl Default for StopSignal {
    fn default() -> Self {
        Self { signal: Arc::default(), immediate: Arc::new(AtomicBool::new(true)) }
    }
}

impl StopSignal {
    /// Catch SIGINT and SIGTERM. In the time loop the first one sets the
    /// request, so the run ends after its current step with its outputs
    /// written; outside it (set-up, the case's plots after the loop), or
    /// at a second signal, the process ends at once with status 128 + the
    /// signal's number, leaving only whole files (each is written under a
    /// temporary name and renamed).
    pub fn install() -> Result<Self> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let stop = Self::default();
        let register = || -> std::io::Result<()> {
            for sig in [SIGINT, SIGTERM] {
                // the shutdown goes first, so that it sees `immediate` as
                // it was before this signal
                signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, stop.immediate.clone())?;
                signal_hook::flag::register(sig, stop.immediate.clone())?;
                signal_hook::flag::register_usize(sig, stop.signal.clone(), sig as usize)?;
            }
            Ok(())
        };
        register().map_err(|e| SphError::io("signal handlers", e))?;
        Ok(stop)
    }

    /// Let the next signal end the run between steps (`true`, in the time
    /// loop) or end the process at once (`false`). A signal already
    /// received keeps the process in the immediate mode.
    fn set_graceful(&self, graceful: bool) {
        if self.requested().is_none() {
            self.immediate.store(!graceful, Ordering::SeqCst);
        }
    }

    /// Ask for the stop, as signal `signal` would.
    pub fn request(&self, signal: i32) {
        self.signal.store(signal.max(1) as usize, Ordering::SeqCst);
    }

    /// The signal that asked for the stop, if one did.
    pub fn requested(&self) -> Option<i32> {
        match self.signal.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s as i32),
        }
    }

    /// The conventional exit status of a process ended by `signal`: 128 +
    /// its number (130 for SIGINT, 143 for SIGTERM).
    pub fn exit_status(signal: i32) -> u8 {
        (128 + signal).clamp(0, 255) as u8
    }

    /// The signal's name (`SIGINT`), or its number.
    pub fn signal_name(signal: i32) -> String {
        signal_hook::low_level::signal_name(signal)
            .map(String::from)
            .unwrap_or_else(|| format!("signal {signal}"))
    }
}

/// What a run produced.
#[derive(Debug)]
pub struct RunOutput {
    /// Diagnostics columns (after step, time).
    pub columns: Vec<String>,
    /// Rows: step, time, values.
    pub rows: Vec<(u64, f64, Vec<f64>)>,
    /// Steps taken.
    pub steps: u64,
    /// The time step.
    pub dt: f64,
    /// Wall-clock seconds of the time loop.
    pub wall_time_s: f64,
    /// Median over the stretches between outputs of the wall-clock seconds
    /// per step (outputs excluded): a step cost that brief interruptions of
    /// the machine do not move (NaN with no full stretch).
    pub step_time_median_s: f64,
    /// Wall-clock seconds per step over the whole run, outputs excluded.
    pub step_time_mean_s: f64,
    /// The least of the stretches' seconds per step: the step cost with
    /// the machine at its least disturbed (NaN with no full stretch).
    pub step_time_min_s: f64,
    /// Fluid and boundary particle count at the end.
    pub particles: usize,
    /// Neighbour pairs in the last evaluation.
    pub pairs: usize,
    /// Solver counters and phase timings.
    pub stats: sph_core::solver::EvalStats,
    /// Files written, relative to the output folder.
    pub files: Vec<String>,
    /// The error that stopped the run, if any (outputs were written first).
    pub error: Option<SphError>,
    /// Fluid particles taken out of the run (they left the bounds).
    pub particles_out: usize,
    /// Their mass (kg, or kg/m per unit depth in 2D).
    pub mass_out: f64,
}

impl RunOutput {
    /// The values of one column over time.
    pub fn column(&self, name: &str) -> Vec<(f64, f64)> {
        let k = self.columns.iter().position(|c| c == name).expect("known column");
        self.rows.iter().map(|(_, t, v)| (*t, v[k])).collect()
    }
}

/// The equation of state named in the scene (`c0` given by the case; the
/// incompressible schemes take `c0 / 10` as their reference speed, the
/// case's flow-speed scale).
pub fn make_eos(scene: &Scene, c0: f64) -> Result<AnyEos> {
    let m = scene.methods.resolve()?;
    AnyEos::from_params(&m.eos, &EosContext { rho0: scene.numerics.rho0, c0 })
}

/// The scene's `numerics.c0`, or else the case's default `derived` from
/// gravity by the formula `how` (for the message): a default that is not
/// finite and positive (no gravity to set the speed scale) is an error
/// naming `numerics.gravity`, not `c0`.
pub fn sound_speed_from_gravity(scene: &Scene, derived: f64, how: &str) -> Result<f64> {
    if let Some(c0) = scene.numerics.c0 {
        return Ok(c0);
    }
    if derived.is_finite() && derived > 0.0 {
        return Ok(derived);
    }
    Err(SphError::invalid(
        "numerics.gravity",
        scene.numerics.gravity,
        format!(
            "the `{}` default sound speed c0 = {how} is {derived:.3e} with it; give numerics.c0 to run it",
            scene.case
        ),
    ))
}

/// The solver configuration from the scene's methods.
pub fn make_config<const D: usize>(scene: &Scene) -> Result<SphConfig<D>> {
    let m = scene.methods.resolve()?;
    let mut cfg = SphConfig::new(scene.h());
    cfg.gravity[D - 1] = -scene.numerics.gravity;
    cfg.density = methods::density(&m.density)?;
    cfg.viscosity = Viscosity::from_params(&m.viscosity)?;
    cfg.viscous_solve = sph_core::viscosity::ViscousSolve::from_params(&m.viscosity)?;
    cfg.density_diffusion = DensityDiffusion::from_params(&m.density_diffusion)?;
    cfg.regularisation = Regularisation::from_params(&m.regularisation)?;
    cfg.pressure_gradient = m.pressure_gradient.as_ref().map(methods::pressure_gradient).transpose()?;
    cfg.max_density_error = scene.numerics.max_density_error;
    cfg.neighbour_skin = scene.numerics.neighbour_skin;
    cfg.out_of_bounds = sph_core::OutOfBounds::Remove { limit: scene.numerics.max_particles_out };
    cfg.validate()?;
    Ok(cfg)
}

/// Refuse, in a case with a free surface (`case` names it in the
/// message), the formulations that only hold in confined flows:
/// - the transport-velocity formulation. Its background pressure acts
///   through a truncated sum at the surface and pulls particles out of the
///   fluid: the default dam break under it has its front 29 % off Martin &
///   Moyce at T = 3. The free-surface regulariser is `delta_plus_shifting`
///   (a shifting-based transport velocity with a free-surface treatment).
/// - the corrected difference pressure gradient. A surface particle that
///   dilates takes a lower pressure, and `p_j - p_i` then pushes it out
///   harder (the symmetric form's `p_i + p_j` pushes it less): the still
///   tank, the dam break and the swallowing case each stop within 110
///   steps with a dilated surface particle.
pub fn refuse_confined_only_at_free_surface<const D: usize>(cfg: &SphConfig<D>, case: &str) -> Result<()> {
    if cfg.regularisation.transport_velocity.is_some() {
        return Err(SphError::invalid(
            "methods.regularisation",
            "transport_velocity",
            format!(
                "the transport-velocity formulation is for confined flows, and `{case}` has a free surface; \
                 use delta_plus_shifting, its free-surface counterpart"
            ),
        ));
    }
    if cfg.pressure_gradient == Some(PressureGradient::CorrectedDifference) {
        return Err(SphError::invalid(
            "methods.pressure_gradient",
            "difference",
            format!(
                "the corrected difference gradient is for confined flows, and `{case}` has a free surface, \
                 where it pushes a dilated surface particle out of the fluid; use symmetric"
            ),
        ));
    }
    Ok(())
}

/// The wall model named in the scene, around `walls`. `support` is the
/// kernel support; `lj_default` the Lennard-Jones strength when the scene
/// gives none.
pub fn make_boundary<const D: usize>(
    scene: &Scene,
    walls: &dyn WallGeometry<D>,
    mass: f64,
    support: f64,
    lj_default: f64,
) -> Result<Box<dyn Boundary<D>>> {
    let m = scene.methods.resolve()?;
    let ctx = BoundaryContext { dx: scene.numerics.dx, mass, support, lj_strength: lj_default };
    build_boundary(&m.boundary, walls, &ctx)
}

/// The kinematic viscosity of a scene whose case needs the laminar model
/// (an error naming `methods.viscosity` otherwise).
pub fn laminar_nu(scene: &Scene, why: &str) -> Result<f64> {
    let m = scene.methods.resolve()?;
    Viscosity::from_params(&m.viscosity)?
        .kinematic_viscosity()
        .ok_or_else(|| SphError::invalid("methods.viscosity", format!("\"{}\"", m.viscosity.spec.name), why))
}

/// Particle mass for the scene's density mode: `rho0 dx^D` with continuity;
/// with summation, `rho0 / sum_j W_ij` on the initial lattice, so that a
/// particle with a full kernel support starts at `rho0`.
pub fn lattice_mass<const D: usize, K: Kernel<D>>(k: &K, scene: &Scene) -> f64 {
    let dx = scene.numerics.dx;
    let rho0 = scene.numerics.rho0;
    if scene.methods.density.name != sph_core::methods::DENSITY_SUMMATION.name {
        return rho0 * dx.powi(D as i32);
    }
    let h = scene.h();
    let m = (k.support(h) / dx).ceil() as i64 + 1;
    let side = (2 * m + 1) as usize;
    let mut s = 0.0;
    for idx in 0..side.pow(D as u32) {
        let mut rem = idx;
        let mut x = Vector::<D>::zeros();
        for a in 0..D {
            x[a] = ((rem % side) as i64 - m) as f64 * dx;
            rem /= side;
        }
        s += k.w(x.norm(), h);
    }
    rho0 / s
}

/// Kernel-independent run entry: looks the kernel up by name.
pub fn run_scene<const D: usize>(
    scene: &Scene,
    setup: impl FnOnce(&dyn KernelInfo<D>) -> Result<Setup<D>>,
    observer: &mut dyn Observer<D>,
    out: &Path,
    opts: &RunOptions,
) -> Result<RunOutput> {
    struct Visit<'a, const D: usize, F> {
        scene: &'a Scene,
        setup: F,
        observer: &'a mut dyn Observer<D>,
        out: &'a Path,
        opts: &'a RunOptions,
    }
    impl<const D: usize, F: FnOnce(&dyn KernelInfo<D>) -> Result<Setup<D>>> KernelVisitor<D> for Visit<'_, D, F> {
        type Output = Result<RunOutput>;
        fn visit<K: Kernel<D>>(self, k: K) -> Result<RunOutput> {
            let setup = (self.setup)(&KernelRef(&k, self.scene))?;
            run_with_kernel(k, self.scene, setup, self.observer, self.out, self.opts)
        }
    }
    with_kernel::<D, _>(&scene.methods.kernel.name, Visit { scene, setup, observer, out, opts })?
}

/// What a case's setup may ask of the chosen kernel.
pub trait KernelInfo<const D: usize> {
    /// Support radius `kappa h`.
    fn support(&self) -> f64;
    /// Particle mass for the scene's density mode ([`lattice_mass`]).
    fn mass(&self) -> f64;
    /// Relax `pos` with this kernel at the scene's smoothing length
    /// ([`crate::cases::packing::relax`]).
    fn relax(&self, domain: &sph_core::Domain<D>, pos: &mut [Vector<D>], iterations: usize) -> Result<()>;
}

struct KernelRef<'a, K>(&'a K, &'a Scene);

impl<const D: usize, K: Kernel<D>> KernelInfo<D> for KernelRef<'_, K> {
    fn support(&self) -> f64 {
        self.0.support(self.1.h())
    }
    fn mass(&self) -> f64 {
        lattice_mass::<D, K>(self.0, self.1)
    }
    fn relax(&self, domain: &sph_core::Domain<D>, pos: &mut [Vector<D>], iterations: usize) -> Result<()> {
        crate::cases::packing::relax(self.0, self.1.h(), self.1.numerics.dx, domain, pos, iterations)
    }
}

/// Cap on particles per run, so a mistyped dx gives an error, not an
/// out-of-memory hang.
pub const MAX_PARTICLES: usize = 20_000_000;

/// Number of lattice sites `length / dx` along each axis and their product,
/// refused (naming `numerics.dx`) above [`MAX_PARTICLES`].
pub fn lattice_counts<const D: usize>(lengths: [f64; D], dx: f64) -> Result<([usize; D], usize)> {
    let mut counts = [0usize; D];
    let mut total: f64 = 1.0;
    for k in 0..D {
        let c = (lengths[k] / dx).round();
        total *= c.max(0.0);
        if !(c.is_finite() && total <= MAX_PARTICLES as f64) {
            return Err(SphError::invalid(
                "numerics.dx",
                dx,
                format!("gives more than {MAX_PARTICLES} particles for lengths {lengths:?}"),
            ));
        }
        counts[k] = c as usize;
    }
    Ok((counts, total as usize))
}

fn run_with_kernel<const D: usize, K: Kernel<D>>(
    kernel: K,
    scene: &Scene,
    setup: Setup<D>,
    observer: &mut dyn Observer<D>,
    out: &Path,
    opts: &RunOptions,
) -> Result<RunOutput> {
    let n = setup.pos.len();
    if n == 0 {
        return Err(SphError::InvalidGeometry("the scene has no fluid particles (empty geometry)".into()));
    }
    if n + setup.boundary.n_wall_particles() > MAX_PARTICLES {
        return Err(SphError::invalid(
            "numerics.dx",
            scene.numerics.dx,
            format!(
                "gives {} particles, more than the {MAX_PARTICLES} this build allows",
                n + setup.boundary.n_wall_particles()
            ),
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| SphError::io(out, e))?;
    let nw = setup.boundary.n_wall_particles();
    let inputs = checkpoint::digests(&setup.inputs)?;
    let system = SphSystem::new(kernel, setup.eos, setup.boundary, setup.config, vec![setup.mass; n])?;
    let mut state: SphState<D> = system.initial_state(setup.pos, setup.vel)?;
    state.rho[..n].copy_from_slice(&setup.rho);
    let integrator = AnyIntegrator::by_name(&scene.methods.integrator.name)?;
    let mut sim = Simulation::new(system, integrator, state, scene.numerics.dt)?;
    {
        let parts = sim.refresh()?;
        let walls: Vec<f64> = parts.pos[n..n + nw].iter().map(|x| (setup.wall_rho)(x)).collect();
        sim.state.rho[n..].copy_from_slice(&walls);
    }
    let scene_json = scene.to_json();
    let resumed = if opts.resume {
        let (h, state, continuation) = checkpoint::read::<D>(out, &scene_json)?;
        checkpoint::same_inputs(out, &h, &inputs)?;
        sim.restore_removed(checkpoint::removed_from(&h)?)?;
        if state.pos.len() != sim.state.pos.len() || state.rho.len() != sim.state.rho.len() {
            return Err(SphError::invalid(
                "--resume",
                out.join(checkpoint::CHECKPOINT).display(),
                "holds another particle count than this scene builds",
            ));
        }
        sim.state = state;
        sim.time = f64::from_bits(h.time_bits);
        sim.step = h.step;
        sim.dt = f64::from_bits(h.dt_bits);
        sim.resume_with(continuation, &h.eos.iter().map(|&b| f64::from_bits(b)).collect::<Vec<_>>())?;
        observer.restore(&h.observer)?;
        Some(h)
    } else {
        None
    };
    let t_end = scene.numerics.t_end;
    let steps_estimate = (t_end - sim.time) / sim.dt;
    let max_steps = scene.numerics.max_steps;
    if steps_estimate > max_steps as f64 {
        return Err(SphError::invalid(
            "numerics.t_end",
            t_end,
            format!(
                "needs {steps_estimate:.2e} steps of dt = {:e} s ({}), more than numerics.max_steps = {max_steps}: \
                 check what sets dt, or raise max_steps to run it",
                sim.dt,
                match scene.numerics.dt {
                    Some(_) => "numerics.dt".to_string(),
                    None => format!("the {} limit", sim.system.time_step_limits(0.0, &sim.state).min().1),
                }
            ),
        ));
    }
    let mut columns = vec!["step".to_string(), "time".to_string()];
    columns.extend(observer.columns());
    // an iterative pressure solve: its mean iterations per solve since the
    // last row
    let iterative = sim.system.eos.last_iterations().is_some();
    if iterative {
        columns.push(PRESSURE_ITERATIONS.into());
    }
    let mut counted = (0u64, 0u64);
    let mut rows = Vec::new();
    let mut files = vec!["diagnostics.csv".to_string()];
    let column_names: Vec<&str> = columns.iter().map(String::as_str).collect();
    let diagnostics_path = out.join("diagnostics.csv");
    let mut vtk = VtkSeries::new(out, "snapshot");
    let mut n_csv = 0usize;
    let mut next_snapshot = 0.0;
    let snapshot_every = scene.numerics.snapshot_every;
    let checkpoint_every = scene.numerics.checkpoint_every.unwrap_or(snapshot_every);
    let mut next_checkpoint = checkpoint_every;
    // particles_out.csv holds this many rows; a resumed run rewrites the
    // file at its first row (the one left may hold rows past the
    // checkpoint)
    let mut removed_written = match &resumed {
        Some(h) if !h.removed.is_empty() || out.join(PARTICLES_OUT).exists() => usize::MAX,
        _ => 0,
    };
    let mut diagnostics = match &resumed {
        None => CsvLog::create(&diagnostics_path, &column_names)?,
        Some(h) => {
            let (log, kept) = CsvLog::resume(&diagnostics_path, &column_names, h.rows)?;
            for cells in kept {
                let bad = || SphError::io(&diagnostics_path, "a row before the checkpoint does not parse");
                let step = cells[0].parse().map_err(|_| bad())?;
                let nums: Vec<f64> =
                    cells[1..].iter().map(|c| c.parse().map_err(|_| bad())).collect::<Result<_>>()?;
                rows.push((step, nums[0], nums[1..].to_vec()));
            }
            vtk.restore(h.vtk.iter().map(|(t, f)| (f64::from_bits(*t), f.clone())).collect());
            files = h.files.clone();
            n_csv = h.n_csv;
            next_snapshot = f64::from_bits(h.next_snapshot_bits);
            next_checkpoint = f64::from_bits(h.next_checkpoint_bits);
            log
        }
    };
    sim.system.reset_stats();
    let start = Instant::now();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let show_bar = !opts.quiet && std::io::stderr().is_terminal();
    // wall time per step of each stretch between outputs (outputs excluded)
    let mut stretch_times = Vec::new();
    let mut last_exit = (sim.step, Instant::now());
    // (seconds, steps) of the stretches between outputs
    let mut stepping = (0.0f64, 0u64);
    let stop = || {
        if let Some(hook) = &opts.after_step {
            (hook.0)();
        }
        let sig = opts.stop.as_ref()?.requested()?;
        Some(format!("stopped by {}", StopSignal::signal_name(sig)))
    };
    if let Some(s) = &opts.stop {
        s.set_graceful(true);
    }
    let result = sim.run_until_or_stop(t_end, scene.numerics.output_every, stop, |sim, reason| {
        let entered = Instant::now();
        let step = sim.step;
        if step > last_exit.0 {
            let secs = (entered - last_exit.1).as_secs_f64();
            stretch_times.push(secs / (step - last_exit.0) as f64);
            stepping = (stepping.0 + secs, stepping.1 + (step - last_exit.0));
        }
        if reason == OutputReason::Initial && resumed.is_some() {
            // the checkpoint's state: its row and snapshot are written
            last_exit = (step, Instant::now());
            return Ok(());
        }
        let t = sim.time;
        let n = sim.system.n_fluid();
        observer.taken_out(&sim.removed);
        if sim.removed.len() != removed_written {
            removed_csv(&sim.removed).write(&out.join(PARTICLES_OUT))?;
            if !files.iter().any(|f| f == PARTICLES_OUT) {
                files.push(PARTICLES_OUT.into());
            }
            removed_written = sim.removed.len();
        }
        // the solves of the steps since the last row (the outputs' own
        // evaluations left out, so that a resumed run counts the same)
        let iterations = iterative.then(|| {
            let st = sim.system.stats();
            let (it, solves) = (st.pressure_iterations - counted.0, st.pressure_solves - counted.1);
            if solves > 0 {
                it as f64 / solves as f64
            } else {
                0.0
            }
        });
        sim.refresh()?;
        let st = sim.system.stats();
        counted = (st.pressure_iterations, st.pressure_solves);
        let parts = sim.system.particles();
        let mut values = observer.row(t, parts, n);
        values.extend(iterations);
        let mut cells = vec![step.to_string(), num(t)];
        cells.extend(values.iter().map(|x| num(*x)));
        diagnostics.row(&cells)?;
        rows.push((step, t, values));
        let snap = t >= next_snapshot - 1e-9 * snapshot_every
            || matches!(reason, OutputReason::Final | OutputReason::LastGood | OutputReason::Interrupted);
        if snap {
            observer.snapshot(t, parts, n);
            if scene.output.vtk {
                files.push(vtk.write(t, parts)?);
                if !files.iter().any(|f| f == "snapshot.pvd") {
                    files.push("snapshot.pvd".into());
                }
            }
            if scene.output.csv_snapshots {
                let name = format!("snapshot_{n_csv:05}.csv");
                particles_csv(parts).write(&out.join(&name))?;
                files.push(name);
                n_csv += 1;
            }
            // the next multiple of snapshot_every after t (no accumulation:
            // a tiny interval cannot stall it)
            next_snapshot = ((t / snapshot_every + 1e-9).floor() + 1.0) * snapshot_every;
        }
        let checkpoint = (reason == OutputReason::Scheduled
            && t >= next_checkpoint - 1e-9 * checkpoint_every)
            || reason == OutputReason::Interrupted;
        if checkpoint {
            next_checkpoint = ((t / checkpoint_every + 1e-9).floor() + 1.0) * checkpoint_every;
            if !files.iter().any(|f| f == checkpoint::CHECKPOINT) {
                files.push(checkpoint::CHECKPOINT.into());
            }
            let continuation = sim.continuation();
            let header = checkpoint::Header {
                format: checkpoint::FORMAT,
                version: env!("CARGO_PKG_VERSION").into(),
                scene: scene_json.clone(),
                dim: D,
                n_fluid: sim.system.n_fluid(),
                n_rho: sim.state.rho.len(),
                time_bits: t.to_bits(),
                step,
                dt_bits: sim.dt.to_bits(),
                rows: rows.len(),
                next_snapshot_bits: next_snapshot.to_bits(),
                next_checkpoint_bits: next_checkpoint.to_bits(),
                n_csv,
                vtk: vtk.entries().iter().map(|(t, f)| (t.to_bits(), f.clone())).collect(),
                files: files.clone(),
                observer: observer.save(),
                eos: sim.system.eos.carried().into_iter().map(f64::to_bits).collect(),
                inputs: inputs.clone(),
                removed: checkpoint::removed_record(&sim.removed),
                continuation: checkpoint::ContinuationShape::of(&continuation),
            };
            checkpoint::write(out, &header, &sim.state, &continuation)?;
        }
        if snap || checkpoint {
            running_summary(scene, out, &files, step, t, start.elapsed().as_secs_f64())?;
        }
        if show_bar && bar.is_none() && start.elapsed() > Duration::from_secs(1) {
            let b = indicatif::ProgressBar::new(1000);
            b.set_style(
                indicatif::ProgressStyle::with_template("{bar:30} {msg} eta {eta}").expect("valid template"),
            );
            bar = Some(b);
        }
        if let Some(b) = &bar {
            let rate = step as f64 / start.elapsed().as_secs_f64().max(1e-9);
            b.set_position((1000.0 * t / t_end).min(1000.0) as u64);
            b.set_message(format!("t = {t:.4} / {t_end} s, {rate:.0} steps/s"));
        }
        last_exit = (step, Instant::now());
        Ok(())
    });
    if let Some(s) = &opts.stop {
        s.set_graceful(false);
    }
    stretch_times.sort_by(f64::total_cmp);
    let step_time_min_s = stretch_times.first().copied().unwrap_or(f64::NAN);
    let step_time_median_s = stretch_times.get(stretch_times.len() / 2).copied().unwrap_or(f64::NAN);
    let step_time_mean_s = if stepping.1 > 0 { stepping.0 / stepping.1 as f64 } else { f64::NAN };
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let wall_time_s = start.elapsed().as_secs_f64();
    let error = match result {
        Ok(()) => None,
        // a run stopped after its first output (by the guard, a failed
        // pressure solve, a signal, the neighbour search) keeps what it
        // wrote and gets its diagnostics and summary; an error before it
        // is a set-up error and returns as it is
        Err(e) if !rows.is_empty() => Some(e),
        Err(e) => return Err(e),
    };
    Ok(RunOutput {
        columns: columns[2..].to_vec(),
        rows,
        steps: sim.step,
        dt: sim.dt,
        wall_time_s,
        step_time_median_s,
        step_time_mean_s,
        step_time_min_s,
        particles: sim.system.particles().len(),
        pairs: sim.system.stats().pairs,
        stats: sim.system.stats(),
        files,
        error,
        particles_out: sim.removed.len(),
        mass_out: sim.removed.iter().map(|r| r.mass).sum(),
    })
}

/// The diagnostics column of an iterative pressure solve
/// (`EquationOfState::last_iterations`): its mean iterations per solve
/// over the steps since the row before (the outputs' own evaluations left
/// out).
pub const PRESSURE_ITERATIONS: &str = "pressure_iterations";

/// The file listing the particles taken out of a run.
pub const PARTICLES_OUT: &str = "particles_out.csv";

/// `particles_out.csv`: `time,step,id,x,y[,z],vx,vy[,vz],mass`, one row per
/// particle taken out, in the order they left (`id`: its index in the
/// initial state).
pub fn removed_csv<const D: usize>(removed: &[sph_core::Removed<D>]) -> Csv {
    let axes = ["x", "y", "z"];
    let mut cols: Vec<String> = ["time", "step", "id"].map(String::from).to_vec();
    cols.extend(axes[..D].iter().map(|s| s.to_string()));
    cols.extend(axes[..D].iter().map(|s| format!("v{s}")));
    cols.push("mass".into());
    let mut csv = Csv::new(&cols.iter().map(String::as_str).collect::<Vec<_>>());
    for r in removed {
        let mut cells = vec![num(r.time), r.step.to_string(), r.id.to_string()];
        cells.extend((0..D).map(|k| num(r.pos[k])));
        cells.extend((0..D).map(|k| num(r.vel[k])));
        cells.push(num(r.mass));
        csv.row(&cells);
    }
    csv
}

/// The `summary.json` a run in progress leaves at each snapshot: status
/// `running`, the steps and time reached, the files so far. The case's
/// own summary replaces it when the run ends.
fn running_summary(scene: &Scene, out: &Path, files: &[String], step: u64, t: f64, wall: f64) -> Result<()> {
    let mut s = Summary::new(&scene.case);
    s.metric("steps", step as f64)?;
    s.metric("t_reached", t)?;
    s.wall_time_s = wall;
    s.files = files.to_vec();
    s.files.push("summary.json".into());
    s.write(out)?;
    Manifest::new(crate::cases::RUN_WRITER, out, &s.files, false).write(out)
}

/// A CSV snapshot: `x,y[,z],vx,vy[,vz],rho,p,kind`.
pub fn particles_csv<const D: usize>(p: &Particles<D>) -> Csv {
    let axes = ["x", "y", "z"];
    let mut cols: Vec<String> = axes[..D].iter().map(|s| s.to_string()).collect();
    cols.extend(axes[..D].iter().map(|s| format!("v{s}")));
    cols.extend(["rho", "p", "kind"].map(String::from));
    let mut csv = Csv::new(&cols.iter().map(String::as_str).collect::<Vec<_>>());
    for i in 0..p.len() {
        let mut cells: Vec<String> = (0..D).map(|k| num(p.pos[i][k])).collect();
        cells.extend((0..D).map(|k| num(p.vel[i][k])));
        cells.push(num(p.rho[i]));
        cells.push(num(p.p[i]));
        cells.push(p.kind[i].code().to_string());
        csv.row(&cells);
    }
    csv
}

/// Common diagnostics of the fluid: total mass, max |rho/rho0 - 1| and
/// kinetic energy (summed in index order).
pub fn fluid_totals<const D: usize>(p: &Particles<D>, n_fluid: usize, rho0: f64) -> (f64, f64, f64) {
    let (mut mass, mut err, mut ke) = (0.0, 0.0f64, 0.0);
    for i in 0..n_fluid {
        debug_assert_eq!(p.kind[i], ParticleKind::Fluid);
        mass += p.mass[i];
        err = err.max((p.rho[i] / rho0 - 1.0).abs());
        ke += 0.5 * p.mass[i] * p.vel[i].norm_squared();
    }
    (mass, err, ke)
}

/// Initial density for hydrostatic balance under a free surface at height
/// `surface`: `rho = eos^-1(rho0 g (surface - y))` (at rest density above it).
pub fn hydrostatic_density<const D: usize>(
    eos: &AnyEos,
    rho0: f64,
    g: f64,
    surface: f64,
    x: &Vector<D>,
) -> f64 {
    density_at_depth(eos, rho0, g, surface - x[D - 1])
}

/// The density of hydrostatic balance `depth` below a free surface,
/// `rho = eos^-1(rho0 g max(depth, 0) + p(rho0))`, or `rho0` where the
/// equation of state has no finite positive inverse there.
pub fn density_at_depth(eos: &AnyEos, rho0: f64, g: f64, depth: f64) -> f64 {
    let rho = eos.density_from_pressure(rho0 * g * depth.max(0.0) + eos.pressure(rho0));
    if rho.is_finite() && rho > 0.0 {
        rho
    } else {
        rho0
    }
}
