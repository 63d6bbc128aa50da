//! A tank of water at rest stays at rest for 1 s with each of the three
//! wall models (fixed layers, mirror ghosts, Lennard-Jones).
//!
//! Tank 1 m wide, water 0.5 m deep, dx = 0.025 m (800 fluid particles),
//! h = 1.3 dx, cubic spline, Tait with c0 = 10 sqrt(2 g H), continuity
//! density, artificial viscosity alpha = 0.1, leapfrog; the fluid starts in
//! hydrostatic balance, rho from p = rho0 g (H - y) through the inverse EOS.
//! Stated tolerances: after 1 s the largest speed stays below 0.1 % of
//! sqrt(g H) (2.2 mm/s) with wall particles or ghosts, and below 2 %
//! (44 mm/s) with Lennard-Jones walls, whose fluid next to the wall has a
//! truncated kernel and rattles against the repulsion; no particle goes
//! through the floor.

use sph_boundary::{FixedLayers, LennardJones, MirrorGhosts, Slip, TankBox};
use sph_core::viscosity::ArtificialViscosity;
use sph_core::{Boundary, DensityMode, EquationOfState, Kernel, Simulation, SphConfig, SphSystem, Vector};
use sph_eos::Tait;
use sph_integrate::Leapfrog;
use sph_kernels::CubicSpline;

const G: f64 = 9.81;
const WIDTH: f64 = 1.0;
const DEPTH: f64 = 0.5;
const DX: f64 = 0.025;
const RHO0: f64 = 1000.0;

struct Outcome {
    max_speed: f64,
    max_density_error: f64,
    lowest_y: f64,
}

fn still_water<B: Boundary<2>>(boundary: B) -> Outcome {
    let h = 1.3 * DX;
    let c0 = 10.0 * (2.0 * G * DEPTH).sqrt();
    let eos = Tait::new(RHO0, c0).unwrap();
    let (nx, ny) = ((WIDTH / DX).round() as usize, (DEPTH / DX).round() as usize);
    let mut pos = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            pos.push(Vector::<2>::new((i as f64 + 0.5) * DX, (j as f64 + 0.5) * DX));
        }
    }
    let n = pos.len();
    let mut cfg = SphConfig::new(h);
    cfg.gravity = Vector::<2>::new(0.0, -G);
    cfg.density = DensityMode::Continuity;
    cfg.viscosity = ArtificialViscosity { alpha: 0.1, beta: 0.0 }.into();
    cfg.bounds = Some((Vector::<2>::new(-0.2, -0.2), Vector::<2>::new(WIDTH + 0.2, 2.0)));
    let n_walls = boundary.n_wall_particles();
    let sys = SphSystem::new(CubicSpline, eos, boundary, cfg, vec![RHO0 * DX * DX; n]).unwrap();
    let mut state = sys.initial_state(pos.clone(), vec![Vector::<2>::zeros(); n]).unwrap();
    for (rho, x) in state.rho.iter_mut().zip(&pos) {
        *rho = eos.density_from_pressure(RHO0 * G * (DEPTH - x[1]));
    }
    let mut sim = Simulation::new(sys, Leapfrog::default(), state, None).unwrap();
    // walls at their hydrostatic density too
    let walls: Vec<Vector<2>> = sim.refresh().unwrap().pos[n..n + n_walls].to_vec();
    for (k, x) in walls.iter().enumerate() {
        sim.state.rho[n + k] = eos.density_from_pressure(RHO0 * G * (DEPTH - x[1]).max(0.0));
    }
    let mut max_err: f64 = 0.0;
    while sim.time < 1.0 {
        sim.advance().unwrap_or_else(|e| panic!("{} : {e}", sim.system.boundary.name()));
        let err = sim.state.rho[..n].iter().fold(0.0f64, |m, r| m.max((r / RHO0 - 1.0).abs()));
        max_err = max_err.max(err);
    }
    Outcome {
        max_speed: sim.state.vel.iter().fold(0.0, |m, v| m.max(v.norm())),
        max_density_error: max_err,
        lowest_y: sim.state.pos.iter().fold(f64::INFINITY, |m, x| m.min(x[1])),
    }
}

fn tank() -> TankBox<2> {
    TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(WIDTH, 1.0), open_top: true }
}

fn assert_at_rest(name: &str, o: Outcome, fraction: f64) {
    let bound = fraction * (G * DEPTH).sqrt();
    println!(
        "{name}: max speed after 1 s {:.4} m/s (bound {bound:.4}), max |rho/rho0-1| {:.4}, lowest y {:.4}",
        o.max_speed, o.max_density_error, o.lowest_y
    );
    assert!(o.max_speed < bound, "{name}: max speed {} >= {bound}", o.max_speed);
    assert!(o.lowest_y > 0.0, "{name}: a particle went through the floor (y = {})", o.lowest_y);
}

#[test]
fn still_water_with_fixed_layers() {
    let walls = FixedLayers::tank(&tank(), DX, 4, RHO0 * DX * DX).unwrap();
    assert_at_rest("fixed_layers", still_water(walls), 1e-3);
}

#[test]
fn still_water_with_mirror_ghosts() {
    let ghosts =
        MirrorGhosts::tank(&tank(), Kernel::<2>::support(&CubicSpline, 1.3 * DX), Slip::FreeSlip).unwrap();
    assert_at_rest("ghost_free_slip", still_water(ghosts), 1e-3);
}

#[test]
fn still_water_with_lennard_jones() {
    let points = tank().surface_points(DX / 2.0).unwrap();
    let lj = LennardJones::new(points, DX / 2.0, 5.0 * G * DEPTH).unwrap();
    assert_at_rest("lennard_jones", still_water(lj), 2e-2);
}
