//! # sph-eos
//!
//! Equations of state: [`Tait`] (WCSPH), [`Desbrun`] (linear) and the
//! incompressible model [`Isph`] (the implicit scheme, IISPH, over faer
//! sparse operators, or a pressure projection whose Poisson equation faer
//! solves), each implementing [`sph_core::EquationOfState`];
//! [`AnyEos`] holds any of them, chosen at run time.
//!
//! ```
//! use sph_core::EquationOfState;
//! let tait = sph_eos::Tait::new(1000.0, 62.64).unwrap();
//! assert!((tait.pressure(1010.0) - tait.b() * (1.01f64.powi(7) - 1.0)).abs() < 1e-6);
//! ```
//!
//! Adding an EOS: a file with a struct implementing `EquationOfState`
//! (`pressure`, `sound_speed`, `rest_density`, `name`), a variant in
//! [`AnyEos`] and a name in [`EOS_NAMES`].

#![warn(missing_docs)]

mod desbrun;
mod implicit;
mod isph;
mod tait;

pub use desbrun::Desbrun;
pub use isph::{Implicit, InitialGuess, Isph, IsphScheme, PressureSolver, ProjectionStats, WallPressure};
pub use tait::Tait;

use sph_core::{EquationOfState, PressureContext, Result};

/// Names accepted in scene files.
pub const EOS_NAMES: &[&str] = &["tait", "desbrun", "isph"];

/// Any of the equations of state, chosen at run time.
#[derive(Debug, Clone)]
pub enum AnyEos {
    /// Tait.
    Tait(Tait),
    /// Desbrun.
    Desbrun(Desbrun),
    /// Incompressible projection.
    Isph(Box<Isph>),
}

impl EquationOfState for AnyEos {
    fn name(&self) -> &'static str {
        match self {
            AnyEos::Tait(e) => e.name(),
            AnyEos::Desbrun(e) => e.name(),
            AnyEos::Isph(e) => e.name(),
        }
    }
    fn rest_density(&self) -> f64 {
        match self {
            AnyEos::Tait(e) => e.rest_density(),
            AnyEos::Desbrun(e) => e.rest_density(),
            AnyEos::Isph(e) => e.rest_density(),
        }
    }
    #[inline]
    fn pressure(&self, rho: f64) -> f64 {
        match self {
            AnyEos::Tait(e) => e.pressure(rho),
            AnyEos::Desbrun(e) => e.pressure(rho),
            AnyEos::Isph(e) => e.pressure(rho),
        }
    }
    fn density_from_pressure(&self, p: f64) -> f64 {
        match self {
            AnyEos::Tait(e) => e.density_from_pressure(p),
            AnyEos::Desbrun(e) => e.density_from_pressure(p),
            AnyEos::Isph(e) => e.density_from_pressure(p),
        }
    }
    #[inline]
    fn sound_speed(&self, rho: f64) -> f64 {
        match self {
            AnyEos::Tait(e) => e.sound_speed(rho),
            AnyEos::Desbrun(e) => e.sound_speed(rho),
            AnyEos::Isph(e) => e.sound_speed(rho),
        }
    }
    #[inline]
    fn viscosity_speed(&self, rho: f64) -> f64 {
        match self {
            AnyEos::Tait(e) => e.viscosity_speed(rho),
            AnyEos::Desbrun(e) => e.viscosity_speed(rho),
            AnyEos::Isph(e) => e.viscosity_speed(rho),
        }
    }
    fn needs_predicted_velocity(&self) -> bool {
        matches!(self, AnyEos::Isph(_))
    }
    fn difference_gradient_by_default(&self) -> bool {
        match self {
            AnyEos::Isph(e) => e.difference_gradient_by_default(),
            _ => false,
        }
    }
    fn measured_density(&self) -> Option<&[f64]> {
        match self {
            AnyEos::Isph(e) => e.measured_density(),
            _ => None,
        }
    }
    fn update_pressure<const D: usize>(&mut self, ctx: &PressureContext<'_, D>, p: &mut [f64]) -> Result<()> {
        match self {
            AnyEos::Isph(e) => e.update_pressure(ctx, p),
            AnyEos::Tait(e) => e.update_pressure(ctx, p),
            AnyEos::Desbrun(e) => e.update_pressure(ctx, p),
        }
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
