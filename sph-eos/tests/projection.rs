//! The ISPH projection makes a velocity field (nearly) divergence free.

mod common;

use sph_core::{
    CellList, DensityMode, Domain, DynamicalSystem, Kernel, NeighbourList, NoBoundary, OdeState, SphConfig,
    SphSystem, Vector,
};
use sph_eos::{PressureSolver, Projection};
use sph_kernels::CubicSpline;

const N: usize = 24;

/// Discrete SPH divergence `-(1/rho_i) sum_j m_j (u_i - u_j) . grad W_ij`, RMS.
fn rms_divergence(pos: &[Vector<2>], vel: &[Vector<2>], m: f64, rho: f64, h: f64, domain: &Domain<2>) -> f64 {
    let k = CubicSpline;
    let cells = CellList::build(pos, Kernel::<2>::support(&k, h), domain).unwrap();
    let mut nl = NeighbourList::new();
    nl.build_with_kernel(pos, pos.len(), &k, h, domain, &cells, usize::MAX);
    let mut s = 0.0;
    for i in 0..pos.len() {
        let mut div = 0.0;
        for (&j, &fac) in nl.neighbours(i).iter().zip(nl.grad_factors(i)) {
            let j = j as usize;
            let d = domain.min_image(pos[i] - pos[j]);
            div += m * (vel[i] - vel[j]).dot(&d) * fac;
        }
        s += (div / rho).powi(2);
    }
    (s / pos.len() as f64).sqrt()
}

fn check(solver: PressureSolver, jitter: f64) -> f64 {
    let dx = 1.0 / N as f64;
    let h = 1.3 * dx;
    let rho0 = 1000.0;
    let m = rho0 * dx * dx;
    // a perturbed lattice in a periodic box
    let pos = common::jittered_lattice(N, dx, jitter, 12345);
    let tau = 2.0 * std::f64::consts::PI;
    let vel: Vec<Vector<2>> =
        pos.iter().map(|x| Vector::<2>::new(0.1 * (tau * x[0]).sin(), 0.1 * (tau * x[1]).cos())).collect();
    let domain = Domain::periodic(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), [true, true]).unwrap();
    let mut cfg = SphConfig::new(h);
    cfg.domain = domain;
    cfg.density = DensityMode::Continuity;
    let isph = Projection::new(rho0, 1.0)
        .unwrap()
        .with_density_relaxation(0.0)
        .unwrap()
        .with_solver(solver)
        .unwrap();
    let mut sys = SphSystem::new(CubicSpline, isph, NoBoundary, cfg, vec![m; pos.len()]).unwrap();
    let state = sys.initial_state(pos.clone(), vel.clone()).unwrap();
    let dt = 1e-3;
    let mut r = state.zeros_like();
    sys.rate(0.0, dt, &state, &mut r).unwrap();
    let projected: Vec<Vector<2>> = vel.iter().zip(&r.vel).map(|(v, a)| v + a * dt).collect();
    // the field is a pure gradient: the projection must remove all of it,
    // dt |a_p| ~ |u| = 0.1 sqrt(2)
    let amax = r.vel.iter().fold(0.0f64, |a, b| a.max(b.norm()));
    assert!(
        (amax * dt / (0.1 * 2f64.sqrt()) - 1.0).abs() < 0.1 + 2.0 * jitter,
        "max dt |a_p| = {}",
        amax * dt
    );
    let before = rms_divergence(&pos, &vel, m, rho0, h, &domain);
    let after = rms_divergence(&pos, &projected, m, rho0, h, &domain);
    println!(
        "{solver:?}, jitter {jitter} dx: rms divergence {before:.4e} -> {after:.4e} (x{:.2})",
        before / after
    );
    before / after
}

/// Lattice perturbed by up to +-0.05 dx in each direction (jitter 0.1 dx).
#[test]
fn one_projection_cuts_the_divergence_tenfold_cholesky() {
    let ratio = check(PressureSolver::Cholesky, 0.1);
    assert!(ratio >= 10.0, "divergence reduced only {ratio}x");
}

#[test]
fn one_projection_cuts_the_divergence_tenfold_cg() {
    let ratio = check(PressureSolver::ConjugateGradient { tolerance: 1e-10, max_iterations: 10_000 }, 0.1);
    assert!(ratio >= 10.0, "divergence reduced only {ratio}x");
}

/// A rougher lattice (+-0.1 dx): reported, and held to 5x.
#[test]
fn projection_on_a_rougher_lattice() {
    let ratio = check(PressureSolver::Cholesky, 0.2);
    assert!(ratio >= 5.0, "divergence reduced only {ratio}x");
}

/// An N x N lattice at spacing `dx` with every other column shifted by
/// `squeeze dx` (pairs of columns closer together).
fn paired_columns(dx: f64, squeeze: f64) -> Vec<Vector<2>> {
    let mut pos = Vec::new();
    for j in 0..N {
        for i in 0..N {
            let x = (i as f64 + 0.5 + if i % 2 == 0 { squeeze } else { -squeeze }) * dx;
            pos.push(Vector::<2>::new(x, (j as f64 + 0.5) * dx));
        }
    }
    pos
}

/// Under a projection no density evolves (the rate is zero), and the
/// density the system reports is `rho0 S / S0`, the kernel sum
/// `S = sum_j m_j W_ij` relative to that of the first projection (here: a
/// full periodic lattice, every particle interior).
#[test]
fn a_projection_keeps_densities_and_reports_the_compression() {
    let dx = 1.0 / N as f64;
    let h = 1.3 * dx;
    let rho0 = 1000.0;
    let m = rho0 * dx * dx;
    let lattice = |squeeze: f64| paired_columns(dx, squeeze);
    let domain = Domain::periodic(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), [true, true]).unwrap();
    let mut cfg = SphConfig::new(h);
    cfg.domain = domain;
    let n = N * N;
    let mut sys =
        SphSystem::new(CubicSpline, Projection::new(rho0, 1.0).unwrap(), NoBoundary, cfg, vec![m; n])
            .unwrap();
    let sum = |pos: &[Vector<2>], i: usize| -> f64 {
        let k = CubicSpline;
        let cells = CellList::build(pos, Kernel::<2>::support(&k, h), &domain).unwrap();
        let mut nl = NeighbourList::new();
        nl.build_with_kernel(pos, pos.len(), &k, h, &domain, &cells, usize::MAX);
        m * Kernel::<2>::w(&k, 0.0, h) + nl.kernel_values(i).iter().map(|w| m * w).sum::<f64>()
    };
    let vel = vec![Vector::<2>::new(0.01, 0.0); n];
    let (regular, squeezed) = (lattice(0.0), lattice(0.1));
    let mut r = sys.initial_state(regular.clone(), vel.clone()).unwrap().zeros_like();
    sys.rate(0.0, 1e-3, &sys.initial_state(regular.clone(), vel.clone()).unwrap(), &mut r).unwrap();
    assert!(r.rho.iter().all(|&d| d == 0.0), "a projection must not evolve densities");
    assert!(sys.particles().rho[..n].iter().all(|&d| (d / rho0 - 1.0).abs() < 1e-12));
    let state = sys.initial_state(squeezed.clone(), vel).unwrap();
    sys.rate(1e-3, 1e-3, &state, &mut r).unwrap();
    for i in [0, 7, 300] {
        let expect = rho0 * sum(&squeezed, i) / sum(&regular, i);
        let reported = sys.particles().rho[i];
        assert!((reported / expect - 1.0).abs() < 1e-12, "particle {i}: {reported} vs {expect}");
        assert!((reported / rho0 - 1.0).abs() > 1e-3, "the squeeze must show: {reported}");
    }
}

/// An enclosed (here periodic) fluid fixes the pressure only up to a
/// constant, and its sources must sum to zero. Squeezing pairs of columns
/// changes every particle's summation density by the same amount (by
/// symmetry), so the density-invariant sources are uniform with a net sum:
/// once that mean is removed the pressure must be uniform. Pinning the
/// level without removing it piled 3.1 MPa up next to the pinned particle.
#[test]
fn an_enclosed_fluid_with_a_uniform_net_source_keeps_a_uniform_pressure() {
    let dx = 1.0 / N as f64;
    let h = 1.3 * dx;
    let rho0 = 1000.0;
    let m = rho0 * dx * dx;
    let lattice = |squeeze: f64| paired_columns(dx, squeeze);
    let mut cfg = SphConfig::new(h);
    cfg.domain = Domain::periodic(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), [true, true]).unwrap();
    let n = N * N;
    let isph = Projection::new(rho0, 1.0).unwrap().with_density_relaxation(0.5).unwrap();
    let mut sys = SphSystem::new(CubicSpline, isph, NoBoundary, cfg, vec![m; n]).unwrap();
    let vel = vec![Vector::<2>::zeros(); n];
    let first = sys.initial_state(lattice(0.0), vel.clone()).unwrap();
    let mut r = first.zeros_like();
    sys.rate(0.0, 1e-3, &first, &mut r).unwrap();
    let squeezed = sys.initial_state(lattice(0.1), vel).unwrap();
    sys.rate(1e-3, 1e-3, &squeezed, &mut r).unwrap();
    let rho = &sys.particles().rho[..n];
    let net: f64 = rho.iter().map(|r| rho0 - r).sum::<f64>() / n as f64;
    let p = &sys.particles().p[..n];
    let range =
        p.iter().fold(f64::NEG_INFINITY, |a, &v| a.max(v)) - p.iter().fold(f64::INFINITY, |a, &v| a.min(v));
    println!("net source {net:.3e} kg/m^2 per particle; pressure range {range:.3e} Pa");
    assert!(net.abs() > 1e-3, "the squeeze must give a net source: {net}");
    assert!(range < 1e-3, "non-uniform pressure: range {range} Pa");
}
