//! No density diffusion.

use super::DiffusionModel;
use crate::pair::DriftPair;
use crate::registry::{MethodSpec, ParamValues, Registered};
use crate::Result;

/// No density diffusion.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoDiffusion;

impl Registered for NoDiffusion {
    const SPEC: MethodSpec = MethodSpec { name: "none", description: "no density diffusion", params: &[] };
}

impl DiffusionModel for NoDiffusion {
    const ACTIVE: bool = false;

    fn from_params(_p: &ParamValues) -> Result<Self> {
        Ok(NoDiffusion)
    }

    fn check(&self) -> Result<()> {
        Ok(())
    }

    #[inline(always)]
    fn pair<const D: usize>(&self, _p: &DriftPair<'_, D>, _c0: f64) -> f64 {
        0.0
    }
}
