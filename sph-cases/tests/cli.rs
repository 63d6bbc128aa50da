//! The `sph` binary: its messages after a failed run, its output folders
//! (one run per folder, by the manifest) and what a signal or a kill
//! leaves behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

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
        // the folder holds a summary.json with no manifest: the rule of
        // one run per folder refuses it without this
        "--overwrite",
    ]);
    assert!(!ok);
    assert!(err.contains("free surface") && err.contains("last good state"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn files(dir: &Path) -> Vec<String> {
    let mut f: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    f.sort();
    f
}

/// A rerun into the same folder leaves only its own files: the earlier
/// run's snapshots that it does not write again are removed. A file
/// changed after its run wrote it makes the next run refuse, naming the
/// folder and --overwrite, and --overwrite replaces it.
#[test]
fn one_run_per_output_folder() {
    let dir = tempdir("rerun");
    let d = dir.to_str().unwrap();
    let run = |sets: &[&str], extra: &[&str]| {
        let mut args = vec!["run", "hydrostatic", "--quiet", "--csv-snapshots", "--out", d];
        for s in sets {
            args.extend(["--set", s]);
        }
        args.extend(extra);
        sph(&args)
    };
    let (ok, err) = run(&["dx=0.05", "t_end=0.2", "snapshot_every=0.02"], &[]);
    assert!(ok, "{err}");
    let long = files(&dir);
    assert!(long.iter().filter(|f| f.ends_with(".vtu")).count() >= 10, "{long:?}");
    let (ok, err) = run(&["dx=0.05", "t_end=0.02", "snapshot_every=0.02"], &[]);
    assert!(ok, "{err}");
    let short = files(&dir);
    assert_eq!(short.iter().filter(|f| f.ends_with(".vtu")).count(), 2, "{short:?}");
    assert_eq!(short.iter().filter(|f| f.starts_with("snapshot_") && f.ends_with(".csv")).count(), 2);
    // every file there is listed in the manifest (or is the manifest)
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let listed: Vec<&str> =
        manifest["files"].as_array().unwrap().iter().map(|e| e["name"].as_str().unwrap()).collect();
    for f in &short {
        assert!(
            f == "manifest.json" || listed.contains(&f.as_str()),
            "{f} is not in the manifest {listed:?}"
        );
    }
    // a hand edit stops the next run
    std::fs::write(dir.join("diagnostics.csv"), "edited\n").unwrap();
    let (ok, err) = run(&["dx=0.05", "t_end=0.02"], &[]);
    assert!(!ok);
    assert!(err.contains(d) && err.contains("diagnostics.csv") && err.contains("--overwrite"), "{err}");
    assert_eq!(std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap(), "edited\n");
    let (ok, err) = run(&["dx=0.05", "t_end=0.02"], &["--overwrite"]);
    assert!(ok, "{err}");
    assert!(std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap().starts_with("step,time"));
    // a run never writes into a keyframe folder (it may read from there)
    let frames = tempdir("frames");
    let f = frames.to_str().unwrap();
    let (ok, err) = sph(&["swallowing-frames", f]);
    assert!(ok, "{err}");
    std::fs::write(frames.join("frame1.csv"), "edited").unwrap();
    let (ok, err) = sph(&["swallowing-frames", f]);
    assert!(!ok && err.contains("frame1.csv") && err.contains("--overwrite"), "{err}");
    assert_eq!(std::fs::read_to_string(frames.join("frame1.csv")).unwrap(), "edited");
    let (ok, err) = sph(&["run", "hydrostatic", "--quiet", "--out", f]);
    assert!(!ok && err.contains("swallowing-frames"), "{err}");
    std::fs::remove_dir_all(&frames).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Start `sph run ARGS --quiet --out DIR` in the background, silent.
fn spawn_run(args: &[&str], dir: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_sph"))
        .arg("run")
        .args(args)
        .args(["--quiet", "--out"])
        .arg(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Start a run of about a minute, wait until it has written `rows`
/// diagnostics rows, and send it `signal` (`-TERM`, `-INT`, `-KILL`).
fn signalled_run(name: &str, signal: &str, rows: usize) -> (PathBuf, Option<i32>) {
    let dir = tempdir(name);
    let mut child = spawn_run(&["dam-break", "--set", "t_end=20", "--set", "output_every=0.001"], &dir);
    let start = Instant::now();
    let diagnostics = dir.join("diagnostics.csv");
    while std::fs::read_to_string(&diagnostics).map(|s| s.lines().count()).unwrap_or(0) < rows + 1 {
        assert!(start.elapsed() < Duration::from_secs(120), "no {rows} diagnostics rows after 2 minutes");
        std::thread::sleep(Duration::from_millis(20));
    }
    let ok = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap().success();
    assert!(ok, "kill {signal}");
    let status = child.wait().unwrap();
    (dir, status.code())
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Every diagnostics row is whole: as many cells as the header, each a
/// number; returns the number of rows.
fn complete_rows(dir: &Path) -> usize {
    let text = std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    let mut lines = text.lines();
    let width = lines.next().unwrap().split(',').count();
    let mut n = 0;
    for l in lines {
        let cells: Vec<&str> = l.split(',').collect();
        assert_eq!(cells.len(), width, "a cut row: {l}");
        assert!(cells.iter().all(|c| c.parse::<f64>().is_ok()), "{l}");
        n += 1;
    }
    assert!(text.ends_with('\n'));
    n
}

/// SIGTERM and SIGINT end a run after its current step: exit status 143
/// and 130, a last snapshot, the diagnostics up to there, and a summary
/// with status `interrupted` and the case's metrics.
#[test]
fn a_signal_ends_the_run_with_its_outputs() {
    for (signal, code) in [("-TERM", 143), ("-INT", 130)] {
        let (dir, status) = signalled_run(&format!("sig{code}"), signal, 5);
        assert_eq!(status, Some(code), "{signal}");
        let s = summary(&dir);
        assert_eq!(s["status"], "interrupted", "{s}");
        assert!(s["error"].as_str().unwrap().contains(if code == 143 { "SIGTERM" } else { "SIGINT" }), "{s}");
        assert!(s["metrics"]["max_density_error"].is_number(), "{s}");
        let rows = complete_rows(&dir);
        assert!(rows >= 5, "{rows} rows");
        assert!(dir.join("checkpoint.bin").exists(), "no checkpoint at the signal");
        let t_last = s["metrics"]["t_reached"].as_f64().unwrap();
        let pvd = std::fs::read_to_string(dir.join("snapshot.pvd")).unwrap();
        assert!(pvd.contains(&format!("timestep=\"{t_last:e}\"")), "no snapshot at t = {t_last}: {pvd}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// A kill -9 leaves a readable diagnostics.csv (every row whole) and a
/// summary that says the run did not finish.
#[test]
fn a_killed_run_leaves_its_diagnostics_and_a_running_summary() {
    let (dir, status) = signalled_run("kill9", "-KILL", 20);
    assert_eq!(status, None, "killed by a signal");
    assert!(complete_rows(&dir) >= 20);
    assert_eq!(summary(&dir)["status"], "running");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A signal in set-up (which does not step, so cannot ask for it between
/// steps) ends the process at once, with the signal's status, before any
/// step or diagnostics row.
#[test]
fn a_signal_in_set_up_ends_the_process_at_once() {
    let dir = tempdir("setup-signal");
    // 300 k particles: seconds of set-up after the folder is claimed
    let mut child = spawn_run(&["dam-break-3d", "--set", "dx=0.015"], &dir);
    let start = Instant::now();
    while !dir.join("manifest.json").exists() {
        assert!(start.elapsed() < Duration::from_secs(60), "no manifest after a minute");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143), "{status:?}");
    assert!(!dir.join("diagnostics.csv").exists(), "it went on into the time loop");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The final snapshot's file, as the index lists it last.
fn last_snapshot(dir: &Path) -> Vec<u8> {
    let pvd = std::fs::read_to_string(dir.join("snapshot.pvd")).unwrap();
    let name = pvd.rsplit("file=\"").next().unwrap().split('"').next().unwrap().to_string();
    std::fs::read(dir.join(name)).unwrap()
}

fn same_outputs(a: &Path, b: &Path) {
    for f in ["diagnostics.csv", "snapshot.pvd"] {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{f} differs");
    }
    assert!(last_snapshot(a) == last_snapshot(b), "the final snapshot differs");
}

/// A run killed (-9) at a step drawn at random and resumed gives the same
/// diagnostics.csv, snapshot index and final snapshot, byte for byte, as
/// the run left alone. A checkpoint of another scene is refused.
#[test]
fn a_killed_run_resumes_to_the_same_bytes() {
    let args = ["dam-break", "--set", "t_end=0.3", "--set", "snapshot_every=0.02"];
    let whole = tempdir("resume-whole");
    assert!(spawn_run(&args, &whole).wait().unwrap().success());
    let rows = complete_rows(&whole);
    // a row past the first checkpoint (t = 0.02 s, row 5) and before the end
    let kill_at = 6 + (std::process::id() as usize * 7919) % (rows - 10);
    let cut = tempdir("resume-cut");
    let mut child = spawn_run(&args, &cut);
    let start = Instant::now();
    while std::fs::read_to_string(cut.join("diagnostics.csv")).map(|s| s.lines().count()).unwrap_or(0)
        <= kill_at
    {
        assert!(start.elapsed() < Duration::from_secs(120));
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let left = complete_rows(&cut);
    assert!(left < rows, "killed after the end ({left} of {rows} rows)");
    let mut resume: Vec<&str> = args.to_vec();
    resume.push("--resume");
    let status = spawn_run(&resume, &cut).wait().unwrap();
    assert!(status.success(), "resume failed: {status:?}");
    same_outputs(&whole, &cut);
    assert_eq!(summary(&cut)["status"], "finished");
    // another scene's checkpoint
    let (ok, err) = sph(&[
        "run",
        "dam-break",
        "--set",
        "t_end=0.4",
        "--resume",
        "--quiet",
        "--out",
        cut.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("another scene") && err.contains("t_end"), "{err}");
    std::fs::remove_dir_all(&whole).unwrap();
    std::fs::remove_dir_all(&cut).unwrap();
}

/// What a case's observer carries is in the checkpoint: Taylor-Green's
/// energy ratio is over the first row's energy, and a run resumed from its
/// last checkpoint writes the same rows after it.
#[test]
fn a_resumed_run_keeps_the_observers_state() {
    let args = ["taylor-green", "--set", "dx=0.04", "--set", "t_end=0.2", "--set", "snapshot_every=0.05"];
    let a = tempdir("tg-a");
    let b = tempdir("tg-b");
    assert!(spawn_run(&args, &a).wait().unwrap().success());
    assert!(spawn_run(&args, &b).wait().unwrap().success());
    let mut resume: Vec<&str> = args.to_vec();
    resume.push("--resume");
    assert!(spawn_run(&resume, &b).wait().unwrap().success());
    same_outputs(&a, &b);
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}
