//! The implicit viscous solve ([`crate::viscosity::ViscousSolve::Implicit`]).
//!
//! The Morris operator of the model (the same pair term as the explicit
//! loop) is, for the fluid rows `i` and their neighbours `j`,
//!
//! ```text
//! (A v)_i = sum_j m_j (mu_i + mu_j) / (rho_i rho_j) (r_ij . grad W_ij) / (r_ij^2 + eta^2) (v_i - v_j)
//! ```
//!
//! with the guard `eta^2` of [`crate::viscosity::MORRIS_ETA2_OVER_H2`],
//! `mu = rho nu` for `laminar` and the particles' generalised Newtonian
//! viscosities otherwise (walls and mirrors take their fluid partner's).
//! Backward Euler, `(I - dt A) v' = v`, multiplied by `m_i`:
//!
//! ```text
//! (m_i + sum_j w_ij) v'_i - sum_{j fluid} w_ij v'_j = m_i v_i + sum_{j boundary} w_ij v_j,
//! w_ij = -dt m_i m_j (mu_i + mu_j) / (rho_i rho_j) (r_ij . grad W_ij) / (r_ij^2 + eta^2) >= 0,
//! ```
//!
//! a symmetric, diagonally dominant M-matrix (`w_ij = w_ji`), so
//! Jacobi-preconditioned conjugate gradients converge. The boundary
//! particles are at the velocities the explicit term gives them (no slip:
//! `2 v_w - v~`, with `v~` from the evaluated state), and the viscosities
//! are those of the evaluated state (one Picard step for a generalised
//! Newtonian law). No matrix is assembled: the weights `w_ij` are computed
//! once per solve into a buffer in the neighbour lists' row order, and
//! each product gathers over the lists.

use rayon::prelude::*;

use super::SphSystem;
use crate::pair::PairData;
use crate::{par, Boundary, EquationOfState, Kernel, Result, SphError, Vector};

/// The most CG iterations of one solve before it is an error.
pub const MAX_ITERATIONS: usize = 1000;

/// Reused buffers of the solve (no allocation once sized).
#[derive(Debug, Clone, Default)]
pub(crate) struct ImplicitBuffers<const D: usize> {
    /// Row starts of `w` (fluid rows, then the end).
    start: Vec<usize>,
    /// `w_ij` of each fluid row's neighbours, in list order.
    w: Vec<f64>,
    diag: Vec<f64>,
    b: Vec<Vector<D>>,
    x: Vec<Vector<D>>,
    r: Vec<Vector<D>>,
    z: Vec<Vector<D>>,
    p: Vec<Vector<D>>,
    q: Vec<Vector<D>>,
    partial: Vec<f64>,
    /// CG iterations of the last solve.
    pub(crate) iterations: usize,
    /// What the last solve read: every record but the pressure term, the
    /// step and the tolerance (a second solve of the same system in one
    /// evaluation, as ISPH's predictor and force pass ask for, reuses it).
    inputs: Vec<(Vector<D>, Vector<D>, f64, f64, f64)>,
    key: (u64, u64),
}

/// The records a solve reads (all but the pressure term).
fn solve_input<const D: usize>(d: &PairData<D>) -> (Vector<D>, Vector<D>, f64, f64, f64) {
    (d.x, d.v, d.m, d.rho, d.c)
}

/// Rows per deterministic partial sum.
const CHUNK: usize = 1024;

/// `a . b` summed in fixed chunks, then in order: the same bits for any
/// thread count.
fn dot<const D: usize>(a: &[Vector<D>], b: &[Vector<D>], partial: &mut Vec<f64>) -> f64 {
    a.par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p.dot(q)).sum::<f64>())
        .collect_into_vec(partial);
    partial.iter().sum()
}

/// The pair weight `w_ij / dt` of fluid row `a` and neighbour `b` (see
/// the module docs), the viscosities already resolved.
#[inline(always)]
fn weight<const D: usize>(
    a: &PairData<D>,
    b: &PairData<D>,
    mu_sum: f64,
    r2: f64,
    fac: f64,
    eta2: f64,
) -> f64 {
    -a.m * b.m * mu_sum / (a.rho * b.rho) * r2 * fac / (r2 + eta2)
}

impl<const D: usize, K: Kernel<D>, E: EquationOfState, B: Boundary<D>> SphSystem<D, K, E, B> {
    /// Solve the backward-Euler viscous system at step `dt` to relative
    /// residual `tolerance` and add `A v' = (v' - v) / dt` to the fluid rows
    /// of `acc`. Reads the records of the last `gather` (force loop: wall
    /// velocities for the viscous term, [`PairData::c`] the generalised
    /// viscosities). Returns whether it solved: the same system as the
    /// last solve's (the same records, step and tolerance) reuses its
    /// solution, the same bits.
    pub(super) fn implicit_viscosity(
        &mut self,
        dt: f64,
        tolerance: f64,
        acc: &mut [Vector<D>],
    ) -> Result<bool> {
        let nf = self.n_fluid();
        if nf == 0 || !(dt.is_finite() && dt > 0.0) {
            return Ok(false);
        }
        let key = (dt.to_bits(), tolerance.to_bits());
        let same = self.implicit.key == key
            && self.implicit.inputs.len() == self.pair_data.len()
            && self.implicit.x.len() == nf
            && self.implicit.inputs.iter().zip(&self.pair_data).all(|(a, d)| *a == solve_input(d));
        if same {
            let (x, data) = (&self.implicit.x, &self.pair_data);
            acc[..nf].par_iter_mut().zip(x).enumerate().for_each(|(i, (a, x))| *a += (x - data[i].v) / dt);
            return Ok(false);
        }
        let eta2 = crate::viscosity::MORRIS_ETA2_OVER_H2 * self.config.h * self.config.h;
        let nu = self.config.viscosity.kinematic_viscosity();
        let (data, nl, domain) = (&self.pair_data, &self.nlist, &self.config.domain);
        // mu_i + mu_j of fluid row i and neighbour j
        let mu_sum = |i: usize, j: usize| -> f64 {
            match nu {
                Some(nu) => nu * (data[i].rho + data[j].rho),
                None => data[i].c + if data[j].c >= 0.0 { data[j].c } else { data[i].c },
            }
        };
        let buf = &mut self.implicit;
        for v in [&mut buf.b, &mut buf.x, &mut buf.r, &mut buf.z, &mut buf.p, &mut buf.q] {
            v.resize(nf, Vector::<D>::zeros());
        }
        buf.diag.resize(nf, 0.0);
        buf.start.clear();
        let mut total = 0;
        for i in 0..nf {
            buf.start.push(total);
            total += nl.neighbours(i).len();
        }
        buf.start.push(total);
        buf.w.resize(total, 0.0);
        // the weights, a block of rows per task (each owns its stretch of w)
        let start = &buf.start;
        let mut blocks: Vec<(usize, &mut [f64])> = Vec::with_capacity(nf.div_ceil(par::ROWS_PER_TASK));
        let mut rest = buf.w.as_mut_slice();
        for first in (0..nf).step_by(par::ROWS_PER_TASK) {
            let end = (first + par::ROWS_PER_TASK).min(nf);
            let (head, tail) = rest.split_at_mut(start[end] - start[first]);
            blocks.push((first, head));
            rest = tail;
        }
        blocks.into_par_iter().for_each(|(first, w)| {
            let mut k = 0;
            for i in first..(first + par::ROWS_PER_TASK).min(nf) {
                let a = &data[i];
                for (&j, &fac) in nl.neighbours(i).iter().zip(nl.grad_factors(i)) {
                    let j = j as usize;
                    let r2 = domain.min_image(a.x - data[j].x).norm_squared();
                    w[k] = dt * weight(a, &data[j], mu_sum(i, j), r2, fac, eta2);
                    k += 1;
                }
            }
        });
        let w = &buf.w;
        // the diagonal and the right-hand side; x from the current velocities
        buf.diag
            .par_iter_mut()
            .zip(buf.b.par_iter_mut())
            .zip(buf.x.par_iter_mut())
            .enumerate()
            .with_max_len(par::ROWS_PER_TASK)
            .for_each(|(i, ((d, b), x))| {
                let a = &data[i];
                let (mut sum, mut rhs) = (a.m, a.v * a.m);
                for (&j, &wij) in nl.neighbours(i).iter().zip(&w[start[i]..start[i + 1]]) {
                    sum += wij;
                    if j as usize >= nf {
                        rhs += data[j as usize].v * wij;
                    }
                }
                *d = sum;
                *b = rhs;
                *x = a.v;
            });
        // y = K x over the fluid rows
        let apply = |x: &[Vector<D>], y: &mut [Vector<D>], diag: &[f64]| {
            y.par_iter_mut().enumerate().with_max_len(par::ROWS_PER_TASK).for_each(|(i, y)| {
                let mut off = Vector::<D>::zeros();
                for (&j, &wij) in nl.neighbours(i).iter().zip(&w[start[i]..start[i + 1]]) {
                    if (j as usize) < nf {
                        off += x[j as usize] * wij;
                    }
                }
                *y = x[i] * diag[i] - off;
            });
        };
        apply(&buf.x, &mut buf.q, &buf.diag);
        buf.r.par_iter_mut().zip(&buf.b).zip(&buf.q).for_each(|((r, b), q)| *r = b - q);
        let b_norm = dot(&buf.b, &buf.b, &mut buf.partial).sqrt();
        let precondition = |r: &[Vector<D>], z: &mut [Vector<D>], diag: &[f64]| {
            z.par_iter_mut().zip(r).zip(diag).for_each(|((z, r), d)| *z = r / *d);
        };
        precondition(&buf.r, &mut buf.z, &buf.diag);
        par::copy(&mut buf.p, &buf.z);
        let mut rz = dot(&buf.r, &buf.z, &mut buf.partial);
        let mut iterations = 0;
        loop {
            let res = dot(&buf.r, &buf.r, &mut buf.partial).sqrt();
            if !res.is_finite() {
                return Err(SphError::invalid(
                    "methods.viscosity.solve",
                    "implicit",
                    format!("the viscous solve diverged (residual {res}) at dt = {dt:e} s"),
                ));
            }
            if res <= tolerance * b_norm {
                break;
            }
            if iterations == MAX_ITERATIONS {
                return Err(SphError::invalid(
                    "methods.viscosity.solve_tolerance",
                    tolerance,
                    format!(
                        "the implicit viscous solve reached only {:.2e} after {MAX_ITERATIONS} CG iterations at dt = {dt:e} s",
                        res / b_norm.max(f64::MIN_POSITIVE)
                    ),
                ));
            }
            apply(&buf.p, &mut buf.q, &buf.diag);
            let alpha = rz / dot(&buf.p, &buf.q, &mut buf.partial);
            buf.x.par_iter_mut().zip(&buf.p).for_each(|(x, p)| *x += p * alpha);
            buf.r.par_iter_mut().zip(&buf.q).for_each(|(r, q)| *r -= q * alpha);
            precondition(&buf.r, &mut buf.z, &buf.diag);
            let rz_new = dot(&buf.r, &buf.z, &mut buf.partial);
            let beta = rz_new / rz;
            rz = rz_new;
            buf.p.par_iter_mut().zip(&buf.z).for_each(|(p, z)| *p = z + *p * beta);
            iterations += 1;
        }
        buf.iterations = iterations;
        acc[..nf].par_iter_mut().zip(&buf.x).enumerate().for_each(|(i, (a, x))| *a += (x - data[i].v) / dt);
        buf.inputs.clear();
        buf.inputs.extend(data.iter().map(solve_input));
        buf.key = key;
        Ok(true)
    }
}
