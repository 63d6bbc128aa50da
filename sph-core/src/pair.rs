//! What a pair term sees of one interacting pair `i, j`: the records the
//! pair loops gather per particle ([`PairData`]) and the per-pair values
//! they hand to the terms ([`ForcePair`], [`RadialPair`], [`DriftPair`]).
//!
//! Conventions as in [`crate::operators`]: `r_ij = x_i - x_j`,
//! `v_ij = v_i - v_j`, `grad W_ij = r_ij fac` with the neighbour list's
//! gradient factor `fac = (dW/dr) / r`.

use crate::Vector;

/// What a pair loop reads of a particle, aligned to a cache line (in 2D
/// the first line holds every field but `c`, which only the force loop's
/// viscosity reads).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct PairData<const D: usize> {
    /// Position.
    pub x: Vector<D>,
    /// Velocity. In the force loop, a wall particle's is the no-slip
    /// velocity of Adami et al. (2012) when the viscosity model asks for
    /// it ([`crate::viscosity::ViscosityModel::NO_SLIP_WALLS`]).
    pub v: Vector<D>,
    /// Mass.
    pub m: f64,
    /// Density.
    pub rho: f64,
    /// Volume `m / rho`, divided once per particle rather than in each
    /// pair term that weighs a neighbour by its volume.
    pub vol: f64,
    /// Pressure term: `p / rho^2` for the symmetric gradient, `p` for the
    /// difference form (0 in loops without pressure).
    pub pq: f64,
    /// The equation of state's viscosity speed (filled only for a model
    /// with [`crate::viscosity::ViscosityModel::NEEDS_SOUND_SPEED`], else 0).
    pub c: f64,
}

impl<const D: usize> PairData<D> {
    /// The record of a particle, its volume `m / rho` from its mass and
    /// density.
    #[inline]
    pub fn new(x: Vector<D>, v: Vector<D>, m: f64, rho: f64, pq: f64, c: f64) -> Self {
        Self { x, v, m, rho, vol: m / rho, pq, c }
    }
}

impl<const D: usize> Default for PairData<D> {
    fn default() -> Self {
        Self { x: Vector::<D>::zeros(), v: Vector::<D>::zeros(), m: 0.0, rho: 0.0, vol: 0.0, pq: 0.0, c: 0.0 }
    }
}

/// A pair of the force loop, for a term that returns a vector.
#[derive(Debug, Clone, Copy)]
pub struct ForcePair<'a, const D: usize> {
    /// The row particle `i`.
    pub a: &'a PairData<D>,
    /// The neighbour `j`.
    pub b: &'a PairData<D>,
    /// `r_ij` (minimum image).
    pub r_ij: Vector<D>,
    /// `|r_ij|^2`.
    pub r2: f64,
    /// `grad W_ij`.
    pub grad: Vector<D>,
    /// Smoothing length.
    pub h: f64,
}

/// A pair of the force loop for a term that is a scalar times
/// `grad W_ij` (a central force): the scalars it may read, one array each
/// in the staged loop, which the compiler vectorises over pairs.
#[derive(Debug, Clone, Copy)]
pub struct RadialPair {
    /// Smoothing length.
    pub h: f64,
    /// `0.01 h^2`, the usual regularisation of `1 / r^2`.
    pub eta2: f64,
    /// `v_ij . r_ij`.
    pub vr: f64,
    /// `|r_ij|^2`.
    pub r2: f64,
    /// Mass of `j`.
    pub m_j: f64,
    /// Density of `i`.
    pub rho_i: f64,
    /// Density of `j`.
    pub rho_j: f64,
    /// Viscosity speed of `i` ([`PairData::c`]).
    pub c_i: f64,
    /// Viscosity speed of `j`.
    pub c_j: f64,
}

/// A pair of the drift loop (continuity, density diffusion,
/// regularisation).
#[derive(Debug, Clone, Copy)]
pub struct DriftPair<'a, const D: usize> {
    /// The row particle `i`.
    pub a: &'a PairData<D>,
    /// The neighbour `j`.
    pub b: &'a PairData<D>,
    /// Whether `j` is a fluid particle.
    pub b_is_fluid: bool,
    /// Whether `j` is a wall particle (not fluid, not a mirror ghost).
    pub b_is_wall: bool,
    /// The wall particles carry their own density, evolved by continuity
    /// like the fluid's ([`crate::WallPressure::OwnDensity`] walls under
    /// continuity density), so a density-diffusion model may diffuse
    /// across fluid-wall pairs
    /// ([`crate::diffusion::DiffusionModel::wall_row_pair`]).
    pub wall_density_evolves: bool,
    /// `r_ij` (minimum image).
    pub r_ij: Vector<D>,
    /// `v_ij`.
    pub v_ij: Vector<D>,
    /// `W_ij`.
    pub w: f64,
    /// `(dW/dr) / r`, so that `grad W_ij = r_ij fac`.
    pub fac: f64,
    /// Smoothing length.
    pub h: f64,
    /// `1 / W(dx)`, the inverse of the kernel at the particle spacing `dx`
    /// (the anti-clumping reference of
    /// [`crate::regularisation::DeltaPlusShifting`]), inverted once per
    /// pass rather than dividing by `W(dx)` in each pair.
    pub inv_w_dx: f64,
    /// The renormalised density gradient `<grad rho>^L` of `i`, and of `j`
    /// where `j` is fluid: zero unless the density-diffusion model asks for
    /// it ([`crate::diffusion::DiffusionModel::NEEDS_DENSITY_GRADIENT`]).
    pub grad_rho_i: Vector<D>,
    /// See [`Self::grad_rho_i`] (zero for a boundary particle `j`).
    pub grad_rho_j: Vector<D>,
    /// The row's moment matrix was computed before the loop and comes to
    /// [`crate::regularisation::RegularisationTerm::finish`] in
    /// [`crate::regularisation::RowScales::moment`], so a term need not
    /// sum it pair by pair.
    pub moment_given: bool,
}

impl<const D: usize> DriftPair<'_, D> {
    /// `grad W_ij`.
    #[inline(always)]
    pub fn grad(&self) -> Vector<D> {
        self.r_ij * self.fac
    }

    /// `|r_ij|^2`.
    #[inline(always)]
    pub fn r2(&self) -> f64 {
        self.r_ij.norm_squared()
    }
}
