//! XSPH velocity correction.

use super::{RegularisationTerm, RowScales};
use crate::pair::{DriftPair, PairData};
use crate::registry::{MethodSpec, ParamSpec, ParamValues, Registered};
use crate::{require_non_negative, Result, SphError, Vector};

/// XSPH velocity correction, seed eq. (29) (Monaghan 1989, J. Comput.
/// Phys. 82:1), over fluid neighbours:
/// `dx_i/dt = v_i - epsilon sum_j m_j / rho_ij v_ij W_ij`, `rho_ij` the
/// pair mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Xsph {
    /// The smoothing fraction epsilon (0 to 1, 0.5 usual).
    pub epsilon: f64,
}

impl Registered for Xsph {
    const SPEC: MethodSpec = MethodSpec {
        name: "xsph",
        description: "XSPH velocity correction, Monaghan (1989), J. Comput. Phys. 82:1 (seed eq. 29)",
        params: &[ParamSpec::number("epsilon", "1", "smoothing fraction", 0.5, 0.0, 1.0)],
    };
}

impl RegularisationTerm for Xsph {
    type Acc<const D: usize> = ();

    fn start<const D: usize>() {}

    fn from_params(p: &ParamValues) -> Result<Self> {
        Ok(Self { epsilon: p.number("epsilon") })
    }

    fn check(&self) -> Result<()> {
        require_non_negative("xsph.epsilon", self.epsilon)?;
        if self.epsilon > 1.0 {
            return Err(SphError::invalid(
                "xsph.epsilon",
                self.epsilon,
                "epsilon above 1 over-corrects; use 0 to 1 (0.5 usual)",
            ));
        }
        Ok(())
    }

    #[inline(always)]
    fn pair<const D: usize>(&self, _: &mut (), corr: &mut Vector<D>, p: &DriftPair<'_, D>) {
        if p.b_is_fluid {
            *corr += p.v_ij * (-self.epsilon * p.b.m / (0.5 * (p.a.rho + p.b.rho)) * p.w);
        }
    }

    #[inline(always)]
    fn finish<const D: usize>(&self, _: (), _: &mut Vector<D>, _: &PairData<D>, _: &RowScales<D>) {}
}
