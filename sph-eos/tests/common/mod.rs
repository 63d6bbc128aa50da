//! Shared by the ISPH tests.

// each test file compiles this module and uses a part of it
#![allow(dead_code)]

use sph_core::{CellList, Domain, Kernel, NeighbourList, Vector};
use sph_kernels::CubicSpline;

/// Summation densities `sum_j m W_ij` (self included) with the cubic
/// spline.
pub fn densities(pos: &[Vector<2>], m: f64, h: f64, domain: &Domain<2>) -> Vec<f64> {
    let k = CubicSpline;
    let cells = CellList::build(pos, Kernel::<2>::support(&k, h), domain).unwrap();
    let mut nl = NeighbourList::new();
    nl.build_with_kernel(pos, pos.len(), &k, h, domain, &cells, usize::MAX);
    (0..pos.len())
        .map(|i| m * Kernel::<2>::w(&k, 0.0, h) + nl.kernel_values(i).iter().map(|w| m * w).sum::<f64>())
        .collect()
}

/// A square patch of fluid with a converging velocity field.
pub struct Patch {
    pub pos: Vec<Vector<2>>,
    pub vel: Vec<Vector<2>>,
    pub m: f64,
    pub h: f64,
    pub domain: Domain<2>,
}

/// An `n x n` patch of fluid of density `rho0` (spacing `1 / n`, `h = 1.3
/// dx`), jittered by `jitter` (seed 2024), in `domain`, with the velocity
/// field `u = 0.2 (sin 2 pi x, sin 2 pi y)`, converging at the centre (by
/// about 1 % per step of 4 ms at n = 24).
pub fn converging_patch(n: usize, rho0: f64, jitter: f64, domain: Domain<2>) -> Patch {
    let dx = 1.0 / n as f64;
    let pos = jittered_lattice(n, dx, jitter, 2024);
    let tau = 2.0 * std::f64::consts::PI;
    let vel = pos.iter().map(|x| 0.2 * Vector::<2>::new((tau * x[0]).sin(), (tau * x[1]).sin())).collect();
    Patch { pos, vel, m: rho0 * dx * dx, h: 1.3 * dx, domain }
}

/// Largest relative compression after one step of `dt` from the patch's
/// positions with velocities `vel`, against the mean density of its
/// interior before the step (what the schemes call `rho0`: a jittered
/// lattice starts with particles above it).
pub fn max_compression(s: &Patch, vel: &[Vector<2>], dt: f64) -> f64 {
    let before = densities(&s.pos, s.m, s.h, &s.domain);
    let inner: Vec<f64> = s
        .pos
        .iter()
        .zip(&before)
        .filter(|(x, _)| x.iter().all(|c| (0.25..0.75).contains(c)))
        .map(|(_, d)| *d)
        .collect();
    let mean = inner.iter().sum::<f64>() / inner.len() as f64;
    let moved: Vec<Vector<2>> = s.pos.iter().zip(vel).map(|(x, v)| x + v * dt).collect();
    let after = densities(&moved, s.m, s.h, &s.domain);
    after.iter().map(|a| a / mean - 1.0).fold(0.0, f64::max)
}

/// Largest relative compression after one step of `dt` from the patch's
/// positions with velocities `vel` of the particles of its inner half
/// (`[0.25, 0.75)^2`, whose support the free surface does not cut),
/// each against its own density before the step: what the implicit
/// schemes call `rho0` for a particle, which takes its own kernel sum at
/// rest as its reference (a jittered lattice is at rest as it starts).
pub fn max_own_compression(s: &Patch, vel: &[Vector<2>], dt: f64) -> f64 {
    let before = densities(&s.pos, s.m, s.h, &s.domain);
    let moved: Vec<Vector<2>> = s.pos.iter().zip(vel).map(|(x, v)| x + v * dt).collect();
    let after = densities(&moved, s.m, s.h, &s.domain);
    s.pos
        .iter()
        .zip(before.iter().zip(&after))
        .filter(|(x, _)| x.iter().all(|c| (0.25..0.75).contains(c)))
        .map(|(_, (b, a))| a / b - 1.0)
        .fold(0.0, f64::max)
}

/// An `n x n` lattice of spacing `dx` in `[0, n dx]^2`, each coordinate
/// moved by up to `jitter dx / 2` from a fixed-seed LCG (row by row, x then
/// y), so that a test draws the same particles on every run.
pub fn jittered_lattice(n: usize, dx: f64, jitter: f64, seed: u64) -> Vec<Vector<2>> {
    let mut seed = seed;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let mut pos = Vec::with_capacity(n * n);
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
