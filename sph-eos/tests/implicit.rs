//! The implicit ISPH scheme (IISPH): one solve removes the compression a
//! converging velocity field would cause, never with a negative pressure,
//! and its failures are named errors.

mod common;

use sph_core::{
    DensityMode, Domain, DynamicalSystem, EquationOfState, NoBoundary, OdeState, PressureGradient, SphConfig,
    SphError, SphSystem, Vector,
};
use sph_eos::{AnyEos, Iisph, Implicit, InitialGuess, PressureSolver, Projection};
use sph_kernels::CubicSpline;

const N: usize = 24;
const RHO0: f64 = 1000.0;

use common::{converging_patch, max_compression, max_own_compression, Patch as Setup};

/// A jittered square patch of fluid in open space (free surface all round:
/// a fully periodic box would be enclosed, which the scheme hands to the
/// projection) with a velocity field converging at the centre.
fn setup(jitter: f64) -> Setup {
    setup_in(jitter, Domain::open())
}

fn setup_in(jitter: f64, domain: Domain<2>) -> Setup {
    converging_patch(N, RHO0, jitter, domain)
}

fn iisph(settings: Implicit) -> AnyEos {
    AnyEos::Iisph(Box::new(Iisph::new(RHO0, 1.0).unwrap().with_settings(settings).unwrap()))
}

fn system(
    s: &Setup,
    settings: Implicit,
    gradient: Option<PressureGradient>,
) -> SphSystem<2, CubicSpline, AnyEos, NoBoundary> {
    system_with(s, iisph(settings), gradient)
}

fn system_with(
    s: &Setup,
    isph: AnyEos,
    gradient: Option<PressureGradient>,
) -> SphSystem<2, CubicSpline, AnyEos, NoBoundary> {
    let mut cfg = SphConfig::new(s.h);
    cfg.domain = s.domain;
    cfg.density = DensityMode::Continuity;
    cfg.pressure_gradient = gradient;
    SphSystem::new(CubicSpline, isph, NoBoundary, cfg, vec![s.m; s.pos.len()]).unwrap()
}

fn one_solve(jitter: f64, initial_guess: InitialGuess, max_tolerance: f64) -> (f64, f64, f64) {
    let s = setup(jitter);
    let settings =
        Implicit { initial_guess, max_tolerance, mean_tolerance: max_tolerance, ..Implicit::DEFAULT };
    let mut sys = system(&s, settings, None);
    let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
    let dt = 4e-3;
    let mut r = state.zeros_like();
    sys.rate(0.0, dt, &state, &mut r).unwrap();
    let pmin = sys.particles().p.iter().copied().fold(f64::INFINITY, f64::min);
    let corrected: Vec<Vector<2>> = s.vel.iter().zip(&r.vel).map(|(v, a)| v + a * dt).collect();
    let measure = if jitter == 0.0 { max_compression } else { max_own_compression };
    (measure(&s, &s.vel, dt), measure(&s, &corrected, dt), pmin)
}

/// The field compresses particles near the centre by ~1 % per step;
/// on a regular lattice, after the solve the step compresses none of them
/// by more than the tolerance asked for (the default 0.3 %, and 0.01 %; a
/// 20 % margin for the linearised density prediction); on a jittered one
/// (0.1 dx), each inner particle against its own density at the start
/// (the scheme's reference: the jittered start is at rest), within the
/// tolerance or at least tenfold below the start; from every initial
/// guess. No pressure is negative (the clamp
/// is the scheme's free surface and lets nothing pull).
#[test]
fn one_implicit_solve_removes_the_compression_of_a_converging_flow() {
    for jitter in [0.0, 0.1] {
        for guess in [InitialGuess::Projection, InitialGuess::HalfLast, InitialGuess::Last] {
            for tol in [Implicit::DEFAULT.max_tolerance, 1e-4] {
                let (before, after, pmin) = one_solve(jitter, guess, tol);
                println!(
                    "jitter {jitter}, {guess:?}, tolerance {tol:e}: max compression {before:.3e} -> {after:.3e}, min p {pmin}"
                );
                assert!(
                    before > 3.0 * Implicit::DEFAULT.max_tolerance,
                    "the field compresses too little: {before}"
                );
                // within the tolerance; on the jittered lattice (each
                // particle against its own density at the start, the
                // scheme's reference) at least tenfold where the
                // linearised step falls short of a tight tolerance
                let bound = if jitter == 0.0 { 1.2 * tol } else { (1.2 * tol).max(before / 10.0) };
                assert!(
                    after <= bound,
                    "jitter {jitter} {guess:?} tolerance {tol}: {before:.3e} -> {after:.3e}"
                );
                assert!(pmin >= 0.0, "negative pressure {pmin}");
            }
        }
    }
}

#[test]
fn an_iteration_limit_too_low_is_a_named_solver_error() {
    let s = setup(0.2);
    let settings = Implicit {
        max_iterations: 1,
        max_tolerance: 1e-9,
        initial_guess: InitialGuess::HalfLast,
        ..Implicit::DEFAULT
    };
    let mut sys = system(&s, settings, None);
    let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
    let mut r = state.zeros_like();
    match sys.rate(0.0, 4e-3, &state, &mut r) {
        Err(SphError::SolverFailed { step, reason, residual }) => {
            assert_eq!(step, 0);
            assert!(reason.contains("1 iterations") && reason.contains("max"), "{reason}");
            assert!(residual.is_finite() && residual > 0.0, "{residual}");
        }
        other => panic!("expected a solver error, got {other:?}"),
    }
}

#[test]
fn the_implicit_scheme_refuses_the_difference_gradient() {
    let s = setup(0.0);
    let mut sys = system(&s, Implicit::DEFAULT, Some(PressureGradient::CorrectedDifference));
    let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
    let mut r = state.zeros_like();
    let e = sys.rate(0.0, 2e-3, &state, &mut r).unwrap_err().to_string();
    assert!(e.contains("pressure_gradient") && e.contains("symmetric"), "{e}");
}

#[test]
fn bad_implicit_settings_are_refused_by_name() {
    for (settings, field) in [
        (Implicit { omega: 0.0, ..Implicit::DEFAULT }, "isph omega"),
        (Implicit { omega: 1.5, ..Implicit::DEFAULT }, "isph omega"),
        (Implicit { mean_tolerance: 0.0, ..Implicit::DEFAULT }, "isph mean_tolerance"),
        (Implicit { max_tolerance: -1.0, ..Implicit::DEFAULT }, "isph max_tolerance"),
        (Implicit { max_iterations: 0, ..Implicit::DEFAULT }, "isph max_iterations"),
    ] {
        let e = Iisph::new(RHO0, 1.0).unwrap().with_settings(settings).unwrap_err();
        assert!(e.to_string().contains(field), "{e}");
    }
}

/// A fully periodic box is enclosed: the implicit scheme hands it to the
/// projection, whose pressures it returns unchanged.
#[test]
fn an_enclosed_fluid_is_solved_by_the_projection() {
    let domain = Domain::periodic(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), [true, true]).unwrap();
    let s = setup_in(0.1, domain);
    let pressures = |eos: AnyEos| {
        let mut sys = system_with(&s, eos, Some(PressureGradient::Symmetric));
        let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
        let mut r = state.zeros_like();
        sys.rate(0.0, 4e-3, &state, &mut r).unwrap();
        sys.particles().p.clone()
    };
    let implicit = pressures(iisph(Implicit::DEFAULT));
    let projection = pressures(AnyEos::Projection(Box::new(Projection::new(RHO0, 1.0).unwrap())));
    let scale = projection.iter().fold(0.0f64, |m, p| m.max(p.abs()));
    assert!(scale > 1.0, "the field should need a pressure: {scale}");
    assert!(implicit.iter().any(|&p| p < 0.0), "the projection's level allows negative pressures");
    assert_eq!(implicit, projection);
}

/// The same pressures, bit for bit, on one thread and on three (the sums of
/// the iteration are sequential or per row).
#[test]
fn the_implicit_solve_is_the_same_for_any_thread_count() {
    let s = setup(0.1);
    let solve = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sys = system(&s, Implicit::DEFAULT, None);
            let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
            let mut r = state.zeros_like();
            sys.rate(0.0, 4e-3, &state, &mut r).unwrap();
            (sys.particles().p.clone(), r.vel.clone())
        })
    };
    let (p1, a1) = solve(1);
    let (p3, a3) = solve(3);
    assert!(p1.iter().any(|&p| p > 0.0));
    assert_eq!(p1, p3);
    assert_eq!(a1, a3);
}

/// `cfl > 0` makes the step the velocity CFL `cfl h / |v|max`; the
/// default 0 keeps the reference-speed rule `0.25 h / (v_ref + |v|max)`.
#[test]
fn the_time_step_follows_the_cfl_setting() {
    let s = setup(0.0);
    let vmax = s.vel.iter().fold(0.0f64, |m, v| m.max(v.norm()));
    let sys = system(&s, Implicit { cfl: 0.3, ..Implicit::DEFAULT }, None);
    let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
    let limits = sys.time_step_limits(0.0, &state);
    assert_eq!(limits.acoustic, f64::INFINITY);
    assert!((limits.velocity / (0.3 * s.h / vmax) - 1.0).abs() < 1e-12, "{limits:?}");
    let sys = system(&s, Implicit::DEFAULT, None);
    let limits = sys.time_step_limits(0.0, &state);
    assert_eq!(limits.velocity, f64::INFINITY);
    let v_ref = sys.eos.sound_speed(1000.0);
    assert!((limits.acoustic / (0.25 * s.h / (v_ref + vmax)) - 1.0).abs() < 1e-12, "{limits:?}");
    assert!(Iisph::new(1000.0, 1.0)
        .unwrap()
        .with_settings(Implicit { cfl: 1.5, ..Implicit::DEFAULT })
        .is_err());
}

/// What IISPH carries under `solver = cg`: its last pressure, one per row,
/// then its projection's (CG's start, also one per row), then the count of
/// its own; restored as given; a removal drops the fluid rows taken out
/// from both parts, in order.
#[test]
fn the_last_pressure_and_cg_start_are_carried_restored_and_compacted() {
    let s = setup(0.1);
    let cg = PressureSolver::ConjugateGradient { tolerance: 1e-8, max_iterations: 500 };
    let projection = Projection::new(RHO0, 1.0).unwrap().with_solver(cg).unwrap();
    let eos = Iisph::new(RHO0, 1.0).unwrap().with_projection(projection);
    let mut sys = system_with(&s, AnyEos::Iisph(Box::new(eos)), None);
    let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
    let mut r = state.zeros_like();
    sys.rate(0.0, 4e-3, &state, &mut r).unwrap();
    let nf = s.pos.len();
    let carried = sys.eos.carried();
    // no walls: one row per fluid particle in each part
    assert_eq!(carried.len(), 2 * nf + 1);
    assert_eq!(carried[2 * nf], nf as f64);
    assert!(carried[..nf].iter().any(|&p| p > 0.0), "no last pressure carried");
    assert!(carried[nf..2 * nf].iter().any(|&p| p != 0.0), "no CG start carried");
    let mut eos = sys.eos.clone();
    let mut keep = vec![true; nf];
    keep[3] = false;
    keep[nf - 1] = false;
    eos.remove_fluid(&keep);
    let part = |v: &[f64]| v.iter().zip(&keep).filter(|(_, &k)| k).map(|(&p, _)| p).collect::<Vec<f64>>();
    let mut expect = part(&carried[..nf]);
    expect.extend(part(&carried[nf..2 * nf]));
    expect.push((nf - 2) as f64);
    assert_eq!(eos.carried(), expect);
    let mut fresh = sys.eos.clone();
    fresh.restore_carried(&[]);
    assert_ne!(fresh.carried(), carried);
    fresh.restore_carried(&carried);
    assert_eq!(fresh.carried(), carried);
}
