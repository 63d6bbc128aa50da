//! `cargo xtask ...`: project automation (validation suite and benchmarks
//! arrive with their issue; for now it only says so).

use std::process::ExitCode;

fn main() -> ExitCode {
    let cmd = std::env::args().nth(1).unwrap_or_default();
    eprintln!("xtask: `{cmd}` is not implemented yet (validate and bench come with the validation issue)");
    ExitCode::from(2)
}
