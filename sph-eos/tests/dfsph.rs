//! Divergence-free SPH (DFSPH): one step's solves remove the compression a
//! converging velocity field would cause, never with a negative pressure;
//! the warm start is carried, restored and compacted; the time step is the
//! velocity CFL; the solve is the same for any thread count.

mod common;

use sph_core::{
    DensityMode, Domain, DynamicalSystem, EquationOfState, NoBoundary, OdeState, PressureGradient, SphConfig,
    SphSystem, Vector,
};
use sph_eos::{AnyEos, Dfsph, DfsphSettings};
use sph_kernels::CubicSpline;

const N: usize = 24;
const RHO0: f64 = 1000.0;

use common::{converging_patch, max_compression, max_own_compression, Patch as Setup};

/// A jittered square patch of fluid in open space (free surface all
/// round) with a velocity field converging at the centre by about 1 % per
/// step of 4 ms.
fn setup(jitter: f64) -> Setup {
    converging_patch(N, RHO0, jitter, Domain::open())
}

fn dfsph(settings: DfsphSettings) -> AnyEos {
    AnyEos::Dfsph(Box::new(Dfsph::new(RHO0, 1.0).unwrap().with_settings(settings).unwrap()))
}

fn system(
    s: &Setup,
    settings: DfsphSettings,
    gradient: Option<PressureGradient>,
) -> SphSystem<2, CubicSpline, AnyEos, NoBoundary> {
    let mut cfg = SphConfig::new(s.h);
    cfg.density = DensityMode::Continuity;
    cfg.pressure_gradient = gradient;
    SphSystem::new(CubicSpline, dfsph(settings), NoBoundary, cfg, vec![s.m; s.pos.len()]).unwrap()
}

/// The compression of one step of 4 ms before and after the solve, the
/// least pressure and the iterations of both solves.
fn one_solve(jitter: f64, tol: f64) -> (f64, f64, f64, usize) {
    let s = setup(jitter);
    let settings = DfsphSettings {
        mean_tolerance: tol,
        max_tolerance: tol,
        max_iterations: 1000,
        ..DfsphSettings::DEFAULT
    };
    let mut sys = system(&s, settings, None);
    let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
    let dt = 4e-3;
    let mut r = state.zeros_like();
    sys.rate(0.0, dt, &state, &mut r).unwrap();
    let pmin = sys.particles().p.iter().copied().fold(f64::INFINITY, f64::min);
    let iterations = sys.eos.last_iterations().unwrap();
    let corrected: Vec<Vector<2>> = s.vel.iter().zip(&r.vel).map(|(v, a)| v + a * dt).collect();
    let measure = if jitter == 0.0 { max_compression } else { max_own_compression };
    (measure(&s, &s.vel, dt), measure(&s, &corrected, dt), pmin, iterations)
}

/// On a regular lattice, after the solves the step compresses no particle
/// by more than the tolerance asked for (1 % and 0.05 %, with a 20 %
/// margin for the linearised density prediction); on a jittered one
/// (0.1 dx), each inner particle against its own density at the start
/// (the scheme's reference: the jittered start is at rest), it is within
/// the tolerance or at least ten times below the start. No pressure is
/// negative.
#[test]
fn one_step_removes_the_compression_of_a_converging_flow() {
    for jitter in [0.0, 0.1] {
        for tol in [1e-2, 5e-4] {
            let (before, after, pmin, it) = one_solve(jitter, tol);
            println!("jitter {jitter}, tolerance {tol:e}: {before:.3e} -> {after:.3e}, min p {pmin}, {it} iterations");
            assert!(before > 3.0 * 1e-3, "the field compresses too little: {before}");
            // the jittered lattice: within the tolerance asked for, or at
            // least tenfold where the linearised step falls short
            let bound = if jitter == 0.0 { 1.2 * tol } else { (1.2 * tol).max(before / 10.0) };
            assert!(after <= bound, "jitter {jitter} tolerance {tol}: {before:.3e} -> {after:.3e}");
            assert!(pmin >= 0.0, "negative pressure {pmin}");
            assert!(it >= 2, "{it} iterations: both solves run");
        }
    }
}

#[test]
fn dfsph_refuses_the_difference_gradient() {
    let s = setup(0.0);
    let mut sys = system(&s, DfsphSettings::DEFAULT, Some(PressureGradient::CorrectedDifference));
    let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
    let mut r = state.zeros_like();
    let e = sys.rate(0.0, 2e-3, &state, &mut r).unwrap_err().to_string();
    assert!(e.contains("pressure_gradient") && e.contains("symmetric"), "{e}");
}

#[test]
fn bad_dfsph_settings_are_refused_by_name() {
    let d = DfsphSettings::DEFAULT;
    for (settings, field) in [
        (DfsphSettings { omega: 0.0, ..d }, "dfsph omega"),
        (DfsphSettings { omega: 1.5, ..d }, "dfsph omega"),
        (DfsphSettings { mean_tolerance: 0.0, ..d }, "dfsph mean_tolerance"),
        (DfsphSettings { max_tolerance: f64::NAN, ..d }, "dfsph max_tolerance"),
        (DfsphSettings { divergence_tolerance: -1.0, ..d }, "dfsph divergence_tolerance"),
        (DfsphSettings { cfl: 2.0, ..d }, "dfsph cfl"),
        (DfsphSettings { max_iterations: 0, ..d }, "dfsph max_iterations"),
    ] {
        let e = Dfsph::new(RHO0, 1.0).unwrap().with_settings(settings).unwrap_err();
        assert!(e.to_string().contains(field), "{e}");
    }
}

/// The warm start: the divergence-free pressure of the last step, one
/// per fluid particle and the relaxation weight, then the projection's
/// part (nothing under Cholesky) and the count of the scheme's own values;
/// restored as given; a removal keeps the rows that stay, in order, and
/// the weight.
#[test]
fn the_warm_start_is_carried_restored_and_compacted() {
    let s = setup(0.1);
    let mut sys = system(&s, DfsphSettings::DEFAULT, None);
    let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
    let mut r = state.zeros_like();
    sys.rate(0.0, 4e-3, &state, &mut r).unwrap();
    let nf = s.pos.len();
    let carried = sys.eos.carried();
    // p^v per fluid particle, the relaxation weight in use, the count of both
    assert_eq!(carried.len(), nf + 2);
    assert_eq!(carried[nf], DfsphSettings::DEFAULT.omega);
    assert_eq!(carried[nf + 1], (nf + 1) as f64);
    assert!(carried[..nf].iter().any(|&p| p > 0.0), "no divergence pressure carried");
    let mut eos = sys.eos.clone();
    let mut keep = vec![true; nf];
    keep[3] = false;
    keep[nf - 1] = false;
    eos.remove_fluid(&keep);
    let mut expect: Vec<f64> = carried.iter().zip(&keep).filter(|(_, &k)| k).map(|(&p, _)| p).collect();
    expect.extend([carried[nf], nf as f64 - 1.0]);
    assert_eq!(eos.carried(), expect);
    let mut fresh = dfsph(DfsphSettings::DEFAULT);
    fresh.restore_carried(&carried);
    assert_eq!(fresh.carried(), carried);
}

/// The time step of DFSPH is `cfl h / |v|max`, named as the velocity CFL.
#[test]
fn the_time_step_is_the_velocity_cfl() {
    let s = setup(0.0);
    let cfl = 0.3;
    let sys = system(&s, DfsphSettings { cfl, ..DfsphSettings::DEFAULT }, None);
    let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
    let vmax = s.vel.iter().fold(0.0f64, |m, v| m.max(v.norm()));
    let limits = sys.time_step_limits(0.0, &state);
    assert_eq!(limits.acoustic, f64::INFINITY);
    assert!((limits.velocity / (cfl * s.h / vmax) - 1.0).abs() < 1e-12, "{limits:?}");
    assert!(limits.min().1.contains("velocity CFL"), "{:?}", limits.min());
}

/// The same pressures and accelerations, bit for bit, on one thread and on
/// three.
#[test]
fn the_dfsph_solve_is_the_same_for_any_thread_count() {
    let s = setup(0.1);
    let solve = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sys = system(&s, DfsphSettings::DEFAULT, None);
            let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
            let mut r = state.zeros_like();
            sys.rate(0.0, 4e-3, &state, &mut r).unwrap();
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

/// A fully periodic box is enclosed: DFSPH hands it to the projection,
/// whose pressures it returns unchanged, and carries no warm start out of
/// it (the next free-surface step starts cold).
#[test]
fn an_enclosed_fluid_is_solved_by_the_projection() {
    let domain = Domain::periodic(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), [true, true]).unwrap();
    let s = converging_patch(N, RHO0, 0.1, domain);
    let solve = |eos: AnyEos| {
        let mut cfg = SphConfig::new(s.h);
        cfg.domain = domain;
        cfg.density = DensityMode::Continuity;
        cfg.pressure_gradient = Some(PressureGradient::Symmetric);
        let mut sys = SphSystem::new(CubicSpline, eos, NoBoundary, cfg, vec![s.m; s.pos.len()]).unwrap();
        let state = sys.initial_state(s.pos.clone(), s.vel.clone()).unwrap();
        let mut r = state.zeros_like();
        sys.rate(0.0, 4e-3, &state, &mut r).unwrap();
        (sys.particles().p.clone(), sys.eos.carried())
    };
    let (p, carried) = solve(dfsph(DfsphSettings::DEFAULT));
    let (projection, _) = solve(AnyEos::Projection(Box::new(sph_eos::Projection::new(RHO0, 1.0).unwrap())));
    let scale = projection.iter().fold(0.0f64, |m, p| m.max(p.abs()));
    assert!(scale > 1.0, "the field should need a pressure: {scale}");
    assert_eq!(p, projection);
    // the relaxation weight only, and its count (the projection carries
    // nothing under Cholesky)
    assert_eq!(
        carried,
        [DfsphSettings::DEFAULT.omega, 1.0],
        "warm-start values carried out of an enclosed step"
    );
}
