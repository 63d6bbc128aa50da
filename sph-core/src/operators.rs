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
//! terms, `#[inline]` so that the fused loops of the solver compile to the
//! same code.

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

/// Monaghan artificial viscosity `Pi_ij`, seed eqs. (17)-(18) (Monaghan
/// 1992, Annu. Rev. Astron. Astrophys. 30:543):
///
/// ```text
/// mu_ij = h v_ij . r_ij / (|r_ij|^2 + 0.01 h^2)
/// Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij   if v_ij . r_ij < 0, else 0
/// ```
/// with `c_ij`, `rho_ij` the pair means; the acceleration is
/// `- sum_j m_j Pi_ij grad W_ij` (eq. 16).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn artificial_viscosity_pi<const D: usize>(
    alpha: f64,
    beta: f64,
    h: f64,
    c_mean: f64,
    rho_mean: f64,
    v_ij: &Vector<D>,
    r_ij: &Vector<D>,
    r2: f64,
) -> f64 {
    // branch-free (the sign of v.r is a coin toss per pair in a calm
    // fluid): a receding pair gets mu = 0 and so Pi = 0
    let vr = v_ij.dot(r_ij).min(0.0);
    // one division: t = mu / rho_mean
    let t = h * vr / ((r2 + 0.01 * h * h) * rho_mean);
    let mu = t * rho_mean;
    (-alpha * c_mean + beta * mu) * t
}

/// Laminar viscosity pair term of Morris, Fox & Zhu (1997), J. Comput. Phys.
/// 136:214, eq. (8), with dynamic viscosities `mu = rho nu`:
///
/// ```text
/// dv_i/dt = sum_j m_j (mu_i + mu_j) / (rho_i rho_j) * (r_ij . grad W_ij) / (|r_ij|^2 + 0.01 h^2) * v_ij
/// ```
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn laminar_viscosity_pair<const D: usize>(
    m_j: f64,
    nu: f64,
    rho_i: f64,
    rho_j: f64,
    r_ij: &Vector<D>,
    r2: f64,
    h: f64,
    grad: &Vector<D>,
    v_ij: &Vector<D>,
) -> Vector<D> {
    let mu_sum = nu * (rho_i + rho_j);
    v_ij * (m_j * mu_sum / (rho_i * rho_j) * r_ij.dot(grad) / (r2 + 0.01 * h * h))
}

/// XSPH velocity correction pair term, seed eq. (29) (Monaghan 1989,
/// J. Comput. Phys. 82:1):
/// `dx_i/dt = v_i - epsilon sum_j m_j / rho_ij v_ij W_ij`, `rho_ij` the pair mean.
#[inline]
pub fn xsph_pair<const D: usize>(
    epsilon: f64,
    m_j: f64,
    rho_mean: f64,
    v_ij: &Vector<D>,
    w: f64,
) -> Vector<D> {
    v_ij * (-epsilon * m_j / rho_mean * w)
}

/// Particle shifting as a drift velocity, after Lind, Xu, Stansby & Rogers
/// (2012), J. Comput. Phys. 231:1499, eq. (13): the shift
/// `dr_i = -A h |v_i| dt grad C_i`, `grad C_i = sum_j (m_j / rho_j) grad W_ij`,
/// written as the velocity `-A h |v_i| grad C_i` added to `dx/dt`. It moves
/// particles down the gradient of their concentration, which keeps the
/// distribution isotropic (a remedy for the tensile instability); it
/// changes positions only, never velocities.
#[inline]
pub fn particle_shifting_velocity<const D: usize>(
    a: f64,
    h: f64,
    v_i: &Vector<D>,
    grad_c: &Vector<D>,
) -> Vector<D> {
    grad_c * (-a * h * v_i.norm())
}

/// delta-SPH density diffusion pair term, Molteni & Colagrossi (2009),
/// Comput. Phys. Commun. 180:861, eq. (9):
///
/// ```text
/// drho_i/dt += delta h c0 sum_j psi_ij . grad W_ij (m_j / rho_j),
/// psi_ij = 2 (rho_j - rho_i) r_ji / |r_ij|^2
/// ```
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn density_diffusion_pair<const D: usize>(
    delta: f64,
    h: f64,
    c0: f64,
    m_j: f64,
    rho_i: f64,
    rho_j: f64,
    r_ij: &Vector<D>,
    r2: f64,
    grad: &Vector<D>,
) -> f64 {
    // r_ji = -r_ij
    let psi_dot_grad = -2.0 * (rho_j - rho_i) * r_ij.dot(grad) / (r2 + 0.01 * h * h);
    delta * h * c0 * psi_dot_grad * m_j / rho_j
}
