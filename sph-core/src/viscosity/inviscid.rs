//! No viscosity.

use super::{PairForm, ViscosityModel};
use crate::registry::{MethodSpec, ParamValues, Registered};
use crate::Result;

/// Inviscid: no viscous term.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Inviscid;

impl Registered for Inviscid {
    const SPEC: MethodSpec = MethodSpec { name: "none", description: "inviscid", params: &[] };
}

impl ViscosityModel for Inviscid {
    const FORM: PairForm = PairForm::Off;

    fn from_params(_p: &ParamValues) -> Result<Self> {
        Ok(Inviscid)
    }

    fn check(&self) -> Result<()> {
        Ok(())
    }
}
