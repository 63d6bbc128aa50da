//! # sph-kernels
//!
//! The smoothing kernels of the workbench, one file each: [`Gaussian`]
//! (truncated at 3h, renormalised), [`CubicSpline`] (M4), [`QuinticSpline`]
//! (M6), [`WendlandC2`] and [`WendlandC4`]. Every one implements
//! [`sph_core::Kernel`] for D = 1, 2, 3.
//!
//! Kernels are chosen by name at run time through [`with_kernel`], which
//! hands a concrete (statically dispatched) kernel to generic code:
//!
//! ```
//! use sph_core::Kernel;
//! use sph_kernels::{with_kernel, KernelVisitor};
//! struct W0;
//! impl KernelVisitor<2> for W0 {
//!     type Output = f64;
//!     fn visit<K: Kernel<2>>(self, k: K) -> f64 { k.w(0.0, 1.0) }
//! }
//! let w0 = with_kernel::<2, _>("cubic_spline", W0).unwrap();
//! assert!((w0 - 10.0 / (7.0 * std::f64::consts::PI)).abs() < 1e-15);
//! ```
//!
//! Adding a kernel: write `my_kernel.rs` with a unit struct implementing
//! `Kernel<D>` (name, support, `sigma`, `shape`, `shape_derivative`), add it to
//! [`KERNEL_NAMES`] and [`with_kernel`], and add one line to the conformance
//! test list in `tests/conformance.rs`.

#![warn(missing_docs)]

mod cubic_spline;
mod gaussian;
mod quintic_spline;
mod wendland_c2;
mod wendland_c4;

pub use cubic_spline::CubicSpline;
pub use gaussian::Gaussian;
pub use quintic_spline::QuinticSpline;
pub use wendland_c2::WendlandC2;
pub use wendland_c4::WendlandC4;

use sph_core::{Kernel, Result, SphError};

/// Names accepted by [`with_kernel`], as written in scene files.
pub const KERNEL_NAMES: &[&str] =
    &["cubic_spline", "quintic_spline", "wendland_c2", "wendland_c4", "gaussian"];

/// Generic code that runs with a concrete kernel (see [`with_kernel`]).
pub trait KernelVisitor<const D: usize> {
    /// What the visit returns.
    type Output;
    /// Run with kernel `k`.
    fn visit<K: Kernel<D>>(self, k: K) -> Self::Output;
}

/// Look up a kernel by name and run `v` with it (static dispatch inside).
/// An unknown name is an error that lists the known ones.
pub fn with_kernel<const D: usize, V: KernelVisitor<D>>(name: &str, v: V) -> Result<V::Output> {
    Ok(match name {
        "cubic_spline" => v.visit(CubicSpline),
        "quintic_spline" => v.visit(QuinticSpline),
        "wendland_c2" => v.visit(WendlandC2),
        "wendland_c4" => v.visit(WendlandC4),
        "gaussian" => v.visit(Gaussian),
        _ => return Err(unknown_kernel(name)),
    })
}

/// The error for an unknown kernel name.
pub fn unknown_kernel(name: &str) -> SphError {
    SphError::invalid(
        "kernel",
        format!("\"{name}\""),
        format!("unknown kernel; known: {}", KERNEL_NAMES.join(", ")),
    )
}
