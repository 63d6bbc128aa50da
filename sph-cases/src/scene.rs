//! Scene files: JSON (serde) with the case name, its geometry, the
//! numerical parameters and the methods chosen by name.
//!
//! ```json
//! { "case": "dam-break",
//!   "geometry": { "column_width": 1.0, ... },
//!   "numerics": { "dx": 0.03, "h_over_dx": 1.3, ... },
//!   "methods":  { "kernel": "cubic_spline", "eos": "tait", "boundary": "fixed_layers", ... },
//!   "output":   { "vtk": true, "csv_snapshots": false } }
//! ```
//!
//! Unknown fields and names are errors that list what is accepted; every
//! number is range-checked with a message naming the field, the value and
//! the reason. `--set key=value` edits a scene before it is parsed: `key` is
//! a dotted path (`numerics.dx`) or a bare field name found in exactly one
//! section (`dx`, `eos`).

use serde::{Deserialize, Serialize};
use serde_json::Value;
use sph_core::diffusion::NoDiffusion;
use sph_core::registry::{self, MethodSpec, ParamValues, RawValue};
use sph_core::{methods, DensityDiffusion, Registered, Result, SphError};

/// Numerical parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// Particle spacing (m).
    pub dx: f64,
    /// Smoothing length over spacing.
    pub h_over_dx: f64,
    /// Rest density (kg/m^3).
    pub rho0: f64,
    /// Speed of sound (m/s); `null`: the case's default (10 x its reference speed).
    pub c0: Option<f64>,
    /// Gravity magnitude (m/s^2), pointing down the last axis.
    pub gravity: f64,
    /// End time (s).
    pub t_end: f64,
    /// Time step (s); `null`: the stability limit.
    pub dt: Option<f64>,
    /// Interval between diagnostics rows (s).
    pub output_every: f64,
    /// Interval between snapshots (VTK, CSV) (s).
    pub snapshot_every: f64,
    /// The run stops when |rho/rho0 - 1| exceeds this.
    pub max_density_error: f64,
    /// Verlet skin of the neighbour lists as a fraction of the kernel
    /// support (0: search the cell list every evaluation); results differ
    /// only in round-off. Optional in scene files (default 0.2).
    #[serde(default = "default_neighbour_skin")]
    pub neighbour_skin: f64,
    /// Largest number of time steps the run may need (`t_end / dt` at the
    /// start): a scene needing more is refused before it starts, naming
    /// this field, instead of running for hours (a mistyped viscosity can
    /// make the viscous time step 1e-10 s). Optional in scene files
    /// (default [`DEFAULT_MAX_STEPS`]).
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    /// Simulated time between checkpoints (s), from which `sph run
    /// --resume` continues a run; `null` (the default): one at each
    /// snapshot. Optional in scene files.
    #[serde(default)]
    pub checkpoint_every: Option<f64>,
    /// A fluid particle that leaves the scene's bounds (over an open side,
    /// or through a wall) is taken out of the run and counted
    /// (`particles_out` in the summary, each one in `particles_out.csv`);
    /// once more than this many are out, the next one stops the run.
    /// `null` (the default): no limit; 0: the first one stops the run.
    /// Optional in scene files.
    #[serde(default)]
    pub max_particles_out: Option<usize>,
}

/// Default of [`Numerics::max_steps`]: ten times the longest run of `cargo
/// xtask validate` and then some.
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000;

fn default_neighbour_skin() -> f64 {
    sph_core::DEFAULT_NEIGHBOUR_SKIN
}

fn default_max_steps() -> u64 {
    DEFAULT_MAX_STEPS
}

/// One method chosen in a scene: its registered name and the parameters
/// written beside it. In JSON a bare name (`"cubic_spline"`) or an object
/// (`{"name": "artificial", "alpha": 0.1}`).
#[derive(Debug, Clone, PartialEq)]
pub struct MethodChoice {
    /// The registered name.
    pub name: String,
    /// Its parameters as given (checked against the registry by
    /// [`Methods::resolve`]).
    pub params: serde_json::Map<String, Value>,
}

impl MethodChoice {
    /// A method with no parameters given (all defaults).
    pub fn named(name: &str) -> Self {
        Self { name: name.into(), params: serde_json::Map::new() }
    }

    /// A method with parameters.
    pub fn with(name: &str, params: Value) -> Self {
        let params = params.as_object().cloned().expect("parameters are a JSON object");
        Self { name: name.into(), params }
    }

    fn to_value(&self) -> Value {
        if self.params.is_empty() {
            return Value::String(self.name.clone());
        }
        let mut m = serde_json::Map::new();
        m.insert("name".into(), Value::String(self.name.clone()));
        m.extend(self.params.clone());
        Value::Object(m)
    }

    fn from_value(field: &str, v: &Value) -> Result<Self> {
        match v {
            Value::String(name) => Ok(Self::named(name)),
            Value::Object(o) => {
                let name = o.get("name").and_then(Value::as_str).ok_or_else(|| {
                    SphError::invalid(
                        field,
                        short(v),
                        "a method is a name or an object with a \"name\" field",
                    )
                })?;
                let mut params = o.clone();
                params.remove("name");
                Ok(Self { name: name.into(), params })
            }
            other => Err(SphError::invalid(
                field,
                short(other),
                "a method is a name or an object with a \"name\" field",
            )),
        }
    }

    /// Check name and parameters against `family`.
    fn resolve(&self, field: &str, family: &[MethodSpec]) -> Result<ParamValues> {
        let spec = registry::find(field, family, &self.name)?;
        let given: Vec<(&str, RawValue)> = self.params.iter().map(|(k, v)| (k.as_str(), raw(v))).collect();
        registry::parse_params(field, spec, &given)
    }

    /// The same method with every parameter written out (defaults filled).
    fn filled(&self, family: &[MethodSpec]) -> Self {
        let mut out = self.clone();
        if let Some(spec) = family.iter().find(|m| m.name == self.name) {
            for p in spec.params {
                out.params.entry(p.name.to_string()).or_insert_with(|| match p.default_value() {
                    RawValue::Number(x) => serde_json::json!(x),
                    RawValue::Name(s) => Value::String(s),
                    _ => Value::Null,
                });
            }
        }
        out
    }
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.len() > 80 {
        format!("{}...", &s[..s.char_indices().nth(77).map_or(s.len(), |(i, _)| i)])
    } else {
        s
    }
}

fn raw(v: &Value) -> RawValue {
    match v {
        Value::Number(n) => RawValue::Number(n.as_f64().unwrap_or(f64::NAN)),
        Value::String(s) => RawValue::Name(s.clone()),
        Value::Null => RawValue::Null,
        other => RawValue::Other(short(other)),
    }
}

impl Serialize for MethodChoice {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.to_value().serialize(s)
    }
}

impl<'de> Deserialize<'de> for MethodChoice {
    fn deserialize<De: serde::Deserializer<'de>>(d: De) -> std::result::Result<Self, De::Error> {
        let v = Value::deserialize(d)?;
        Self::from_value("method", &v).map_err(serde::de::Error::custom)
    }
}

/// The method families of a scene's `methods` section: the field, what
/// `sph list` calls it, and its registry.
pub fn family(field: &str) -> Option<Vec<MethodSpec>> {
    Some(match field {
        "kernel" => sph_kernels::KERNELS.to_vec(),
        "eos" => sph_eos::EOS.iter().map(|e| e.spec).collect(),
        "boundary" => sph_boundary::BOUNDARIES.to_vec(),
        "integrator" => sph_integrate::INTEGRATORS.iter().map(|e| e.spec).collect(),
        "viscosity" => methods::VISCOSITIES.to_vec(),
        "density" => methods::DENSITIES.to_vec(),
        "density_diffusion" => methods::DENSITY_DIFFUSIONS.to_vec(),
        "regularisation" => methods::REGULARISATIONS.to_vec(),
        "pressure_gradient" => methods::PRESSURE_GRADIENTS.to_vec(),
        _ => return None,
    })
}

/// The fields of `methods`, in the order `sph list` prints them.
pub const FAMILIES: &[&str] = &[
    "kernel",
    "eos",
    "boundary",
    "integrator",
    "viscosity",
    "density",
    "density_diffusion",
    "regularisation",
    "pressure_gradient",
];

/// Methods, each chosen by name with its own parameters beside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Methods {
    /// Kernel (`sph list`).
    pub kernel: MethodChoice,
    /// Equation of state or incompressible scheme.
    pub eos: MethodChoice,
    /// Wall model.
    pub boundary: MethodChoice,
    /// Time integrator.
    pub integrator: MethodChoice,
    /// Viscosity model.
    pub viscosity: MethodChoice,
    /// Density treatment: `continuity` or `summation`.
    pub density: MethodChoice,
    /// Density diffusion (continuity density only).
    #[serde(default = "no_diffusion")]
    pub density_diffusion: MethodChoice,
    /// Particle regularisation terms, each at most once (XSPH, shifting).
    #[serde(default)]
    pub regularisation: Vec<MethodChoice>,
    /// Pressure gradient; `null`: symmetric, except the corrected
    /// difference for the ISPH projection.
    #[serde(default)]
    pub pressure_gradient: Option<MethodChoice>,
}

fn no_diffusion() -> MethodChoice {
    MethodChoice::named(NoDiffusion::SPEC.name)
}

/// Every family's methods with their parameters, as `sph list` prints
/// them (read from the registries).
pub fn describe_methods() -> String {
    let mut s =
        String::from("methods (scene field: name, then its parameters with unit, range and default):\n");
    for f in FAMILIES {
        s.push_str(&registry::describe_family(&format!("methods.{f}"), &family(f).expect("a known family")));
    }
    s
}

/// Every family's methods as a Markdown page (`docs/methods.md`, written
/// by `cargo xtask docs`; a test keeps the committed copy equal to this).
pub fn methods_markdown() -> String {
    let mut s = String::from(
        "# Methods\n\nEvery method a scene can name, by family, with its parameters (unit, range, default). \
         Generated from the registries by `cargo xtask docs`; `sph list` prints the same.\n",
    );
    for f in FAMILIES {
        s.push_str(&format!("\n## `methods.{f}`\n\n| name | what it is | parameters |\n|---|---|---|\n"));
        for m in family(f).expect("a known family") {
            let params: Vec<String> = m
                .params
                .iter()
                .map(|p| {
                    let unit = if p.unit.is_empty() || p.unit == "1" {
                        String::new()
                    } else {
                        format!(" [{}]", p.unit)
                    };
                    format!("`{}`{unit}: {} ({})", p.name, p.description, p.describe_range())
                })
                .collect();
            let params = if params.is_empty() { "none".to_string() } else { params.join("<br>") };
            s.push_str(&format!(
                "| `{}` | {} | {} |\n",
                m.name,
                m.description.replace('|', "\\|"),
                params.replace('|', "\\|")
            ));
        }
    }
    s
}

/// The methods of a scene, checked against their registries.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedMethods {
    /// Kernel.
    pub kernel: ParamValues,
    /// Equation of state.
    pub eos: ParamValues,
    /// Wall model.
    pub boundary: ParamValues,
    /// Integrator.
    pub integrator: ParamValues,
    /// Viscosity.
    pub viscosity: ParamValues,
    /// Density treatment.
    pub density: ParamValues,
    /// Density diffusion.
    pub density_diffusion: ParamValues,
    /// Regularisation terms.
    pub regularisation: Vec<ParamValues>,
    /// Pressure gradient (`None`: by the EOS).
    pub pressure_gradient: Option<ParamValues>,
}

impl Methods {
    /// Check every name and parameter against the registries; errors name
    /// the field (`methods.viscosity.nu`).
    pub fn resolve(&self) -> Result<ResolvedMethods> {
        let fam = |f: &str| family(f).expect("a known family");
        let one = |f: &str, c: &MethodChoice| c.resolve(&format!("methods.{f}"), &fam(f));
        let mut regularisation = Vec::new();
        for (k, c) in self.regularisation.iter().enumerate() {
            let p = c.resolve(&format!("methods.regularisation[{k}]"), &fam("regularisation"))?;
            if regularisation.iter().any(|q: &ParamValues| q.spec.name == p.spec.name) {
                return Err(SphError::invalid(
                    format!("methods.regularisation[{k}]"),
                    format!("\"{}\"", c.name),
                    "listed twice",
                ));
            }
            regularisation.push(p);
        }
        let r = ResolvedMethods {
            kernel: one("kernel", &self.kernel)?,
            eos: one("eos", &self.eos)?,
            boundary: one("boundary", &self.boundary)?,
            integrator: one("integrator", &self.integrator)?,
            viscosity: one("viscosity", &self.viscosity)?,
            density: one("density", &self.density)?,
            density_diffusion: one("density_diffusion", &self.density_diffusion)?,
            regularisation,
            pressure_gradient: self
                .pressure_gradient
                .as_ref()
                .map(|c| one("pressure_gradient", c))
                .transpose()?,
        };
        if r.density.spec.name == methods::DENSITY_SUMMATION.name
            && DensityDiffusion::from_params(&r.density_diffusion)?.is_active()
        {
            return Err(SphError::invalid(
                "methods.density_diffusion",
                format!("\"{}\"", r.density_diffusion.spec.name),
                "diffuses the continuity equation; methods.density is summation: use \"none\"",
            ));
        }
        let scheme = match r.eos.spec.name {
            n if n == sph_eos::Iisph::SPEC.name => Some("the implicit ISPH scheme"),
            n if n == sph_eos::Dfsph::SPEC.name => Some("DFSPH"),
            _ => None,
        };
        if let Some(scheme) = scheme {
            if r.pressure_gradient.as_ref().is_some_and(|g| g.spec.name == methods::GRADIENT_DIFFERENCE.name)
            {
                return Err(SphError::invalid(
                    "methods.pressure_gradient",
                    "\"difference\"",
                    format!("{scheme} solves for the symmetric pressure force: use \"symmetric\" or null"),
                ));
            }
        }
        let incompressible =
            [sph_eos::Iisph::SPEC.name, sph_eos::Dfsph::SPEC.name, sph_eos::Projection::SPEC.name]
                .contains(&r.eos.spec.name);
        if incompressible && r.boundary.spec.name == sph_boundary::LENNARD_JONES.name {
            return Err(SphError::invalid(
                "methods.boundary",
                "\"lennard_jones\"",
                format!(
                    "Lennard-Jones walls take no part in the pressure solve of an incompressible scheme \
                     (methods.eos is \"{}\"): the fluid along them reads as a free surface (p = 0) and \
                     falls into the walls; use fixed_layers, generalized_walls, ghost_free_slip or ghost_no_slip",
                    r.eos.spec.name
                ),
            ));
        }
        Ok(r)
    }

    /// The same methods with every parameter written out.
    pub fn filled(&self) -> Self {
        let fam = |f: &str| family(f).expect("a known family");
        Self {
            kernel: self.kernel.filled(&fam("kernel")),
            eos: self.eos.filled(&fam("eos")),
            boundary: self.boundary.filled(&fam("boundary")),
            integrator: self.integrator.filled(&fam("integrator")),
            viscosity: self.viscosity.filled(&fam("viscosity")),
            density: self.density.filled(&fam("density")),
            density_diffusion: self.density_diffusion.filled(&fam("density_diffusion")),
            regularisation: self.regularisation.iter().map(|c| c.filled(&fam("regularisation"))).collect(),
            pressure_gradient: self.pressure_gradient.as_ref().map(|c| c.filled(&fam("pressure_gradient"))),
        }
    }

    /// The wall-particle layers of the scene's walls: the `layers` of a
    /// wall model that takes them (fixed layers, generalized walls), else
    /// the fixed-layer default (cases size their bounds with it).
    pub fn wall_layers(&self) -> usize {
        let p = self
            .resolve()
            .map(|r| r.boundary)
            .ok()
            .filter(|b| b.spec.params.iter().any(|q| q.name == "layers"))
            .unwrap_or_else(|| ParamValues::defaults(&sph_boundary::FIXED_LAYERS));
        p.number("layers") as usize
    }
}

impl Default for Methods {
    /// The seed's WCSPH formulation: cubic spline, Tait, 4 fixed wall
    /// layers, leapfrog, artificial viscosity alpha = 0.1, continuity
    /// density, XSPH 0.5.
    fn default() -> Self {
        Self {
            kernel: MethodChoice::named(<sph_kernels::CubicSpline as Registered>::SPEC.name),
            eos: MethodChoice::named(sph_eos::Tait::SPEC.name),
            boundary: MethodChoice::with(sph_boundary::FIXED_LAYERS.name, serde_json::json!({"layers": 4})),
            integrator: MethodChoice::named(<sph_integrate::Leapfrog<()> as Registered>::SPEC.name),
            viscosity: MethodChoice::with(
                sph_core::viscosity::ArtificialViscosity::SPEC.name,
                serde_json::json!({"alpha": 0.1, "beta": 0.0}),
            ),
            density: MethodChoice::named(methods::DENSITY_CONTINUITY.name),
            density_diffusion: no_diffusion(),
            regularisation: vec![MethodChoice::with(
                sph_core::regularisation::Xsph::SPEC.name,
                serde_json::json!({"epsilon": 0.5}),
            )],
            pressure_gradient: None,
        }
    }
}

/// What to write besides diagnostics and the summary; a field left out
/// takes its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputOptions {
    /// VTK snapshots with a `.pvd` index.
    pub vtk: bool,
    /// `snapshot_NNNNN.csv` files.
    pub csv_snapshots: bool,
}

impl Default for OutputOptions {
    fn default() -> Self {
        Self { vtk: true, csv_snapshots: false }
    }
}

/// A whole scene. `geometry` is case-specific and parsed by the case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Case name.
    pub case: String,
    /// Case geometry (case-specific fields).
    pub geometry: Value,
    /// Numerical parameters.
    pub numerics: Numerics,
    /// Methods.
    pub methods: Methods,
    /// Output switches.
    #[serde(default)]
    pub output: OutputOptions,
    /// The folder of the scene file it was read from: files that the
    /// scene names by a relative path (a body's keyframes) are found
    /// there. `None` (a built-in case's scene): the working directory.
    /// Not part of the scene's JSON.
    #[serde(skip)]
    pub dir: Option<std::path::PathBuf>,
}

/// The most snapshots (and checkpoints) a run may write.
pub const MAX_SNAPSHOTS: f64 = 1e4;

fn positive(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SphError::invalid(field, v, "must be finite and > 0"))
    }
}

fn in_range(field: &str, v: f64, lo: f64, hi: f64, why: &str) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(SphError::invalid(
            field,
            v,
            format!("must be in [{}, {}]: {why}", sph_core::short_number(lo), sph_core::short_number(hi)),
        ))
    }
}

/// Fields of the flat format (before methods carried their own
/// parameters), and where each went.
const MOVED: &[(&str, &str, &str)] = &[
    ("numerics", "wall_layers", "methods.boundary: {\"name\": \"fixed_layers\", \"layers\": 4}"),
    ("numerics", "background_pressure", "methods.eos: {\"name\": \"tait\", \"background_pressure\": 0}"),
    ("methods", "alpha", "methods.viscosity: {\"name\": \"artificial\", \"alpha\": 0.1, \"beta\": 0}"),
    ("methods", "beta", "methods.viscosity: {\"name\": \"artificial\", \"alpha\": 0.1, \"beta\": 0}"),
    ("methods", "nu", "methods.viscosity: {\"name\": \"laminar\", \"nu\": 1e-6}"),
    ("methods", "xsph", "methods.regularisation: [{\"name\": \"xsph\", \"epsilon\": 0.5}]"),
    ("methods", "shifting", "methods.regularisation: [{\"name\": \"shifting\", \"coefficient\": 2}]"),
    ("methods", "lj_strength", "methods.boundary: {\"name\": \"lennard_jones\", \"strength\": null}"),
    ("methods", "isph_scheme", "methods.eos: \"iisph\" or \"isph_projection\""),
    (
        "methods",
        "isph_initial_guess",
        "methods.eos: {\"name\": \"iisph\", \"initial_guess\": \"projection\"}",
    ),
    (
        "methods",
        "isph_surface_threshold",
        "methods.eos: {\"name\": \"isph_projection\", \"surface_threshold\": 0.75}",
    ),
    ("methods", "isph_solver", "methods.eos: {\"name\": \"isph_projection\", \"solver\": \"cholesky\"}"),
    ("methods", "isph_walls", "methods.eos: {\"name\": \"isph_projection\", \"walls\": \"unknowns\"}"),
    (
        "methods",
        "isph_density_relaxation",
        "methods.eos: {\"name\": \"isph_projection\", \"density_relaxation\": 0.05}",
    ),
];

/// A scene in the flat format of earlier versions is refused with a
/// message saying where its field went (no guessing).
fn check_not_flat(value: &Value) -> Result<()> {
    for (section, field, now) in MOVED {
        if value.get(section).and_then(|s| s.get(field)).is_some() {
            return Err(SphError::invalid(
                format!("{section}.{field}"),
                short(&value[section][field]),
                format!(
                    "this scene is in the old flat format: method parameters now live with their method, \
                     as in {now} (`sph show CASE` prints a scene in the current format)"
                ),
            ));
        }
    }
    let m = value.get("methods");
    if m.and_then(|m| m.get("density_diffusion")).is_some_and(Value::is_number) {
        return Err(SphError::invalid(
            "methods.density_diffusion",
            short(&m.expect("present")["density_diffusion"]),
            "this scene is in the old flat format: use {\"name\": \"molteni_colagrossi\", \"delta\": 0.1} or \"none\"",
        ));
    }
    if m.and_then(|m| m.get("eos")).and_then(Value::as_str) == Some("isph") {
        return Err(SphError::invalid(
            "methods.eos",
            "\"isph\"",
            "the ISPH schemes have their own names now: \"iisph\" (implicit, the former default) or \"isph_projection\"",
        ));
    }
    Ok(())
}

impl Scene {
    /// Parse JSON text (with `--set` edits applied first).
    pub fn from_json(text: &str, sets: &[String]) -> Result<Self> {
        let mut value = parse_json_unique(text).map_err(|e| SphError::InvalidParameter {
            field: "scene".into(),
            value: "(JSON)".into(),
            reason: e.to_string(),
        })?;
        apply_sets(&mut value, sets)?;
        Self::from_value(value)
    }

    /// Read a scene file and apply `sets`; the scene's relative paths are
    /// then found beside the file ([`Scene::dir`]).
    pub fn from_file(path: &std::path::Path, sets: &[String]) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| SphError::io(path, e))?;
        let mut scene = Self::from_json(&text, sets)?;
        scene.dir = Some(path.parent().map(std::path::Path::to_path_buf).unwrap_or_default());
        Ok(scene)
    }

    /// Parse a JSON value.
    pub fn from_value(value: Value) -> Result<Self> {
        check_not_flat(&value)?;
        let scene: Scene = deserialize_at("", &value)?;
        scene.validate()?;
        Ok(scene)
    }

    /// Where a path that the scene names is: as given if absolute, else
    /// in the scene file's folder ([`Scene::dir`]).
    pub fn resolve(&self, path: &str) -> std::path::PathBuf {
        match &self.dir {
            Some(d) if std::path::Path::new(path).is_relative() => d.join(path),
            _ => std::path::PathBuf::from(path),
        }
    }

    /// The same scene with every method parameter written out (defaults
    /// filled), as `sph show` prints it.
    pub fn filled(&self) -> Self {
        Self { methods: self.methods.filled(), ..self.clone() }
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a scene always serialises")
    }

    /// Range-check every number and look up every name.
    pub fn validate(&self) -> Result<()> {
        let n = &self.numerics;
        // the ranges keep every product of the step finite (rho^2, c0^2 rho0,
        // the kernel's 1/h^D) with room for any physical scene in SI or
        // in scaled units
        in_range("numerics.dx", n.dx, 1e-9, 1e3, "particle spacing (m)")?;
        in_range("numerics.h_over_dx", n.h_over_dx, 0.5, 4.0, "kernels need 0.5 <= h/dx <= 4")?;
        in_range("numerics.rho0", n.rho0, 1e-3, 1e5, "rest density (kg/m^3)")?;
        if let Some(c0) = n.c0 {
            in_range("numerics.c0", c0, 1e-6, 1e5, "speed of sound (m/s)")?;
        }
        if n.gravity != 0.0 {
            in_range("numerics.gravity", n.gravity, 1e-6, 1e4, "magnitude of g (m/s^2), or 0 for none")?;
        }
        in_range("numerics.t_end", n.t_end, 1e-12, 1e9, "end time (s)")?;
        if let Some(dt) = n.dt {
            positive("numerics.dt", dt)?;
        }
        positive("numerics.output_every", n.output_every)?;
        positive("numerics.snapshot_every", n.snapshot_every)?;
        if n.t_end / n.output_every > 1e6 {
            return Err(SphError::invalid(
                "numerics.output_every",
                n.output_every,
                format!("gives more than 1e6 diagnostics rows up to t_end = {}", n.t_end),
            ));
        }
        // each snapshot rewrites the .pvd index, the running summary and
        // the manifest, which list every snapshot so far, so their writes
        // grow as the square of the count: at 1e4 the index adds up to
        // about 4 GB over a run (80 bytes a line), at 1e5 to 400 GB; a
        // checkpoint writes the whole state
        if n.t_end / n.snapshot_every > MAX_SNAPSHOTS {
            return Err(SphError::invalid(
                "numerics.snapshot_every",
                n.snapshot_every,
                format!("gives more than {MAX_SNAPSHOTS:e} snapshots up to t_end = {}", n.t_end),
            ));
        }
        if let Some(c) = n.checkpoint_every {
            positive("numerics.checkpoint_every", c)?;
            if n.t_end / c > MAX_SNAPSHOTS {
                return Err(SphError::invalid(
                    "numerics.checkpoint_every",
                    c,
                    format!("gives more than {MAX_SNAPSHOTS:e} checkpoints up to t_end = {}", n.t_end),
                ));
            }
        }
        in_range("numerics.max_density_error", n.max_density_error, 1e-9, 1.0, "a relative density error")?;
        in_range("numerics.neighbour_skin", n.neighbour_skin, 0.0, 1.0, "a fraction of the kernel support")?;
        if n.max_steps == 0 {
            return Err(SphError::invalid("numerics.max_steps", 0, "must be > 0"));
        }
        self.methods.resolve()?;
        Ok(())
    }

    /// The smoothing length.
    pub fn h(&self) -> f64 {
        self.numerics.h_over_dx * self.numerics.dx
    }

    /// Case geometry as its own type (unknown fields are errors).
    pub fn geometry<G: for<'de> Deserialize<'de>>(&self) -> Result<G> {
        deserialize_at("geometry", &self.geometry)
    }
}

/// Deserialise `value`, the scene's section at `prefix` (`""`: the whole
/// scene), into `T`; an error names the field that failed by its dotted
/// path from the scene's root (`numerics.dx`, `geometry.fluid.0.velocity`,
/// the form `--set` takes), with its value, as serde alone does not
/// (serde_path_to_error tracks the path).
fn deserialize_at<T: for<'de> Deserialize<'de>>(prefix: &str, value: &Value) -> Result<T> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let mut at = Some(value);
        let mut field = prefix.to_string();
        for segment in e.path().iter() {
            use serde_path_to_error::Segment;
            let name = match segment {
                Segment::Map { key } => {
                    at = at.and_then(|v| v.get(key.as_str()));
                    key.clone()
                }
                Segment::Seq { index } => {
                    at = at.and_then(|v| v.get(*index));
                    index.to_string()
                }
                Segment::Enum { variant } => variant.clone(),
                Segment::Unknown => continue,
            };
            if !field.is_empty() {
                field.push('.');
            }
            field.push_str(&name);
        }
        SphError::InvalidParameter {
            field: if field.is_empty() { "scene".into() } else { field },
            value: at.map_or_else(|| "(JSON)".into(), short),
            reason: e.into_inner().to_string(),
        }
    })
}

const DUPLICATE: &str = "duplicate key";

/// Parse JSON, refusing an object that names a key twice (serde_json
/// would keep the last one silently, and a scene edited by hand can hold
/// both an old and a new value of one field).
pub fn parse_json_unique(text: &str) -> serde_json::Result<Value> {
    use serde::de::{Deserializer, Error, MapAccess, SeqAccess, Visitor};
    struct Unique;
    impl<'de> Deserialize<'de> for Unique {
        fn deserialize<De: Deserializer<'de>>(d: De) -> std::result::Result<Self, De::Error> {
            d.deserialize_any(UniqueVisitor)
        }
    }
    struct UniqueVisitor;
    impl<'de> Visitor<'de> for UniqueVisitor {
        type Value = Unique;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a JSON value")
        }
        fn visit_map<M: MapAccess<'de>>(self, mut map: M) -> std::result::Result<Unique, M::Error> {
            let mut seen = std::collections::BTreeSet::new();
            while let Some(key) = map.next_key::<String>()? {
                if !seen.insert(key.clone()) {
                    return Err(M::Error::custom(format!("{DUPLICATE} \"{key}\" in one object")));
                }
                map.next_value::<Unique>()?;
            }
            Ok(Unique)
        }
        fn visit_seq<S: SeqAccess<'de>>(self, mut seq: S) -> std::result::Result<Unique, S::Error> {
            while seq.next_element::<Unique>()?.is_some() {}
            Ok(Unique)
        }
        fn visit_bool<E>(self, _: bool) -> std::result::Result<Unique, E> {
            Ok(Unique)
        }
        fn visit_i64<E>(self, _: i64) -> std::result::Result<Unique, E> {
            Ok(Unique)
        }
        fn visit_u64<E>(self, _: u64) -> std::result::Result<Unique, E> {
            Ok(Unique)
        }
        fn visit_f64<E>(self, _: f64) -> std::result::Result<Unique, E> {
            Ok(Unique)
        }
        fn visit_str<E>(self, _: &str) -> std::result::Result<Unique, E> {
            Ok(Unique)
        }
        fn visit_unit<E>(self) -> std::result::Result<Unique, E> {
            Ok(Unique)
        }
    }
    let mut de = serde_json::Deserializer::from_str(text);
    Unique::deserialize(&mut de)?;
    de.end()?;
    serde_json::from_str(text)
}

/// Apply `key=value` edits. The value is read as JSON if it parses (`0.01`,
/// `null`, `true`, `"x"`, `{"name": "laminar", "nu": 1e-6}`), else as a
/// string (`eos=tait`). `key` is a dotted path (`numerics.dx`,
/// `methods.viscosity.nu`, `methods.regularisation.shifting.coefficient`:
/// a list of methods is indexed by name, and an entry is added if absent,
/// or removed by `null`), or a bare name: a field of one section (`dx`,
/// `viscosity`), or a parameter of one of the scene's chosen methods (`nu`
/// when the viscosity is `laminar`). Setting a method by name
/// (`viscosity=laminar`) drops the parameters of the one it replaces.
/// Other lists are entered by an entry's name or index
/// (`geometry.bodies.wedge.fill`, `geometry.fluid.0.velocity`), and a
/// field the scene leaves out may be set where `sph schema` documents it.
pub fn apply_sets(value: &mut Value, sets: &[String]) -> Result<()> {
    for set in sets {
        let (key, raw) =
            set.split_once('=').ok_or_else(|| SphError::invalid("--set", set, "expected key=value"))?;
        let key = key.trim();
        let new = match parse_json_unique(raw.trim()) {
            Ok(v) => v,
            Err(e) if e.to_string().starts_with(DUPLICATE) => {
                return Err(SphError::invalid(format!("--set {key}"), raw.trim(), e.to_string()))
            }
            Err(_) => Value::String(raw.trim().to_string()),
        };
        let path = resolve_path(value, key)?;
        set_path(value, key, &path, new)?;
    }
    Ok(())
}

/// The registered name of a method value (a name or an object with one).
fn method_name(v: &Value) -> Option<&str> {
    match v {
        Value::String(s) => Some(s),
        Value::Object(o) => o.get("name").and_then(Value::as_str),
        _ => None,
    }
}

/// The full path that `key` names in `scene` (see [`apply_sets`]).
fn resolve_path(scene: &Value, key: &str) -> Result<Vec<String>> {
    let obj = scene.as_object().ok_or_else(|| SphError::invalid("scene", "(JSON)", "must be an object"))?;
    let parts: Vec<String> = key.split('.').map(str::to_string).collect();
    let first = &parts[0];
    if obj.contains_key(first) {
        return Ok(parts);
    }
    // a documented field of a section that the scene file leaves out
    // (`output.vtk` in a file without `output`)
    let case = obj.get("case").and_then(Value::as_str).unwrap_or_default();
    if parts.len() > 1 && crate::schema::lookup(case, key).is_some() {
        return Ok(parts);
    }
    let sections: Vec<&String> = obj
        .iter()
        .filter(|(_, v)| v.as_object().is_some_and(|o| o.contains_key(first)))
        .map(|(k, _)| k)
        .collect();
    match sections.as_slice() {
        [one] => return Ok(std::iter::once(one.to_string()).chain(parts).collect()),
        [] => {}
        many => {
            return Err(SphError::invalid(
                "--set",
                key,
                format!(
                    "ambiguous; write one of {}",
                    many.iter().map(|s| format!("{s}.{key}")).collect::<Vec<_>>().join(", ")
                ),
            ))
        }
    }
    if parts.len() == 1 {
        // a parameter of a chosen method
        let mut found = Vec::new();
        if let Some(m) = obj.get("methods").and_then(Value::as_object) {
            for (slot, v) in m {
                let Some(fam) = family(slot) else { continue };
                let entries: Vec<&Value> = match v {
                    Value::Array(list) => list.iter().collect(),
                    other => vec![other],
                };
                for e in entries {
                    let Some(name) = method_name(e) else { continue };
                    if fam.iter().any(|spec| spec.name == name && spec.param(first).is_some()) {
                        let mut path = vec!["methods".to_string(), slot.clone()];
                        if v.is_array() {
                            path.push(name.to_string());
                        }
                        path.push(first.clone());
                        found.push(path);
                    }
                }
            }
        }
        match found.len() {
            1 => return Ok(found.pop().expect("one")),
            0 => {}
            _ => {
                return Err(SphError::invalid(
                    "--set",
                    key,
                    format!(
                        "ambiguous; write one of {}",
                        found.iter().map(|p| p.join(".")).collect::<Vec<_>>().join(", ")
                    ),
                ))
            }
        }
        // a parameter of a method the scene does not use
        for f in FAMILIES {
            for spec in family(f).expect("a known family") {
                if spec.param(first).is_some() {
                    let current = obj.get("methods").and_then(|m| m.get(*f)).map(short).unwrap_or_default();
                    return Err(SphError::invalid(
                        "--set",
                        key,
                        format!(
                            "`{first}` is a parameter of {f} `{}`, but methods.{f} is {current}: choose it first \
                             (--set {f}={} --set {first}=...)",
                            spec.name, spec.name
                        ),
                    ));
                }
            }
        }
    }
    let mut known: Vec<String> = Vec::new();
    for (s, v) in obj {
        if let Some(o) = v.as_object() {
            known.extend(o.keys().map(|k| format!("{s}.{k}")));
        }
    }
    Err(SphError::invalid("--set", key, format!("no such field; known: {}", known.join(", "))))
}

/// Put `new` at `path` (from [`resolve_path`]).
fn set_path(scene: &mut Value, key: &str, path: &[String], new: Value) -> Result<()> {
    if path.len() >= 3 && path[0] == "methods" && family(&path[1]).is_some() {
        let methods = scene
            .get_mut("methods")
            .and_then(Value::as_object_mut)
            .ok_or_else(|| SphError::invalid("--set", key, "the scene has no `methods` section"))?;
        let slot = methods
            .get_mut(&path[1])
            .ok_or_else(|| SphError::invalid("--set", key, format!("no field methods.{}", path[1])))?;
        let (target, rest) = if let Value::Array(list) = slot {
            // a list of methods, indexed by name
            let name = &path[2];
            let k = match list.iter().position(|e| method_name(e) == Some(name)) {
                Some(k) => k,
                None => {
                    list.push(Value::String(name.clone()));
                    list.len() - 1
                }
            };
            if path.len() == 3 {
                if new.is_null() {
                    list.remove(k);
                } else {
                    list[k] = new;
                }
                return Ok(());
            }
            (&mut list[k], &path[3..])
        } else {
            (slot, &path[2..])
        };
        if rest.len() != 1 {
            return Err(SphError::invalid("--set", key, "a method parameter is one level below the method"));
        }
        if let Value::String(name) = target {
            *target = serde_json::json!({ "name": name.clone() });
        }
        let o = target
            .as_object_mut()
            .ok_or_else(|| SphError::invalid("--set", key, "the method is neither a name nor an object"))?;
        o.insert(rest[0].clone(), new);
        return Ok(());
    }
    let case = scene.get("case").and_then(Value::as_str).unwrap_or_default().to_string();
    // the path as the schema documents it (a list's entries as `[]`)
    let mut doc = String::new();
    let mut node = &mut *scene;
    for (i, part) in path.iter().enumerate() {
        let last = i + 1 == path.len();
        if let Value::Array(list) = node {
            // an entry of a list: by its name (bodies, probes) or its index
            let k = list
                .iter()
                .position(|e| e.get("name").and_then(Value::as_str) == Some(part.as_str()))
                .or_else(|| part.parse::<usize>().ok().filter(|&k| k < list.len()))
                .ok_or_else(|| {
                    SphError::invalid(
                        "--set",
                        key,
                        format!(
                            "no entry `{part}` in the list: a name of one, or an index below {}",
                            list.len()
                        ),
                    )
                })?;
            doc.push_str("[]");
            if last {
                list[k] = new;
                break;
            }
            node = &mut list[k];
            continue;
        }
        if !doc.is_empty() {
            doc.push('.');
        }
        doc.push_str(part);
        let obj = node
            .as_object_mut()
            .ok_or_else(|| SphError::invalid("--set", key, format!("`{part}` is not inside an object")))?;
        if last {
            // an optional field that the scene leaves out may be added
            if !obj.contains_key(part) && crate::schema::lookup(&case, &doc).is_none() {
                let known: Vec<&String> = obj.keys().collect();
                return Err(SphError::invalid("--set", key, format!("no such field; known here: {known:?}")));
            }
            obj.insert(part.clone(), new);
            break;
        }
        if !obj.contains_key(part) && crate::schema::lookup(&case, key).is_some() {
            // a section the scene leaves out, holding a documented field
            obj.insert(part.clone(), Value::Object(Default::default()));
        }
        node = obj
            .get_mut(part)
            .ok_or_else(|| SphError::invalid("--set", key, format!("no section `{part}`")))?;
    }
    Ok(())
}
