//! # sph-eos
//!
//! Equations of state: [`Tait`] (WCSPH), [`Desbrun`] (linear) and three
//! incompressible schemes, [`Iisph`] (implicit incompressible SPH),
//! [`Projection`] (a pressure projection whose Poisson equation faer
//! solves) and [`Dfsph`] (divergence-free SPH), separate types that share
//! helper functions (`incompressible.rs`) and, for the two iterative ones,
//! a matrix-free density operator (`matrix_free.rs`); each implements
//! [`sph_core::EquationOfState`], and [`AnyEos`] holds any of them, chosen
//! at run time.
//!
//! ```
//! use sph_core::EquationOfState;
//! let tait = sph_eos::Tait::new(1000.0, 62.64).unwrap();
//! assert!((tait.pressure(1010.0) - tait.b() * (1.01f64.powi(7) - 1.0)).abs() < 1e-6);
//! ```
//!
//! Adding an EOS: a file with a struct implementing [`Registered`] (name,
//! one line, parameters), a constructor from [`ParamValues`] and
//! `EquationOfState` (`pressure`, `sound_speed`, `density_from_pressure`,
//! `rest_density`, `name`); then one line in the `registry!` list of this
//! file. The conformance tests (`tests/conformance.rs`) run on every
//! registered EOS.

#![warn(missing_docs)]

mod desbrun;
mod dfsph;
mod iisph;
mod incompressible;
mod matrix_free;
mod ordering;
mod projection;
mod tait;

pub use desbrun::Desbrun;
pub use dfsph::{ColdStart, Dfsph, DfsphSettings, DfsphStats};
pub use iisph::{Iisph, Implicit, InitialGuess};
pub use projection::{PressureSolver, Projection, ProjectionStats, SurfacePressure, WallPressure};
pub use tait::Tait;

use sph_core::registry::{MethodSpec, ParamValues, Registered};
use sph_core::{EquationOfState, PressureContext, Result};

/// What every EOS constructor may take from the case: the rest density
/// and the speed scale `c0` (`numerics.c0`, or ten times the case's
/// reference flow speed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EosContext {
    /// Rest density (kg/m^D).
    pub rho0: f64,
    /// Sound speed of the weakly compressible rule (m/s).
    pub c0: f64,
}

/// A registered equation of state: its spec and its constructor.
#[derive(Debug, Clone, Copy)]
pub struct EosEntry {
    /// Name, description, parameters.
    pub spec: MethodSpec,
    /// Build from checked parameters.
    pub build: fn(&ParamValues, &EosContext) -> Result<AnyEos>,
}

/// The registry: each EOS type once as a variant of [`AnyEos`], with the
/// specs and constructors it is registered under. This is all a new EOS
/// adds here; it generates [`EOS`], [`AnyEos`] and its dispatch.
macro_rules! registry {
    ($($variant:ident($ty:ty) { $($spec:expr => $build:expr),+ $(,)? }),* $(,)?) => {
        /// The equations of state, as `sph list` prints them and the scene
        /// validation and the conformance tests read them.
        pub const EOS: &[EosEntry] = &[$($(EosEntry { spec: $spec, build: $build }),+),*];

        /// Any registered equation of state, chosen at run time.
        #[derive(Debug, Clone)]
        pub enum AnyEos {
            $(
                #[doc = concat!("[`", stringify!($variant), "`].")]
                $variant($ty),
            )*
        }

        impl EquationOfState for AnyEos {
            fn name(&self) -> &'static str {
                match self { $(AnyEos::$variant(e) => e.name(),)* }
            }
            fn rest_density(&self) -> f64 {
                match self { $(AnyEos::$variant(e) => e.rest_density(),)* }
            }
            #[inline]
            fn pressure(&self, rho: f64) -> f64 {
                match self { $(AnyEos::$variant(e) => e.pressure(rho),)* }
            }
            fn density_from_pressure(&self, p: f64) -> f64 {
                match self { $(AnyEos::$variant(e) => e.density_from_pressure(p),)* }
            }
            #[inline]
            fn sound_speed(&self, rho: f64) -> f64 {
                match self { $(AnyEos::$variant(e) => e.sound_speed(rho),)* }
            }
            #[inline]
            fn viscosity_speed(&self, rho: f64) -> f64 {
                match self { $(AnyEos::$variant(e) => e.viscosity_speed(rho),)* }
            }
            fn incompressible(&self) -> bool {
                match self { $(AnyEos::$variant(e) => e.incompressible(),)* }
            }
            fn difference_gradient_by_default(&self) -> bool {
                match self { $(AnyEos::$variant(e) => e.difference_gradient_by_default(),)* }
            }
            fn measured_density(&self) -> Option<&[f64]> {
                match self { $(AnyEos::$variant(e) => e.measured_density(),)* }
            }
            fn carried(&self) -> Vec<f64> {
                match self { $(AnyEos::$variant(e) => e.carried(),)* }
            }
            fn restore_carried(&mut self, carried: &[f64]) {
                match self { $(AnyEos::$variant(e) => e.restore_carried(carried),)* }
            }
            fn start_pressure(&mut self, p: &[f64]) {
                match self { $(AnyEos::$variant(e) => e.start_pressure(p),)* }
            }
            fn remove_fluid(&mut self, keep: &[bool]) {
                match self { $(AnyEos::$variant(e) => e.remove_fluid(keep),)* }
            }
            fn velocity_cfl(&self) -> Option<f64> {
                match self { $(AnyEos::$variant(e) => e.velocity_cfl(),)* }
            }
            fn last_iterations(&self) -> Option<usize> {
                match self { $(AnyEos::$variant(e) => e.last_iterations(),)* }
            }
            fn update_pressure<const D: usize>(&mut self, ctx: &PressureContext<'_, D>, p: &mut [f64]) -> Result<()> {
                match self { $(AnyEos::$variant(e) => e.update_pressure(ctx, p),)* }
            }
        }
    };
}

registry! {
    Tait(Tait) { Tait::SPEC => Tait::build },
    Desbrun(Desbrun) { Desbrun::SPEC => Desbrun::build },
    Iisph(Box<Iisph>) { Iisph::SPEC => Iisph::build },
    Projection(Box<Projection>) { Projection::SPEC => Projection::build },
    Dfsph(Box<Dfsph>) { Dfsph::SPEC => Dfsph::build },
}

impl AnyEos {
    /// The EOS registered as `p.spec.name`, from its checked parameters.
    pub fn from_params(p: &ParamValues, ctx: &EosContext) -> Result<Self> {
        let entry = EOS.iter().find(|e| e.spec.name == p.spec.name).ok_or_else(|| {
            sph_core::SphError::invalid("methods.eos", p.spec.name, "not a registered equation of state")
        })?;
        (entry.build)(p, ctx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn check_consistent(e: &dyn EquationOfState) {
        let rho0 = e.rest_density();
        // c^2 = dp/drho by central differences
        for f in [0.98, 1.0, 1.01, 1.03] {
            let rho = f * rho0;
            let d = 1e-4 * rho0;
            let dpdrho = (e.pressure(rho + d) - e.pressure(rho - d)) / (2.0 * d);
            assert_relative_eq!(e.sound_speed(rho).powi(2), dpdrho, max_relative = 1e-6);
            assert!(e.pressure(rho + d) > e.pressure(rho), "{}: p not increasing", e.name());
        }
    }

    #[test]
    fn tait_and_desbrun_are_consistent() {
        check_consistent(&Tait::new(1000.0, 62.64).unwrap());
        assert_eq!(Tait::new(1000.0, 62.64).unwrap().pressure(1000.0), 0.0);
        check_consistent(&Tait::with_gamma(1000.0, 20.0, 1.5).unwrap());
        check_consistent(&Desbrun::new(1000.0, 400.0).unwrap());
        check_consistent(&AnyEos::Tait(Tait::new(1.0, 1.0).unwrap()));
        let with_pb = Tait::new(1.0, 1.0).unwrap().with_background(0.5).unwrap();
        assert_eq!(with_pb.pressure(1.0), 0.5);
        assert_relative_eq!(
            with_pb.density_from_pressure(with_pb.pressure(1.02)),
            1.02,
            max_relative = 1e-12
        );
    }

    #[test]
    fn tait_seed_numbers() {
        // seed section 3.6: 1 m column, c0 = 44.3 m/s, B = 280 kPa
        let t = Tait::new(1000.0, 10.0 * (2.0f64 * 9.81).sqrt()).unwrap();
        assert_relative_eq!(t.b(), 280_285.7, max_relative = 1e-4);
        assert_relative_eq!(t.pressure(1010.0), t.b() * (1.01f64.powi(7) - 1.0), max_relative = 1e-12);
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = Tait::new(-1.0, 10.0).unwrap_err().to_string();
        assert!(e.contains("rho0") && e.contains("-1"), "{e}");
        let e = Desbrun::new(1000.0, 0.0).unwrap_err().to_string();
        assert!(e.contains("`k`"), "{e}");
        let e = Tait::new(1000.0, f64::NAN).unwrap_err().to_string();
        assert!(e.contains("c0") && e.contains("NaN"), "{e}");
    }
}
