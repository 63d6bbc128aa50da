//! Scene fuzzing: random edits of every case's default scene, the way
//! `--set` makes them (method and boundary choices, their parameters,
//! numerics and geometry, extreme but finite values, wrong types), each
//! run in-process to its end. Every one must end, within a time budget,
//! either refused with a named error or run through; a panic or an
//! overlong case is a failure. The same seed gives the same cases.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use serde_json::Value;
use sph_core::registry::{MethodSpec, ParamKind};
use sph_core::SphError;

use crate::cases::{default_scene, run, CASES};
use crate::runner::RunOptions;
use crate::scene::{apply_sets, family, Scene, FAMILIES};

/// A small, seedable generator (SplitMix64, Steele, Lea & Flood 2014).
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `0..n`.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }

    /// One of `items`.
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// Values that probe the ends of every range and the parser: extreme but
/// finite numbers, zero and negatives, and other JSON types.
const EXTREMES: &[&str] = &[
    "0", "-1", "-0.5", "1e-300", "1e300", "-1e300", "1e-12", "1e12", "1e-6", "1e6", "0.5", "2", "7", "1e30",
    "\"text\"", "null", "true", "[]", "{}", "[1, 2]",
];

/// How long one fuzz case may take before it counts as a hang (s). A case
/// is capped at a few hundred steps of a coarse scene: seconds at most.
pub const CASE_BUDGET_S: f64 = 60.0;

/// The end time each case is capped at (s), so a case runs some steps
/// and not a whole scene.
fn t_cap(case: &str) -> f64 {
    match case {
        "poiseuille" | "taylor-green" => 0.02,
        _ => 2e-3,
    }
}

/// A number near `x`: `x` times 10 to a power in `[lo, hi]`.
fn scaled(rng: &mut Rng, x: f64, lo: f64, hi: f64) -> String {
    format!("{:e}", x * 10f64.powf(lo + (hi - lo) * rng.uniform()))
}

/// A value for a method parameter: mostly inside its range, sometimes at
/// or past its ends, sometimes an extreme.
fn param_value(rng: &mut Rng, kind: &ParamKind) -> String {
    match (kind, rng.below(4)) {
        (_, 0) => rng.pick(EXTREMES).to_string(),
        (ParamKind::Number { lo, hi }, 1) => format!("{:e}", if rng.uniform() < 0.5 { *lo } else { *hi }),
        (ParamKind::Number { lo, hi }, _) => {
            let (lo, hi) = (lo.max(-1e6), hi.min(1e6));
            format!("{:e}", lo + (hi - lo) * rng.uniform())
        }
        (ParamKind::Integer { lo, hi }, _) => {
            let hi = (*hi).min(lo + 1000);
            format!("{}", lo + rng.below((hi - lo + 1) as usize) as u64)
        }
        (ParamKind::Choice(names), _) => format!("\"{}\"", rng.pick(names)),
    }
}

/// A method of a family as a JSON value: its name, with some of its
/// parameters set.
fn method_value(rng: &mut Rng, m: &MethodSpec) -> String {
    let mut fields = vec![format!("\"name\": \"{}\"", m.name)];
    for p in m.params {
        if rng.uniform() < 0.5 {
            fields.push(format!("\"{}\": {}", p.name, param_value(rng, &p.kind)));
        }
    }
    format!("{{{}}}", fields.join(", "))
}

/// One random edit of `scene` (its default, as JSON), as `key=value`.
fn edit(rng: &mut Rng, scene: &Value) -> String {
    match rng.below(10) {
        // numerics, near their defaults or extreme
        0..=2 => {
            let fields = [
                "dx",
                "h_over_dx",
                "rho0",
                "c0",
                "gravity",
                "t_end",
                "dt",
                "output_every",
                "snapshot_every",
                "max_density_error",
                "neighbour_skin",
                "max_steps",
            ];
            let f = *rng.pick(&fields);
            let default = scene["numerics"][f].as_f64();
            let value = match (default, rng.below(3)) {
                (_, 0) | (None, _) => rng.pick(EXTREMES).to_string(),
                // dx coarser more often than finer, so that a case stays small
                (Some(x), _) if f == "dx" => scaled(rng, x, -0.1, 0.7),
                (Some(x), _) => scaled(rng, x, -1.0, 1.0),
            };
            format!("numerics.{f}={value}")
        }
        // a method by name, with random parameters, or a name that is not one
        3..=5 => {
            let f = *rng.pick(FAMILIES);
            let methods = family(f).unwrap_or_default();
            if f == "regularisation" {
                let mut list = Vec::new();
                for m in &methods {
                    if rng.uniform() < 0.4 {
                        list.push(method_value(rng, m));
                    }
                }
                return format!("methods.regularisation=[{}]", list.join(", "));
            }
            if methods.is_empty() || rng.uniform() < 0.05 {
                return format!("methods.{f}=no_such_method");
            }
            let m = rng.pick(&methods);
            if rng.uniform() < 0.3 {
                format!("methods.{f}={}", m.name)
            } else {
                format!("methods.{f}={}", method_value(rng, m))
            }
        }
        // a geometry field
        6..=7 => {
            let Some(g) = scene["geometry"].as_object().filter(|g| !g.is_empty()) else {
                return format!("numerics.t_end={}", rng.pick(EXTREMES));
            };
            let keys: Vec<&String> = g.keys().collect();
            let k = *rng.pick(&keys);
            // up to twice as large: a case stays small (a scene ten times
            // larger is a legitimate run of minutes, not a hang)
            let value = match (g[k].as_f64(), rng.below(3)) {
                (Some(x), 1 | 2) => scaled(rng, x, -1.0, 0.3),
                _ => rng.pick(EXTREMES).to_string(),
            };
            format!("geometry.{k}={value}")
        }
        // a field or section that does not exist, or a bad type
        8 => rng
            .pick(&["numerics.no_such=1", "methods=[]", "geometry=7", "output.vtk=3", "case=\"dam-break\""])
            .to_string(),
        // the pressure gradient, or output choices
        _ => match rng.below(3) {
            0 => format!(
                "methods.pressure_gradient={}",
                rng.pick(&["null", "symmetric", "difference", "\"x\""])
            ),
            1 => "output.csv_snapshots=true".to_string(),
            _ => format!("numerics.max_density_error={}", rng.pick(&["1e-9", "1", "0.05"])),
        },
    }
}

/// The fuzz case number `index` of the series `seed`: a case name and its
/// edits. Case names are drawn evenly; the swallowing and Taylor-Green
/// cases, whose set-up alone takes a third of a second, are given a
/// coarser `dx` first.
pub fn fuzz_case(seed: u64, index: u64) -> (String, Vec<String>) {
    let mut rng = Rng::new(seed ^ index.wrapping_mul(0xd134_2543_de82_ef95));
    let case = rng.pick(CASES).name.to_string();
    let scene =
        serde_json::to_value(default_scene(&case).expect("a built-in case")).expect("scenes serialise");
    let mut sets = Vec::new();
    // the cases whose set-up dominates (the keyframe pipeline, the packing
    // of the start) begin from a coarser spacing
    match case.as_str() {
        "swallowing" => sets.push("numerics.dx=0.0015".to_string()),
        "taylor-green" => sets.push("numerics.dx=0.04".to_string()),
        _ => {}
    }
    for _ in 0..1 + rng.below(4) {
        sets.push(edit(&mut rng, &scene));
    }
    (case, sets)
}

/// What became of a fuzz series.
#[derive(Debug, Default)]
pub struct FuzzReport {
    /// Cases run.
    pub cases: usize,
    /// Cases that ran to their end.
    pub finished: usize,
    /// Cases refused or stopped, by the kind of error.
    pub errors: BTreeMap<&'static str, usize>,
    /// Cases that panicked: `case, sets, message`.
    pub panics: Vec<String>,
    /// Cases over [`CASE_BUDGET_S`]: `case, sets, seconds`.
    pub overlong: Vec<String>,
    /// The longest case (s).
    pub longest_s: f64,
    /// The ten longest cases: seconds, `case, sets`.
    pub slowest: Vec<(f64, String)>,
    /// Seconds spent, by case name.
    pub seconds_by_case: BTreeMap<String, f64>,
}

fn kind(e: &SphError) -> &'static str {
    match e {
        SphError::InvalidParameter { .. } => "invalid parameter",
        SphError::InvalidGeometry(_) => "invalid geometry",
        SphError::TimeStepTooLarge { .. } => "time step too large",
        SphError::Unstable { .. } => "unstable",
        SphError::SolverFailed { .. } => "solver failed",
        SphError::Interrupted { .. } => "interrupted",
        SphError::Io { .. } => "i/o",
    }
}

/// Run cases `0..n` of series `seed` in `dir` (one sub-folder at a time,
/// removed after). Each scene is capped to a short run first: its end
/// time at a few milliseconds of the case, at most 400 steps (a longer
/// run is refused before it starts), no VTK.
pub fn run_fuzz(seed: u64, n: u64, dir: &Path) -> FuzzReport {
    let mut report = FuzzReport::default();
    // the panics are collected into the report; the default hook would
    // print each with a backtrace note
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    for index in 0..n {
        let (case, sets) = fuzz_case(seed, index);
        let out = dir.join(format!("case{index}"));
        let start = Instant::now();
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> sph_core::Result<()> {
            let mut value = serde_json::to_value(default_scene(&case)?).expect("scenes serialise");
            value["output"]["vtk"] = Value::Bool(false);
            apply_sets(&mut value, &sets)?;
            if let Some(t) = value["numerics"]["t_end"].as_f64() {
                value["numerics"]["t_end"] = Value::from(t.min(t_cap(&case)));
            }
            if let Some(m) = value["numerics"]["max_steps"].as_u64() {
                value["numerics"]["max_steps"] = Value::from(m.min(400));
            }
            let scene = Scene::from_value(value)?;
            run(&scene, &out, &RunOptions::quiet()).map(|_| ())
        }));
        let secs = start.elapsed().as_secs_f64();
        let _ = std::fs::remove_dir_all(&out);
        report.cases += 1;
        report.longest_s = report.longest_s.max(secs);
        let label = format!("case {index}: {case} {}", sets.join(" "));
        *report.seconds_by_case.entry(case.clone()).or_default() += secs;
        report.slowest.push((secs, label.clone()));
        report.slowest.sort_by(|a, b| b.0.total_cmp(&a.0));
        report.slowest.truncate(10);
        match outcome {
            Ok(Ok(())) => report.finished += 1,
            Ok(Err(e)) => *report.errors.entry(kind(&e)).or_default() += 1,
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                report.panics.push(format!("{label}: {msg}"));
            }
        }
        if secs > CASE_BUDGET_S {
            report.overlong.push(format!("{label}: {secs:.1} s"));
        }
    }
    std::panic::set_hook(hook);
    report
}
