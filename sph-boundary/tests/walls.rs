//! Unit behaviour of the three wall models, and a tank with moving walls.

use sph_boundary::motion::Oscillation;
use sph_boundary::{FixedLayers, LennardJones, MirrorGhosts, Plane, Slip, TankBox};
use sph_core::regularisation::Xsph;
use sph_core::viscosity::ArtificialViscosity;
use sph_core::{
    Boundary, BoundaryParticles, DensityMode, DynamicalSystem, EquationOfState, MirrorPressure, OdeState,
    ParticleKind, Simulation, SphConfig, SphSystem, Vector, WallPressure, NO_SOURCE,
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
        // the velocity continuity sees is the free-slip mirror under either
        // slip; the slip is what the viscous terms are told
        assert_eq!(out.vel[left], Vector::<2>::new(-0.3, -0.7));
        assert_eq!(out.vel[floor], Vector::<2>::new(0.3, 0.7));
        assert_eq!(out.vel[corner], Vector::<2>::new(-0.3, 0.7));
        // each image maps any vector of its source as it did the velocity
        // (what a projection's predicted velocity and accelerations take)
        let a = Vector::<2>::new(2.0, 5.0);
        assert_eq!(g.mirror_vector(left, a), Vector::<2>::new(-2.0, 5.0));
        assert_eq!(g.mirror_vector(floor, a), Vector::<2>::new(2.0, -5.0));
        assert_eq!(g.mirror_vector(corner, a), Vector::<2>::new(-2.0, -5.0));
        assert_eq!(g.mirror_viscous_slip(), slip);
        assert_eq!(g.mirror_pressure(), MirrorPressure::Hydrostatic);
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

/// A column of water at rest in hydrostatic balance, `p = rho0 g (H - y)`,
/// in `walls` (generalized walls, or mirror ghosts), evaluated once at
/// time `t`: the fluid positions and the system's particles.
fn walls_under_a_column<B: Boundary<2>>(
    walls: B,
    t: f64,
) -> (usize, Vec<Vector<2>>, Vec<f64>, Vec<ParticleKind>) {
    let (dx, depth, rho0, g) = (0.05, 0.5, 1000.0, 9.81);
    let (nx, ny) = (10, (depth / dx) as usize);
    let pos: Vec<Vector<2>> = (0..nx * ny)
        .map(|k| Vector::<2>::new(((k % nx) as f64 + 0.5) * dx, ((k / nx) as f64 + 0.5) * dx))
        .collect();
    let n = pos.len();
    let mut cfg = SphConfig::new(1.3 * dx);
    cfg.gravity = Vector::<2>::new(0.0, -g);
    cfg.density = DensityMode::Continuity;
    cfg.viscosity = ArtificialViscosity { alpha: 0.1, beta: 0.0 }.into();
    // stiff: rho/rho0 - 1 <= rho0 g H / (rho0 c0^2) = 5e-8
    let eos = Tait::new(rho0, 1e4).unwrap();
    let sys = SphSystem::new(CubicSpline, eos, walls, cfg, vec![rho0 * dx * dx; n]).unwrap();
    let mut state = sys.initial_state(pos, vec![Vector::<2>::zeros(); n]).unwrap();
    for (rho, x) in state.rho.iter_mut().zip(&state.pos) {
        *rho = eos.density_from_pressure(rho0 * g * (depth - x[1]));
    }
    let mut sim = Simulation::new(sys, Leapfrog::default(), state, None).unwrap();
    sim.time = t;
    let p = sim.refresh().unwrap();
    (n, p.pos.clone(), p.p.clone(), p.kind.clone())
}

#[test]
fn generalized_walls_extrapolate_a_hydrostatic_pressure_exactly() {
    // For a linear p_f = rho0 g (H - y_f), Adami et al.'s eq. (27) gives
    // p_f + rho0 g . (x_w - x_f) = rho0 g (H - y_w) for every fluid
    // neighbour, so every wall particle below the surface carries the
    // hydrostatic pressure at its own depth; the tolerance is the fluid's
    // compressibility, |rho/rho0 - 1| <= 5e-8, times rho0 g kappa h.
    let (dx, rho0, g, depth) = (0.05, 1000.0, 9.81, 0.5);
    let tank = TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(0.5, 1.0), open_top: true };
    let walls = FixedLayers::tank(&tank, dx, 3, rho0 * dx * dx)
        .unwrap()
        .with_pressure(WallPressure::Extrapolated(Slip::NoSlip));
    assert_eq!(walls.name(), "generalized_walls");
    let (n, pos, p, kind) = walls_under_a_column(walls, 0.0);
    let mut checked = 0;
    for k in n..pos.len() {
        assert_eq!(kind[k], ParticleKind::Wall);
        let expected = (rho0 * g * (depth - pos[k][1])).max(0.0);
        // wall particles with fluid in their support, below the surface
        // (above it the clamp and the missing fluid take over)
        if pos[k][1] < depth - 2.6 * dx && p[k] > 0.0 {
            assert!(
                (p[k] - expected).abs() < 1e-6 * rho0 * g * 2.6 * dx + 1e-9,
                "wall {k}: {} vs {expected}",
                p[k]
            );
            checked += 1;
        }
    }
    assert!(checked > 50, "only {checked} wall particles checked");
}

#[test]
fn mirror_ghosts_continue_the_hydrostatic_pressure_across_the_walls() {
    // p_g = p_i + rho_i g . (x_g - x_i): for p_i = rho0 g (H - y_i) each
    // image carries the hydrostatic pressure at its own depth (below the
    // floor too), to the fluid's compressibility (5e-8) times rho0 g 2 dx;
    // a plain mirror carries the source's.
    let (dx, rho0, g, depth) = (0.05, 1000.0, 9.81, 0.5);
    let tank = TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(0.5, 1.0), open_top: true };
    for pressure in [MirrorPressure::Hydrostatic, MirrorPressure::Mirrored] {
        let ghosts = MirrorGhosts::tank(&tank, 2.0 * 1.3 * dx, Slip::NoSlip).unwrap().with_pressure(pressure);
        let (n, pos, p, kind) = walls_under_a_column(ghosts, 0.0);
        let (mut below_floor, mut beside) = (0, 0);
        for k in n..pos.len() {
            assert_eq!(kind[k], ParticleKind::Ghost);
            let expected = match pressure {
                MirrorPressure::Hydrostatic => rho0 * g * (depth - pos[k][1]),
                // the source sits at |y| (images across the floor) or at y
                MirrorPressure::Mirrored => rho0 * g * (depth - pos[k][1].abs()),
            };
            assert!(
                (p[k] - expected).abs() < 1e-6 * rho0 * g * 2.0 * dx,
                "image {k} at {:?}: {} vs {expected}",
                pos[k],
                p[k]
            );
            if pos[k][1] < 0.0 {
                below_floor += 1;
            } else {
                beside += 1;
            }
        }
        assert!(
            below_floor >= 20 && beside >= 20,
            "{below_floor} images below the floor, {beside} beside the walls"
        );
    }
}

#[test]
fn generalized_walls_feel_the_wall_acceleration() {
    // A tank accelerated upwards at a: the wall pressure takes g - a_w, so
    // a floor particle at y_w < 0 carries rho0 a (y~ - y_w) more, y~ the
    // kernel-weighted height of its fluid neighbours: above the lowest
    // fluid row (y = dx/2) and within the support, 2.6 dx. x = x0 + A sin(w t) with A w^2 = a, at
    // w t = 3 pi / 2: displaced by -A = -1e-12 m, accelerating at +a.
    let (dx, rho0, a): (f64, f64, f64) = (0.05, 1000.0, 5.0);
    let amplitude = 1e-12;
    let omega = (a / amplitude).sqrt();
    let t = 1.5 * std::f64::consts::PI / omega;
    let tank = TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(0.5, 1.0), open_top: true };
    let build = || {
        FixedLayers::tank(&tank, dx, 3, rho0 * dx * dx)
            .unwrap()
            .with_pressure(WallPressure::Extrapolated(Slip::NoSlip))
    };
    let shaken = build().with_motion(Oscillation { amplitude: Vector::<2>::new(0.0, amplitude), omega });
    let acc = shaken.wall_acceleration(0, t);
    assert!((acc - Vector::<2>::new(0.0, a)).norm() < 1e-6 * a, "{acc}");
    let (n, pos, p_rest, _) = walls_under_a_column(build(), t);
    let (_, _, p_up, _) = walls_under_a_column(shaken, t);
    let mut checked = 0;
    for k in n..pos.len() {
        if pos[k][1] < 0.0 && pos[k][0] > 0.0 && pos[k][0] < 0.5 && p_rest[k] > 0.0 {
            let extra = (p_up[k] - p_rest[k]) / (rho0 * a);
            let y = pos[k][1];
            assert!(extra > 0.5 * dx - y - 1e-9 && extra < 2.6 * dx + 1e-9, "wall {k} at y {y}: {extra}");
            checked += 1;
        }
    }
    assert!(checked > 10, "only {checked} floor particles checked");
}

#[test]
fn no_slip_ghosts_drag_a_sliding_layer_in_the_viscous_term_only() {
    // A layer sliding at u = (1, 0) over a ghost floor, no gravity, at rho0
    // (p = 0), laminar viscosity. Free slip: the images slide along, no
    // force, no compression. No slip: the viscous term sees the images at
    // -u and drags the layer back; continuity still sees the free-slip
    // image, so the density stays at rho0 (a reversed velocity there
    // would compress the fluid along the wall).
    let (dx, rho0) = (0.05, 1000.0);
    let tank = TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(1.0, 1.0), open_top: true };
    let pos: Vec<Vector<2>> = (0..40)
        .map(|k| Vector::<2>::new(((k % 10) as f64 + 5.5) * dx, ((k / 10) as f64 + 0.5) * dx))
        .collect();
    let n = pos.len();
    let mut dv = Vec::new();
    for slip in [Slip::FreeSlip, Slip::NoSlip] {
        let ghosts = MirrorGhosts::tank(&tank, 2.0 * 1.3 * dx, slip).unwrap();
        let mut cfg = SphConfig::new(1.3 * dx);
        cfg.gravity = Vector::<2>::zeros();
        cfg.density = DensityMode::Continuity;
        cfg.viscosity = sph_core::viscosity::LaminarViscosity { nu: 1e-2 }.into();
        let eos = Tait::new(rho0, 10.0).unwrap();
        let mut sys = SphSystem::new(CubicSpline, eos, ghosts, cfg, vec![rho0 * dx * dx; n]).unwrap();
        let state = sys.initial_state(pos.clone(), vec![Vector::<2>::new(1.0, 0.0); n]).unwrap();
        let mut rate = state.zeros_like();
        sys.rate(0.0, 1e-4, &state, &mut rate).unwrap();
        let drag = -(0..10).map(|i| rate.vel[i][0]).sum::<f64>() / 10.0;
        let drho = rate.rho[..n].iter().fold(0.0f64, |m, r| m.max(r.abs()));
        assert!(drho < 1e-9 * rho0, "{slip:?}: drho/dt = {drho}");
        dv.push(drag);
    }
    assert!(dv[0].abs() < 1e-12, "free slip drags the bottom row: {}", dv[0]);
    // nu u / (dx/2)^2 is its scale: 16 m/s^2
    assert!(dv[1] > 1.0, "no slip barely drags the bottom row: {}", dv[1]);
}

#[test]
fn own_density_walls_diffuse_towards_the_fluids_hydrostatic_profile() {
    // Fixed layers that carry their own density, under Antuono's delta-SPH:
    // for a hydrostatic column whose wall densities continue the fluid's
    // profile, the diffusion across fluid-wall pairs vanishes (to the
    // 0.01 h^2 regularisation of psi, at most 0.01 h^2 / (dx^2 + 0.01 h^2)
    // = 1.7 % of a nearest pair's term, on a pair difference of
    // rho0 g dx / c0^2 = 1.2 kg/m^3); walls 5 kg/m^3 too dense are pulled
    // back down and push their fluid neighbours up. At rest, continuity
    // adds nothing, so the rates are the diffusion's alone. Before the
    // fluid-wall pairs were diffused, the wall rows' rate was zero either
    // way.
    let (dx, depth, rho0, g, c0) = (0.05, 0.5, 1000.0, 9.81, 20.0);
    let tank = TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(0.5, 1.0), open_top: true };
    let (nx, ny) = (10, (depth / dx) as usize);
    let pos: Vec<Vector<2>> = (0..nx * ny)
        .map(|k| Vector::<2>::new(((k % nx) as f64 + 0.5) * dx, ((k / nx) as f64 + 0.5) * dx))
        .collect();
    let n = pos.len();
    let eos = Tait::new(rho0, c0).unwrap();
    let hydrostatic = |y: f64| eos.density_from_pressure(rho0 * g * (depth - y));
    let mut rates = Vec::new();
    for raise in [0.0, 5.0] {
        let walls = FixedLayers::tank(&tank, dx, 3, rho0 * dx * dx).unwrap();
        let wall_pos = walls.reference_positions().to_vec();
        let mut cfg = SphConfig::new(1.3 * dx);
        cfg.gravity = Vector::<2>::new(0.0, -g);
        cfg.density = DensityMode::Continuity;
        cfg.density_diffusion = sph_core::diffusion::Antuono { delta: 0.1 }.into();
        let mut sys = SphSystem::new(CubicSpline, eos, walls, cfg, vec![rho0 * dx * dx; n]).unwrap();
        let mut state = sys.initial_state(pos.clone(), vec![Vector::<2>::zeros(); n]).unwrap();
        for (i, x) in pos.iter().enumerate() {
            state.rho[i] = hydrostatic(x[1]);
        }
        for (k, x) in wall_pos.iter().enumerate() {
            state.rho[n + k] = hydrostatic(x[1]) + raise;
        }
        let mut rate = state.zeros_like();
        sys.rate(0.0, 1e-4, &state, &mut rate).unwrap();
        // rows well below the surface (the wall density's clamp at rho0 and
        // the surface take over above)
        let deep = |y: f64| y < depth - 2.6 * dx;
        let wall: Vec<f64> =
            (0..wall_pos.len()).filter(|&k| deep(wall_pos[k][1])).map(|k| rate.rho[n + k]).collect();
        let fluid_near: Vec<f64> = (0..n)
            .filter(|&i| deep(pos[i][1]) && wall_pos.iter().any(|w| (w - pos[i]).norm() < 1.01 * dx))
            .map(|i| rate.rho[i])
            .collect();
        rates.push((wall, fluid_near));
    }
    let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    let (still_wall, still_fluid) = &rates[0];
    let (raised_wall, raised_fluid) = &rates[1];
    let scale = max_abs(raised_wall);
    assert!(scale > 0.0, "no diffusion reaches the wall rows");
    assert!(
        max_abs(still_wall) < 0.05 * scale,
        "hydrostatic walls diffuse: {} vs {scale}",
        max_abs(still_wall)
    );
    assert!(max_abs(still_fluid) < 0.05 * scale, "hydrostatic fluid diffuses: {}", max_abs(still_fluid));
    // the walls with fluid in their support are pulled down, their fluid up
    let touching: Vec<f64> = raised_wall.iter().copied().filter(|r| r.abs() > 0.05 * scale).collect();
    assert!(touching.len() > 20, "only {} wall rows feel the fluid", touching.len());
    assert!(touching.iter().all(|&r| r < 0.0), "a raised wall density is pushed further up");
    // the fluid row next to the walls gains (the next row, whose density
    // gradient the raised walls tilt, may lose)
    assert!(raised_fluid.iter().all(|&r| r > 0.0), "fluid next to denser walls loses density");
}
