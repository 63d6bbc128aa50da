//! # sph-core
//!
//! The core of the SPH workbench: dimension-generic particle storage (struct
//! of arrays over `nalgebra` vectors, `const D: usize`), neighbour search
//! (cell-linked list with a counting sort, parallel with rayon, and a
//! brute-force reference), the traits every formulation implements
//! ([`Kernel`], [`EquationOfState`], [`Boundary`], [`Integrator`] over a
//! [`DynamicalSystem`]), the SPH [`operators`], the generic solver
//! ([`SphSystem`], [`Simulation`]) and [`SphError`].
//!
//! A whole WCSPH run, in which each formulation is one line to swap:
//!
//! ```
//! use sph_boundary::{FixedLayers, TankBox};
//! use sph_core::viscosity::ArtificialViscosity;
//! use sph_core::{Simulation, SphConfig, SphSystem, Vector};
//!
//! let (dx, rho0) = (0.05, 1000.0);
//! let m = rho0 * dx * dx;
//! let fluid: Vec<Vector<2>> = (0..50)
//!     .map(|k| Vector::<2>::new((k % 10) as f64 * dx + dx / 2.0, (k / 10) as f64 * dx + dx / 2.0))
//!     .collect();
//! let n = fluid.len();
//! let tank = TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(0.5, 1.0), open_top: true };
//! let mut cfg = SphConfig::new(1.3 * dx);
//! cfg.gravity = Vector::<2>::new(0.0, -9.81);
//! cfg.viscosity = ArtificialViscosity { alpha: 0.1, beta: 0.0 }.into();
//!
//! let kernel = sph_kernels::CubicSpline; // or QuinticSpline, WendlandC2, WendlandC4, Gaussian
//! let eos = sph_eos::Tait::new(rho0, 20.0)?; // or sph_eos::Desbrun::new(rho0, 400.0)?
//! let walls = FixedLayers::tank(&tank, dx, 4, m)?; // or MirrorGhosts::tank(..), LennardJones::new(..)
//! let integrator = sph_integrate::Leapfrog::default(); // or Rk4::default(), Euler::default()
//!
//! let system = SphSystem::new(kernel, eos, walls, cfg, vec![m; n])?;
//! let state = system.initial_state(fluid, vec![Vector::<2>::zeros(); n])?;
//! let mut sim = Simulation::new(system, integrator, state, None)?; // dt from the CFL limits
//! for _ in 0..20 {
//!     sim.advance()?;
//! }
//! assert!(sim.state.pos.iter().all(|x| x[1] > 0.0));
//! # Ok::<(), sph_core::SphError>(())
//! ```
//!
//! The neighbour search on its own:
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
pub mod diffusion;
pub mod domain;
pub mod eos;
pub mod error;
pub mod integrate;
pub mod kernel;
pub mod methods;
pub mod neighbour;
pub mod operators;
pub mod pair;
mod pair_loops;
pub mod par;
pub mod particles;
pub mod registry;
pub mod regularisation;
pub mod simd;
pub mod solver;
pub mod viscosity;

pub use boundary::{Boundary, BoundaryParticles, MirrorPressure, NoBoundary, Slip, WallPressure, NO_SOURCE};
pub use diffusion::DensityDiffusion;
pub use domain::Domain;
pub use eos::{EquationOfState, PressureContext};
pub use error::{require_non_negative, require_positive, short_number, Result, SphError};
pub use integrate::{DynamicalSystem, Integrator, OdeState};
pub use kernel::Kernel;
pub use neighbour::{brute_force_neighbours, CellList, NeighbourList};
pub use operators::PairGeometry;
pub use particles::{ParticleKind, Particles};
pub use registry::{MethodSpec, ParamSpec, ParamValues, Registered};
pub use regularisation::{Regularisation, SHIFTING_SURFACE_ZONE};
pub use solver::{
    Continuation, DensityMode, OutOfBounds, OutputReason, PressureGradient, Removed, Simulation, SphConfig,
    SphState, SphSystem, TimeStepLimits, DEFAULT_NEIGHBOUR_SKIN,
};
pub use viscosity::Viscosity;

/// A `D`-dimensional column vector of `f64`.
pub type Vector<const D: usize> = nalgebra::SVector<f64, D>;
