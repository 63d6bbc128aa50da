//! The pair loops of a rate evaluation, one specialised loop per
//! combination of terms.
//!
//! A step runs two kinds of loop over the neighbour lists: the forces
//! (pressure, viscosity, gravity) and the drift rates (continuity, density
//! diffusion, regularisation). Each is a free function generic over the
//! terms it contains (the pressure term as a const parameter; the
//! viscosity, diffusion and regularisation as the plugin types of
//! [`crate::viscosity`], [`crate::diffusion`], [`crate::regularisation`],
//! whose pair formulas live in their own files), so a term that is off is
//! not in the compiled loop at all: one loop over every term with run-time
//! switches kept so many values live that its accumulators went to the
//! stack.
//! The neighbour data a pair needs is gathered into one [`PairData`] record
//! per particle (one cache line in 2D) before each loop, instead of six
//! arrays.
//!
//! The loops are gather-style (each row sums over its own list, in the list
//! order), so results are the same for any thread count. The force loop
//! for scalar pair terms is staged (see `force_row_staged`), and the row
//! functions have AVX2 twins chosen at run time ([`crate::simd`]).

use rayon::prelude::*;

use crate::diffusion::{DensityDiffusion, DiffusionModel, DiffusionVisitor, NoDiffusion};
use crate::operators::{continuity_pair, pressure_difference_pair};
use crate::pair::{DriftPair, ForcePair, PairData, RadialPair};
use crate::par::ROWS_PER_TASK;
use crate::regularisation::{Regularisation, RegularisationVisitor, Regulariser, RowScales};
use crate::viscosity::{PairForm, Viscosity, ViscosityModel, ViscosityVisitor};
use crate::{Domain, NeighbourList, Vector};

/// Pressure term of the force loop.
pub(crate) const P_NONE: u8 = 0;
/// Symmetric pressure gradient (seed eq. 15).
pub(crate) const P_SYMMETRIC: u8 = 1;
/// Corrected difference gradient (Bonet & Lok 1999).
pub(crate) const P_DIFFERENCE: u8 = 2;

/// The Bonet & Lok (1999) correction `L_i = B_i^-1` of a moment matrix
/// `B_i = sum_j V_j grad W_ij (x_j - x_i)^T`, the identity where it cannot
/// be inverted (or its inverse is not finite).
#[inline(always)]
pub(crate) fn bonet_lok<const D: usize>(m: &nalgebra::SMatrix<f64, D, D>) -> nalgebra::SMatrix<f64, D, D> {
    m.try_inverse().filter(|l| l.iter().all(|x| x.is_finite())).unwrap_or_else(nalgebra::SMatrix::identity)
}

/// Parameters of the force loop.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ForceParams<'a, const D: usize> {
    pub gravity: Vector<D>,
    pub h: f64,
    pub domain: &'a Domain<D>,
    /// Bonet-Lok matrices of the fluid rows (difference form only).
    pub correction: &'a [nalgebra::SMatrix<f64, D, D>],
}

/// The acceleration of fluid row `i` from its neighbours `nbrs` with
/// gradient factors `facs`: gravity plus the pressure term `P` (the `P_*`
/// constants) and the viscosity model `V`.
#[inline(always)]
fn force_row<const D: usize, const P: u8, V: ViscosityModel>(
    i: usize,
    nbrs: &[u32],
    facs: &[f64],
    data: &[PairData<D>],
    prm: &ForceParams<'_, D>,
    visc: &V,
) -> Vector<D> {
    let periodic = prm.domain.any_periodic();
    let h = prm.h;
    let eta2 = 0.01 * h * h;
    let a = &data[i];
    let mut acc = prm.gravity;
    let mut pgrad = Vector::<D>::zeros();
    for (&j, &fac) in nbrs.iter().zip(facs) {
        let b = &data[j as usize];
        let mut d = a.x - b.x;
        if periodic {
            d = prm.domain.min_image(d);
        }
        // The symmetric pressure term and a radial viscosity are both a
        // scalar times grad W_ij = r_ij (dW/dr)/r: summed as one scalar
        // `coef` and applied to r_ij once.
        let grad = d * fac;
        let r2 = d.norm_squared();
        let mut coef = 0.0;
        match P {
            P_SYMMETRIC => coef -= b.m * (a.pq + b.pq),
            P_DIFFERENCE => pgrad += pressure_difference_pair(b.m, b.rho, a.rho, a.pq, b.pq, &grad),
            _ => {}
        }
        match V::FORM {
            PairForm::Radial => {
                coef += visc.radial(&RadialPair {
                    h,
                    eta2,
                    vr: (a.v - b.v).dot(&d),
                    r2,
                    m_j: b.m,
                    rho_i: a.rho,
                    rho_j: b.rho,
                    c_i: a.c,
                    c_j: b.c,
                });
            }
            PairForm::Vector => acc += visc.vector(&ForcePair { a, b, r_ij: d, r2, grad, h }),
            PairForm::Off => {}
        }
        if P == P_SYMMETRIC || V::FORM == PairForm::Radial {
            acc += d * (coef * fac);
        }
    }
    if P == P_DIFFERENCE {
        acc += prm.correction[i] * pgrad;
    }
    acc
}

/// Where the force loop also builds, in the same sweep over the pairs, the
/// renormalised density gradient of each fluid row and its moment matrix
/// (see [`force_row_staged`]).
pub(crate) struct GradientOut<'a, const D: usize> {
    /// `<grad rho>^L_i`.
    pub gradient: &'a mut [Vector<D>],
    /// `B_i = sum_j V_j grad W_ij (x_j - x_i)^T`, before inversion.
    pub moments: &'a mut [nalgebra::SMatrix<f64, D, D>],
}

/// Accelerations of the fluid rows `0..out.len()` into `out` (see
/// [`force_row`]); with `grad`, where the row is the staged one, also the
/// renormalised density gradients. Returns whether it built them.
fn forces<const D: usize, const P: u8, V: ViscosityModel>(
    nl: &NeighbourList,
    data: &[PairData<D>],
    prm: &ForceParams<'_, D>,
    visc: &V,
    out: &mut [Vector<D>],
    grad: Option<GradientOut<'_, D>>,
) -> bool {
    if (P == P_SYMMETRIC || V::FORM == PairForm::Radial) && P != P_DIFFERENCE && V::FORM != PairForm::Vector {
        // every pair term a scalar times r_ij: the staged row
        let avx2 = crate::simd::use_avx2();
        // the scratch lives on the stack of each task
        let Some(g) = grad else {
            out.par_iter_mut().enumerate().with_min_len(64).with_max_len(ROWS_PER_TASK).for_each_init(
                Stage::new,
                |st, (i, out)| {
                    let (nbrs, _, facs) = nl.row(i);
                    #[cfg(target_arch = "x86_64")]
                    if avx2 {
                        // SAFETY: `use_avx2` checked that this CPU has AVX2; the
                        // twin is the same function compiled with it enabled.
                        *out = unsafe {
                            force_row_staged_avx2::<D, P, V, false>(i, nbrs, facs, data, prm, visc, st).0
                        };
                        return;
                    }
                    let _ = avx2;
                    *out = force_row_staged::<D, P, V, false>(i, nbrs, facs, data, prm, visc, st).0;
                },
            );
            return false;
        };
        out.par_iter_mut()
            .zip(g.gradient.par_iter_mut())
            .zip(g.moments.par_iter_mut())
            .enumerate()
            .with_min_len(64)
            .with_max_len(ROWS_PER_TASK)
            .for_each_init(Stage::new, |st, (i, ((out, grad), moment))| {
                let (nbrs, _, facs) = nl.row(i);
                #[cfg(target_arch = "x86_64")]
                if avx2 {
                    // SAFETY: as above
                    (*out, *grad, *moment) =
                        unsafe { force_row_staged_avx2::<D, P, V, true>(i, nbrs, facs, data, prm, visc, st) };
                    return;
                }
                let _ = avx2;
                (*out, *grad, *moment) =
                    force_row_staged::<D, P, V, true>(i, nbrs, facs, data, prm, visc, st);
            });
        return true;
    }
    out.par_iter_mut().enumerate().with_min_len(64).with_max_len(ROWS_PER_TASK).for_each(|(i, out)| {
        let (nbrs, _, facs) = nl.row(i);
        *out = force_row::<D, P, V>(i, nbrs, facs, data, prm, visc);
    });
    false
}

/// Pairs per chunk of [`force_row_staged`].
const STAGE: usize = 64;

/// Scratch of [`force_row_staged`]: the pair inputs of one chunk of a row,
/// one array each, on the stack of the task (no allocation in a step).
struct Stage {
    vr: [f64; STAGE],
    r2: [f64; STAGE],
    m: [f64; STAGE],
    pq: [f64; STAGE],
    c: [f64; STAGE],
    rho: [f64; STAGE],
    vol: [f64; STAGE],
    coef: [f64; STAGE],
}

impl Stage {
    fn new() -> Self {
        let z = [0.0; STAGE];
        Self { vr: z, r2: z, m: z, pq: z, c: z, rho: z, vol: z, coef: z }
    }
}

/// [`force_row`] for the terms that are a scalar times `r_ij` (symmetric
/// pressure, a [`PairForm::Radial`] viscosity) in three stages, over chunks
/// of [`STAGE`] pairs in the list's order: gather each pair's inputs into
/// arrays, compute every pair's scalar in a loop over those
/// arrays (no dependence between pairs, so the compiler vectorises it,
/// division included), then sum `r_ij fac coef` in the list order. The same
/// arithmetic as [`force_row`] per pair; the stages only let the
/// long chain of one pair (a division in the middle) overlap with the
/// next ones.
///
/// With `G` the last stage also sums the row's moment matrix and density
/// gradient, `B_i = sum_j V_j grad W_ij (x_j - x_i)^T` and
/// `sum_j V_j (rho_j - rho_i) grad W_ij`, and returns
/// `(acceleration, B_i^-1 sum_j V_j (rho_j - rho_i) grad W_ij, B_i)`, the
/// renormalised density gradient of Antuono's delta-SPH (the Bonet & Lok
/// inverse, the identity where `B_i` cannot be inverted), with the
/// operations, in the order, of
/// [`crate::solver::SphSystem`]'s own pass for it, so the bits are the
/// same: the drift loop that follows at the same positions and densities
/// then needs no pass of its own over the pairs. Without `G` the two are
/// zero.
#[inline(always)]
fn force_row_staged<const D: usize, const P: u8, V: ViscosityModel, const G: bool>(
    i: usize,
    nbrs: &[u32],
    facs: &[f64],
    data: &[PairData<D>],
    prm: &ForceParams<'_, D>,
    visc: &V,
    st: &mut Stage,
) -> (Vector<D>, Vector<D>, nalgebra::SMatrix<f64, D, D>) {
    let periodic = prm.domain.any_periodic();
    let h = prm.h;
    let eta2 = 0.01 * h * h;
    let a = &data[i];
    let mut acc = prm.gravity;
    let mut moment = nalgebra::SMatrix::<f64, D, D>::zeros();
    let mut grad_rho = Vector::<D>::zeros();
    // chunk by chunk, in the list's order: the sum below adds the pairs
    // in the same order as one pass over the whole row would
    let mut first = 0;
    while first < nbrs.len() {
        let n = (nbrs.len() - first).min(STAGE);
        let (nbrs, facs) = (&nbrs[first..first + n], &facs[first..first + n]);
        first += n;
        let (vr, r2, m, pq, c, rho, vol, coef) = (
            &mut st.vr[..n],
            &mut st.r2[..n],
            &mut st.m[..n],
            &mut st.pq[..n],
            &mut st.c[..n],
            &mut st.rho[..n],
            &mut st.vol[..n],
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
            if G {
                vol[k] = b.vol;
            }
        }
        for k in 0..n {
            let mut s = 0.0;
            if P == P_SYMMETRIC {
                s -= m[k] * (a.pq + pq[k]);
            }
            if V::FORM == PairForm::Radial {
                s += visc.radial(&RadialPair {
                    h,
                    eta2,
                    vr: vr[k],
                    r2: r2[k],
                    m_j: m[k],
                    rho_i: a.rho,
                    rho_j: rho[k],
                    c_i: a.c,
                    c_j: c[k],
                });
            }
            coef[k] = s;
        }
        for (k, ((&j, &fac), &s)) in nbrs.iter().zip(facs).zip(coef.iter()).enumerate() {
            let mut d = a.x - data[j as usize].x;
            if periodic {
                d = prm.domain.min_image(d);
            }
            acc += d * (s * fac);
            if G {
                let grad = d * fac;
                // the order of operations of `moment_matrix`
                moment -= grad * d.transpose() * vol[k];
                grad_rho += grad * (vol[k] * (rho[k] - a.rho));
            }
        }
    }
    if G {
        grad_rho = bonet_lok(&moment) * grad_rho;
    }
    (acc, grad_rho, moment)
}

/// [`force_row_staged`] compiled with AVX2 (see [`crate::simd`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn force_row_staged_avx2<const D: usize, const P: u8, V: ViscosityModel, const G: bool>(
    i: usize,
    nbrs: &[u32],
    facs: &[f64],
    data: &[PairData<D>],
    prm: &ForceParams<'_, D>,
    visc: &V,
    st: &mut Stage,
) -> (Vector<D>, Vector<D>, nalgebra::SMatrix<f64, D, D>) {
    force_row_staged::<D, P, V, G>(i, nbrs, facs, data, prm, visc, st)
}

/// Pick the [`forces`] instance for run-time choices: the pressure term
/// (`P_*`) and the viscosity model. With `grad`, returns whether the loop
/// also built the density gradients (see [`forces`]).
pub(crate) fn forces_dispatch<const D: usize>(
    pressure: u8,
    viscosity: &Viscosity,
    nl: &NeighbourList,
    data: &[PairData<D>],
    prm: &ForceParams<'_, D>,
    out: &mut [Vector<D>],
    grad: Option<GradientOut<'_, D>>,
) -> bool {
    struct Call<'a, 'p, 'g, const D: usize> {
        pressure: u8,
        nl: &'a NeighbourList,
        data: &'a [PairData<D>],
        prm: &'a ForceParams<'p, D>,
        out: &'a mut [Vector<D>],
        grad: Option<GradientOut<'g, D>>,
    }
    impl<const D: usize> ViscosityVisitor for Call<'_, '_, '_, D> {
        type Output = bool;
        fn visit<V: ViscosityModel>(self, v: V) -> bool {
            let Call { pressure, nl, data, prm, out, grad } = self;
            match pressure {
                P_NONE => forces::<D, P_NONE, V>(nl, data, prm, &v, out, grad),
                P_SYMMETRIC => forces::<D, P_SYMMETRIC, V>(nl, data, prm, &v, out, grad),
                _ => forces::<D, P_DIFFERENCE, V>(nl, data, prm, &v, out, grad),
            }
        }
    }
    viscosity.visit(Call { pressure, nl, data, prm, out, grad })
}

/// Parameters of the drift loop.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DriftParams<'a, const D: usize> {
    pub h: f64,
    /// Fluid particles (XSPH averages over fluid neighbours only).
    pub n_fluid: usize,
    /// Wall particles, right after the fluid ones (mirror ghosts follow).
    pub n_wall: usize,
    /// Reference sound speed of density diffusion.
    pub c0: f64,
    /// `1 / W(dx)` at the particle spacing ([`DriftPair::inv_w_dx`]).
    pub inv_w_dx: f64,
    pub continuity: bool,
    /// The wall particles carry their own density by continuity
    /// ([`DriftPair::wall_density_evolves`]).
    pub wall_density_evolves: bool,
    pub diffusion: DensityDiffusion,
    pub regularisation: Regularisation,
    pub domain: &'a Domain<D>,
    /// Renormalised density gradients of the fluid rows (empty unless the
    /// diffusion model needs them).
    pub density_gradient: &'a [Vector<D>],
    /// The moment matrices of the fluid rows from the density-gradient
    /// pass ([`RowScales::moment`]; empty where that pass did not keep
    /// them).
    pub moments: &'a [nalgebra::SMatrix<f64, D, D>],
}

/// Drift rates of the fluid rows: `dx/dt` (velocity and the regularisation
/// set `R`) into `dx` and the continuity rate (with the diffusion model
/// `M`) into `drho` (0 without continuity, `CONT`).
fn drift<const D: usize, const CONT: bool, M: DiffusionModel, R: Regulariser>(
    nl: &NeighbourList,
    data: &[PairData<D>],
    prm: &DriftParams<'_, D>,
    terms: (M, R),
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
                    unsafe { drift_row_avx2::<D, CONT, M, R>(i, nbrs, ws, facs, data, prm, &terms) };
                return;
            }
            let _ = avx2;
            (*drho, *dx) = drift_row::<D, CONT, M, R>(i, nbrs, ws, facs, data, prm, &terms);
        });
}

/// The drift rates of fluid row `i`: `(drho/dt, dx/dt)` (see [`drift`]).
#[inline(always)]
fn drift_row<const D: usize, const CONT: bool, M: DiffusionModel, R: Regulariser>(
    i: usize,
    nbrs: &[u32],
    ws: &[f64],
    facs: &[f64],
    data: &[PairData<D>],
    prm: &DriftParams<'_, D>,
    (diffusion, reg): &(M, R),
) -> (f64, Vector<D>) {
    let periodic = prm.domain.any_periodic();
    let (h, nf, c0) = (prm.h, prm.n_fluid, prm.c0);
    let a = &data[i];
    let zero = Vector::<D>::zeros();
    let grad_rho_i = if M::NEEDS_DENSITY_GRADIENT { prm.density_gradient[i] } else { zero };
    let mut rate = 0.0;
    let mut corr = Vector::<D>::zeros();
    let mut acc = R::start::<D>();
    let moment = prm.moments.get(i).copied();
    let moment_given = moment.is_some();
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
        let b_is_fluid = (j as usize) < nf;
        let b_is_wall = !b_is_fluid && (j as usize) < nf + prm.n_wall;
        let grad_rho_j =
            if M::NEEDS_DENSITY_GRADIENT && b_is_fluid { prm.density_gradient[j as usize] } else { zero };
        let pair = DriftPair {
            a,
            b,
            b_is_fluid,
            b_is_wall,
            wall_density_evolves: prm.wall_density_evolves,
            r_ij: d,
            v_ij,
            w,
            fac,
            h,
            inv_w_dx: prm.inv_w_dx,
            grad_rho_i,
            grad_rho_j,
            moment_given,
        };
        reg.pair(&mut acc, &mut corr, &pair);
        if CONT && M::ACTIVE {
            rate += diffusion.pair(&pair, c0);
        }
    }
    reg.finish(acc, &mut corr, a, &RowScales { h, c0, moment });
    (rate, a.v + corr)
}

/// [`drift_row`] compiled with AVX2 (see [`crate::simd`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn drift_row_avx2<const D: usize, const CONT: bool, M: DiffusionModel, R: Regulariser>(
    i: usize,
    nbrs: &[u32],
    ws: &[f64],
    facs: &[f64],
    data: &[PairData<D>],
    prm: &DriftParams<'_, D>,
    terms: &(M, R),
) -> (f64, Vector<D>) {
    drift_row::<D, CONT, M, R>(i, nbrs, ws, facs, data, prm, terms)
}

/// Pick the [`drift`] instance for `prm` (diffusion only with continuity),
/// and run it over the fluid rows (`dx`, `drho`) and [`wall_rates`] over
/// the wall rows (`drho_wall`, the rows right after the fluid's).
pub(crate) fn drift_dispatch<const D: usize>(
    nl: &NeighbourList,
    data: &[PairData<D>],
    prm: &DriftParams<'_, D>,
    dx: &mut [Vector<D>],
    drho: &mut [f64],
    drho_wall: &mut [f64],
) {
    struct Call<'a, 'p, const D: usize> {
        nl: &'a NeighbourList,
        data: &'a [PairData<D>],
        prm: &'a DriftParams<'p, D>,
        dx: &'a mut [Vector<D>],
        drho: &'a mut [f64],
        drho_wall: &'a mut [f64],
    }
    struct WithDiffusion<'a, 'p, const D: usize, M>(Call<'a, 'p, D>, M);
    impl<'a, 'p, const D: usize> DiffusionVisitor for Call<'a, 'p, D> {
        type Output = ();
        fn visit<M: DiffusionModel>(self, m: M) {
            let reg = self.prm.regularisation;
            reg.visit(WithDiffusion(self, m));
        }
    }
    impl<const D: usize, M: DiffusionModel> RegularisationVisitor for WithDiffusion<'_, '_, D, M> {
        type Output = ();
        fn visit<R: Regulariser>(self, r: R) {
            let WithDiffusion(Call { nl, data, prm, dx, drho, drho_wall }, m) = self;
            if prm.continuity {
                drift::<D, true, M, R>(nl, data, prm, (m, r), dx, drho);
            } else {
                drift::<D, false, M, R>(nl, data, prm, (m, r), dx, drho);
            }
            wall_rates(nl, data, prm, m, drho_wall);
        }
    }
    let call = Call { nl, data, prm, dx, drho, drho_wall };
    if prm.continuity {
        prm.diffusion.visit(call);
    } else {
        call.visit(NoDiffusion);
    }
}

/// Density rates of the boundary rows `n_fluid..n_fluid + drho.len()`:
/// continuity, plus for the wall particles (not the mirrors) the diffusion
/// model's [`DiffusionModel::wall_row_pair`] over fluid neighbours where
/// the walls' density evolves (zero without continuity).
fn wall_rates<const D: usize, M: DiffusionModel>(
    nl: &NeighbourList,
    data: &[PairData<D>],
    prm: &DriftParams<'_, D>,
    diffusion: M,
    drho: &mut [f64],
) {
    let periodic = prm.domain.any_periodic();
    let nf = prm.n_fluid;
    let diffuse = M::ACTIVE && prm.wall_density_evolves;
    drho.par_iter_mut().enumerate().with_min_len(64).with_max_len(ROWS_PER_TASK).for_each(|(k, drho)| {
        let i = nf + k;
        let diffuse = diffuse && k < prm.n_wall;
        let mut rate = 0.0;
        if prm.continuity {
            let a = &data[i];
            let (nbrs, ws, facs) = nl.row(i);
            let zero = Vector::<D>::zeros();
            for ((&j, &w), &fac) in nbrs.iter().zip(ws).zip(facs) {
                let b = &data[j as usize];
                let mut d = a.x - b.x;
                if periodic {
                    d = prm.domain.min_image(d);
                }
                let v_ij = a.v - b.v;
                rate += continuity_pair(b.m, &v_ij, &(d * fac));
                if diffuse && (j as usize) < nf {
                    let grad_rho_j =
                        if M::NEEDS_DENSITY_GRADIENT { prm.density_gradient[j as usize] } else { zero };
                    let pair = DriftPair {
                        a,
                        b,
                        b_is_fluid: true,
                        b_is_wall: false,
                        wall_density_evolves: true,
                        r_ij: d,
                        v_ij,
                        w,
                        fac,
                        h: prm.h,
                        inv_w_dx: prm.inv_w_dx,
                        grad_rho_i: zero,
                        grad_rho_j,
                        moment_given: false,
                    };
                    rate += diffusion.wall_row_pair(&pair, prm.c0);
                }
            }
        }
        *drho = rate;
    });
}
