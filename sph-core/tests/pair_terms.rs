//! The production pair loops against a plain evaluation, for every
//! registered pair term: each viscosity model, density-diffusion model and
//! regularisation term (alone and all together), under both pressure
//! gradients, on random clouds in 2D and 3D. The reference computes the
//! renormalised density gradient (for the diffusion models that take it)
//! by its own all-pairs loop too.
//!
//! The production path gathers per-particle records, runs the Verlet
//! neighbour lists, the staged (vectorised) force row and its AVX2 twin,
//! and one monomorphised loop per set of terms. The reference is a double
//! loop over all pairs within the kernel support that calls each term's
//! formula directly. Registering a term is what puts it under this test:
//! the families are read from the registries.
//!
//! Tolerance: the two sum the same pair terms in another order, so they
//! agree to round-off, about 1e-15 of the largest magnitude per sum over
//! some 30 to 120 neighbours; 1e-10 of it is asserted. Each active term's
//! own contribution is checked to be at least 1e-4 of the rest, so that a
//! term the loop dropped would miss by a million times the tolerance.

use nalgebra::SMatrix;
use sph_core::diffusion::{DensityDiffusion, DiffusionModel, DiffusionVisitor, DENSITY_DIFFUSIONS};
use sph_core::operators::{pressure_difference_pair, pressure_pair};
use sph_core::pair::{DriftPair, ForcePair, PairData, RadialPair};
use sph_core::registry::{parse_params, MethodSpec, ParamDefault, ParamKind, ParamValues, RawValue};
use sph_core::regularisation::{
    Regularisation, RegularisationVisitor, Regulariser, RowScales, REGULARISATIONS,
};
use sph_core::viscosity::{PairForm, Viscosity, ViscosityModel, ViscosityVisitor, VISCOSITIES};
use sph_core::{
    DensityMode, DynamicalSystem, EquationOfState, Kernel, NoBoundary, OdeState, PressureGradient, SphConfig,
    SphState, SphSystem, Vector,
};
use sph_eos::Tait;
use sph_kernels::CubicSpline;

const RHO0: f64 = 1000.0;
const C0: f64 = 20.0;
const DX: f64 = 0.05;
/// The time step the evaluation is given (the transport velocity uses it).
const DT: f64 = 1e-4;

/// SplitMix64.
struct Rng(u64);
impl Rng {
    fn signed(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        2.0 * (((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    }
}

/// A jittered lattice of `side^D` particles with random velocities
/// (0.5 m/s) and densities (within 2 % of rho0).
fn cloud<const D: usize>(seed: u64, side: usize) -> (Vec<Vector<D>>, Vec<Vector<D>>, Vec<f64>) {
    let mut rng = Rng(seed);
    let n = side.pow(D as u32);
    let (mut pos, mut vel, mut rho) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..n {
        let mut idx = k;
        pos.push(Vector::<D>::from_fn(|_, _| {
            let i = idx % side;
            idx /= side;
            (i as f64 + 0.3 * rng.signed()) * DX
        }));
        vel.push(Vector::<D>::from_fn(|_, _| 0.5 * rng.signed()));
        rho.push(RHO0 * (1.0 + 0.02 * rng.signed()));
    }
    (pos, vel, rho)
}

/// Every parameter of `spec` at a value inside its range: its default, or
/// for a required one or a default of 0, the middle of the range
/// (geometric where the range is positive), so that each part of the
/// formula is exercised.
fn example(field: &str, spec: &MethodSpec) -> ParamValues {
    let given: Vec<(&str, RawValue)> = spec
        .params
        .iter()
        .filter_map(|p| {
            let ParamKind::Number { lo, hi } = p.kind else { return None };
            let mid = if lo > 0.0 { (lo * hi).sqrt() } else { 0.5 * (lo + hi) };
            match p.default {
                ParamDefault::Number(x) if x != 0.0 => None,
                _ => Some((p.name, RawValue::Number(mid))),
            }
        })
        .collect();
    parse_params(field, spec, &given).unwrap()
}

/// What one evaluation gives: accelerations, `dx/dt`, `drho/dt`.
struct Rates<const D: usize> {
    acc: Vec<Vector<D>>,
    dx: Vec<Vector<D>>,
    drho: Vec<f64>,
}

fn production<const D: usize>(cfg: &SphConfig<D>, seed: u64, side: usize) -> (Rates<D>, Vec<f64>) {
    let (pos, vel, rho) = cloud::<D>(seed, side);
    let n = pos.len();
    let eos = Tait::new(RHO0, C0).unwrap();
    let mut sys =
        SphSystem::new(CubicSpline, eos, NoBoundary, cfg.clone(), vec![RHO0 * DX.powi(D as i32); n]).unwrap();
    let mut state = sys.initial_state(pos, vel).unwrap();
    state.rho = rho;
    let mut r: SphState<D> = state.zeros_like();
    sys.rate(0.0, DT, &state, &mut r).unwrap();
    let p = sys.particles().p[..n].to_vec();
    (Rates { acc: r.vel, dx: r.pos, drho: r.rho }, p)
}

/// The plain evaluation: a double loop over all pairs within the support.
/// `base` gets gravity, pressure and continuity; `term` the plugin terms.
fn reference<const D: usize>(cfg: &SphConfig<D>, seed: u64, side: usize, p: &[f64]) -> (Rates<D>, Rates<D>) {
    let (pos, vel, rho) = cloud::<D>(seed, side);
    let n = pos.len();
    let eos = Tait::new(RHO0, C0).unwrap();
    let m = RHO0 * DX.powi(D as i32);
    let (k, h) = (CubicSpline, cfg.h);
    let support = Kernel::<D>::support(&k, h);
    let difference = cfg.pressure_gradient == Some(PressureGradient::CorrectedDifference);
    // a generalised Newtonian model's viscosity from each particle's
    // shear rate, sum_j V_j (v_j - v_i) (x) grad W_ij
    let mu: Vec<f64> = (0..n)
        .map(|i| {
            let mut g = SMatrix::<f64, D, D>::zeros();
            for j in (0..n).filter(|&j| j != i && (pos[i] - pos[j]).norm() < support) {
                let d = pos[i] - pos[j];
                g += (vel[j] - vel[i]) * (k.grad_w(&d, d.norm(), h).transpose() * (m / rho[j]));
            }
            cfg.viscosity.dynamic_viscosity(sph_core::viscosity::shear_rate(&g))
        })
        .collect();
    let record = |i: usize| {
        PairData::<D>::new(
            pos[i],
            vel[i],
            m,
            rho[i],
            if difference { p[i] } else { p[i] / (rho[i] * rho[i]) },
            if cfg.viscosity.needs_shear_rate() { mu[i] } else { eos.viscosity_speed(rho[i]) },
        )
    };
    let zero = || Rates::<D> {
        acc: vec![Vector::<D>::zeros(); n],
        dx: vec![Vector::<D>::zeros(); n],
        drho: vec![0.0; n],
    };
    // the renormalised density gradient of every particle (Antuono et al.
    // 2010, eq. 7): L_i sum_j V_j (rho_j - rho_i) grad W_ij
    let grad_rho: Vec<Vector<D>> = (0..n)
        .map(|i| {
            let mut l = SMatrix::<f64, D, D>::zeros();
            let mut g = Vector::<D>::zeros();
            for j in (0..n).filter(|&j| j != i && (pos[i] - pos[j]).norm() < support) {
                let d = pos[i] - pos[j];
                let grad = k.grad_w(&d, d.norm(), h);
                l -= grad * d.transpose() * (m / rho[j]);
                g += grad * (m / rho[j] * (rho[j] - rho[i]));
            }
            l.try_inverse().unwrap() * g
        })
        .collect();
    let (mut base, mut term) = (zero(), zero());
    for i in 0..n {
        let a = record(i);
        let pairs: Vec<usize> = (0..n).filter(|&j| j != i && (pos[i] - pos[j]).norm() < support).collect();
        // Bonet-Lok correction of the difference gradient
        let mut l = SMatrix::<f64, D, D>::zeros();
        for &j in &pairs {
            let d = pos[i] - pos[j];
            l -= k.grad_w(&d, d.norm(), h) * d.transpose() * (m / rho[j]);
        }
        let l = l.try_inverse().unwrap();
        let mut pgrad = Vector::<D>::zeros();
        base.acc[i] = cfg.gravity;
        base.dx[i] = vel[i];
        let mut drift_pairs = Vec::new();
        let mut diffusion_rate = 0.0;
        for &j in &pairs {
            let b = record(j);
            let d = pos[i] - pos[j];
            let r = d.norm();
            let grad = k.grad_w(&d, r, h);
            if difference {
                pgrad += pressure_difference_pair(m, rho[j], rho[i], p[i], p[j], &grad);
            } else {
                base.acc[i] += pressure_pair(m, a.pq, b.pq, &grad);
            }
            base.drho[i] += m * (vel[i] - vel[j]).dot(&grad);
            term.acc[i] += cfg.viscosity.visit(ViscosityPair { a: &a, b: &b, d, grad, h });
            let (w, fac) = Kernel::<D>::w_and_grad_factor(&k, r, h, 1.0 / h);
            drift_pairs.push((b, d, w, fac, grad_rho[j]));
        }
        let drift_pairs: Vec<DriftPair<D>> = drift_pairs
            .iter()
            .map(|(b, d, w, fac, g)| DriftPair {
                a: &a,
                b,
                b_is_fluid: true,
                b_is_wall: false,
                wall_density_evolves: false,
                r_ij: *d,
                v_ij: a.v - b.v,
                w: *w,
                fac: *fac,
                h,
                inv_w_dx: 1.0 / Kernel::<D>::w(&k, DX, h),
                grad_rho_i: grad_rho[i],
                grad_rho_j: *g,
                moment_given: false,
            })
            .collect();
        for pair in &drift_pairs {
            diffusion_rate += cfg.density_diffusion.visit(DiffusionPair(pair));
        }
        if difference {
            base.acc[i] += l * pgrad;
        }
        term.drho[i] = diffusion_rate;
        term.dx[i] = cfg.regularisation.visit(RegularisationRow { a: &a, pairs: &drift_pairs, h });
    }
    if let Some(tv) = cfg.regularisation.transport_velocity {
        // Adami, Hu & Adams (2013): dv~_i = -(dt/2) (p_b/m) sum_j (V_i^2 + V_j^2) grad W_ij
        // in dx/dt, and (1/m) sum_j (V_i^2 + V_j^2) (A_i + A_j)/2 . grad W_ij in the
        // acceleration, A = rho v dv~^T
        let pb = tv.background_pressure.unwrap_or(2.0 * RHO0 * C0 * C0);
        let vol = |i: usize| m / rho[i];
        let pos = &pos;
        let pairs = |i: usize| (0..n).filter(move |&j| j != i && (pos[i] - pos[j]).norm() < support);
        let grad = |i: usize, j: usize| {
            let d = pos[i] - pos[j];
            k.grad_w(&d, d.norm(), h)
        };
        let dv: Vec<Vector<D>> = (0..n)
            .map(|i| {
                let sum = pairs(i)
                    .fold(Vector::<D>::zeros(), |s, j| s + grad(i, j) * (vol(i).powi(2) + vol(j).powi(2)));
                sum * (-0.5 * DT * pb / m)
            })
            .collect();
        for i in 0..n {
            term.dx[i] += dv[i];
            for j in pairs(i) {
                let g = grad(i, j);
                let stress = vel[i] * (rho[i] * dv[i].dot(&g)) + vel[j] * (rho[j] * dv[j].dot(&g));
                term.acc[i] += stress * (0.5 * (vol(i).powi(2) + vol(j).powi(2)) / m);
            }
        }
    }
    (base, term)
}

/// One pair's viscous acceleration, by the model's own formula.
struct ViscosityPair<'a, const D: usize> {
    a: &'a PairData<D>,
    b: &'a PairData<D>,
    d: Vector<D>,
    grad: Vector<D>,
    h: f64,
}
impl<const D: usize> ViscosityVisitor for ViscosityPair<'_, D> {
    type Output = Vector<D>;
    fn visit<V: ViscosityModel>(self, v: V) -> Vector<D> {
        let (a, b, d, h) = (self.a, self.b, self.d, self.h);
        match V::FORM {
            PairForm::Off => Vector::<D>::zeros(),
            PairForm::Radial => {
                let s = v.radial(&RadialPair {
                    h,
                    eta2: 0.01 * h * h,
                    vr: (a.v - b.v).dot(&d),
                    r2: d.norm_squared(),
                    m_j: b.m,
                    rho_i: a.rho,
                    rho_j: b.rho,
                    c_i: a.c,
                    c_j: b.c,
                });
                self.grad * s
            }
            PairForm::Vector => {
                v.vector(&ForcePair { a, b, r_ij: d, r2: d.norm_squared(), grad: self.grad, h })
            }
        }
    }
}

struct DiffusionPair<'a, 'p, const D: usize>(&'a DriftPair<'p, D>);
impl<const D: usize> DiffusionVisitor for DiffusionPair<'_, '_, D> {
    type Output = f64;
    fn visit<M: DiffusionModel>(self, m: M) -> f64 {
        m.pair(self.0, C0)
    }
}

/// A regularisation set's correction to `dx_i/dt` over row `a`'s pairs.
struct RegularisationRow<'a, 'p, const D: usize> {
    a: &'a PairData<D>,
    pairs: &'a [DriftPair<'p, D>],
    h: f64,
}
impl<const D: usize> RegularisationVisitor for RegularisationRow<'_, '_, D> {
    type Output = Vector<D>;
    fn visit<R: Regulariser>(self, r: R) -> Vector<D> {
        let mut corr = Vector::<D>::zeros();
        let mut acc = R::start::<D>();
        for p in self.pairs {
            r.pair(&mut acc, &mut corr, p);
        }
        r.finish(acc, &mut corr, self.a, &RowScales { h: self.h, c0: C0, moment: None });
        corr
    }
}

fn max_norm<const D: usize>(v: &[Vector<D>]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.norm()))
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Compare one quantity: production against base + term.
fn compare_vec<const D: usize>(
    what: &str,
    prod: &[Vector<D>],
    base: &[Vector<D>],
    term: &[Vector<D>],
    active: bool,
) {
    let scale = max_norm(base) + max_norm(term);
    let err = prod.iter().zip(base).zip(term).fold(0.0f64, |m, ((p, b), t)| m.max((p - (b + t)).norm()));
    assert!(
        err <= 1e-10 * scale,
        "{what}: production differs from the plain evaluation by {err:e} (scale {scale:e})"
    );
    if active {
        assert!(
            max_norm(term) >= 1e-4 * max_norm(base),
            "{what}: the term is invisible ({:e})",
            max_norm(term)
        );
    }
}

fn compare_scalar(what: &str, prod: &[f64], base: &[f64], term: &[f64], active: bool) {
    let scale = max_abs(base) + max_abs(term);
    let err = prod.iter().zip(base).zip(term).fold(0.0f64, |m, ((p, b), t)| m.max((p - (b + t)).abs()));
    assert!(
        err <= 1e-10 * scale,
        "{what}: production differs from the plain evaluation by {err:e} (scale {scale:e})"
    );
    if active {
        assert!(max_abs(term) >= 1e-4 * max_abs(base), "{what}: the term is invisible ({:e})", max_abs(term));
    }
}

fn check<const D: usize>(label: &str, cfg: &SphConfig<D>, side: usize) {
    let (prod, p) = production(cfg, 7, side);
    let (base, term) = reference(cfg, 7, side, &p);
    let visc = cfg.viscosity.spec().name != "none";
    compare_vec(&format!("{label}: acceleration"), &prod.acc, &base.acc, &term.acc, visc);
    compare_scalar(
        &format!("{label}: drho/dt"),
        &prod.drho,
        &base.drho,
        &term.drho,
        cfg.density_diffusion.is_active(),
    );
    compare_vec(&format!("{label}: dx/dt"), &prod.dx, &base.dx, &term.dx, cfg.regularisation.is_active());
}

fn configs<const D: usize>() -> Vec<(String, SphConfig<D>)> {
    let mut out = Vec::new();
    let mut base = SphConfig::<D>::new(1.3 * DX);
    base.gravity[D - 1] = -9.81;
    base.density = DensityMode::Continuity;
    base.max_density_error = 0.5;
    for gradient in [PressureGradient::Symmetric, PressureGradient::CorrectedDifference] {
        let mut g = base.clone();
        g.pressure_gradient = Some(gradient);
        for spec in VISCOSITIES {
            let mut c = g.clone();
            c.viscosity = Viscosity::from_params(&example("methods.viscosity", spec)).unwrap();
            out.push((format!("{gradient:?} + viscosity {}", spec.name), c));
        }
        for spec in DENSITY_DIFFUSIONS {
            let mut c = g.clone();
            c.density_diffusion =
                DensityDiffusion::from_params(&example("methods.density_diffusion", spec)).unwrap();
            out.push((format!("{gradient:?} + density diffusion {}", spec.name), c));
        }
        let mut all = Vec::new();
        for spec in REGULARISATIONS {
            let p = example("methods.regularisation", spec);
            let mut c = g.clone();
            c.regularisation = Regularisation::from_params(std::slice::from_ref(&p)).unwrap();
            out.push((format!("{gradient:?} + regularisation {}", spec.name), c));
            all.push(p);
        }
        let mut c = g.clone();
        c.regularisation = Regularisation::from_params(&all).unwrap();
        out.push((format!("{gradient:?} + every regularisation"), c));
        // delta-plus shifting with a diffusion model whose density-gradient
        // pass builds the moment matrix that the shifting then reads (the
        // reference sums it pair by pair)
        for spec in DENSITY_DIFFUSIONS {
            let mut c = g.clone();
            c.density_diffusion =
                DensityDiffusion::from_params(&example("methods.density_diffusion", spec)).unwrap();
            c.regularisation = Regularisation::from_params(&[example(
                "methods.regularisation",
                &<sph_core::regularisation::DeltaPlusShifting as sph_core::Registered>::SPEC,
            )])
            .unwrap();
            out.push((format!("{gradient:?} + density diffusion {} + delta-plus shifting", spec.name), c));
        }
    }
    out
}

#[test]
fn production_loops_match_a_plain_evaluation_2d() {
    for (label, cfg) in configs::<2>() {
        check(&label, &cfg, 14);
    }
}

#[test]
fn production_loops_match_a_plain_evaluation_3d() {
    for (label, cfg) in configs::<3>() {
        check(&label, &cfg, 7);
    }
}

/// The drift rates at a state reuse the density gradient of the force pass
/// before them only where they are at its densities: a drift at other
/// densities (the same positions) gives what a system that never saw the
/// first densities gives, bit for bit. Antuono's delta-SPH with delta-plus
/// shifting (the dam break's default), in 2D.
#[test]
fn a_drift_at_new_densities_does_not_reuse_the_force_pass_gradient() {
    let mut cfg = SphConfig::<2>::new(1.3 * DX);
    cfg.density = DensityMode::Continuity;
    cfg.max_density_error = 0.5;
    cfg.density_diffusion = DensityDiffusion::from_params(&example(
        "methods.density_diffusion",
        &<sph_core::diffusion::Antuono as sph_core::Registered>::SPEC,
    ))
    .unwrap();
    cfg.regularisation = Regularisation::from_params(&[example(
        "methods.regularisation",
        &<sph_core::regularisation::DeltaPlusShifting as sph_core::Registered>::SPEC,
    )])
    .unwrap();
    let (pos, vel, rho) = cloud::<2>(11, 12);
    let n = pos.len();
    let system = || {
        SphSystem::new(
            CubicSpline,
            Tait::new(RHO0, C0).unwrap(),
            NoBoundary,
            cfg.clone(),
            vec![RHO0 * DX * DX; n],
        )
        .unwrap()
    };
    let mut first = system().initial_state(pos, vel).unwrap();
    first.rho = rho;
    let mut second = first.clone();
    second.rho.iter_mut().enumerate().for_each(|(i, r)| *r *= 1.0 + 0.01 * ((i % 7) as f64 - 3.0) / 3.0);
    let drift_after_kick = |kicked: &SphState<2>| {
        let mut sys = system();
        let mut r = kicked.zeros_like();
        sys.kick_rate(0.0, DT, kicked, &mut r).unwrap();
        sys.drift_rate(0.5 * DT, DT, &second, &mut r).unwrap();
        r
    };
    let reused = drift_after_kick(&first);
    let fresh = drift_after_kick(&second);
    assert_eq!(reused.rho, fresh.rho, "continuity rates");
    assert_eq!(reused.pos, fresh.pos, "drift velocities");
}
