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
//! Adding an integrator: a file with a struct implementing [`Registered`]
//! (name, one line), an inherent `ORDER` constant (its order of accuracy)
//! and `Integrator<S>` for every `S: OdeState`, plus `Default`; then name
//! the type in the `registry!` line of this file. The conformance suite
//! (`tests/oscillator.rs`) checks every registered integrator's order.

#![warn(missing_docs)]

mod euler;
mod leapfrog;
mod rk4;

pub use euler::Euler;
pub use leapfrog::Leapfrog;
pub use rk4::Rk4;

use sph_core::{DynamicalSystem, Integrator, MethodSpec, OdeState, Registered, Result, SphError};

/// A registered integrator: its spec and its order of accuracy.
#[derive(Debug, Clone, Copy)]
pub struct IntegratorEntry {
    /// Name, description (no parameters).
    pub spec: MethodSpec,
    /// Order of accuracy the conformance suite expects.
    pub order: u32,
}

/// The registry: each integrator type once. This line is all a new
/// integrator adds here; it generates [`INTEGRATORS`], the variants of
/// [`AnyIntegrator`] and their dispatch.
macro_rules! registry {
    ($($t:ident),* $(,)?) => {
        /// The integrators, as `sph list` prints them and the scene
        /// validation and the conformance suite read them.
        pub const INTEGRATORS: &[IntegratorEntry] =
            &[$(IntegratorEntry { spec: <$t<()> as Registered>::SPEC, order: $t::<()>::ORDER }),*];

        /// Any registered integrator, chosen at run time (one `match` per step).
        #[derive(Debug, Clone)]
        pub enum AnyIntegrator<S> {
            $(
                #[doc = concat!("[`", stringify!($t), "`].")]
                $t($t<S>),
            )*
        }

        impl<S: OdeState> AnyIntegrator<S> {
            /// Look up by name; an unknown name lists the known ones.
            pub fn by_name(name: &str) -> Result<Self> {
                $(
                    if name == <$t<S> as Registered>::SPEC.name {
                        return Ok(AnyIntegrator::$t($t::default()));
                    }
                )*
                let specs: Vec<MethodSpec> = INTEGRATORS.iter().map(|e| e.spec).collect();
                Err(match sph_core::registry::find("methods.integrator", &specs, name) {
                    Err(e) => e,
                    Ok(_) => SphError::invalid("methods.integrator", name, "registered but not dispatched"),
                })
            }
        }

        impl<S: OdeState> Integrator<S> for AnyIntegrator<S> {
            fn name(&self) -> &'static str {
                match self { $(AnyIntegrator::$t(i) => i.name(),)* }
            }

            fn step<Sys: DynamicalSystem<State = S>>(
                &mut self,
                sys: &mut Sys,
                t: f64,
                dt: f64,
                s: &mut S,
            ) -> Result<()> {
                match self { $(AnyIntegrator::$t(i) => i.step(sys, t, dt, s),)* }
            }

            fn rate_evaluations_per_step(&self) -> usize {
                match self { $(AnyIntegrator::$t(i) => i.rate_evaluations_per_step(),)* }
            }

            fn reset(&mut self) {
                match self { $(AnyIntegrator::$t(i) => Integrator::<S>::reset(i),)* }
            }

            fn stored_rate(&self) -> Option<(f64, &S)> {
                match self { $(AnyIntegrator::$t(i) => i.stored_rate(),)* }
            }

            fn restore_rate(&mut self, t: f64, rate: &S) {
                match self { $(AnyIntegrator::$t(i) => i.restore_rate(t, rate),)* }
            }
        }
    };
}

registry!(Leapfrog, Rk4, Euler);
