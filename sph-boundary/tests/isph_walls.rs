//! ISPH with wall pressures extrapolated from the fluid (Adami, Hu & Adams
//! 2012, eq. 27) instead of wall unknowns.
//!
//! Still tank 0.5 m x 0.5 m of water, dx = 0.025 m (400 fluid particles),
//! 4 fixed wall layers, cubic spline, h = 1.3 dx. One projection from rest
//! under gravity: every wet wall particle satisfies eq. (27) with the solved
//! pressures; the fluid pressure is hydrostatic to within 5 % (L2; 2.6 %
//! measured); the projection balances gravity (the velocity change of one
//! step stays below 10 % of g dt in RMS, 5.3 % measured, and below half of
//! it at every particle, 40 % measured, at the free-surface corners). Walls in motion, an enclosed fluid and the
//! CG solver are refused with named errors.

use sph_boundary::motion::Oscillation;
use sph_boundary::{FixedLayers, TankBox};
use sph_core::{DynamicalSystem, Kernel, OdeState, ParticleKind, SphConfig, SphError, SphSystem, Vector};
use sph_eos::{PressureSolver, Projection, WallPressure};
use sph_kernels::CubicSpline;

const G: f64 = 9.81;
const W: f64 = 0.5;
const DEPTH: f64 = 0.5;
const DX: f64 = 0.025;
const RHO0: f64 = 1000.0;

fn lattice() -> Vec<Vector<2>> {
    let (nx, ny) = ((W / DX).round() as usize, (DEPTH / DX).round() as usize);
    let mut pos = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            pos.push(Vector::<2>::new((i as f64 + 0.5) * DX, (j as f64 + 0.5) * DX));
        }
    }
    pos
}

fn tank() -> FixedLayers<2> {
    let tank = TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(W, 1.0), open_top: true };
    FixedLayers::tank(&tank, DX, 4, RHO0 * DX * DX).unwrap()
}

fn config() -> SphConfig<2> {
    let mut cfg = SphConfig::new(1.3 * DX);
    cfg.gravity = Vector::<2>::new(0.0, -G);
    cfg
}

fn extrapolated(threshold: Option<f64>) -> Projection {
    let mut isph = Projection::new(RHO0, (2.0 * G * DEPTH).sqrt())
        .unwrap()
        .with_walls(WallPressure::Extrapolated)
        .unwrap();
    if let Some(t) = threshold {
        isph.surface_threshold = t;
    }
    isph
}

#[test]
fn extrapolated_wall_pressures_satisfy_adami_and_hold_the_column() {
    let pos = lattice();
    let n = pos.len();
    let mut sys =
        SphSystem::new(CubicSpline, extrapolated(None), tank(), config(), vec![RHO0 * DX * DX; n]).unwrap();
    let state = sys.initial_state(pos.clone(), vec![Vector::<2>::zeros(); n]).unwrap();
    let dt = 1e-3;
    let mut r = state.zeros_like();
    sys.rate(0.0, dt, &state, &mut r).unwrap();
    let parts = sys.particles();
    let h = 1.3 * DX;
    let k = CubicSpline;
    let radius = Kernel::<2>::support(&k, h);
    // eq. (27) at every wall particle with fluid in its support
    let mut wet = 0;
    for w in n..parts.pos.len() {
        if parts.kind[w] != ParticleKind::Wall {
            continue;
        }
        let (mut sw, mut sp, mut sg) = (0.0, 0.0, 0.0);
        for f in 0..n {
            let d = parts.pos[w] - parts.pos[f];
            if d.norm() >= radius {
                continue;
            }
            let wk = Kernel::<2>::w(&k, d.norm(), h);
            sw += wk;
            sp += parts.p[f] * wk;
            sg += RHO0 * Vector::<2>::new(0.0, -G).dot(&d) * wk;
        }
        if sw == 0.0 {
            assert_eq!(parts.p[w], 0.0, "dry wall particle {w} must have p = 0");
            continue;
        }
        wet += 1;
        let expect = (sp + sg) / sw;
        let scale = RHO0 * G * DEPTH;
        assert!(
            (parts.p[w] - expect).abs() < 1e-6 * scale,
            "wall particle {w}: p = {} but eq. (27) gives {expect}",
            parts.p[w]
        );
    }
    assert!(wet > 50, "only {wet} wet wall particles");
    // hydrostatic fluid pressure
    let (mut num, mut den) = (0.0, 0.0);
    for (x, &p) in pos.iter().zip(&parts.p[..n]) {
        let exact = RHO0 * G * (DEPTH - x[1]);
        num += (p - exact).powi(2);
        den += exact * exact;
    }
    let l2 = (num / den).sqrt();
    println!("pressure L2 error after one projection: {l2:.4}");
    assert!(l2 < 0.05, "pressure L2 error {l2}");
    // gravity balanced: the velocity after one step stays small against g dt
    let vmax = r.vel.iter().fold(0.0f64, |a, v| a.max((v * dt).norm()));
    let vrms = (r.vel.iter().map(|v| (v * dt).norm_squared()).sum::<f64>() / n as f64).sqrt();
    println!("|dv| after one step: max {vmax:.3e}, rms {vrms:.3e} (g dt = {:.3e})", G * dt);
    assert!(vmax < 0.5 * G * dt, "max |dv| = {vmax}, g dt = {}", G * dt);
    assert!(vrms < 0.1 * G * dt, "rms |dv| = {vrms}, g dt = {}", G * dt);
}

#[test]
fn extrapolated_walls_refuse_moving_walls_an_enclosed_fluid_and_cg() {
    let pos = lattice();
    let n = pos.len();
    let vel = vec![Vector::<2>::zeros(); n];
    let shaken = tank().with_motion(Oscillation { amplitude: Vector::<2>::new(0.01, 0.0), omega: 3.0 });
    let mut sys =
        SphSystem::new(CubicSpline, extrapolated(None), shaken, config(), vec![RHO0 * DX * DX; n]).unwrap();
    let state = sys.initial_state(pos.clone(), vel.clone()).unwrap();
    let mut r = state.zeros_like();
    match sys.rate(0.0, 1e-3, &state, &mut r) {
        Err(SphError::SolverFailed { reason, .. }) => assert!(reason.contains("at rest"), "{reason}"),
        other => panic!("moving walls: expected a solver error, got {other:?}"),
    }
    // threshold 0: no free surface
    let mut sys =
        SphSystem::new(CubicSpline, extrapolated(Some(0.0)), tank(), config(), vec![RHO0 * DX * DX; n])
            .unwrap();
    let state = sys.initial_state(pos, vel).unwrap();
    match sys.rate(0.0, 1e-3, &state, &mut r) {
        Err(SphError::SolverFailed { reason, .. }) => assert!(reason.contains("free surface"), "{reason}"),
        other => panic!("enclosed: expected a solver error, got {other:?}"),
    }
    let cg = PressureSolver::ConjugateGradient { tolerance: 1e-8, max_iterations: 100 };
    assert!(extrapolated(None).with_solver(cg).is_err());
    assert!(Projection::new(RHO0, 1.0)
        .unwrap()
        .with_solver(cg)
        .unwrap()
        .with_walls(WallPressure::Extrapolated)
        .is_err());
}
