//! SPH operators, each a small function with its equation.
//!
//! Conventions (seed report = Putranto 2023, equation numbers in brackets):
//! `r_ij = x_i - x_j`, `v_ij = v_i - v_j`, `W_ij = W(|r_ij|, h)`,
//! `grad W_ij = grad_i W(r_ij)`. Loops are gather-style: each row `i` sums
//! over its own neighbour list in a fixed order, so results are the same for
//! any thread count. The self term `j = i` (not in the neighbour list) is
//! added explicitly where the operator needs it.
//!
//! The functions that loop over particles take a [`PairGeometry`] (positions,
//! periodicity and the neighbour list); the `*_pair` functions are the pair
//! terms of continuity and pressure, `#[inline]` so that the fused loops of
//! the solver compile to the same code. The plugin pair terms (viscosity,
//! density diffusion, regularisation) have their formulas in their own
//! files: [`crate::viscosity`], [`crate::diffusion`],
//! [`crate::regularisation`].

use rayon::prelude::*;

use crate::{Domain, Kernel, NeighbourList, Vector};

/// What a pair loop needs to know about where particles are.
#[derive(Debug, Clone, Copy)]
pub struct PairGeometry<'a, const D: usize> {
    /// Positions of all particles (rows first, then the others).
    pub pos: &'a [Vector<D>],
    /// Periodicity (minimum image).
    pub domain: &'a Domain<D>,
    /// Neighbour lists of the rows.
    pub neighbours: &'a NeighbourList,
    /// Smoothing length.
    pub h: f64,
}

impl<const D: usize> PairGeometry<'_, D> {
    /// `r_ij = x_i - x_j` (minimum image) and its length.
    #[inline]
    pub fn r_ij(&self, i: usize, j: usize) -> (Vector<D>, f64) {
        let d = self.domain.min_image(self.pos[i] - self.pos[j]);
        let r = d.norm();
        (d, r)
    }
}

/// Density by summation, seed eq. (13):
/// `rho_i = sum_j m_j W_ij` (self term included).
///
/// Writes `rho[i]` for every row of the neighbour list.
pub fn summation_density<K: Kernel<D>, const D: usize>(
    kernel: &K,
    geom: &PairGeometry<'_, D>,
    mass: &[f64],
    rho: &mut [f64],
) {
    let h = geom.h;
    let w0 = kernel.w(0.0, h);
    rho[..geom.neighbours.rows()].par_iter_mut().enumerate().for_each(|(i, rho_i)| {
        let mut s = mass[i] * w0;
        for &j in geom.neighbours.neighbours(i) {
            let j = j as usize;
            let (_, r) = geom.r_ij(i, j);
            s += mass[j] * kernel.w(r, h);
        }
        *rho_i = s;
    });
}

/// SPH interpolant of a field, seed eq. (5):
/// `<a>_i = sum_j (m_j / rho_j) a_j W_ij` (self term included).
pub fn interpolate<K: Kernel<D>, const D: usize>(
    kernel: &K,
    geom: &PairGeometry<'_, D>,
    mass: &[f64],
    rho: &[f64],
    field: &[f64],
    out: &mut [f64],
) {
    let h = geom.h;
    let w0 = kernel.w(0.0, h);
    out[..geom.neighbours.rows()].par_iter_mut().enumerate().for_each(|(i, o)| {
        let mut s = mass[i] / rho[i] * field[i] * w0;
        for &j in geom.neighbours.neighbours(i) {
            let j = j as usize;
            let (_, r) = geom.r_ij(i, j);
            s += mass[j] / rho[j] * field[j] * kernel.w(r, h);
        }
        *o = s;
    });
}

/// SPH gradient of a field in the standard form, seed eq. (6):
/// `<grad a>_i = sum_j (m_j / rho_j) a_j grad W_ij`.
///
/// Not exact for a constant field near a free boundary (particle
/// deficiency); ghost points restore it.
pub fn gradient<K: Kernel<D>, const D: usize>(
    kernel: &K,
    geom: &PairGeometry<'_, D>,
    mass: &[f64],
    rho: &[f64],
    field: &[f64],
    out: &mut [Vector<D>],
) {
    let h = geom.h;
    out[..geom.neighbours.rows()].par_iter_mut().enumerate().for_each(|(i, o)| {
        let mut s = Vector::<D>::zeros();
        for &j in geom.neighbours.neighbours(i) {
            let j = j as usize;
            let (d, r) = geom.r_ij(i, j);
            s += kernel.grad_w(&d, r, h) * (mass[j] / rho[j] * field[j]);
        }
        *o = s;
    });
}

/// Continuity pair term, seed eq. (14):
/// `drho_i/dt = sum_j m_j v_ij . grad W_ij`.
#[inline]
pub fn continuity_pair<const D: usize>(m_j: f64, v_ij: &Vector<D>, grad: &Vector<D>) -> f64 {
    m_j * v_ij.dot(grad)
}

/// Symmetric pressure acceleration pair term, seed eq. (15):
/// `dv_i/dt = - sum_j m_j (p_i / rho_i^2 + p_j / rho_j^2) grad W_ij`.
/// Antisymmetric in `i, j`, so total linear momentum is conserved.
#[inline]
pub fn pressure_pair<const D: usize>(
    m_j: f64,
    p_over_rho2_i: f64,
    p_over_rho2_j: f64,
    grad: &Vector<D>,
) -> Vector<D> {
    grad * (-m_j * (p_over_rho2_i + p_over_rho2_j))
}

/// Pressure acceleration in the difference form (first-order consistent,
/// exact for a uniform pressure; not antisymmetric, so momentum is not
/// conserved to round-off), used with pressure projections:
/// `dv_i/dt = -(1/rho_i) sum_j (m_j / rho_j) (p_j - p_i) grad W_ij`.
#[inline]
pub fn pressure_difference_pair<const D: usize>(
    m_j: f64,
    rho_j: f64,
    rho_i: f64,
    p_i: f64,
    p_j: f64,
    grad: &Vector<D>,
) -> Vector<D> {
    grad * (-(m_j / rho_j) * (p_j - p_i) / rho_i)
}
