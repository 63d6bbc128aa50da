//! Scene files: round trips, malformed input with the error it must give,
//! and random mutations that must never panic.

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use serde_json::{json, Value};
use sph_cases::cases::{default_scene, run, CASES};
use sph_cases::runner::RunOptions;
use sph_cases::scene::{apply_sets, Scene};

fn scene_value(case: &str) -> Value {
    serde_json::to_value(default_scene(case).unwrap()).unwrap()
}

fn error_of(v: Value) -> String {
    match Scene::from_value(v) {
        Ok(s) => {
            let dir = tempdir("err");
            let e = run(&s, &dir, &RunOptions::quiet()).expect_err("this scene must be refused").to_string();
            let _ = std::fs::remove_dir_all(&dir);
            e
        }
        Err(e) => e.to_string(),
    }
}

fn tempdir(tag: &str) -> std::path::PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "sph-scene-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn every_default_scene_round_trips_through_json() {
    for c in CASES {
        let s = default_scene(c.name).unwrap();
        let back = Scene::from_json(&s.to_json(), &[]).unwrap();
        assert_eq!(s, back, "{}", c.name);
    }
    let e = default_scene("dambreak").unwrap_err().to_string();
    assert!(e.contains("unknown case; known: dam-break"), "{e}");
}

#[test]
fn wrong_types_are_refused() {
    let mut v = scene_value("dam-break");
    v["numerics"]["dx"] = json!("small");
    let e = error_of(v);
    assert!(e.contains("invalid type") && e.contains("string \"small\""), "{e}");
    // the error names the field by the path `--set` takes, with its value
    assert!(e.contains("`numerics.dx` = \"small\""), "{e}");
    let e = Scene::from_json(&default_scene("dam-break").unwrap().to_json(), &["max_steps=1.5".into()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("`numerics.max_steps` = 1.5") && e.contains("expected u64"), "{e}");
    // a case's own geometry, and an entry of a list in it
    let mut v = scene_value("dam-break");
    v["geometry"]["column_height"] = json!(true);
    let e = error_of(v);
    assert!(e.contains("`geometry.column_height` = true"), "{e}");
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/submerged-wedge.json"))
            .unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    apply_sets(&mut v, &["geometry.fluid.0.velocity=[1, \"a\"]".into()]).unwrap();
    let e = error_of(v);
    assert!(e.contains("`geometry.fluid.0.velocity.1` = \"a\""), "{e}");
    let e = Scene::from_json("{not json", &[]).unwrap_err().to_string();
    assert!(e.contains("scene"), "{e}");
}

#[test]
fn unknown_fields_and_names_list_what_is_accepted() {
    let mut v = scene_value("dam-break");
    v["numerics"]["dxx"] = json!(0.1);
    let e = error_of(v);
    assert!(e.contains("unknown field `dxx`") && e.contains("expected one of"), "{e}");

    let mut v = scene_value("dam-break");
    v["methods"]["kernel"] = json!("spline9");
    let e = error_of(v);
    assert!(e.contains("methods.kernel") && e.contains("cubic_spline, quintic_spline"), "{e}");

    let mut v = scene_value("hydrostatic");
    v["methods"]["integrator"] = json!("verlet");
    assert!(error_of(v).contains("leapfrog, rk4, euler"));

    let mut v = scene_value("hydrostatic");
    v["methods"]["boundary"] = json!("walls");
    assert!(error_of(v).contains("fixed_layers, generalized_walls, ghost_free_slip"));

    let mut v = scene_value("dam-break");
    v["geometry"]["width"] = json!(1.0);
    let e = error_of(v);
    assert!(e.contains("geometry") && e.contains("unknown field `width`"), "{e}");
}

#[test]
fn out_of_range_numbers_name_field_value_and_reason() {
    for (section, field, value, expect) in [
        ("numerics", "dx", json!(0.0), "numerics.dx` = 0: must be in [1e-9, 1000]"),
        ("numerics", "rho0", json!(1e155), "numerics.rho0` = 1e155: must be in [0.001, 100000]"),
        ("numerics", "gravity", json!(1e-300), "numerics.gravity` = 1e-300: must be in [1e-6, 10000]"),
        ("numerics", "dx", json!(-0.03), "numerics.dx` = -0.03"),
        ("numerics", "h_over_dx", json!(-1.3), "numerics.h_over_dx` = -1.3: must be in [0.5, 4]"),
        ("numerics", "rho0", json!(0.0), "numerics.rho0` = 0"),
        ("numerics", "t_end", json!(-1.0), "numerics.t_end"),
        ("methods", "boundary", json!({"name": "fixed_layers", "layers": 0}), "methods.boundary.layers` = 0"),
        (
            "methods",
            "regularisation",
            json!([{"name": "xsph", "epsilon": 2.0}]),
            "methods.regularisation[0].epsilon` = 2",
        ),
        (
            "methods",
            "viscosity",
            json!({"name": "artificial", "alpha": -0.1}),
            "methods.viscosity.alpha` = -0.1",
        ),
        ("methods", "pressure_gradient", json!("sym"), "methods.pressure_gradient` = \"sym\""),
        (
            "methods",
            "eos",
            json!({"name": "isph_projection", "walls": "mirror"}),
            "methods.eos.walls` = \"mirror\"",
        ),
        (
            "methods",
            "eos",
            json!({"name": "iisph", "initial_guess": "zero"}),
            "methods.eos.initial_guess` = \"zero\"",
        ),
        (
            "methods",
            "eos",
            json!({"name": "iisph", "density_relaxation": -1.0}),
            "methods.eos.density_relaxation` = -1",
        ),
        ("methods", "viscosity", json!("laminar"), "methods.viscosity.nu` = null: required"),
        (
            "methods",
            "boundary",
            json!({"name": "lennard_jones", "strength": 1e30}),
            "methods.boundary.strength` = 1e30",
        ),
        // a tiny interval once stalled the snapshot schedule (found by the property test)
        ("numerics", "snapshot_every", json!(1e-300), "more than 1e4 snapshots"),
        ("numerics", "checkpoint_every", json!(1e-300), "more than 1e4 checkpoints"),
        ("numerics", "output_every", json!(1e-12), "more than 1e6 diagnostics rows"),
    ] {
        let mut v = scene_value("dam-break");
        v[section][field] = value;
        let e = error_of(v);
        assert!(e.contains(expect), "{section}.{field}: {e}");
    }
}

#[test]
fn dt_above_the_cfl_limit_is_refused_with_the_limit() {
    let mut v = scene_value("dam-break");
    v["numerics"]["dt"] = json!(1e-3);
    let e = error_of(v);
    assert!(e.contains("exceeds the acoustic CFL") && e.contains("1e-3"), "{e}");
}

#[test]
fn empty_geometry_is_refused() {
    let mut v = scene_value("dam-break");
    v["geometry"]["column_width"] = json!(0.01);
    let e = error_of(v);
    assert!(e.contains("geometry.column_width") && e.contains("empty geometry"), "{e}");
    let mut v = scene_value("hydrostatic");
    v["geometry"]["water_depth"] = json!(0.0);
    assert!(error_of(v).contains("geometry.water_depth"));
    let mut v = scene_value("dam-break");
    v["geometry"]["column_width"] = json!(5.0);
    assert!(error_of(v).contains("must fit in the tank"));
}

#[test]
fn set_edits_by_bare_or_dotted_key() {
    let mut v = scene_value("dam-break");
    apply_sets(&mut v, &["dx=0.05".into(), "methods.kernel=wendland_c2".into(), "c0=null".into()]).unwrap();
    let s = Scene::from_value(v).unwrap();
    assert_eq!(s.numerics.dx, 0.05);
    assert_eq!(s.methods.kernel.name, "wendland_c2");
    let mut v = scene_value("dam-break");
    let e = apply_sets(&mut v, &["nope=1".into()]).unwrap_err().to_string();
    assert!(e.contains("no such field") && e.contains("numerics.dx"), "{e}");
    let e = apply_sets(&mut v, &["dx".into()]).unwrap_err().to_string();
    assert!(e.contains("expected key=value"), "{e}");
}

/// A list's entry is reached by its name or index, and an optional field
/// that the scene leaves out is set where the schema documents it.
#[test]
fn set_enters_lists_by_name_or_index() {
    let mut v = scene_value("custom");
    let sets = ["geometry.bodies.block.fill=conforming", "geometry.fluid.0.velocity=[0.1, 0]"];
    apply_sets(&mut v, &sets.map(String::from)).unwrap();
    assert_eq!(v["geometry"]["bodies"][1]["name"], "block");
    assert_eq!(v["geometry"]["bodies"][1]["fill"], "conforming");
    assert_eq!(v["geometry"]["fluid"][0]["velocity"], json!([0.1, 0]));
    for (set, says) in [
        ("geometry.bodies.nope.fill=conforming", "no entry `nope`"),
        ("geometry.bodies.9.fill=conforming", "an index below 2"),
        ("geometry.bodies.block.fil=conforming", "no such field"),
    ] {
        let e = apply_sets(&mut v, &[set.into()]).unwrap_err().to_string();
        assert!(e.contains(says), "{set}: {e}");
    }
}

/// A scene file may leave a whole section out (the wavemaker example has
/// no `output`): `--set` still reaches its documented fields, and an
/// undocumented one in it is still an error.
#[test]
fn set_reaches_a_section_the_file_leaves_out() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/wavemaker.json")).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    assert!(v.get("output").is_none(), "the example should leave `output` out for this test");
    apply_sets(&mut v, &["output.vtk=false".into()]).unwrap();
    assert_eq!(v["output"]["vtk"], json!(false));
    let scene = sph_cases::scene::Scene::from_value(v.clone()).unwrap();
    assert!(!scene.output.vtk);
    let mut w: Value = serde_json::from_str(&text).unwrap();
    let e = apply_sets(&mut w, &["output.vtkk=false".into()]).unwrap_err().to_string();
    assert!(e.contains("no such field"), "{e}");
}

/// Every leaf of a scene, as a path.
fn leaves(v: &Value, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                prefix.push(k.clone());
                leaves(x, prefix, out);
                prefix.pop();
            }
        }
        _ => out.push(prefix.clone()),
    }
}

fn set_path(v: &mut Value, path: &[String], new: Value) {
    let mut node = v;
    for p in &path[..path.len() - 1] {
        node = &mut node[p.as_str()];
    }
    node[path[path.len() - 1].as_str()] = new;
}

fn odd_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(json!(0)),
        Just(json!(-1)),
        Just(json!(1e300)),
        Just(json!(1e-300)),
        Just(json!(-0.0)),
        Just(json!(null)),
        Just(json!(true)),
        Just(json!("x")),
        Just(json!([1, 2])),
        Just(json!({})),
        (-10.0f64..10.0).prop_map(|x| json!(x)),
        (0u64..100).prop_map(|x| json!(x)),
    ]
}

/// The mutation test's configuration: 64 cases from a fixed seed, so that
/// every run (CI included) draws the same scenes and a failure repeats;
/// `PROPTEST_RNG_SEED=<n>` explores other scenes. (Its earlier random seed
/// let CI draw a new, failing scene at any run, with nowhere to persist it:
/// proptest finds no `lib.rs` beside an integration test.)
fn mutation_config() -> ProptestConfig {
    let default = ProptestConfig::default();
    let rng_seed = match default.rng_seed {
        RngSeed::Random => RngSeed::Fixed(0x5eed_2026),
        chosen => chosen,
    };
    ProptestConfig { cases: 64, rng_seed, ..default }
}

fn odd_number() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(json!(0)),
        Just(json!(-1)),
        Just(json!(1e300)),
        Just(json!(1e-300)),
        Just(json!(-0.0)),
        (-10.0f64..10.0).prop_map(|x| json!(x)),
        (0.0f64..2.0).prop_map(|x| json!(x)),
        (0u64..100).prop_map(|x| json!(x)),
    ]
}

/// Run a mutated scene, if it parses, with its end time and step count kept
/// small (a mutated end time or viscosity runs the same code for longer):
/// it must finish or end with a clean error.
fn run_mutated(v: Value) {
    if let Ok(mut scene) = Scene::from_value(v) {
        scene.numerics.t_end = scene.numerics.t_end.min(1e-4);
        scene.numerics.max_steps = scene.numerics.max_steps.min(10_000);
        let dir = tempdir("prop");
        let _ = run(&scene, &dir, &RunOptions::quiet());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// A case's default scene, small and short, with its leaf paths.
fn small_scene(case: &str) -> (Value, Vec<Vec<String>>) {
    let mut v = scene_value(case);
    v["numerics"]["t_end"] = json!(1e-4);
    v["output"]["vtk"] = json!(false);
    if case.starts_with("dam-break") {
        v["numerics"]["dx"] = json!(0.1);
    }
    let mut paths = Vec::new();
    leaves(&v, &mut Vec::new(), &mut paths);
    (v, paths)
}

fn is_number_at(v: &Value, path: &[String]) -> bool {
    path.iter().fold(v, |node, k| &node[k.as_str()]).is_number()
}

proptest! {
    #![proptest_config(mutation_config())]

    /// Numeric fields set to odd numbers: the types stay valid, so these
    /// scenes parse and reach validation and the run (of the mutations
    /// below, which also change types, nearly all are refused by the
    /// parser: 2 of 64 reached a run). Ok or a clean error, never a panic.
    #[test]
    fn scenes_with_odd_numbers_never_panic(case_idx in 0usize..7, pick in any::<prop::sample::Index>(), new in odd_number(), pick2 in any::<prop::sample::Index>(), new2 in odd_number()) {
        let case = CASES[case_idx].name;
        let (mut v, paths) = small_scene(case);
        let numeric: Vec<&Vec<String>> = paths.iter().filter(|p| is_number_at(&v, p)).collect();
        let (a, b) = (numeric[pick.index(numeric.len())].clone(), numeric[pick2.index(numeric.len())].clone());
        set_path(&mut v, &a, new);
        set_path(&mut v, &b, new2);
        run_mutated(v);
    }

    /// Random mutations of valid scenes give Ok or a clean error, never a
    /// panic. Scenes that parse are run for one short step.
    #[test]
    fn mutated_scenes_never_panic(case_idx in 0usize..7, pick in any::<prop::sample::Index>(), new in odd_value(), pick2 in any::<prop::sample::Index>(), new2 in odd_value()) {
        let case = CASES[case_idx].name;
        // keep the runs short and small where the mutation leaves them alone
        let (mut v, paths) = small_scene(case);
        set_path(&mut v, &paths[pick.index(paths.len())], new);
        set_path(&mut v, &paths[pick2.index(paths.len())], new2);
        run_mutated(v);
    }
}

/// The implicit ISPH scheme solves for the symmetric pressure force: the
/// difference gradient is refused with it, accepted with the projection.
#[test]
fn the_implicit_isph_scheme_refuses_the_difference_gradient() {
    let mut v = scene_value("dam-break");
    v["methods"]["eos"] = json!("iisph");
    v["methods"]["pressure_gradient"] = json!("difference");
    let e = error_of(v.clone());
    assert!(e.contains("methods.pressure_gradient") && e.contains("symmetric"), "{e}");
    v["methods"]["eos"] = json!("isph_projection");
    Scene::from_value(v).unwrap().validate().unwrap();
}

/// DFSPH solves for the symmetric pressure force too: the difference
/// gradient is refused with it when the scene is read.
#[test]
fn dfsph_refuses_the_difference_gradient() {
    let mut v = scene_value("dam-break");
    v["methods"]["eos"] = json!("dfsph");
    v["methods"]["pressure_gradient"] = json!("difference");
    let e = error_of(v);
    assert!(e.contains("methods.pressure_gradient") && e.contains("DFSPH") && e.contains("symmetric"), "{e}");
}

/// Lennard-Jones walls add no unknowns and no pressure support, so the
/// incompressible schemes read the fluid along them as free surface: each
/// scheme refuses them by name, and WCSPH keeps them.
#[test]
fn the_incompressible_schemes_refuse_lennard_jones_walls() {
    for eos in ["iisph", "dfsph", "isph_projection"] {
        let mut v = scene_value("hydrostatic");
        v["methods"]["eos"] = json!(eos);
        v["methods"]["boundary"] = json!("lennard_jones");
        let e = error_of(v);
        assert!(
            e.contains("methods.boundary") && e.contains("lennard_jones") && e.contains(eos),
            "{eos}: {e}"
        );
    }
    let mut v = scene_value("hydrostatic");
    v["methods"]["boundary"] = json!("lennard_jones");
    Scene::from_value(v).unwrap().validate().unwrap();
}

#[test]
fn extrapolated_isph_walls_refuse_the_cg_solver() {
    let mut v = scene_value("dam-break");
    v["methods"]["eos"] = json!({"name": "isph_projection", "walls": "extrapolated", "solver": "cg"});
    let e = error_of(v);
    assert!(e.contains("methods.eos.walls") && e.contains("unsymmetric"), "{e}");
}

/// A parameter of a method that the scene does not choose is an error that
/// names the field and the method: written beside another method, or set
/// with `--set` while another method is chosen.
#[test]
fn a_parameter_of_a_method_not_chosen_is_an_error() {
    let mut v = scene_value("dam-break");
    v["methods"]["viscosity"] = json!({"name": "artificial", "nu": 1e-3});
    let e = error_of(v);
    assert!(e.contains("methods.viscosity.nu") && e.contains("`artificial` has no parameter `nu`"), "{e}");
    let mut v = scene_value("dam-break");
    let e = apply_sets(&mut v, &["nu=0.001".into()]).unwrap_err().to_string();
    assert!(e.contains("parameter of viscosity `laminar`") && e.contains("artificial"), "{e}");
    let mut v = scene_value("dam-break");
    let e = apply_sets(&mut v, &["initial_guess=last".into()]).unwrap_err().to_string();
    assert!(e.contains("eos `iisph`") && e.contains("tait"), "{e}");
    let mut v = scene_value("dam-break");
    v["methods"]["eos"] = json!({"name": "tait", "solver": "cg"});
    assert!(error_of(v).contains("methods.eos.solver"));
    let mut v = scene_value("dam-break");
    v["methods"]["kernel"] = json!({"name": "cubic_spline", "h": 1.0});
    assert!(error_of(v).contains("it takes none"));
    // delta-SPH diffuses the continuity equation: not with summation
    let mut v = scene_value("dam-break");
    v["methods"]["density"] = json!("summation");
    v["methods"]["density_diffusion"] = json!("molteni_colagrossi");
    assert!(error_of(v).contains("methods.density_diffusion"));
    // Taylor-Green has no walls: naming some is an error
    let mut v = scene_value("taylor-green");
    v["methods"]["boundary"] = json!("fixed_layers");
    assert!(error_of(v).contains("methods.boundary"));
}

/// `--set` edits a method parameter by its bare name or its path, replaces
/// a method (dropping the old one's parameters), and adds, edits and
/// removes entries of the regularisation list by name.
#[test]
fn set_reaches_method_parameters() {
    let mut v = scene_value("dam-break");
    apply_sets(&mut v, &["alpha=0.2".into(), "layers=3".into()]).unwrap();
    let s = Scene::from_value(v).unwrap();
    assert_eq!(s.methods.viscosity.params["alpha"], json!(0.2));
    assert_eq!(s.methods.wall_layers(), 3);
    let mut v = scene_value("dam-break");
    apply_sets(&mut v, &["viscosity=laminar".into(), "nu=1e-3".into()]).unwrap();
    let s = Scene::from_value(v).unwrap();
    assert_eq!(s.methods.viscosity.name, "laminar");
    assert_eq!(s.methods.viscosity.params.len(), 1, "the old alpha and beta are dropped");
    let mut v = scene_value("dam-break");
    apply_sets(
        &mut v,
        &[
            "regularisation.shifting.coefficient=3".into(),
            "methods.regularisation.delta_plus_shifting=null".into(),
        ],
    )
    .unwrap();
    let s = Scene::from_value(v).unwrap();
    assert_eq!(s.methods.regularisation.len(), 1);
    assert_eq!(s.methods.regularisation[0].name, "shifting");
    assert_eq!(s.methods.regularisation[0].params["coefficient"], json!(3));
    let mut v = scene_value("dam-break");
    apply_sets(&mut v, &["eos={\"name\": \"iisph\", \"initial_guess\": \"last\"}".into()]).unwrap();
    assert_eq!(Scene::from_value(v).unwrap().methods.eos.params["initial_guess"], json!("last"));
}

/// A scene in the earlier flat format is refused with a message saying
/// where the field went; `eos = "isph"` says which names replaced it.
#[test]
fn a_flat_format_scene_gets_a_migration_error() {
    for (section, field, value, expect) in [
        ("methods", "alpha", json!(0.1), "{\"name\": \"artificial\""),
        ("methods", "xsph", json!(0.5), "methods.regularisation"),
        ("methods", "isph_scheme", json!("projection"), "isph_projection"),
        ("numerics", "wall_layers", json!(4), "\"layers\""),
        ("numerics", "background_pressure", json!(0.0), "\"tait\""),
        ("methods", "eos", json!("isph"), "\"iisph\""),
        ("methods", "density_diffusion", json!(0.1), "molteni_colagrossi"),
    ] {
        let mut v = scene_value("dam-break");
        v[section][field] = value;
        let e = error_of(v);
        assert!(e.contains(&format!("{section}.{field}")) && e.contains(expect), "{section}.{field}: {e}");
    }
}

/// `sph show` writes every parameter; what it writes parses back to the
/// same methods.
#[test]
fn a_filled_scene_round_trips() {
    for c in sph_cases::cases::CASES {
        let s = default_scene(c.name).unwrap();
        let filled = s.filled();
        assert!(
            filled.methods.viscosity.name != "artificial"
                || filled.methods.viscosity.params.contains_key("beta")
        );
        let back = Scene::from_json(&filled.to_json(), &[]).unwrap();
        assert_eq!(back.methods.resolve().unwrap(), s.methods.resolve().unwrap(), "{}", c.name);
    }
}

/// A swallowing scene that would need more particles than a run allows
/// (a tiny dx, or a pixel size of metres making the pharynx kilometres)
/// is a clean error naming dx, not an allocation failure (found by
/// `mutated_scenes_never_panic`: a capacity-overflow panic).
#[test]
fn a_swallowing_contour_with_too_many_points_is_an_error() {
    for (field, value) in [("dx", json!(1e-8)), ("pixel_size", json!(10.0))] {
        let mut v = scene_value("swallowing");
        v["numerics"]["t_end"] = json!(1e-4);
        v["output"]["vtk"] = json!(false);
        if field == "dx" {
            v["numerics"]["dx"] = value;
        } else {
            v["geometry"]["pixel_size"] = value;
        }
        let e = error_of(v);
        // refused on the fluid the first frame would hold, before the
        // contour is resampled at dx
        assert!(e.contains("numerics.dx") && e.contains("fluid particles, more than"), "{field}: {e}");
    }
}

/// A run needing more steps than `numerics.max_steps` is refused before it
/// starts, naming the field and what sets dt; a zero limit is refused.
#[test]
fn a_run_needing_more_than_max_steps_is_refused() {
    let mut v = scene_value("dam-break");
    v["numerics"]["dx"] = json!(0.1);
    v["numerics"]["dt"] = json!(1e-4);
    v["numerics"]["t_end"] = json!(1.0);
    v["numerics"]["max_steps"] = json!(1000);
    let e = error_of(v.clone());
    assert!(
        e.contains("numerics.max_steps = 1000") && e.contains("numerics.dt") && e.contains("1.00e4"),
        "{e}"
    );
    v["numerics"]["dt"] = json!(null);
    let e = error_of(v.clone());
    assert!(e.contains("numerics.max_steps") && e.contains("acoustic"), "{e}");
    v["numerics"]["max_steps"] = json!(0);
    assert!(error_of(v).contains("numerics.max_steps"));
    // optional in scene files: a scene without it takes the default
    let mut v = scene_value("dam-break");
    v["numerics"].as_object_mut().unwrap().remove("max_steps");
    assert_eq!(Scene::from_value(v).unwrap().numerics.max_steps, sph_cases::scene::DEFAULT_MAX_STEPS);
}

/// The ISPH scheme, its initial guess and its tolerances named in the
/// scene reach the model: `iisph` is the implicit scheme from the
/// projection's pressure, `initial_guess = last` starts from the last
/// one and `half_last` from half of it, `isph_projection` is the
/// projection, `dfsph` DFSPH.
#[test]
fn the_isph_scheme_named_in_the_scene_is_the_one_built() {
    use sph_eos::{AnyEos, Implicit, InitialGuess};
    let built = |sets: &[&str]| {
        let mut v = scene_value("dam-break");
        apply_sets(&mut v, &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
        let s = Scene::from_value(v).unwrap();
        sph_cases::runner::make_eos(&s, 10.0).unwrap()
    };
    let settings = |e: AnyEos| match e {
        AnyEos::Iisph(e) => e.settings,
        other => panic!("expected IISPH, got {other:?}"),
    };
    assert_eq!(settings(built(&["eos=iisph"])), Implicit::DEFAULT);
    assert_eq!(
        settings(built(&["eos=iisph", "initial_guess=last"])),
        Implicit { initial_guess: InitialGuess::Last, ..Implicit::DEFAULT }
    );
    assert_eq!(
        settings(built(&["eos=iisph", "initial_guess=half_last"])),
        Implicit { initial_guess: InitialGuess::HalfLast, ..Implicit::DEFAULT }
    );
    assert_eq!(
        settings(built(&[
            "eos=iisph",
            "mean_tolerance=1e-4",
            "max_tolerance=2e-3",
            "max_iterations=50",
            "omega=0.3",
            "cfl=0.25"
        ])),
        Implicit {
            mean_tolerance: 1e-4,
            max_tolerance: 2e-3,
            max_iterations: 50,
            omega: 0.3,
            cfl: 0.25,
            ..Implicit::DEFAULT
        }
    );
    assert!(matches!(built(&["eos=isph_projection"]), AnyEos::Projection(_)));
    let dfsph = |e: AnyEos| match e {
        AnyEos::Dfsph(e) => e.settings,
        other => panic!("expected DFSPH, got {other:?}"),
    };
    assert_eq!(dfsph(built(&["eos=dfsph"])), sph_eos::DfsphSettings::DEFAULT);
    assert_eq!(
        dfsph(built(&["eos=dfsph", "mean_tolerance=1e-4", "divergence_tolerance=2e-4", "cfl=0.3"])),
        sph_eos::DfsphSettings {
            mean_tolerance: 1e-4,
            divergence_tolerance: 2e-4,
            cfl: 0.3,
            ..sph_eos::DfsphSettings::DEFAULT
        }
    );
}

/// The committed method reference is the registries' own: regenerate it
/// with `cargo xtask docs` after registering or changing a method.
#[test]
fn the_committed_method_docs_match_the_registries() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/methods.md");
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == sph_cases::scene::methods_markdown(),
        "{} is not what the registries give: run `cargo xtask docs`",
        path.display()
    );
}

/// `examples/seed-dam-break.json` is the seed report's dam break as the
/// code builds it ([`sph_cases::cases::dam_break::seed_scene`]), and the
/// default dam break differs from it in the wall treatment, the density
/// diffusion, the particle regularisation and the sound speed only.
#[test]
fn the_seed_dam_break_example_is_the_seed_scene() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/seed-dam-break.json");
    let file: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    // as `sph show` writes a scene: every method parameter filled in
    let seed: Value =
        serde_json::from_str(&sph_cases::cases::dam_break::seed_scene(false).filled().to_json()).unwrap();
    assert_eq!(
        file, seed,
        "examples/seed-dam-break.json drifted from seed_scene: rewrite it with `sph show`"
    );
    assert_eq!(seed["methods"]["boundary"]["name"], json!("fixed_layers"));
    assert_eq!(seed["methods"]["density_diffusion"], json!("none"));
    assert_eq!(file["methods"]["eos"]["name"], json!("tait"));
    let mut default: Value =
        serde_json::from_str(&default_scene("dam-break").unwrap().filled().to_json()).unwrap();
    assert_eq!(default["methods"]["boundary"]["name"], json!("generalized_walls"));
    assert_eq!(default["methods"]["density_diffusion"]["name"], json!("antuono"));
    assert_eq!(default["methods"]["regularisation"][0]["name"], json!("delta_plus_shifting"));
    assert_eq!(seed["methods"]["regularisation"][0]["name"], json!("xsph"));
    // delta and alpha at 0.2 each (the seed's alpha is 0.1)
    assert_eq!(default["methods"]["density_diffusion"]["delta"], json!(0.2));
    assert_eq!(default["methods"]["viscosity"]["alpha"], json!(0.2));
    assert_eq!(seed["methods"]["viscosity"]["alpha"], json!(0.1));
    for field in ["boundary", "density_diffusion", "regularisation", "viscosity"] {
        default["methods"][field] = seed["methods"][field].clone();
    }
    // and in the sound speed: the seed's 10 sqrt(2 g H) of the lattice's
    // column (67 rows of 0.03 m), the default's derived by the case
    let h_lattice: f64 = 67.0 * 0.03;
    assert_eq!(seed["numerics"]["c0"], json!(10.0 * (2.0 * 9.81 * h_lattice).sqrt()));
    assert_eq!(default["numerics"]["c0"], Value::Null);
    default["numerics"]["c0"] = seed["numerics"]["c0"].clone();
    assert_eq!(default, seed);
}

/// `sph schema` documents every field of every case's default scene and
/// of every example scene (with its method parameters written out), and
/// prints each case's defaults as `sph show` has them.
#[test]
fn the_schema_documents_every_field_of_the_shipped_scenes() {
    use sph_cases::schema::{describe, leaf_paths, lookup};
    let mut scenes: Vec<(String, Value)> = CASES
        .iter()
        .map(|c| (c.name.to_string(), serde_json::to_value(default_scene(c.name).unwrap().filled()).unwrap()))
        .collect();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) == Some("json") {
            let s = Scene::from_json(&std::fs::read_to_string(&path).unwrap(), &[]).unwrap();
            scenes.push((path.display().to_string(), serde_json::to_value(s.filled()).unwrap()));
        }
    }
    let mut checked = 0;
    for (name, v) in &scenes {
        let case = v["case"].as_str().unwrap();
        for p in leaf_paths(v) {
            assert!(
                lookup(case, &p).is_some(),
                "{name}: `{p}` is not in the schema (sph-cases/src/schema.rs)"
            );
            checked += 1;
        }
    }
    assert!(checked > 200, "{checked} fields checked");
    // a field that is not in the format is not in the schema
    assert!(lookup("custom", "geometry.bodies[].colour").is_none());
    let text = describe(Some("dam-break")).unwrap();
    for line in ["numerics.dx", "geometry.column_width", "methods.kernel:"] {
        assert!(text.contains(line), "the schema text has {line}");
    }
    let dx = default_scene("dam-break").unwrap().numerics.dx;
    assert!(
        text.lines().any(|l| l.trim_start().starts_with("numerics.dx") && l.contains(&format!(" {dx} "))),
        "the default dx {dx} is printed"
    );
    assert!(describe(Some("nonsense")).unwrap_err().to_string().contains("unknown case"));
}
