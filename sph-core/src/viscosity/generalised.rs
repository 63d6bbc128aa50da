//! Generalised Newtonian viscosities: the dynamic viscosity of each fluid
//! particle follows from its local shear rate.

use super::{PairForm, ViscosityModel};
use crate::pair::ForcePair;
use crate::registry::{MethodSpec, ParamSpec, ParamValues, Registered};
use crate::{require_positive, Result, SphError, Vector};

/// The shear rate `gamma_dot = sqrt(2 D:D)` of a velocity gradient `g`
/// (`g[(a, b)] = d v_a / d x_b`), `D = (g + g^T) / 2` the rate of strain
/// (Bird, Armstrong & Hassager 1987, Dynamics of Polymeric Liquids, vol. 1,
/// section 4.2). A simple shear `u = gamma_dot y` gives back `gamma_dot`.
pub fn shear_rate<const D: usize>(g: &nalgebra::SMatrix<f64, D, D>) -> f64 {
    let mut s = 0.0;
    for a in 0..D {
        for b in 0..D {
            let d = 0.5 * (g[(a, b)] + g[(b, a)]);
            s += d * d;
        }
    }
    (2.0 * s).sqrt()
}

/// The Morris, Fox & Zhu (1997) pair term with the particles' own dynamic
/// viscosities `mu_i`, `mu_j` (Shao & Lo 2003, Adv. Water Resour. 26:787,
/// for non-Newtonian SPH):
///
/// ```text
/// dv_i/dt = sum_j m_j (mu_i + mu_j) / (rho_i rho_j) * (r_ij . grad W_ij) / (|r_ij|^2 + eta^2) * v_ij
/// ```
///
/// with the guard `eta^2` of [`super::MORRIS_ETA2_OVER_H2`]. The loop
/// carries `mu` in [`crate::pair::PairData::c`]; a wall or mirror particle
/// carries a negative value there and takes its fluid partner's `mu_i`.
#[inline(always)]
fn variable_mu_pair<const D: usize>(p: &ForcePair<'_, D>) -> Vector<D> {
    let (mu_i, mu_j) = (p.a.c, if p.b.c >= 0.0 { p.b.c } else { p.a.c });
    let v_ij = p.a.v - p.b.v;
    v_ij * (p.b.m * (mu_i + mu_j) / (p.a.rho * p.b.rho) * p.r_ij.dot(&p.grad)
        / (p.r2 + super::MORRIS_ETA2_OVER_H2 * p.h * p.h))
}

/// The explicit viscous step limit `0.125 h^2 rho0 / mu_max`.
fn viscous_limit(h: f64, rho0: f64, mu_max: f64) -> f64 {
    0.125 * h * h * rho0 / mu_max
}

/// Power-law (Ostwald-de Waele) fluid, `mu = K gamma_dot^(n - 1)`, capped
/// at `mu_max` (Bird, Armstrong & Hassager 1987, eq. 4.1-11):
/// shear-thinning for `n < 1`, shear-thickening for `n > 1`. The cap
/// regularises `gamma_dot -> 0`, where a thinning law's viscosity grows
/// without bound, and sets the explicit step limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerLaw {
    /// Consistency `K` (Pa s^n).
    pub consistency: f64,
    /// Flow index `n`.
    pub index: f64,
    /// Upper bound on `mu` (Pa s).
    pub mu_max: f64,
}

impl Registered for PowerLaw {
    const SPEC: MethodSpec = MethodSpec {
        name: "power_law",
        description: "power-law fluid mu = min(K gamma_dot^(n-1), mu_max) (Bird, Armstrong & Hassager 1987), from the SPH shear rate; Morris pair term with mu_i + mu_j",
        params: &[
            ParamSpec::required("consistency", "Pa s^n", "consistency K", 1e-6, 1e6),
            ParamSpec::required("index", "1", "flow index n", 0.05, 3.0),
            ParamSpec::required("mu_max", "Pa s", "upper bound on mu (sets the explicit step limit)", 1e-6, 1e6),
            super::SOLVE_PARAM,
            super::SOLVE_TOLERANCE_PARAM,
        ],
    };
}

impl ViscosityModel for PowerLaw {
    const FORM: PairForm = PairForm::Vector;
    const NO_SLIP_WALLS: bool = true;
    const NEEDS_SHEAR_RATE: bool = true;

    fn from_params(p: &ParamValues) -> Result<Self> {
        let m = Self {
            consistency: p.number("consistency"),
            index: p.number("index"),
            mu_max: p.number("mu_max"),
        };
        m.check()?;
        Ok(m)
    }

    fn check(&self) -> Result<()> {
        require_positive("consistency", self.consistency)?;
        require_positive("index", self.index)?;
        require_positive("mu_max", self.mu_max).map(|_| ())
    }

    #[inline(always)]
    fn vector<const D: usize>(&self, p: &ForcePair<'_, D>) -> Vector<D> {
        variable_mu_pair(p)
    }

    fn dynamic_viscosity(&self, shear_rate: f64) -> f64 {
        // at rest: unbounded for a thinning law, K for n = 1, 0 for a
        // thickening one
        let mu = if self.index == 1.0 {
            self.consistency
        } else if shear_rate > 0.0 {
            self.consistency * shear_rate.powf(self.index - 1.0)
        } else if self.index < 1.0 {
            f64::INFINITY
        } else {
            0.0
        };
        mu.min(self.mu_max)
    }

    fn time_step_limit(&self, h: f64, rho0: f64) -> f64 {
        viscous_limit(h, rho0, self.mu_max)
    }
}

/// Carreau-Yasuda fluid (Yasuda, Armstrong & Cohen 1981, Rheol. Acta
/// 20:163; Bird, Armstrong & Hassager 1987, eq. 4.1-9):
///
/// ```text
/// mu = mu_inf + (mu_0 - mu_inf) [1 + (lambda gamma_dot)^a]^((n - 1) / a)
/// ```
///
/// a Newtonian plateau `mu_0` at low shear rates, a power law of index `n`
/// beyond `1 / lambda`, and `mu_inf` at high rates; `a = 2` is Carreau's
/// (1972) model. Bounded by `max(mu_0, mu_inf)`, which sets the step limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarreauYasuda {
    /// Zero-shear viscosity `mu_0` (Pa s).
    pub mu_zero: f64,
    /// Infinite-shear viscosity `mu_inf` (Pa s).
    pub mu_inf: f64,
    /// Time constant `lambda` (s).
    pub lambda: f64,
    /// Flow index `n`.
    pub index: f64,
    /// Transition exponent `a`.
    pub a: f64,
}

impl Registered for CarreauYasuda {
    const SPEC: MethodSpec = MethodSpec {
        name: "carreau_yasuda",
        description: "Carreau-Yasuda fluid mu = mu_inf + (mu_0 - mu_inf) [1 + (lambda gamma_dot)^a]^((n-1)/a) (Yasuda, Armstrong & Cohen 1981), from the SPH shear rate; Morris pair term with mu_i + mu_j",
        params: &[
            ParamSpec::required("mu_zero", "Pa s", "zero-shear viscosity mu_0", 1e-6, 1e6),
            ParamSpec::number("mu_inf", "Pa s", "infinite-shear viscosity mu_inf", 0.0, 0.0, 1e6),
            ParamSpec::required("lambda", "s", "time constant lambda", 1e-6, 1e6),
            ParamSpec::required("index", "1", "flow index n", 0.05, 3.0),
            ParamSpec::number("a", "1", "transition exponent a (2: Carreau)", 2.0, 0.1, 10.0),
            super::SOLVE_PARAM,
            super::SOLVE_TOLERANCE_PARAM,
        ],
    };
}

impl ViscosityModel for CarreauYasuda {
    const FORM: PairForm = PairForm::Vector;
    const NO_SLIP_WALLS: bool = true;
    const NEEDS_SHEAR_RATE: bool = true;

    fn from_params(p: &ParamValues) -> Result<Self> {
        let m = Self {
            mu_zero: p.number("mu_zero"),
            mu_inf: p.number("mu_inf"),
            lambda: p.number("lambda"),
            index: p.number("index"),
            a: p.number("a"),
        };
        m.check()?;
        Ok(m)
    }

    fn check(&self) -> Result<()> {
        require_positive("mu_zero", self.mu_zero)?;
        require_positive("lambda", self.lambda)?;
        require_positive("index", self.index)?;
        require_positive("a", self.a)?;
        if !(self.mu_inf.is_finite() && self.mu_inf >= 0.0) {
            return Err(SphError::invalid("mu_inf", self.mu_inf, "must be finite and >= 0"));
        }
        Ok(())
    }

    #[inline(always)]
    fn vector<const D: usize>(&self, p: &ForcePair<'_, D>) -> Vector<D> {
        variable_mu_pair(p)
    }

    fn dynamic_viscosity(&self, shear_rate: f64) -> f64 {
        let s = (1.0 + (self.lambda * shear_rate.max(0.0)).powf(self.a)).powf((self.index - 1.0) / self.a);
        self.mu_inf + (self.mu_zero - self.mu_inf) * s
    }

    fn time_step_limit(&self, h: f64, rho0: f64) -> f64 {
        viscous_limit(h, rho0, self.mu_zero.max(self.mu_inf))
    }
}

/// Herschel-Bulkley fluid with Papanastasiou's (1987, J. Rheol. 31:385)
/// exponential regularisation of the yield stress:
///
/// ```text
/// mu = K gamma_dot^(n - 1) + tau_y (1 - exp(-m gamma_dot)) / gamma_dot,
/// ```
///
/// capped at `mu_max`. As `gamma_dot -> 0` the yield part tends to
/// `tau_y m`, so `m` sets the viscosity of the unyielded region (a
/// large `m`, a stiff plug); `mu_max` caps it, and the thinning power law
/// below yield, and sets the explicit step limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HerschelBulkley {
    /// Yield stress `tau_y` (Pa).
    pub yield_stress: f64,
    /// Consistency `K` (Pa s^n).
    pub consistency: f64,
    /// Flow index `n`.
    pub index: f64,
    /// Papanastasiou's regularisation time `m` (s).
    pub regularisation: f64,
    /// Upper bound on `mu` (Pa s).
    pub mu_max: f64,
}

impl Registered for HerschelBulkley {
    const SPEC: MethodSpec = MethodSpec {
        name: "herschel_bulkley",
        description: "Herschel-Bulkley fluid mu = K gamma_dot^(n-1) + tau_y (1 - exp(-m gamma_dot)) / gamma_dot, capped at mu_max (Papanastasiou 1987 regularisation), from the SPH shear rate; Morris pair term with mu_i + mu_j",
        params: &[
            ParamSpec::required("yield_stress", "Pa", "yield stress tau_y", 0.0, 1e6),
            ParamSpec::required("consistency", "Pa s^n", "consistency K", 1e-6, 1e6),
            ParamSpec::required("index", "1", "flow index n", 0.05, 3.0),
            ParamSpec::required("regularisation", "s", "Papanastasiou's m", 1e-3, 1e9),
            ParamSpec::required("mu_max", "Pa s", "upper bound on mu (sets the explicit step limit)", 1e-6, 1e6),
            super::SOLVE_PARAM,
            super::SOLVE_TOLERANCE_PARAM,
        ],
    };
}

impl ViscosityModel for HerschelBulkley {
    const FORM: PairForm = PairForm::Vector;
    const NO_SLIP_WALLS: bool = true;
    const NEEDS_SHEAR_RATE: bool = true;

    fn from_params(p: &ParamValues) -> Result<Self> {
        let m = Self {
            yield_stress: p.number("yield_stress"),
            consistency: p.number("consistency"),
            index: p.number("index"),
            regularisation: p.number("regularisation"),
            mu_max: p.number("mu_max"),
        };
        m.check()?;
        Ok(m)
    }

    fn check(&self) -> Result<()> {
        if !(self.yield_stress.is_finite() && self.yield_stress >= 0.0) {
            return Err(SphError::invalid("yield_stress", self.yield_stress, "must be finite and >= 0"));
        }
        require_positive("consistency", self.consistency)?;
        require_positive("index", self.index)?;
        require_positive("regularisation", self.regularisation)?;
        require_positive("mu_max", self.mu_max).map(|_| ())
    }

    #[inline(always)]
    fn vector<const D: usize>(&self, p: &ForcePair<'_, D>) -> Vector<D> {
        variable_mu_pair(p)
    }

    fn dynamic_viscosity(&self, shear_rate: f64) -> f64 {
        let g = shear_rate.max(0.0);
        let plastic = if g > 0.0 {
            self.consistency * g.powf(self.index - 1.0)
        } else if self.index > 1.0 {
            0.0
        } else if self.index == 1.0 {
            self.consistency
        } else {
            f64::INFINITY
        };
        // (1 - e^{-m g}) / g, with its limit m at g = 0
        let m = self.regularisation;
        let x = m * g;
        let yield_part = if x > 1e-8 { -(-x).exp_m1() / g } else { m * (1.0 - 0.5 * x) };
        (plastic + self.yield_stress * yield_part).min(self.mu_max)
    }

    fn time_step_limit(&self, h: f64, rho0: f64) -> f64 {
        viscous_limit(h, rho0, self.mu_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_simple_shear_has_its_rate() {
        let mut g = nalgebra::SMatrix::<f64, 2, 2>::zeros();
        g[(0, 1)] = 3.0;
        assert!((shear_rate(&g) - 3.0).abs() < 1e-14);
        // a rigid rotation has none
        let mut w = nalgebra::SMatrix::<f64, 2, 2>::zeros();
        w[(0, 1)] = 1.0;
        w[(1, 0)] = -1.0;
        assert_eq!(shear_rate(&w), 0.0);
    }

    #[test]
    fn the_laws_have_their_limits() {
        let p = PowerLaw { consistency: 2.0, index: 0.5, mu_max: 100.0 };
        assert!((p.dynamic_viscosity(4.0) - 1.0).abs() < 1e-14);
        assert_eq!(p.dynamic_viscosity(0.0), 100.0);
        assert_eq!(p.dynamic_viscosity(1e-9), 100.0);
        let newtonian = PowerLaw { consistency: 2.0, index: 1.0, mu_max: 100.0 };
        assert_eq!(newtonian.dynamic_viscosity(0.0), 2.0);
        let thickening = PowerLaw { consistency: 2.0, index: 1.5, mu_max: 100.0 };
        assert_eq!(thickening.dynamic_viscosity(0.0), 0.0);
        assert!((thickening.dynamic_viscosity(4.0) - 4.0).abs() < 1e-14);
        let c = CarreauYasuda { mu_zero: 10.0, mu_inf: 0.1, lambda: 1.0, index: 0.5, a: 2.0 };
        assert_eq!(c.dynamic_viscosity(0.0), 10.0);
        // far beyond 1/lambda: mu_inf + (mu_0 - mu_inf) (lambda g)^(n-1)
        let g: f64 = 1e6;
        let far = 0.1 + 9.9 * g.powf(-0.5);
        assert!((c.dynamic_viscosity(g) - far).abs() < 1e-6 * far);
        let hb = HerschelBulkley {
            yield_stress: 5.0,
            consistency: 1.0,
            index: 1.0,
            regularisation: 100.0,
            mu_max: 1e4,
        };
        assert!((hb.dynamic_viscosity(0.0) - (1.0 + 500.0)).abs() < 1e-9);
        // well above yield: K + tau_y / g
        assert!((hb.dynamic_viscosity(10.0) - (1.0 + 0.5)).abs() < 1e-9);
        let stiff = HerschelBulkley { mu_max: 50.0, ..hb };
        assert_eq!(stiff.dynamic_viscosity(0.0), 50.0);
    }
}
