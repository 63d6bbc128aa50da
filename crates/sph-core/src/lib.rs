//! # sph-core
//!
//! The core of the SPH workbench: dimension-generic particle storage (struct
//! of arrays over `nalgebra` vectors, `const D: usize`), neighbour search
//! (cell-linked list with a counting sort, parallel with rayon, and a
//! brute-force reference), the traits that every formulation implements
//! ([`Kernel`], ...), and [`SphError`].
//!
//! ```
//! use sph_core::{CellList, Domain, NeighbourList, Vector};
//! let pos: Vec<Vector<2>> = (0..10).map(|i| Vector::<2>::new(0.1 * i as f64, 0.0)).collect();
//! let cells = CellList::build(&pos, 0.25, &Domain::open()).unwrap();
//! let mut nl = NeighbourList::new();
//! nl.build(&pos, pos.len(), 0.25, &Domain::open(), &cells);
//! assert_eq!(nl.neighbours(0), &[1, 2]);
//! ```

#![warn(missing_docs)]

pub mod boundary;
pub mod domain;
pub mod eos;
pub mod error;
pub mod integrate;
pub mod kernel;
pub mod neighbour;
pub mod operators;
pub mod particles;
pub mod solver;

pub use boundary::{Boundary, BoundaryParticles, NoBoundary, NO_SOURCE};
pub use domain::Domain;
pub use eos::{EquationOfState, PressureContext};
pub use error::{require_non_negative, require_positive, Result, SphError};
pub use integrate::{DynamicalSystem, Integrator, OdeState};
pub use kernel::Kernel;
pub use neighbour::{brute_force_neighbours, CellList, NeighbourList};
pub use operators::PairGeometry;
pub use particles::{ParticleKind, Particles};
pub use solver::{
    DensityMode, OutputReason, Simulation, SphConfig, SphState, SphSystem, TimeStepLimits, Viscosity,
};

/// A `D`-dimensional column vector of `f64`.
pub type Vector<const D: usize> = nalgebra::SVector<f64, D>;
