//! Unit behaviour of the three wall models, and a tank with moving walls.

use sph_boundary::motion::Oscillation;
use sph_boundary::{FixedLayers, LennardJones, MirrorGhosts, Plane, Slip, TankBox};
use sph_core::regularisation::Xsph;
use sph_core::viscosity::ArtificialViscosity;
use sph_core::{
    Boundary, BoundaryParticles, DensityMode, Simulation, SphConfig, SphSystem, Vector, NO_SOURCE,
};
use sph_eos::Tait;
use sph_integrate::Leapfrog;
use sph_kernels::CubicSpline;

fn unit_box() -> TankBox<2> {
    TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(1.0, 1.0), open_top: false }
}

#[test]
fn ghosts_near_a_corner_mirror_position_and_velocity() {
    for slip in [Slip::FreeSlip, Slip::NoSlip] {
        let mut g = MirrorGhosts::tank(&unit_box(), 0.2, slip).unwrap();
        let mut out = BoundaryParticles::default();
        let x = Vector::<2>::new(0.05, 0.1);
        let v = Vector::<2>::new(0.3, -0.7);
        let far = Vector::<2>::new(0.5, 0.5);
        g.particles(0.0, &[x, far], &[v, v], &[2.0, 2.0], &mut out).unwrap();
        assert_eq!(out.len(), 3, "{slip:?}: left, floor and corner images");
        assert!(out.source.iter().all(|&s| s == 0));
        assert!(out.mass.iter().all(|&m| m == 2.0));
        let find = |p: Vector<2>| out.pos.iter().position(|q| (q - p).norm() < 1e-14).expect("image present");
        let left = find(Vector::<2>::new(-0.05, 0.1));
        let floor = find(Vector::<2>::new(0.05, -0.1));
        let corner = find(Vector::<2>::new(-0.05, -0.1));
        match slip {
            Slip::FreeSlip => {
                assert_eq!(out.vel[left], Vector::<2>::new(-0.3, -0.7));
                assert_eq!(out.vel[floor], Vector::<2>::new(0.3, 0.7));
                assert_eq!(out.vel[corner], Vector::<2>::new(-0.3, 0.7));
            }
            Slip::NoSlip => {
                for k in [left, floor] {
                    assert_eq!(out.vel[k], -v);
                }
                // reversed twice
                assert_eq!(out.vel[corner], v);
            }
        }
    }
}

#[test]
fn planes_must_have_unit_normals() {
    let p = Plane { point: Vector::<2>::zeros(), normal: Vector::<2>::new(0.0, 2.0) };
    let e = MirrorGhosts::new(vec![p], 0.1, Slip::FreeSlip).unwrap_err().to_string();
    assert!(e.contains("unit vector"), "{e}");
}

#[test]
fn lennard_jones_repels_inside_r0_only() {
    let lj = LennardJones::new(vec![Vector::<2>::zeros()], 0.1, 10.0).unwrap();
    let up = Vector::<2>::new(0.0, 1.0);
    assert!(lj.force(&(up * 0.05))[1] > 0.0, "repulsive inside r0");
    assert!(lj.force(&(up * 0.1)).norm() == 0.0, "zero at r0");
    assert!(lj.force(&(up * 0.2)).norm() == 0.0, "zero beyond r0");
    // eq. (4.4): D [(r0/r)^12 - (r0/r)^4] / r
    let f = lj.force(&(up * 0.05))[1];
    assert!((f - 10.0 * (2f64.powi(12) - 2f64.powi(4)) / 0.05).abs() < 1e-9 * f);
    let mut wall =
        LennardJones::new(vec![Vector::<2>::zeros(), Vector::<2>::new(1.0, 0.0)], 0.1, 10.0).unwrap();
    let mut acc = vec![Vector::<2>::zeros(); 2];
    wall.add_accelerations(0.0, &[up * 0.05, Vector::<2>::new(0.5, 0.5)], &mut acc).unwrap();
    assert!(acc[0][1] > 0.0 && acc[1].norm() == 0.0);
}

#[test]
fn wall_layers_fill_corners_and_leave_the_tank_empty() {
    let tank = unit_box();
    let dx = 0.1;
    let walls = tank.wall_layers(dx, 2).unwrap();
    // (10 + 4)^2 - 10^2 lattice sites around a closed 1 m box
    assert_eq!(walls.len(), 14 * 14 - 100);
    assert!(walls.iter().all(|x| x[0] < 0.0 || x[0] > 1.0 || x[1] < 0.0 || x[1] > 1.0));
    assert!(walls.iter().any(|x| (x - Vector::<2>::new(-0.15, -0.15)).norm() < 1e-12), "corner filled");
    let e = tank.wall_layers(dx, 0).unwrap_err().to_string();
    assert!(e.contains("at least one layer"), "{e}");
}

#[test]
fn moving_walls_report_their_motion_and_carry_the_fluid() {
    // A closed box shaken sideways: wall particles follow the prescribed
    // motion and no fluid particle leaves the moving box.
    let dx = 0.025;
    let tank = TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(0.5, 0.5), open_top: false };
    let shake =
        Oscillation { amplitude: Vector::<2>::new(0.02, 0.0), omega: 2.0 * std::f64::consts::PI * 2.0 };
    let mut walls = FixedLayers::tank(&tank, dx, 3, 1000.0 * dx * dx).unwrap().with_motion(shake);
    let mut out = BoundaryParticles::default();
    walls.particles(0.125, &[], &[], &[], &mut out).unwrap();
    assert!(out.source.iter().all(|&s| s == NO_SOURCE));
    let x0 = walls.reference_positions()[0];
    assert!((out.pos[0] - (x0 + Vector::<2>::new(0.02, 0.0))).norm() < 1e-12, "at a quarter period");
    assert!(out.vel[0].norm() < 1e-12, "at rest at the extreme");
    assert!((walls.max_wall_speed(0.0) - 0.02 * 4.0 * std::f64::consts::PI).abs() < 1e-12);

    let (nx, ny) = (20, 10);
    let pos: Vec<Vector<2>> = (0..nx * ny)
        .map(|k| Vector::<2>::new(((k % nx) as f64 + 0.5) * dx, ((k / nx) as f64 + 0.5) * dx))
        .collect();
    let n = pos.len();
    let mut cfg = SphConfig::new(1.3 * dx);
    cfg.gravity = Vector::<2>::new(0.0, -9.81);
    cfg.density = DensityMode::Continuity;
    cfg.viscosity = ArtificialViscosity { alpha: 0.1, beta: 0.0 }.into();
    cfg.regularisation.xsph = Some(Xsph { epsilon: 0.5 });
    let eos = Tait::new(1000.0, 10.0 * (2.0f64 * 9.81 * 0.25).sqrt()).unwrap();
    let sys = SphSystem::new(CubicSpline, eos, walls, cfg, vec![1000.0 * dx * dx; n]).unwrap();
    let state = sys.initial_state(pos, vec![Vector::<2>::zeros(); n]).unwrap();
    let mut sim = Simulation::new(sys, Leapfrog::default(), state, None).unwrap();
    let mut moved: f64 = 0.0;
    while sim.time < 0.5 {
        sim.advance().unwrap();
        let offset = 0.02 * (shake.omega * sim.time).sin();
        for x in &sim.state.pos {
            let rel = x[0] - offset;
            assert!(
                rel > -0.25 * dx && rel < 0.5 + 0.25 * dx,
                "fluid left the moving box: x - offset = {rel}"
            );
            assert!(x[1] > -0.25 * dx, "fluid fell through the floor: y = {}", x[1]);
        }
        let vx_mean: f64 = sim.state.vel.iter().map(|v| v[0]).sum::<f64>() / n as f64;
        moved = moved.max(vx_mean.abs());
    }
    assert!(moved > 0.05, "the walls did not move the fluid (mean |vx| {moved})");
}
