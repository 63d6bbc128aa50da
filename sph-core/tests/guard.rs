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

/// Under summation density the guard's densities come from an evaluation:
/// the start is evaluated before the first step, so a start whose sums are
/// already over the limit (the truncated sums at the edges of a free
/// block, unclamped) is refused at step 0, and the same start with the
/// clamp at rho0 is not.
#[test]
fn a_summed_start_over_the_density_limit_is_refused_at_step_0() {
    let dx = 0.02;
    let start = |clamp: bool| {
        let pos = block(8, dx);
        let n = pos.len();
        let mut cfg = SphConfig::new(1.3 * dx);
        cfg.density = DensityMode::Summation { clamp };
        cfg.max_density_error = 0.2;
        let eos = Tait::new(1000.0, 15.0).unwrap();
        let sys = SphSystem::new(CubicSpline, eos, NoBoundary, cfg, vec![0.4; n]).unwrap();
        let state = sys.initial_state(pos, vec![Vector::<2>::zeros(); n]).unwrap();
        Simulation::new(sys, Leapfrog::default(), state, None)
    };
    let err = start(false).err().expect("a corner's sum is about half of rho0");
    let SphError::Unstable { step, time, quantity, value, .. } = &err else { panic!("wrong error {err}") };
    assert_eq!((*step, *time), (0, 0.0), "{err}");
    assert!(quantity.contains("density error") && value.contains("dilated"), "{err}");
    assert!(start(true).is_ok(), "clamped, the sums are at least rho0");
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

/// The block of `a_particle_leaving_the_domain_stops_...` and two particles
/// clear of it (beyond the kernel's support, so they fly straight), 16
/// thrown at 3 m/s from x = 0.15 towards the side x = 0.2 and 17 at 2 m/s
/// from y = 0.12 towards y = 0.2, under `OutOfBounds::Remove { limit }`.
fn thrown(
    limit: Option<usize>,
) -> Simulation<2, CubicSpline, Tait, NoBoundary, Leapfrog<sph_core::SphState<2>>> {
    let dx = 0.02;
    let mut pos = block(4, dx);
    pos.push(Vector::<2>::new(0.15, 0.03));
    pos.push(Vector::<2>::new(0.03, 0.12));
    let n = pos.len();
    let mut vel = vec![Vector::<2>::zeros(); n];
    vel[16] = Vector::<2>::new(3.0, 0.0);
    vel[17] = Vector::<2>::new(0.0, 2.0);
    let mut cfg = SphConfig::new(1.3 * dx);
    cfg.bounds = Some((Vector::<2>::new(-0.1, -0.1), Vector::<2>::new(0.2, 0.2)));
    cfg.out_of_bounds = sph_core::OutOfBounds::Remove { limit };
    let eos = Tait::new(1000.0, 30.0).unwrap();
    let masses = (0..n).map(|i| 0.4 + 0.01 * i as f64).collect();
    let sys = SphSystem::new(CubicSpline, eos, NoBoundary, cfg, masses).unwrap();
    let state = sys.initial_state(pos, vel).unwrap();
    Simulation::new(sys, Leapfrog::default(), state, None).unwrap()
}

#[test]
fn particles_leaving_the_bounds_are_taken_out_and_counted_and_the_run_goes_on() {
    let mut sim = thrown(None);
    let n0 = sim.system.n_fluid();
    let mass0: f64 = sim.system.fluid_mass().iter().sum();
    sim.run_until(0.2, 0.01, |_, _| Ok(())).expect("runs to the end");
    let out: Vec<usize> = sim.removed.iter().map(|r| r.id).collect();
    // both thrown particles leave: 16 first (at t = 0.017 s), 17 after it
    // (t = 0.04 s)
    assert_eq!(out, [16, 17]);
    assert_eq!(sim.system.n_fluid(), n0 - 2);
    assert_eq!(sim.state.pos.len(), n0 - 2);
    assert_eq!(sim.state.rho.len(), n0 - 2);
    assert_eq!(sim.ids().len(), n0 - 2);
    for r in &sim.removed {
        assert!(r.pos[0] > 0.2 || r.pos[1] > 0.2, "{r:?} left the bounds");
        assert!(r.time > 0.0 && r.step > 0);
        assert_eq!(r.mass, 0.4 + 0.01 * r.id as f64, "the mass of that particle leaves with it");
    }
    let mass: f64 =
        sim.system.fluid_mass().iter().sum::<f64>() + sim.removed.iter().map(|r| r.mass).sum::<f64>();
    assert!((mass - mass0).abs() <= 1e-12 * mass0, "mass in the run plus mass out: {mass} vs {mass0}");
    // the rows left are the others, in their order
    let expect: Vec<usize> = (0..16).collect();
    assert_eq!(sim.ids(), &expect[..]);
    assert!(sim.state.pos.iter().all(|x| x[0] <= 0.2 && x[1] <= 0.2));
}

#[test]
fn past_the_limit_of_particles_out_the_next_one_stops_the_run() {
    let mut sim = thrown(Some(1));
    let err = sim.run_until(0.2, 0.01, |_, _| Ok(())).unwrap_err();
    let SphError::Unstable { particle, quantity, .. } = &err else { panic!("wrong error {err}") };
    assert_eq!(*particle, 17, "the second particle out, by its initial index: {err}");
    assert!(quantity.contains("outside") && err.to_string().contains("the limit"), "{err}");
    assert_eq!(sim.removed.len(), 1, "the first was taken out");
    assert!(sim.state.pos.iter().all(|x| x[0] <= 0.2 && x[1] <= 0.2), "left at the last good state");
    // limit 0: the first one stops it, nothing is taken out
    let mut sim = thrown(Some(0));
    let err = sim.run_until(0.2, 0.01, |_, _| Ok(())).unwrap_err();
    let SphError::Unstable { particle, .. } = &err else { panic!("wrong error {err}") };
    assert_eq!((*particle, sim.removed.len(), sim.system.n_fluid()), (16, 0, 18), "{err}");
}

#[test]
fn a_resumed_run_takes_out_the_same_particles_and_goes_on_alike() {
    let mut whole = thrown(None);
    whole.run_until(0.2, 0.01, |_, _| Ok(())).unwrap();
    // the first run to 0.03 s (particle 16 is out by then), and a second one
    // set up afresh that takes the same particles out and goes on from its
    // state, as a checkpoint resume does
    let mut first = thrown(None);
    // (whole steps, as to a scheduled output: a run's end clips its step)
    while first.time < 0.03 {
        first.advance().unwrap();
    }
    assert_eq!(first.removed.len(), 1);
    let mut second = thrown(None);
    second.restore_removed(first.removed.clone()).unwrap();
    second.state = first.state.clone();
    (second.time, second.step, second.dt) = (first.time, first.step, first.dt);
    second.run_until(0.2, 0.01, |_, _| Ok(())).unwrap();
    assert_eq!(second.removed, whole.removed);
    // the resumed run starts with no stored acceleration: equal to round-off
    for (a, b) in second.state.pos.iter().zip(&whole.state.pos) {
        assert!((a - b).norm() < 1e-12, "{a:?} vs {b:?}");
    }
    // a record naming a particle that is not in the run is refused
    let mut third = thrown(None);
    let mut bad = first.removed.clone();
    bad[0].id = 99;
    let err = third.restore_removed(bad).unwrap_err();
    assert!(err.to_string().contains("removed.id"), "{err}");
}

/// A fluid particle faster than the sound speed stops the run (a blown-up
/// particle would else fly out of the bounds and be taken out unseen);
/// with no Mach limit it goes on.
#[test]
fn a_particle_faster_than_sound_stops_the_run() {
    let mut sim = thrown(None);
    sim.state.vel[16] = Vector::<2>::new(0.0, -31.0); // c0 = 30 m/s
    let err = sim.run_until(0.01, 0.01, |_, _| Ok(())).unwrap_err();
    let SphError::Unstable { particle, quantity, step, .. } = &err else { panic!("wrong error {err}") };
    assert_eq!((*particle, *quantity, *step), (16, "speed |v|", 1), "{err}");
    assert!(err.to_string().contains("sound speed"), "{err}");
    let mut sim = thrown(None);
    sim.system.config.max_mach = None;
    sim.state.vel[16] = Vector::<2>::new(0.0, -31.0);
    sim.run_until(0.01, 0.01, |_, _| Ok(())).expect("no limit");
}
