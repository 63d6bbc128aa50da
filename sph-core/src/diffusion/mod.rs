//! Density-diffusion terms of the continuity equation (delta-SPH and the
//! like), each a type implementing [`DiffusionModel`] in its own file,
//! listed once in the `registry!` line below. The drift loop is generic
//! over the model, so a model that is off ([`DiffusionModel::ACTIVE`]
//! false) is not in the compiled loop.
//!
//! Adding a model: a file here with a `Copy` struct implementing
//! [`Registered`] and [`DiffusionModel`], then one `Variant(Type)` entry in
//! the `registry!` line; `tests/pair_terms.rs` checks every entry of
//! [`DENSITY_DIFFUSIONS`] against a plain evaluation.

mod antuono;
mod molteni_colagrossi;
mod none;

pub use antuono::Antuono;
pub use molteni_colagrossi::{molteni_colagrossi_pair, molteni_colagrossi_psi, MolteniColagrossi};
pub use none::NoDiffusion;

use crate::pair::DriftPair;
use crate::registry::{find, MethodSpec, ParamValues, Registered};
use crate::{Result, SphError};

/// A density-diffusion term: one pair term added to `drho_i/dt` under
/// continuity density.
pub trait DiffusionModel: Registered + Copy + Send + Sync + std::fmt::Debug + 'static {
    /// False for "no term": the loop leaves it out.
    const ACTIVE: bool = true;
    /// The pairs carry the fluid's renormalised density gradients
    /// ([`DriftPair::grad_rho_i`]), which the solver then computes each
    /// drift evaluation.
    const NEEDS_DENSITY_GRADIENT: bool = false;

    /// The model from its checked scene parameters.
    fn from_params(p: &ParamValues) -> Result<Self>;

    /// Check the parameters of a model built in code.
    fn check(&self) -> Result<()>;

    /// The pair's contribution to `drho_i/dt` of fluid row `i`; `c0` is
    /// the reference sound speed.
    fn pair<const D: usize>(&self, p: &DriftPair<'_, D>, c0: f64) -> f64;

    /// The contribution of fluid neighbour `j` (`p.b`, with its gradient in
    /// `p.grad_rho_j`) to `drho_i/dt` of wall row `i` (`p.a`), for walls
    /// whose density evolves ([`DriftPair::wall_density_evolves`]). None by
    /// default: the wall rows follow continuity only.
    #[inline(always)]
    fn wall_row_pair<const D: usize>(&self, _p: &DriftPair<'_, D>, _c0: f64) -> f64 {
        0.0
    }
}

/// Code generic over the model, run by [`DensityDiffusion::visit`].
pub trait DiffusionVisitor {
    /// What the visit returns.
    type Output;
    /// Run with model `d`.
    fn visit<M: DiffusionModel>(self, d: M) -> Self::Output;
}

/// The registry: each model once, as `Variant(Type)`; generates
/// [`DENSITY_DIFFUSIONS`], [`DensityDiffusion`] and its dispatch.
macro_rules! registry {
    ($($var:ident($t:ty)),* $(,)?) => {
        /// The density-diffusion models (continuity density only).
        pub const DENSITY_DIFFUSIONS: &[MethodSpec] = &[$(<$t as Registered>::SPEC),*];

        /// Any registered density-diffusion model, chosen at run time.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum DensityDiffusion {
            $(
                #[doc = concat!("[`", stringify!($t), "`].")]
                $var($t),
            )*
        }

        $(
            impl From<$t> for DensityDiffusion {
                fn from(v: $t) -> Self {
                    DensityDiffusion::$var(v)
                }
            }
        )*

        impl DensityDiffusion {
            /// The model named by checked scene parameters `p`.
            pub fn from_params(p: &ParamValues) -> Result<Self> {
                $(
                    if p.spec.name == <$t as Registered>::SPEC.name {
                        return <$t as DiffusionModel>::from_params(p).map(DensityDiffusion::$var);
                    }
                )*
                find("methods.density_diffusion", DENSITY_DIFFUSIONS, p.spec.name)?;
                Err(SphError::invalid("methods.density_diffusion", p.spec.name, "registered but not dispatched"))
            }

            /// Run `f` with the concrete model.
            #[inline]
            pub fn visit<F: DiffusionVisitor>(&self, f: F) -> F::Output {
                match *self {
                    $(DensityDiffusion::$var(v) => f.visit(v),)*
                }
            }

            /// The model's registry entry.
            pub fn spec(&self) -> MethodSpec {
                match self { $(DensityDiffusion::$var(_) => <$t as Registered>::SPEC,)* }
            }

            /// Check the parameters.
            pub fn check(&self) -> Result<()> {
                match self { $(DensityDiffusion::$var(v) => v.check(),)* }
            }

            /// Whether the model adds a term.
            pub fn is_active(&self) -> bool {
                match self { $(DensityDiffusion::$var(_) => <$t as DiffusionModel>::ACTIVE,)* }
            }

            /// See [`DiffusionModel::NEEDS_DENSITY_GRADIENT`].
            pub fn needs_density_gradient(&self) -> bool {
                match self {
                    $(DensityDiffusion::$var(_) => <$t as DiffusionModel>::NEEDS_DENSITY_GRADIENT,)*
                }
            }
        }
    };
}

registry!(None(NoDiffusion), MolteniColagrossi(MolteniColagrossi), Antuono(Antuono));
