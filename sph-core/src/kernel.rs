//! The smoothing-kernel trait.
//!
//! Every kernel here is radial: `W(r, h) = sigma_D / h^D * f(q)`, `q = r / h`,
//! with a compact support `q < kappa` (the support factor). An implementation
//! gives `sigma_D`, `f`, `f'` and `kappa`; `w`, `dw_dr` and the gradients
//! follow. The normalisation `sigma_D` makes `int W dV = 1` in `D` dimensions.

use crate::Vector;

/// A smoothing kernel valid in `D` dimensions.
///
/// Conventions: `r_ij = x_i - x_j`, `grad_w(r_ij, r, h)` is `grad_i W_ij`,
/// which equals `dW/dr * r_ij / r` and is antisymmetric in `i, j`.
pub trait Kernel<const D: usize>: Send + Sync + Clone + std::fmt::Debug + 'static {
    /// The name used in scene files (`"cubic_spline"`, ...).
    fn name(&self) -> &'static str;

    /// Support radius in units of h: `W = 0` for `r >= kappa h`.
    fn support_factor(&self) -> f64;

    /// The normalisation constant `sigma_D` for this dimension.
    fn sigma(&self) -> f64;

    /// Dimensionless shape `f(q)` for `0 <= q < kappa` (callers guarantee
    /// the range).
    fn shape(&self, q: f64) -> f64;

    /// Derivative `f'(q)` for `0 <= q < kappa`.
    fn shape_derivative(&self, q: f64) -> f64;

    /// `(f(q), f'(q))` together, for `0 <= q < kappa`; a kernel overrides
    /// it where the two share work.
    #[inline]
    fn shape_and_derivative(&self, q: f64) -> (f64, f64) {
        (self.shape(q), self.shape_derivative(q))
    }

    /// `(W(r, h), (dW/dr)(r, h) / r)`, given also `inv_h = 1/h` (hoisted
    /// by the caller: one multiplication instead of two divisions), both
    /// zero for `r >= kappa h`: what a neighbour list keeps per pair (the
    /// gradient is `r_ij` times the second). `r` must be `> 0`.
    #[inline]
    fn w_and_grad_factor(&self, r: f64, h: f64, inv_h: f64) -> (f64, f64) {
        if r >= self.support_factor() * h {
            return (0.0, 0.0);
        }
        let q = r * inv_h;
        let (f, df) = self.shape_and_derivative(q);
        let s = self.sigma() * inv_h.powi(D as i32);
        (s * f, s * inv_h * df / r)
    }

    /// Support radius `kappa h`.
    #[inline]
    fn support(&self, h: f64) -> f64 {
        self.support_factor() * h
    }

    /// `W(r, h)`; zero outside the support.
    #[inline]
    fn w(&self, r: f64, h: f64) -> f64 {
        let q = r / h;
        if q >= self.support_factor() {
            0.0
        } else {
            self.sigma() / h.powi(D as i32) * self.shape(q)
        }
    }

    /// `dW/dr (r, h)`; zero outside the support.
    #[inline]
    fn dw_dr(&self, r: f64, h: f64) -> f64 {
        let q = r / h;
        if q >= self.support_factor() {
            0.0
        } else {
            self.sigma() / h.powi(D as i32 + 1) * self.shape_derivative(q)
        }
    }

    /// `grad_i W(x_i - x_j)`, checked: zero at `r = 0` and outside the
    /// support. `r` must be `|r_ij|`.
    #[inline]
    fn grad_w(&self, r_ij: &Vector<D>, r: f64, h: f64) -> Vector<D> {
        if r <= 1e-12 * h || r >= self.support(h) {
            Vector::<D>::zeros()
        } else {
            self.grad_w_unchecked(r_ij, r, h)
        }
    }

    /// `grad_i W(x_i - x_j)` for the inner loop: the caller guarantees
    /// `0 < r < kappa h` (the neighbour search does, except for coincident
    /// particles, which the checked [`Kernel::grad_w`] handles).
    #[inline]
    fn grad_w_unchecked(&self, r_ij: &Vector<D>, r: f64, h: f64) -> Vector<D> {
        r_ij * (self.sigma() / h.powi(D as i32 + 1) * self.shape_derivative(r / h) / r)
    }
}
