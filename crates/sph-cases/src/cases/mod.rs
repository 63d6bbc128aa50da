//! The built-in cases.

pub mod approximation;
pub mod function_1d;
pub mod function_2d;

use std::path::Path;
use std::time::Instant;

use sph_core::{Result, SphError};

use crate::output::Summary;

/// A built-in case: its name and one line about it.
#[derive(Debug, Clone, Copy)]
pub struct CaseInfo {
    /// Name used on the command line.
    pub name: &'static str,
    /// What it is.
    pub description: &'static str,
}

/// The built-in cases, in the order `sph list` prints them.
pub const CASES: &[CaseInfo] = &[
    CaseInfo {
        name: "function-1d",
        description: "sin x and cos x from 200 particles on [0, 4 pi], with and without ghost points; convergence order",
    },
    CaseInfo {
        name: "function-2d",
        description: "sin(5x) cos(3y) and its gradient on [0,4]^2 from 100x100 particles, with and without 3 ghost layers",
    },
];

/// The case `sph` runs with no arguments.
pub const DEFAULT_CASE: &str = "function-1d";

/// Run case `name`, writing its files and `summary.json` into `out`.
pub fn run_case(name: &str, out: &Path) -> Result<Summary> {
    let start = Instant::now();
    let mut summary = Summary::new(name);
    std::fs::create_dir_all(out).map_err(|e| SphError::io(out, e))?;
    match name {
        "function-1d" => function_1d::Function1d::default().run(out, &mut summary)?,
        "function-2d" => function_2d::Function2d::default().run(out, &mut summary)?,
        _ => {
            let known: Vec<&str> = CASES.iter().map(|c| c.name).collect();
            return Err(SphError::invalid(
                "case",
                format!("\"{name}\""),
                format!("unknown case; known: {}", known.join(", ")),
            ));
        }
    }
    summary.wall_time_s = start.elapsed().as_secs_f64();
    summary.files.push("summary.json".into());
    summary.write(out)?;
    Ok(summary)
}
