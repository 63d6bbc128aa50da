//! # sph-boundary
//!
//! Wall models implementing [`sph_core::Boundary`]:
//!
//! - [`FixedLayers`]: layers of wall particles (Gotoh & Sakai), with
//!   prescribed motion ([`motion`]: at rest, oscillating, closures, or
//!   sampled keyframes from a CSV file);
//! - [`MirrorGhosts`]: mirror particles across straight walls, regenerated
//!   each step, free-slip or no-slip;
//! - [`LennardJones`]: a repulsive force from wall points (Monaghan 1994);
//! - [`ContourWalls`]: wall layers outside a closed contour that moves
//!   through keyframes ([`ContourMotion`]; polygon tools in [`contour`]);
//! - [`BodySet`]: named wall bodies (tanks, boxes, channels, polygons and
//!   polylines, the last two with layers that follow their outline,
//!   [`conforming`]), each with its own motion.
//!
//! [`TankBox`] lays out the particles or points of a rectangular tank.
//!
//! ```
//! use sph_boundary::{FixedLayers, TankBox};
//! use sph_core::{Boundary, Vector};
//! let tank = TankBox { lo: Vector::<2>::zeros(), hi: Vector::<2>::new(1.0, 1.0), open_top: true };
//! let walls = FixedLayers::tank(&tank, 0.1, 3, 10.0).unwrap();
//! // 3 layers under a 1 m floor (10 + 2 * 3 columns) and up two 1 m sides
//! assert_eq!(walls.n_wall_particles(), 3 * 16 + 2 * 3 * 10);
//! ```
//!
//! Adding a boundary: a file with a struct implementing `Boundary<D>` (the
//! particles it adds to the neighbour set each evaluation, wall particles
//! first, then mirrors with their source, and/or extra accelerations), its
//! `MethodSpec` and a constructor over a [`WallGeometry`]; then one line in
//! the `registry!` list of `registry.rs`. The still-water conformance test
//! (`tests/still_water.rs`) runs on every registered wall model.

#![warn(missing_docs)]

mod bodies;
pub mod conforming;
pub mod contour;
mod contour_walls;
mod fixed_layers;
mod geometry;
mod ghost;
mod lennard_jones;
pub mod motion;
mod registry;

pub use bodies::{Body, BodyMotion, BodySet, BodyShape, Fill, Rotation, Sliding, Translation};
pub use contour_walls::{ContourMotion, ContourWalls};
pub use fixed_layers::FixedLayers;
pub use geometry::TankBox;
pub use ghost::{MirrorGhosts, Plane};
pub use lennard_jones::LennardJones;
pub use registry::{
    build_boundary, generalized_walls_slip, BoundaryContext, Channel, WallGeometry, BOUNDARIES, FIXED_LAYERS,
    GENERALIZED_WALLS, GHOST_FREE_SLIP, GHOST_NO_SLIP, LENNARD_JONES, NO_WALLS,
};
pub use sph_core::Slip;
