//! Implicit incompressible SPH (IISPH): the density-invariant pressure
//! equation of the symmetric pressure force itself, solved by relaxed Jacobi
//! with `p >= 0`, Ihmsen, Cornelis, Solenthaler, Horvath & Teschner (2014),
//! IEEE TVCG 20(3):426, eqs. (3)-(13); wall pressures extrapolated from the
//! fluid, Adami, Hu & Adams (2012) eq. (27), inside the iteration as Band,
//! Gissler, Peer & Teschner (2018), Comput. Graph. 76:37.

use std::time::Instant;

use faer::sparse::{SparseRowMatRef, SymbolicSparseRowMatRef};
use rayon::prelude::*;
use sph_core::{ParticleKind, PressureContext, Result, SphError, Vector, NO_SOURCE};

use crate::isph::{Implicit, InitialGuess, Isph};

/// Compressed-row buffers of one operator, reused between steps and read
/// as a faer sparse matrix.
#[derive(Debug, Clone, Default)]
pub(crate) struct Csr {
    row_ptr: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    ncols: usize,
}

impl Csr {
    fn reset(&mut self, ncols: usize) {
        self.row_ptr.clear();
        self.row_ptr.push(0);
        self.col.clear();
        self.val.clear();
        self.ncols = ncols;
    }

    /// Append a row whose columns are strictly increasing.
    fn push_row(&mut self, entries: impl Iterator<Item = (usize, f64)>) {
        for (c, v) in entries {
            self.col.push(c);
            self.val.push(v);
        }
        self.row_ptr.push(self.col.len());
    }

    fn nrows(&self) -> usize {
        self.row_ptr.len() - 1
    }

    /// The faer view (its invariants are checked: sorted, in range).
    fn matrix(&self) -> SparseRowMatRef<'_, usize, f64> {
        let sym =
            SymbolicSparseRowMatRef::new_checked(self.nrows(), self.ncols, &self.row_ptr, None, &self.col);
        SparseRowMatRef::new(sym, &self.val)
    }

    /// `A[row, col]`, 0 if not stored.
    fn get(&self, row: usize, col: usize) -> f64 {
        let (a, b) = (self.row_ptr[row], self.row_ptr[row + 1]);
        match self.col[a..b].binary_search(&col) {
            Ok(k) => self.val[a + k],
            Err(_) => 0.0,
        }
    }
}

/// `y = A x` over a faer row-major sparse matrix, one row per task (the
/// same sums for any thread count).
fn apply(a: SparseRowMatRef<'_, usize, f64>, x: &[f64], y: &mut [f64]) {
    let sym = a.symbolic();
    let (row_ptr, col, val) = (sym.row_ptr(), sym.col_idx(), a.val());
    y.par_iter_mut().enumerate().with_min_len(512).for_each(|(r, out)| {
        let mut s = 0.0;
        for k in row_ptr[r]..row_ptr[r + 1] {
            s += val[k] * x[col[k]];
        }
        *out = s;
    });
}

/// Sort a particle's entries by column and add up duplicates.
fn merge<const D: usize>(e: &mut Vec<(usize, Vector<D>)>) {
    e.sort_unstable_by_key(|&(c, _)| c);
    let mut out: Vec<(usize, Vector<D>)> = Vec::with_capacity(e.len());
    for &(c, v) in e.iter() {
        match out.last_mut() {
            Some((lc, lv)) if *lc == c => *lv += v,
            _ => out.push((c, v)),
        }
    }
    *e = out;
}

/// Iterations between the stall checks of the implicit solve.
const STALL_WINDOW: usize = 50;
/// Least relative drop of the mean error over [`STALL_WINDOW`] iterations;
/// below it the iteration has stalled and stops.
const STALL_GAIN: f64 = 0.01;

/// Work buffers of the implicit solve.
#[derive(Debug, Clone, Default)]
pub(crate) struct ImplicitWork {
    /// Pressure gradient: fluid accelerations (`D` rows per fluid particle)
    /// from the pressures of fluid and wall particles.
    grad: Csr,
    /// Density change of each fluid particle from the fluid accelerations.
    div: Csr,
    /// Wall pressures from the fluid pressures (weights of eq. 27).
    extrap: Csr,
    /// Gravity part of each wall's extrapolated pressure.
    extrap_g: Vec<f64>,
}

impl Isph {
    /// One IISPH pressure solve (see [`crate::IsphScheme::Implicit`]).
    pub(crate) fn implicit<const D: usize>(
        &mut self,
        ctx: &PressureContext<'_, D>,
        p: &mut [f64],
        settings: Implicit,
    ) -> Result<()> {
        let start = Instant::now();
        let Implicit { omega, mean_tolerance, max_tolerance, max_iterations, initial_guess } = settings;
        let u = self.check_inputs(ctx)?;
        if ctx.difference_gradient {
            return Err(SphError::invalid(
                "pressure_gradient",
                "difference",
                "the implicit ISPH scheme solves for the symmetric pressure force: use the symmetric gradient",
            ));
        }
        // free surface by div r (the first call also sets the lattice's
        // interior kernel sum): an enclosed fluid is declared (threshold 0),
        // periodic along every axis, or has no free-surface particle
        let (free, interior) = self.measure(ctx);
        let enclosed = self.surface_threshold == 0.0
            || ctx.geom.domain.periodic.iter().all(|&p| p)
            || !free[..ctx.n_fluid.min(free.len())].contains(&true);
        if enclosed {
            // no free surface: the projection alone. In a closed volume the
            // density target cannot be met (disorder raises the mean kernel
            // sum: +8 % in the Taylor-Green box by t = 0.17 s; wall motion
            // changes the volume), and without the clamp's p = 0 points the
            // Jacobi iteration was unstable (Poiseuille 40 across blew up,
            // swallowing stopped at step 5)
            return self.project_measured(ctx, p, free, interior);
        }
        let nl = ctx.geom.neighbours;
        let rows = nl.rows();
        let nf = ctx.n_fluid.min(rows);
        let nw = rows - nf;
        let (pos, mass, rho, domain) = (ctx.geom.pos, ctx.mass, ctx.rho, ctx.geom.domain);
        let dt = ctx.dt;
        let rho0 = self.rho0;
        // sums of m W are densities relative to the lattice's interior sum
        let kappa = rho0 / self.reference_mean;
        let w0 = ctx.self_kernel;
        // column of neighbour j in the pressure vector (fluid and walls)
        let column = |j: usize| -> Option<usize> {
            if j < rows {
                Some(j)
            } else {
                match ctx.source.get(j - ctx.n_fluid) {
                    Some(&s) if s != NO_SOURCE => Some(s as usize),
                    _ => None,
                }
            }
        };
        // 1. density after advection with u* (continuity over one step), and
        //    per particle: the pressure-gradient and divergence entries
        type Entries<const D: usize> = Vec<(usize, Vector<D>)>;
        let per_fluid: Vec<(f64, f64, Entries<D>, Entries<D>)> = (0..nf)
            .into_par_iter()
            .map(|i| {
                let mut s = mass[i] * w0;
                let mut div = 0.0;
                let mut g: Entries<D> = Vec::with_capacity(nl.neighbours(i).len() + 1);
                let mut b: Entries<D> = Vec::with_capacity(nl.neighbours(i).len() + 1);
                let mut own_g = Vector::<D>::zeros();
                let mut own_b = Vector::<D>::zeros();
                let inv_i = 1.0 / (rho[i] * rho[i]);
                for ((&j, &w), &fac) in
                    nl.neighbours(i).iter().zip(nl.kernel_values(i)).zip(nl.grad_factors(i))
                {
                    let j = j as usize;
                    let grad = domain.min_image(pos[i] - pos[j]) * fac;
                    s += mass[j] * w;
                    div += mass[j] * (u[i] - u[j]).dot(&grad);
                    // a_i = -sum_j m_j (p_i / rho_i^2 + p_j / rho_j^2) grad W_ij
                    own_g -= grad * (mass[j] * inv_i);
                    if let Some(c) = column(j) {
                        g.push((c, -grad * (mass[j] / (rho[j] * rho[j]))));
                    }
                    // d rho_i = dt^2 sum_j m_j (a_i - a_j) . grad W_ij (a_j of
                    // walls and mirrors: 0)
                    own_b += grad * mass[j];
                    if j < nf {
                        b.push((j, -grad * mass[j]));
                    }
                }
                g.push((i, own_g));
                b.push((i, own_b));
                merge(&mut g);
                merge(&mut b);
                (kappa * s, kappa * (s + dt * div), g, b)
            })
            .collect();
        let w = &mut self.work;
        w.grad.reset(rows);
        w.div.reset(D * nf);
        for (_, _, g, b) in &per_fluid {
            for c in 0..D {
                w.grad.push_row(g.iter().map(|(col, v)| (*col, v[c])));
            }
            w.div.push_row(b.iter().flat_map(|(j, v)| (0..D).map(move |c| (j * D + c, v[c]))));
        }
        // 2. wall pressure from the fluid around it (eq. 27): weights and the
        //    gravity part; dry walls (no fluid in their support) stay at 0
        let per_wall: Vec<(Vec<(usize, f64)>, f64)> = (nf..rows)
            .into_par_iter()
            .map(|i| {
                let mut e = Vec::new();
                if ctx.kind[i] != ParticleKind::Wall {
                    return (e, 0.0);
                }
                let (mut sw, mut gsum) = (0.0, 0.0);
                for (&j, &wk) in nl.neighbours(i).iter().zip(nl.kernel_values(i)) {
                    let j = j as usize;
                    if j < nf {
                        sw += wk;
                        gsum += rho[j] * ctx.gravity.dot(&domain.min_image(pos[i] - pos[j])) * wk;
                        e.push((j, wk));
                    }
                }
                if sw > 0.0 {
                    e.iter_mut().for_each(|(_, v)| *v /= sw);
                    e.sort_unstable_by_key(|&(c, _)| c);
                    (e, gsum / sw)
                } else {
                    (e, 0.0)
                }
            })
            .collect();
        w.extrap.reset(nf);
        w.extrap_g.clear();
        for (e, g) in &per_wall {
            w.extrap.push_row(e.iter().copied());
            w.extrap_g.push(*g);
        }
        let rho_now: Vec<f64> = per_fluid.iter().map(|(r, _, _, _)| *r).collect();
        // target density: rho0 in the interior; where the support is cut by
        // the free surface the summation density is no measure of
        // compression, so there only a density above rho0 is undone and the
        // step may not compress further
        let target: Vec<f64> =
            (0..nf).map(|i| if interior[i].is_finite() { rho0 } else { rho_now[i].min(rho0) }).collect();
        let rho_adv: Vec<f64> = per_fluid.iter().map(|(_, r, _, _)| *r).collect();
        drop(per_fluid);
        // 3. diagonal of the density response: d rho_i / d p_i, including
        //    the walls' extrapolated share of p_i
        let scale = kappa * dt * dt;
        let w = &self.work;
        let diag: Vec<f64> = (0..nf)
            .into_par_iter()
            .map(|i| {
                let mut a = 0.0;
                for k in w.div.row_ptr[i]..w.div.row_ptr[i + 1] {
                    let r = w.div.col[k];
                    let mut gk = w.grad.get(r, i);
                    for q in w.grad.row_ptr[r]..w.grad.row_ptr[r + 1] {
                        let c = w.grad.col[q];
                        if c >= nf {
                            gk += w.grad.val[q] * w.extrap.get(c - nf, i);
                        }
                    }
                    a += w.div.val[k] * gk;
                }
                scale * a
            })
            .collect();
        // 4. initial iterate: the projection's pressure (its smooth,
        //    global part, which Jacobi would take many iterations to build),
        //    or half the last step's (Ihmsen et al. 2014, sec. 3.2)
        let mut pf = vec![0.0; nf];
        match initial_guess {
            InitialGuess::Projection => {
                let mut pl = vec![0.0; p.len()];
                let kept = (std::mem::take(&mut self.last_p), std::mem::take(&mut self.measured));
                let stats = self.stats;
                let projected = self.project_measured(ctx, &mut pl, free, interior.clone());
                self.stats = stats;
                self.last_p = kept.0;
                self.measured = kept.1;
                projected?;
                pf.iter_mut().zip(&pl).for_each(|(p, &q)| *p = q.max(0.0));
            }
            InitialGuess::HalfLast => {
                if self.last_p.len() == rows {
                    pf.iter_mut().zip(&self.last_p).for_each(|(p, &q)| *p = 0.5 * q);
                }
            }
        }
        let w = &self.work;
        let (g_m, b_m, e_m) = (w.grad.matrix(), w.div.matrix(), w.extrap.matrix());
        let mut pall = vec![0.0; rows];
        let mut pw = vec![0.0; nw];
        let mut acc = vec![0.0; D * nf];
        let mut drho = vec![0.0; nf];
        let mut err = vec![0.0; nf];
        let mut next = vec![0.0; nf];
        let mut it = 0;
        let (mut mean_err, mut max_err);
        // mean error every STALL_WINDOW iterations, to detect a stall
        let mut checkpoint = f64::INFINITY;
        let mut stalled = false;
        loop {
            pall[..nf].copy_from_slice(&pf);
            apply(e_m, &pf, &mut pw);
            for (k, (&v, &g)) in pw.iter().zip(&w.extrap_g).enumerate() {
                // a wall never pulls the fluid
                let wet = w.extrap.row_ptr[k + 1] > w.extrap.row_ptr[k];
                pall[nf + k] = if wet { (v + g).max(0.0) } else { 0.0 };
            }
            apply(g_m, &pall, &mut acc);
            apply(b_m, &acc, &mut drho);
            err.par_iter_mut().zip(next.par_iter_mut()).enumerate().with_min_len(512).for_each(
                |(i, (e, nx))| {
                    let pred = rho_adv[i] + scale * drho[i];
                    let rel = (pred - target[i]) / rho0;
                    // compression, or (where p > 0) any deviation
                    *e = if pf[i] > 0.0 { rel.abs() } else { rel.max(0.0) };
                    *nx = if diag[i] < 0.0 {
                        (pf[i] + omega * (target[i] - pred) / diag[i]).max(0.0)
                    } else {
                        0.0
                    };
                },
            );
            // sequential sum: the same for any thread count
            mean_err = if nf > 0 { err.iter().sum::<f64>() / nf as f64 } else { 0.0 };
            if !mean_err.is_finite() {
                return Err(SphError::SolverFailed {
                    step: ctx.step,
                    reason: format!("implicit pressure iteration diverged at iteration {it}"),
                    residual: mean_err,
                });
            }
            max_err = err.iter().copied().fold(0.0, f64::max);
            if (it >= 1 && mean_err <= mean_tolerance && max_err <= max_tolerance) || it >= max_iterations {
                break;
            }
            if it % STALL_WINDOW == 0 {
                // the part of the density error no pressure reaches (the
                // lattice's checkerboard: its pressure gradient vanishes)
                // stops the iteration short of the tolerance
                if mean_err > (1.0 - STALL_GAIN) * checkpoint {
                    stalled = true;
                    break;
                }
                checkpoint = mean_err;
            }
            std::mem::swap(&mut pf, &mut next);
            it += 1;
        }
        if !stalled && (mean_err > mean_tolerance || max_err > max_tolerance) {
            return Err(SphError::SolverFailed {
                step: ctx.step,
                reason: format!(
                    "implicit pressure iteration did not reach a density error of {mean_tolerance} (mean) and \
                     {max_tolerance} (max) in {max_iterations} iterations: mean {mean_err:.3e}, max {max_err:.3e}"
                ),
                residual: mean_err,
            });
        }
        p[..rows].copy_from_slice(&pall);
        self.last_p.clear();
        self.last_p.extend_from_slice(&pall);
        // measured density: the summation density where it exceeds rho0, and
        // a deficit only in the interior under pressure (where the clamp
        // holds p = 0, or the support is cut by the free surface, a deficit
        // is a truncated support, not an error)
        self.measured.clear();
        self.measured.extend((0..nf).map(|i| {
            let r = rho_now[i];
            if r > rho0 || (pall[i] > 0.0 && interior[i].is_finite()) {
                r
            } else {
                rho0
            }
        }));
        self.measured.resize(rows, rho0);
        self.stats.solves += 1;
        self.stats.unknowns = nf;
        self.stats.free_surface = pall[..nf].iter().filter(|&&q| q == 0.0).count();
        self.stats.residual = mean_err;
        self.stats.iterations = it;
        self.stats.stalled += u64::from(stalled);
        self.stats.seconds += start.elapsed().as_secs_f64();
        Ok(())
    }
}
