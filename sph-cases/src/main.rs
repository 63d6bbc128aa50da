//! `sph`: run the workbench's cases from the command line.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use sph_cases::cases::{default_scene, run, CASES, DEFAULT_CASE};
use sph_cases::runner::{RunOptions, StopSignal};
use sph_cases::scene::{apply_sets, Scene};
use sph_core::{Result, SphError};

/// SPH workbench: run cases and scene files, write VTK/CSV/JSON/SVG results.
#[derive(Parser, Debug)]
#[command(name = "sph", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List the built-in cases and the method names.
    List,
    /// Print the full default scene of a case (save it, edit it, run it).
    Show {
        /// Case name.
        case: String,
        /// Print the case as the custom scene of its preset (same fluid,
        /// walls and numbers; add bodies and probes to it).
        #[arg(long)]
        as_custom: bool,
    },
    /// Print every scene field with its default, unit, allowed values and
    /// meaning, then the methods and their parameters.
    Schema {
        /// Only this case's geometry [default: every case].
        case: Option<String>,
    },
    /// Run a case or a scene file and write its outputs.
    Run {
        /// Case name (see `sph list`) or path to a scene .json file.
        case: String,
        /// Output folder [default: out/CASE].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Change a scene field: `--set dx=0.015 --set methods.kernel=wendland_c2`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Also write snapshot_NNNNN.csv files.
        #[arg(long)]
        csv_snapshots: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Replace the outputs in --out even where a file was changed after
        /// its run wrote it, or no manifest.json says which run wrote them.
        #[arg(long)]
        overwrite: bool,
        /// Go on from the checkpoint in --out, written by an earlier run of
        /// the same scene (and the same --set edits) that was interrupted.
        #[arg(long)]
        resume: bool,
    },
    /// Write the swallowing case's built-in keyframes (the real first frame
    /// and the SYNTHETIC follow-on frames) as contour CSVs, with a scene
    /// that names them: edit or replace the frames and run that scene.
    SwallowingFrames {
        /// Folder to write into.
        #[arg(default_value = "out/swallowing-frames")]
        dir: PathBuf,
        /// Replace frames in DIR even where one was edited after it was written.
        #[arg(long)]
        overwrite: bool,
    },
}

fn load(case: &str, sets: &[String]) -> Result<Scene> {
    let path = std::path::Path::new(case);
    if case.ends_with(".json") || path.is_file() {
        Scene::from_file(path, sets)
    } else {
        let mut value = serde_json::to_value(default_scene(case)?).expect("scenes serialise");
        apply_sets(&mut value, sets)?;
        Scene::from_value(value)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let command = cli.command.unwrap_or(Command::Run {
        case: DEFAULT_CASE.to_string(),
        out: None,
        sets: Vec::new(),
        csv_snapshots: false,
        quiet: false,
        overwrite: false,
        resume: false,
    });
    // the stop request of a run, for its exit status
    let mut signal: Option<StopSignal> = None;
    let result = match command {
        Command::List => {
            println!("cases:");
            for c in CASES {
                println!("  {:<14} {}", c.name, c.description);
            }
            println!();
            print!("{}", sph_cases::scene::describe_methods());
            Ok(())
        }
        Command::SwallowingFrames { dir, overwrite } => {
            sph_cases::swallowing::write_builtin_frames(&dir, overwrite).map(|files| {
                for f in files {
                    println!("{}", dir.join(f).display());
                }
                println!("run with: sph run {}", dir.join("swallowing.json").display());
            })
        }
        Command::Schema { case } => sph_cases::schema::describe(case.as_deref()).map(|t| print!("{t}")),
        Command::Show { case, as_custom } => default_scene(&case)
            .and_then(|s| if as_custom { sph_cases::cases::as_custom(&s) } else { Ok(s) })
            .map(|s| println!("{}", s.filled().to_json())),
        Command::Run { case, out, sets, csv_snapshots, quiet, overwrite, resume } => (|| {
            let mut scene = load(&case, &sets)?;
            if csv_snapshots {
                scene.output.csv_snapshots = true;
            }
            let out = out.unwrap_or_else(|| PathBuf::from("out").join(&scene.case));
            // Run on a worker of the global pool (RAYON_NUM_THREADS threads),
            // so that the parallel loops of a step start from a worker and
            // do not each hand their work across threads and wait.
            let summary_path = out.join("summary.json");
            // a summary.json left by an earlier run must not be taken for this one's
            let modified = || std::fs::metadata(&summary_path).and_then(|m| m.modified()).ok();
            let before = modified();
            let stop = StopSignal::install()?;
            signal.get_or_insert(stop.clone());
            let outcome = rayon::scope(|_| {
                run(
                    &scene,
                    &out,
                    &RunOptions { quiet, stop: Some(stop), overwrite, resume, after_step: None },
                )
            });
            if let Ok(s) = &outcome {
                println!("{}: {:.2} s", s.case, s.wall_time_s);
                for (k, v) in &s.metrics {
                    println!("  {k:<32} {v:.6e}");
                }
                println!("wrote in {}:", out.display());
                let shown: Vec<&String> = s.files.iter().filter(|f| !f.starts_with("snapshot_")).collect();
                for f in &shown {
                    println!("  {}", out.join(f).display());
                }
                let snaps = s.files.len() - shown.len();
                if snaps > 0 {
                    println!(
                        "  and {snaps} snapshot files (open {} in ParaView)",
                        out.join("snapshot.pvd").display()
                    );
                }
            } else if modified().is_some_and(|t| Some(t) != before) {
                eprintln!("outputs up to the last good state are in {}", out.display());
            }
            outcome.map(|_| ())
        })(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e @ SphError::Interrupted { .. }) => {
            eprintln!("{e}");
            let sig = signal.and_then(|s| s.requested()).unwrap_or(2);
            ExitCode::from(StopSignal::exit_status(sig))
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
