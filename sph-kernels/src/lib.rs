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
//! [`Registered`] (its name and one line) and `Kernel<D>` (support,
//! `sigma`, `shape`, `shape_derivative`), then name the type in the
//! `registry!` line of this file. The conformance suite
//! (`tests/conformance.rs`) runs on every registered kernel.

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

use sph_core::{Kernel, MethodSpec, Registered, Result, SphError};

/// Generic code that runs with a concrete kernel (see [`with_kernel`]).
pub trait KernelVisitor<const D: usize> {
    /// What the visit returns.
    type Output;
    /// Run with kernel `k`.
    fn visit<K: Kernel<D>>(self, k: K) -> Self::Output;
}

/// The registry: each kernel type once. This line is all a new kernel
/// adds here; its name and description are its [`Registered::SPEC`].
macro_rules! registry {
    ($($kernel:ident),* $(,)?) => {
        /// The kernels, as `sph list` prints them and the scene validation
        /// and the conformance suite read them.
        pub const KERNELS: &[MethodSpec] = &[$(<$kernel as Registered>::SPEC),*];

        /// Look up a kernel by name and run `v` with it (static dispatch
        /// inside). An unknown name is an error that lists the known ones.
        pub fn with_kernel<const D: usize, V: KernelVisitor<D>>(name: &str, v: V) -> Result<V::Output> {
            $(
                if name == <$kernel as Registered>::SPEC.name {
                    return Ok(v.visit($kernel));
                }
            )*
            Err(unknown_kernel(name))
        }
    };
}

registry!(CubicSpline, QuinticSpline, WendlandC2, WendlandC4, Gaussian);

/// The error for an unknown kernel name.
pub fn unknown_kernel(name: &str) -> SphError {
    match sph_core::registry::find("methods.kernel", KERNELS, name) {
        Err(e) => e,
        Ok(_) => SphError::invalid("methods.kernel", name, "registered but not dispatched (a registry bug)"),
    }
}
