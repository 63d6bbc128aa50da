//! The `sph` binary's messages after a failed run.

use std::path::PathBuf;
use std::process::Command;

fn tempdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sph-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sph(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sph")).args(args).output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// A run refused before it starts leaves no outputs, and a `summary.json`
/// left in the folder by an earlier run is not announced as this run's; a
/// run stopped by its pressure solver writes one and says so.
#[test]
fn only_a_summary_written_by_this_run_is_announced() {
    let dir = tempdir("old-summary");
    let old = dir.join("summary.json");
    std::fs::write(&old, "{\"case\": \"an earlier run\"}").unwrap();
    let d = dir.to_str().unwrap();
    let (ok, err) = sph(&["run", "dam-break", "--quiet", "--set", "dx=-1", "--out", d]);
    assert!(!ok);
    assert!(err.contains("numerics.dx"), "{err}");
    assert!(!err.contains("last good state"), "{err}");
    assert_eq!(std::fs::read_to_string(&old).unwrap(), "{\"case\": \"an earlier run\"}");
    let (ok, err) = sph(&[
        "run",
        "dam-break",
        "--quiet",
        "--set",
        "dx=0.1",
        "--set",
        "t_end=0.1",
        "--set",
        "eos=iisph",
        "--set",
        "walls=extrapolated",
        "--set",
        "surface_threshold=0",
        "--out",
        d,
    ]);
    assert!(!ok);
    assert!(err.contains("free surface") && err.contains("last good state"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
