//! Particle storage as a struct of arrays.

use crate::Vector;

/// What a particle is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum ParticleKind {
    /// Moves with the fluid equations.
    Fluid = 0,
    /// A fixed (or prescribed-motion) wall particle.
    Wall = 1,
    /// A mirror image of a fluid particle across a wall.
    Ghost = 2,
}

impl ParticleKind {
    /// Integer code written to output files (0 fluid, 1 wall, 2 ghost).
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// Particles in struct-of-arrays layout: one `Vec` per quantity, all of the
/// same length. Index `i` is the same particle in every array.
#[derive(Debug, Clone, Default)]
pub struct Particles<const D: usize> {
    /// Positions (m).
    pub pos: Vec<Vector<D>>,
    /// Velocities (m/s).
    pub vel: Vec<Vector<D>>,
    /// Masses (kg, or kg/m^(3-D) per unit depth in 2D and 1D).
    pub mass: Vec<f64>,
    /// Densities.
    pub rho: Vec<f64>,
    /// Pressures (Pa).
    pub p: Vec<f64>,
    /// Kind of each particle.
    pub kind: Vec<ParticleKind>,
    /// The dynamic viscosity (Pa s) of each fluid particle (the first
    /// ones) in the last force evaluation, under a generalised Newtonian
    /// model ([`crate::viscosity::ViscosityModel::NEEDS_SHEAR_RATE`]);
    /// empty under any other. Unlike the arrays above it covers the fluid
    /// only.
    pub mu: Vec<f64>,
}

impl<const D: usize> Particles<D> {
    /// An empty set.
    pub fn new() -> Self {
        Self {
            pos: Vec::new(),
            vel: Vec::new(),
            mass: Vec::new(),
            rho: Vec::new(),
            p: Vec::new(),
            kind: Vec::new(),
            mu: Vec::new(),
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Append one particle at rest-state pressure zero.
    pub fn push(&mut self, pos: Vector<D>, vel: Vector<D>, mass: f64, rho: f64, kind: ParticleKind) {
        self.pos.push(pos);
        self.vel.push(vel);
        self.mass.push(mass);
        self.rho.push(rho);
        self.p.push(0.0);
        self.kind.push(kind);
    }

    /// Remove all particles, keeping the allocations.
    pub fn clear(&mut self) {
        self.pos.clear();
        self.vel.clear();
        self.mass.clear();
        self.rho.clear();
        self.p.clear();
        self.kind.clear();
    }

    /// Append all particles of `other`.
    pub fn extend_from(&mut self, other: &Particles<D>) {
        self.pos.extend_from_slice(&other.pos);
        self.vel.extend_from_slice(&other.vel);
        self.mass.extend_from_slice(&other.mass);
        self.rho.extend_from_slice(&other.rho);
        self.p.extend_from_slice(&other.p);
        self.kind.extend_from_slice(&other.kind);
    }

    /// Number of particles of the given kind.
    pub fn count(&self, kind: ParticleKind) -> usize {
        self.kind.iter().filter(|&&k| k == kind).count()
    }

    /// Total mass (summed in index order, so the same for any thread count).
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }
}
