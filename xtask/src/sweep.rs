//! Speed against error: sweep formulations and resolutions of a case,
//! record each run's wall time and error against its reference, and mark
//! the Pareto front (the runs no other run beats on both).

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use sph_cases::cases::{default_scene, run};
use sph_cases::plot::{Figure, Scale, Series};
use sph_cases::runner::RunOptions;
use sph_cases::scene::{apply_sets, Scene};

/// A formulation: a name and its scene edits.
pub struct Formulation {
    pub name: &'static str,
    pub sets: &'static [&'static str],
}

/// The formulations swept (each differs from the case's default in one
/// choice).
pub const FORMULATIONS: &[Formulation] = &[
    Formulation { name: "default", sets: &[] },
    Formulation { name: "quintic_spline", sets: &["kernel=quintic_spline"] },
    Formulation { name: "wendland_c2", sets: &["kernel=wendland_c2"] },
    Formulation { name: "wendland_c4", sets: &["kernel=wendland_c4"] },
    Formulation { name: "gaussian", sets: &["kernel=gaussian"] },
    Formulation { name: "cubic_spline", sets: &["kernel=cubic_spline"] },
    Formulation { name: "rk4", sets: &["integrator=rk4"] },
    Formulation { name: "euler", sets: &["integrator=euler"] },
    // summation has no continuity equation to diffuse
    Formulation { name: "summation", sets: &["density=summation", "density_diffusion=none"] },
    Formulation {
        name: "summation, clamped",
        sets: &["density={\"name\":\"summation\",\"free_surface\":\"clamp\"}", "density_diffusion=none"],
    },
    Formulation { name: "continuity", sets: &["density=continuity"] },
    Formulation { name: "delta-sph 0.1", sets: &["density_diffusion=molteni_colagrossi"] },
    Formulation { name: "delta-sph antuono", sets: &["density_diffusion=antuono"] },
    Formulation { name: "no delta-sph", sets: &["density_diffusion=none"] },
    Formulation { name: "fixed_layers", sets: &["boundary=fixed_layers"] },
    Formulation {
        name: "xsph, no shifting",
        sets: &["methods.regularisation.delta_plus_shifting=null", "methods.regularisation.xsph.epsilon=0.5"],
    },
    Formulation { name: "iisph", sets: &["eos=iisph"] },
    Formulation { name: "dfsph", sets: &["eos=dfsph"] },
    Formulation { name: "isph_projection", sets: &["eos=isph_projection"] },
];

/// One swept case: which metric is the error, the resolutions, and the
/// scene edits common to all runs.
pub struct SweepCase {
    pub case: &'static str,
    pub error_metric: &'static str,
    pub error_label: &'static str,
    pub resolutions: &'static [f64],
    pub common: &'static [&'static str],
}

/// One run of the sweep.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SweepRow {
    pub case: String,
    pub formulation: String,
    pub dx: f64,
    pub particles: f64,
    pub wall_time_s: f64,
    pub error: Option<f64>,
    pub failure: Option<String>,
    pub pareto: bool,
}

/// Run the sweep of `case` over `formulations` (names from
/// [`FORMULATIONS`]), writing each run under `out`.
pub fn sweep_case(c: &SweepCase, formulations: &[&str], out: &Path) -> Vec<SweepRow> {
    let mut rows = Vec::new();
    for f in FORMULATIONS.iter().filter(|f| formulations.contains(&f.name)) {
        for &dx in c.resolutions {
            let start = Instant::now();
            let dir = out.join(format!("{}_{}_dx{dx}", c.case, f.name.replace(' ', "_")));
            let mut sets: Vec<String> = c.common.iter().map(|s| s.to_string()).collect();
            sets.push(format!("dx={dx}"));
            sets.extend(f.sets.iter().map(|s| s.to_string()));
            let outcome = default_scene(c.case)
                .map_err(|e| e.to_string())
                .and_then(|s| serde_json::to_value(s).map_err(|e| e.to_string()))
                .and_then(|mut v| {
                    apply_sets(&mut v, &sets).map_err(|e| e.to_string())?;
                    Scene::from_value(v).map_err(|e| e.to_string())
                })
                .and_then(|s| {
                    match std::panic::catch_unwind(|| {
                        run(&s, &dir, &RunOptions { overwrite: true, ..RunOptions::quiet() })
                    }) {
                        Ok(r) => r.map_err(|e| e.to_string()),
                        Err(_) => Err("PANIC".into()),
                    }
                });
            let wall = start.elapsed().as_secs_f64();
            let (error, failure, particles) = match &outcome {
                Ok(s) => (
                    s.metrics.get(c.error_metric).copied(),
                    None,
                    s.metrics.get("particles").copied().unwrap_or(f64::NAN),
                ),
                Err(e) => (None, Some(e.clone()), f64::NAN),
            };
            eprintln!(
                "  sweep {} {:<16} dx={dx:<8} {:>7.1} s  {}",
                c.case,
                f.name,
                wall,
                error.map(|e| format!("{e:.4}")).unwrap_or_else(|| "failed".into())
            );
            rows.push(SweepRow {
                case: c.case.into(),
                formulation: f.name.into(),
                dx,
                particles,
                wall_time_s: wall,
                error,
                failure,
                pareto: false,
            });
        }
    }
    mark_pareto(&mut rows);
    rows
}

/// Mark the runs on the Pareto front of (wall time, error): sorted by time,
/// each run whose error is below that of every faster run.
pub fn mark_pareto(rows: &mut [SweepRow]) {
    let mut idx: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].error.is_some()).collect();
    idx.sort_by(|&a, &b| rows[a].wall_time_s.total_cmp(&rows[b].wall_time_s));
    let mut best = f64::INFINITY;
    for i in idx {
        let e = rows[i].error.expect("filtered");
        if e < best {
            best = e;
            rows[i].pareto = true;
        }
    }
}

/// Markdown for one case: every run, then the front read as "the fastest
/// formulation reaching each error level".
pub fn markdown(c: &SweepCase, rows: &[SweepRow], command: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "### {} ({})\n", c.case, c.error_label);
    let _ = writeln!(s, "`{command}`; wall time of the whole run on this machine (2 cores).\n");
    let _ = writeln!(s, "| formulation | dx | particles | wall time (s) | error | Pareto |");
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for r in rows {
        let err = match (&r.error, &r.failure) {
            (Some(e), _) => format!("{:.2} %", 100.0 * e),
            (None, Some(f)) => format!("failed: {}", f.replace('|', "/")),
            (None, None) => "no metric".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {} | {} |",
            r.formulation,
            r.dx,
            if r.particles.is_finite() { format!("{}", r.particles) } else { "-".into() },
            r.wall_time_s,
            err,
            if r.pareto { "**yes**" } else { "" }
        );
    }
    let mut front: Vec<&SweepRow> = rows.iter().filter(|r| r.pareto).collect();
    front.sort_by(|a, b| b.error.unwrap_or(0.0).total_cmp(&a.error.unwrap_or(0.0)));
    let _ = writeln!(s, "\nBest formulation at each error level (the Pareto front):\n");
    for r in front {
        let _ = writeln!(
            s,
            "- error <= {:.2} %: **{}** at dx = {} ({:.2} s)",
            100.0 * r.error.unwrap_or(f64::NAN),
            r.formulation,
            r.dx,
            r.wall_time_s
        );
    }
    s.push('\n');
    s
}

/// Error against wall time, log-log, one series per formulation and the
/// front as a line.
pub fn plot(c: &SweepCase, rows: &[SweepRow], path: &Path) -> Result<(), String> {
    let mut fig = Figure::new(
        &format!("{}: error against wall time (Pareto front as a line)", c.case),
        "wall time (s)",
        c.error_label,
    );
    fig.x_scale = Scale::Log;
    fig.y_scale = Scale::Log;
    let mut names: Vec<&str> = rows.iter().map(|r| r.formulation.as_str()).collect();
    names.dedup();
    for name in names {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.formulation == name)
            .filter_map(|r| r.error.filter(|e| *e > 0.0).map(|e| (r.wall_time_s, e)))
            .collect();
        if !pts.is_empty() {
            fig = fig.with(Series::points(name, pts));
        }
    }
    let mut front: Vec<(f64, f64)> =
        rows.iter().filter(|r| r.pareto).filter_map(|r| r.error.map(|e| (r.wall_time_s, e))).collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    if front.is_empty() {
        return Ok(());
    }
    fig = fig.with(Series::line("Pareto front", front));
    fig.write(path).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, e: Option<f64>) -> SweepRow {
        SweepRow {
            case: "c".into(),
            formulation: "f".into(),
            dx: 1.0,
            particles: 1.0,
            wall_time_s: t,
            error: e,
            failure: None,
            pareto: false,
        }
    }

    #[test]
    fn the_front_keeps_runs_no_other_beats_on_both() {
        let mut rows = vec![
            row(1.0, Some(0.3)),
            row(2.0, Some(0.4)),
            row(3.0, Some(0.1)),
            row(0.5, None),
            row(4.0, Some(0.1)),
        ];
        mark_pareto(&mut rows);
        let front: Vec<bool> = rows.iter().map(|r| r.pareto).collect();
        assert_eq!(front, vec![true, false, true, false, false]);
    }
}
