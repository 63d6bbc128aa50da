//! The one error type of the workbench.

use thiserror::Error;

/// Everything that can go wrong in a run, each variant carrying the offending
/// value so that the message names field, value and reason.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SphError {
    /// A user-supplied parameter is out of its valid range.
    #[error("invalid parameter `{field}` = {}: {}", short_value(value), cut(reason, 4 * MAX_VALUE_CHARS))]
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
    /// The run was stopped from outside (a signal) after a completed step;
    /// its outputs were written first.
    #[error("interrupted at t = {time:.6} s (step {step}): {reason}")]
    Interrupted {
        /// Simulated time reached.
        time: f64,
        /// Steps completed.
        step: u64,
        /// What stopped it (`SIGINT`, `SIGTERM`).
        reason: String,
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
    ///
    /// The message shows the value short: a number whose decimal form runs
    /// long (`1e300` written out) in scientific form, and any value over
    /// [`MAX_VALUE_CHARS`] characters cut, with its length.
    pub fn invalid(field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        SphError::InvalidParameter { field: field.into(), value: value.to_string(), reason: reason.into() }
    }

    /// Shorthand for [`SphError::Io`].
    pub fn io(path: impl AsRef<std::path::Path>, err: impl std::fmt::Display) -> Self {
        SphError::Io { path: path.as_ref().display().to_string(), message: err.to_string() }
    }
}

/// Longest value an error message repeats in full.
pub const MAX_VALUE_CHARS: usize = 120;

/// A number in short form for messages: as written when that is short
/// (`0.03`, `1000`), else in scientific form with at most 6 significant
/// digits (`1e300`, `1.6e147`).
pub fn short_number(x: f64) -> String {
    let plain = x.to_string();
    if !x.is_finite() || (plain.len() <= 10 && (x == 0.0 || x.abs() >= 1e-3)) {
        return plain;
    }
    let sci = format!("{x:e}");
    if sci.len() <= 12 {
        sci
    } else {
        // trim the mantissa's trailing zeros of the 6-digit form
        let s = format!("{x:.5e}");
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

/// A value for a message: a long number in short form, a long text cut.
fn short_value(v: &str) -> String {
    match v.trim().parse::<f64>() {
        Ok(x) => short_number(x),
        Err(_) => cut(v, MAX_VALUE_CHARS),
    }
}

/// `v`, or its head and its length if it is longer than `max` characters.
fn cut(v: &str, max: usize) -> String {
    let n = v.chars().count();
    if n <= max {
        return v.to_string();
    }
    let head: String = v.chars().take(max.saturating_sub(20)).collect();
    format!("{head}... ({n} characters)")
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_show_numbers_short_and_cut_long_values() {
        assert_eq!(short_number(0.03), "0.03");
        assert_eq!(short_number(1e300), "1e300");
        assert_eq!(short_number(1.0 / 3.0), "3.33333e-1");
        assert_eq!(short_number(1e-6), "1e-6");
        let e = SphError::invalid("numerics.rho0", 1e300, "too large").to_string();
        assert!(e.contains("= 1e300:") && e.len() < 80, "{e}");
        let e = SphError::invalid("geometry", "x".repeat(100_000), "bad").to_string();
        assert!(e.len() < 200 && e.contains("(100000 characters)"), "{e}");
    }
}
