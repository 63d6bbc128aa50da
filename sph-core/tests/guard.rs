//! The time-step refusal and the stability guard.

use sph_boundary::{FixedLayers, TankBox};
use sph_core::regularisation::Xsph;
use sph_core::viscosity::{ArtificialViscosity, Inviscid, LaminarViscosity};
use sph_core::NoBoundary;
use sph_core::{DensityMode, OutputReason, Simulation, SphConfig, SphError, SphSystem, Vector};
use sph_eos::Tait;
use sph_integrate::{Euler, Leapfrog};
use sph_kernels::CubicSpline;

fn block(n: usize, dx: f64) -> Vec<Vector<2>> {
    (0..n * n)
        .map(|k| Vector::<2>::new((k % n) as f64 * dx + 0.5 * dx, (k / n) as f64 * dx + 0.5 * dx))
        .collect()
}

#[test]
fn dt_above_the_acoustic_limit_is_refused() {
    let dx = 0.02;
    let pos = block(5, dx);
    let n = pos.len();
    let eos = Tait::new(1000.0, 30.0).unwrap();
    let sys = SphSystem::new(CubicSpline, eos, NoBoundary, SphConfig::new(1.3 * dx), vec![0.4; n]).unwrap();
    let state = sys.initial_state(pos, vec![Vector::<2>::zeros(); n]).unwrap();
    let limit = 0.25 * 1.3 * dx / 30.0;
    let err = Simulation::new(sys, Leapfrog::default(), state, Some(2.0 * limit)).err().expect("refused");
    match &err {
        SphError::TimeStepTooLarge { limit: name, max, .. } => {
            assert!(name.contains("acoustic"), "{err}");
            assert!((max - limit).abs() < 1e-12 * limit, "{err}");
        }
        other => panic!("wrong error {other}"),
    }
    assert!(err.to_string().contains("exceeds the acoustic CFL"), "{err}");
}

#[test]
fn dt_above_the_viscous_limit_is_refused() {
    let dx = 1e-4;
    let pos = block(5, dx);
    let n = pos.len();
    let mut cfg = SphConfig::new(1.3 * dx);
    cfg.viscosity = LaminarViscosity { nu: 1e-2 }.into();
    let eos = Tait::new(1000.0, 1e-3).unwrap();
    let sys = SphSystem::new(CubicSpline, eos, NoBoundary, cfg, vec![1e-5; n]).unwrap();
    let state = sys.initial_state(pos, vec![Vector::<2>::zeros(); n]).unwrap();
    let err = Simulation::new(sys, Leapfrog::default(), state, Some(1e-4)).err().expect("refused");
    assert!(err.to_string().contains("viscous"), "{err}");
}

#[test]
fn a_particle_leaving_the_domain_stops_the_run_after_the_last_good_state() {
    let dx = 0.02;
    let pos = block(4, dx);
    let n = pos.len();
    let mut vel = vec![Vector::<2>::zeros(); n];
    vel[5] = Vector::<2>::new(3.0, 0.0);
    let mut cfg = SphConfig::new(1.3 * dx);
    cfg.bounds = Some((Vector::<2>::new(-0.1, -0.1), Vector::<2>::new(0.2, 0.2)));
    let eos = Tait::new(1000.0, 30.0).unwrap();
    let sys = SphSystem::new(CubicSpline, eos, NoBoundary, cfg, vec![0.4; n]).unwrap();
    let state = sys.initial_state(pos, vel).unwrap();
    let mut sim = Simulation::new(sys, Leapfrog::default(), state, None).unwrap();
    let mut reasons = Vec::new();
    let mut last_written = Vec::new();
    let err = sim
        .run_until(1.0, 0.01, |s, why| {
            reasons.push(why);
            last_written = s.state.pos.clone();
            Ok(())
        })
        .unwrap_err();
    let SphError::Unstable { particle, quantity, step, time, .. } = &err else { panic!("wrong error {err}") };
    assert!(quantity.contains("outside"), "{err}");
    assert!(*step > 0 && *time > 0.0, "{err}");
    assert_eq!(reasons.last(), Some(&OutputReason::LastGood));
    let x = last_written[*particle];
    assert!(x[0] <= 0.2 && x[1] <= 0.2, "the last written state is the last good one ({x:?})");
    assert_eq!(sim.state.pos, last_written, "the simulation is left at the last good state");
}

#[test]
fn density_error_above_the_limit_stops_the_run() {
    // water dropped onto a floor with a tight density limit
    let dx = 0.02;
    let pos: Vec<Vector<2>> = block(10, dx).into_iter().map(|x| x + Vector::<2>::new(0.0, 0.1)).collect();
    let n = pos.len();
    let tank = TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(0.2, 0.5), open_top: true };
    let walls = FixedLayers::tank(&tank, dx, 3, 0.4).unwrap();
    let mut cfg = SphConfig::new(1.3 * dx);
    cfg.gravity = Vector::<2>::new(0.0, -9.81);
    cfg.density = DensityMode::Continuity;
    cfg.max_density_error = 0.002;
    let eos = Tait::new(1000.0, 15.0).unwrap();
    let sys = SphSystem::new(CubicSpline, eos, walls, cfg, vec![0.4; n]).unwrap();
    let state = sys.initial_state(pos, vec![Vector::<2>::zeros(); n]).unwrap();
    let mut sim = Simulation::new(sys, Euler::default(), state, None).unwrap();
    let err = sim.run_until(1.0, 0.1, |_, _| Ok(())).unwrap_err();
    assert!(err.to_string().contains("density error"), "{err}");
    assert!(err.to_string().contains("limit 0.002"), "{err}");
}

#[test]
fn bad_configuration_names_the_field() {
    let mut cfg = SphConfig::<2>::new(-1.0);
    let e = cfg.validate().unwrap_err().to_string();
    assert!(e.contains("`h`") && e.contains("-1"), "{e}");
    cfg.h = 0.1;
    cfg.viscosity = ArtificialViscosity { alpha: f64::NAN, beta: 0.0 }.into();
    let e = cfg.validate().unwrap_err().to_string();
    assert!(e.contains("alpha"), "{e}");
    cfg.viscosity = Inviscid.into();
    cfg.regularisation.xsph = Some(Xsph { epsilon: 3.0 });
    let e = cfg.validate().unwrap_err().to_string();
    assert!(e.contains("xsph"), "{e}");
    let e = SphSystem::new(
        CubicSpline,
        Tait::new(1000.0, 10.0).unwrap(),
        NoBoundary,
        SphConfig::<2>::new(0.1),
        vec![0.0],
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("mass[0]"), "{e}");
}

/// The guard runs in parallel chunks; it must still report the bad
/// particle of lowest index (here two, in different chunks), whatever the
/// thread count.
#[test]
fn the_guard_reports_the_first_bad_particle_for_any_thread_count() {
    let dx = 0.01;
    let pos = block(100, dx);
    let n = pos.len();
    let mut cfg = SphConfig::new(1.3 * dx);
    cfg.bounds = Some((Vector::<2>::new(-1.0, -1.0), Vector::<2>::new(2.0, 2.0)));
    let eos = Tait::new(1000.0, 30.0).unwrap();
    let sys = SphSystem::new(CubicSpline, eos, NoBoundary, cfg, vec![0.1; n]).unwrap();
    let mut state = sys.initial_state(pos, vec![Vector::<2>::zeros(); n]).unwrap();
    state.vel[9001] = Vector::<2>::new(f64::NAN, 0.0);
    state.pos[5003] = Vector::<2>::new(5.0, 0.5);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let err = pool.install(|| sys.check(0.1, 7, &state)).unwrap_err();
        let SphError::Unstable { particle, quantity, .. } = &err else { panic!("wrong error {err}") };
        assert_eq!(*particle, 5003, "{threads} threads: {err}");
        assert!(quantity.contains("outside"), "{err}");
    }
    // a compressed particle: the message says so
    state.pos[5003] = Vector::<2>::new(0.5, 0.5);
    state.vel[9001] = Vector::<2>::zeros();
    state.rho[42] = 1300.0;
    let err = sys.check(0.1, 7, &state).unwrap_err().to_string();
    assert!(err.contains("particle 42") && err.contains("compressed"), "{err}");
}

/// The last step is shortened so that a run ends at `t_end`, also when
/// one stability-limited step is longer than the whole run; a `stop`
/// request ends it after the current step with `Interrupted`.
#[test]
fn a_run_ends_at_t_end_and_stops_when_asked() {
    let dx = 0.02;
    let make = || {
        let pos = block(5, dx);
        let n = pos.len();
        let eos = Tait::new(1000.0, 30.0).unwrap();
        let sys =
            SphSystem::new(CubicSpline, eos, NoBoundary, SphConfig::new(1.3 * dx), vec![0.4; n]).unwrap();
        let state = sys.initial_state(pos, vec![Vector::<2>::zeros(); n]).unwrap();
        Simulation::new(sys, Leapfrog::default(), state, None).unwrap()
    };
    let mut sim = make();
    let dt = sim.dt;
    // 3.4 steps: three whole steps and a last of 0.4 dt
    let t_end = 3.4 * dt;
    let mut times = Vec::new();
    sim.run_until(t_end, 10.0 * dt, |s, _| {
        times.push(s.time);
        Ok(())
    })
    .unwrap();
    assert_eq!(sim.step, 4);
    assert!((sim.time - t_end).abs() <= 1e-12 * t_end, "ended at {} for t_end {t_end}", sim.time);
    assert_eq!(sim.dt, dt, "dt stays the stability-limited step");
    // a whole run shorter than one step: one step of t_end
    let mut sim = make();
    sim.run_until(0.25 * dt, 1.0, |_, _| Ok(())).unwrap();
    assert_eq!((sim.step, sim.time), (1, 0.25 * dt));
    // asked to stop after the second step
    let mut sim = make();
    let mut reasons = Vec::new();
    let steps = std::cell::Cell::new(0);
    let err = sim
        .run_until_or_stop(
            100.0 * dt,
            1.0,
            || {
                steps.set(steps.get() + 1);
                (steps.get() == 2).then(|| "SIGTERM".to_string())
            },
            |_, why| {
                reasons.push(why);
                Ok(())
            },
        )
        .unwrap_err();
    assert!(matches!(err, SphError::Interrupted { step: 2, .. }), "{err}");
    assert_eq!(reasons, [OutputReason::Initial, OutputReason::Interrupted]);
}
