//! The built-in cases: each has a default scene (`sph show <case>`) and a
//! runner that takes any scene of that case.

pub mod approximation;
pub mod custom;
pub mod dam_break;
pub mod function_1d;
pub mod function_2d;
pub mod hydrostatic;
pub mod noise;
pub mod packing;
pub mod poiseuille;
pub mod reference;
pub mod taylor_green;

use std::path::Path;
use std::time::Instant;

use serde_json::json;
use sph_core::{Result, SphError};

use crate::output::{claim_folder, Manifest, RunStatus, Summary};
use crate::runner::{RunOptions, RunOutput};
use crate::scene::{MethodChoice, Methods, Numerics, OutputOptions, Scene};

/// A built-in case: its name and one line about it.
#[derive(Debug, Clone, Copy)]
pub struct CaseInfo {
    /// Name used on the command line and in scene files.
    pub name: &'static str,
    /// What it is.
    pub description: &'static str,
}

/// The built-in cases, in the order `sph list` prints them.
pub const CASES: &[CaseInfo] = &[
    CaseInfo { name: "dam-break", description: "2D dam break of the seed report against Martin & Moyce (1952): surge front and column height" },
    CaseInfo { name: "dam-break-3d", description: "the same column extruded 0.5 m in depth between walls (D = 3, same builder)" },
    CaseInfo { name: "hydrostatic", description: "water at rest in a tank: pressure against rho g (H - y), speeds stay small" },
    CaseInfo { name: "poiseuille", description: "transient plane Poiseuille flow (Morris et al. 1997), periodic, laminar viscosity" },
    CaseInfo { name: "taylor-green", description: "2D Taylor-Green vortex, Re = 100, periodic box: kinetic-energy decay rate" },
    CaseInfo { name: "swallowing", description: "a bolus pushed by walls from VFSS contours (real first frame + synthetic frames), SI units, area conserved" },
    CaseInfo { name: "custom", description: "a scene from its file: fluid regions, wall bodies with their own motion, probes and body forces (default: a block under still water)" },
    CaseInfo { name: "function-1d", description: "sin x and cos x from 200 particles on [0, 4 pi], with and without ghost points; convergence order" },
    CaseInfo { name: "function-2d", description: "sin(5x) cos(3y) and its gradient on [0,4]^2 from 100x100 particles, with and without 3 ghost layers" },
];

/// The case `sph` runs with no arguments.
pub const DEFAULT_CASE: &str = "dam-break";

fn unknown_case(name: &str) -> SphError {
    let known: Vec<&str> = CASES.iter().map(|c| c.name).collect();
    SphError::invalid("case", format!("\"{name}\""), format!("unknown case; known: {}", known.join(", ")))
}

/// A scene for the function-approximation cases (they read
/// `geometry`, `numerics.dx` and `numerics.h_over_dx` and
/// `methods.kernel`; the rest is unused).
fn function_scene(case: &str, geometry: serde_json::Value, dx: f64) -> Scene {
    let mut s = dam_break::seed_scene(false);
    s.case = case.into();
    s.geometry = geometry;
    s.numerics = Numerics { t_end: 1.0, dx, ..s.numerics };
    s.methods =
        Methods { density: MethodChoice::named(sph_core::methods::DENSITY_SUMMATION.name), ..s.methods };
    s.output = OutputOptions { vtk: false, csv_snapshots: false };
    s
}

/// The default scene of a case.
pub fn default_scene(name: &str) -> Result<Scene> {
    Ok(match name {
        "dam-break" => dam_break::default_scene(false),
        "dam-break-3d" => dam_break::default_scene(true),
        "hydrostatic" => hydrostatic::default_scene(),
        "poiseuille" => poiseuille::default_scene(),
        "taylor-green" => taylor_green::default_scene(),
        "swallowing" => crate::swallowing::default_scene(),
        "custom" => custom::default_scene(),
        "function-1d" => function_scene(name, json!({"ghosts": 4}), function_1d::LENGTH / 200.0),
        "function-2d" => function_scene(name, json!({"ghost_layers": 3}), function_2d::SIDE / 100.0),
        _ => return Err(unknown_case(name)),
    })
}

/// A built-in case's scene as the custom scene of its preset (`sph show
/// CASE --as-custom`): the same fluid, walls, wall model and numbers,
/// editable as a scene file (add bodies, probes), with the custom case's
/// outputs in place of the case's own metrics.
pub fn as_custom(scene: &Scene) -> Result<Scene> {
    match scene.case.as_str() {
        "dam-break" | "dam-break-3d" => dam_break::as_custom(scene),
        "hydrostatic" => hydrostatic::as_custom(scene),
        "poiseuille" => poiseuille::as_custom(scene),
        "custom" => Ok(scene.clone()),
        other => Err(SphError::invalid(
            "case",
            format!("\"{other}\""),
            match other {
                "taylor-green" => "its start (a perturbed, packed lattice with the vortex's velocity field) is not a fluid region of a scene file",
                _ => "this case is not a preset of the custom-scene builder (the presets: dam-break, dam-break-3d, hydrostatic, poiseuille)",
            },
        )),
    }
}

/// The writer name in the `manifest.json` of a run's folder.
pub const RUN_WRITER: &str = "sph run";

/// Run `scene`, writing its files and `summary.json` into `out`. A run
/// stopped after its first output (by the stability guard, a failed
/// pressure solve, a signal) writes its outputs and summary (with the
/// error and status `stopped` or `interrupted`) and then returns the
/// error. While it runs, `diagnostics.csv` grows by one row per output
/// and `summary.json` says `running`. `out` is claimed first by the rule
/// of [`Manifest`]: the files of an earlier run there are removed.
pub fn run(scene: &Scene, out: &Path, opts: &RunOptions) -> Result<Summary> {
    scene.validate()?;
    let start = Instant::now();
    let mut summary = Summary::new(&scene.case);
    if !opts.resume {
        claim_folder(out, RUN_WRITER, "summary.json", opts.overwrite)?;
        Manifest::new(RUN_WRITER, out, &[], false).write(out)?;
    } else if matches!(scene.case.as_str(), "function-1d" | "function-2d") {
        return Err(SphError::invalid("--resume", &scene.case, "this case has no time loop to resume"));
    }
    let sim: Option<RunOutput> = match scene.case.as_str() {
        "function-1d" => function_1d::Function1d::from_scene(scene)?.run(out, &mut summary).map(|_| None),
        "function-2d" => function_2d::Function2d::from_scene(scene)?.run(out, &mut summary).map(|_| None),
        "dam-break" | "dam-break-3d" => dam_break::run(scene, out, opts, &mut summary).map(Some),
        "hydrostatic" => hydrostatic::run(scene, out, opts, &mut summary).map(Some),
        "poiseuille" => poiseuille::run(scene, out, opts, &mut summary).map(Some),
        "taylor-green" => taylor_green::run(scene, out, opts, &mut summary).map(Some),
        "swallowing" => crate::swallowing::run(scene, out, opts, &mut summary).map(Some),
        "custom" => custom::run(scene, out, opts, &mut summary).map(Some),
        other => return Err(unknown_case(other)),
    }
    .or_else(|e| match e {
        // a pressure solve that failed before the first output (later ones
        // come back as `RunOutput::error`): the summary names it
        SphError::SolverFailed { .. } => {
            summary.status = RunStatus::Stopped;
            summary.error = Some(e.to_string());
            summary.wall_time_s = start.elapsed().as_secs_f64();
            summary.files = vec!["summary.json".into()];
            summary.write(out)?;
            Manifest::new(RUN_WRITER, out, &summary.files, true).write(out)?;
            Err(e)
        }
        e => Err(e),
    })?;
    let mut error = None;
    if let Some(r) = sim {
        summary.metric("steps", r.steps as f64)?;
        summary.metric("dt", r.dt)?;
        summary.metric("particles", r.particles as f64)?;
        summary.metric("neighbour_pairs", r.pairs as f64)?;
        summary.metric("time_loop_s", r.wall_time_s)?;
        summary.metric("time_neighbours_s", r.stats.t_neighbours)?;
        summary.metric("time_cell_list_s", r.stats.t_cell_list)?;
        summary.metric("time_density_pressure_s", r.stats.t_density_pressure)?;
        summary.metric("time_forces_s", r.stats.t_forces)?;
        summary.metric("time_drift_s", r.stats.t_drift)?;
        summary.metric("neighbour_searches", r.stats.neighbour_searches as f64)?;
        if r.stats.viscous_solves > 0 {
            let mean = r.stats.viscous_iterations as f64 / r.stats.viscous_solves as f64;
            summary.metric("viscous_iterations_mean", mean)?;
        }
        if r.stats.pressure_solves > 0 {
            let mean = r.stats.pressure_iterations as f64 / r.stats.pressure_solves as f64;
            summary.metric("pressure_iterations_mean", mean)?;
            summary.metric("pressure_iterations_max", r.stats.pressure_iterations_max as f64)?;
        }
        summary.metric("verlet_candidate_pairs", r.stats.candidate_pairs as f64)?;
        if r.step_time_median_s.is_finite() {
            summary.metric("time_step_median_s", r.step_time_median_s)?;
            summary.metric("time_step_mean_s", r.step_time_mean_s)?;
            summary.metric("time_step_min_s", r.step_time_min_s)?;
        }
        if r.wall_time_s > 0.0 {
            summary.metric("particle_steps_per_s", r.particles as f64 * r.steps as f64 / r.wall_time_s)?;
        }
        summary.metric("t_reached", r.rows.last().map(|x| x.1).unwrap_or(0.0))?;
        // fluid that left the bounds (numerics.max_particles_out)
        summary.metric("particles_out", r.particles_out as f64)?;
        summary.metric("mass_out", r.mass_out)?;
        let mut files = r.files;
        files.append(&mut summary.files);
        summary.files = files;
        error = r.error;
    }
    summary.error = error.as_ref().map(|e| e.to_string());
    summary.status = match &error {
        None => RunStatus::Finished,
        Some(SphError::Interrupted { .. }) => RunStatus::Interrupted,
        Some(_) => RunStatus::Stopped,
    };
    summary.wall_time_s = start.elapsed().as_secs_f64();
    summary.files.push("summary.json".into());
    summary.files.dedup();
    summary.write(out)?;
    Manifest::new(RUN_WRITER, out, &summary.files, true).write(out)?;
    match error {
        Some(e) => Err(e),
        None => Ok(summary),
    }
}

/// Run the default scene of case `name`.
pub fn run_case(name: &str, out: &Path) -> Result<Summary> {
    run(&default_scene(name)?, out, &RunOptions::quiet())
}
