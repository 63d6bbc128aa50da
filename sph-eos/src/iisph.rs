//! Implicit incompressible SPH (IISPH): the density-invariant pressure
//! equation of the symmetric pressure force itself, solved by relaxed Jacobi
//! with `p >= 0`, Ihmsen, Cornelis, Solenthaler, Horvath & Teschner (2014),
//! IEEE TVCG 20(3):426, eqs. (3)-(13); wall pressures extrapolated from the
//! fluid, Adami, Hu & Adams (2012) eq. (27), inside the iteration as Band,
//! Gissler, Peer & Teschner (2018), Comput. Graph. 76:37.

use std::time::Instant;

use faer::sparse::{SparseRowMatRef, SymbolicSparseRowMatRef};
use rayon::prelude::*;
use sph_core::registry::{MethodSpec, ParamSpec, ParamValues, Registered};
use sph_core::{EquationOfState, ParticleKind, PressureContext, Result, SphError, Vector};

use crate::incompressible::{
    adami_wall_sums, column, incompressible_eos_methods, measured_after_solve, predicted_velocity,
    DensityReference,
};
use crate::projection::{Projection, ProjectionStats, PROJECTION_PARAMS};
use crate::{AnyEos, EosContext};

/// Settings of the implicit scheme.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Implicit {
    /// Relaxation weight of the Jacobi update (0.5 in the paper).
    pub omega: f64,
    /// Mean relative density error (over the fluid) at which the
    /// iteration may stop.
    pub mean_tolerance: f64,
    /// Largest relative density error of any fluid particle at which the
    /// iteration may stop (both must hold).
    pub max_tolerance: f64,
    /// Iteration limit (then an error naming the errors reached).
    pub max_iterations: usize,
    /// Where the iteration starts.
    pub initial_guess: InitialGuess,
}

impl Implicit {
    /// `omega = 0.5`, mean error 0.1 % (the paper's), max error 0.3 %, at most
    /// 1000 iterations, started from the projection. The max tolerance is
    /// there because a mean alone lets a few particles at an impact stay
    /// far compressed.
    pub const DEFAULT: Implicit = Implicit {
        omega: 0.5,
        mean_tolerance: 1e-3,
        max_tolerance: 3e-3,
        max_iterations: 1000,
        initial_guess: InitialGuess::Projection,
    };
}

/// The first iterate of the implicit scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InitialGuess {
    /// The pressure of the projection (the scheme's field `projection`,
    /// solved directly): the smooth, global
    /// part of the field (a hydrostatic column), which Jacobi builds only
    /// over many steps; the iteration then adds the clamp and the exact
    /// operator. Costs a direct solve per step. The default.
    Projection,
    /// Half the last step's pressure (Ihmsen et al. 2014, sec. 3.2): no
    /// direct solve, so cheaper per step, but a column at rest builds its
    /// pressure only over many steps.
    HalfLast,
}

/// Implicit incompressible SPH, Ihmsen, Cornelis, Solenthaler, Horvath
/// & Teschner (2014), IEEE TVCG 20(3):426. The pressure makes the
/// density after the step equal `rho0` (a density-invariant source,
/// eq. 4) through the very pressure force the solver applies, the
/// symmetric `a_i = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad W_ij`:
///
/// ```text
/// rho0 = rho_i + dt sum_j m_j (u*_i - u*_j) . grad W_ij
///              + dt^2 sum_j m_j (a_i(p) - a_j(p)) . grad W_ij
/// ```
///
/// with `rho_i = rho0 S_i / S_ref` the summation density (fluid, walls and
/// mirrors; `S_ref` the mean interior kernel sum of the first solve) and
/// `a_j = 0` for walls and mirrors. The target is `rho0` for interior
/// particles (no free-surface particle, by the divergence of position,
/// in the support); where the support is cut by the free surface the
/// summation density is no measure of compression, and the target is
/// `min(rho0, rho_i)`: a density above `rho0` is undone, a deficit is
/// left alone and not compressed further. (With `rho0` there too, the
/// solver squeezes the rows under the surface to make their truncated
/// sums reach `rho0`, and the pressure alternates row by row.) The operator is assembled as faer
/// sparse matrices (gradient, divergence, wall extrapolation) and the
/// equation is solved by relaxed Jacobi (eq. 13, weight `omega`) with
/// `p >= 0` enforced at every iteration: that clamp is the free-surface
/// condition (`p = 0` wherever the fluid would have to pull; the
/// divergence of position only chooses the target density, below) and
/// lets no particle pull. Wall
/// particles take the fluid pressure extrapolated to them, Adami, Hu &
/// Adams (2012) eq. (27) with the wall acceleration left out, clamped at
/// 0, inside each iteration (as Band et al. 2018, Comput. Graph. 76:37),
/// so walls push exactly as hard as the fluid next to them needs;
/// mirror ghosts take their source's pressure. The iteration stops once
/// the density error (compression, or any deviation where `p > 0`) is
/// below both tolerances, mean and max over the fluid, after at least two
/// iterations, from the initial iterate of [`InitialGuess`]; or when it
/// stalls (the mean error fell by less than 1 % over 50 iterations: the
/// part of the error no pressure gradient reaches, the lattice's
/// checkerboard, counted in [`ProjectionStats::stalled`]); reaching the
/// iteration limit while still converging is an error. An enclosed fluid
/// (a threshold of 0, a domain periodic along every axis, or no
/// free-surface particle by the divergence of position) has no clamp, the mean of the density deviation
/// removed (the net volume change of wall motion cannot be undone) and
/// the zero-mean pressure level, as in the projection. Needs the
/// symmetric pressure gradient. The measured density it reports is the
/// summation density where it exceeds `rho0`, and a deficit only for
/// interior particles under pressure (where the clamp holds `p = 0` or
/// the support is cut, a deficit is a truncated support, not an
/// error). See [`Implicit`] for the settings; the projection it starts from and
/// solves enclosed fluids with is its field `projection`.
#[derive(Debug, Clone)]
pub struct Iisph {
    rho0: f64,
    v_ref: f64,
    /// The iteration's settings.
    pub settings: Implicit,
    /// The projection it takes its initial guess from and solves enclosed
    /// fluids with; its free-surface threshold is also this scheme's.
    pub projection: Projection,
    stats: ProjectionStats,
    last_p: Vec<f64>,
    measured: Vec<f64>,
    work: ImplicitWork,
    reference: DensityReference,
}

impl Registered for Iisph {
    const SPEC: MethodSpec = MethodSpec {
        name: "iisph",
        description:
            "implicit incompressible SPH, Ihmsen et al. (2014): relaxed Jacobi on the symmetric pressure force",
        params: &[
            ParamSpec::choice(
                "initial_guess",
                "first iterate: the projection's pressure, or half the last step's",
                "projection",
                &["projection", "last"],
            ),
            ParamSpec::number(
                "mean_tolerance",
                "1",
                "mean relative density error at which the iteration may stop",
                1e-3,
                1e-7,
                0.1,
            ),
            ParamSpec::number(
                "max_tolerance",
                "1",
                "largest relative density error at which the iteration may stop (both must hold)",
                3e-3,
                1e-7,
                0.5,
            ),
            ParamSpec::integer(
                "max_iterations",
                "1",
                "iteration limit (then an error naming the errors reached)",
                1000,
                1,
                100_000,
            ),
            ParamSpec::number("omega", "1", "Jacobi relaxation weight", 0.5, 0.05, 1.0),
            PROJECTION_PARAMS[0],
            PROJECTION_PARAMS[1],
            PROJECTION_PARAMS[2],
            PROJECTION_PARAMS[3],
        ],
    };
}

impl Iisph {
    /// The implicit scheme for rest density `rho0` and reference speed
    /// `v_ref` with [`Implicit::DEFAULT`] and the projection's defaults.
    pub fn new(rho0: f64, v_ref: f64) -> Result<Self> {
        Ok(Self {
            rho0,
            v_ref,
            settings: Implicit::DEFAULT,
            projection: Projection::new(rho0, v_ref)?,
            stats: ProjectionStats::default(),
            last_p: Vec::new(),
            measured: Vec::new(),
            work: ImplicitWork::default(),
            reference: DensityReference::default(),
        })
    }

    /// The same scheme with other settings; `omega` must lie in (0, 1],
    /// the tolerances be positive and the iteration limit above 0.
    pub fn with_settings(mut self, settings: Implicit) -> Result<Self> {
        let Implicit { omega, mean_tolerance, max_tolerance, max_iterations, .. } = settings;
        if !(omega > 0.0 && omega <= 1.0) {
            return Err(SphError::invalid("isph omega", omega, "must lie in (0, 1]"));
        }
        sph_core::require_positive("isph mean_tolerance", mean_tolerance)?;
        sph_core::require_positive("isph max_tolerance", max_tolerance)?;
        if max_iterations == 0 {
            return Err(SphError::invalid("isph max_iterations", 0, "must be > 0"));
        }
        self.settings = settings;
        Ok(self)
    }

    /// The same scheme over another projection (its solver, walls, density
    /// relaxation and free-surface threshold).
    pub fn with_projection(mut self, projection: Projection) -> Self {
        self.projection = projection;
        self
    }

    /// Registry constructor of [`Iisph::SPEC`] (the reference speed is
    /// `c0 / 10`, the case's flow-speed scale).
    pub(crate) fn build(p: &ParamValues, ctx: &EosContext) -> Result<AnyEos> {
        let mut settings = Implicit {
            mean_tolerance: p.number("mean_tolerance"),
            max_tolerance: p.number("max_tolerance"),
            max_iterations: p.number("max_iterations") as usize,
            omega: p.number("omega"),
            ..Implicit::DEFAULT
        };
        if p.name("initial_guess") == "last" {
            settings.initial_guess = InitialGuess::HalfLast;
        }
        let projection = Projection::from_params(p, ctx)?;
        let iisph = Self::new(ctx.rho0, ctx.c0 / 10.0)?.with_settings(settings)?.with_projection(projection);
        Ok(AnyEos::Iisph(Box::new(iisph)))
    }

    /// Counters of the solves so far (an enclosed step's projection counts
    /// as one; the projections of the initial guess do not).
    pub fn stats(&self) -> ProjectionStats {
        self.stats
    }
}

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

impl Iisph {
    /// One IISPH pressure solve (see [`Iisph`]).
    fn solve<const D: usize>(&mut self, ctx: &PressureContext<'_, D>, p: &mut [f64]) -> Result<()> {
        let start = Instant::now();
        let Implicit { omega, mean_tolerance, max_tolerance, max_iterations, initial_guess } = self.settings;
        let u = predicted_velocity(ctx)?;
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
        let threshold = self.projection.surface_threshold;
        let (free, interior) = self.reference.measure(ctx, threshold, self.rho0);
        let enclosed = threshold == 0.0
            || ctx.geom.domain.periodic.iter().all(|&p| p)
            || !free[..ctx.n_fluid.min(free.len())].contains(&true);
        if enclosed {
            // no free surface: the projection alone. In a closed volume the
            // density target cannot be met (disorder raises the mean kernel
            // sum; wall motion changes the volume), and without the clamp's
            // p = 0 points the Jacobi iteration has no anchor and is
            // unstable
            self.projection.project_measured(ctx, p, free, interior)?;
            let s = self.projection.stats();
            self.stats = ProjectionStats {
                solves: self.stats.solves + 1,
                seconds: self.stats.seconds + start.elapsed().as_secs_f64(),
                stalled: self.stats.stalled,
                ..s
            };
            self.last_p.clear();
            self.last_p.extend_from_slice(self.projection.last_pressure());
            self.measured.clear();
            self.measured.extend_from_slice(self.projection.measured());
            return Ok(());
        }
        let nl = ctx.geom.neighbours;
        let rows = nl.rows();
        let nf = ctx.n_fluid.min(rows);
        let nw = rows - nf;
        let (pos, mass, rho, domain) = (ctx.geom.pos, ctx.mass, ctx.rho, ctx.geom.domain);
        let dt = ctx.dt;
        let rho0 = self.rho0;
        // sums of m W are densities relative to the lattice's interior sum
        let kappa = rho0 / self.reference.mean;
        let w0 = ctx.self_kernel;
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
                    if let Some(c) = column(ctx, j) {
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
                let (sw, gsum) = adami_wall_sums(ctx, i, |j, w| e.push((j, w)));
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
                self.projection.project_measured(ctx, &mut pl, free, interior.clone())?;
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
        measured_after_solve(&mut self.measured, &rho_now, &pall, &interior, rho0, rows);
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

impl EquationOfState for Iisph {
    fn name(&self) -> &'static str {
        Self::SPEC.name
    }
    /// The last solve's pressure (the warm start of `initial_guess = last`).
    fn carried(&self) -> Vec<f64> {
        self.last_p.clone()
    }
    fn restore_carried(&mut self, carried: &[f64]) {
        self.last_p = carried.to_vec();
    }

    fn last_iterations(&self) -> Option<usize> {
        Some(self.stats.iterations)
    }

    incompressible_eos_methods!();

    /// The symmetric gradient: the scheme solves for that very force.
    fn difference_gradient_by_default(&self) -> bool {
        false
    }

    fn update_pressure<const D: usize>(&mut self, ctx: &PressureContext<'_, D>, p: &mut [f64]) -> Result<()> {
        self.solve(ctx, p)
    }
}
