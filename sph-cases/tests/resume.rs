//! Checkpoint and resume across formulations: a run resumed from its last
//! checkpoint writes the same diagnostics and final snapshot, byte for
//! byte, as a run left alone, whatever the scheme carries between steps
//! (the leapfrog's stored evaluation, the neighbour lists, IISPH's last
//! pressure, the observers' state). The kill-and-resume test of the
//! binary is in `cli.rs`.

use std::path::{Path, PathBuf};

use sph_cases::cases::{default_scene, run};
use sph_cases::runner::RunOptions;
use sph_cases::scene::{apply_sets, Scene};

fn tempdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sph-resume-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn scene(case: &str, sets: &[&str]) -> Scene {
    let mut v = serde_json::to_value(default_scene(case).unwrap()).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    apply_sets(&mut v, &sets).unwrap();
    Scene::from_value(v).unwrap()
}

fn bytes(dir: &Path, f: &str) -> Vec<u8> {
    std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"))
}

/// A column on a floor with open sides (the scene of `custom.rs`'s
/// particles-out test).
const SPILL: &str = r#"geometry={"dimension": 2, "fluid": [{"shape": {"box": {"lo": [0, 0], "hi": [0.2, 0.2]}}}],
    "bodies": [{"name": "floor", "shape": {"box": {"lo": [-0.1, -0.04], "hi": [0.4, 0]}}}]}"#;

#[test]
fn every_scheme_resumes_to_the_same_bytes() {
    let cases: &[(&str, &[&str])] = &[
        ("dam-break", &["eos={\"name\": \"iisph\", \"initial_guess\": \"last\"}", "t_end=0.1"]),
        ("dam-break", &["eos=dfsph", "t_end=0.1"]),
        ("dam-break", &["eos=iisph", "t_end=0.1"]),
        ("dam-break", &["eos=isph_projection", "t_end=0.1"]),
        ("dam-break", &["eos={\"name\": \"isph_projection\", \"solver\": \"cg\"}", "t_end=0.05"]),
        ("dam-break", &["eos={\"name\": \"iisph\", \"solver\": \"cg\"}", "t_end=0.05"]),
        ("dam-break", &["integrator=rk4", "boundary=ghost_no_slip", "t_end=0.06"]),
        ("hydrostatic", &["boundary=lennard_jones", "dx=0.05", "t_end=0.2"]),
        ("poiseuille", &["t_end=0.05"]),
        // a checkpoint within the last steps, which share the time left
        // and so are shorter than the run's dt: the resumed run must
        // redo the last evaluation with the step's own dt (an
        // incompressible scheme's pressure, and through it the transport
        // velocity's, depend on it)
        (
            "poiseuille",
            &[
                "eos=dfsph",
                "regularisation=[{\"name\": \"transport_velocity\"}]",
                "t_end=0.04995",
                "output_every=0.0001",
                "numerics.checkpoint_every=0.0497",
            ],
        ),
        ("swallowing", &["dx=0.0012", "t_end=0.02"]),
        // fluid that spills off a floor and leaves the bounds from 0.37 s
        // on, before and after the last checkpoint (0.5 s): the density
        // references of the particles that stay must survive the removal
        // (the last removal before it is some steps earlier: one in the
        // step just before would leave the old code's rebuilt references
        // equal in both runs)
        ("custom", &[SPILL, "eos=dfsph", "dx=0.01", "t_end=0.625", "output_every=0.01"]),
    ];
    for (k, (case, sets)) in cases.iter().enumerate() {
        let mut sets = sets.to_vec();
        sets.push("output.vtk=true");
        let s = scene(case, &sets);
        // snapshots, and so checkpoints, five times a run
        let mut s = s;
        s.numerics.snapshot_every = s.numerics.t_end / 5.0;
        let (a, b) = (tempdir(&format!("a{k}")), tempdir(&format!("b{k}")));
        run(&s, &a, &RunOptions::quiet()).unwrap_or_else(|e| panic!("{case} {sets:?}: {e}"));
        run(&s, &b, &RunOptions::quiet()).unwrap();
        let before = bytes(&b, "diagnostics.csv");
        run(&s, &b, &RunOptions { resume: true, ..RunOptions::quiet() }).unwrap();
        let label = format!("{case} {sets:?}");
        assert!(bytes(&a, "diagnostics.csv") == bytes(&b, "diagnostics.csv"), "{label}: diagnostics differ");
        if *case == "custom" {
            let out = String::from_utf8(bytes(&a, "particles_out.csv")).unwrap();
            let times: Vec<f64> =
                out.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
            let last = s.numerics.t_end - s.numerics.snapshot_every;
            assert!(times.iter().any(|&t| t < last) && times.iter().any(|&t| t > last), "{label}: {times:?}");
            assert!(bytes(&a, "particles_out.csv") == bytes(&b, "particles_out.csv"), "{label}");
        }
        assert!(before == bytes(&b, "diagnostics.csv"), "{label}");
        assert!(bytes(&a, "snapshot.pvd") == bytes(&b, "snapshot.pvd"), "{label}: index differs");
        let pvd = String::from_utf8(bytes(&a, "snapshot.pvd")).unwrap();
        let last = pvd.rsplit("file=\"").next().unwrap().split('"').next().unwrap().to_string();
        assert!(bytes(&a, &last) == bytes(&b, &last), "{label}: final snapshot differs");
        if *case == "swallowing" {
            assert!(
                bytes(&a, "wall_pressure.csv") == bytes(&b, "wall_pressure.csv"),
                "{label}: wall pressures differ"
            );
        }
        std::fs::remove_dir_all(&a).unwrap();
        std::fs::remove_dir_all(&b).unwrap();
    }
}

/// The function cases have no time loop: --resume is refused for them.
#[test]
fn a_case_without_a_time_loop_refuses_to_resume() {
    let dir = tempdir("fun");
    let e = run(&scene("function-1d", &[]), &dir, &RunOptions { resume: true, ..RunOptions::quiet() })
        .unwrap_err()
        .to_string();
    assert!(e.contains("--resume") && e.contains("no time loop"), "{e}");
}

/// An output evaluates nothing that the next step reads: under the
/// iterative schemes, whose last pressure is the next step's warm start,
/// the final state is the same bytes with outputs every step or four
/// times as rarely (the same snapshots, so the same checkpoints).
#[test]
fn outputs_do_not_change_the_trajectory() {
    for eos in ["eos=dfsph", "eos={\"name\": \"iisph\", \"initial_guess\": \"last\"}"] {
        let mut finals = Vec::new();
        for (k, every) in [0.0025, 0.01].into_iter().enumerate() {
            let mut s = scene("dam-break", &[eos, "t_end=0.06", "output.vtk=true"]);
            s.numerics.output_every = every;
            s.numerics.snapshot_every = 0.03;
            let dir = tempdir(&format!("out{k}"));
            run(&s, &dir, &RunOptions::quiet()).unwrap_or_else(|e| panic!("{eos}: {e}"));
            let pvd = String::from_utf8(bytes(&dir, "snapshot.pvd")).unwrap();
            let last = pvd.rsplit("file=\"").next().unwrap().split('"').next().unwrap().to_string();
            finals.push(bytes(&dir, &last));
            std::fs::remove_dir_all(&dir).unwrap();
        }
        assert!(finals[0] == finals[1], "{eos}: the final snapshot depends on the output interval");
    }
}

/// A checkpoint changes nothing in the run that writes it: it saves what
/// the next step reads (the integrator's stored rate, the neighbour lists'
/// reference, the drift's shift) instead of making the run forget it. So
/// the final state is the same bytes with a checkpoint at every fifth of
/// the run or none before the end (the snapshot interval sets them).
#[test]
fn checkpoints_do_not_change_the_trajectory() {
    let cases: &[(&str, &[&str])] = &[
        ("dam-break", &["t_end=0.06"]),
        ("dam-break", &["eos=dfsph", "t_end=0.1"]),
        ("dam-break", &["eos={\"name\": \"iisph\", \"initial_guess\": \"last\"}", "t_end=0.1"]),
        ("hydrostatic", &["boundary=ghost_no_slip", "dx=0.05", "t_end=0.2"]),
    ];
    for (case, sets) in cases {
        let mut sets = sets.to_vec();
        sets.push("output.vtk=true");
        let mut finals = Vec::new();
        for (k, parts) in [5.0, 1.0].into_iter().enumerate() {
            let mut s = scene(case, &sets);
            s.numerics.snapshot_every = s.numerics.t_end / parts;
            let dir = tempdir(&format!("ck{k}"));
            run(&s, &dir, &RunOptions::quiet()).unwrap_or_else(|e| panic!("{case} {sets:?}: {e}"));
            let pvd = String::from_utf8(bytes(&dir, "snapshot.pvd")).unwrap();
            let last = pvd.rsplit("file=\"").next().unwrap().split('"').next().unwrap().to_string();
            let csv = String::from_utf8(bytes(&dir, "diagnostics.csv")).unwrap();
            let last_row = csv.lines().last().unwrap().to_string();
            finals.push((bytes(&dir, &last), last_row));
            std::fs::remove_dir_all(&dir).unwrap();
        }
        assert!(finals[0].1 == finals[1].1, "{case} {sets:?}: the last row depends on the checkpoints");
        assert!(finals[0].0 == finals[1].0, "{case} {sets:?}: the final snapshot depends on the checkpoints");
    }
}
