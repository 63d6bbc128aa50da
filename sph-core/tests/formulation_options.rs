//! Formulation switches of the solver: the pressure-gradient form and the
//! free-surface zone of particle shifting.

use sph_core::regularisation::Shifting;
use sph_core::{
    Domain, DynamicalSystem, NoBoundary, OdeState, PressureGradient, SphConfig, SphState, SphSystem, Vector,
};
use sph_eos::Tait;
use sph_kernels::CubicSpline;

const N: usize = 20;
const RHO0: f64 = 1000.0;

fn jittered(n: usize, dx: f64, jitter: f64) -> Vec<Vector<2>> {
    let mut seed = 987654321u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let mut pos = Vec::new();
    for j in 0..n {
        for i in 0..n {
            pos.push(Vector::<2>::new(
                (i as f64 + 0.5 + jitter * rnd()) * dx,
                (j as f64 + 0.5 + jitter * rnd()) * dx,
            ));
        }
    }
    pos
}

/// Largest pressure acceleration under a uniform pressure on a disordered
/// periodic arrangement.
fn uniform_pressure_acceleration(gradient: Option<PressureGradient>) -> f64 {
    let dx = 1.0 / N as f64;
    let mut cfg = SphConfig::new(1.3 * dx);
    cfg.domain = Domain::periodic(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), [true, true]).unwrap();
    cfg.pressure_gradient = gradient;
    let pos = jittered(N, dx, 0.2);
    let n = pos.len();
    let mut sys =
        SphSystem::new(CubicSpline, Tait::new(RHO0, 10.0).unwrap(), NoBoundary, cfg, vec![RHO0 * dx * dx; n])
            .unwrap();
    let mut state = sys.initial_state(pos, vec![Vector::<2>::zeros(); n]).unwrap();
    state.rho.iter_mut().for_each(|r| *r = 1.01 * RHO0);
    let mut r: SphState<2> = state.zeros_like();
    sys.rate(0.0, 1e-4, &state, &mut r).unwrap();
    r.vel.iter().fold(0.0f64, |a, v| a.max(v.norm()))
}

/// The corrected difference form is exact for a uniform pressure; the
/// symmetric form (the default for an EOS) is not on a disordered set.
#[test]
fn the_difference_form_feels_no_uniform_pressure() {
    let symmetric = uniform_pressure_acceleration(None);
    let explicit = uniform_pressure_acceleration(Some(PressureGradient::Symmetric));
    let difference = uniform_pressure_acceleration(Some(PressureGradient::CorrectedDifference));
    println!("max |a| under uniform p: symmetric {symmetric:.3e}, difference {difference:.3e}");
    assert_eq!(symmetric, explicit, "None must mean symmetric for an EOS");
    assert!(symmetric > 1e-2, "symmetric form: {symmetric}");
    assert!(difference < 1e-9 * symmetric.max(1.0), "difference form: {difference}");
}

/// Shifting moves interior particles of a disordered block but leaves its
/// free-surface zone alone (there `grad C` points into the fluid and the
/// shift would push particles out).
#[test]
fn shifting_leaves_the_free_surface_zone_alone() {
    let dx = 0.05;
    let mut cfg = SphConfig::new(1.3 * dx);
    cfg.regularisation.shifting = Some(Shifting { coefficient: 2.0 });
    let pos = jittered(N, dx, 0.2);
    let n = pos.len();
    let v = Vector::<2>::new(1.0, 0.0);
    let mut sys =
        SphSystem::new(CubicSpline, Tait::new(RHO0, 10.0).unwrap(), NoBoundary, cfg, vec![RHO0 * dx * dx; n])
            .unwrap();
    let state = sys.initial_state(pos.clone(), vec![v; n]).unwrap();
    let mut r: SphState<2> = state.zeros_like();
    sys.rate(0.0, 1e-4, &state, &mut r).unwrap();
    let (mut edge_max, mut inner_max) = (0.0f64, 0.0f64);
    for (k, dxdt) in r.pos.iter().enumerate() {
        let (i, j) = (k % N, k / N);
        let shift = (dxdt - v).norm();
        if i == 0 || j == 0 || i == N - 1 || j == N - 1 {
            edge_max = edge_max.max(shift);
        } else if (3..N - 3).contains(&i) && (3..N - 3).contains(&j) {
            inner_max = inner_max.max(shift);
        }
    }
    println!("largest shift velocity: surface row {edge_max:.3e}, interior {inner_max:.3e} m/s");
    assert_eq!(edge_max, 0.0, "surface particles shifted");
    assert!(inner_max > 1e-3, "interior particles not shifted: {inner_max}");
}

/// A projection without a user dt re-takes the velocity CFL
/// `0.25 h / (v_ref + |v|max)` before every step; a user dt stays.
#[test]
fn a_projection_adapts_its_time_step_to_the_flow_speed() {
    use sph_core::Simulation;
    use sph_eos::Projection;
    use sph_integrate::Leapfrog;
    let dx = 1.0 / N as f64;
    let h = 1.3 * dx;
    let v_ref = 0.5;
    let make = |dt: Option<f64>| {
        let mut cfg = SphConfig::new(h);
        cfg.domain =
            Domain::periodic(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), [true, true]).unwrap();
        let pos = jittered(N, dx, 0.0);
        let n = pos.len();
        let sys = SphSystem::new(
            CubicSpline,
            Projection::new(RHO0, v_ref).unwrap(),
            NoBoundary,
            cfg,
            vec![RHO0 * dx * dx; n],
        )
        .unwrap();
        let state = sys.initial_state(pos, vec![Vector::<2>::zeros(); n]).unwrap();
        Simulation::new(sys, Leapfrog::default(), state, dt).unwrap()
    };
    let mut sim = make(None);
    assert!(sim.adaptive);
    let dt0 = sim.dt;
    assert!((dt0 - 0.25 * h / v_ref).abs() < 1e-15 * dt0, "dt0 = {dt0}");
    // a shear flow at twice the reference speed
    let tau = 2.0 * std::f64::consts::PI;
    for (v, x) in sim.state.vel.iter_mut().zip(&sim.state.pos) {
        *v = Vector::<2>::new(2.0 * v_ref * (tau * x[1]).sin(), 0.0);
    }
    let vmax = sim.state.vel.iter().fold(0.0f64, |a, v| a.max(v.norm()));
    sim.advance().unwrap();
    let expect = 0.25 * h / (v_ref + vmax);
    assert!((sim.dt - expect).abs() < 1e-12 * expect, "dt {} vs {expect}", sim.dt);
    assert!(sim.dt < 0.4 * dt0);
    let mut fixed = make(Some(0.5 * dt0));
    assert!(!fixed.adaptive);
    fixed.state.vel.iter_mut().for_each(|v| *v = Vector::<2>::new(2.0 * v_ref, 0.0));
    fixed.advance().unwrap();
    assert_eq!(fixed.dt, 0.5 * dt0);
}
