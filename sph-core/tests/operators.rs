//! Accuracy of the pair operators on a regular lattice: the laminar
//! viscosity term reproduces nu * laplacian(v), the delta-SPH term
//! delta h c0 laplacian(rho), continuity gives -rho div(v); each for a
//! quadratic or linear field with a known answer.

use sph_core::diffusion::molteni_colagrossi_pair;
use sph_core::operators::{continuity_pair, pressure_pair};
use sph_core::viscosity::morris_pair;
use sph_core::{Kernel, Vector};
use sph_kernels::{CubicSpline, QuinticSpline};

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

fn check_laplacians<K: Kernel<2>>(k: K, tol: f64) {
    let h = 1.3 * DX;
    let m = RHO0 * DX * DX;
    let nu = 1e-3;
    let x_i = Vector::<2>::new(0.3, 0.2);
    let vel = |x: Vector<2>| Vector::<2>::new(x[1] * x[1], 0.5 * x[0] * x[0]); // laplacian (2, 1)
    let (mut visc, mut diff, mut cont, mut press) = (Vector::<2>::zeros(), 0.0, 0.0, Vector::<2>::zeros());
    let rho = |x: Vector<2>| RHO0 * (1.0 + 0.1 * x[1] * x[1]); // laplacian 0.2 rho0
    let (delta, c0) = (0.1, 20.0);
    for r_ij in offsets(k.support(h)) {
        let x_j = x_i - r_ij;
        let r = r_ij.norm();
        let grad = k.grad_w(&r_ij, r, h);
        let v_ij = vel(x_i) - vel(x_j);
        visc += morris_pair(m, nu, RHO0, RHO0, &r_ij, r * r, h, &grad, &v_ij);
        diff += molteni_colagrossi_pair(delta, h, c0, m, rho(x_i), rho(x_j), &r_ij, r * r, &grad);
        // linear field v = (2x + y, -x + 3y): div v = 5
        let lin = |x: Vector<2>| Vector::<2>::new(2.0 * x[0] + x[1], -x[0] + 3.0 * x[1]);
        cont += continuity_pair(m, &(lin(x_i) - lin(x_j)), &grad);
        // uniform pressure: the symmetric force vanishes in the interior
        press += pressure_pair(m, 1e5 / (RHO0 * RHO0), 1e5 / (RHO0 * RHO0), &grad);
    }
    let want = Vector::<2>::new(2.0, 1.0) * nu;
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
