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
use sph_core::{Result, SphError};

/// Wall models accepted in `methods.boundary`.
pub const BOUNDARY_NAMES: &[&str] = &["fixed_layers", "ghost_free_slip", "ghost_no_slip", "lennard_jones"];
/// Viscosity models accepted in `methods.viscosity`.
pub const VISCOSITY_NAMES: &[&str] = &["artificial", "laminar", "none"];
/// Density modes accepted in `methods.density`.
pub const DENSITY_NAMES: &[&str] = &["continuity", "summation"];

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
    /// Layers of wall particles.
    pub wall_layers: usize,
    /// Background pressure added to the EOS (Pa), a remedy against tensile instability.
    pub background_pressure: f64,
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

/// Methods, chosen by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Methods {
    /// Kernel name (see `sph list`).
    pub kernel: String,
    /// Equation of state.
    pub eos: String,
    /// Wall model.
    pub boundary: String,
    /// Time integrator.
    pub integrator: String,
    /// Viscosity model.
    pub viscosity: String,
    /// Artificial viscosity alpha.
    pub alpha: f64,
    /// Artificial viscosity beta.
    pub beta: f64,
    /// Kinematic viscosity for `laminar` (m^2/s).
    pub nu: f64,
    /// `continuity` or `summation`.
    pub density: String,
    /// XSPH epsilon; 0 switches it off.
    pub xsph: f64,
    /// delta-SPH coefficient; 0 switches it off.
    pub density_diffusion: f64,
    /// Particle-shifting coefficient A (Lind et al. 2012); 0 switches it off.
    /// Off at the free surface (div r < 0.75 D).
    #[serde(default)]
    pub shifting: f64,
    /// Pressure gradient: `symmetric` or `difference` (Bonet-Lok corrected);
    /// `null`: symmetric, except difference for the ISPH projection scheme
    /// (the implicit one needs symmetric).
    #[serde(default)]
    pub pressure_gradient: Option<String>,
    /// Lennard-Jones strength D (m^2/s^2); `null`: 5 g H of the case.
    pub lj_strength: Option<f64>,
    /// ISPH scheme: `implicit` (IISPH, Ihmsen et al. 2014; the default,
    /// `null`) or `projection` (Cummins & Rudman / Shao & Lo, SPH
    /// Laplacian; the default scenes of the enclosed cases, swallowing,
    /// Poiseuille and Taylor-Green, name it). The `isph_solver`, `isph_walls`, `isph_surface_threshold`
    /// and `isph_density_relaxation` fields set the projection, which the
    /// implicit scheme also solves for its initial guess.
    #[serde(default)]
    pub isph_scheme: Option<String>,
    /// Initial iterate of the implicit scheme: `projection` (the default,
    /// `null`) or `last` (half the last step's pressure, no direct solve).
    #[serde(default)]
    pub isph_initial_guess: Option<String>,
    /// ISPH free-surface threshold on div(r) as a fraction of D (`null`:
    /// 0.75); 0 declares the fluid enclosed (no free surface).
    #[serde(default)]
    pub isph_surface_threshold: Option<f64>,
    /// ISPH linear solver: `cholesky` (sparse, faer; the default, `null`)
    /// or `cg` (Jacobi-preconditioned conjugate gradients, warm-started).
    #[serde(default)]
    pub isph_solver: Option<String>,
    /// ISPH wall pressure: `unknowns` (wall particles solved with the fluid,
    /// the default, `null`) or `extrapolated` (Adami 2012; walls at rest
    /// and a free surface needed; direct solver only).
    #[serde(default)]
    pub isph_walls: Option<String>,
    /// ISPH density-invariant weight gamma (`null`: 0.05).
    #[serde(default)]
    pub isph_density_relaxation: Option<f64>,
}

impl Default for Methods {
    /// The seed's WCSPH formulation: cubic spline, Tait, 4 fixed wall
    /// layers, leapfrog, artificial viscosity alpha = 0.1, continuity
    /// density, XSPH 0.5.
    fn default() -> Self {
        Self {
            kernel: "cubic_spline".into(),
            eos: "tait".into(),
            boundary: "fixed_layers".into(),
            integrator: "leapfrog".into(),
            viscosity: "artificial".into(),
            alpha: 0.1,
            beta: 0.0,
            nu: 0.0,
            density: "continuity".into(),
            xsph: 0.5,
            density_diffusion: 0.0,
            shifting: 0.0,
            lj_strength: None,
            pressure_gradient: None,
            isph_scheme: None,
            isph_initial_guess: None,
            isph_surface_threshold: None,
            isph_solver: None,
            isph_walls: None,
            isph_density_relaxation: None,
        }
    }
}

/// What to write besides diagnostics and the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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
}

fn check_name(field: &str, value: &str, known: &[&str]) -> Result<()> {
    if known.contains(&value) {
        Ok(())
    } else {
        Err(SphError::invalid(
            field,
            format!("\"{value}\""),
            format!("unknown name; known: {}", known.join(", ")),
        ))
    }
}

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
        Err(SphError::invalid(field, v, format!("must be in [{lo}, {hi}]: {why}")))
    }
}

impl Scene {
    /// Parse JSON text (with `--set` edits applied first).
    pub fn from_json(text: &str, sets: &[String]) -> Result<Self> {
        let mut value: Value = serde_json::from_str(text).map_err(|e| SphError::InvalidParameter {
            field: "scene".into(),
            value: "(JSON)".into(),
            reason: e.to_string(),
        })?;
        apply_sets(&mut value, sets)?;
        Self::from_value(value)
    }

    /// Parse a JSON value.
    pub fn from_value(value: Value) -> Result<Self> {
        let scene: Scene = serde_json::from_value(value).map_err(|e| SphError::InvalidParameter {
            field: "scene".into(),
            value: "(JSON)".into(),
            reason: e.to_string(),
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a scene always serialises")
    }

    /// Range-check every number and look up every name.
    pub fn validate(&self) -> Result<()> {
        let n = &self.numerics;
        positive("numerics.dx", n.dx)?;
        in_range("numerics.h_over_dx", n.h_over_dx, 0.5, 4.0, "kernels need 0.5 <= h/dx <= 4")?;
        positive("numerics.rho0", n.rho0)?;
        if let Some(c0) = n.c0 {
            positive("numerics.c0", c0)?;
        }
        in_range("numerics.gravity", n.gravity, 0.0, 1e4, "magnitude of g (m/s^2)")?;
        positive("numerics.t_end", n.t_end)?;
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
        if n.t_end / n.snapshot_every > 1e5 {
            return Err(SphError::invalid(
                "numerics.snapshot_every",
                n.snapshot_every,
                format!("gives more than 1e5 snapshots up to t_end = {}", n.t_end),
            ));
        }
        in_range("numerics.max_density_error", n.max_density_error, 1e-9, 1.0, "a relative density error")?;
        if n.wall_layers == 0 || n.wall_layers > 10 {
            return Err(SphError::invalid("numerics.wall_layers", n.wall_layers, "must be 1 to 10"));
        }
        in_range("numerics.background_pressure", n.background_pressure, 0.0, 1e12, "Pa, >= 0")?;
        in_range("numerics.neighbour_skin", n.neighbour_skin, 0.0, 1.0, "a fraction of the kernel support")?;
        if n.max_steps == 0 {
            return Err(SphError::invalid("numerics.max_steps", 0, "must be > 0"));
        }
        let m = &self.methods;
        check_name("methods.kernel", &m.kernel, sph_kernels::KERNEL_NAMES)?;
        check_name("methods.eos", &m.eos, sph_eos::EOS_NAMES)?;
        check_name("methods.boundary", &m.boundary, BOUNDARY_NAMES)?;
        check_name("methods.integrator", &m.integrator, sph_integrate::INTEGRATOR_NAMES)?;
        check_name("methods.viscosity", &m.viscosity, VISCOSITY_NAMES)?;
        check_name("methods.density", &m.density, DENSITY_NAMES)?;
        in_range("methods.alpha", m.alpha, 0.0, 10.0, "artificial viscosity coefficient")?;
        in_range("methods.beta", m.beta, 0.0, 10.0, "artificial viscosity coefficient")?;
        if m.viscosity == "laminar" {
            positive("methods.nu", m.nu)?;
        } else {
            in_range("methods.nu", m.nu, 0.0, 1e6, "kinematic viscosity (m^2/s)")?;
        }
        in_range("methods.xsph", m.xsph, 0.0, 1.0, "XSPH epsilon (0 off, 0.5 usual)")?;
        in_range(
            "methods.density_diffusion",
            m.density_diffusion,
            0.0,
            1.0,
            "delta-SPH coefficient (0 off, 0.1 usual)",
        )?;
        in_range(
            "methods.shifting",
            m.shifting,
            0.0,
            100.0,
            "particle-shifting coefficient (0 off, 1 to 6 usual)",
        )?;
        if let Some(sc) = &m.isph_scheme {
            check_name("methods.isph_scheme", sc, &["implicit", "projection"])?;
        }
        if let Some(g) = &m.isph_initial_guess {
            check_name("methods.isph_initial_guess", g, &["projection", "last"])?;
        }
        if m.eos == "isph"
            && m.isph_scheme.as_deref() != Some("projection")
            && m.pressure_gradient.as_deref() == Some("difference")
        {
            return Err(SphError::invalid(
                "methods.pressure_gradient",
                "difference",
                "the implicit ISPH scheme solves for the symmetric pressure force: use \"symmetric\" or null",
            ));
        }
        if let Some(sv) = &m.isph_solver {
            if sv != "cg" && sv != "cholesky" {
                return Err(SphError::invalid("methods.isph_solver", sv, "must be \"cg\" or \"cholesky\""));
            }
        }
        if let Some(g) = &m.pressure_gradient {
            if g != "symmetric" && g != "difference" {
                return Err(SphError::invalid(
                    "methods.pressure_gradient",
                    g,
                    "must be \"symmetric\" or \"difference\"",
                ));
            }
        }
        if let Some(w) = &m.isph_walls {
            if w != "unknowns" && w != "extrapolated" {
                return Err(SphError::invalid(
                    "methods.isph_walls",
                    w,
                    "must be \"unknowns\" or \"extrapolated\"",
                ));
            }
            if w == "extrapolated" && m.isph_solver.as_deref() == Some("cg") {
                return Err(SphError::invalid(
                    "methods.isph_walls",
                    w,
                    "the extrapolated wall rows make the system unsymmetric: isph_solver must be cholesky",
                ));
            }
        }
        if let Some(g) = m.isph_density_relaxation {
            in_range(
                "methods.isph_density_relaxation",
                g,
                0.0,
                10.0,
                "density-invariant weight (0.05 usual)",
            )?;
        }
        if let Some(t) = m.isph_surface_threshold {
            in_range("methods.isph_surface_threshold", t, 0.0, 1.0, "a fraction of D in [0, 1]")?;
        }
        if let Some(d) = m.lj_strength {
            positive("methods.lj_strength", d)?;
        }
        Ok(())
    }

    /// The smoothing length.
    pub fn h(&self) -> f64 {
        self.numerics.h_over_dx * self.numerics.dx
    }

    /// Case geometry as its own type (unknown fields are errors).
    pub fn geometry<G: for<'de> Deserialize<'de>>(&self) -> Result<G> {
        serde_json::from_value(self.geometry.clone()).map_err(|e| SphError::InvalidParameter {
            field: "geometry".into(),
            value: self.geometry.to_string(),
            reason: e.to_string(),
        })
    }
}

/// Apply `key=value` edits. The value is read as JSON if it parses (`0.01`,
/// `null`, `true`, `"x"`), else as a string (`eos=tait`).
pub fn apply_sets(value: &mut Value, sets: &[String]) -> Result<()> {
    for set in sets {
        let (key, raw) =
            set.split_once('=').ok_or_else(|| SphError::invalid("--set", set, "expected key=value"))?;
        let key = key.trim();
        let new: Value =
            serde_json::from_str(raw.trim()).unwrap_or_else(|_| Value::String(raw.trim().to_string()));
        let path: Vec<String> = if key.contains('.') {
            key.split('.').map(str::to_string).collect()
        } else {
            let obj =
                value.as_object().ok_or_else(|| SphError::invalid("scene", "(JSON)", "must be an object"))?;
            if obj.contains_key(key) {
                vec![key.to_string()]
            } else {
                let sections: Vec<&String> = obj
                    .iter()
                    .filter(|(_, v)| v.as_object().is_some_and(|o| o.contains_key(key)))
                    .map(|(k, _)| k)
                    .collect();
                match sections.as_slice() {
                    [one] => vec![one.to_string(), key.to_string()],
                    [] => {
                        let mut known: Vec<String> = Vec::new();
                        for (s, v) in obj {
                            if let Some(o) = v.as_object() {
                                known.extend(o.keys().map(|k| format!("{s}.{k}")));
                            }
                        }
                        return Err(SphError::invalid(
                            "--set",
                            key,
                            format!("no such field; known: {}", known.join(", ")),
                        ));
                    }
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
            }
        };
        let mut node = &mut *value;
        for (i, part) in path.iter().enumerate() {
            let obj = node.as_object_mut().ok_or_else(|| {
                SphError::invalid("--set", key, format!("`{part}` is not inside an object"))
            })?;
            if i + 1 == path.len() {
                if !obj.contains_key(part) {
                    let known: Vec<&String> = obj.keys().collect();
                    return Err(SphError::invalid(
                        "--set",
                        key,
                        format!("no such field; known here: {known:?}"),
                    ));
                }
                obj.insert(part.clone(), new.clone());
                break;
            }
            node = obj
                .get_mut(part)
                .ok_or_else(|| SphError::invalid("--set", key, format!("no section `{part}`")))?;
        }
    }
    Ok(())
}
