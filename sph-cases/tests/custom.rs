//! Scenes described by their file alone (`"case": "custom"`): region
//! fill, probes, body forces, the shipped examples and the errors of bad
//! scene files.

use std::path::{Path, PathBuf};

use serde_json::{json, Value};
use sph_cases::cases::custom::{initial_fluid, probe_weights};
use sph_cases::cases::{default_scene, run};
use sph_cases::runner::RunOptions;
use sph_cases::scene::Scene;
use sph_core::Vector;

fn scene(v: Value) -> Scene {
    Scene::from_value(v).unwrap()
}

fn with_geometry(geometry: Value) -> Scene {
    let mut v = serde_json::to_value(default_scene("custom").unwrap()).unwrap();
    v["geometry"] = geometry;
    scene(v)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sph-custom-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap()).collect()).collect();
    (header, rows)
}

fn column(t: &(Vec<String>, Vec<Vec<f64>>), name: &str) -> Vec<f64> {
    let k = t.0.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"));
    t.1.iter().map(|r| r[k]).collect()
}

/// Region fill: the particle count times dx^2 against the area, within
/// one row of particles along the outline (perimeter times dx).
#[test]
fn regions_fill_to_their_area_within_one_particle_row() {
    let dx = 0.025;
    let cases = [
        // a triangle: area 0.5, perimeter 2 + sqrt 2
        (json!({"polygon": [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]}), 0.5, 2.0 + 2f64.sqrt()),
        // a box less a square hole: 0.8 x 0.6 - 0.2 x 0.2
        (
            json!({"difference": [{"box": {"lo": [0.0, 0.0], "hi": [0.8, 0.6]}},
                                  {"box": {"lo": [0.3, 0.2], "hi": [0.5, 0.4]}}]}),
            0.48 - 0.04,
            2.8 + 0.8,
        ),
        // two overlapping boxes: 0.5 x 0.5 twice less the 0.25 x 0.25 overlap
        (
            json!({"union": [{"box": {"lo": [0.0, 0.0], "hi": [0.5, 0.5]}},
                             {"box": {"lo": [0.25, 0.25], "hi": [0.75, 0.75]}}]}),
            0.5 - 0.0625,
            3.0,
        ),
    ];
    for (shape, area, perimeter) in cases {
        let s = with_geometry(json!({
            "dimension": 2,
            "fluid": [{"shape": shape.clone()}],
            "bodies": [{"name": "tank", "shape": {"tank": {"lo": [-0.5, -0.5], "hi": [1.5, 1.5]}}}]
        }));
        let (pts, removed) = initial_fluid(&s).unwrap();
        let filled = pts.len() as f64 * dx * dx;
        assert_eq!(removed, 0, "{shape}");
        assert!((filled - area).abs() <= perimeter * dx, "{shape}: {filled} against {area}");
    }
}

/// Fluid in a solid body is removed and counted: a box obstacle 0.2 x 0.1
/// on the lattice takes out 8 x 4 particles.
#[test]
fn fluid_inside_a_body_is_removed_and_counted() {
    let s = with_geometry(json!({
        "dimension": 2,
        "fluid": [{"shape": {"box": {"lo": [0.0, 0.0], "hi": [1.0, 0.5]}}}],
        "bodies": [
            {"name": "tank", "shape": {"tank": {"lo": [0.0, 0.0], "hi": [1.0, 1.0]}}},
            {"name": "step", "shape": {"box": {"lo": [0.5, 0.0], "hi": [0.7, 0.1]}}}
        ]
    }));
    let (pts, removed) = initial_fluid(&s).unwrap();
    assert_eq!(removed, 8 * 4);
    assert_eq!(pts.len(), 40 * 20 - 32);
}

/// A first-order probe recovers a linear field to round-off inside the
/// fluid and where the support is cut by a wall.
#[test]
fn probes_recover_a_linear_field_to_round_off() {
    let (dx, h) = (0.1, 0.12);
    let kernel = |r: f64| {
        use sph_core::Kernel;
        let k = sph_kernels::QuinticSpline;
        (Kernel::<2>::w(&k, r, h), Kernel::<2>::dw_dr(&k, r, h))
    };
    let field = |x: &Vector<2>| 3.0 + 2.0 * x[0] - 5.0 * x[1];
    // a jittered lattice on y >= 0
    let mut lattice = Vec::new();
    for i in 0..20 {
        for j in 0..10 {
            let jitter =
                Vector::<2>::new(((i * 7 + j * 3) % 5) as f64 * 0.03, ((i * 3 + j * 11) % 7) as f64 * 0.02);
            lattice.push(Vector::<2>::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx) + jitter * dx);
        }
    }
    for probe in [Vector::<2>::new(1.03, 0.47), Vector::<2>::new(0.77, 0.0)] {
        let near: Vec<&Vector<2>> = lattice.iter().filter(|x| (*x - probe).norm() < 3.0 * h).collect();
        let pts: Vec<(Vector<2>, f64)> = near.iter().map(|x| (*x - probe, dx * dx)).collect();
        let phi = probe_weights(&pts, &kernel).unwrap();
        let got: f64 = near.iter().zip(&phi).map(|(x, w)| w * field(x)).sum();
        assert!((got - field(&probe)).abs() < 1e-10, "{probe:?}: {got} against {}", field(&probe));
    }
    assert!(probe_weights::<2>(&[], &kernel).is_none(), "a probe with no fluid is dry");
}

/// The default custom scene, a block held under still water: the probes
/// read rho g (H - y) within 1 % at every output, the probe above the
/// water reads nothing, the gauge finds the surface and the line probe the
/// hydrostatic profile, the force on the block is its buoyancy
/// rho g A within 2 %, and the force on the tank the weight of the water
/// and the block's reaction, rho g (1 m x 1 m), within 2 %.
#[test]
fn still_water_probes_and_forces_match_hydrostatics_over_the_run() {
    let out = tmp("still");
    let s = default_scene("custom").unwrap();
    run(&s, &out, &RunOptions::quiet()).unwrap();
    let probes = csv(&out.join("probes.csv"));
    let forces = csv(&out.join("forces.csv"));
    let (rho, g) = (1000.0, 9.81);
    for (name, y) in [("mid", 0.5), ("deep", 0.25), ("floor", 0.0)] {
        let exact = rho * g * (1.0 - y);
        let worst = column(&probes, &format!("{name}_p"))
            .iter()
            .fold(0.0f64, |m, p| m.max((p - exact).abs() / exact));
        assert!(worst <= 0.01, "probe {name}: worst {:.3} % off rho g (H - y)", 100.0 * worst);
    }
    assert!(column(&probes, "air_p").iter().all(|p| p.is_nan()), "the probe above the water is dry");
    // the mid probe's reference series (rho g H / 2, given in units of
    // rho g H): compared at its three times, within 1 % as the probe is
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["metrics"]["mid_ref_points_compared"].as_f64(), Some(3.0));
    let worst = summary["metrics"]["mid_ref_max_abs_error"].as_f64().unwrap();
    assert!(worst <= 0.01 * rho * g * 0.5, "mid against its reference: {worst} Pa");
    assert!(out.join("probe_mid.svg").is_file());
    // the gauge finds the surface (1 m, the top of the start lattice's
    // particle volumes) within half a particle spacing at every output
    let worst = column(&probes, "surface_eta").iter().fold(0.0f64, |m, e| m.max((e - 1.0).abs()));
    assert!(worst <= 0.5 * s.numerics.dx, "gauge: {worst} m off the surface");
    // the line probe's pressure profile, below the top fifth (where the
    // pressure is small and the surface particles' kernels are cut)
    let line = csv(&out.join("line_column.csv"));
    let times = column(&line, "time");
    assert!(
        times.iter().any(|t| (*t - 0.5).abs() < 0.011) && times.iter().any(|t| (*t - 1.0).abs() < 1e-9),
        "{times:?}"
    );
    for (y, p) in column(&line, "y").iter().zip(column(&line, "p")) {
        if *y <= 0.8 {
            let exact = rho * g * (1.0 - y);
            assert!((p - exact).abs() <= 0.01 * exact, "line probe at y = {y}: {p} against {exact}");
        }
    }
    // its reference comparison (the hydrostatic profile at five depths, the
    // last profile): the summary's largest deviation is the one the CSV
    // gives, and within 1 % of the floor's pressure
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let reported = summary["metrics"]["column_ref_max_abs_error"].as_f64().expect("the reference metric");
    assert_eq!(summary["metrics"]["column_ref_points_compared"].as_f64(), Some(5.0));
    let last: Vec<(f64, f64)> = column(&line, "time")
        .iter()
        .zip(column(&line, "y").iter().zip(column(&line, "p")))
        .filter(|(t, _)| **t == 1.0)
        .map(|(_, (y, p))| (*y, p))
        .collect();
    let recomputed = [0.0, 0.2, 0.4, 0.6, 0.8]
        .iter()
        .map(|y| {
            let p = last.iter().find(|q| (q.0 - y).abs() < 1e-9).expect("a sample at each reference depth").1;
            (p - rho * g * (1.0 - y)).abs()
        })
        .fold(0.0f64, f64::max);
    assert!((reported - recomputed).abs() <= 1e-9 * recomputed.max(1.0), "{reported} against {recomputed}");
    assert!(reported <= 0.01 * rho * g, "{reported} Pa");
    let buoyancy = rho * g * 0.2 * 0.2;
    let worst =
        column(&forces, "block_fy").iter().fold(0.0f64, |m, f| m.max((f - buoyancy).abs() / buoyancy));
    assert!(worst <= 0.02, "block: worst {:.3} % off its buoyancy", 100.0 * worst);
    let side = column(&forces, "block_fx").iter().fold(0.0f64, |m, f| m.max(f.abs()));
    assert!(side <= 0.02 * buoyancy, "block: sideways force {side} N/m");
    let weight = rho * g * 1.0;
    let worst = column(&forces, "tank_fy").iter().fold(0.0f64, |m, f| m.max((f + weight).abs() / weight));
    assert!(worst <= 0.02, "tank: worst {:.3} % off the weight", 100.0 * worst);
    std::fs::remove_dir_all(&out).unwrap();
}

/// Every custom scene in examples/ runs a few steps from a fresh clone and
/// writes its probes and forces.
#[test]
fn every_example_scene_runs_briefly() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
    let mut ran = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("json") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let mut v: Value = serde_json::from_str(&text).unwrap();
        v["numerics"]["max_steps"] = json!(20);
        v["numerics"]["t_end"] = json!(1e-3);
        v["numerics"]["output_every"] = json!(2e-4);
        v["output"] = json!({"vtk": false, "csv_snapshots": false});
        if let Some(probes) = v["geometry"].get_mut("probes").and_then(Value::as_array_mut) {
            for p in probes.iter_mut().filter(|p| p.get("line").is_some()) {
                p["line"]["times"] = json!([1e-3]);
            }
        }
        let out = tmp(path.file_stem().unwrap().to_str().unwrap());
        let mut s = Scene::from_value(v).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        s.dir = Some(dir.clone());
        run(&s, &out, &RunOptions::quiet()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        if s.case == "custom" {
            let g = &s.geometry;
            if g["probes"].as_array().is_some_and(|p| !p.is_empty()) {
                assert!(out.join("probes.csv").is_file(), "{}", path.display());
            }
            if g["bodies"].as_array().is_some_and(|b| !b.is_empty()) {
                assert!(out.join("forces.csv").is_file(), "{}", path.display());
            }
        }
        std::fs::remove_dir_all(&out).unwrap();
        ran += 1;
    }
    assert!(ran >= 2, "examples/ holds {ran} scenes");
}

/// Bad scene files get an error naming the field.
#[test]
fn bad_custom_scenes_name_the_field() {
    let base = json!({
        "dimension": 2,
        "fluid": [{"shape": {"box": {"lo": [0.0, 0.0], "hi": [1.0, 0.5]}}}],
        "bodies": [{"name": "tank", "shape": {"tank": {"lo": [0.0, 0.0], "hi": [1.0, 1.0]}}}],
        "probes": [{"name": "P", "point": [0.5, 0.1]}]
    });
    type Edit = Box<dyn Fn(&mut Value)>;
    let cases: Vec<(Edit, &str)> = vec![
        (Box::new(|g| g["fluid"][0]["shape"]["box"]["lo"] = json!([0.0])), "geometry.fluid[0].shape.box.lo"),
        (
            Box::new(|g| g["fluid"][0]["shape"]["box"]["hi"] = json!([1.0, -1.0])),
            "geometry.fluid[0].shape.box.hi[1]",
        ),
        (
            Box::new(|g| g["fluid"][0]["shape"] = json!({"box": {"lo": [2.0, 2.0], "hi": [2.01, 2.01]}})),
            "geometry.fluid[0].shape",
        ),
        (Box::new(|g| g["probes"][0]["point"] = json!([5.0, 0.1])), "geometry.probes[0].point"),
        (Box::new(|g| g["probes"][0]["name"] = json!("tank")), "geometry.probes[0].name"),
        (Box::new(|g| g["bodies"][0]["name"] = json!("a,b")), "geometry.bodies[0].name"),
        (Box::new(|g| g["bodies"][0]["fill"] = json!("conforming")), "geometry.bodies[0].fill"),
        (Box::new(|g| g["bodies"][0]["fill"] = json!("staircase")), "geometry.bodies[0].fill"),
        (
            Box::new(|g| {
                g["bodies"][0]["motion"] = json!({"sinusoidal": {"amplitude": [0.1, 0.0], "frequency": -1.0}})
            }),
            "geometry.bodies[0].motion.frequency",
        ),
        (Box::new(|g| g["dimension"] = json!(4)), "geometry.dimension"),
        (Box::new(|g| g["gravity"] = json!([0.0, -1.0])), "numerics.gravity"),
        (Box::new(|g| g["fluid"] = json!([])), "geometry.fluid"),
        (Box::new(|g| g["probes"][0]["body"] = json!("lid")), "geometry.probes[0].body"),
        (
            Box::new(|g| {
                g["probes"][0]["reference"] = json!({"source": "s", "field": "eta", "points": [[0.0, 1.0]]})
            }),
            "geometry.probes[0].reference.field",
        ),
        (
            Box::new(|g| {
                g["probes"][0]["reference"] =
                    json!({"source": "s", "field": "p", "points": [[0.0, 1.0]], "scale": [0.0, 1.0]})
            }),
            "geometry.probes[0].reference.scale",
        ),
        (
            Box::new(|g| g["bodies"][0]["shape"] = json!({"channel": {"length": 1.0, "width": -1.0}})),
            "geometry.bodies[0].shape.channel.width",
        ),
    ];
    for (edit, field) in cases {
        let mut g = base.clone();
        edit(&mut g);
        let s = with_geometry(g.clone());
        let e = run(&s, &tmp("bad"), &RunOptions::quiet()).unwrap_err().to_string();
        assert!(e.contains(field), "{g}: `{e}` does not name {field}");
    }
    // an unknown field and an unknown shape are refused by the format
    for g in [
        json!({"dimension": 2, "fluid": [], "extra": 1}),
        json!({"dimension": 2, "fluid": [{"shape": {"circle": 1}}]}),
    ] {
        let e = run(&with_geometry(g.clone()), &tmp("bad"), &RunOptions::quiet()).unwrap_err().to_string();
        assert!(e.contains("geometry"), "{g}: {e}");
    }
    // moving bodies need a layered wall model
    let mut v = serde_json::to_value(default_scene("custom").unwrap()).unwrap();
    v["geometry"]["bodies"][1]["motion"] = json!({"velocity": [0.1, 0.0]});
    v["methods"]["boundary"] = json!("lennard_jones");
    let e = run(&scene(v), &tmp("bad"), &RunOptions::quiet()).unwrap_err().to_string();
    assert!(e.contains("methods.boundary"), "{e}");
}

/// A resumed custom run writes the same probes, forces and line profiles,
/// byte for byte, as one left alone (the line probes' samples before the
/// checkpoint come back from it).
#[test]
fn a_resumed_custom_run_writes_the_same_probes_and_profiles() {
    let mut v = serde_json::to_value(default_scene("custom").unwrap()).unwrap();
    v["numerics"]["t_end"] = json!(0.3);
    v["numerics"]["snapshot_every"] = json!(0.06);
    v["output"]["vtk"] = json!(false);
    for p in v["geometry"]["probes"].as_array_mut().unwrap() {
        if p.get("line").is_some() {
            p["line"]["times"] = json!([0.1, 0.25]);
        }
    }
    let s = scene(v);
    let (a, b) = (tmp("resume-a"), tmp("resume-b"));
    run(&s, &a, &RunOptions::quiet()).unwrap();
    run(&s, &b, &RunOptions::quiet()).unwrap();
    run(&s, &b, &RunOptions { resume: true, ..RunOptions::quiet() }).unwrap();
    for f in ["probes.csv", "forces.csv", "line_column.csv", "diagnostics.csv"] {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x == y, "{f} differs after the resume");
    }
    assert_eq!(csv(&a.join("line_column.csv")).1.len(), 2 * 41, "two profiles of 41 points");
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

/// Polygon bodies: a triangle held under still water feels its buoyancy
/// rho g A within 2 % over the whole run, beside a polygon slope on the
/// floor; the probes stay within 1 % of rho g (H - y). A polyline wall
/// removes the fluid in its band on its solid side.
#[test]
fn a_submerged_triangle_feels_its_buoyancy() {
    let mut v = serde_json::to_value(default_scene("custom").unwrap()).unwrap();
    let g = &mut v["geometry"];
    let buoyancy = 1000.0 * 9.81 * 0.3 * 0.25 / 2.0;
    g["bodies"][1] = json!({"name": "wedge", "shape": {"polygon": [[0.35, 0.3], [0.65, 0.3], [0.5, 0.55]]},
                            "expected_force": [0.0, buoyancy]});
    g["bodies"]
        .as_array_mut()
        .unwrap()
        .push(json!({"name": "slope", "shape": {"polygon": [[0.7, 0.0], [1.0, 0.0], [1.0, 0.15]]}}));
    g["probes"] = json!([{"name": "mid", "point": [0.2, 0.5]}, {"name": "deep", "point": [0.15, 0.25]}]);
    let s = scene(v);
    let out = tmp("wedge");
    run(&s, &out, &RunOptions::quiet()).unwrap();
    let forces = csv(&out.join("forces.csv"));
    let probes = csv(&out.join("probes.csv"));
    let worst =
        column(&forces, "wedge_fy").iter().fold(0.0f64, |m, f| m.max((f - buoyancy).abs() / buoyancy));
    assert!(worst <= 0.02, "wedge: worst {:.3} % off its buoyancy", 100.0 * worst);
    // the summary's check of the expected force is the same worst, over
    // both components
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let (fx, fy) = (column(&forces, "wedge_fx"), column(&forces, "wedge_fy"));
    let worst_vector = fx.iter().zip(&fy).fold(0.0f64, |m, (x, y)| m.max(x.hypot(y - buoyancy) / buoyancy));
    let metric = summary["metrics"]["wedge_force_ref_max_rel_error"].as_f64().unwrap();
    assert!((metric - worst_vector).abs() <= 1e-12 * worst_vector, "{metric} against {worst_vector}");
    for (name, y) in [("mid", 0.5), ("deep", 0.25)] {
        let exact = 1000.0 * 9.81 * (1.0 - y);
        let worst = column(&probes, &format!("{name}_p"))
            .iter()
            .fold(0.0f64, |m, p| m.max((p - exact).abs() / exact));
        assert!(worst <= 0.01, "probe {name}: worst {:.3} %", 100.0 * worst);
    }
    std::fs::remove_dir_all(&out).unwrap();
    // a polyline floor step: the lattice points within 4 layers below it go
    let s = with_geometry(json!({
        "dimension": 2,
        "fluid": [{"shape": {"box": {"lo": [0.0, 0.0], "hi": [1.0, 0.5]}}}],
        "bodies": [
            {"name": "tank", "shape": {"tank": {"lo": [0.0, 0.0], "hi": [1.0, 1.0]}}},
            {"name": "shelf", "shape": {"polyline": {"points": [[0.0, 0.2], [1.0, 0.2]], "solid": "right"}}}
        ]
    }));
    let (pts, removed) = initial_fluid(&s).unwrap();
    assert_eq!(removed, 40 * 4, "four rows under the shelf");
    assert!(pts.iter().all(|x| x[1] > 0.2 || x[1] < 0.1), "no fluid in the shelf's band");
    // the same shelf along its outline ("fill": "conforming"): on a
    // lattice face, the wall-following fluid and the packing find the
    // lattice again, to round-off
    let mut v = serde_json::to_value(&s).unwrap();
    v["geometry"]["bodies"][1]["fill"] = json!("conforming");
    let (mut along, removed_along) = initial_fluid(&scene(v)).unwrap();
    assert_eq!(removed_along, removed);
    let mut lattice = pts.clone();
    for p in [&mut lattice, &mut along] {
        p.sort_by(|a, b| a[1].total_cmp(&b[1]).then(a[0].total_cmp(&b[0])));
    }
    assert_eq!(along.len(), lattice.len());
    for (a, b) in along.iter().zip(&lattice) {
        assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9, "{a:?} against {b:?}");
    }
}

/// A conforming body that pierces the free surface: every lattice point
/// of the fluid's top rows that is missing has its reason in the final
/// layout (in the body, nearer than dx/2 to its outline, or a fluid
/// particle within 0.75 dx in its place).
#[test]
fn a_conforming_body_through_the_surface_leaves_no_gap() {
    let quad = [[0.42, 0.2], [0.62, 0.25], [0.58, 0.7], [0.38, 0.65]];
    let s = with_geometry(json!({
        "dimension": 2,
        "fluid": [{"shape": {"box": {"lo": [0.0, 0.0], "hi": [1.0, 0.5]}}}],
        "bodies": [
            {"name": "tank", "shape": {"tank": {"lo": [0.0, 0.0], "hi": [1.0, 1.0]}}},
            {"name": "post", "shape": {"polygon": quad}, "fill": "conforming"}
        ]
    }));
    let dx = s.numerics.dx;
    let (pts, _) = initial_fluid(&s).unwrap();
    // the convex quad (counter-clockwise): inside and distance to its edges
    let edges: Vec<([f64; 2], [f64; 2])> = (0..4).map(|k| (quad[k], quad[(k + 1) % 4])).collect();
    let cross =
        |a: [f64; 2], b: [f64; 2], p: [f64; 2]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    let inside = |p: [f64; 2]| edges.iter().all(|&(a, b)| cross(a, b, p) > 0.0);
    let dist = |p: [f64; 2]| {
        edges
            .iter()
            .map(|&(a, b)| {
                let (ab, ap) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
                let s = ((ap[0] * ab[0] + ap[1] * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1])).clamp(0.0, 1.0);
                (ap[0] - s * ab[0]).hypot(ap[1] - s * ab[1])
            })
            .fold(f64::INFINITY, f64::min)
    };
    let near = |p: [f64; 2], r: f64| pts.iter().any(|q| (q[0] - p[0]).hypot(q[1] - p[1]) < r);
    let mut checked = 0;
    for j in [18, 19] {
        for i in 0..40 {
            let p = [(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx];
            if near(p, 1e-9) || inside(p) || dist(p) < 0.5 * dx {
                continue;
            }
            checked += 1;
            assert!(near(p, 0.75 * dx), "lattice point {p:?} is missing with nothing in its place");
        }
    }
    assert!(checked > 0, "some top-row places were given to followers");
}

/// The lid-driven cavity example carries Ghia, Ghia & Shin's table as
/// its line probe's reference: the same numbers as the data file.
#[test]
fn the_cavity_reference_is_the_shipped_table() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let scene: Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("examples/lid-driven-cavity.json")).unwrap())
            .unwrap();
    let probe = scene["geometry"]["probes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "vertical_centreline")
        .expect("the centreline probe");
    let mut inline: Vec<(f64, f64)> = probe["line"]["reference"]["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect();
    let table = csv(&root.join("data/reference/ghia_1982_re100_u_vertical_centreline.csv"));
    let mut file: Vec<(f64, f64)> =
        column(&table, "y_over_L").into_iter().zip(column(&table, "u_over_U")).collect();
    inline.sort_by(|a, b| a.0.total_cmp(&b.0));
    file.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(inline, file);
}

/// The wall-pressure example carries Buchner's (2002) series as shipped,
/// in their dimensionless units, with the scale of H = 0.6 m.
#[test]
fn the_wall_pressure_references_are_the_shipped_series() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let scene: Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("examples/dam-break-wall-pressure.json")).unwrap(),
    )
    .unwrap();
    let (h, g): (f64, f64) = (0.6, 9.81);
    for (probe, file) in [("P1", "p1"), ("P2", "p2")] {
        let p = scene["geometry"]["probes"].as_array().unwrap().iter().find(|p| p["name"] == probe).unwrap();
        let r = &p["reference"];
        let inline: Vec<(f64, f64)> = r["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|q| (q[0].as_f64().unwrap(), q[1].as_f64().unwrap()))
            .collect();
        let table =
            csv(&root.join(format!("data/reference/buchner_2002_dam_break_wall_pressure_{file}.csv")));
        let shipped: Vec<(f64, f64)> =
            column(&table, "t_sqrt_g_over_H").into_iter().zip(column(&table, "p_over_rho_g_H")).collect();
        assert_eq!(inline, shipped, "{probe}");
        let scale = [r["scale"][0].as_f64().unwrap(), r["scale"][1].as_f64().unwrap()];
        assert!((scale[0] - (h / g).sqrt()).abs() < 1e-12 && (scale[1] - 1000.0 * g * h).abs() < 1e-9);
        let wall = &scene["geometry"]["bodies"][0]["shape"]["tank"]["hi"][0];
        assert_eq!(p["point"][0], *wall, "{probe} is on the end wall");
    }
}

/// A body moved by keyframes from a CSV file beside the scene (two keys: a
/// straight line) runs the same simulation as the same body at the
/// uniform velocity, to round-off in the forces on it; the file is found
/// relative to the scene's folder, and keys that do not span the run, a
/// missing file and a keyed angle in 3D name the field.
#[test]
fn a_keyframed_body_moves_as_its_keys_say() {
    let dir = tmp("keys");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("push.csv"), "# a push at 0.2 m/s\ntime,x,y\n0,0,0\n1,0.2,0\n").unwrap();
    let mut v = serde_json::to_value(default_scene("custom").unwrap()).unwrap();
    v["numerics"]["t_end"] = json!(0.02);
    v["numerics"]["output_every"] = json!(0.005);
    v["output"] = json!({"vtk": false, "csv_snapshots": false});
    v["geometry"]["probes"] = json!([]);
    let mut keyed = v.clone();
    v["geometry"]["bodies"][1]["motion"] = json!({"velocity": [0.2, 0.0]});
    keyed["geometry"]["bodies"][1]["motion"] = json!({"keyframes": {"file": "push.csv"}});
    let (a, b) = (dir.join("velocity"), dir.join("keyed"));
    run(&scene(v), &a, &RunOptions::quiet()).unwrap();
    let mut s = scene(keyed.clone());
    let e = run(&s, &b, &RunOptions::quiet()).unwrap_err().to_string();
    assert!(e.contains("geometry.bodies[1].motion.keyframes.file"), "without the scene's folder: {e}");
    s.dir = Some(dir.clone());
    run(&s, &b, &RunOptions { overwrite: true, ..RunOptions::quiet() }).unwrap();
    let (fa, fb) = (csv(&a.join("forces.csv")), csv(&b.join("forces.csv")));
    assert_eq!(fa.1.len(), fb.1.len());
    let fy = column(&fa, "block_fy");
    let scale = fy.iter().fold(0.0f64, |m, f| m.max(f.abs()));
    for name in ["block_fx", "block_fy"] {
        for (x, y) in column(&fa, name).iter().zip(column(&fb, name)) {
            assert!((x - y).abs() <= 1e-9 * scale, "{name}: {x} against {y}");
        }
    }
    // keys that end before t_end
    keyed["numerics"]["t_end"] = json!(2.0);
    let mut s = scene(keyed);
    s.dir = Some(dir.clone());
    let e = run(&s, &dir.join("short"), &RunOptions::quiet()).unwrap_err().to_string();
    assert!(e.contains("keyframes.file") && e.contains("span the run"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A checkpoint records the contents of the keyframe files the scene
/// read: a resume with the same file goes on, and a resume after the file
/// was edited is refused, naming the file.
#[test]
fn a_resume_after_a_keyframe_file_changed_is_refused() {
    let dir = tmp("keys-resume");
    std::fs::create_dir_all(&dir).unwrap();
    let keys = dir.join("push.csv");
    std::fs::write(&keys, "time,x,y\n0,0,0\n1,0.2,0\n").unwrap();
    let mut v = serde_json::to_value(default_scene("custom").unwrap()).unwrap();
    v["numerics"]["t_end"] = json!(0.02);
    v["numerics"]["output_every"] = json!(0.005);
    v["numerics"]["snapshot_every"] = json!(0.01);
    v["output"] = json!({"vtk": false, "csv_snapshots": false});
    v["geometry"]["probes"] = json!([]);
    v["geometry"]["bodies"][1]["motion"] = json!({"keyframes": {"file": "push.csv"}});
    let mut s = scene(v);
    s.dir = Some(dir.clone());
    let out = dir.join("run");
    run(&s, &out, &RunOptions::quiet()).unwrap();
    let resume = RunOptions { resume: true, ..RunOptions::quiet() };
    run(&s, &out, &resume).unwrap();
    std::fs::write(&keys, "time,x,y\n0,0,0\n1,0.3,0\n").unwrap();
    let e = run(&s, &out, &resume).unwrap_err().to_string();
    assert!(e.contains("--resume") && e.contains("push.csv") && e.contains("other contents"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A column on a floor with open sides, its fluid spilling off both edges
/// and falling past the bounds: each particle that leaves is taken out,
/// listed in particles_out.csv (outside the bounds, with its mass) and
/// counted in the summary, each once. A run resumed from a checkpoint between the removals
/// writes the same files, byte for byte. With `numerics.max_particles_out`
/// the particle over the limit stops the run, after the last good state
/// is written.
#[test]
fn fluid_leaving_the_bounds_is_taken_out_listed_and_resumed_alike() {
    let mut v = serde_json::to_value(default_scene("custom").unwrap()).unwrap();
    v["geometry"] = json!({
        "dimension": 2,
        "fluid": [{"shape": {"box": {"lo": [0, 0], "hi": [0.2, 0.2]}}}],
        "bodies": [{"name": "floor", "shape": {"box": {"lo": [-0.1, -0.04], "hi": [0.4, 0]}}}]
    });
    let n = &mut v["numerics"];
    (n["dx"], n["t_end"], n["output_every"], n["snapshot_every"]) =
        (json!(0.01), json!(0.6), json!(0.01), json!(0.1));
    v["output"]["vtk"] = json!(false);
    let s = scene(v.clone());
    let (a, b) = (tmp("out-a"), tmp("out-b"));
    let summary = run(&s, &a, &RunOptions::quiet()).unwrap();
    let out = csv(&a.join("particles_out.csv"));
    assert_eq!(out.0, ["time", "step", "id", "x", "y", "vx", "vy", "mass"]);
    let count = summary.metrics["particles_out"];
    assert!(count >= 10.0 && out.1.len() as f64 == count, "{count} out, {} listed", out.1.len());
    let (lo, hi) = ((-0.1f64, -0.04f64), (0.4f64, 0.2f64));
    let margin = 0.5 * (hi.0 - lo.0).max(hi.1 - lo.1);
    for r in &out.1 {
        // the floor's walls reach a few layers below it: the bounds lie
        // at least half the scene's size beyond this box
        assert!(
            r[3] < lo.0 - margin || r[3] > hi.0 + margin || r[4] < lo.1 - margin,
            "{r:?} inside the bounds"
        );
    }
    let mass_out: f64 = column(&out, "mass").iter().sum();
    assert!((mass_out - summary.metrics["mass_out"]).abs() <= 1e-9 * mass_out);
    // each particle of the 20 x 20 block has dx^2 rho0 = 0.1 kg/m
    let ids = column(&out, "id");
    assert!(ids.iter().all(|&i| (0.0..400.0).contains(&i)), "{ids:?}");
    let mut unique = ids.clone();
    unique.sort_by(f64::total_cmp);
    unique.dedup();
    assert_eq!(unique.len(), ids.len(), "a particle is taken out once");
    assert!(column(&out, "mass").iter().all(|&m| (m - 0.1).abs() < 1e-12));
    let times = column(&out, "time");
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "in the order they left");
    assert!(
        times[0] < 0.5 && times[times.len() - 1] > 0.5,
        "the resume below starts between removals: {times:?}"
    );
    // the resumed run: from the checkpoint at 0.5 s
    run(&s, &b, &RunOptions::quiet()).unwrap();
    run(&s, &b, &RunOptions { resume: true, ..RunOptions::quiet() }).unwrap();
    for f in ["particles_out.csv", "diagnostics.csv", "forces.csv"] {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x == y, "{f} differs after the resume");
    }
    // a limit under the count stops the run at the one over it
    v["numerics"]["max_particles_out"] = json!(5);
    let c = tmp("out-c");
    let err = run(&scene(v), &c, &RunOptions::quiet()).unwrap_err().to_string();
    assert!(err.contains("outside") && err.contains("5 particles out of the run, the limit"), "{err}");
    assert_eq!(csv(&c.join("particles_out.csv")).1.len(), 5);
    let stopped: Value =
        serde_json::from_str(&std::fs::read_to_string(c.join("summary.json")).unwrap()).unwrap();
    assert_eq!(stopped["metrics"]["particles_out"], json!(5.0), "{stopped}");
    for d in [a, b, c] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// The confined-flow formulations (here the transport velocity) run where
/// the walls hold the fluid in on every side at the start, also when the
/// lid is a body of its own over an open tank (the lid-driven cavity), and
/// are refused where the fluid has a free surface: the same tank without
/// its lid, and with the lid lifted a particle spacing clear of the fluid.
#[test]
fn confined_formulations_run_in_a_walled_in_fluid_only() {
    let geometry = |lid: Option<f64>| {
        let mut bodies =
            vec![json!({"name": "tank", "shape": {"tank": {"lo": [0.0, 0.0], "hi": [0.2, 0.2]}}})];
        if let Some(y) = lid {
            bodies.push(json!({"name": "lid", "shape": {"box": {"lo": [-0.1, y], "hi": [0.3, y + 0.1]}}}));
        }
        json!({"dimension": 2, "bodies": bodies,
               "fluid": [{"shape": {"box": {"lo": [0.0, 0.0], "hi": [0.2, 0.2]}}}]})
    };
    let run_with = |lid: Option<f64>| {
        let mut v = serde_json::to_value(with_geometry(geometry(lid))).unwrap();
        v["numerics"]["dx"] = json!(0.02);
        v["numerics"]["gravity"] = json!(0.0);
        v["numerics"]["c0"] = json!(10.0);
        v["numerics"]["t_end"] = json!(0.002);
        v["methods"]["regularisation"] = json!([{"name": "transport_velocity"}]);
        v["methods"]["density"] = json!("summation");
        v["methods"]["density_diffusion"] = json!("none");
        v["methods"]["viscosity"] = json!({"name": "laminar", "nu": 0.01});
        v["output"]["vtk"] = json!(false);
        let dir = tmp(&format!("confined-{lid:?}"));
        let out = run(&scene(v), &dir, &RunOptions::quiet());
        let _ = std::fs::remove_dir_all(&dir);
        out
    };
    let walled = run_with(Some(0.2));
    assert!(walled.is_ok(), "lid on the fluid: {:?}", walled.err());
    for lid in [None, Some(0.22)] {
        let e = run_with(lid).expect_err("a free surface").to_string();
        assert!(e.contains("transport_velocity") && e.contains("free surface"), "lid {lid:?}: {e}");
    }
}
