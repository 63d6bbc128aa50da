//! Viscosity models, each a type implementing [`ViscosityModel`] in its own
//! file, listed once in the `registry!` line below.
//!
//! The force loop of the solver is generic over the model (static
//! dispatch: [`Viscosity::visit`] picks the compiled loop once per pass),
//! so a model's pair formula is written once, in its file, and a model
//! that is [`PairForm::Off`] is not in the compiled loop at all.
//!
//! Adding a model: a file here with a `Copy` struct implementing
//! [`Registered`] (name, description, parameters) and [`ViscosityModel`],
//! then one `Variant(Type)` entry in the `registry!` line. The scene
//! format, `sph list`, the pair-loop reference test
//! (`tests/pair_terms.rs`) and the Poiseuille conformance test pick it up
//! from [`VISCOSITIES`].

mod artificial;
mod generalised;
mod inviscid;
mod laminar;

pub use artificial::ArtificialViscosity;
pub use generalised::{shear_rate, CarreauYasuda, HerschelBulkley, PowerLaw};
pub use inviscid::Inviscid;
pub use laminar::{morris_pair, LaminarArtificialViscosity, LaminarViscosity};

use crate::pair::{ForcePair, RadialPair};
use crate::registry::{find, MethodSpec, ParamSpec, ParamValues, Registered};
use crate::{Result, SphError, Vector};

/// The guard `eta^2 / h^2` in the denominator `|r_ij|^2 + eta^2` of the
/// Morris, Fox & Zhu (1997) viscous term (laminar, generalised Newtonian,
/// explicit and implicit alike). `(r_ij . grad W_ij) / |r_ij|^2 = W'(r) / r`
/// is finite at `r -> 0` for every registered kernel (each has
/// `W'(0) = 0`), so the guard only keeps coincident particles from
/// giving `0 / 0`. Morris et al. took `eta^2 = 0.01 h^2`; that value scales
/// each pair by `r^2 / (r^2 + 0.01 h^2)` and, over the kernel's continuous
/// second moment `int W'(r) r^4 / (r^2 + eta^2) dr / int W'(r) r^2 dr`, makes
/// the viscous Laplacian 1.4 % too weak with the cubic spline and 2.1 %
/// with Wendland C4 at any resolution: an error that refinement does not
/// remove. Adami, Hu & Adams (2013), J. Comput. Phys. 241:292, eq. 8, write
/// the term without it.
pub const MORRIS_ETA2_OVER_H2: f64 = 1e-6;

/// The `solve` parameter of the Morris-form models (`laminar` and the
/// generalised Newtonian laws): `explicit` or `implicit` ([`ViscousSolve`]).
pub const SOLVE_PARAM: ParamSpec = ParamSpec::choice(
    "solve",
    "explicit (the step limited to 0.125 h^2 / nu, nu the largest kinematic viscosity) or implicit (backward Euler, a CG solve per evaluation, no viscous step limit)",
    "explicit",
    &["explicit", "implicit"],
);

/// The `solve_tolerance` parameter: the implicit solve's relative residual.
pub const SOLVE_TOLERANCE_PARAM: ParamSpec = ParamSpec::number(
    "solve_tolerance",
    "1",
    "implicit: relative residual of the CG solve",
    1e-8,
    1e-14,
    1e-2,
);

/// How the viscous term is integrated in time.
///
/// `Implicit`: each evaluation with step `dt` solves the backward-Euler
/// system of the Morris operator `A` (the model's pair term, linear in the
/// velocities at the viscosities of the evaluated state),
///
/// ```text
/// (I - dt A) v' = v,    dv/dt += (v' - v) / dt = A v',
/// ```
///
/// for the fluid velocities `v'`, walls and mirrors at their velocities
/// in the term (no slip: `2 v_w - v~`). Multiplied by the masses the
/// system is symmetric positive definite, solved by Jacobi-preconditioned
/// conjugate gradients from `v' = v` (Weiler, Koschier, Brand & Bender
/// 2018, Comput. Graph. Forum 37(8):1, who solve the same backward-Euler
/// viscosity system per step, with a different SPH operator). The term no
/// longer limits the step: `A v'` stays bounded whatever `dt`
/// (unconditionally stable, first order in time).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ViscousSolve {
    /// The pair term in the force loop, step-limited.
    #[default]
    Explicit,
    /// Backward Euler, CG to a relative residual `tolerance`.
    Implicit {
        /// Relative residual `|b - K v'| / |b|` at which CG stops.
        tolerance: f64,
    },
}

impl ViscousSolve {
    /// The solve named by a viscosity's checked parameters; `Explicit`
    /// for a model without the `solve` parameter.
    pub fn from_params(p: &ParamValues) -> Result<Self> {
        if p.spec.param(SOLVE_PARAM.name).is_none() {
            return Ok(Self::Explicit);
        }
        match p.name(SOLVE_PARAM.name) {
            "implicit" => Ok(Self::Implicit { tolerance: p.number(SOLVE_TOLERANCE_PARAM.name) }),
            "explicit" => Ok(Self::Explicit),
            other => Err(SphError::invalid("methods.viscosity.solve", other, "must be explicit or implicit")),
        }
    }

    /// Whether the term is solved implicitly.
    pub fn is_implicit(&self) -> bool {
        matches!(self, Self::Implicit { .. })
    }
}

/// How a viscosity model enters the force loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PairForm {
    /// No term (inviscid).
    Off,
    /// A scalar times `grad W_ij` ([`ViscosityModel::radial`]): summed
    /// with the symmetric pressure term in the staged, vectorised loop.
    Radial,
    /// A vector ([`ViscosityModel::vector`]).
    Vector,
}

/// A viscosity model: one pair term of the momentum equation.
pub trait ViscosityModel: Registered + Copy + Send + Sync + std::fmt::Debug + 'static {
    /// How the term enters the force loop.
    const FORM: PairForm;
    /// The loop fills [`crate::pair::PairData::c`] with the EOS's
    /// viscosity speed.
    const NEEDS_SOUND_SPEED: bool = false;
    /// A generalised Newtonian model: before the force loop the solver
    /// computes each fluid particle's shear rate from the SPH velocity
    /// gradient and fills [`crate::pair::PairData::c`] with
    /// [`ViscosityModel::dynamic_viscosity`] of it (a wall or mirror
    /// particle: -1, for "take the fluid partner's").
    const NEEDS_SHEAR_RATE: bool = false;
    /// Wall particles carry the no-slip velocity `2 v_w - v~` of Adami,
    /// Hu & Adams (2012) in this term.
    const NO_SLIP_WALLS: bool = false;

    /// The model from its checked scene parameters.
    fn from_params(p: &ParamValues) -> Result<Self>;

    /// Check the parameters of a model built in code; the error names the
    /// parameter.
    fn check(&self) -> Result<()>;

    /// [`PairForm::Radial`]: the pair's contribution `s` to
    /// `dv_i/dt += s grad W_ij`.
    #[inline(always)]
    fn radial(&self, _p: &RadialPair) -> f64 {
        0.0
    }

    /// [`PairForm::Vector`]: the pair's contribution to `dv_i/dt`.
    #[inline(always)]
    fn vector<const D: usize>(&self, _p: &ForcePair<'_, D>) -> Vector<D> {
        Vector::<D>::zeros()
    }

    /// The largest stable time step the term allows (s) at smoothing
    /// length `h` and rest density `rho0`, `INFINITY` if it sets none.
    fn time_step_limit(&self, _h: f64, _rho0: f64) -> f64 {
        f64::INFINITY
    }

    /// [`ViscosityModel::NEEDS_SHEAR_RATE`]: the dynamic viscosity (Pa s)
    /// at a shear rate (1/s).
    fn dynamic_viscosity(&self, _shear_rate: f64) -> f64 {
        0.0
    }

    /// The physical kinematic viscosity (m^2/s), for a model that has one.
    fn kinematic_viscosity(&self) -> Option<f64> {
        None
    }

    /// The linear coefficient `alpha` of a Monaghan artificial viscosity
    /// in the model (0 if none), for its time-step limit.
    fn artificial_alpha(&self) -> f64 {
        0.0
    }
}

/// Code generic over the model, run by [`Viscosity::visit`] with the
/// concrete model type.
pub trait ViscosityVisitor {
    /// What the visit returns.
    type Output;
    /// Run with model `v`.
    fn visit<V: ViscosityModel>(self, v: V) -> Self::Output;
}

/// The registry: each model once, as `Variant(Type)`. This line is all a
/// new model adds outside its file; it generates [`VISCOSITIES`],
/// [`Viscosity`] and its dispatch.
macro_rules! registry {
    ($($var:ident($t:ty)),* $(,)?) => {
        /// The viscosity models, as `sph list`, scene validation and the
        /// conformance tests read them.
        pub const VISCOSITIES: &[MethodSpec] = &[$(<$t as Registered>::SPEC),*];

        /// Any registered viscosity model, chosen at run time.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum Viscosity {
            $(
                #[doc = concat!("[`", stringify!($t), "`].")]
                $var($t),
            )*
        }

        $(
            impl From<$t> for Viscosity {
                fn from(v: $t) -> Self {
                    Viscosity::$var(v)
                }
            }
        )*

        impl Viscosity {
            /// The model named by checked scene parameters `p`.
            pub fn from_params(p: &ParamValues) -> Result<Self> {
                $(
                    if p.spec.name == <$t as Registered>::SPEC.name {
                        return <$t as ViscosityModel>::from_params(p).map(Viscosity::$var);
                    }
                )*
                find("methods.viscosity", VISCOSITIES, p.spec.name)?;
                Err(SphError::invalid("methods.viscosity", p.spec.name, "registered but not dispatched"))
            }

            /// Run `f` with the concrete model.
            #[inline]
            pub fn visit<F: ViscosityVisitor>(&self, f: F) -> F::Output {
                match *self {
                    $(Viscosity::$var(v) => f.visit(v),)*
                }
            }

            /// The model's registry entry.
            pub fn spec(&self) -> MethodSpec {
                match self { $(Viscosity::$var(_) => <$t as Registered>::SPEC,)* }
            }

            /// Check the parameters (see [`ViscosityModel::check`]).
            pub fn check(&self) -> Result<()> {
                match self { $(Viscosity::$var(v) => v.check(),)* }
            }

            /// See [`ViscosityModel::time_step_limit`].
            pub fn time_step_limit(&self, h: f64, rho0: f64) -> f64 {
                match self { $(Viscosity::$var(v) => v.time_step_limit(h, rho0),)* }
            }

            /// See [`ViscosityModel::NEEDS_SHEAR_RATE`].
            pub fn needs_shear_rate(&self) -> bool {
                match self { $(Viscosity::$var(_) => <$t as ViscosityModel>::NEEDS_SHEAR_RATE,)* }
            }

            /// See [`ViscosityModel::dynamic_viscosity`].
            pub fn dynamic_viscosity(&self, shear_rate: f64) -> f64 {
                match self { $(Viscosity::$var(v) => v.dynamic_viscosity(shear_rate),)* }
            }

            /// See [`ViscosityModel::kinematic_viscosity`].
            pub fn kinematic_viscosity(&self) -> Option<f64> {
                match self { $(Viscosity::$var(v) => v.kinematic_viscosity(),)* }
            }

            /// See [`ViscosityModel::artificial_alpha`].
            pub fn artificial_alpha(&self) -> f64 {
                match self { $(Viscosity::$var(v) => v.artificial_alpha(),)* }
            }

            /// See [`ViscosityModel::NEEDS_SOUND_SPEED`].
            pub fn needs_sound_speed(&self) -> bool {
                match self { $(Viscosity::$var(_) => <$t as ViscosityModel>::NEEDS_SOUND_SPEED,)* }
            }

            /// See [`ViscosityModel::NO_SLIP_WALLS`].
            pub fn no_slip_walls(&self) -> bool {
                match self { $(Viscosity::$var(_) => <$t as ViscosityModel>::NO_SLIP_WALLS,)* }
            }
        }
    };
}

registry!(
    Artificial(ArtificialViscosity),
    Laminar(LaminarViscosity),
    LaminarArtificial(LaminarArtificialViscosity),
    PowerLaw(PowerLaw),
    CarreauYasuda(CarreauYasuda),
    HerschelBulkley(HerschelBulkley),
    None(Inviscid),
);
