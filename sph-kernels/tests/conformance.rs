//! Conformance suite written once and instantiated for every kernel in 1D,
//! 2D and 3D (see the `conformance!` list at the bottom).

use sph_core::{Kernel, Vector};
use sph_kernels::{
    with_kernel, CubicSpline, Gaussian, KernelVisitor, QuinticSpline, WendlandC2, WendlandC4, KERNELS,
};

/// Surface measure of the unit sphere in D dimensions.
fn sphere_area(d: usize) -> f64 {
    match d {
        1 => 2.0,
        2 => 2.0 * std::f64::consts::PI,
        3 => 4.0 * std::f64::consts::PI,
        _ => unreachable!(),
    }
}

/// Composite Simpson over [a, b] with n (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let dx = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += w * f(a + i as f64 * dx);
    }
    s * dx / 3.0
}

/// Integral of W over its support, radially, split at the integer q where
/// the splines have kinks. h = 0.7 (any h must give 1).
pub fn integral<K: Kernel<D>, const D: usize>(k: &K) -> f64 {
    let h = 0.7;
    let kappa = k.support_factor();
    let mut total = 0.0;
    let mut a = 0.0;
    while a < kappa - 1e-12 {
        let b = (a + 1.0).min(kappa);
        total += simpson(
            |r| sphere_area(D) * r.powi(D as i32 - 1) * k.w(r, h),
            a * h,
            // stay inside the support: W jumps to 0 at the cut for the Gaussian
            b * h * (1.0 - 1e-15),
            4000,
        );
        a = b;
    }
    total
}

fn unit_dirs<const D: usize>(n: usize, seed: u64) -> Vec<Vector<D>> {
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    };
    (0..n)
        .map(|_| loop {
            let v = Vector::<D>::from_fn(|_, _| next());
            let nrm = v.norm();
            if nrm > 0.1 && nrm <= 1.0 {
                break v / nrm;
            }
        })
        .collect()
}

fn check_normalisation<K: Kernel<D>, const D: usize>(k: K) {
    let i = integral::<K, D>(&k);
    assert!((i - 1.0).abs() <= 1e-6, "{} {D}D: integral of W = {i}", k.name());
}

fn check_positive_and_compact<K: Kernel<D>, const D: usize>(k: K) {
    let h = 1.3;
    let kappa = k.support_factor();
    for i in 0..=3000 {
        let q = kappa * i as f64 / 3000.0;
        let w = k.w(q * h, h);
        if q < kappa {
            assert!(w >= 0.0, "{} {D}D: W({q}) = {w} < 0", k.name());
        } else {
            assert_eq!(w, 0.0, "{} {D}D: W at the support edge", k.name());
        }
        let beyond = kappa * (1.0 + i as f64 / 3000.0);
        assert_eq!(k.w(beyond * h, h), 0.0, "{} {D}D: W({beyond}) != 0", k.name());
        assert_eq!(k.dw_dr(beyond * h, h), 0.0, "{} {D}D: dW/dr({beyond}) != 0", k.name());
    }
    // W(0) decreasing away from the centre overall
    assert!(k.w(0.0, h) > k.w(0.5 * h, h));
}

fn check_gradient<K: Kernel<D>, const D: usize>(k: K) {
    let h = 0.9;
    let kappa = k.support_factor();
    for (n, dir) in unit_dirs::<D>(200, 7).into_iter().enumerate() {
        let r = kappa * h * (n as f64 + 0.5) / 200.0;
        let rij = dir * r;
        let g = k.grad_w(&rij, r, h);
        let g_back = k.grad_w(&(-rij), r, h);
        assert_eq!(g, -g_back, "{} {D}D: grad W not antisymmetric", k.name());
        let expect = dir * k.dw_dr(r, h);
        assert!(
            (g - expect).norm() <= 1e-14 * (1.0 + expect.norm()),
            "{} {D}D: grad W != dW/dr e_r at r = {r}",
            k.name()
        );
    }
    assert_eq!(k.grad_w(&Vector::<D>::zeros(), 0.0, h), Vector::<D>::zeros());
}

/// The fused pair evaluation of the neighbour lists, `w_and_grad_factor`,
/// agrees with `w` and `dw_dr / r` everywhere in and beyond the support.
fn check_fused_pair_values<K: Kernel<D>, const D: usize>(k: K) {
    let h = 0.7;
    let kappa = k.support_factor();
    let scale_w = k.w(0.0, h);
    let scale_f = (1..1000).map(|i| k.dw_dr(kappa * h * i as f64 / 1000.0, h).abs()).fold(0.0, f64::max) / h;
    for i in 1..=1200 {
        let r = 1.2 * kappa * h * i as f64 / 1200.0;
        if (r - kappa * h).abs() <= 1e-12 * h {
            continue; // at the cut, r / h and r * (1/h) may round to either side
        }
        let (w, fac) = k.w_and_grad_factor(r, h, 1.0 / h);
        let (w_ref, fac_ref) = (k.w(r, h), k.dw_dr(r, h) / r);
        assert!((w - w_ref).abs() <= 1e-13 * scale_w, "{} {D}D: W at r = {r}: {w} vs {w_ref}", k.name());
        assert!(
            (fac - fac_ref).abs() <= 1e-12 * scale_f.max(fac_ref.abs()),
            "{} {D}D: (dW/dr)/r at r = {r}: {fac} vs {fac_ref}",
            k.name()
        );
        if r >= kappa * h {
            assert_eq!((w, fac), (0.0, 0.0), "{} {D}D: nonzero beyond the support at r = {r}", k.name());
        }
    }
}

fn check_derivative_fd<K: Kernel<D>, const D: usize>(k: K) {
    let h = 1.1;
    let kappa = k.support_factor();
    let scale = (0..1000).map(|i| k.dw_dr(kappa * h * i as f64 / 1000.0, h).abs()).fold(0.0, f64::max);
    let mut worst: f64 = 0.0;
    for i in 1..500 {
        let q = 0.02 + (kappa - 0.04) * i as f64 / 500.0;
        // away from kinks at integer q
        if (q - q.round()).abs() < 0.01 {
            continue;
        }
        let r = q * h;
        let eps = 1e-5 * h;
        let fd = (k.w(r + eps, h) - k.w(r - eps, h)) / (2.0 * eps);
        let exact = k.dw_dr(r, h);
        let rel = (fd - exact).abs() / exact.abs().max(1e-3 * scale);
        worst = worst.max(rel);
    }
    assert!(worst <= 1e-6, "{} {D}D: worst relative FD error of dW/dr = {worst:e}", k.name());
}

/// Midpoint rule for int grad W dV on a grid shifted off the kernel centre,
/// relative to int |grad W| dV.
pub fn gradient_integral<K: Kernel<D>, const D: usize>(k: &K) -> f64 {
    let h = 1.0;
    let half = k.support(h);
    let n: usize = match D {
        1 => 4000,
        2 => 400,
        _ => 90,
    };
    let dx = 2.0 * half / n as f64;
    let shift = 0.3137 * dx;
    let total_pts = n.pow(D as u32);
    let mut sum = Vector::<D>::zeros();
    let mut abs_sum = 0.0;
    for idx in 0..total_pts {
        let mut rem = idx;
        let mut x = Vector::<D>::zeros();
        for k2 in 0..D {
            x[k2] = -half + (rem % n) as f64 * dx + 0.5 * dx + shift * (k2 + 1) as f64;
            rem /= n;
        }
        let r = x.norm();
        let g = k.grad_w(&x, r, h);
        sum += g;
        abs_sum += g.norm();
    }
    sum.norm() / abs_sum
}

fn check_gradient_integral<K: Kernel<D>, const D: usize>(k: K) {
    let rel = gradient_integral::<K, D>(&k);
    // The truncated Gaussian jumps by ~1e-4 W(0) at its cut, which the
    // shifted grid samples unevenly: allow that jump's share.
    let tol = if k.name() == "gaussian" { 1e-5 } else { 1e-6 };
    assert!(rel <= tol, "{} {D}D: |int grad W| / int |grad W| = {rel:e}", k.name());
}

/// Shepard sum dx^D sum_j W(x - x_j) on an infinite regular lattice at
/// h = 1.3 dx, at a lattice node and at a cell centre; returns the larger
/// deviation from one.
pub fn lattice_sum_deviation<K: Kernel<D>, const D: usize>(k: &K) -> f64 {
    let dx = 1.0;
    let h = 1.3 * dx;
    let m = (k.support(h) / dx).ceil() as i64 + 1;
    let side = (2 * m + 1) as usize;
    let mut worst: f64 = 0.0;
    for off in [0.0, 0.5] {
        let mut s = 0.0;
        for idx in 0..side.pow(D as u32) {
            let mut rem = idx;
            let mut x = Vector::<D>::zeros();
            for k2 in 0..D {
                x[k2] = ((rem % side) as i64 - m) as f64 * dx + off * dx;
                rem /= side;
            }
            s += k.w(x.norm(), h);
        }
        worst = worst.max((s * dx.powi(D as i32) - 1.0).abs());
    }
    worst
}

/// Stated tolerances for the lattice sum at h = 1.3 dx (measured values in
/// the README): the splines and the Gaussian reproduce one closely, the
/// Wendland kernels (made for larger h/dx) are about 1 % off.
fn lattice_tolerance(name: &str) -> f64 {
    match name {
        "cubic_spline" => 5e-3,
        "quintic_spline" => 5e-4,
        "gaussian" => 5e-4,
        // the Wendland kernels, and the bound for any kernel registered
        // later: one within 1.5 % at h = 1.3 dx
        _ => 1.5e-2,
    }
}

fn check_lattice_sum<K: Kernel<D>, const D: usize>(k: K) {
    let dev = lattice_sum_deviation::<K, D>(&k);
    let tol = lattice_tolerance(k.name());
    println!("lattice sum {} {D}D: |sum - 1| = {dev:.2e} (tolerance {tol:.1e})", k.name());
    assert!(dev <= tol, "{} {D}D: lattice sum off by {dev:e} > {tol:e}", k.name());
}

/// Every check of the suite for one kernel in `D` dimensions.
struct Suite;

impl<const D: usize> KernelVisitor<D> for Suite {
    type Output = ();
    fn visit<K: Kernel<D>>(self, k: K) {
        check_normalisation::<K, D>(k.clone());
        check_positive_and_compact::<K, D>(k.clone());
        check_gradient::<K, D>(k.clone());
        check_fused_pair_values::<K, D>(k.clone());
        check_derivative_fd::<K, D>(k.clone());
        check_gradient_integral::<K, D>(k.clone());
        check_lattice_sum::<K, D>(k);
    }
}

/// The whole suite on every registered kernel in 1D, 2D and 3D: a kernel
/// named in the registry is under test with no line added here.
#[rstest::rstest]
fn every_registered_kernel_conforms(#[values(1, 2, 3)] d: usize) {
    assert!(!KERNELS.is_empty());
    for spec in KERNELS {
        match d {
            1 => with_kernel::<1, _>(spec.name, Suite).unwrap(),
            2 => with_kernel::<2, _>(spec.name, Suite).unwrap(),
            _ => with_kernel::<3, _>(spec.name, Suite).unwrap(),
        }
    }
}

/// The normalisation constants agree with the reference table
/// (data/reference/sph_kernel_normalisation.csv, the truncated-exact column).
#[test]
fn sigma_matches_reference_table() {
    let table = include_str!("../../data/reference/sph_kernel_normalisation.csv");
    let mut checked = 0;
    for line in table.lines().filter(|l| !l.starts_with('#') && !l.starts_with("kernel")) {
        let cols: Vec<&str> = line.split(',').collect();
        let expect: f64 = cols[6].parse().expect("numeric column");
        let got = match (cols[0], cols[1]) {
            ("cubic_spline_M4", "1D") => Kernel::<1>::sigma(&CubicSpline),
            ("cubic_spline_M4", "2D") => Kernel::<2>::sigma(&CubicSpline),
            ("cubic_spline_M4", "3D") => Kernel::<3>::sigma(&CubicSpline),
            ("quintic_spline_M6", "1D") => Kernel::<1>::sigma(&QuinticSpline),
            ("quintic_spline_M6", "2D") => Kernel::<2>::sigma(&QuinticSpline),
            ("quintic_spline_M6", "3D") => Kernel::<3>::sigma(&QuinticSpline),
            ("wendland_C2", "1D") => Kernel::<1>::sigma(&WendlandC2),
            ("wendland_C2", "2D") => Kernel::<2>::sigma(&WendlandC2),
            ("wendland_C2", "3D") => Kernel::<3>::sigma(&WendlandC2),
            ("wendland_C4", "1D") => Kernel::<1>::sigma(&WendlandC4),
            ("wendland_C4", "2D") => Kernel::<2>::sigma(&WendlandC4),
            ("wendland_C4", "3D") => Kernel::<3>::sigma(&WendlandC4),
            ("gaussian_trunc3h", "1D") => Kernel::<1>::sigma(&Gaussian),
            ("gaussian_trunc3h", "2D") => Kernel::<2>::sigma(&Gaussian),
            ("gaussian_trunc3h", "3D") => Kernel::<3>::sigma(&Gaussian),
            other => panic!("unexpected row {other:?}"),
        };
        // The table's truncated-Gaussian entries come from its own quadrature
        // and are off the closed forms by up to 1.3e-6 (3D: 0.1796663735 against
        // 1/(pi^1.5 erf 3 - 6 pi e^-9) = 0.1796661482); our sigma is checked against the
        // integral directly in `normalisation`. The splines agree to 1e-9.
        let tol = if cols[0].starts_with("gaussian") { 2e-6 } else { 1e-9 };
        assert!((got - expect).abs() <= tol * expect, "{line}: sigma = {got}");
        checked += 1;
    }
    assert_eq!(checked, 15);
}
