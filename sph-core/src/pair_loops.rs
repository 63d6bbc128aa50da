//! The pair loops of a rate evaluation, one specialised loop per
//! combination of terms.
//!
//! A step runs two kinds of loop over the neighbour lists: the forces
//! (pressure, viscosity, gravity) and the drift rates (continuity,
//! delta-SPH, XSPH, particle shifting). Each is a free function generic over
//! the terms it contains (const parameters), so a term that is off is not in
//! the compiled loop at all: one loop over every term with run-time switches
//! kept so many values live that its accumulators went to the stack.
//! The neighbour data a pair needs is gathered into one [`PairData`] record
//! per particle (one cache line in 2D) before each loop, instead of six
//! arrays.
//!
//! The loops are gather-style (each row sums over its own list, in the list
//! order), so results are the same for any thread count. The force loop
//! for scalar pair terms is staged (see `force_row_staged`), and the row
//! functions have AVX2 twins chosen at run time ([`crate::simd`]).

use rayon::prelude::*;

use crate::operators::{
    artificial_viscosity_pi, continuity_pair, density_diffusion_pair, laminar_viscosity_pair,
    particle_shifting_velocity, pressure_difference_pair, xsph_pair,
};
use crate::par::ROWS_PER_TASK;
use crate::{Domain, NeighbourList, Vector, SHIFTING_SURFACE_ZONE};

/// What a pair loop reads of a neighbour.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct PairData<const D: usize> {
    /// Position.
    pub x: Vector<D>,
    /// Velocity (in the force loop with laminar viscosity: the no-slip
    /// velocity of a wall particle, Adami et al. 2012).
    pub v: Vector<D>,
    /// Mass.
    pub m: f64,
    /// Density.
    pub rho: f64,
    /// Pressure term: `p / rho^2` for the symmetric gradient, `p` for the
    /// difference form (0 in loops without pressure).
    pub pq: f64,
    /// Sound speed (artificial viscosity only, else 0).
    pub c: f64,
}

impl<const D: usize> Default for PairData<D> {
    fn default() -> Self {
        Self { x: Vector::<D>::zeros(), v: Vector::<D>::zeros(), m: 0.0, rho: 0.0, pq: 0.0, c: 0.0 }
    }
}

/// Pressure term of the force loop.
pub(crate) const P_NONE: u8 = 0;
/// Symmetric pressure gradient (seed eq. 15).
pub(crate) const P_SYMMETRIC: u8 = 1;
/// Corrected difference gradient (Bonet & Lok 1999).
pub(crate) const P_DIFFERENCE: u8 = 2;
/// Viscosity term of the force loop: none.
pub(crate) const V_NONE: u8 = 0;
/// Monaghan artificial viscosity (seed eqs. 16-19).
pub(crate) const V_ARTIFICIAL: u8 = 1;
/// Morris laminar viscosity.
pub(crate) const V_LAMINAR: u8 = 2;

/// Parameters of the force loop.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ForceParams<'a, const D: usize> {
    pub gravity: Vector<D>,
    pub h: f64,
    pub alpha: f64,
    pub beta: f64,
    pub nu: f64,
    pub domain: &'a Domain<D>,
    /// Bonet-Lok matrices of the fluid rows (difference form only).
    pub correction: &'a [nalgebra::SMatrix<f64, D, D>],
}

/// The acceleration of fluid row `i` from its neighbours `nbrs` with
/// gradient factors `facs`: gravity plus the pressure term `P` and the
/// viscosity term `V` (the `P_*`, `V_*` constants).
#[inline(always)]
fn force_row<const D: usize, const P: u8, const V: u8>(
    i: usize,
    nbrs: &[u32],
    facs: &[f64],
    data: &[PairData<D>],
    prm: &ForceParams<'_, D>,
) -> Vector<D> {
    let periodic = prm.domain.any_periodic();
    let (h, alpha, beta, nu) = (prm.h, prm.alpha, prm.beta, prm.nu);
    let a = &data[i];
    let mut acc = prm.gravity;
    let mut pgrad = Vector::<D>::zeros();
    for (&j, &fac) in nbrs.iter().zip(facs) {
        let b = &data[j as usize];
        let mut d = a.x - b.x;
        if periodic {
            d = prm.domain.min_image(d);
        }
        // The symmetric pressure term and artificial viscosity are both
        // a scalar times grad W_ij = r_ij (dW/dr)/r: summed as one
        // scalar `coef` and applied to r_ij once (the pair terms of
        // seed eqs. 15-16 as `pressure_pair` and
        // `artificial_viscosity_pi` write them).
        let grad = d * fac;
        let mut coef = 0.0;
        match P {
            P_SYMMETRIC => coef -= b.m * (a.pq + b.pq),
            P_DIFFERENCE => pgrad += pressure_difference_pair(b.m, b.rho, a.rho, a.pq, b.pq, &grad),
            _ => {}
        }
        match V {
            V_ARTIFICIAL => {
                let v_ij = a.v - b.v;
                let pi = artificial_viscosity_pi(
                    alpha,
                    beta,
                    h,
                    0.5 * (a.c + b.c),
                    0.5 * (a.rho + b.rho),
                    &v_ij,
                    &d,
                    d.norm_squared(),
                );
                coef -= b.m * pi;
            }
            V_LAMINAR => {
                let v_ij = a.v - b.v;
                acc += laminar_viscosity_pair(b.m, nu, a.rho, b.rho, &d, d.norm_squared(), h, &grad, &v_ij);
            }
            _ => {}
        }
        if P == P_SYMMETRIC || V == V_ARTIFICIAL {
            acc += d * (coef * fac);
        }
    }
    if P == P_DIFFERENCE {
        acc += prm.correction[i] * pgrad;
    }
    acc
}

/// Accelerations of the fluid rows `0..out.len()` into `out` (see
/// [`force_row`]).
pub(crate) fn forces<const D: usize, const P: u8, const V: u8>(
    nl: &NeighbourList,
    data: &[PairData<D>],
    prm: &ForceParams<'_, D>,
    out: &mut [Vector<D>],
) {
    if (P == P_SYMMETRIC || V == V_ARTIFICIAL) && P != P_DIFFERENCE && V != V_LAMINAR {
        // every pair term a scalar times r_ij: the staged row
        let avx2 = crate::simd::use_avx2();
        out.par_iter_mut().enumerate().with_min_len(64).with_max_len(ROWS_PER_TASK).for_each(|(i, out)| {
            let (nbrs, _, facs) = nl.row(i);
            // the scratch of each worker thread lives as long as the thread:
            // no allocation in a time step once it has grown
            STAGE.with_borrow_mut(|st| {
                #[cfg(target_arch = "x86_64")]
                if avx2 {
                    // SAFETY: `use_avx2` checked that this CPU has AVX2; the
                    // twin is the same function compiled with it enabled.
                    *out = unsafe { force_row_staged_avx2::<D, P, V>(i, nbrs, facs, data, prm, st) };
                    return;
                }
                let _ = avx2;
                *out = force_row_staged::<D, P, V>(i, nbrs, facs, data, prm, st);
            })
        });
        return;
    }
    out.par_iter_mut().enumerate().with_min_len(64).with_max_len(ROWS_PER_TASK).for_each(|(i, out)| {
        let (nbrs, _, facs) = nl.row(i);
        *out = force_row::<D, P, V>(i, nbrs, facs, data, prm);
    });
}

thread_local! {
    /// Per-thread scratch of [`force_row_staged`].
    static STAGE: std::cell::RefCell<Stage> = std::cell::RefCell::new(Stage::default());
}

/// Scratch of [`force_row_staged`]: one row's pair inputs, one array each.
#[derive(Default)]
struct Stage {
    vr: Vec<f64>,
    r2: Vec<f64>,
    m: Vec<f64>,
    pq: Vec<f64>,
    c: Vec<f64>,
    rho: Vec<f64>,
    coef: Vec<f64>,
}

impl Stage {
    fn resize(&mut self, n: usize) {
        if self.vr.len() < n {
            for v in [
                &mut self.vr,
                &mut self.r2,
                &mut self.m,
                &mut self.pq,
                &mut self.c,
                &mut self.rho,
                &mut self.coef,
            ] {
                v.resize(n, 0.0);
            }
        }
    }
}

/// [`force_row`] for the terms that are a scalar times `r_ij` (symmetric
/// pressure, artificial viscosity) in three stages: gather each pair's
/// inputs into arrays, compute every pair's scalar in a loop over those
/// arrays (no dependence between pairs, so the compiler vectorises it,
/// division included), then sum `r_ij fac coef` in the list order. The same
/// arithmetic as [`force_row`] per pair; the stages only let the
/// long chain of one pair (a division in the middle) overlap with the
/// next ones.
#[inline(always)]
fn force_row_staged<const D: usize, const P: u8, const V: u8>(
    i: usize,
    nbrs: &[u32],
    facs: &[f64],
    data: &[PairData<D>],
    prm: &ForceParams<'_, D>,
    st: &mut Stage,
) -> Vector<D> {
    let periodic = prm.domain.any_periodic();
    let (h, alpha, beta) = (prm.h, prm.alpha, prm.beta);
    let eta2 = 0.01 * h * h;
    let a = &data[i];
    let n = nbrs.len();
    st.resize(n);
    let (vr, r2, m, pq, c, rho, coef) = (
        &mut st.vr[..n],
        &mut st.r2[..n],
        &mut st.m[..n],
        &mut st.pq[..n],
        &mut st.c[..n],
        &mut st.rho[..n],
        &mut st.coef[..n],
    );
    for (k, &j) in nbrs.iter().enumerate() {
        let b = &data[j as usize];
        let mut d = a.x - b.x;
        if periodic {
            d = prm.domain.min_image(d);
        }
        vr[k] = (a.v - b.v).dot(&d);
        r2[k] = d.norm_squared();
        m[k] = b.m;
        pq[k] = b.pq;
        c[k] = b.c;
        rho[k] = b.rho;
    }
    for k in 0..n {
        let mut s = 0.0;
        if P == P_SYMMETRIC {
            s -= m[k] * (a.pq + pq[k]);
        }
        if V == V_ARTIFICIAL {
            // artificial_viscosity_pi, inlined over the arrays
            let rho_mean = 0.5 * (a.rho + rho[k]);
            let t = h * vr[k].min(0.0) / ((r2[k] + eta2) * rho_mean);
            let mu = t * rho_mean;
            s -= m[k] * ((-alpha * (0.5 * (a.c + c[k])) + beta * mu) * t);
        }
        coef[k] = s;
    }
    let mut acc = prm.gravity;
    for ((&j, &fac), &s) in nbrs.iter().zip(facs).zip(coef.iter()) {
        let mut d = a.x - data[j as usize].x;
        if periodic {
            d = prm.domain.min_image(d);
        }
        acc += d * (s * fac);
    }
    acc
}

/// [`force_row_staged`] compiled with AVX2 (see [`crate::simd`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn force_row_staged_avx2<const D: usize, const P: u8, const V: u8>(
    i: usize,
    nbrs: &[u32],
    facs: &[f64],
    data: &[PairData<D>],
    prm: &ForceParams<'_, D>,
    st: &mut Stage,
) -> Vector<D> {
    force_row_staged::<D, P, V>(i, nbrs, facs, data, prm, st)
}

/// Pick the [`forces`] instance for run-time choices.
pub(crate) fn forces_dispatch<const D: usize>(
    pressure: u8,
    viscosity: u8,
    nl: &NeighbourList,
    data: &[PairData<D>],
    prm: &ForceParams<'_, D>,
    out: &mut [Vector<D>],
) {
    match (pressure, viscosity) {
        (P_NONE, V_NONE) => forces::<D, P_NONE, V_NONE>(nl, data, prm, out),
        (P_NONE, V_ARTIFICIAL) => forces::<D, P_NONE, V_ARTIFICIAL>(nl, data, prm, out),
        (P_NONE, _) => forces::<D, P_NONE, V_LAMINAR>(nl, data, prm, out),
        (P_SYMMETRIC, V_NONE) => forces::<D, P_SYMMETRIC, V_NONE>(nl, data, prm, out),
        (P_SYMMETRIC, V_ARTIFICIAL) => forces::<D, P_SYMMETRIC, V_ARTIFICIAL>(nl, data, prm, out),
        (P_SYMMETRIC, _) => forces::<D, P_SYMMETRIC, V_LAMINAR>(nl, data, prm, out),
        (_, V_NONE) => forces::<D, P_DIFFERENCE, V_NONE>(nl, data, prm, out),
        (_, V_ARTIFICIAL) => forces::<D, P_DIFFERENCE, V_ARTIFICIAL>(nl, data, prm, out),
        (_, _) => forces::<D, P_DIFFERENCE, V_LAMINAR>(nl, data, prm, out),
    }
}

/// Parameters of the drift loop; `None` for a term that is off.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DriftParams<'a, const D: usize> {
    pub h: f64,
    /// Fluid particles (XSPH averages over fluid neighbours only).
    pub n_fluid: usize,
    /// Reference sound speed of delta-SPH.
    pub c0: f64,
    pub continuity: bool,
    pub xsph: Option<f64>,
    pub delta: Option<f64>,
    pub shifting: Option<f64>,
    pub domain: &'a Domain<D>,
}

/// Drift rates of the fluid rows: `dx/dt` (velocity, XSPH, shifting) into
/// `dx` and the continuity rate (with delta-SPH) into `drho` (0 without
/// continuity). `CONT`, `XSPH`: those terms; `EXTRA`: delta-SPH or
/// shifting (read from `prm`).
fn drift<const D: usize, const CONT: bool, const XSPH: bool, const EXTRA: bool>(
    nl: &NeighbourList,
    data: &[PairData<D>],
    prm: &DriftParams<'_, D>,
    dx: &mut [Vector<D>],
    drho: &mut [f64],
) {
    let avx2 = crate::simd::use_avx2();
    dx.par_iter_mut()
        .zip(drho.par_iter_mut())
        .enumerate()
        .with_min_len(64)
        .with_max_len(ROWS_PER_TASK)
        .for_each(|(i, (dx, drho))| {
            let (nbrs, ws, facs) = nl.row(i);
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: `use_avx2` checked that this CPU has AVX2; the twin
                // is the same function compiled with it enabled.
                (*drho, *dx) =
                    unsafe { drift_row_avx2::<D, CONT, XSPH, EXTRA>(i, nbrs, ws, facs, data, prm) };
                return;
            }
            let _ = avx2;
            (*drho, *dx) = drift_row::<D, CONT, XSPH, EXTRA>(i, nbrs, ws, facs, data, prm);
        });
}

/// The drift rates of fluid row `i`: `(drho/dt, dx/dt)` (see [`drift`]).
#[inline(always)]
fn drift_row<const D: usize, const CONT: bool, const XSPH: bool, const EXTRA: bool>(
    i: usize,
    nbrs: &[u32],
    ws: &[f64],
    facs: &[f64],
    data: &[PairData<D>],
    prm: &DriftParams<'_, D>,
) -> (f64, Vector<D>) {
    let periodic = prm.domain.any_periodic();
    let (h, nf, c0) = (prm.h, prm.n_fluid, prm.c0);
    let eps = prm.xsph.unwrap_or(0.0);
    let delta = prm.delta.filter(|_| CONT);
    let shifting = prm.shifting;
    let a = &data[i];
    let mut rate = 0.0;
    let mut corr = Vector::<D>::zeros();
    let mut grad_c = Vector::<D>::zeros();
    let mut div_r = 0.0;
    for ((&j, &w), &fac) in nbrs.iter().zip(ws).zip(facs) {
        let b = &data[j as usize];
        let mut d = a.x - b.x;
        if periodic {
            d = prm.domain.min_image(d);
        }
        let v_ij = a.v - b.v;
        if CONT {
            // continuity_pair(m_j, v_ij, grad W_ij), grad W_ij = r_ij fac
            rate += b.m * fac * v_ij.dot(&d);
        }
        if XSPH && (j as usize) < nf {
            corr += xsph_pair(eps, b.m, 0.5 * (a.rho + b.rho), &v_ij, w);
        }
        if EXTRA {
            let grad = d * fac;
            let r2 = d.norm_squared();
            if let Some(delta) = delta {
                rate += density_diffusion_pair(delta, h, c0, b.m, a.rho, b.rho, &d, r2, &grad);
            }
            if shifting.is_some() {
                let v_j = b.m / b.rho;
                grad_c += grad * v_j;
                div_r -= v_j * r2 * fac;
            }
        }
    }
    if let (true, Some(a_shift)) = (EXTRA, shifting) {
        // none in the free-surface zone, where grad C is the surface's
        // and would push particles out of the fluid
        if div_r >= SHIFTING_SURFACE_ZONE * D as f64 {
            corr += particle_shifting_velocity(a_shift, h, &a.v, &grad_c);
        }
    }
    (rate, a.v + corr)
}

/// [`drift_row`] compiled with AVX2 (see [`crate::simd`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn drift_row_avx2<const D: usize, const CONT: bool, const XSPH: bool, const EXTRA: bool>(
    i: usize,
    nbrs: &[u32],
    ws: &[f64],
    facs: &[f64],
    data: &[PairData<D>],
    prm: &DriftParams<'_, D>,
) -> (f64, Vector<D>) {
    drift_row::<D, CONT, XSPH, EXTRA>(i, nbrs, ws, facs, data, prm)
}

/// Pick the [`drift`] instance for `prm`.
pub(crate) fn drift_dispatch<const D: usize>(
    nl: &NeighbourList,
    data: &[PairData<D>],
    prm: &DriftParams<'_, D>,
    dx: &mut [Vector<D>],
    drho: &mut [f64],
) {
    let extra = (prm.delta.is_some() && prm.continuity) || prm.shifting.is_some();
    match (prm.continuity, prm.xsph.is_some(), extra) {
        (false, false, false) => drift::<D, false, false, false>(nl, data, prm, dx, drho),
        (false, false, true) => drift::<D, false, false, true>(nl, data, prm, dx, drho),
        (false, true, false) => drift::<D, false, true, false>(nl, data, prm, dx, drho),
        (false, true, true) => drift::<D, false, true, true>(nl, data, prm, dx, drho),
        (true, false, false) => drift::<D, true, false, false>(nl, data, prm, dx, drho),
        (true, false, true) => drift::<D, true, false, true>(nl, data, prm, dx, drho),
        (true, true, false) => drift::<D, true, true, false>(nl, data, prm, dx, drho),
        (true, true, true) => drift::<D, true, true, true>(nl, data, prm, dx, drho),
    }
}

/// Continuity rates of the wall rows `first..first + drho.len()` (zero
/// without continuity).
pub(crate) fn wall_continuity<const D: usize>(
    nl: &NeighbourList,
    data: &[PairData<D>],
    first: usize,
    continuity: bool,
    domain: &Domain<D>,
    drho: &mut [f64],
) {
    let periodic = domain.any_periodic();
    drho.par_iter_mut().enumerate().with_min_len(64).with_max_len(ROWS_PER_TASK).for_each(|(k, drho)| {
        let i = first + k;
        let mut rate = 0.0;
        if continuity {
            let a = &data[i];
            let (nbrs, _, facs) = nl.row(i);
            for (&j, &fac) in nbrs.iter().zip(facs) {
                let b = &data[j as usize];
                let mut d = a.x - b.x;
                if periodic {
                    d = domain.min_image(d);
                }
                rate += continuity_pair(b.m, &(a.v - b.v), &(d * fac));
            }
        }
        *drho = rate;
    });
}
