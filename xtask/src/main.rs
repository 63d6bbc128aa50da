//! `cargo xtask validate [--quick] [--out DIR]`: the validation suite. Runs
//! the cases against their references, each check with a tolerance, prints
//! a table (case, metric, value, tolerance, pass/fail, wall time), writes
//! `report.md` with links to each case's plots and `validation.json` (per
//! row: case, metric, value, tolerance, verdict) into DIR (default
//! `target/validation/`), and exits non-zero if a check fails. With
//! `--docs DIR` it also writes `validation.md`, `validation.json`,
//! `sweep.json` and the sweep plots into DIR: the committed report
//! (`docs/`), so that no figure is copied by hand.
//!
//! `cargo xtask docs [--out DIR]`: `methods.md`, every registered method
//! with its parameters, generated from the registries (default `docs/`).
//!
//! `cargo xtask bench [--out DIR] [--dx LIST]`: WCSPH dam-break throughput
//! at several sizes with 1 and 2 threads, with the time split, and the ISPH
//! pressure solve time per step (CG, Cholesky) at the same sizes; writes
//! `bench.json` and `bench.md` (default `target/bench/`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use sph_cases::cases::{default_scene, run};
use sph_cases::output::Summary;
use sph_cases::runner::RunOptions;
use sph_cases::scene::{apply_sets, Scene};

mod bolus;
mod ceiling;
mod sweep;

/// How a metric is judged.
#[derive(Clone, Copy)]
enum Tol {
    /// value <= bound
    AtMost(f64),
    /// value >= bound
    AtLeast(f64),
    /// |value - target| <= width
    Within(f64, f64),
    /// the run must be refused (judged by the check, not a value)
    Refusal,
    /// reported only, with the reason it has no gate
    Report(&'static str),
}

/// Why a reported metric has no gate (the reason is written beside it).
const WHY_DENSITY_T3: &str = "no target at T = 3: the default's density error is gated over its t = 5 s run";
const WHY_NOISE: &str = "its target is a ratio to the seed formulation's noise, gated by the series row";
const WHY_HEIGHT: &str =
    "no target: the seed report and issue #17 gate the front; the residual height is shown for comparison";
const WHY_IN_WALL: &str =
    "particles inside the wall layers but within the tank; the gated leak is max_outside";
const WHY_SPILLED: &str = "droplets that flew over the walls and left the bounds, taken out of the run (numerics.max_particles_out): spray, not a leak; the gated leak is max_outside";
const WHY_STABILITY: &str = "a stability row: the gate is that the run finishes, or stops with the error it names; the size of the error has no target";
const WHY_COMPARISON: &str =
    "a formulation kept for comparison, without a target (the targets are on the default)";
const WHY_CAVITY: &str = "a custom-scene example against published data (in units of the lid speed); no published tolerance for an SPH cavity at this resolution";
const WHY_WALL_PRESSURE: &str = "a custom-scene example against an experiment (Buchner 2002), in Pa with rho g H = 5886 Pa; the impact peaks scatter between repeats of such experiments (Lobovsky et al. 2014) and no published tolerance exists for SPH at H/40";
const WHY_COST: &str = "a cost row: its wall time is the number; the accuracy is gated on the other rows";
const WHY_RESOLUTION: &str = "another resolution beside the gated one, for the trend with dx";
const WHY_SWALLOWING: &str =
    "no reference: the VFSS data give the walls' contours only, not the bolus's speeds, densities or wall pressures (no manometry of this swallow)";
const WHY_ISPH: &str =
    "no ISPH target for still water beyond its pressure error (ISPH accuracy is issue #19's)";

impl Tol {
    fn passes(self, v: f64) -> bool {
        match self {
            Tol::AtMost(b) => v <= b,
            Tol::AtLeast(b) => v >= b,
            Tol::Within(t, w) => (v - t).abs() <= w,
            Tol::Report(_) | Tol::Refusal => true,
        }
    }
    fn describe(self) -> String {
        match self {
            Tol::AtMost(b) => format!("<= {b}"),
            Tol::AtLeast(b) => format!(">= {b}"),
            Tol::Within(t, w) => format!("{t} +- {w}"),
            Tol::Report(why) => format!("reported: {why}"),
            Tol::Refusal => "refused".into(),
        }
    }
}

/// One validation run: a case, its scene edits, and the metrics checked.
struct Check {
    label: &'static str,
    case: &'static str,
    sets: &'static [&'static str],
    metrics: &'static [(&'static str, Tol)],
    quick: bool,
    expect: Expect,
}

/// What a check's run must do.
#[derive(Debug, Clone, Copy)]
enum Expect {
    /// Finish; its metrics are checked.
    Finish,
    /// Finish (metrics checked), or be stopped by the stability guard for
    /// one of these quantities (the guard's names, [`DENSITY_ERROR`],
    /// [`OUTSIDE`], [`SPEED`]; reported, a pass). Any other error fails the row, a
    /// set-up error or another quantity included: a hard case must never
    /// panic, hang or go NaN silently.
    FinishOrUnstable(&'static [&'static str]),
    /// Be refused with an error containing this text.
    Refused(&'static str),
}

/// The stability guard's quantity for a density error over the limit.
const DENSITY_ERROR: &str = "density error |rho/rho0 - 1|";
/// The stability guard's quantity for a particle outside the bounds.
const OUTSIDE: &str = "position outside the domain";
/// The stability guard's quantity for a particle faster than sound.
const SPEED: &str = "speed |v|";

/// Whether `error` is the stability guard's stop for one of `quantities`.
fn unstable_for(error: &str, quantities: &[&str]) -> bool {
    error.starts_with("unstable at t = ")
        && quantities.iter().any(|q| error.contains(&format!(" has {q} = ")))
}

/// The gated and reported metrics of the swallowing runs: no particle
/// outside the walls, the enclosed area kept within 1 %; the void
/// fraction, speeds, density error and peak wall pressure (issue #22's
/// topography) reported.
const SWALLOWING_METRICS: &[(&str, Tol)] = &[
    ("max_outside_count", Tol::AtMost(0.0)),
    ("max_area_error", Tol::AtMost(0.01)),
    ("max_void_fraction", Tol::Report(WHY_SWALLOWING)),
    ("max_speed", Tol::Report(WHY_SWALLOWING)),
    ("max_mean_speed", Tol::Report(WHY_SWALLOWING)),
    ("max_density_error", Tol::Report(WHY_SWALLOWING)),
    ("wall_pressure_peak", Tol::Report(WHY_SWALLOWING)),
    ("wall_pressure_peak_time", Tol::Report(WHY_SWALLOWING)),
];

/// The default Taylor-Green vortex (transport velocity, Wendland C4 at
/// h = 1.5 dx, packed start) at three resolutions, for the refinement
/// series in [`SERIES`].
const TG_25: &str = "taylor-green 25^2, default, 1 s";
const TG_50: &str = "taylor-green 50^2, default, 1 s (issue #17 targets)";
const TG_100: &str = "taylor-green 100^2, default, 1 s (issue #17 targets)";

/// The dam break to t = 5 s: the default and the seed's formulation.
const DB5_DEFAULT: &str = "dam-break to t = 5 s, default (issue #17 targets)";
const DB5_SEED: &str = "stability: seed dam break (examples/seed-dam-break.json) to t = 5 s";

/// A comparison across checks: the ratio of `metric` between consecutive
/// `checks` (each over the one before), its row's value the largest
/// ratio, gated at `at_most`. A refinement series (coarse to fine) with
/// `at_most = 1` asks the error to fall with each refinement.
struct Series {
    label: &'static str,
    metric: &'static str,
    checks: &'static [&'static str],
    at_most: f64,
}

const SERIES: &[Series] = &[
    Series {
        label: "taylor-green default: the decay-rate error falls with each refinement, 25^2, 50^2, 100^2 (issue #17 target)",
        metric: "decay_rate_rel_error",
        checks: &[TG_25, TG_50, TG_100],
        at_most: 1.0,
    },
    Series {
        label: "dam-break to t = 5 s: the default's pressure noise over the seed formulation's (issue #17 target: 5x lower)",
        metric: "max_pressure_noise",
        checks: &[DB5_SEED, DB5_DEFAULT],
        at_most: 0.2,
    },
];

const CHECKS: &[Check] = &[
    Check {
        label: "function-1d",
        case: "function-1d",
        sets: &[],
        metrics: &[
            ("ghost_reduction_df", Tol::AtLeast(10.0)),
            ("convergence_order_f", Tol::Within(2.0, 0.15)),
            ("max_abs_error_df_ghost", Tol::Report("the gate is the ghost extension's error reduction over the one-sided sum (ghost_reduction_df); the error itself depends on the test function")),
        ],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "function-2d",
        case: "function-2d",
        sets: &[],
        metrics: &[
            ("max_abs_error_f_ghost", Tol::AtMost(0.02)),
            ("max_abs_error_grad_ghost", Tol::AtMost(0.05)),
        ],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break dx=0.03",
        case: "dam-break",
        sets: &["snapshot_every=0.1"],
        metrics: &[
            ("front_mean_rel_dev", Tol::AtMost(0.12)),
            ("height_mean_rel_dev", Tol::Report(WHY_HEIGHT)),
            ("max_density_error", Tol::Report(WHY_DENSITY_T3)),
            ("max_pressure_noise", Tol::Report(WHY_NOISE)),
            ("max_outside", Tol::AtMost(0.0)),
            ("mass_relative_change", Tol::Within(0.0, 0.0)),
        ],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "lid-driven cavity Re = 100, 50^2, t = 15 s (examples/lid-driven-cavity.json: transport velocity, summation density): u on the vertical centreline against Ghia et al. (1982)",
        case: "examples/lid-driven-cavity.json",
        sets: &[],
        metrics: &[
            ("vertical_centreline_ref_max_abs_error", Tol::Report(WHY_CAVITY)),
            ("vertical_centreline_ref_rms_error", Tol::Report(WHY_CAVITY)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        // the example's formulation before the transport velocity ran in
        // walled-in custom scenes: the free-surface flows' default terms
        label: "the same cavity under continuity density, Antuono's delta-SPH and delta-plus shifting",
        case: "examples/lid-driven-cavity.json",
        sets: &[
            "density=continuity",
            r#"density_diffusion={"name":"antuono","delta":0.1}"#,
            r#"regularisation=[{"name":"delta_plus_shifting"}]"#,
        ],
        metrics: &[
            ("vertical_centreline_ref_max_abs_error", Tol::Report(WHY_COMPARISON)),
            ("vertical_centreline_ref_rms_error", Tol::Report(WHY_COMPARISON)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "dam break against a wall, H = 0.6 m at H/40, free-slip walls (examples/dam-break-wall-pressure.json): wall pressure at sensors P1 (y = 0.156 m) and P2 (y = 0.580 m) against Buchner (2002)",
        case: "examples/dam-break-wall-pressure.json",
        sets: &["snapshot_every=1"],
        metrics: &[
            ("P1_ref_mean_abs_error", Tol::Report(WHY_WALL_PRESSURE)),
            ("P1_ref_rms_error", Tol::Report(WHY_WALL_PRESSURE)),
            ("P2_ref_mean_abs_error", Tol::Report(WHY_WALL_PRESSURE)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "still water, a triangle held under it (examples/submerged-wedge.json), wall on the lattice: worst |F - rho g A| / (rho g A) over 1 s (issue #18 target: 2 %)",
        case: "examples/submerged-wedge.json",
        sets: &["snapshot_every=1"],
        metrics: &[("wedge_force_ref_max_rel_error", Tol::AtMost(0.02))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "the same triangle with its wall along its edges (geometry.bodies.wedge.fill=conforming, fluid packed along it): worst |F - rho g A| / (rho g A) over 1 s (issue #18 target: 2 %)",
        case: "examples/submerged-wedge.json",
        sets: &["snapshot_every=1", "geometry.bodies.wedge.fill=conforming"],
        metrics: &[("wedge_force_ref_max_rel_error", Tol::AtMost(0.02))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "seed dam break (examples/seed-dam-break.json: fixed layers, no delta-SPH), T = 3",
        case: "examples/seed-dam-break.json",
        sets: &["snapshot_every=1"],
        metrics: &[
            ("front_mean_rel_dev", Tol::AtMost(0.12)),
            ("max_density_error", Tol::Report(WHY_DENSITY_T3)),
            ("max_pressure_noise", Tol::Report(WHY_NOISE)),
            ("max_outside", Tol::AtMost(0.0)),
        ],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break T = 3, fixed layers (issue #17 target)",
        case: "dam-break",
        sets: &["snapshot_every=1", "boundary=fixed_layers"],
        metrics: &[("front_mean_rel_dev", Tol::AtMost(0.12)), ("max_outside", Tol::AtMost(0.0))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break T = 3, generalized walls, free slip (issue #17 target)",
        case: "dam-break",
        sets: &["snapshot_every=1", "boundary.slip=free_slip"],
        metrics: &[("front_mean_rel_dev", Tol::AtMost(0.12)), ("max_outside", Tol::AtMost(0.0))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break T = 3, mirror ghosts, free slip (issue #17 target)",
        case: "dam-break",
        sets: &["snapshot_every=1", "boundary=ghost_free_slip"],
        metrics: &[("front_mean_rel_dev", Tol::AtMost(0.12)), ("max_outside", Tol::AtMost(0.0))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break T = 3, mirror ghosts, no slip (issue #17 target)",
        case: "dam-break",
        sets: &["snapshot_every=1", "boundary=ghost_no_slip"],
        metrics: &[("front_mean_rel_dev", Tol::AtMost(0.12)), ("max_outside", Tol::AtMost(0.0))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break T = 3, Lennard-Jones walls (issue #17 target)",
        case: "dam-break",
        sets: &["snapshot_every=1", "boundary=lennard_jones"],
        metrics: &[("front_mean_rel_dev", Tol::AtMost(0.12)), ("max_outside", Tol::AtMost(0.0))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break T = 3, summation density, clamped at rho0 (issue #17 target)",
        case: "dam-break",
        sets: &[
            "snapshot_every=1",
            "density={\"name\":\"summation\",\"free_surface\":\"clamp\"}",
            "density_diffusion=none",
        ],
        metrics: &[("front_mean_rel_dev", Tol::AtMost(0.12)), ("max_outside", Tol::AtMost(0.0))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break dx=0.015",
        case: "dam-break",
        sets: &["dx=0.015", "snapshot_every=0.1"],
        metrics: &[
            ("front_mean_rel_dev", Tol::Report(WHY_RESOLUTION)),
            ("height_mean_rel_dev", Tol::Report(WHY_HEIGHT)),
            ("max_outside", Tol::AtMost(0.0)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break-3d coarse",
        case: "dam-break-3d",
        sets: &["dx=0.125", "boundary.layers=2", "snapshot_every=0.3"],
        metrics: &[("front_mean_rel_dev", Tol::Report(WHY_RESOLUTION)), ("max_outside", Tol::AtMost(0.0))],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break-3d dx=0.0625",
        case: "dam-break-3d",
        sets: &["snapshot_every=0.2"],
        metrics: &[
            ("front_mean_rel_dev", Tol::Report("no target for the 3D front: Martin & Moyce measured a 2D column; the 3D run shows the same surge between side walls")),
            ("height_mean_rel_dev", Tol::Report(WHY_HEIGHT)),
            ("max_outside", Tol::AtMost(0.0)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "swallowing dx=3 px (1.2 mm)",
        case: "swallowing",
        sets: &["dx=0.0012", "snapshot_every=0.1"],
        metrics: SWALLOWING_METRICS,
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "swallowing isph dx=1.2 mm, shifting 2",
        case: "swallowing",
        sets: &[
            "dx=0.0012",
            "eos=isph_projection",
            "surface_threshold=0",
            "regularisation.shifting.coefficient=2",
            "snapshot_every=0.1",
        ],
        metrics: SWALLOWING_METRICS,
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        // issue #19's swallowing targets: the default ISPH scheme at the
        // case's default parameters
        label: "swallowing iisph, default parameters (issue #19 targets)",
        case: "swallowing",
        sets: &["eos=iisph", "snapshot_every=0.1"],
        metrics: &[
            ("max_outside_count", Tol::AtMost(0.0)),
            ("max_density_error", Tol::AtMost(0.05)),
            ("max_void_fraction", Tol::AtMost(0.001)),
            ("max_area_error", Tol::AtMost(0.01)),
            ("max_speed", Tol::Report(WHY_SWALLOWING)),
            ("wall_pressure_peak", Tol::Report(WHY_SWALLOWING)),
            ("pressure_iterations_mean", Tol::Report(WHY_COST)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    // issue #22: the bolus comparison (bolus::BOLUSES), under the ISPH
    // row's scheme
    Check {
        label: bolus::WATER,
        case: "swallowing",
        sets: &[
            "dx=0.0012",
            "eos=isph_projection",
            "surface_threshold=0",
            "regularisation.shifting.coefficient=2",
            "snapshot_every=0.1",
            "geometry.bolus=water",
        ],
        metrics: bolus::METRICS,
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: bolus::NECTAR,
        case: "swallowing",
        sets: &[
            "dx=0.0012",
            "eos=isph_projection",
            "surface_threshold=0",
            "regularisation.shifting.coefficient=2",
            "snapshot_every=0.1",
            "geometry.bolus=nectar_thick",
        ],
        metrics: bolus::METRICS,
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: bolus::HONEY,
        case: "swallowing",
        sets: &[
            "dx=0.0012",
            "eos=isph_projection",
            "surface_threshold=0",
            "regularisation.shifting.coefficient=2",
            "snapshot_every=0.1",
            "geometry.bolus=honey_thick",
        ],
        metrics: bolus::METRICS,
        quick: false,
        expect: Expect::Finish,
    },
    // issue #22's cost target at the case's default resolution
    Check {
        label: bolus::WATER_FINE,
        case: "swallowing",
        sets: &[
            "eos=isph_projection",
            "surface_threshold=0",
            "regularisation.shifting.coefficient=2",
            "snapshot_every=0.1",
            "geometry.bolus=water",
        ],
        metrics: bolus::METRICS,
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: bolus::HONEY_FINE,
        case: "swallowing",
        sets: &[
            "eos=isph_projection",
            "surface_threshold=0",
            "regularisation.shifting.coefficient=2",
            "snapshot_every=0.1",
            "geometry.bolus=honey_thick",
        ],
        metrics: bolus::METRICS,
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "swallowing dx=1.5 px (0.6 mm, default)",
        case: "swallowing",
        sets: &["snapshot_every=0.1"],
        metrics: SWALLOWING_METRICS,
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "swallowing dx=1.5 px (0.6 mm), generalized walls on the contour",
        case: "swallowing",
        sets: &["snapshot_every=0.1", r#"boundary={"name": "generalized_walls"}"#],
        metrics: &[
            ("max_outside_count", Tol::Report(WHY_COMPARISON)),
            ("max_area_error", Tol::Report(WHY_COMPARISON)),
            ("max_density_error", Tol::Report(WHY_COMPARISON)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "hydrostatic dx=0.05, 1 s",
        case: "hydrostatic",
        sets: &["dx=0.05", "t_end=1.0", "snapshot_every=1.0"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.05)),
            ("final_max_speed_over_sqrt_gH", Tol::AtMost(0.01)),
        ],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "hydrostatic dx=0.025, 2 s",
        case: "hydrostatic",
        sets: &["snapshot_every=1.0"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.05)),
            ("final_max_speed_over_sqrt_gH", Tol::AtMost(0.01)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "poiseuille 20 across, to 0.225 s",
        case: "poiseuille",
        sets: &["dx=5e-5", "t_end=0.23", "snapshot_every=1"],
        metrics: &[("l2_rel_error_t0.225", Tol::AtMost(0.05)), ("l2_rel_error_t0.0225", Tol::AtMost(0.05))],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "poiseuille 10 across",
        case: "poiseuille",
        sets: &["dx=1e-4", "snapshot_every=1"],
        metrics: &[("l2_rel_error_max", Tol::Report(WHY_RESOLUTION))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "poiseuille 40 across",
        case: "poiseuille",
        sets: &["snapshot_every=1"],
        metrics: &[("l2_rel_error_max", Tol::AtMost(0.05)), ("l2_rel_error_t1", Tol::AtMost(0.05))],
        quick: false,
        expect: Expect::Finish,
    },
    // issue #22: a power law against its closed-form steady profile (2 %
    // at 40 across, the issue's target) at t = 0.6 s, steady by then (the
    // 1D solve of the law is within 0.3 % of the closed form from 0.5 s),
    // and the start-up against the 1D solve at the case's profile times
    // (5 %, as the Newtonian rows)
    Check {
        label: "poiseuille power law n = 0.5 (shear-thinning), 40 across, to 0.6 s (issue #22 target)",
        case: "poiseuille",
        sets: &[
            "viscosity={\"name\": \"power_law\", \"consistency\": 4.47e-4, \"index\": 0.5, \"mu_max\": 1e-2}",
            "t_end=0.6",
            "snapshot_every=1",
        ],
        metrics: &[("l2_rel_error_power_law_steady", Tol::AtMost(0.02)), ("l2_rel_error_max", Tol::AtMost(0.05))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "poiseuille power law n = 1.5 (shear-thickening), 40 across, to 0.6 s (issue #22 target)",
        case: "poiseuille",
        sets: &[
            "viscosity={\"name\": \"power_law\", \"consistency\": 3.16e-3, \"index\": 1.5, \"mu_max\": 3e-3}",
            "t_end=0.6",
            "snapshot_every=1",
        ],
        metrics: &[("l2_rel_error_power_law_steady", Tol::AtMost(0.02)), ("l2_rel_error_max", Tol::AtMost(0.05))],
        quick: false,
        expect: Expect::Finish,
    },
    // issue #22: the implicit viscous solve at ten times the explicit
    // step limit 0.125 h^2 / nu = 7.8e-5 s, gated as the explicit row
    Check {
        label: "poiseuille 40 across, implicit viscosity at 10x the explicit step (issue #22)",
        case: "poiseuille",
        sets: &[
            "viscosity={\"name\": \"laminar\", \"nu\": 1e-6, \"solve\": \"implicit\"}",
            "dt=7.8e-4",
            "snapshot_every=1",
        ],
        metrics: &[
            ("l2_rel_error_max", Tol::AtMost(0.05)),
            ("l2_rel_error_t1", Tol::AtMost(0.05)),
            ("viscous_iterations_mean", Tol::Report(WHY_COST)),
        ],
        quick: true,
        expect: Expect::Finish,
    },
    // issue #22: Bingham plug flow (Herschel-Bulkley, n = 1, Papanastasiou
    // m = 1000 s, the plug 50 times as viscous as the yielded fluid), plug
    // 2 tau_y / (rho F) = L/2 = 20 dx wide: its width within one particle
    // spacing (the issue's target) at every output once the 1D solve of
    // the law has settled, and the start-up against that
    // solve (5 %, as the other rows)
    Check {
        label: "poiseuille Bingham plug (Herschel-Bulkley n = 1), 40 across, to 0.6 s (issue #22 target)",
        case: "poiseuille",
        sets: &[
            "viscosity={\"name\": \"herschel_bulkley\", \"yield_stress\": 5e-5, \"consistency\": 1e-3, \"index\": 1.0, \"regularisation\": 1e3, \"mu_max\": 5.1e-2}",
            "t_end=0.6",
            "snapshot_every=1",
        ],
        metrics: &[("plug_width_error_over_dx_max", Tol::AtMost(1.0)), ("l2_rel_error_max", Tol::AtMost(0.05))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "taylor-green 25^2, to 0.1 s",
        case: "taylor-green",
        sets: &["dx=0.04", "t_end=0.1", "snapshot_every=1"],
        metrics: &[("decay_rate_rel_error", Tol::AtMost(0.2))],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "taylor-green 25^2, plain, shifting A=20, 1 s",
        case: "taylor-green",
        sets: &[
            "kernel=quintic_spline",
            "h_over_dx=1",
            "perturbation=0",
            "packing_iterations=0",
            "regularisation=[]",
            "dx=0.04",
            "regularisation.shifting.coefficient=20",
            "snapshot_every=1",
        ],
        metrics: &[("decay_rate_rel_error", Tol::AtMost(0.3))],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "taylor-green 50^2, plain, shifting A=20, 1 s",
        case: "taylor-green",
        sets: &[
            "kernel=quintic_spline",
            "h_over_dx=1",
            "perturbation=0",
            "packing_iterations=0",
            "regularisation=[]",
            "regularisation.shifting.coefficient=20",
            "snapshot_every=1",
        ],
        metrics: &[("decay_rate_rel_error", Tol::Report(WHY_COMPARISON))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: TG_25,
        case: "taylor-green",
        sets: &["dx=0.04", "snapshot_every=1"],
        metrics: &[("decay_rate_rel_error", Tol::Report("the issue sets targets at 50^2 and 100^2; 25^2 enters the refinement series row")), ("final_energy_rel_error", Tol::Report("the issue sets targets at 50^2 and 100^2; 25^2 enters the refinement series row"))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: TG_50,
        case: "taylor-green",
        sets: &["snapshot_every=1"],
        metrics: &[
            ("decay_rate_rel_error", Tol::AtMost(0.02)),
            ("final_energy_rel_error", Tol::AtMost(0.01)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: TG_100,
        case: "taylor-green",
        sets: &["dx=0.01", "snapshot_every=1"],
        metrics: &[
            ("decay_rate_rel_error", Tol::AtMost(0.01)),
            ("final_energy_rel_error", Tol::AtMost(0.01)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "taylor-green Re=1000 50^2, default, 1 s (issue #17 target)",
        case: "taylor-green",
        sets: &["nu=0.001", "snapshot_every=1"],
        metrics: &[("decay_rate_rel_error", Tol::AtMost(0.05)), ("final_energy_rel_error", Tol::Report("the issue's Re = 1000 target is on the decay rate only"))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "taylor-green Re=1000 100^2, default, 1 s",
        case: "taylor-green",
        sets: &["dx=0.01", "nu=0.001", "snapshot_every=1"],
        metrics: &[
            ("decay_rate_rel_error", Tol::Report(WHY_RESOLUTION)),
            ("final_energy_rel_error", Tol::Report("the issue's Re = 1000 target is on the decay rate only")),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    // Adami et al.'s background pressure rho0 c0^2 (100 Pa at the case's
    // rho0 = 1, c0 = 10), the default before the validation chose twice
    // that (TransportVelocity::pressure): the two Reynolds numbers it
    // was chosen on
    Check {
        label: "taylor-green Re=1000 50^2, background pressure rho0 c0^2 (Adami et al.), 1 s",
        case: "taylor-green",
        sets: &[
            "nu=0.001",
            r#"regularisation=[{"name":"transport_velocity","background_pressure":100}]"#,
            "snapshot_every=1",
        ],
        metrics: &[("decay_rate_rel_error", Tol::Report(WHY_COMPARISON)), ("final_energy_rel_error", Tol::Report(WHY_COMPARISON))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "taylor-green 50^2, background pressure rho0 c0^2 (Adami et al.), 1 s",
        case: "taylor-green",
        sets: &[
            r#"regularisation=[{"name":"transport_velocity","background_pressure":100}]"#,
            "snapshot_every=1",
        ],
        metrics: &[("decay_rate_rel_error", Tol::Report(WHY_COMPARISON)), ("final_energy_rel_error", Tol::Report(WHY_COMPARISON))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "taylor-green 50^2, transport velocity from a lattice (quintic, h = dx), 1 s",
        case: "taylor-green",
        sets: &[
            "kernel=quintic_spline",
            "h_over_dx=1",
            "perturbation=0",
            "packing_iterations=0",
            "snapshot_every=1",
        ],
        metrics: &[("decay_rate_rel_error", Tol::Report(WHY_COMPARISON)), ("final_energy_rel_error", Tol::Report(WHY_COMPARISON))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "taylor-green 25^2, plain, 1 s",
        case: "taylor-green",
        sets: &[
            "kernel=quintic_spline",
            "h_over_dx=1",
            "perturbation=0",
            "packing_iterations=0",
            "regularisation=[]",
            "dx=0.04",
            "snapshot_every=1",
        ],
        metrics: &[("decay_rate_rel_error", Tol::Report(WHY_COMPARISON))],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "taylor-green 50^2, plain, 1 s",
        case: "taylor-green",
        sets: &[
            "kernel=quintic_spline",
            "h_over_dx=1",
            "perturbation=0",
            "packing_iterations=0",
            "regularisation=[]",
            "snapshot_every=1",
        ],
        metrics: &[("decay_rate_rel_error", Tol::Report(WHY_COMPARISON))],
        quick: false,
        expect: Expect::Finish,
    },
    // stability on hard cases: stable with its figures, or stopped by a
    // named error; never a panic, a hang or a silent NaN
    Check {
        label: DB5_SEED,
        case: "examples/seed-dam-break.json",
        sets: &["t_end=5", "snapshot_every=1"],
        metrics: &[
            ("max_outside", Tol::AtMost(0.0)),
            ("kinetic_energy_final_over_max", Tol::AtMost(0.1)),
            ("max_in_wall", Tol::Report(WHY_IN_WALL)),
            ("max_density_error", Tol::Report(WHY_COMPARISON)),
            ("max_pressure_noise", Tol::Report(WHY_NOISE)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "stability: column 4x taller (8 m), dx=0.05",
        case: "dam-break",
        sets: &["column_height=8", "tank_height=10", "dx=0.05", "t_end=1.5", "snapshot_every=0.5"],
        metrics: &[
            ("max_outside", Tol::AtMost(0.0)),
            ("max_in_wall", Tol::Report(WHY_IN_WALL)),
            ("max_density_error", Tol::Report(WHY_STABILITY)),
        ],
        quick: false,
        expect: Expect::FinishOrUnstable(&[DENSITY_ERROR, OUTSIDE, SPEED]),
    },
    Check {
        label: "stability: still water 10 s, dx=0.05",
        case: "hydrostatic",
        sets: &["dx=0.05", "t_end=10", "snapshot_every=5"],
        metrics: &[
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.01)),
            ("pressure_l2_rel_error", Tol::Report("a stability row at a coarse dx: the gate is the speed; the 1 % pressure target is on the default-tank rows")),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "still tank 10 s, default (generalized walls, Antuono, alpha = 0.5) (issue #17 targets)",
        case: "hydrostatic",
        sets: &["t_end=10", "snapshot_every=5"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "still tank 10 s, second shape: 2 m wide, 0.5 m deep (issue #17 targets)",
        case: "hydrostatic",
        sets: &["t_end=10", "snapshot_every=5", "tank_width=2", "water_depth=0.5", "tank_height=0.75"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "still tank 10 s, default at the dam break's alpha = 0.1",
        case: "hydrostatic",
        sets: &["t_end=10", "snapshot_every=5", "methods.viscosity.alpha=0.1"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::Report(WHY_COMPARISON)),
            ("max_speed_over_run_over_sqrt_gH", Tol::Report(WHY_COMPARISON)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "still tank 10 s, generalized walls, free slip (issue #17 targets)",
        case: "hydrostatic",
        sets: &["t_end=10", "snapshot_every=5", "boundary.slip=free_slip"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "still tank 10 s, fixed layers (issue #17 targets)",
        case: "hydrostatic",
        sets: &["t_end=10", "snapshot_every=5", "boundary=fixed_layers"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "still tank 10 s, fixed layers, second shape (issue #17 targets)",
        case: "hydrostatic",
        sets: &[
            "t_end=10",
            "snapshot_every=5",
            "boundary=fixed_layers",
            "tank_width=2",
            "water_depth=0.5",
            "tank_height=0.75",
        ],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "still tank 10 s, mirror ghosts, free slip (issue #17 targets)",
        case: "hydrostatic",
        sets: &["t_end=10", "snapshot_every=5", "boundary=ghost_free_slip"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "still tank 10 s, mirror ghosts, no slip (issue #17 targets)",
        case: "hydrostatic",
        sets: &["t_end=10", "snapshot_every=5", "boundary=ghost_no_slip"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "still tank 10 s, mirror ghosts, free slip, plain mirrored image pressure",
        case: "hydrostatic",
        sets: &["t_end=10", "snapshot_every=5", r#"boundary={"name": "ghost_free_slip", "pressure": "mirrored"}"#],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::Report(WHY_COMPARISON)),
            ("max_speed_over_run_over_sqrt_gH", Tol::Report(WHY_COMPARISON)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        // the issue's bound for these walls: at most 5 % pressure error
        label: "still tank 10 s, Lennard-Jones walls (issue #17 target)",
        case: "hydrostatic",
        sets: &["t_end=10", "snapshot_every=5", "boundary=lennard_jones"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.05)),
            ("max_speed_over_run_over_sqrt_gH", Tol::Report("the issue asks these walls for a bound on the pressure error only (stated: 5 %); their speed is shown beside it")),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: DB5_DEFAULT,
        case: "dam-break",
        sets: &["t_end=5", "snapshot_every=1"],
        metrics: &[
            ("front_mean_rel_dev", Tol::AtMost(0.12)),
            ("max_density_error", Tol::AtMost(0.03)),
            ("max_pressure_noise", Tol::Report(WHY_NOISE)),
            ("max_outside", Tol::AtMost(0.0)),
            ("kinetic_energy_final_over_max", Tol::AtMost(0.1)),
            ("max_in_wall", Tol::Report(WHY_IN_WALL)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        // the density peak is the jet tip's impact on the far wall
        // (t = 0.74 s), a water hammer of about U / c0
        label: "dam-break to t = 5 s, default at the seed's c0 = 10 sqrt(2 g H)",
        case: "dam-break",
        sets: &["t_end=5", "snapshot_every=1", "c0=62.798248383215274"],
        metrics: &[
            ("max_density_error", Tol::Report(WHY_COMPARISON)),
            ("front_mean_rel_dev", Tol::Report(WHY_COMPARISON)),
            ("max_outside", Tol::Report(WHY_COMPARISON)),
            ("max_pressure_noise", Tol::Report(WHY_COMPARISON)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "stability: dt above the CFL limit",
        case: "dam-break",
        sets: &["dt=0.01"],
        metrics: &[],
        quick: true,
        expect: Expect::Refused("time step"),
    },
    Check {
        label: "stability: taylor-green Re=1000 (tensile), plain",
        case: "taylor-green",
        sets: &[
            "kernel=quintic_spline",
            "h_over_dx=1",
            "perturbation=0",
            "packing_iterations=0",
            "regularisation=[]",
            "dx=0.04",
            "nu=0.001",
            "snapshot_every=1",
        ],
        metrics: &[("decay_rate_rel_error", Tol::Report(WHY_STABILITY)), ("final_energy_rel_error", Tol::Report(WHY_STABILITY))],
        quick: true,
        expect: Expect::FinishOrUnstable(&[DENSITY_ERROR, SPEED]),
    },
    Check {
        label: "stability: taylor-green Re=1000, plain, shifting A=20",
        case: "taylor-green",
        sets: &[
            "kernel=quintic_spline",
            "h_over_dx=1",
            "perturbation=0",
            "packing_iterations=0",
            "regularisation=[]",
            "dx=0.04",
            "nu=0.001",
            "regularisation.shifting.coefficient=20",
            "snapshot_every=1",
        ],
        metrics: &[("decay_rate_rel_error", Tol::Report(WHY_STABILITY)), ("final_energy_rel_error", Tol::Report(WHY_STABILITY))],
        quick: true,
        expect: Expect::FinishOrUnstable(&[DENSITY_ERROR, SPEED]),
    },
    Check {
        label: "isph: hydrostatic, 2 s",
        case: "hydrostatic",
        sets: &["eos=iisph", "snapshot_every=1"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.02)),
            ("max_speed_over_run_over_sqrt_gH", Tol::Report(WHY_ISPH)),
            ("final_max_speed_over_sqrt_gH", Tol::Report(WHY_ISPH)),
            ("max_density_error", Tol::Report(WHY_ISPH)),
        ],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "isph projection: hydrostatic, dt=5e-4",
        case: "hydrostatic",
        sets: &["eos=isph_projection", "dt=5e-4", "snapshot_every=1"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.02)),
            ("max_speed_over_run_over_sqrt_gH", Tol::Report(WHY_ISPH)),
            ("final_max_speed_over_sqrt_gH", Tol::Report(WHY_ISPH)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        // ISPH at alpha = 0.1, the row's setting from before the WCSPH
        // default took 0.2 for its wall impacts (the weaker viscosity is
        // the harder case for the density error)
        label: "isph dam-break dx=0.03 (T = 3), alpha = 0.1",
        case: "dam-break",
        sets: &["eos=iisph", "viscosity.alpha=0.1", "snapshot_every=1"],
        metrics: &[
            ("max_density_error", Tol::AtMost(0.01)),
            ("front_mean_rel_dev", Tol::AtMost(0.12)),
            ("height_mean_rel_dev", Tol::Report(WHY_HEIGHT)),
            ("max_outside", Tol::AtMost(0.0)),
        ],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break dx=0.03 to t = 0.5 s (wall time), WCSPH",
        case: "dam-break",
        sets: &["t_end=0.5", "snapshot_every=1"],
        metrics: &[("front_mean_rel_dev", Tol::Report(WHY_COST)), ("max_density_error", Tol::Report(WHY_COST))],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break dx=0.03 to t = 0.5 s (wall time), ISPH, alpha = 0.1",
        case: "dam-break",
        sets: &["eos=iisph", "viscosity.alpha=0.1", "t_end=0.5", "snapshot_every=1"],
        metrics: &[("front_mean_rel_dev", Tol::Report(WHY_COST)), ("max_density_error", Tol::Report(WHY_COST))],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        label: "dam-break dx=0.03 to t = 0.5 s (wall time), DFSPH",
        case: "dam-break",
        sets: &["eos=dfsph", "t_end=0.5", "snapshot_every=1"],
        metrics: &[
            ("front_mean_rel_dev", Tol::Report(WHY_COST)),
            ("max_density_error", Tol::Report(WHY_COST)),
            ("pressure_iterations_mean", Tol::Report(WHY_COST)),
        ],
        quick: true,
        expect: Expect::Finish,
    },
    Check {
        // issue #19's targets for every incompressible scheme
        label: "dfsph dam-break dx=0.03 (T = 3)",
        case: "dam-break",
        sets: &["eos=dfsph", "snapshot_every=1"],
        metrics: &[
            ("max_density_error", Tol::AtMost(0.01)),
            ("front_mean_rel_dev", Tol::AtMost(0.12)),
            ("height_mean_rel_dev", Tol::Report(WHY_HEIGHT)),
            ("max_outside", Tol::AtMost(0.0)),
            ("pressure_iterations_mean", Tol::Report(WHY_COST)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "dfsph: hydrostatic, 10 s",
        case: "hydrostatic",
        sets: &["eos=dfsph", "t_end=10", "snapshot_every=5"],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
            ("max_density_error", Tol::Report(WHY_ISPH)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        // the cubic spline's lattice sums at h = 1.3 dx are 1 % off (the
        // discrete balance of the row above sits 1.03 % below rho g (H -
        // y)); the quintic's at h = dx within 0.1 %. The projection's cold
        // start (p = 0 at the surface particles) is off by 1.9 % at the
        // first output, which the warm start carries on: this row starts
        // from the scene's hydrostatic pressure, the one after the next
        // from the projection with its extrapolated surface value
        label: "dfsph: hydrostatic, 10 s, quintic spline h = dx, hydrostatic start (issue #19 target)",
        case: "hydrostatic",
        sets: &[
            "eos=dfsph",
            "eos.cold_start=initial",
            "kernel=quintic_spline",
            "h_over_dx=1.0",
            "t_end=10",
            "snapshot_every=5",
        ],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
            ("max_density_error", Tol::Report(WHY_ISPH)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        // the projection's free-surface value put half a spacing outside
        // the surface (`surface_pressure = extrapolated`): the first solve
        // no longer reads the column low by that half layer, so each
        // scheme starts from its projection, not from the scene's pressure
        label: "iisph: hydrostatic, 10 s, quintic spline h = dx, extrapolated surface pressure (issue #19 target)",
        case: "hydrostatic",
        sets: &[
            "eos=iisph",
            "eos.surface_pressure=extrapolated",
            "kernel=quintic_spline",
            "h_over_dx=1.0",
            "t_end=10",
            "snapshot_every=5",
        ],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
            ("max_density_error", Tol::Report(WHY_ISPH)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "dfsph: hydrostatic, 10 s, quintic spline h = dx, extrapolated surface pressure, projection start (issue #19 target)",
        case: "hydrostatic",
        sets: &[
            "eos=dfsph",
            "eos.surface_pressure=extrapolated",
            "kernel=quintic_spline",
            "h_over_dx=1.0",
            "t_end=10",
            "snapshot_every=5",
        ],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
            ("max_density_error", Tol::Report(WHY_ISPH)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "isph projection: hydrostatic, 10 s, quintic spline h = dx, extrapolated surface pressure (issue #19 target)",
        case: "hydrostatic",
        sets: &[
            "eos=isph_projection",
            "eos.surface_pressure=extrapolated",
            "kernel=quintic_spline",
            "h_over_dx=1.0",
            "t_end=10",
            "snapshot_every=5",
        ],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        // the same still tank walled by mirror ghosts (issue #19: every
        // scheme with the same wall options): hydrostatic images that move
        // with their sources in the predicted velocity and the pressure
        // acceleration
        label: "iisph: hydrostatic, 10 s, mirror ghosts (free slip), quintic spline h = dx, extrapolated surface pressure (issue #19 target)",
        case: "hydrostatic",
        sets: &[
            "eos=iisph",
            "eos.surface_pressure=extrapolated",
            "boundary=ghost_free_slip",
            "kernel=quintic_spline",
            "h_over_dx=1.0",
            "t_end=10",
            "snapshot_every=5",
        ],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
            ("max_density_error", Tol::Report(WHY_ISPH)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "dfsph: hydrostatic, 10 s, mirror ghosts (free slip), quintic spline h = dx, extrapolated surface pressure (issue #19 target)",
        case: "hydrostatic",
        sets: &[
            "eos=dfsph",
            "eos.surface_pressure=extrapolated",
            "boundary=ghost_free_slip",
            "kernel=quintic_spline",
            "h_over_dx=1.0",
            "t_end=10",
            "snapshot_every=5",
        ],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
            ("max_density_error", Tol::Report(WHY_ISPH)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "isph projection: hydrostatic, 10 s, mirror ghosts (free slip), quintic spline h = dx, extrapolated surface pressure (issue #19 target)",
        case: "hydrostatic",
        sets: &[
            "eos=isph_projection",
            "eos.surface_pressure=extrapolated",
            "boundary=ghost_free_slip",
            "kernel=quintic_spline",
            "h_over_dx=1.0",
            "t_end=10",
            "snapshot_every=5",
        ],
        metrics: &[
            ("max_pressure_l2_rel_error", Tol::AtMost(0.01)),
            ("max_speed_over_run_over_sqrt_gH", Tol::AtMost(0.005)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "stability: dfsph dam-break dx=0.03, to 3 s",
        case: "dam-break",
        sets: &["eos=dfsph", "t_end=3", "snapshot_every=1"],
        metrics: &[
            ("max_density_error", Tol::Report(WHY_STABILITY)),
            ("front_mean_rel_dev", Tol::Report(WHY_STABILITY)),
            ("max_outside", Tol::AtMost(0.0)),
            ("spilled", Tol::Report(WHY_SPILLED)),
            ("pressure_iterations_mean", Tol::Report(WHY_COST)),
        ],
        quick: false,
        expect: Expect::Finish,
    },
    Check {
        label: "stability: isph taylor-green 25^2 (projection), 1 s",
        case: "taylor-green",
        sets: &[
            "kernel=quintic_spline",
            "h_over_dx=1",
            "perturbation=0",
            "packing_iterations=0",
            "regularisation=[]",
            "dx=0.04",
            "eos=isph_projection",
            "snapshot_every=1",
        ],
        metrics: &[("decay_rate_rel_error", Tol::Report(WHY_STABILITY)), ("final_energy_rel_error", Tol::Report(WHY_STABILITY))],
        quick: true,
        expect: Expect::FinishOrUnstable(&[DENSITY_ERROR, SPEED]),
    },
    Check {
        label: "stability: isph dam-break dx=0.03, to 3 s, alpha = 0.1",
        case: "dam-break",
        sets: &["eos=iisph", "viscosity.alpha=0.1", "t_end=3", "snapshot_every=1"],
        metrics: &[
            ("max_density_error", Tol::Report(WHY_STABILITY)),
            ("front_mean_rel_dev", Tol::Report(WHY_STABILITY)),
            ("height_mean_rel_dev", Tol::Report(WHY_STABILITY)),
            ("max_outside", Tol::AtMost(0.0)),
            ("spilled", Tol::Report(WHY_SPILLED)),
        ],
        quick: false,
        // a droplet over the side wall is taken out (issue #19 item 5)
        expect: Expect::Finish,
    },
    Check {
        label: "stability: isph dam-break dx=0.03, to 3 s, half-last start, alpha = 0.1",
        case: "dam-break",
        sets: &["eos=iisph", "initial_guess=half_last", "viscosity.alpha=0.1", "t_end=3", "snapshot_every=1"],
        metrics: &[
            ("max_density_error", Tol::Report(WHY_STABILITY)),
            ("front_mean_rel_dev", Tol::Report(WHY_STABILITY)),
            ("height_mean_rel_dev", Tol::Report(WHY_STABILITY)),
            ("max_outside", Tol::AtMost(0.0)),
            ("spilled", Tol::Report(WHY_SPILLED)),
        ],
        quick: false,
        // the start option, not a scheme: a blow-up is reported by name
        expect: Expect::FinishOrUnstable(&[SPEED]),
    },
    Check {
        label: "stability: isph projection dam-break dx=0.03, to 3 s, alpha = 0.1",
        case: "dam-break",
        sets: &["eos=isph_projection", "viscosity.alpha=0.1", "t_end=3", "snapshot_every=1"],
        metrics: &[("max_density_error", Tol::Report(WHY_STABILITY)), ("max_outside", Tol::AtMost(0.0))],
        quick: false,
        expect: Expect::FinishOrUnstable(&[DENSITY_ERROR, SPEED]),
    },
    Check {
        label: "stability: isph projection dam-break, Adami walls+sym+shift",
        case: "dam-break",
        sets: &[
            "eos=isph_projection",
            "walls=extrapolated",
            "pressure_gradient=symmetric",
            "regularisation.shifting.coefficient=2",
            "t_end=3",
            "snapshot_every=1",
        ],
        metrics: &[
            ("max_density_error", Tol::Report(WHY_STABILITY)),
            ("front_mean_rel_dev", Tol::Report(WHY_STABILITY)),
            ("max_outside", Tol::AtMost(0.0)),
        ],
        quick: false,
        expect: Expect::FinishOrUnstable(&[DENSITY_ERROR, SPEED]),
    },
    Check {
        label: "stability: swallowing, walls 3x faster",
        case: "swallowing",
        sets: &["dx=0.0012", "frame_rate=21", "t_end=0.0952", "snapshot_every=1"],
        metrics: &[
            ("max_outside_count", Tol::AtMost(0.0)),
            ("max_area_error", Tol::AtMost(0.01)),
            ("max_void_fraction", Tol::Report(WHY_STABILITY)),
            ("max_speed", Tol::Report(WHY_STABILITY)),
        ],
        quick: true,
        expect: Expect::FinishOrUnstable(&[DENSITY_ERROR, OUTSIDE, SPEED]),
    },
];

struct Row {
    label: String,
    metric: String,
    value: Option<f64>,
    tol: Tol,
    pass: bool,
    seconds: f64,
    dir: PathBuf,
    note: String,
}

/// The scene of a check: its case's default scene, or the scene file that
/// `case` names (a path ending in `.json`, relative to the workspace
/// root), with the check's sets applied.
fn scene_for(check: &Check) -> Result<Scene, String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(check.case);
    let mut v = if check.case.ends_with(".json") {
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?
    } else {
        serde_json::to_value(default_scene(check.case).map_err(|e| e.to_string())?)
            .map_err(|e| e.to_string())?
    };
    let sets: Vec<String> = check.sets.iter().map(|s| s.to_string()).collect();
    apply_sets(&mut v, &sets).map_err(|e| e.to_string())?;
    let mut scene = Scene::from_value(v).map_err(|e| e.to_string())?;
    if check.case.ends_with(".json") {
        scene.dir = path.parent().map(Path::to_path_buf);
    }
    Ok(scene)
}

fn slug(label: &str) -> String {
    label.chars().map(|c| if c.is_ascii_alphanumeric() || c == '.' || c == '-' { c } else { '_' }).collect()
}

/// Write `text` to `path` through a temporary file beside it and a rename,
/// so that no reader sees a half-written file.
fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, path)
}

/// The rows as `validation.json`: per row the case, metric, value,
/// tolerance, verdict, note and wall time.
fn rows_json(rows: &[Row], command: &str) -> serde_json::Value {
    let rows: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            let (kind, bound, width) = match r.tol {
                Tol::AtMost(b) => ("at_most", Some(b), None),
                Tol::AtLeast(b) => ("at_least", Some(b), None),
                Tol::Within(t, w) => ("within", Some(t), Some(w)),
                Tol::Refusal => ("refused", None, None),
                Tol::Report(_) => ("reported", None, None),
            };
            serde_json::json!({
                "case": r.label,
                "metric": r.metric,
                "value": r.value,
                "tolerance": r.tol.describe(),
                "tolerance_kind": kind,
                "reason": match r.tol { Tol::Report(why) => Some(why), _ => None },
                "bound": bound,
                "width": width,
                "verdict": verdict(r),
                "note": r.note,
                "wall_time_s": if r.seconds > 0.0 { Some(r.seconds) } else { None },
            })
        })
        .collect();
    serde_json::json!({
        "command": command,
        "checks": rows.len(),
        "failed": rows.iter().filter(|r| r["verdict"] == "FAIL").count(),
        "rows": rows,
    })
}

/// A row's verdict: pass, FAIL or reported.
fn verdict(r: &Row) -> &'static str {
    match (r.pass, r.tol) {
        (true, Tol::Report(_)) => "reported",
        (true, _) => "pass",
        (false, _) => "FAIL",
    }
}

/// Scene edits of the fuzz series in the full suite (the test suite runs
/// 2000 of another seed).
const FUZZ_CASES: u64 = 10_000;
/// Its seed.
const FUZZ_SEED: u64 = 0x5eed_0020;

/// The fuzz series (issue #20): no case panics, none runs over its
/// budget; how many ran through and how many were refused is reported.
fn fuzz_rows(out: &Path, rows: &mut Vec<Row>) {
    let dir = out.join("fuzz");
    let start = Instant::now();
    let report = sph_cases::fuzz::run_fuzz(FUZZ_SEED, FUZZ_CASES, &dir);
    let seconds = start.elapsed().as_secs_f64();
    let label = format!(
        "fuzz: {FUZZ_CASES} random scene edits over every case (seed {FUZZ_SEED:#x}, sph_cases::fuzz)"
    );
    let refused: usize = report.errors.values().sum();
    let why = "the share of edits a scene refuses depends on the generator, not on the code's quality";
    let gated = [
        ("panics", report.panics.len() as f64, Tol::AtMost(0.0), report.panics.join("; ")),
        (
            "cases over the budget (s)",
            report.overlong.len() as f64,
            Tol::AtMost(0.0),
            report.overlong.join("; "),
        ),
        ("finished", report.finished as f64, Tol::Report(why), String::new()),
        (
            "refused or stopped with a named error",
            refused as f64,
            Tol::Report(why),
            format!("{:?}", report.errors),
        ),
        (
            "longest case (s)",
            report.longest_s,
            Tol::Report("a hang shows as a case over the budget"),
            String::new(),
        ),
    ];
    for (k, (metric, value, tol, note)) in gated.into_iter().enumerate() {
        rows.push(Row {
            label: label.clone(),
            metric: metric.into(),
            value: Some(value),
            tol,
            pass: tol.passes(value),
            seconds: if k == 0 { seconds } else { 0.0 },
            dir: dir.clone(),
            note,
        });
    }
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!(
        "{:<34} {seconds:>7.1} s  {}",
        "fuzz",
        if report.panics.is_empty() && report.overlong.is_empty() { "ok" } else { "FAIL" }
    );
}

fn validate(quick: bool, out: &Path, docs: Option<&Path>) -> ExitCode {
    let mut rows = Vec::new();
    for check in CHECKS.iter().filter(|c| c.quick || !quick) {
        let dir = out.join(slug(check.label));
        let start = Instant::now();
        let outcome: Result<Summary, String> = scene_for(check).and_then(|s| {
            // a panic is a failed check, not a crashed suite
            match std::panic::catch_unwind(|| {
                run(&s, &dir, &RunOptions { overwrite: true, ..RunOptions::quiet() })
            }) {
                Ok(r) => r.map_err(|e| e.to_string()),
                Err(_) => Err("PANIC".to_string()),
            }
        });
        let seconds = start.elapsed().as_secs_f64();
        let n_rows = match check.expect {
            Expect::Refused(text) => {
                let (pass, note) = match &outcome {
                    Ok(_) => (false, "ran, but should have been refused".to_string()),
                    Err(e) => (e.contains(text) && e != "PANIC", format!("refused: {e}")),
                };
                rows.push(Row {
                    label: check.label.into(),
                    metric: format!("refused (\"{text}\")"),
                    value: None,
                    tol: Tol::Refusal,
                    pass,
                    seconds,
                    dir: dir.clone(),
                    note,
                });
                1
            }
            expect => {
                for (k, &(metric, tol)) in check.metrics.iter().enumerate() {
                    let (value, note, pass) = match &outcome {
                        Ok(s) => {
                            let v = s.metrics.get(metric).copied();
                            (v, String::new(), v.is_some_and(|v| tol.passes(v)))
                        }
                        Err(e) => {
                            let ok = match expect {
                                Expect::FinishOrUnstable(quantities) => unstable_for(e, quantities),
                                _ => false,
                            };
                            let tol_note =
                                if ok { format!("stopped with a named error: {e}") } else { e.clone() };
                            (None, tol_note, ok)
                        }
                    };
                    rows.push(Row {
                        label: check.label.into(),
                        metric: metric.into(),
                        value,
                        tol,
                        pass,
                        seconds: if k == 0 { seconds } else { 0.0 },
                        dir: dir.clone(),
                        note,
                    });
                }
                check.metrics.len()
            }
        };
        let ok = rows.iter().rev().take(n_rows).all(|r| r.pass);
        eprintln!("{:<34} {:>7.1} s  {}", check.label, seconds, if ok { "ok" } else { "FAIL" });
    }
    for series in SERIES {
        let errors: Vec<Option<f64>> = series
            .checks
            .iter()
            .map(|label| {
                rows.iter().find(|r| r.label == *label && r.metric == series.metric).and_then(|r| r.value)
            })
            .collect();
        if errors.iter().all(Option::is_none) {
            continue; // none of its runs in this suite (--quick)
        }
        let ratio = errors.windows(2).try_fold(0.0f64, |m, w| Some(m.max(w[1]? / w[0]?)));
        let note = match ratio {
            Some(_) => String::new(),
            None => "a run of the series has no value".to_string(),
        };
        let tol = Tol::AtMost(series.at_most);
        rows.push(Row {
            label: series.label.into(),
            metric: format!("max {} ratio, each over the one before", series.metric),
            value: ratio,
            tol,
            pass: ratio.is_some_and(|r| tol.passes(r)),
            seconds: 0.0,
            // the last run's folder (already listed under its own row)
            dir: out.join(slug(series.checks[series.checks.len() - 1])),
            note,
        });
    }
    if !quick {
        fuzz_rows(out, &mut rows);
    }
    let bolus_table = bolus::comparison(&mut rows, CHECKS);
    let mut table = String::new();
    let _ = writeln!(table, "| case | metric | value | tolerance | result | wall time (s) |");
    let _ = writeln!(table, "|---|---|---|---|---|---|");
    for r in &rows {
        let value = r.value.map(|v| format!("{v:.4e}")).unwrap_or_else(|| {
            if r.note.starts_with("stopped with") || r.note.starts_with("refused") {
                r.note.clone()
            } else {
                format!("error: {}", r.note)
            }
        });
        let result = verdict(r);
        let time = if r.seconds > 0.0 { format!("{:.1}", r.seconds) } else { String::new() };
        let _ = writeln!(
            table,
            "| {} | {} | {} | {} | {} | {} |",
            r.label,
            r.metric,
            value,
            r.tol.describe(),
            result,
            time
        );
    }
    println!("{table}");
    let failed = rows.iter().filter(|r| !r.pass).count();
    let command = format!("cargo xtask validate{}", if quick { " --quick" } else { "" });
    let mut report = String::new();
    let _ = writeln!(report, "# Validation report\n");
    let _ = writeln!(
        report,
        "`{command}` ({} checks, {failed} failed; machine-readable: [validation.json](validation.json)). Each case's outputs (plots, diagnostics, summary.json) are in the folder linked below.\n",
        rows.len()
    );
    report.push_str(&table);
    report.push_str(&bolus_table);
    let json = rows_json(&rows, &command);
    // the committed copy: the same table and sweeps, without the links to
    // the run folders (they live under the output folder, not in docs)
    let mut doc = report.replace(
        " Each case's outputs (plots, diagnostics, summary.json) are in the folder linked below.",
        &format!(
            " Written by `{command} --docs DIR`; the run folders with each case's plots are under `{}`.",
            out.display()
        ),
    );
    let _ = writeln!(report, "\n## Outputs\n");
    let mut seen = std::collections::BTreeSet::new();
    for r in &rows {
        if seen.insert(r.dir.clone()) {
            let rel = r.dir.strip_prefix(out).unwrap_or(&r.dir).display().to_string();
            let plots: Vec<String> = std::fs::read_dir(&r.dir)
                .map(|d| {
                    let mut v: Vec<String> = d
                        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().to_string()))
                        .filter(|n| n.ends_with(".svg"))
                        .collect();
                    v.sort();
                    v
                })
                .unwrap_or_default();
            let links: Vec<String> = plots.iter().map(|p| format!("[{p}]({rel}/{p})")).collect();
            let _ = writeln!(report, "- **{}**: {}", r.label, links.join(", "));
        }
    }
    // speed against error
    let _ = writeln!(report, "\n## Speed against error\n");
    let _ = writeln!(
        report,
        "Each formulation differs from the case's default in one choice; every run's wall time (the whole run) against its error. Failed runs are listed with their error. Data: [sweep.json](sweep.json).\n"
    );
    let sweeps: [(sweep::SweepCase, &[&str]); 2] = [
        (
            sweep::SweepCase {
                case: "dam-break",
                error_metric: "front_mean_rel_dev",
                error_label: "surge-front mean relative deviation from Martin & Moyce",
                resolutions: if quick { &[0.1, 0.08, 0.06] } else { &[0.06, 0.04, 0.03] },
                common: &["snapshot_every=10", "output.vtk=false"],
            },
            if quick {
                &["default", "wendland_c2", "rk4"]
            } else {
                &[
                    "default",
                    "quintic_spline",
                    "wendland_c2",
                    "wendland_c4",
                    "gaussian",
                    "rk4",
                    "euler",
                    "summation",
                    "summation, clamped",
                    "delta-sph 0.1",
                    "no delta-sph",
                    "fixed_layers",
                    "xsph, no shifting",
                    "iisph",
                    "dfsph",
                ]
            },
        ),
        (
            sweep::SweepCase {
                case: "poiseuille",
                error_metric: "l2_rel_error_t0.1125",
                error_label: "velocity-profile L2 relative error at t = 0.1125 s",
                resolutions: if quick {
                    &[1e-4, 6.666666666666667e-5, 5e-5]
                } else {
                    &[1e-4, 6.666666666666667e-5, 5e-5, 2.5e-5]
                },
                common: &["t_end=0.115", "snapshot_every=10", "output.vtk=false"],
            },
            if quick {
                &["default", "wendland_c2"]
            } else {
                &[
                    "default",
                    "cubic_spline",
                    "wendland_c2",
                    "wendland_c4",
                    "gaussian",
                    "rk4",
                    "euler",
                    "summation",
                    "delta-sph 0.1",
                    "delta-sph antuono",
                    "isph_projection",
                ]
            },
        ),
    ];
    let _ = writeln!(doc, "\n## Speed against error\n");
    let _ = writeln!(
        doc,
        "Each formulation differs from the case's default in one choice; every run's wall time (the whole run) against its error. Failed runs are listed with their error. Data: [sweep.json](sweep.json).\n"
    );
    let mut all_rows = Vec::new();
    let mut svgs = Vec::new();
    for (case, forms) in &sweeps {
        let rows = sweep::sweep_case(case, forms, &out.join("sweep"));
        let md = sweep::markdown(case, &rows, &command);
        report.push_str(&md);
        doc.push_str(&md);
        let svg = format!("sweep_{}.svg", case.case);
        match sweep::plot(case, &rows, &out.join(&svg)) {
            Ok(()) => {
                let _ = writeln!(report, "![{svg}]({svg})\n");
                let _ = writeln!(doc, "![{svg}]({svg})\n");
                svgs.push(svg);
            }
            Err(e) => eprintln!("warning: sweep plot: {e}"),
        }
        all_rows.extend(rows);
    }
    let sweep_json = serde_json::to_string_pretty(&all_rows).expect("serialisable");
    let json = serde_json::to_string_pretty(&json).expect("serialisable");
    let mut targets = vec![(out.to_path_buf(), report)];
    if let Some(d) = docs {
        targets.push((d.to_path_buf(), doc));
    }
    if let Some(d) = docs {
        if let Err(e) = write_atomic(&d.join("methods.md"), &sph_cases::scene::methods_markdown()) {
            eprintln!("error: cannot write {}: {e}", d.join("methods.md").display());
            return ExitCode::FAILURE;
        }
    }
    for (dir, md) in &targets {
        let written = write_atomic(&dir.join("sweep.json"), &sweep_json)
            .and_then(|_| write_atomic(&dir.join("validation.json"), &json))
            .and_then(|_| {
                for svg in &svgs {
                    if dir.as_path() != out {
                        std::fs::copy(out.join(svg), dir.join(svg))?;
                    }
                }
                Ok(())
            })
            .and_then(|_| {
                write_atomic(&dir.join(if dir.as_path() == out { "report.md" } else { "validation.md" }), md)
            });
        if let Err(e) = written {
            eprintln!("error: cannot write into {}: {e}", dir.display());
            return ExitCode::FAILURE;
        }
        eprintln!("wrote {}", dir.display());
    }
    if failed > 0 {
        eprintln!("{failed} check(s) failed");
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// One benchmark record (`bench.json`).
#[derive(serde::Serialize)]
struct BenchRecord {
    case: String,
    /// `tait` (WCSPH), `isph-cg` or `isph-cholesky` (the projection), `isph-implicit`.
    eos: String,
    dx: f64,
    particles: usize,
    threads: usize,
    steps: u64,
    seconds: f64,
    /// Over all steps, the output evaluations between them excluded.
    particle_steps_per_s: f64,
    /// From the median step time of the stretches between outputs: less
    /// moved by other load on the machine.
    particle_steps_per_s_median: f64,
    interactions_per_s: f64,
    neighbour_search_s: f64,
    density_pressure_s: f64,
    forces_s: f64,
    drift_s: f64,
    other_s: f64,
    /// Density and pressure phase per step: for ISPH the predicted velocity,
    /// assembly and solve of the pressure equation.
    pressure_s_per_step: f64,
    /// WCSPH: the rate (as `particle_steps_per_s`) of each round, in
    /// order; the record itself is the round with the median rate.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    rounds_particle_steps_per_s: Vec<f64>,
    /// WCSPH: the fastest stretch between outputs over all rounds (the
    /// machine at its least disturbed).
    #[serde(skip_serializing_if = "Option::is_none")]
    best_particle_steps_per_s: Option<f64>,
    /// WCSPH, two threads: the median over rounds of the round's two-thread
    /// rate over its one-thread rate (runs seconds apart, not minutes).
    #[serde(skip_serializing_if = "Option::is_none")]
    speedup_rounds_median: Option<f64>,
    /// WCSPH, two threads: what two threads gave a loop with no serial
    /// part, measured right after the rounds (`ceiling.rs`): register-bound
    /// and memory-streaming.
    #[serde(skip_serializing_if = "Option::is_none")]
    ceiling_compute: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ceiling_stream: Option<f64>,
}

/// Rounds of one- and two-thread runs per WCSPH size in `cargo xtask bench`.
const BENCH_ROUNDS: usize = 3;

/// Index of the median of `v` (the upper one for an even count).
fn median_index(v: &[f64]) -> usize {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    idx[v.len() / 2]
}

/// One bench run: the dam break with `extra` scene edits at `dx`, `steps`
/// steps of `dt`, on a pool of `threads` threads.
fn bench_run(
    eos: &str,
    extra: &[&str],
    dx: f64,
    dt: f64,
    steps: f64,
    threads: usize,
    dir: &Path,
) -> Result<BenchRecord, String> {
    let mut v = default_scene("dam-break")
        .map(|s| serde_json::to_value(s).expect("serialisable"))
        .map_err(|e| e.to_string())?;
    let mut sets = vec![
        format!("dx={dx}"),
        format!("t_end={}", steps * dt),
        // WCSPH: 10 stretches between outputs, whose step times give the
        // rates (outputs excluded), their median and the fastest
        format!("output_every={}", if eos == "tait" { steps * dt / 10.0 } else { steps * dt }),
        format!("snapshot_every={}", 10.0 * steps * dt),
        "output.vtk=false".to_string(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let scene = apply_sets(&mut v, &sets).and_then(|_| Scene::from_value(v)).map_err(|e| e.to_string())?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("thread pool: {e}"))?;
    let summary = pool
        .install(|| run(&scene, dir, &RunOptions { overwrite: true, ..RunOptions::quiet() }))
        .map_err(|e| e.to_string())?;
    let m = |k: &str| summary.metrics.get(k).copied().unwrap_or(f64::NAN);
    let (steps, secs, particles, pairs) =
        (m("steps"), m("time_loop_s"), m("particles"), m("neighbour_pairs"));
    let (step_mean, step_median) = (m("time_step_mean_s"), m("time_step_median_s"));
    let split = [m("time_neighbours_s"), m("time_density_pressure_s"), m("time_forces_s"), m("time_drift_s")];
    Ok(BenchRecord {
        case: "dam-break".into(),
        eos: eos.into(),
        dx,
        particles: particles as usize,
        threads,
        steps: steps as u64,
        seconds: secs,
        particle_steps_per_s: particles / step_mean,
        particle_steps_per_s_median: particles / step_median,
        interactions_per_s: pairs / step_mean,
        neighbour_search_s: split[0],
        density_pressure_s: split[1],
        forces_s: split[2],
        drift_s: split[3],
        other_s: secs - split.iter().sum::<f64>(),
        pressure_s_per_step: split[1] / steps,
        rounds_particle_steps_per_s: Vec::new(),
        best_particle_steps_per_s: Some(particles / m("time_step_min_s")).filter(|x| x.is_finite()),
        speedup_rounds_median: None,
        ceiling_compute: None,
        ceiling_stream: None,
    })
}

/// The schemes of the bench's time-to-solution table: label and scene edits.
const SCHEMES: [(&str, &[&str]); 4] = [
    ("tait (WCSPH)", &[]),
    ("iisph", &["eos=iisph"]),
    ("isph_projection", &["eos=isph_projection"]),
    ("dfsph", &["eos=dfsph"]),
];

/// Each scheme on the default dam break at each `dx`, to t = 0.5 s with the
/// scheme's own time step and the scene's outputs (no VTK), on one thread:
/// time to solution, steps, mean and max pressure iterations per solve, the
/// max density error over the run, the front error. Writes `schemes.md` and
/// `schemes.json` in `out`. A run that stops is a row with its error.
fn bench_schemes(sizes: &[f64], out: &Path) -> ExitCode {
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: thread pool: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut md = String::from(
        "| scheme | dx | particles | time to solution (s) | steps | mean dt (s) | iterations per solve (mean) | (max) | max density error | front error | stopped |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut rows = Vec::new();
    for &dx in sizes {
        for (label, sets) in SCHEMES {
            let mut v = match default_scene("dam-break") {
                Ok(s) => serde_json::to_value(s).expect("serialisable"),
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            };
            let mut all: Vec<String> = vec![
                format!("dx={dx}"),
                "t_end=0.5".into(),
                "snapshot_every=1".into(),
                "output.vtk=false".into(),
            ];
            all.extend(sets.iter().map(|s| s.to_string()));
            let scene = match apply_sets(&mut v, &all).and_then(|_| Scene::from_value(v)) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {label}: {e}");
                    return ExitCode::FAILURE;
                }
            };
            let dir = out.join(format!("schemes_{}_dx{dx}", label.split(' ').next().unwrap_or(label)));
            let start = Instant::now();
            let summary =
                pool.install(|| run(&scene, &dir, &RunOptions { overwrite: true, ..RunOptions::quiet() }));
            let secs = start.elapsed().as_secs_f64();
            let (m, stopped) = match &summary {
                Ok(s) => (s.metrics.clone(), s.error.clone().unwrap_or_default()),
                Err(e) => (Default::default(), e.to_string()),
            };
            let g = |k: &str| m.get(k).copied().unwrap_or(f64::NAN);
            let steps = g("steps");
            eprintln!("{label} dx {dx}: {secs:.2} s, {steps} steps {stopped}");
            // a direct or pointwise scheme has no iterations to count
            let iterations = |k: &str| {
                let x = g(k);
                if x.is_finite() {
                    format!("{x:.1}")
                } else {
                    "-".into()
                }
            };
            let _ = writeln!(
                md,
                "| {label} | {dx} | {} | {secs:.2} | {steps} | {:.3e} | {} | {} | {:.2} % | {:.1} % | {} |",
                g("particles"),
                g("t_reached") / steps,
                iterations("pressure_iterations_mean"),
                iterations("pressure_iterations_max"),
                100.0 * g("max_density_error"),
                100.0 * g("front_mean_rel_dev"),
                stopped
            );
            rows.push(serde_json::json!({
                "scheme": label, "dx": dx, "seconds": secs, "metrics": m, "stopped": stopped,
            }));
        }
    }
    let _ = writeln!(
        md,
        "\nOne thread, the default dam break to t = 0.5 s with each scheme's own time step and the scene's outputs \
         (VTK off): `cargo xtask bench --schemes --dx {}`. Time to solution is the whole run, set-up and outputs \
         included. Issue #19's target: the best scheme within 0.8 s at dx = 0.03, a max density error of at most \
         1 %, and every scheme faster than WCSPH.",
        sizes.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(",")
    );
    let json = serde_json::to_string_pretty(&rows).expect("serialisable");
    for (name, text) in [("schemes.md", md.as_str()), ("schemes.json", json.as_str())] {
        let path = out.join(name);
        if let Err(e) = std::fs::create_dir_all(out).and_then(|_| write_atomic(&path, text)) {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        eprintln!("wrote {}", path.display());
    }
    print!("{md}");
    ExitCode::SUCCESS
}

/// WCSPH dam break (the default formulation: Tait, cubic spline, artificial
/// viscosity, XSPH, continuity density, leapfrog, 4 fixed wall layers) at
/// each dx, with 1 and 2 threads; fluid and wall particles counted, one
/// force evaluation per step. The rates are over the stretches between
/// outputs (11 output evaluations for WCSPH, 2 for ISPH, not counted), the
/// phase split over the whole loop; no file output besides the summary.
/// The same scene with the ISPH projection (CG at every size, sparse
/// Cholesky below ~1 M particles) gives the pressure solve time per step.
fn bench(sizes: &[f64], only: &[String], out: &Path) -> ExitCode {
    let mut records = Vec::new();
    // (label, scene edits, time step of the formulation)
    let c0 = 10.0 * (2.0f64 * 9.81 * 2.0).sqrt();
    type Variant = (&'static str, &'static [&'static str], f64);
    let variants: [Variant; 4] = [
        ("tait", &[], c0),
        // ISPH: the velocity CFL with the reference speed c0 / 10
        ("isph-cg", &["eos=isph_projection", "solver=cg"], c0 / 10.0),
        ("isph-cholesky", &["eos=isph_projection", "solver=cholesky"], c0 / 10.0),
        // the implicit scheme's own cost (no projection start)
        ("isph-implicit", &["eos=iisph", "initial_guess=half_last"], c0 / 10.0),
    ];
    for &dx in sizes {
        for &(eos, extra, speed) in &variants {
            if !only.is_empty() && !only.iter().any(|o| o == eos) {
                continue;
            }
            if eos == "isph-cholesky" && dx < 0.004 {
                continue; // the factorisation's fill-in at ~1 M unknowns
            }
            let dt = 0.25 * 1.3 * dx / speed;
            // 200 WCSPH steps per run (10 ISPH), fewer for the largest
            let steps = match (eos, dx < 0.003) {
                ("tait", false) => 200.0,
                ("tait", true) => 10.0,
                (_, false) => 10.0,
                (_, true) => 4.0,
            };
            // WCSPH: rounds of a one-thread then a two-thread run; this
            // machine's speed drifts by up to 2x over minutes, less between
            // runs seconds apart
            let rounds = if eos == "tait" { BENCH_ROUNDS } else { 1 };
            let mut by_threads: [Vec<BenchRecord>; 2] = [Vec::new(), Vec::new()];
            for round in 0..rounds {
                for threads in [1usize, 2] {
                    let dir = out.join(format!("dam-break_{eos}_dx{dx}_t{threads}"));
                    match bench_run(eos, extra, dx, dt, steps, threads, &dir) {
                        Ok(rec) => {
                            eprintln!(
                                "{eos} dx {dx}: {} particles, {threads} thread(s), round {}: {:.3e} particle-steps/s, \
                                 pressure {:.3e} s/step",
                                rec.particles,
                                round + 1,
                                rec.particle_steps_per_s,
                                rec.pressure_s_per_step
                            );
                            by_threads[threads - 1].push(rec);
                        }
                        Err(e) => {
                            eprintln!("error: {eos}, dx = {dx}, {threads} threads: {e}");
                            return ExitCode::FAILURE;
                        }
                    }
                }
            }
            let ratios: Vec<f64> = by_threads[1]
                .iter()
                .zip(&by_threads[0])
                .map(|(two, one)| two.particle_steps_per_s / one.particle_steps_per_s)
                .collect();
            let mut pair = Vec::new();
            for runs in by_threads {
                let rates: Vec<f64> = runs.iter().map(|r| r.particle_steps_per_s).collect();
                let best = runs.iter().filter_map(|r| r.best_particle_steps_per_s).fold(f64::NAN, f64::max);
                let mid = median_index(&rates);
                let mut rec = runs.into_iter().nth(mid).expect("one run per round");
                if rounds > 1 {
                    rec.rounds_particle_steps_per_s = rates;
                    rec.best_particle_steps_per_s = Some(best);
                }
                pair.push(rec);
            }
            if rounds > 1 {
                let speedup = ratios[median_index(&ratios)];
                // after the runs: a burst on both cores was seen to slow the
                // SPH runs right after it
                let ceiling = match ceiling::measure(5) {
                    Ok(c) => c,
                    Err(e) => {
                        eprintln!("error: {e}");
                        return ExitCode::FAILURE;
                    }
                };
                eprintln!(
                    "{eos} dx {dx}: two threads {speedup:.2}x (median of {rounds} rounds); a loop with no serial part \
                     just after: {:.2}x compute, {:.2}x stream",
                    ceiling.compute, ceiling.stream
                );
                pair[1].speedup_rounds_median = Some(speedup);
                pair[1].ceiling_compute = Some(ceiling.compute);
                pair[1].ceiling_stream = Some(ceiling.stream);
            }
            records.extend(pair);
        }
    }
    let mut md = String::from(
        "| eos | dx | particles | threads | steps | particle-steps/s | (median stretch) | (fastest stretch) | (each round) | interactions/s | pressure s/step | neighbours | density+pressure | forces | drift | other |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in &records {
        let pct = |x: f64| format!("{:.0} %", 100.0 * x / r.seconds);
        let each: Vec<String> = r.rounds_particle_steps_per_s.iter().map(|x| format!("{x:.2e}")).collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.3e} | {:.3e} | {} | {} | {:.3e} | {:.3e} | {} | {} | {} | {} | {} |",
            r.eos,
            r.dx,
            r.particles,
            r.threads,
            r.steps,
            r.particle_steps_per_s,
            r.particle_steps_per_s_median,
            r.best_particle_steps_per_s.map(|x| format!("{x:.3e}")).unwrap_or_default(),
            each.join(", "),
            r.interactions_per_s,
            r.pressure_s_per_step,
            pct(r.neighbour_search_s),
            pct(r.density_pressure_s),
            pct(r.forces_s),
            pct(r.drift_s),
            pct(r.other_s)
        );
    }
    // Targets of issue 21: at least 3x SPlisHSPlasH's WCSPH particle-steps/s
    // at about 25 k particles on one thread and on two (the peer runs in its
    // own script), a two-thread speed-up of at least 0.9 of the machine's
    // own ceiling measured in this run, and the cost per particle-step at
    // 1 M within 1.3x of that at 25 k.
    let find =
        |pred: &dyn Fn(&BenchRecord) -> bool| records.iter().filter(|r| r.eos == "tait").find(|r| pred(r));
    let _ = writeln!(
        md,
        "\nWCSPH rows: the round with the median rate of {BENCH_ROUNDS} rounds (a one-thread run, then a two-thread \
         run); the fastest stretch between outputs over all rounds beside it.\n\nTargets (issue 21):\n\n\
         - 3x SPlisHSPlasH's WCSPH on one and on two threads: not measured here; \
         `python3 xtask/peer/splishsplash_ratio.py --dx 0.01 --threads N` runs both codes interleaved \
         (`--set density_diffusion=none --set 'regularisation=[]'` compares the same kind of step: \
         the peer's WCSPH has neither term)"
    );
    if let Some(small) = find(&|r| r.threads == 1 && (15_000..40_000).contains(&r.particles)) {
        let _ = writeln!(
            md,
            "- one thread at {} particles: {:.3e} particle-steps/s (median round){}",
            small.particles,
            small.particle_steps_per_s,
            small.best_particle_steps_per_s.map_or(String::new(), |b| format!(", fastest stretch {b:.3e}"))
        );
        if let Some(two) = find(&|r| r.threads == 2 && r.particles == small.particles) {
            if let (Some(sp), Some(c), Some(st)) =
                (two.speedup_rounds_median, two.ceiling_compute, two.ceiling_stream)
            {
                // the ceiling: the better of the two loops with no serial part
                let ceiling = c.max(st);
                let _ = writeln!(
                    md,
                    "- two threads: {sp:.2}x (median over rounds); just after, a loop with no serial part gave \
                     {c:.2}x (registers) and {st:.2}x (memory stream): {:.2} of the ceiling {ceiling:.2}x \
                     against 0.9: {}",
                    sp / ceiling,
                    if sp >= 0.9 * ceiling { "met" } else { "missed" }
                );
            }
        }
        if let Some(big) = find(&|r| r.threads == 1 && r.particles >= 500_000) {
            let c = small.particle_steps_per_s / big.particle_steps_per_s;
            let _ = writeln!(
                md,
                "- cost per particle-step at {} particles: {c:.2}x that at {} against 1.3x: {}",
                big.particles,
                small.particles,
                if c <= 1.3 { "met" } else { "missed" }
            );
        }
    }
    println!("{md}");
    let json = serde_json::to_string_pretty(&records).expect("records serialise");
    if let Err(e) = std::fs::create_dir_all(out)
        .and_then(|_| std::fs::write(out.join("bench.json"), json))
        .and_then(|_| std::fs::write(out.join("bench.md"), &md))
    {
        eprintln!("error: cannot write into {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    eprintln!("wrote {} and bench.md", out.join("bench.json").display());
    ExitCode::SUCCESS
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("validate") => {
            let mut quick = false;
            let mut out = PathBuf::from("target/validation");
            let mut docs = None;
            let mut it = args[1..].iter();
            while let Some(a) = it.next() {
                match a.as_str() {
                    "--quick" => quick = true,
                    "--out" => match it.next() {
                        Some(d) => out = PathBuf::from(d),
                        None => {
                            eprintln!("error: --out needs a folder");
                            return ExitCode::from(2);
                        }
                    },
                    "--docs" => match it.next() {
                        Some(d) => docs = Some(PathBuf::from(d)),
                        None => {
                            eprintln!("error: --docs needs a folder");
                            return ExitCode::from(2);
                        }
                    },
                    other => {
                        eprintln!(
                            "error: unknown option `{other}` (validate [--quick] [--out DIR] [--docs DIR])"
                        );
                        return ExitCode::from(2);
                    }
                }
            }
            validate(quick, &out, docs.as_deref())
        }
        Some("docs") => {
            let out = match args.get(1).map(String::as_str) {
                None => PathBuf::from("docs"),
                Some("--out") if args.len() == 3 => PathBuf::from(&args[2]),
                Some(other) => {
                    eprintln!("error: unknown option `{other}` (docs [--out DIR])");
                    return ExitCode::from(2);
                }
            };
            let path = out.join("methods.md");
            match write_atomic(&path, &sph_cases::scene::methods_markdown()) {
                Ok(()) => {
                    eprintln!("wrote {}", path.display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: cannot write {}: {e}", path.display());
                    ExitCode::FAILURE
                }
            }
        }
        Some("bench") => {
            let mut out = PathBuf::from("target/bench");
            let mut sizes: Vec<f64> = vec![0.01, 0.005, 0.0015];
            let mut only: Vec<String> = Vec::new();
            let schemes = args[1..].iter().any(|a| a == "--schemes");
            if schemes {
                sizes = vec![0.03];
            }
            let mut it = args[1..].iter().filter(|a| *a != "--schemes");
            while let Some(a) = it.next() {
                match (a.as_str(), it.next()) {
                    ("--out", Some(d)) => out = PathBuf::from(d),
                    ("--eos", Some(list)) => {
                        only = list.split(',').map(|x| x.trim().to_string()).collect();
                        let known = ["tait", "isph-cg", "isph-cholesky", "isph-implicit"];
                        if let Some(bad) = only.iter().find(|o| !known.contains(&o.as_str())) {
                            eprintln!(
                                "error: --eos: unknown variant `{bad}` (one or more of {})",
                                known.join(",")
                            );
                            return ExitCode::from(2);
                        }
                    }
                    ("--dx", Some(list)) => {
                        match list
                            .split(',')
                            .map(|x| x.trim().parse::<f64>())
                            .collect::<Result<Vec<f64>, _>>()
                        {
                            Ok(v) if !v.is_empty() && v.iter().all(|d| *d > 0.0) => sizes = v,
                            _ => {
                                eprintln!("error: --dx takes a comma-separated list of positive spacings, got `{list}`");
                                return ExitCode::from(2);
                            }
                        }
                    }
                    _ => {
                        eprintln!("usage: cargo xtask bench [--out DIR] [--dx 0.01,0.005,0.0015] [--eos tait,isph-cg,isph-cholesky,isph-implicit] | bench --schemes [--out DIR] [--dx 0.03,0.01]");
                        return ExitCode::from(2);
                    }
                }
            }
            if schemes && !only.is_empty() {
                eprintln!(
                    "error: --eos picks rows of the WCSPH/ISPH bench; --schemes runs every scheme (drop one)"
                );
                return ExitCode::from(2);
            }
            if schemes {
                bench_schemes(&sizes, &out)
            } else {
                bench(&sizes, &only, &out)
            }
        }
        _ => {
            eprintln!("usage: cargo xtask validate [--quick] [--out DIR] [--docs DIR] | docs [--out DIR] | bench [--out DIR] [--dx LIST]");
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hard_row_accepts_only_the_guard_stops_it_names() {
        let density = "unstable at t = 0.373087 s (step 363): particle 226 has density error |rho/rho0 - 1| = 0.2014 (compressed, limit 0.2)";
        let outside =
            "unstable at t = 2.9 s (step 3894): particle 197 has position outside the domain = [-0.15, 4.0]";
        let nan = "unstable at t = 0.1 s (step 3): particle 1 has velocity = [NaN, 0.0]";
        assert!(unstable_for(density, &[DENSITY_ERROR]));
        assert!(!unstable_for(density, &[OUTSIDE]));
        assert!(unstable_for(outside, &[DENSITY_ERROR, OUTSIDE]));
        assert!(!unstable_for(nan, &[DENSITY_ERROR, OUTSIDE]));
        assert!(!unstable_for("invalid parameter `numerics.dx` = -1: must be > 0", &[DENSITY_ERROR]));
        assert!(!unstable_for("PANIC", &[DENSITY_ERROR, OUTSIDE]));
    }
}
