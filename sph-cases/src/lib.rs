//! # sph-cases
//!
//! Case builders, outputs (CSV, JSON, SVG plots) and the `sph` command line.

#![warn(missing_docs)]

pub mod cases;
pub mod checkpoint;
pub mod fuzz;
pub mod output;
pub mod plot;
pub mod runner;
pub mod scene;
pub mod schema;
pub mod swallowing;
pub mod vtk;
