//! Particle packing: relax an initial distribution towards a uniform one
//! before a run, by the pseudo-time shifting of Colagrossi et al. (2012),
//! Comput. Phys. Commun. 183:1641, and Lind et al. (2012), J. Comput.
//! Phys. 231:1499.

use sph_core::{CellList, Domain, Kernel, NeighbourList, Result, Vector};

/// Shift `pos` for `iterations` pseudo-time steps down the gradient of
/// the particle concentration `C_i = sum_j V W_ij` (`V = dx^D`, the
/// kernel at smoothing length `h`):
///
/// ```text
/// dr_i = -D grad C_i = -D sum_j V grad_i W_ij,    D = 0.1 dx^2,
/// ```
///
/// each shift cut to `0.1 dx`. `D / dx^2 = 0.1` keeps the pseudo-time
/// diffusion of `C` explicit-stable. Periodic axes of `domain` wrap; the
/// positions stay in the box. A lattice is a fixed point: packing pays
/// from a disordered start, where it leaves an isotropic, uniform
/// distribution (a glass) instead of a lattice that a shear flow deforms.
pub fn relax<const D: usize, K: Kernel<D>>(
    kernel: &K,
    h: f64,
    dx: f64,
    domain: &Domain<D>,
    pos: &mut [Vector<D>],
    iterations: usize,
) -> Result<()> {
    let n = pos.len();
    let volume = dx.powi(D as i32);
    let diffusion = 0.1 * dx * dx;
    let cap = 0.1 * dx;
    let mut cells = CellList::build(pos, kernel.support(h), domain)?;
    let mut nl = NeighbourList::new();
    let mut shift = vec![Vector::<D>::zeros(); n];
    for _ in 0..iterations {
        cells.rebuild(pos, kernel.support(h), domain)?;
        nl.build_with_kernel(pos, n, kernel, h, domain, &cells, usize::MAX);
        for (i, s) in shift.iter_mut().enumerate() {
            let mut g = Vector::<D>::zeros();
            for (&j, &fac) in nl.neighbours(i).iter().zip(nl.grad_factors(i)) {
                g += domain.min_image(pos[i] - pos[j as usize]) * (fac * volume);
            }
            let d = g * -diffusion;
            let len = d.norm();
            *s = if len > cap { d * (cap / len) } else { d };
        }
        for (x, s) in pos.iter_mut().zip(&shift) {
            *x = domain.wrap(*x + s);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_kernels::WendlandC4;

    /// The spread (max - min) of `C_i = sum_j dx^2 W_ij` over the box.
    fn spread(pos: &[Vector<2>], h: f64, dx: f64, domain: &Domain<2>) -> f64 {
        let k = WendlandC4;
        let cells = CellList::build(pos, Kernel::<2>::support(&k, h), domain).unwrap();
        let mut nl = NeighbourList::new();
        nl.build_with_kernel(pos, pos.len(), &k, h, domain, &cells, usize::MAX);
        let c: Vec<f64> = (0..pos.len())
            .map(|i| {
                let own = Kernel::<2>::w(&k, 0.0, h);
                let sum: f64 = nl
                    .neighbours(i)
                    .iter()
                    .map(|&j| Kernel::<2>::w(&k, domain.min_image(pos[i] - pos[j as usize]).norm(), h))
                    .sum();
                dx * dx * (own + sum)
            })
            .collect();
        c.iter().fold(f64::MIN, |m, &x| m.max(x)) - c.iter().fold(f64::MAX, |m, &x| m.min(x))
    }

    fn lattice(m: usize, dx: f64, jitter: f64) -> Vec<Vector<2>> {
        let mut z: u64 = 12345;
        let mut next = || {
            z = z.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        (0..m * m)
            .map(|q| {
                Vector::<2>::new(
                    ((q % m) as f64 + 0.5 + jitter * next()) * dx,
                    ((q / m) as f64 + 0.5 + jitter * next()) * dx,
                )
            })
            .collect()
    }

    #[test]
    fn packing_evens_out_a_disordered_start_and_keeps_a_lattice() {
        let (m, dx) = (20, 0.05);
        let h = 1.5 * dx;
        let l = m as f64 * dx;
        let domain = Domain::periodic(Vector::<2>::zeros(), Vector::<2>::new(l, l), [true, true]).unwrap();
        let mut pos = lattice(m, dx, 1.0);
        let before = spread(&pos, h, dx, &domain);
        relax(&WendlandC4, h, dx, &domain, &mut pos, 300).unwrap();
        let after = spread(&pos, h, dx, &domain);
        assert!(after < 0.1 * before, "concentration spread {before} before packing, {after} after");
        assert!(pos.iter().all(|x| (0..2).all(|k| x[k] >= 0.0 && x[k] < l)));
        let start = lattice(m, dx, 0.0);
        let mut still = start.clone();
        relax(&WendlandC4, h, dx, &domain, &mut still, 50).unwrap();
        let moved = still.iter().zip(&start).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        assert!(moved < 1e-12 * l, "a lattice moved by {moved}");
    }
}
