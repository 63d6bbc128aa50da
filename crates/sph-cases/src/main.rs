//! `sph`: run the workbench's cases from the command line.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use sph_cases::cases::{run_case, CASES, DEFAULT_CASE};

/// SPH workbench: run cases, write CSV/JSON/SVG results.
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
    /// Run a case and write its outputs.
    Run {
        /// Case name (see `sph list`).
        case: String,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (case, out) = match cli.command {
        Some(Command::List) => {
            println!("cases:");
            for c in CASES {
                println!("  {:<14} {}", c.name, c.description);
            }
            println!("kernels: {}", sph_kernels::KERNEL_NAMES.join(", "));
            return ExitCode::SUCCESS;
        }
        Some(Command::Run { case, out }) => (case, out),
        None => (DEFAULT_CASE.to_string(), PathBuf::from("out")),
    };
    match run_case(&case, &out) {
        Ok(summary) => {
            println!("{case}: {:.2} s", summary.wall_time_s);
            for (k, v) in &summary.metrics {
                println!("  {k:<28} {v:.6e}");
            }
            println!("wrote in {}:", out.display());
            for f in &summary.files {
                println!("  {}", out.join(f).display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
