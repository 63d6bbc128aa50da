//! The one error type of the workbench.

use thiserror::Error;

/// Everything that can go wrong in a run, each variant carrying the offending
/// value so that the message names field, value and reason.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SphError {
    /// A user-supplied parameter is out of its valid range.
    #[error("invalid parameter `{field}` = {value}: {reason}")]
    InvalidParameter {
        /// Name of the field, as written in a scene file.
        field: String,
        /// The value given, formatted.
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// A geometry (particle set, contour, box) cannot be used.
    #[error("invalid geometry: {0}")]
    InvalidGeometry(String),
    /// A user-given time step is above a stability limit.
    #[error("time step dt = {dt:e} s exceeds the {limit} limit {max:e} s")]
    TimeStepTooLarge {
        /// The requested time step.
        dt: f64,
        /// Which limit it violates (acoustic CFL, viscous, body force, ...).
        limit: &'static str,
        /// The largest admissible value under that limit.
        max: f64,
    },
    /// The run became unstable; the last good state was kept.
    #[error("unstable at t = {time:.6} s (step {step}): particle {particle} has {quantity} = {value}")]
    Unstable {
        /// Simulated time of the failing step.
        time: f64,
        /// Step number of the failing step.
        step: u64,
        /// Index of the first offending particle.
        particle: usize,
        /// Which quantity went bad (position, velocity, density, density error, ...).
        quantity: &'static str,
        /// Its value, formatted.
        value: String,
    },
    /// A linear solve failed (singular system, no convergence).
    #[error("linear solver failed at step {step}: {reason} (residual {residual:e})")]
    SolverFailed {
        /// Step number.
        step: u64,
        /// What failed.
        reason: String,
        /// Last residual norm, NaN if none.
        residual: f64,
    },
    /// Reading or writing a file failed.
    #[error("i/o error on {path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error, formatted.
        message: String,
    },
}

impl SphError {
    /// Shorthand for [`SphError::InvalidParameter`].
    pub fn invalid(field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        SphError::InvalidParameter { field: field.into(), value: value.to_string(), reason: reason.into() }
    }

    /// Shorthand for [`SphError::Io`].
    pub fn io(path: impl AsRef<std::path::Path>, err: impl std::fmt::Display) -> Self {
        SphError::Io { path: path.as_ref().display().to_string(), message: err.to_string() }
    }
}

/// Result alias used throughout the workbench.
pub type Result<T, E = SphError> = std::result::Result<T, E>;

/// Refuse a parameter that is not finite and strictly positive.
pub fn require_positive(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(SphError::invalid(field, value, "must be finite and > 0"))
    }
}

/// Refuse a parameter that is not finite and non-negative.
pub fn require_non_negative(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(SphError::invalid(field, value, "must be finite and >= 0"))
    }
}
