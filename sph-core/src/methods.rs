//! The registries of the solver's own terms: viscosity, density treatment,
//! density diffusion, particle regularisation and the pressure gradient.
//! Each entry's spec (name, description, parameters) is written here once;
//! `configure_*` turns a scene's checked parameters into the
//! [`SphConfig`] field. A name a registry does not hold is an error
//! ([`crate::registry::find`]), never a fallback.

use crate::registry::{MethodSpec, ParamSpec, ParamValues};
use crate::{DensityMode, PressureGradient, Result, SphConfig, SphError, Viscosity};

/// Inviscid.
pub const VISCOSITY_NONE: MethodSpec = MethodSpec { name: "none", description: "inviscid", params: &[] };

/// Monaghan artificial viscosity (seed eqs. 16-19; Monaghan 1992, Annu.
/// Rev. Astron. Astrophys. 30:543).
pub const VISCOSITY_ARTIFICIAL: MethodSpec = MethodSpec {
    name: "artificial",
    description: "Monaghan (1992) artificial viscosity Pi_ij (seed eqs. 16-19)",
    params: &[
        ParamSpec::number("alpha", "1", "linear coefficient", 0.1, 0.0, 10.0),
        ParamSpec::number("beta", "1", "quadratic coefficient", 0.0, 0.0, 10.0),
    ],
};

/// Morris, Fox & Zhu (1997) laminar viscosity with a physical kinematic
/// viscosity.
pub const VISCOSITY_LAMINAR: MethodSpec = MethodSpec {
    name: "laminar",
    description: "Morris, Fox & Zhu (1997) laminar viscosity, J. Comput. Phys. 136:214",
    params: &[ParamSpec::required("nu", "m^2/s", "kinematic viscosity", 1e-12, 1e6)],
};

/// The viscosity registry.
pub const VISCOSITIES: &[MethodSpec] = &[VISCOSITY_ARTIFICIAL, VISCOSITY_LAMINAR, VISCOSITY_NONE];

/// Continuity density.
pub const DENSITY_CONTINUITY: MethodSpec = MethodSpec {
    name: "continuity",
    description: "density integrated from the continuity equation (seed eq. 14)",
    params: &[],
};

/// Summation density.
pub const DENSITY_SUMMATION: MethodSpec = MethodSpec {
    name: "summation",
    description: "density summed over the neighbours each evaluation (seed eq. 13)",
    params: &[],
};

/// The density-treatment registry.
pub const DENSITIES: &[MethodSpec] = &[DENSITY_CONTINUITY, DENSITY_SUMMATION];

/// No density diffusion.
pub const DIFFUSION_NONE: MethodSpec =
    MethodSpec { name: "none", description: "no density diffusion", params: &[] };

/// The Molteni & Colagrossi (2009) density-diffusion term.
pub const DIFFUSION_MOLTENI_COLAGROSSI: MethodSpec = MethodSpec {
    name: "molteni_colagrossi",
    description: "delta-SPH density diffusion, Molteni & Colagrossi (2009), Comput. Phys. Commun. 180:861",
    params: &[ParamSpec::number("delta", "1", "diffusion coefficient", 0.1, 0.0, 1.0)],
};

/// The density-diffusion registry (continuity density only).
pub const DENSITY_DIFFUSIONS: &[MethodSpec] = &[DIFFUSION_NONE, DIFFUSION_MOLTENI_COLAGROSSI];

/// XSPH velocity smoothing.
pub const REGULARISATION_XSPH: MethodSpec = MethodSpec {
    name: "xsph",
    description: "XSPH velocity correction, Monaghan (1989), J. Comput. Phys. 82:1 (seed eq. 29)",
    params: &[ParamSpec::number("epsilon", "1", "smoothing fraction", 0.5, 0.0, 1.0)],
};

/// Fickian particle shifting.
pub const REGULARISATION_SHIFTING: MethodSpec = MethodSpec {
    name: "shifting",
    description: "particle shifting, Lind et al. (2012), J. Comput. Phys. 231:1499; off at the free surface (div r < 0.75 D)",
    params: &[ParamSpec::number("coefficient", "1", "shifting coefficient A (1 to 6 usual)", 2.0, 0.0, 100.0)],
};

/// The particle-regularisation registry (a scene lists any of these, each
/// at most once).
pub const REGULARISATIONS: &[MethodSpec] = &[REGULARISATION_XSPH, REGULARISATION_SHIFTING];

/// The symmetric pressure gradient.
pub const GRADIENT_SYMMETRIC: MethodSpec = MethodSpec {
    name: "symmetric",
    description: "-sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad W_ij (seed eq. 15): conserves momentum",
    params: &[],
};

/// The corrected difference pressure gradient.
pub const GRADIENT_DIFFERENCE: MethodSpec = MethodSpec {
    name: "difference",
    description: "-(1/rho_i) L_i sum_j V_j (p_j - p_i) grad W_ij, Bonet & Lok (1999) correction L_i: exact for linear p",
    params: &[],
};

/// The pressure-gradient registry.
pub const PRESSURE_GRADIENTS: &[MethodSpec] = &[GRADIENT_SYMMETRIC, GRADIENT_DIFFERENCE];

fn unregistered(family: &str, p: &ParamValues) -> SphError {
    SphError::invalid(family, p.spec.name, "not in this registry (a spec from another family)")
}

/// The viscosity model of checked parameters `p`.
pub fn viscosity(p: &ParamValues) -> Result<Viscosity> {
    Ok(match p.spec.name {
        n if n == VISCOSITY_NONE.name => Viscosity::None,
        n if n == VISCOSITY_ARTIFICIAL.name => {
            Viscosity::Artificial { alpha: p.number("alpha"), beta: p.number("beta") }
        }
        n if n == VISCOSITY_LAMINAR.name => Viscosity::Laminar { nu: p.number("nu") },
        _ => return Err(unregistered("methods.viscosity", p)),
    })
}

/// The density treatment of checked parameters `p`.
pub fn density(p: &ParamValues) -> Result<DensityMode> {
    Ok(match p.spec.name {
        n if n == DENSITY_CONTINUITY.name => DensityMode::Continuity,
        n if n == DENSITY_SUMMATION.name => DensityMode::Summation,
        _ => return Err(unregistered("methods.density", p)),
    })
}

/// The delta-SPH coefficient of checked parameters `p` (`None`: off).
pub fn density_diffusion(p: &ParamValues) -> Result<Option<f64>> {
    Ok(match p.spec.name {
        n if n == DIFFUSION_NONE.name => None,
        n if n == DIFFUSION_MOLTENI_COLAGROSSI.name => Some(p.number("delta")),
        _ => return Err(unregistered("methods.density_diffusion", p)),
    })
}

/// The pressure gradient of checked parameters `p`.
pub fn pressure_gradient(p: &ParamValues) -> Result<PressureGradient> {
    Ok(match p.spec.name {
        n if n == GRADIENT_SYMMETRIC.name => PressureGradient::Symmetric,
        n if n == GRADIENT_DIFFERENCE.name => PressureGradient::CorrectedDifference,
        _ => return Err(unregistered("methods.pressure_gradient", p)),
    })
}

/// Switch on the regularisation terms listed (each at most once; the
/// caller checks that).
pub fn regularise<const D: usize>(cfg: &mut SphConfig<D>, terms: &[ParamValues]) -> Result<()> {
    cfg.xsph = None;
    cfg.shifting = None;
    for p in terms {
        match p.spec.name {
            n if n == REGULARISATION_XSPH.name => cfg.xsph = Some(p.number("epsilon")),
            n if n == REGULARISATION_SHIFTING.name => cfg.shifting = Some(p.number("coefficient")),
            _ => return Err(unregistered("methods.regularisation", p)),
        }
    }
    Ok(())
}
