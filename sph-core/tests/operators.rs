//! Accuracy of the pair operators on a regular lattice: the laminar
//! viscosity term reproduces nu * laplacian(v), the delta-SPH term
//! delta h c0 laplacian(rho), continuity gives -rho div(v); each for a
//! quadratic or linear field with a known answer.

use sph_core::diffusion::molteni_colagrossi_pair;
use sph_core::operators::{continuity_pair, pressure_pair};
use sph_core::viscosity::morris_pair;
use sph_core::{Kernel, Vector};
use sph_kernels::{CubicSpline, QuinticSpline, WendlandC4};

const DX: f64 = 0.01;
const RHO0: f64 = 1000.0;

/// Lattice offsets r_ij = x_i - x_j of the neighbours of the centre.
fn offsets(reach: f64) -> Vec<Vector<2>> {
    let m = (reach / DX).ceil() as i64 + 1;
    let mut out = Vec::new();
    for j in -m..=m {
        for i in -m..=m {
            let r = Vector::<2>::new(i as f64 * DX, j as f64 * DX);
            if (i, j) != (0, 0) && r.norm() < reach {
                out.push(-r); // x_j = x_i + r, so r_ij = -r
            }
        }
    }
    out
}

/// The laminar term at `x_i` on the lattice at smoothing length `h`, for
/// the quadratic field `v = (y^2, x^2/2)`, and what it should be,
/// `nu laplacian(v) = nu (2, 1)`.
fn morris_on_quadratic<K: Kernel<2>>(k: &K, h: f64) -> (Vector<2>, Vector<2>) {
    let (m, nu) = (RHO0 * DX * DX, 1e-3);
    let x_i = Vector::<2>::new(0.3, 0.2);
    let vel = |x: Vector<2>| Vector::<2>::new(x[1] * x[1], 0.5 * x[0] * x[0]);
    let mut visc = Vector::<2>::zeros();
    for r_ij in offsets(k.support(h)) {
        let r = r_ij.norm();
        let grad = k.grad_w(&r_ij, r, h);
        visc += morris_pair(m, nu, RHO0, RHO0, &r_ij, r * r, h, &grad, &(vel(x_i) - vel(x_i - r_ij)));
    }
    (visc, Vector::<2>::new(2.0, 1.0) * nu)
}

fn check_laplacians<K: Kernel<2>>(k: K, tol: f64) {
    let h = 1.3 * DX;
    let m = RHO0 * DX * DX;
    let x_i = Vector::<2>::new(0.3, 0.2);
    let (visc, want) = morris_on_quadratic(&k, h);
    let (mut diff, mut cont, mut press) = (0.0, 0.0, Vector::<2>::zeros());
    let rho = |x: Vector<2>| RHO0 * (1.0 + 0.1 * x[1] * x[1]); // laplacian 0.2 rho0
    let (delta, c0) = (0.1, 20.0);
    for r_ij in offsets(k.support(h)) {
        let x_j = x_i - r_ij;
        let r = r_ij.norm();
        let grad = k.grad_w(&r_ij, r, h);
        diff += molteni_colagrossi_pair(delta, h, c0, m / rho(x_j), rho(x_i), rho(x_j), &r_ij, r * r, &grad);
        // linear field v = (2x + y, -x + 3y): div v = 5
        let lin = |x: Vector<2>| Vector::<2>::new(2.0 * x[0] + x[1], -x[0] + 3.0 * x[1]);
        cont += continuity_pair(m, &(lin(x_i) - lin(x_j)), &grad);
        // uniform pressure: the symmetric force vanishes in the interior
        press += pressure_pair(m, 1e5 / (RHO0 * RHO0), 1e5 / (RHO0 * RHO0), &grad);
    }
    println!(
        "{}: viscous {visc:?} want {want:?}; diffusion {diff} want {}",
        k.name(),
        delta * h * c0 * 0.2 * RHO0
    );
    assert!((visc - want).norm() <= tol * want.norm(), "{}: viscous term {visc:?}, want {want:?}", k.name());
    let want_d = delta * h * c0 * 0.2 * RHO0;
    // the kernel's second moment on the lattice sets the accuracy (1.3 dx is coarse)
    assert!((diff - want_d).abs() <= 3.0 * tol * want_d, "{}: diffusion {diff}, want {want_d}", k.name());
    assert!(
        (cont + RHO0 * 5.0).abs() <= tol * RHO0 * 5.0,
        "{}: continuity {cont}, want {}",
        k.name(),
        -RHO0 * 5.0
    );
    assert!(press.norm() < 1e-6 * 1e5 / RHO0 / DX, "{}: uniform pressure gives {press:?}", k.name());
}

#[test]
fn operators_reproduce_known_derivatives_cubic() {
    check_laplacians(CubicSpline, 0.02);
}

#[test]
fn operators_reproduce_known_derivatives_quintic() {
    check_laplacians(QuinticSpline, 0.01);
}

/// The rate `drho/dt` of a block of particles at rest (free surface on
/// every side) whose density is linear in height, with the diffusion
/// model `diffusion` as the only term.
fn diffusion_of_a_linear_density(diffusion: sph_core::DensityDiffusion) -> Vec<f64> {
    use sph_core::{DensityMode, DynamicalSystem, NoBoundary, OdeState, SphConfig, SphState, SphSystem};
    let n = 20;
    let pos: Vec<Vector<2>> = (0..n * n)
        .map(|k| Vector::<2>::new((k % n) as f64 * DX + DX / 2.0, (k / n) as f64 * DX + DX / 2.0))
        .collect();
    let mut cfg = SphConfig::<2>::new(1.3 * DX);
    cfg.density = DensityMode::Continuity;
    cfg.density_diffusion = diffusion;
    let eos = sph_eos::Tait::new(RHO0, 20.0).unwrap();
    let mut sys = SphSystem::new(CubicSpline, eos, NoBoundary, cfg, vec![RHO0 * DX * DX; n * n]).unwrap();
    let mut state = sys.initial_state(pos.clone(), vec![Vector::<2>::zeros(); n * n]).unwrap();
    // hydrostatic-like: 2 % over the block's height
    for (r, x) in state.rho.iter_mut().zip(&pos) {
        *r = RHO0 * (1.0 + 0.02 * x[1] / (n as f64 * DX));
    }
    let mut r: SphState<2> = state.zeros_like();
    sys.rate(0.0, 1e-5, &state, &mut r).unwrap();
    r.rho
}

/// Antuono et al. (2010): with the renormalised density gradient the
/// delta-SPH term vanishes for a linear density field pair by pair, also
/// where the support is cut by the free surface, where the Molteni &
/// Colagrossi term does not. What is left is the `0.01 h^2` regularisation
/// of `1 / r^2`: at most `0.01 h^2 / (dx^2 + 0.01 h^2) = 1.7 %` of each
/// pair's first term at h = 1.3 dx, so 5 % of the Molteni-Colagrossi rate
/// bounds it.
#[test]
fn renormalised_delta_sph_leaves_a_linear_density_alone() {
    use sph_core::diffusion::{Antuono, MolteniColagrossi};
    let mc = diffusion_of_a_linear_density(MolteniColagrossi { delta: 0.1 }.into());
    let an = diffusion_of_a_linear_density(Antuono { delta: 0.1 }.into());
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    println!("max |drho/dt|: Molteni-Colagrossi {:.3e}, Antuono {:.3e}", max(&mc), max(&an));
    // the surface rows feel the Molteni-Colagrossi term, of the order of
    // delta h c0 |grad rho| / dx = 260 kg/m^3/s there: 1 is well inside
    assert!(max(&mc) > 1.0, "the case does not exercise the surface: {}", max(&mc));
    assert!(max(&an) <= 0.05 * max(&mc), "Antuono {:e} against Molteni-Colagrossi {:e}", max(&an), max(&mc));
}

/// The laminar term's Laplacian on a lattice fine against the kernel
/// (h = 4 dx), where the lattice sum is close to the kernel's continuous
/// integral: `nu laplacian(v)` of a quadratic field, which that integral
/// gives exactly, to within `tol`. Morris' own guard `0.01 h^2` in the
/// denominator would make it 1.4 % (cubic) to 2.1 % (Wendland C4) too weak
/// here (see `sph_core::viscosity::MORRIS_ETA2_OVER_H2`).
fn check_viscous_laplacian_fine<K: Kernel<2>>(k: K, tol: f64) {
    let (visc, want) = morris_on_quadratic(&k, 4.0 * DX);
    let err = (visc - want).norm() / want.norm();
    println!("{}: h = 4 dx, viscous {visc:?} want {want:?}, relative error {err:.2e}", k.name());
    assert!(err <= tol, "{}: viscous term {visc:?}, want {want:?} (relative error {err:.3e})", k.name());
}

#[test]
fn viscous_laplacian_has_no_bias_on_a_fine_lattice() {
    // well inside the 1.4-2.1 % of Morris' guard
    check_viscous_laplacian_fine(CubicSpline, 2e-3);
    check_viscous_laplacian_fine(QuinticSpline, 2e-3);
    check_viscous_laplacian_fine(WendlandC4, 2e-3);
}
