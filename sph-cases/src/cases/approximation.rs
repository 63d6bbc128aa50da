//! The SPH approximation of a known field and its gradient on a particle
//! set: the shared core of the function-approximation cases.

use sph_core::operators::{gradient, interpolate, summation_density};
use sph_core::{CellList, Domain, Kernel, NeighbourList, PairGeometry, Result, Vector};

/// SPH estimates at the first `n_real` particles of `pos` (the rest are
/// ghost sampling points): density by summation (seed eq. 13), `f` by the
/// interpolant (eq. 5) and `grad f` by the standard gradient (eq. 6).
pub struct Approximation<const D: usize> {
    /// Summation density at the real particles.
    pub rho: Vec<f64>,
    /// `<f>_i`.
    pub f: Vec<f64>,
    /// `<grad f>_i`.
    pub grad: Vec<Vector<D>>,
}

/// Approximate `field` (given at every particle, ghosts included) with
/// kernel `k`, smoothing length `h` and equal masses `mass`.
pub fn approximate<K: Kernel<D>, const D: usize>(
    k: &K,
    pos: &[Vector<D>],
    n_real: usize,
    field: &[f64],
    h: f64,
    mass: f64,
) -> Result<Approximation<D>> {
    let n = pos.len();
    let domain = Domain::open();
    let radius = k.support(h);
    let cells = CellList::build(pos, radius, &domain)?;
    let mut nl = NeighbourList::new();
    // every particle needs its density (ghosts appear in m_j / rho_j)
    nl.build(pos, n, radius, &domain, &cells);
    let geom = PairGeometry { pos, domain: &domain, neighbours: &nl, h };
    let masses = vec![mass; n];
    let mut rho = vec![0.0; n];
    summation_density(k, &geom, &masses, &mut rho);
    let mut f = vec![0.0; n];
    interpolate(k, &geom, &masses, &rho, field, &mut f);
    let mut grad = vec![Vector::<D>::zeros(); n];
    gradient(k, &geom, &masses, &rho, field, &mut grad);
    rho.truncate(n_real);
    f.truncate(n_real);
    grad.truncate(n_real);
    Ok(Approximation { rho, f, grad })
}

/// Largest absolute value.
pub fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |m, x| m.max(x.abs()))
}

/// Root mean square.
pub fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// Least-squares slope of log(err) against log(dx): the observed order of
/// convergence.
pub fn observed_order(dx: &[f64], err: &[f64]) -> f64 {
    let xs: Vec<f64> = dx.iter().map(|d| d.ln()).collect();
    let ys: Vec<f64> = err.iter().map(|e| e.ln()).collect();
    let n = xs.len() as f64;
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}
