//! # sph-integrate
//!
//! Time integrators over a generic [`sph_core::DynamicalSystem`]: [`Euler`]
//! (first order), [`Rk4`] (fourth order), [`Leapfrog`] (kick-drift-kick,
//! second order, symplectic). [`AnyIntegrator`] picks one by name. They know
//! nothing about SPH and are tested on ODEs with exact solutions
//! (`tests/oscillator.rs`).
//!
//! ```
//! use sph_core::{DynamicalSystem, Integrator, OdeState, Result};
//! use sph_integrate::Leapfrog;
//! #[derive(Clone)]
//! struct Xv(f64, f64);
//! impl OdeState for Xv {
//!     fn axpy(&mut self, a: f64, r: &Self) { self.0 += a * r.0; self.1 += a * r.1; }
//!     fn kick(&mut self, a: f64, r: &Self) { self.1 += a * r.1; }
//!     fn drift(&mut self, a: f64, r: &Self) { self.0 += a * r.0; }
//!     fn zeros_like(&self) -> Self { Xv(0.0, 0.0) }
//!     fn assign(&mut self, o: &Self) { *self = o.clone(); }
//! }
//! struct Spring;
//! impl DynamicalSystem for Spring {
//!     type State = Xv;
//!     fn rate(&mut self, _t: f64, _dt: f64, s: &Xv, r: &mut Xv) -> Result<()> { *r = Xv(s.1, -s.0); Ok(()) }
//! }
//! let mut s = Xv(1.0, 0.0);
//! let mut lf = Leapfrog::default();
//! for n in 0..1000 { lf.step(&mut Spring, n as f64 * 1e-3, 1e-3, &mut s).unwrap(); }
//! assert!((s.0 - 1.0f64.cos()).abs() < 1e-6);
//! ```
//!
//! Adding an integrator: a file with a struct implementing
//! `Integrator<S>` for every `S: OdeState`, a variant of [`AnyIntegrator`],
//! a name in [`INTEGRATOR_NAMES`], and a line in the conformance list of
//! `tests/oscillator.rs` with its expected order.

#![warn(missing_docs)]

mod euler;
mod leapfrog;
mod rk4;

pub use euler::Euler;
pub use leapfrog::Leapfrog;
pub use rk4::Rk4;

use sph_core::{DynamicalSystem, Integrator, OdeState, Result, SphError};

/// Names accepted in scene files.
pub const INTEGRATOR_NAMES: &[&str] = &["leapfrog", "rk4", "euler"];

/// Any integrator, chosen at run time (one `match` per step).
#[derive(Debug, Clone)]
pub enum AnyIntegrator<S> {
    /// Forward Euler.
    Euler(Euler<S>),
    /// RK4.
    Rk4(Rk4<S>),
    /// Leapfrog.
    Leapfrog(Leapfrog<S>),
}

impl<S: OdeState> AnyIntegrator<S> {
    /// Look up by name; an unknown name lists the known ones.
    pub fn by_name(name: &str) -> Result<Self> {
        Ok(match name {
            "euler" => AnyIntegrator::Euler(Euler::default()),
            "rk4" => AnyIntegrator::Rk4(Rk4::default()),
            "leapfrog" => AnyIntegrator::Leapfrog(Leapfrog::default()),
            _ => {
                return Err(SphError::invalid(
                    "integrator",
                    format!("\"{name}\""),
                    format!("unknown integrator; known: {}", INTEGRATOR_NAMES.join(", ")),
                ))
            }
        })
    }
}

impl<S: OdeState> Integrator<S> for AnyIntegrator<S> {
    fn name(&self) -> &'static str {
        match self {
            AnyIntegrator::Euler(i) => i.name(),
            AnyIntegrator::Rk4(i) => i.name(),
            AnyIntegrator::Leapfrog(i) => i.name(),
        }
    }

    fn step<Sys: DynamicalSystem<State = S>>(
        &mut self,
        sys: &mut Sys,
        t: f64,
        dt: f64,
        s: &mut S,
    ) -> Result<()> {
        match self {
            AnyIntegrator::Euler(i) => i.step(sys, t, dt, s),
            AnyIntegrator::Rk4(i) => i.step(sys, t, dt, s),
            AnyIntegrator::Leapfrog(i) => i.step(sys, t, dt, s),
        }
    }

    fn rate_evaluations_per_step(&self) -> usize {
        match self {
            AnyIntegrator::Euler(i) => i.rate_evaluations_per_step(),
            AnyIntegrator::Rk4(i) => i.rate_evaluations_per_step(),
            AnyIntegrator::Leapfrog(i) => i.rate_evaluations_per_step(),
        }
    }

    fn reset(&mut self) {
        match self {
            AnyIntegrator::Euler(i) => Integrator::<S>::reset(i),
            AnyIntegrator::Rk4(i) => Integrator::<S>::reset(i),
            AnyIntegrator::Leapfrog(i) => Integrator::<S>::reset(i),
        }
    }
}
