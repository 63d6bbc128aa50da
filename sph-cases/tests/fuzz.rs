//! The scene fuzz test (issue #20): random edits of every case's default
//! scene from a fixed seed; every case ends within its budget, refused
//! with a named error or run through, and none panics. `cargo xtask
//! validate` runs a longer series of another seed.

use sph_cases::fuzz::{run_fuzz, CASE_BUDGET_S};

/// The cases the test suite runs (`SPH_FUZZ_CASES` overrides).
const CASES: u64 = 2000;
/// The series' seed (`SPH_FUZZ_SEED` overrides).
const SEED: u64 = 20_261_215;

#[test]
fn fuzzed_scenes_end_without_a_panic_or_a_hang() {
    let n = std::env::var("SPH_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(CASES);
    // another series, e.g. the full validate's (0x5eed0020 = 1592590368)
    let seed = std::env::var("SPH_FUZZ_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(SEED);
    let dir = std::env::temp_dir().join(format!("sph-fuzz-{}", std::process::id()));
    let report = run_fuzz(seed, n, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    println!("{report:#?}");
    assert_eq!(report.cases as u64, n);
    assert!(report.panics.is_empty(), "{} panics:\n{}", report.panics.len(), report.panics.join("\n"));
    assert!(report.overlong.is_empty(), "over {CASE_BUDGET_S} s:\n{}", report.overlong.join("\n"));
    // a series that refuses everything, or runs everything, tests little
    let refused: usize = report.errors.values().sum();
    assert!(report.finished > n as usize / 10 && refused > n as usize / 10, "{report:#?}");
}
