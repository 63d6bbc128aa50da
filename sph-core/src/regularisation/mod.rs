//! Particle regularisation: terms that change how particles move
//! (`dx/dt`) but not their momentum, such as XSPH and particle shifting.
//! Each is a type implementing [`RegularisationTerm`] in its own file; a
//! scene lists any of them, each at most once ([`Regularisation`]).
//!
//! The drift loop is generic over the set of terms ([`Regulariser`]: a
//! term, [`NoRegularisation`], or a pair of sets), so a term that is not
//! listed is not in the compiled loop.
//!
//! Adding a term: a file here with a `Copy` struct implementing
//! [`Registered`] and [`RegularisationTerm`]; a field for it in
//! [`Regularisation`], its spec in [`REGULARISATIONS`], and one nesting
//! level in [`Regularisation::visit`]. `tests/pair_terms.rs` checks every
//! entry against a plain evaluation.
//!
//! The transport-velocity formulation ([`TransportVelocity`]) is listed
//! with them in scenes, but it also changes the momentum equation, so the
//! solver runs it in passes of its own rather than in the drift loop.

mod delta_plus;
mod shifting;
mod transport;
mod xsph;

pub use delta_plus::{DeltaPlusShifting, DELTA_PLUS_NEAR_SURFACE, DELTA_PLUS_SURFACE};
pub use shifting::{Shifting, SHIFTING_SURFACE_ZONE};
pub use transport::TransportVelocity;
pub use xsph::Xsph;

use crate::pair::{DriftPair, PairData};
use crate::registry::{find, MethodSpec, ParamValues, Registered};
use crate::{Result, SphError, Vector};

/// What a row's correction reads at its end besides its accumulator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowScales<const D: usize> {
    /// Smoothing length.
    pub h: f64,
    /// Reference sound speed `c0` of the equation of state.
    pub c0: f64,
    /// The row's moment matrix `B_i = sum_j V_j grad W_ij (x_j - x_i)^T`
    /// over all its neighbours, where a pass before the drift loop built it
    /// (the renormalised density gradient of Antuono's delta-SPH); then
    /// every pair of the row has [`DriftPair::moment_given`] set.
    pub moment: Option<nalgebra::SMatrix<f64, D, D>>,
}

/// A regularisation term: per pair it accumulates into its own
/// accumulator (or straight into the row's `dx/dt` correction), and at the
/// end of the row it adds its correction.
pub trait RegularisationTerm: Registered + Copy + Send + Sync + std::fmt::Debug + 'static {
    /// Per-row accumulator.
    type Acc<const D: usize>: Copy;

    /// The accumulator at the start of a row.
    fn start<const D: usize>() -> Self::Acc<D>;

    /// The term from its checked scene parameters.
    fn from_params(p: &ParamValues) -> Result<Self>;

    /// Check the parameters of a term built in code.
    fn check(&self) -> Result<()>;

    /// Accumulate pair `p` (into `acc`, or into the row's correction
    /// `corr` to `dx_i/dt = v_i + corr`).
    fn pair<const D: usize>(&self, acc: &mut Self::Acc<D>, corr: &mut Vector<D>, p: &DriftPair<'_, D>);

    /// Add the row's correction from `acc` to `corr`; `a` is the row
    /// particle.
    fn finish<const D: usize>(
        &self,
        acc: Self::Acc<D>,
        corr: &mut Vector<D>,
        a: &PairData<D>,
        s: &RowScales<D>,
    );
}

/// A set of regularisation terms, as the drift loop runs them.
pub trait Regulariser: Copy + Send + Sync + 'static {
    /// Per-row accumulator.
    type Acc<const D: usize>: Copy;
    /// The accumulator at the start of a row.
    fn start<const D: usize>() -> Self::Acc<D>;
    /// See [`RegularisationTerm::pair`].
    fn pair<const D: usize>(&self, acc: &mut Self::Acc<D>, corr: &mut Vector<D>, p: &DriftPair<'_, D>);
    /// See [`RegularisationTerm::finish`].
    fn finish<const D: usize>(
        &self,
        acc: Self::Acc<D>,
        corr: &mut Vector<D>,
        a: &PairData<D>,
        s: &RowScales<D>,
    );
}

impl<T: RegularisationTerm> Regulariser for T {
    type Acc<const D: usize> = T::Acc<D>;
    #[inline(always)]
    fn start<const D: usize>() -> Self::Acc<D> {
        T::start()
    }
    #[inline(always)]
    fn pair<const D: usize>(&self, acc: &mut Self::Acc<D>, corr: &mut Vector<D>, p: &DriftPair<'_, D>) {
        RegularisationTerm::pair(self, acc, corr, p)
    }
    #[inline(always)]
    fn finish<const D: usize>(
        &self,
        acc: Self::Acc<D>,
        corr: &mut Vector<D>,
        a: &PairData<D>,
        s: &RowScales<D>,
    ) {
        RegularisationTerm::finish(self, acc, corr, a, s)
    }
}

/// No regularisation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoRegularisation;

impl Regulariser for NoRegularisation {
    type Acc<const D: usize> = ();
    #[inline(always)]
    fn start<const D: usize>() {}
    #[inline(always)]
    fn pair<const D: usize>(&self, _: &mut (), _: &mut Vector<D>, _: &DriftPair<'_, D>) {}
    #[inline(always)]
    fn finish<const D: usize>(&self, _: (), _: &mut Vector<D>, _: &PairData<D>, _: &RowScales<D>) {}
}

/// Two sets run one after the other (first `A`, then `B`, per pair and at
/// the end of the row).
impl<A: Regulariser, B: Regulariser> Regulariser for (A, B) {
    type Acc<const D: usize> = (A::Acc<D>, B::Acc<D>);
    #[inline(always)]
    fn start<const D: usize>() -> Self::Acc<D> {
        (A::start(), B::start())
    }
    #[inline(always)]
    fn pair<const D: usize>(&self, acc: &mut Self::Acc<D>, corr: &mut Vector<D>, p: &DriftPair<'_, D>) {
        self.0.pair(&mut acc.0, corr, p);
        self.1.pair(&mut acc.1, corr, p);
    }
    #[inline(always)]
    fn finish<const D: usize>(
        &self,
        acc: Self::Acc<D>,
        corr: &mut Vector<D>,
        a: &PairData<D>,
        s: &RowScales<D>,
    ) {
        self.0.finish(acc.0, corr, a, s);
        self.1.finish(acc.1, corr, a, s);
    }
}

/// Code generic over the set of terms, run by [`Regularisation::visit`].
pub trait RegularisationVisitor {
    /// What the visit returns.
    type Output;
    /// Run with the set `r`.
    fn visit<R: Regulariser>(self, r: R) -> Self::Output;
}

/// The regularisation terms, as `sph list` and scene validation read them.
pub const REGULARISATIONS: &[MethodSpec] =
    &[Xsph::SPEC, Shifting::SPEC, DeltaPlusShifting::SPEC, TransportVelocity::SPEC];

/// The regularisation of a system: each registered term on or off.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Regularisation {
    /// XSPH velocity correction.
    pub xsph: Option<Xsph>,
    /// Particle shifting.
    pub shifting: Option<Shifting>,
    /// The particle shifting of delta-plus-SPH.
    pub delta_plus: Option<DeltaPlusShifting>,
    /// The transport-velocity formulation (its own passes, not in
    /// [`Regularisation::visit`]).
    pub transport_velocity: Option<TransportVelocity>,
}

impl Regularisation {
    /// The terms listed in a scene (checked parameters, each at most once).
    pub fn from_params(list: &[ParamValues]) -> Result<Self> {
        let mut r = Self::default();
        for p in list {
            let twice = || {
                SphError::invalid(
                    "methods.regularisation",
                    p.spec.name,
                    "listed twice: give each term at most once",
                )
            };
            match p.spec.name {
                n if n == Xsph::SPEC.name => {
                    if r.xsph.replace(Xsph::from_params(p)?).is_some() {
                        return Err(twice());
                    }
                }
                n if n == Shifting::SPEC.name => {
                    if r.shifting.replace(Shifting::from_params(p)?).is_some() {
                        return Err(twice());
                    }
                }
                n if n == DeltaPlusShifting::SPEC.name => {
                    if r.delta_plus.replace(DeltaPlusShifting::from_params(p)?).is_some() {
                        return Err(twice());
                    }
                }
                n if n == TransportVelocity::SPEC.name => {
                    if r.transport_velocity.replace(TransportVelocity::from_params(p)?).is_some() {
                        return Err(twice());
                    }
                }
                n => {
                    find("methods.regularisation", REGULARISATIONS, n)?;
                    return Err(SphError::invalid(
                        "methods.regularisation",
                        n,
                        "registered but not dispatched",
                    ));
                }
            }
        }
        Ok(r)
    }

    /// Whether any term is on.
    pub fn is_active(&self) -> bool {
        self.xsph.is_some()
            || self.shifting.is_some()
            || self.delta_plus.is_some()
            || self.transport_velocity.is_some()
    }

    /// Check the parameters of every term that is on.
    pub fn check(&self) -> Result<()> {
        self.xsph.as_ref().map_or(Ok(()), RegularisationTerm::check)?;
        self.shifting.as_ref().map_or(Ok(()), RegularisationTerm::check)?;
        self.delta_plus.as_ref().map_or(Ok(()), RegularisationTerm::check)?;
        self.transport_velocity.as_ref().map_or(Ok(()), TransportVelocity::check)
    }

    /// Run `f` with the set of drift-loop terms that are on, in registry
    /// order (all but the transport velocity).
    #[inline]
    pub fn visit<F: RegularisationVisitor>(&self, f: F) -> F::Output {
        #[inline(always)]
        fn then_delta_plus<F: RegularisationVisitor, A: Regulariser>(
            s: Option<DeltaPlusShifting>,
            a: A,
            f: F,
        ) -> F::Output {
            match s {
                Some(s) => f.visit((a, s)),
                None => f.visit((a, NoRegularisation)),
            }
        }
        #[inline(always)]
        fn then_shifting<F: RegularisationVisitor, A: Regulariser>(
            s: Option<Shifting>,
            d: Option<DeltaPlusShifting>,
            a: A,
            f: F,
        ) -> F::Output {
            match s {
                Some(s) => then_delta_plus(d, (a, s), f),
                None => then_delta_plus(d, (a, NoRegularisation), f),
            }
        }
        match self.xsph {
            Some(x) => then_shifting(self.shifting, self.delta_plus, x, f),
            None => then_shifting(self.shifting, self.delta_plus, NoRegularisation, f),
        }
    }
}
