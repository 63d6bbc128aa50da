//! Shared by the ISPH tests.

use sph_core::Vector;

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
