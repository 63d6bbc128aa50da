//! A scene described entirely by its file (`"case": "custom"`): fluid
//! regions, named wall bodies with their own motion, point probes and the
//! force on every body, in 2D or 3D, without a Rust case module.
//!
//! The geometry:
//!
//! ```json
//! {"dimension": 2,
//!  "gravity": [0, -9.81],
//!  "fluid": [{"shape": {"box": {"lo": [0, 0], "hi": [1, 2]}}, "hydrostatic": true}],
//!  "bodies": [{"name": "tank", "shape": {"tank": {"lo": [0, 0], "hi": [4, 3]}}},
//!             {"name": "block", "shape": {"box": {"lo": [2, 0], "hi": [2.2, 0.4]}},
//!              "motion": {"sinusoidal": {"amplitude": [0.05, 0], "frequency": 1}}}],
//!  "probes": [{"name": "P1", "point": [4, 0.16]}]}
//! ```
//!
//! - `fluid`: regions filled on the lattice of cell centres `(i + 1/2) dx`
//!   (the lattice of the tanks' wall layers). A shape is a `box`
//!   (`lo`, `hi`), a `polygon` (2D: its vertices), a `union` of shapes or
//!   a `difference` (the first shape less the others). A region may give
//!   an initial `velocity` and asks for a `hydrostatic` start (the
//!   default): pressure `rho0 |g| (s - z)` below its top `s` along `-g`,
//!   density from the equation of state. A lattice point that falls in a
//!   body's solid, nearer than `dx/2` to a conforming body's outline, or
//!   within `dx/2` of a wall particle, is removed; the summary's
//!   `fluid_removed_in_bodies` counts them (and `fluid_wall_following`,
//!   `fluid_packed` the fluid placed along conforming outlines and packed).
//! - `bodies`: a `tank` (`lo`, `hi`, `open_top`, default true: the fluid
//!   inside, wall layers outside), a solid `box` (wall layers inside it), a
//!   solid `polygon` (2D, its vertices), a plane `channel` (2D: `length`,
//!   `width`; walls along `y = 0` and `y = width` over `0..length`, the
//!   fluid between, endless with `x` periodic) or an open `polyline` (2D: `points`
//!   and the `solid` side, `"left"` or `"right"` of its direction: a
//!   sloping floor, a baffle); boxes, polygons and polylines are filled on
//!   the fluid's lattice to `layers dx` under their surface (a staircase
//!   along a slope); with `"fill": "conforming"` a polygon or polyline
//!   gets layers that follow its outline instead, layer `k` at
//!   `(k + 1/2) dx` under it at spacing about `dx` along it, and the fluid
//!   meets it in two layers along its other side, packed into the lattice
//!   by the pseudo-time shifting of Colagrossi et al. (2012)
//!   ([`sph_boundary::conforming`]); fluid beyond a polyline's band on its
//!   solid side stays: fill solids with a polygon; where bodies overlap,
//!   the first keeps the shared wall particles),
//!   each with a `motion`: `"fixed"` (the default), `{"velocity": v}`,
//!   `{"sliding": v}` (in place, the wall moving along itself at `v`: a
//!   lid), `{"sinusoidal": {"amplitude": A, "frequency": f}}` (Hz) or
//!   `{"rotation": {"centre": c, "omega": w, "axis": [0, 0, 1]}}` (rad/s;
//!   the axis in 3D only) or `{"keyframes": {"file": "paddle.csv",
//!   "centre": c}}`: a CSV file (a relative path is relative to the scene
//!   file) with the header `time,x,y` (2D, optionally a fourth column
//!   `angle`, rad, counter-clockwise about `centre`, by default the
//!   body's bounding-box centre) or `time,x,y,z` (3D), one row per key:
//!   the body's displacement from its place in the scene, interpolated by
//!   natural cubic splines, so the wall's velocity and acceleration are
//!   continuous ([`sph_boundary::motion::Keyframes`]); the keys must span
//!   `0` to `t_end`. Bodies need a layered wall model
//!   (`fixed_layers`, `generalized_walls`); mirror ghosts take a single
//!   tank at rest, Lennard-Jones walls bodies at rest.
//! - `probes`, each named and one of:
//!   - `"point": x`: the pressure, density and velocity of the fluid there
//!     by the corrected (first-order) Shepard interpolation over the fluid
//!     particles within the kernel support ([`probe_weights`]): exact for
//!     a linear field, so a probe on a wall surface reads the fluid's
//!     pressure extrapolated to it;
//!   - `"gauge": [x]` (2D; `[x, y]` in 3D): the free-surface elevation
//!     above that horizontal position, where the fluid's kernel sum falls
//!     to 1/2 (gravity along the last axis);
//!   - `"line": {"from": a, "to": b, "points": n, "times": [..]}`: point
//!     readings at `n` points from `a` to `b`, at the first output at or
//!     after each time, into `line_<name>.csv`.
//!
//!   A point probe or gauge may carry a published time series,
//!   `"reference": {"source", "field", "points": [[t, value]..], "scale":
//!   [t_scale, value_scale]}` ([`SeriesReference`]), and a line probe a
//!   published profile (`line.reference`, [`LineReference`]); the summary
//!   then gets the deviations `NAME_ref_*` and a plot shows both.
//!
//!   With `"body": name` a probe rides on that body (its position is a
//!   material point of the body). Where no fluid particle is within the
//!   support, a probe reads `NaN` (dry).
//! - `gravity`: a vector; without it `(0, .., -numerics.gravity)`. With it,
//!   `numerics.gravity` must be its length (it sets the default sound
//!   speed).
//!
//! Outputs besides the common ones:
//! - `probes.csv`: `time`, then per point probe `NAME_p`, `NAME_rho`,
//!   `NAME_u`, `NAME_v` (and `NAME_w` in 3D), per gauge `NAME_eta`;
//! - `forces.csv`: `time`, then per body `NAME_fx`, `NAME_fy` (`NAME_fz`),
//!   the pressure parts `NAME_fpx..`, the viscous parts `NAME_fvx..` and
//!   the torque about the body's centre, `NAME_tz` in 2D, `NAME_tx`,
//!   `NAME_ty`, `NAME_tz` in 3D;
//! - `line_NAME.csv` per line probe: `time, s, x, y, (z,) p, rho, u, v (, w)`;
//! - the plots `probes.svg`, `forces.svg` and `line_NAME.svg`.
//!
//! The force that the fluid exerts on a body is the sum over its wall
//! particles `j` and their fluid neighbours `i` of the pair forces, with
//! the symmetric pressure term `m_i m_j (p_i / rho_i^2 + p_j / rho_j^2)
//! grad_i W_ij` (the reaction to the fluid's pressure acceleration) and
//! the scene's viscosity model's pair term, at the wall particles'
//! velocities; it is evaluated at the output times.

use std::ops::Range;
use std::path::Path;

use serde::{Deserialize, Serialize};
use sph_boundary::conforming::{offset_layers, Near, Outline, CONFORMING_LAYERS, SKIP_SPACING};
use sph_boundary::contour::Point;
use sph_boundary::{Body, BodyMotion, BodySet, BodyShape, Fill, TankBox, WallGeometry};
use sph_core::pair::{ForcePair, PairData, RadialPair};
use sph_core::viscosity::{PairForm, Viscosity, ViscosityModel, ViscosityVisitor};
use sph_core::{Domain, EquationOfState, Kernel, Particles, Result, SphError, Vector};

use crate::output::Summary;
use crate::plot::{Figure, Series};
use crate::runner::{
    density_at_depth, fluid_totals, make_boundary, make_config, make_eos, run_scene, Observer, RunOptions,
    RunOutput, Setup,
};
use crate::scene::Scene;

mod observe;

pub use observe::probe_weights;
use observe::CustomObserver;
pub(crate) use observe::{kernel_fn, KernelFn};

const AXES: [&str; 3] = ["x", "y", "z"];
const VEL: [&str; 3] = ["u", "v", "w"];

/// A region of space.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// An axis-aligned box.
    Box {
        /// Lower corner (m).
        lo: Vec<f64>,
        /// Upper corner (m).
        hi: Vec<f64>,
    },
    /// A simple polygon (2D), its vertices in order.
    Polygon(Vec<[f64; 2]>),
    /// The union of the shapes.
    Union(Vec<ShapeSpec>),
    /// The first shape less all the others.
    Difference(Vec<ShapeSpec>),
}

/// A fluid region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidRegion {
    /// Where the fluid is.
    pub shape: ShapeSpec,
    /// Initial velocity (m/s); zero by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<Vec<f64>>,
    /// Start at the hydrostatic pressure below the region's top.
    #[serde(default = "yes")]
    pub hydrostatic: bool,
}

fn yes() -> bool {
    true
}

/// A body's shape in the scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum BodyShapeSpec {
    /// A tank, fluid inside.
    Tank {
        /// Lower corner of the inner surface (m).
        lo: Vec<f64>,
        /// Upper corner of the inner surface (m).
        hi: Vec<f64>,
        /// No lid (the default).
        #[serde(default = "yes")]
        open_top: bool,
    },
    /// A solid box, fluid outside.
    Box {
        /// Lower corner (m).
        lo: Vec<f64>,
        /// Upper corner (m).
        hi: Vec<f64>,
    },
    /// A solid simple polygon (2D), fluid outside: its vertices.
    Polygon(Vec<[f64; 2]>),
    /// A plane channel (2D), fluid inside: walls along `y = 0` and
    /// `y = width` over `0 <= x <= length` (with `x` periodic over
    /// `length`, an endless channel).
    Channel {
        /// Length (m).
        length: f64,
        /// Distance between the walls (m).
        width: f64,
    },
    /// An open polyline wall (2D) and its solid side.
    Polyline {
        /// The vertices, in order (m).
        points: Vec<[f64; 2]>,
        /// `"left"` or `"right"` of the direction from the first vertex to
        /// the last.
        solid: String,
    },
}

/// A body's motion in the scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum MotionSpec {
    /// At rest.
    #[default]
    Fixed,
    /// Uniform velocity (m/s).
    Velocity(Vec<f64>),
    /// `A sin(2 pi f t)`.
    Sinusoidal {
        /// Amplitude (m).
        amplitude: Vec<f64>,
        /// Frequency (Hz).
        frequency: f64,
    },
    /// A wall that stays in place and moves tangentially at this velocity
    /// (m/s): a lid, a conveyor.
    Sliding(Vec<f64>),
    /// Rotation about `centre` at `omega` (rad/s).
    Rotation {
        /// Centre (m).
        centre: Vec<f64>,
        /// Angular velocity (rad/s), counter-clockwise.
        omega: f64,
        /// Unit axis (3D only).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        axis: Option<[f64; 3]>,
    },
    /// Keyframes from a CSV file ([`sph_boundary::motion::Keyframes`]).
    Keyframes {
        /// The file: relative paths are relative to the scene file.
        file: String,
        /// Centre of the keys' rotation (m); by default the centre of the
        /// body's bounding box.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        centre: Option<Vec<f64>>,
    },
}

/// A wall body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Name (in `forces.csv`).
    pub name: String,
    /// Shape.
    pub shape: BodyShapeSpec,
    /// Motion.
    #[serde(default)]
    pub motion: MotionSpec,
    /// How a polygon or polyline is filled with wall particles:
    /// `"lattice"` (the default) or `"conforming"` ([`sph_boundary::Fill`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fill: Option<String>,
    /// The force the fluid should exert on the body (N; per m in 2D), to
    /// check the run against: the summary gets
    /// `NAME_force_ref_max_rel_error`, the worst over the run of
    /// `|F - F_ref| / |F_ref|`, and `NAME_force_ref_max_abs_error`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expected_force: Option<Vec<f64>>,
}

/// A probe: a point, or a free-surface gauge; either may ride on a body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSpec {
    /// Name (in `probes.csv`).
    pub name: String,
    /// A point probe here (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<Vec<f64>>,
    /// A line probe: profiles along a segment at given times.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line: Option<LineSpec>,
    /// A free-surface gauge at these horizontal coordinates (m; `D - 1`
    /// of them: `x` in 2D, `x, y` in 3D).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gauge: Option<Vec<f64>>,
    /// The body it moves with (its position is then a material point of
    /// the body at its reference position).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<String>,
    /// Published readings to compare a point probe's or gauge's time
    /// series with.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<SeriesReference>,
}

/// A published time series at a point probe or gauge: `points` are
/// `(time, value)` pairs of the quantity `field` (`"p"`, `"rho"`, `"u"`,
/// `"v"`, `"w"` at a point probe, `"eta"` at a gauge), multiplied by
/// `scale` (`[time scale, value scale]`, default `[1, 1]`: published
/// data in units of `sqrt(H/g)` and `rho g H` stay as published). The run's
/// summary gets `NAME_ref_mean_abs_error`, `NAME_ref_rms_error`,
/// `NAME_ref_max_abs_error` and `NAME_ref_points_compared`: the probe's
/// series, interpolated linearly in time, against each reference point
/// within the run (a point next to a dry reading skipped), and
/// `probe_NAME.svg` shows both.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesReference {
    /// Where the values come from (a citation).
    pub source: String,
    /// The quantity.
    pub field: String,
    /// `(time, value)` pairs.
    pub points: Vec<[f64; 2]>,
    /// Factors for the time and the value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<[f64; 2]>,
}

/// The absolute deviations of a curve `(x, y)` (sorted by `x`), linearly
/// interpolated, from each reference point it spans.
fn deviations(curve: &[(f64, f64)], points: &[[f64; 2]]) -> Vec<f64> {
    points
        .iter()
        .filter_map(|p| {
            let k = curve.partition_point(|q| q.0 < p[0]);
            if curve.get(k).is_some_and(|q| q.0 == p[0]) {
                return Some((curve[k].1 - p[1]).abs());
            }
            let (lo, hi) = (curve.get(k.checked_sub(1)?)?, curve.get(k)?);
            let f = if hi.0 > lo.0 { (p[0] - lo.0) / (hi.0 - lo.0) } else { 0.0 };
            Some((lo.1 + (hi.1 - lo.1) * f - p[1]).abs())
        })
        .collect()
}

/// Write a reference comparison's metrics `NAME_ref_*` (none if no point
/// was compared).
fn reference_metrics(summary: &mut Summary, name: &str, errs: &[f64]) -> Result<()> {
    if errs.is_empty() {
        return Ok(());
    }
    let n = errs.len() as f64;
    summary.metric(&format!("{name}_ref_max_abs_error"), errs.iter().fold(0.0, |m: f64, e| m.max(*e)))?;
    summary.metric(&format!("{name}_ref_mean_abs_error"), errs.iter().sum::<f64>() / n)?;
    summary.metric(&format!("{name}_ref_rms_error"), (errs.iter().map(|e| e * e).sum::<f64>() / n).sqrt())?;
    summary.metric(&format!("{name}_ref_points_compared"), n)
}

/// A line probe: `points` points evenly from `from` to `to`, sampled at
/// the first output at or after each of `times`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineSpec {
    /// Start (m).
    pub from: Vec<f64>,
    /// End (m).
    pub to: Vec<f64>,
    /// Number of points, 2 to 10000.
    pub points: usize,
    /// Sample times (s), increasing, within `numerics.t_end`.
    pub times: Vec<f64>,
    /// Published values to compare the last profile with.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<LineReference>,
}

/// A published profile along a line probe: `points` are `(abscissa,
/// value)` pairs in the scene's units, the abscissa being the coordinate
/// `along` (`"s"`, the distance from `from`, or an axis `"x"`, `"y"`,
/// `"z"`) and the value the probe quantity `field` (`"p"`, `"rho"`, `"u"`,
/// `"v"`, `"w"`), each multiplied by `scale` (`[abscissa, value]`, default
/// `[1, 1]`). The run's summary gets `NAME_ref_max_abs_error`,
/// `NAME_ref_mean_abs_error` and `NAME_ref_rms_error`: the last profile, interpolated linearly in the
/// abscissa, against each reference point it spans (dry points skipped),
/// and the plot shows both.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineReference {
    /// Where the values come from (a citation).
    pub source: String,
    /// The abscissa: `"s"`, `"x"`, `"y"` or `"z"`.
    pub along: String,
    /// The quantity: `"p"`, `"rho"`, `"u"`, `"v"` or `"w"`.
    pub field: String,
    /// `(abscissa, value)` pairs.
    pub points: Vec<[f64; 2]>,
    /// Factors for the abscissa and the value (default `[1, 1]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<[f64; 2]>,
}

/// The column of a line-probe row (`time, s, x.., p, rho, u..`) for a
/// reference's abscissa or field name, in `D` dimensions.
fn line_column<const D: usize>(name: &str) -> Option<usize> {
    let axis = |a: usize| (a < D).then_some(a);
    match name {
        "s" => Some(1),
        "x" => axis(0).map(|a| 2 + a),
        "y" => axis(1).map(|a| 2 + a),
        "z" => axis(2).map(|a| 2 + a),
        "p" => Some(2 + D),
        "rho" => Some(3 + D),
        "u" => Some(4 + D),
        "v" => axis(1).map(|a| 4 + D + a),
        "w" => axis(2).map(|a| 4 + D + a),
        _ => None,
    }
}

/// Periodic axes of the domain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// Lower corner (m).
    pub lo: Vec<f64>,
    /// Upper corner (m).
    pub hi: Vec<f64>,
    /// Which axes wrap around.
    pub periodic: Vec<bool>,
}

/// The geometry of a custom scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CustomGeometry {
    /// 2 or 3.
    pub dimension: usize,
    /// Gravity vector (m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<Vec<f64>>,
    /// Periodic domain, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub domain: Option<DomainSpec>,
    /// Fluid regions.
    pub fluid: Vec<FluidRegion>,
    /// Wall bodies.
    #[serde(default)]
    pub bodies: Vec<BodySpec>,
    /// Point probes.
    #[serde(default)]
    pub probes: Vec<ProbeSpec>,
}

fn vector<const D: usize>(field: &str, v: &[f64]) -> Result<Vector<D>> {
    if v.len() != D {
        return Err(SphError::invalid(
            field,
            format!("{v:?}"),
            format!("needs {D} components (dimension {D})"),
        ));
    }
    if v.iter().any(|c| !c.is_finite()) {
        return Err(SphError::invalid(field, format!("{v:?}"), "must be finite"));
    }
    Ok(Vector::<D>::from_iterator(v.iter().copied()))
}

/// A checked simple polygon (2D only) from its vertices.
fn polygon<const D: usize>(field: &str, v: &[[f64; 2]]) -> Result<Vec<sph_boundary::contour::Point>> {
    if D != 2 {
        return Err(SphError::invalid(field, "(vertices)", "polygons are 2D shapes"));
    }
    let pts: Vec<_> = v.iter().map(|p| sph_boundary::contour::Point::new(p[0], p[1])).collect();
    if pts.len() < 3 || pts.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(SphError::invalid(
            field,
            format!("{} vertices", pts.len()),
            "needs at least 3 finite vertices",
        ));
    }
    sph_boundary::contour::check_simple(&pts, field)?;
    Ok(pts)
}

/// A checked shape.
enum Shape<const D: usize> {
    Box(Vector<D>, Vector<D>),
    Polygon(Vec<sph_boundary::contour::Point>),
    Union(Vec<Shape<D>>),
    Difference(Vec<Shape<D>>),
}

impl<const D: usize> Shape<D> {
    fn from_spec(field: &str, s: &ShapeSpec) -> Result<Self> {
        Ok(match s {
            ShapeSpec::Box { lo, hi } => {
                let (lo, hi) = (
                    vector::<D>(&format!("{field}.box.lo"), lo)?,
                    vector::<D>(&format!("{field}.box.hi"), hi)?,
                );
                if let Some(k) = (0..D).find(|&k| hi[k] <= lo[k]) {
                    return Err(SphError::invalid(
                        format!("{field}.box.hi[{k}]"),
                        hi[k],
                        format!("must be above lo[{k}] = {}", lo[k]),
                    ));
                }
                Self::Box(lo, hi)
            }
            ShapeSpec::Polygon(v) => Self::Polygon(polygon::<D>(&format!("{field}.polygon"), v)?),
            ShapeSpec::Union(v) | ShapeSpec::Difference(v) => {
                if v.is_empty() {
                    return Err(SphError::invalid(field, "[]", "needs at least one shape"));
                }
                let parts = v
                    .iter()
                    .enumerate()
                    .map(|(i, s)| Self::from_spec(&format!("{field}[{i}]"), s))
                    .collect::<Result<Vec<_>>>()?;
                if matches!(s, ShapeSpec::Union(_)) {
                    Self::Union(parts)
                } else {
                    Self::Difference(parts)
                }
            }
        })
    }

    fn contains(&self, x: &Vector<D>) -> bool {
        match self {
            Self::Box(lo, hi) => (0..D).all(|k| x[k] >= lo[k] && x[k] <= hi[k]),
            Self::Polygon(p) => {
                sph_boundary::contour::contains(p, sph_boundary::contour::Point::new(x[0], x[1]))
            }
            Self::Union(v) => v.iter().any(|s| s.contains(x)),
            Self::Difference(v) => v[0].contains(x) && !v[1..].iter().any(|s| s.contains(x)),
        }
    }

    fn bounds(&self) -> (Vector<D>, Vector<D>) {
        match self {
            Self::Box(lo, hi) => (*lo, *hi),
            Self::Polygon(p) => {
                let (a, b) = sph_boundary::contour::bounding_box(p);
                let (mut lo, mut hi) = (Vector::<D>::zeros(), Vector::<D>::zeros());
                for k in 0..2 {
                    lo[k] = a[k];
                    hi[k] = b[k];
                }
                (lo, hi)
            }
            Self::Union(v) => {
                v.iter().map(|s| s.bounds()).reduce(|a, b| (a.0.inf(&b.0), a.1.sup(&b.1))).expect("non-empty")
            }
            Self::Difference(v) => v[0].bounds(),
        }
    }
}

/// Everything the build and the observer share.
struct Plan<const D: usize> {
    gravity: Vector<D>,
    bodies: BodySet<D>,
    layers: usize,
    c0: f64,
    /// Fluid lattice points kept, with their velocity and the top `s` of
    /// their region along `-g` (`None`: no hydrostatic start).
    fluid: Vec<(Vector<D>, Vector<D>, Option<f64>)>,
    removed: usize,
    /// Fluid particles placed along conforming outlines, and those packed
    /// ([`pack_along_outlines`]).
    wall_following: usize,
    packed: usize,
    /// Per hydrostatic region: its bounds and its top, for the walls'
    /// initial density.
    columns: Vec<(Vector<D>, Vector<D>, f64)>,
    probes: Vec<Probe<D>>,
    domain: Option<Domain<D>>,
    /// The Lennard-Jones strength a preset fixes (`None`: the builder's
    /// rule).
    lj_strength: Option<f64>,
    /// The bodies' wall particles at their reference positions.
    walls: Vec<Vector<D>>,
    /// The keyframe files read ([`Setup::inputs`]).
    inputs: Vec<std::path::PathBuf>,
}

/// What a probe measures.
#[derive(Debug, Clone)]
enum ProbeKind<const D: usize> {
    /// Profiles from the first to the second point, at this many points,
    /// at these times.
    Line(Vector<D>, Vector<D>, usize, Vec<f64>, Option<LineReference>),
    /// Pressure, density and velocity at a point.
    Point(Vector<D>),
    /// The free-surface elevation above a horizontal position (the last
    /// coordinate unused), searched between the two heights.
    Gauge(Vector<D>, f64, f64),
}

/// A checked probe.
#[derive(Debug, Clone)]
struct Probe<const D: usize> {
    name: String,
    kind: ProbeKind<D>,
    /// The motion of the body it rides on.
    motion: Option<BodyMotion<D>>,
    /// A published series (scaled), its column and its source.
    reference: Option<(String, Vec<[f64; 2]>, String)>,
}

impl<const D: usize> Probe<D> {
    /// Where the probe is at time `t`.
    fn at(&self, x: &Vector<D>, t: f64) -> Vector<D> {
        match &self.motion {
            Some(m) => m.wall_motion(&[]).state(0, x, t).0,
            None => *x,
        }
    }
}

fn plan<const D: usize>(scene: &Scene, g: &CustomGeometry) -> Result<Plan<D>> {
    let dx = scene.numerics.dx;
    let mut inputs = Vec::new();
    let gravity = match &g.gravity {
        Some(v) => {
            let gv = vector::<D>("geometry.gravity", v)?;
            if (gv.norm() - scene.numerics.gravity).abs() > 1e-9 * gv.norm().max(1.0) {
                return Err(SphError::invalid(
                    "numerics.gravity",
                    scene.numerics.gravity,
                    format!(
                        "must be the length of geometry.gravity, {} (it sets the default sound speed)",
                        gv.norm()
                    ),
                ));
            }
            gv
        }
        None => {
            let mut gv = Vector::<D>::zeros();
            gv[D - 1] = -scene.numerics.gravity;
            gv
        }
    };
    let layers = scene.methods.wall_layers();
    let mut bodies = Vec::with_capacity(g.bodies.len());
    for (i, b) in g.bodies.iter().enumerate() {
        let f = format!("geometry.bodies[{i}]");
        let shape = match &b.shape {
            BodyShapeSpec::Tank { lo, hi, open_top } => BodyShape::Tank(TankBox {
                lo: vector::<D>(&format!("{f}.shape.tank.lo"), lo)?,
                hi: vector::<D>(&format!("{f}.shape.tank.hi"), hi)?,
                open_top: *open_top,
            }),
            BodyShapeSpec::Box { lo, hi } => BodyShape::Solid {
                lo: vector::<D>(&format!("{f}.shape.box.lo"), lo)?,
                hi: vector::<D>(&format!("{f}.shape.box.hi"), hi)?,
            },
            BodyShapeSpec::Polygon(v) => BodyShape::Polygon(polygon::<D>(&format!("{f}.shape.polygon"), v)?),
            BodyShapeSpec::Channel { length, width } => {
                let c = BodyShape::Channel(sph_boundary::Channel { length: *length, width: *width });
                if D != 2 {
                    return Err(SphError::invalid(
                        format!("{f}.shape.channel"),
                        "(channel)",
                        "channel bodies are 2D",
                    ));
                }
                for (what, v) in [("length", *length), ("width", *width)] {
                    if !(v.is_finite() && v > 0.0) {
                        return Err(SphError::invalid(
                            format!("{f}.shape.channel.{what}"),
                            v,
                            "must be finite and > 0",
                        ));
                    }
                }
                c
            }
            BodyShapeSpec::Polyline { points, solid } => {
                if D != 2 {
                    return Err(SphError::invalid(
                        format!("{f}.shape.polyline"),
                        "(vertices)",
                        "polyline bodies are 2D",
                    ));
                }
                let pts: Vec<_> =
                    points.iter().map(|p| sph_boundary::contour::Point::new(p[0], p[1])).collect();
                if pts.len() < 2 || pts.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
                    return Err(SphError::invalid(
                        format!("{f}.shape.polyline.points"),
                        format!("{} vertices", pts.len()),
                        "needs at least 2 finite vertices",
                    ));
                }
                let solid_left = match solid.as_str() {
                    "left" => true,
                    "right" => false,
                    other => return Err(SphError::invalid(
                        format!("{f}.shape.polyline.solid"),
                        format!("\"{other}\""),
                        "must be \"left\" or \"right\" (of the direction from the first vertex to the last)",
                    )),
                };
                BodyShape::Polyline { points: pts, solid_left }
            }
        };
        let mut motion = match &b.motion {
            MotionSpec::Fixed | MotionSpec::Keyframes { .. } => BodyMotion::Fixed,
            MotionSpec::Velocity(v) => BodyMotion::Velocity(vector::<D>(&format!("{f}.motion.velocity"), v)?),
            MotionSpec::Sliding(v) => BodyMotion::Sliding(vector::<D>(&format!("{f}.motion.sliding"), v)?),
            MotionSpec::Sinusoidal { amplitude, frequency } => BodyMotion::Sinusoidal {
                amplitude: vector::<D>(&format!("{f}.motion.sinusoidal.amplitude"), amplitude)?,
                frequency: *frequency,
            },
            MotionSpec::Rotation { centre, omega, axis } => {
                if D == 3 && axis.is_none() {
                    return Err(SphError::invalid(
                        format!("{f}.motion.rotation.axis"),
                        "null",
                        "a 3D rotation needs an axis",
                    ));
                }
                if D == 2 && axis.is_some() {
                    return Err(SphError::invalid(
                        format!("{f}.motion.rotation.axis"),
                        format!("{axis:?}"),
                        "a 2D rotation is in the plane: leave the axis out",
                    ));
                }
                BodyMotion::Rotation {
                    centre: vector::<D>(&format!("{f}.motion.rotation.centre"), centre)?,
                    omega: *omega,
                    axis: axis.unwrap_or([0.0, 0.0, 1.0]),
                }
            }
        };
        if let MotionSpec::Keyframes { file, centre } = &b.motion {
            let field = format!("{f}.motion.keyframes.file");
            let path = scene.resolve(file);
            let text = std::fs::read_to_string(&path).map_err(|e| {
                SphError::invalid(
                    &field,
                    format!("\"{file}\""),
                    format!("cannot read {}: {e}", path.display()),
                )
            })?;
            let c = match centre {
                Some(c) => vector::<D>(&format!("{f}.motion.keyframes.centre"), c)?,
                None => shape.centre(),
            };
            let k = sph_boundary::motion::Keyframes::from_csv(&text, c, &field)?;
            inputs.push(path);
            let (t0, t1) = k.span();
            if t0 > 0.0 || t1 < scene.numerics.t_end {
                return Err(SphError::invalid(
                    field,
                    format!("keys from {t0} s to {t1} s"),
                    format!("must span the run, 0 to numerics.t_end = {} s", scene.numerics.t_end),
                ));
            }
            if D != 2 && k.rotates() {
                return Err(SphError::invalid(field, "angle column", "keyframe angles are 2D only"));
            }
            motion = BodyMotion::Keyframes(std::sync::Arc::new(k));
        }
        let fill =
            match b.fill.as_deref() {
                None | Some("lattice") => Fill::Lattice,
                Some("conforming") if matches!(shape, BodyShape::Polygon(_) | BodyShape::Polyline { .. }) => {
                    Fill::Conforming
                }
                Some("conforming") => return Err(SphError::invalid(
                    format!("{f}.fill"),
                    "\"conforming\"",
                    "only polygon and polyline bodies follow their outline; other shapes are on the lattice",
                )),
                Some(other) => {
                    return Err(SphError::invalid(
                        format!("{f}.fill"),
                        format!("\"{other}\""),
                        "must be \"lattice\" or \"conforming\"",
                    ))
                }
            };
        bodies.push(Body { name: b.name.clone(), shape, motion, fill });
    }
    let bodies = BodySet::new(bodies)?;
    let walls = if g.bodies.is_empty() { Vec::new() } else { bodies.wall_layers(dx, layers)? };
    let grid = PointGrid::new(&walls, dx);
    let shapes: Vec<Shape<D>> = g
        .fluid
        .iter()
        .enumerate()
        .map(|(r, region)| Shape::<D>::from_spec(&format!("geometry.fluid[{r}].shape"), &region.shape))
        .collect::<Result<_>>()?;
    let in_fluid = |x: &Vector<D>| shapes.iter().any(|s| s.contains(x));
    let (followers, follower_set) = wall_following_fluid(&bodies, &grid, dx, layers, &in_fluid)?;
    let mut follower_taken = vec![false; followers.len()];
    if g.fluid.is_empty() {
        return Err(SphError::invalid("geometry.fluid", "[]", "a scene needs at least one fluid region"));
    }
    let up = if gravity.norm() > 0.0 { -gravity / gravity.norm() } else { Vector::<D>::zeros() };
    let mut fluid = Vec::new();
    let mut removed = 0usize;
    let mut columns = Vec::new();
    let mut vmax = 0.0f64;
    for (r, region) in g.fluid.iter().enumerate() {
        let f = format!("geometry.fluid[{r}]");
        let shape = &shapes[r];
        let vel = match &region.velocity {
            Some(v) => vector::<D>(&format!("{f}.velocity"), v)?,
            None => Vector::<D>::zeros(),
        };
        vmax = vmax.max(vel.norm());
        let (lo, hi) = shape.bounds();
        let first: [i64; D] = std::array::from_fn(|k| (lo[k] / dx - 0.5).ceil() as i64);
        let counts: [usize; D] =
            std::array::from_fn(|k| (((hi[k] / dx - 0.5).floor() as i64) - first[k] + 1).max(0) as usize);
        let total = counts
            .iter()
            .try_fold(1usize, |a, &c| a.checked_mul(c).filter(|&t| t <= 50_000_000))
            .ok_or_else(|| {
                SphError::invalid(
                    format!("{f}.shape"),
                    "(bounds)",
                    format!("too many particles at dx = {dx}"),
                )
            })?;
        let mut pts = Vec::new();
        for idx in 0..total {
            let mut rem = idx;
            let mut x = Vector::<D>::zeros();
            for k in 0..D {
                x[k] = ((first[k] + (rem % counts[k]) as i64) as f64 + 0.5) * dx;
                rem /= counts[k];
            }
            if !shape.contains(&x) {
                continue;
            }
            let clear = 0.5 * dx * (1.0 - 1e-9);
            if bodies.in_solid(&x, dx, layers)
                || bodies.near_outline(&x, clear)
                || grid.nearest_within(&x, clear)
            {
                removed += 1;
                continue;
            }
            // a follower of an outline takes the place
            if !followers.is_empty() && follower_set.any_within(Point::new(x[0], x[1])) {
                continue;
            }
            pts.push(x);
        }
        if pts.is_empty() {
            return Err(SphError::invalid(
                format!("{f}.shape"),
                "(region)",
                format!("holds no fluid particle at dx = {dx} (outside the lattice, or all in bodies)"),
            ));
        }
        // the region's top: half a spacing above its highest lattice
        // point along -g; with gravity along an axis, the lattice face
        // (i + 1) dx itself
        let top = match (0..D).find(|&k| up[k] == 1.0 || up[k] == -1.0) {
            Some(k) => {
                let face = |x: &Vector<D>| up[k] * ((x[k] / dx - 0.5).round() + 0.5 + 0.5 * up[k]) * dx;
                pts.iter().fold(f64::NEG_INFINITY, |m, x| m.max(face(x)))
            }
            None => pts.iter().fold(f64::NEG_INFINITY, |m, x| m.max(x.dot(&up))) + 0.5 * dx,
        };
        for (y, taken) in followers.iter().zip(follower_taken.iter_mut()) {
            if !*taken && shape.contains(y) {
                *taken = true;
                pts.push(*y);
            }
        }
        if region.hydrostatic && gravity.norm() > 0.0 {
            let (blo, bhi) = pts.iter().fold((pts[0], pts[0]), |(a, b), x| (a.inf(x), b.sup(x)));
            columns.push((blo, bhi, top));
        }
        let s = (region.hydrostatic && gravity.norm() > 0.0).then_some(top);
        fluid.extend(pts.into_iter().map(|x| (x, vel, s)));
    }
    let packed = pack_along_outlines(scene, &mut fluid, &bodies, &walls, up, layers)?;
    // the default sound speed: 20 sqrt(|g| H) over the tallest fluid
    // extent along g (the dam break's), or 10 times the fastest start or
    // body speed, whichever is larger
    let depth = if up.norm() > 0.0 {
        let (a, b) = fluid.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (x, _, _)| {
            (a.min(x.dot(&up)), b.max(x.dot(&up)))
        });
        b - a + dx
    } else {
        0.0
    };
    let mut body_speed = 0.0f64;
    if let Some(m) = bodies.motion(dx, layers)? {
        body_speed = m.max_speed(0.0);
        for s in 1..=64 {
            body_speed = body_speed.max(m.max_speed(s as f64 * scene.numerics.t_end / 64.0));
        }
    }
    let derived = (20.0 * (gravity.norm() * depth).sqrt()).max(10.0 * vmax.max(body_speed));
    let c0 = match scene.numerics.c0 {
        Some(c) => c,
        None if derived.is_finite() && derived > 0.0 => derived,
        None => {
            return Err(SphError::invalid(
                "numerics.c0",
                "null",
                "this scene has no gravity, start velocity or moving body to set the sound speed: give numerics.c0",
            ))
        }
    };
    // the scene's extent: the fluid and the wall particles, with a margin
    // of one spacing
    let (mut ext_lo, mut ext_hi) = (fluid[0].0, fluid[0].0);
    for x in fluid.iter().map(|f| &f.0).chain(&walls) {
        ext_lo = ext_lo.inf(x);
        ext_hi = ext_hi.sup(x);
    }
    ext_lo -= Vector::<D>::repeat(dx);
    ext_hi += Vector::<D>::repeat(dx);
    let mut probes = Vec::with_capacity(g.probes.len());
    for (i, p) in g.probes.iter().enumerate() {
        let f = format!("geometry.probes[{i}]");
        if p.name.is_empty() || !p.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            return Err(SphError::invalid(
                format!("{f}.name"),
                format!("\"{}\"", p.name),
                "must be non-empty letters, digits, '_' or '-' (it names CSV columns)",
            ));
        }
        if g.probes[..i].iter().any(|o| o.name == p.name) || g.bodies.iter().any(|b| b.name == p.name) {
            return Err(SphError::invalid(
                format!("{f}.name"),
                format!("\"{}\"", p.name),
                "a body or probe has that name",
            ));
        }
        let motion = match &p.body {
            None => None,
            Some(name) => match bodies.bodies().iter().find(|b| &b.name == name) {
                Some(b) => Some(b.motion.clone()),
                None => {
                    let known: Vec<&str> = bodies.bodies().iter().map(|b| b.name.as_str()).collect();
                    return Err(SphError::invalid(
                        format!("{f}.body"),
                        format!("\"{name}\""),
                        format!("no body has that name; the bodies are: {}", known.join(", ")),
                    ));
                }
            },
        };
        let outside = |x: &Vector<D>, axes: usize| (0..axes).any(|k| x[k] < ext_lo[k] || x[k] > ext_hi[k]);
        let extent =
            || format!("its fluid and walls span {:?} to {:?}", ext_lo.as_slice(), ext_hi.as_slice());
        let kind = match (&p.point, &p.gauge, &p.line) {
            (None, None, Some(l)) => {
                let (a, b) = (vector::<D>(&format!("{f}.line.from"), &l.from)?, vector::<D>(&format!("{f}.line.to"), &l.to)?);
                for (end, x) in [("from", &a), ("to", &b)] {
                    if outside(x, D) {
                        return Err(SphError::invalid(
                            format!("{f}.line.{end}"),
                            format!("{:?}", x.as_slice()),
                            format!("is outside the scene ({})", extent()),
                        ));
                    }
                }
                if !(2..=10_000).contains(&l.points) {
                    return Err(SphError::invalid(format!("{f}.line.points"), l.points, "must be 2 to 10000"));
                }
                if l.times.is_empty() {
                    return Err(SphError::invalid(format!("{f}.line.times"), "[]", "needs at least one time"));
                }
                for (k, &t) in l.times.iter().enumerate() {
                    let earlier = if k > 0 { l.times[k - 1] } else { f64::NEG_INFINITY };
                    if !(t.is_finite() && t >= 0.0 && t > earlier && t <= scene.numerics.t_end) {
                        return Err(SphError::invalid(
                            format!("{f}.line.times[{k}]"),
                            t,
                            format!("must increase, from 0 to numerics.t_end = {}", scene.numerics.t_end),
                        ));
                    }
                }
                if let Some(r) = &l.reference {
                    if line_column::<D>(&r.along).filter(|&c| c < 2 + D).is_none() {
                        return Err(SphError::invalid(
                            format!("{f}.line.reference.along"),
                            format!("\"{}\"", r.along),
                            "must be \"s\" or an axis of the scene (\"x\", \"y\", \"z\")",
                        ));
                    }
                    if line_column::<D>(&r.field).filter(|&c| c >= 2 + D).is_none() {
                        return Err(SphError::invalid(
                            format!("{f}.line.reference.field"),
                            format!("\"{}\"", r.field),
                            "must be a probe quantity: \"p\", \"rho\" or a velocity component of the scene",
                        ));
                    }
                    if r.points.is_empty() || r.points.iter().flatten().any(|v| !v.is_finite()) {
                        return Err(SphError::invalid(
                            format!("{f}.line.reference.points"),
                            format!("{} points", r.points.len()),
                            "needs finite (abscissa, value) pairs",
                        ));
                    }
                }
                let mut reference = l.reference.clone();
                if let Some(r) = &mut reference {
                    let [xs, vs] = r.scale.take().unwrap_or([1.0, 1.0]);
                    if !(xs.is_finite() && xs != 0.0 && vs.is_finite() && vs != 0.0) {
                        return Err(SphError::invalid(
                            format!("{f}.line.reference.scale"),
                            format!("[{xs}, {vs}]"),
                            "needs finite, non-zero factors",
                        ));
                    }
                    r.points.iter_mut().for_each(|q| *q = [q[0] * xs, q[1] * vs]);
                }
                ProbeKind::Line(a, b, l.points, l.times.clone(), reference)
            }
            (Some(pt), None, None) => {
                let x = vector::<D>(&format!("{f}.point"), pt)?;
                if outside(&x, D) {
                    return Err(SphError::invalid(
                        format!("{f}.point"),
                        format!("{pt:?}"),
                        format!("is outside the scene ({})", extent()),
                    ));
                }
                ProbeKind::Point(x)
            }
            (None, Some(xh), None) => {
                if xh.len() + 1 != D || xh.iter().any(|c| !c.is_finite()) {
                    return Err(SphError::invalid(
                        format!("{f}.gauge"),
                        format!("{xh:?}"),
                        format!("needs {} finite horizontal coordinates", D - 1),
                    ));
                }
                if (0..D - 1).any(|k| gravity[k] != 0.0) || gravity[D - 1] >= 0.0 {
                    return Err(SphError::invalid(
                        format!("{f}.gauge"),
                        format!("{xh:?}"),
                        "a free-surface gauge measures along the last axis: gravity must point down it",
                    ));
                }
                let mut x = Vector::<D>::zeros();
                x.as_mut_slice()[..D - 1].copy_from_slice(xh);
                if outside(&x, D - 1) {
                    return Err(SphError::invalid(
                        format!("{f}.gauge"),
                        format!("{xh:?}"),
                        format!("is outside the scene ({})", extent()),
                    ));
                }
                ProbeKind::Gauge(x, ext_lo[D - 1], ext_hi[D - 1])
            }
            _ => {
                return Err(SphError::invalid(
                    f.to_string(),
                    format!("\"{}\"", p.name),
                    "a probe takes one of `point` (a point probe), `line` (profiles along a segment) and `gauge` (a free-surface gauge)",
                ))
            }
        };
        let reference = match (&p.reference, &kind) {
            (None, _) => None,
            (Some(_), ProbeKind::Line(..)) => {
                return Err(SphError::invalid(
                    format!("{f}.reference"),
                    "(series)",
                    "a line probe's reference goes in line.reference (a profile)",
                ))
            }
            (Some(r), k) => {
                let fields: Vec<&str> = match k {
                    ProbeKind::Gauge(..) => vec!["eta"],
                    _ => ["p", "rho"].into_iter().chain(VEL[..D].iter().copied()).collect(),
                };
                if !fields.contains(&r.field.as_str()) {
                    return Err(SphError::invalid(
                        format!("{f}.reference.field"),
                        format!("\"{}\"", r.field),
                        format!("must be one of this probe's readings: {}", fields.join(", ")),
                    ));
                }
                let [ts, vs] = r.scale.unwrap_or([1.0, 1.0]);
                if !(ts.is_finite() && ts > 0.0 && vs.is_finite() && vs != 0.0) {
                    return Err(SphError::invalid(
                        format!("{f}.reference.scale"),
                        format!("[{ts}, {vs}]"),
                        "needs a finite time scale > 0 and a finite, non-zero value scale",
                    ));
                }
                if r.points.is_empty() || r.points.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(SphError::invalid(
                        format!("{f}.reference.points"),
                        format!("{} points", r.points.len()),
                        "needs finite (time, value) pairs",
                    ));
                }
                let pts = r.points.iter().map(|q| [q[0] * ts, q[1] * vs]).collect();
                Some((format!("{}_{}", p.name, r.field), pts, r.source.clone()))
            }
        };
        probes.push(Probe { name: p.name.clone(), kind, motion, reference });
    }
    let domain = match &g.domain {
        None => None,
        Some(d) => {
            if d.periodic.len() != D {
                return Err(SphError::invalid(
                    "geometry.domain.periodic",
                    format!("{:?}", d.periodic),
                    format!("needs {D} entries"),
                ));
            }
            let per: [bool; D] = std::array::from_fn(|k| d.periodic[k]);
            Some(Domain::periodic(
                vector::<D>("geometry.domain.lo", &d.lo)?,
                vector::<D>("geometry.domain.hi", &d.hi)?,
                per,
            )?)
        }
    };
    Ok(Plan {
        gravity,
        bodies,
        layers,
        c0,
        fluid,
        removed,
        wall_following: follower_taken.iter().filter(|t| **t).count(),
        packed,
        columns,
        probes,
        domain,
        lj_strength: None,
        walls,
        inputs,
    })
}

/// The fluid particles a custom scene starts from (positions, as `D`
/// coordinates each) and the number of lattice points removed because
/// they fell in a body.
pub fn initial_fluid(scene: &Scene) -> Result<(Vec<Vec<f64>>, usize)> {
    let geom: CustomGeometry = scene.geometry()?;
    fn go<const D: usize>(scene: &Scene, g: &CustomGeometry) -> Result<(Vec<Vec<f64>>, usize)> {
        let pl = plan::<D>(scene, g)?;
        Ok((pl.fluid.iter().map(|f| f.0.as_slice().to_vec()).collect(), pl.removed))
    }
    match geom.dimension {
        2 => go::<2>(scene, &geom),
        3 => go::<3>(scene, &geom),
        d => Err(SphError::invalid("geometry.dimension", d, "must be 2 or 3")),
    }
}

/// The fluid particles that follow the outlines of polygon and polyline
/// bodies (2D), as the swallowing bolus follows its wall
/// ([`sph_boundary::conforming::fill_conforming`]): [`CONFORMING_LAYERS`]
/// layers on each outline's fluid side at `(k + 1/2) dx`
/// ([`offset_layers`]), each inside a fluid region (`in_fluid`), none in a
/// body's solid, nearer than `dx/2` to an outline, or nearer than
/// [`SKIP_SPACING`]` dx` to a wall particle or to a follower placed
/// before; and the set of them. A fluid region takes
/// the followers inside it, and gives up its lattice points nearer than
/// [`SKIP_SPACING`]` dx` to one, so that the fluid meets a slanted or
/// curved wall as evenly as it meets a lattice wall.
fn wall_following_fluid<const D: usize>(
    bodies: &BodySet<D>,
    walls: &PointGrid<D>,
    dx: f64,
    layers: usize,
    in_fluid: &dyn Fn(&Vector<D>) -> bool,
) -> Result<(Vec<Vector<D>>, Near)> {
    let clear = 0.5 * dx * (1.0 - 1e-9);
    let offsets: Vec<f64> = (0..CONFORMING_LAYERS).map(|k| (k as f64 + 0.5) * dx).collect();
    let mut set = Near::new(SKIP_SPACING * dx);
    let mut out = Vec::new();
    for outline in fluid_outlines(bodies) {
        for q in offset_layers(&outline, &offsets, dx, clear)? {
            let mut x = Vector::<D>::zeros();
            x[0] = q[0];
            x[1] = q[1];
            if !in_fluid(&x)
                || bodies.in_solid(&x, dx, layers)
                || bodies.near_outline(&x, clear)
                || walls.nearest_within(&x, SKIP_SPACING * dx * (1.0 - 1e-9))
                || set.any_within(q)
            {
                continue;
            }
            set.add(q);
            out.push(x);
        }
    }
    Ok((out, set))
}

/// The outlines of the conforming polygon and polyline bodies
/// ([`Body::conforming`]), each with its fluid side.
fn fluid_outlines<const D: usize>(bodies: &BodySet<D>) -> Vec<Outline<'_>> {
    bodies
        .bodies()
        .iter()
        .filter(|b| b.conforming())
        .filter_map(|b| match &b.shape {
            BodyShape::Polygon(p) => Some(Outline::polygon(p, false)),
            BodyShape::Polyline { points, solid_left } => Some(Outline::polyline(points, !solid_left)),
            _ => None,
        })
        .collect()
}

/// Pseudo-time packing iterations of the fluid along conforming polygon
/// and polyline bodies ([`pack_along_outlines`]).
const PACK_ITERATIONS: usize = 300;

/// Relax the fluid within `(CONFORMING_LAYERS + 4) dx` of a conforming
/// polygon's or polyline's outline, and at least a kernel support below its region's
/// top, towards a uniform distribution, with everything else (the other
/// fluid, the wall particles) held: [`PACK_ITERATIONS`] steps of the
/// pseudo-time shifting of Colagrossi et al. (2012), Comput. Phys. Commun.
/// 183:1641, `dr_i = -0.1 dx^2 sum_j V grad_i W_ij` (cut to `0.1 dx`), as
/// [`crate::cases::packing::relax`] takes it. Where the followers meet the
/// lattice, or the outline turns, the spacing is uneven by up to a
/// quarter; under a hydrostatic pressure `p` that unevenness is a spurious
/// force `2 p / rho sum_j V grad W_ij` that rings through the tank, and
/// the packing drives that sum towards zero (it does not reach it: the
/// report gives the still-water force that is left). A particle that the
/// shifts would take into a body, or nearer than `dx/4` to an outline,
/// stays where it was placed. Returns the number of particles packed.
#[allow(clippy::type_complexity)]
fn pack_along_outlines<const D: usize>(
    scene: &Scene,
    fluid: &mut [(Vector<D>, Vector<D>, Option<f64>)],
    bodies: &BodySet<D>,
    walls: &[Vector<D>],
    up: Vector<D>,
    layers: usize,
) -> Result<usize> {
    let outlines = fluid_outlines(bodies);
    if outlines.is_empty() || D != 2 {
        return Ok(0);
    }
    let dx = scene.numerics.dx;
    let (kernel, support) = kernel_fn::<D>(scene)?;
    let band = (CONFORMING_LAYERS as f64 + 4.0) * dx;
    let planar = |x: &Vector<D>| Point::new(x[0], x[1]);
    let movable: Vec<usize> = (0..fluid.len())
        .filter(|&i| {
            let (x, _, s) = &fluid[i];
            s.is_some_and(|s| s - x.dot(&up) >= support)
                && outlines.iter().any(|o| o.distance(planar(x)) < band)
        })
        .collect();
    if movable.is_empty() {
        return Ok(0);
    }
    let mut is_movable = vec![false; fluid.len()];
    for &i in &movable {
        is_movable[i] = true;
    }
    let fixed: Vec<Vector<D>> = walls
        .iter()
        .copied()
        .chain((0..fluid.len()).filter(|&i| !is_movable[i]).map(|i| fluid[i].0))
        .collect();
    let fixed_grid = PointGrid::new(&fixed, support);
    let volume = dx.powi(D as i32);
    let (diffusion, cap) = (0.1 * dx * dx, 0.1 * dx);
    let start: Vec<Vector<D>> = movable.iter().map(|&i| fluid[i].0).collect();
    let mut pos = start.clone();
    let mut shift = vec![Vector::<D>::zeros(); pos.len()];
    let mut near = Vec::new();
    for _ in 0..PACK_ITERATIONS {
        let grid = PointGrid::new(&pos, support);
        for (k, s) in shift.iter_mut().enumerate() {
            let x = pos[k];
            let mut g = Vector::<D>::zeros();
            let mut add = |y: &Vector<D>| {
                let d = x - y;
                let r = d.norm();
                if r > 0.0 && r < support {
                    g += d * (kernel(r).1 / r * volume);
                }
            };
            fixed_grid.within(&x, support, &mut near);
            near.iter().for_each(|&j| add(&fixed[j]));
            grid.within(&x, support, &mut near);
            near.iter().for_each(|&j| add(&pos[j]));
            let d = g * -diffusion;
            let len = d.norm();
            *s = if len > cap { d * (cap / len) } else { d };
        }
        for (x, s) in pos.iter_mut().zip(&shift) {
            *x += s;
        }
    }
    for ((&i, x), x0) in movable.iter().zip(pos).zip(start) {
        let ok = !bodies.in_solid(&x, dx, layers) && !bodies.near_outline(&x, 0.25 * dx);
        fluid[i].0 = if ok { x } else { x0 };
    }
    Ok(movable.len())
}

/// Below this kernel sum `sum_j V_j W_ij` over the fluid and the wall
/// particles a fluid particle's support is cut ([`walled_in`]). On a
/// lattice the sum is 1 to within about 1 % inside the fluid, and 0.69 to
/// 0.80 in the top row under a flat free surface or one particle row
/// short of a wall (the quintic spline at h = dx and 1.2 dx, Wendland C2
/// at 1.3 dx and 2 dx).
const CUT_SUPPORT: f64 = 0.9;

/// Whether the walls hold the fluid in on every side at the start, with no
/// free surface: every fluid particle's kernel sum `sum_j V_j W_ij` over
/// the fluid and the wall particles at t = 0 (`V_j = m / rho0`, the
/// fluid's volume) is at least [`CUT_SUPPORT`]. A lid-driven cavity, whose
/// lid is a body of its own over an open tank, is walled in; a tank
/// filled to below its rim is not. Walls that move apart later are not
/// foreseen. Lennard-Jones walls have no particles, so their fluid reads
/// as cut.
fn walled_in<const D: usize>(
    scene: &Scene,
    pos: &[Vector<D>],
    vel: &[Vector<D>],
    mut boundary: Box<dyn sph_core::Boundary<D>>,
    mass: f64,
) -> Result<bool> {
    let (kernel, support) = kernel_fn::<D>(scene)?;
    let mut walls = sph_core::BoundaryParticles::<D>::default();
    // the wall particles at t = 0 (mirror images of this fluid for ghosts),
    // of a boundary built for this check only
    boundary.particles(0.0, pos, vel, &vec![mass; pos.len()], &mut walls)?;
    let all: Vec<Vector<D>> = pos.iter().chain(&walls.pos).copied().collect();
    let grid = PointGrid::new(&all, support);
    let volume = mass / scene.numerics.rho0;
    let mut near = Vec::new();
    Ok(pos.iter().all(|x| {
        grid.within(x, support, &mut near);
        near.iter().map(|&j| volume * kernel((all[j] - x).norm()).0).sum::<f64>() >= CUT_SUPPORT
    }))
}

/// A uniform grid of points for "is any point within `r`" queries.
pub(crate) struct PointGrid<const D: usize> {
    cell: f64,
    map: std::collections::HashMap<[i64; D], Vec<usize>>,
    pts: Vec<Vector<D>>,
}

impl<const D: usize> PointGrid<D> {
    pub(crate) fn new(pts: &[Vector<D>], cell: f64) -> Self {
        let mut map: std::collections::HashMap<[i64; D], Vec<usize>> = std::collections::HashMap::new();
        for (i, x) in pts.iter().enumerate() {
            map.entry(Self::key(x, cell)).or_default().push(i);
        }
        Self { cell, map, pts: pts.to_vec() }
    }

    fn key(x: &Vector<D>, cell: f64) -> [i64; D] {
        std::array::from_fn(|k| (x[k] / cell).floor() as i64)
    }

    /// Indices of the points within `r <= cell` of `x` (unordered cells,
    /// sorted indices: the same order on every run).
    pub(crate) fn within(&self, x: &Vector<D>, r: f64, out: &mut Vec<usize>) {
        out.clear();
        let c = Self::key(x, self.cell);
        let span = (r / self.cell).ceil() as i64;
        let side = (2 * span + 1) as usize;
        for idx in 0..side.pow(D as u32) {
            let mut rem = idx;
            let key: [i64; D] = std::array::from_fn(|k| {
                let o = (rem % side) as i64 - span;
                rem /= side;
                c[k] + o
            });
            if let Some(v) = self.map.get(&key) {
                out.extend(v.iter().copied().filter(|&j| (self.pts[j] - x).norm_squared() <= r * r));
            }
        }
        out.sort_unstable();
    }

    fn nearest_within(&self, x: &Vector<D>, r: f64) -> bool {
        let mut v = Vec::new();
        self.within(x, r, &mut v);
        !v.is_empty()
    }
}

fn build<const D: usize>(
    scene: &Scene,
    pl: &Plan<D>,
    k: &dyn crate::runner::KernelInfo<D>,
) -> Result<Setup<D>> {
    let n = &scene.numerics;
    let mut eos = make_eos(scene, pl.c0)?;
    let g = pl.gravity.norm();
    let up = if g > 0.0 { -pl.gravity / g } else { Vector::<D>::zeros() };
    // the hydrostatic pressure below a region's top, and its density
    let p_hydro = |x: &Vector<D>, top: f64| n.rho0 * g * (top - x.dot(&up)).max(0.0);
    let hydro = |x: &Vector<D>, top: f64| density_at_depth(&eos, n.rho0, g, top - x.dot(&up));
    let pos: Vec<Vector<D>> = pl.fluid.iter().map(|f| f.0).collect();
    let vel: Vec<Vector<D>> = pl.fluid.iter().map(|f| f.1).collect();
    let rho: Vec<f64> = pl.fluid.iter().map(|(x, _, s)| s.map_or(n.rho0, |s| hydro(x, s))).collect();
    // the hydrostatic pressure, where every fluid particle has one, offered
    // to an incompressible scheme as its first warm start (DFSPH takes it
    // with cold_start = initial)
    if eos.incompressible() && !pl.fluid.is_empty() && pl.fluid.iter().all(|f| f.2.is_some()) {
        let p: Vec<f64> = pl.fluid.iter().map(|(x, _, s)| s.map_or(0.0, |top| p_hydro(x, top))).collect();
        eos.start_pressure(&p);
    }
    let mass = k.mass();
    // the deepest column, from its top to the lower face of its lowest
    // lattice row
    let depth = pl.columns.iter().fold(0.0f64, |m, c| m.max(c.2 - (c.0.dot(&up) - 0.5 * n.dx)));
    let lj = pl.lj_strength.unwrap_or((5.0 * g * depth).max(pl.c0 * pl.c0 / 100.0));
    let walls = || -> Result<Box<dyn sph_core::Boundary<D>>> {
        if pl.bodies.bodies().is_empty() {
            Ok(Box::new(sph_core::NoBoundary))
        } else {
            make_boundary(scene, &pl.bodies, mass, k.support(), lj)
        }
    };
    let boundary = walls()?;
    let mut config = make_config::<D>(scene)?;
    config.gravity = pl.gravity;
    let open = pl.bodies.bodies().iter().all(|b| {
        !matches!(b.shape, BodyShape::Tank(TankBox { open_top: false, .. }) | BodyShape::Channel(_))
    });
    let confined_only = config.regularisation.transport_velocity.is_some()
        || config.pressure_gradient == Some(sph_core::PressureGradient::CorrectedDifference);
    if confined_only
        && open
        && !pl.domain.as_ref().is_some_and(|d| d.periodic.iter().all(|&q| q))
        && !walled_in(scene, &pos, &vel, walls()?, mass)?
    {
        crate::runner::refuse_confined_only_at_free_surface(&config, &scene.case)?;
    }
    if let Some(d) = &pl.domain {
        config.domain = *d;
    }
    // bounds: the fluid and the bodies' wall particles wherever their
    // motion takes them up to t_end (sampled 64 times), widened on every
    // side by the wall layers and half the scene's size (room for
    // splashes); a fluid particle past them stops the run
    let walls = &pl.walls;
    let (mut lo, mut hi) = pos.iter().chain(walls).fold((pos[0], pos[0]), |(a, b), x| (a.inf(x), b.sup(x)));
    if let Some(m) = pl.bodies.motion(n.dx, pl.layers)? {
        for step in 1..=64 {
            let t = n.t_end * step as f64 / 64.0;
            for (k, x0) in walls.iter().enumerate() {
                let x = m.state(k, x0, t).0;
                lo = lo.inf(&x);
                hi = hi.sup(&x);
            }
        }
    }
    let size = hi - lo;
    let margin = (pl.layers as f64 + 1.0) * n.dx + 0.5 * size.max();
    lo -= Vector::<D>::repeat(margin);
    hi += Vector::<D>::repeat(margin);
    // (periodic axes are not checked against them)
    config.bounds = Some((lo, hi));
    let columns = pl.columns.clone();
    let eos_w = eos.clone();
    let (rho0, band) = (n.rho0, pl.layers as f64 * n.dx + n.dx);
    let wall_rho = Box::new(move |x: &Vector<D>| {
        let mut best = rho0;
        for (a, b, top) in &columns {
            // a wall particle beside or below a hydrostatic column takes its pressure
            let beside = (0..D).all(|k| x[k] >= a[k] - band && x[k] <= b[k] + band);
            if beside {
                best = best.max(density_at_depth(&eos_w, rho0, g, top - x.dot(&up)));
            }
        }
        best
    });
    Ok(Setup { pos, vel, rho, wall_rho, mass, boundary, config, eos, inputs: pl.inputs.clone() })
}

/// The set-up of a scene from a custom geometry: the builder behind
/// `"case": "custom"`, which the built-in geometric cases (dam break,
/// hydrostatic tank, Poiseuille channel, Taylor-Green box) call as
/// presets with their own geometry, observers and metrics; a preset may
/// fix the Lennard-Jones walls' default strength (m^2/s^2).
pub(crate) fn preset_setup<const D: usize>(
    scene: &Scene,
    g: &CustomGeometry,
    k: &dyn crate::runner::KernelInfo<D>,
    lj_strength: Option<f64>,
) -> Result<Setup<D>> {
    let mut pl = plan::<D>(scene, g)?;
    pl.lj_strength = lj_strength;
    build(scene, &pl, k)
}

impl CustomGeometry {
    /// One fluid box `[0, hi]` at rest (hydrostatic if `hydrostatic`) in
    /// the given bodies: the geometry of the presets.
    pub(crate) fn preset<const D: usize>(
        fluid_hi: Vector<D>,
        hydrostatic: bool,
        bodies: Vec<BodySpec>,
    ) -> Self {
        CustomGeometry {
            dimension: D,
            gravity: None,
            domain: None,
            fluid: vec![FluidRegion {
                shape: ShapeSpec::Box { lo: vec![0.0; D], hi: fluid_hi.as_slice().to_vec() },
                velocity: None,
                hydrostatic,
            }],
            bodies,
            probes: Vec::new(),
        }
    }
}

impl CustomGeometry {
    /// The upper corner of the first fluid region's box (a preset's
    /// lattice box).
    pub(crate) fn fluid_box_hi(&self) -> Vec<f64> {
        match self.fluid.first().map(|f| &f.shape) {
            Some(ShapeSpec::Box { hi, .. }) => hi.clone(),
            _ => Vec::new(),
        }
    }
}

/// A built-in case's scene as a custom scene of the preset's geometry: the
/// case's numerics with its sound speed written out, its methods and
/// output, no probes.
pub(crate) fn scene_of(scene: &Scene, g: &CustomGeometry, c0: f64) -> Scene {
    let mut s = scene.clone();
    s.case = "custom".into();
    s.geometry = serde_json::to_value(g).expect("geometries serialise");
    s.numerics.c0 = Some(c0);
    s
}

/// Run a custom scene.
pub fn run(scene: &Scene, out: &Path, opts: &RunOptions, summary: &mut Summary) -> Result<RunOutput> {
    let geom: CustomGeometry = scene.geometry()?;
    match geom.dimension {
        2 => run_d::<2>(scene, &geom, out, opts, summary),
        3 => run_d::<3>(scene, &geom, out, opts, summary),
        d => Err(SphError::invalid("geometry.dimension", d, "must be 2 or 3")),
    }
}

fn run_d<const D: usize>(
    scene: &Scene,
    geom: &CustomGeometry,
    out: &Path,
    opts: &RunOptions,
    summary: &mut Summary,
) -> Result<RunOutput> {
    let pl = plan::<D>(scene, geom)?;
    let (kernel, support) = kernel_fn::<D>(scene)?;
    let m = scene.methods.resolve()?;
    let ranges = if pl.bodies.bodies().is_empty() {
        Vec::new()
    } else {
        pl.bodies.ranges(scene.numerics.dx, pl.layers)?
    };
    let mut obs = CustomObserver {
        rho0: scene.numerics.rho0,
        h: scene.h(),
        kernel,
        support,
        eos: make_eos(scene, pl.c0)?,
        viscosity: Viscosity::from_params(&m.viscosity)?,
        lines: vec![(0, Vec::new()); pl.probes.len()],
        probes: pl.probes.clone(),
        dx: scene.numerics.dx,
        bodies: pl
            .bodies
            .bodies()
            .iter()
            .zip(ranges)
            .map(|(b, r)| (b.name.clone(), r, b.shape.centre(), b.motion.clone()))
            .collect(),
        domain: pl.domain.unwrap_or_else(Domain::open),
    };
    let (probe_cols, force_cols) = (obs.probe_columns(), obs.force_columns());
    summary.metric("fluid_removed_in_bodies", pl.removed as f64)?;
    summary.metric("fluid_wall_following", pl.wall_following as f64)?;
    summary.metric("fluid_packed", pl.packed as f64)?;
    summary.metric("c0", pl.c0)?;
    let result = run_scene::<D>(scene, |k| build(scene, &pl, k), &mut obs, out, opts)?;
    let tables = [
        ("probes", &probe_cols, "probe readings (p in Pa)", "value"),
        ("forces", &force_cols, "force on each body (N, per m in 2D)", "force"),
    ];
    for (name, cols, title, ylabel) in tables {
        if cols.is_empty() {
            continue;
        }
        let mut header = vec!["time".to_string()];
        header.extend(cols.iter().cloned());
        let refs: Vec<&str> = header.iter().map(String::as_str).collect();
        let mut csv = crate::output::Csv::new(&refs);
        let series: Vec<Vec<(f64, f64)>> = cols.iter().map(|c| result.column(c)).collect();
        for (r, row) in result.rows.iter().enumerate() {
            let mut cells = vec![crate::output::num(row.1)];
            cells.extend(series.iter().map(|s| crate::output::num(s[r].1)));
            csv.row(&cells);
        }
        csv.write(&out.join(format!("{name}.csv")))?;
        let mut fig = Figure::new(&format!("{}: {title}", scene.case), "t (s)", ylabel);
        for (c, s) in cols.iter().zip(&series) {
            // plot the pressures and the total forces; dry probe times are gaps
            let shown = if name == "probes" {
                c.ends_with("_p") || c.ends_with("_eta")
            } else {
                AXES[..D].iter().any(|a| c.ends_with(&format!("_f{a}")))
            };
            if shown {
                fig = fig.with(Series::line(c, s.iter().copied().filter(|p| p.1.is_finite()).collect()));
            }
        }
        fig.write(&out.join(format!("{name}.svg")))?;
        summary.files.extend([format!("{name}.csv"), format!("{name}.svg")]);
    }
    for b in &geom.bodies {
        let Some(v) = &b.expected_force else { continue };
        let fr = vector::<D>("expected_force", v)?;
        let cols: Vec<Vec<(f64, f64)>> =
            AXES[..D].iter().map(|a| result.column(&format!("{}_f{a}", b.name))).collect();
        // the worst over the rows; a NaN force is the worst of all
        let worst_abs = (0..cols[0].len()).fold(0.0f64, |m, r| {
            let e = (Vector::<D>::from_fn(|k, _| cols[k][r].1) - fr).norm();
            if m.is_nan() || e.is_nan() {
                f64::NAN
            } else {
                m.max(e)
            }
        });
        let worst = worst_abs / fr.norm();
        summary.metric(&format!("{}_force_ref_max_abs_error", b.name), worst_abs)?;
        summary.metric(&format!("{}_force_ref_max_rel_error", b.name), worst)?;
    }
    for probe in &obs.probes {
        let Some((col, points, source)) = &probe.reference else { continue };
        // a reference point next to a dry reading (NaN) is not compared
        let series = result.column(col);
        let errs: Vec<f64> = deviations(&series, points).into_iter().filter(|e| e.is_finite()).collect();
        reference_metrics(summary, &probe.name, &errs)?;
        let series: Vec<(f64, f64)> = series.into_iter().filter(|q| q.1.is_finite()).collect();
        let svg = format!("probe_{}.svg", probe.name);
        Figure::new(&format!("{}: probe {} against the reference", scene.case, probe.name), "t (s)", col)
            .with(Series::line(col, series))
            .with(Series::points(source, points.iter().map(|q| (q[0], q[1])).collect()))
            .write(&out.join(&svg))?;
        summary.files.push(svg);
    }
    for (probe, (_, rows)) in obs.probes.iter().zip(&obs.lines) {
        let ProbeKind::Line(_, _, _, _, reference) = &probe.kind else { continue };
        let mut header: Vec<String> = vec!["time".into(), "s".into()];
        header.extend(AXES[..D].iter().map(|a| a.to_string()));
        header.extend(["p".to_string(), "rho".to_string()]);
        header.extend(VEL[..D].iter().map(|a| a.to_string()));
        let refs: Vec<&str> = header.iter().map(String::as_str).collect();
        let mut csv = crate::output::Csv::new(&refs);
        csv.comment(&format!(
            "line probe `{}`: profiles at the first output at or after each requested time",
            probe.name
        ));
        for r in rows {
            csv.row(&r.iter().map(|v| crate::output::num(*v)).collect::<Vec<_>>());
        }
        let file = format!("line_{}.csv", probe.name);
        csv.write(&out.join(&file))?;
        // the plot: the reference's field against its abscissa, else u
        // along the line
        let (xa, ya, xl, yl) = match reference {
            Some(r) => (
                line_column::<D>(&r.along).expect("checked"),
                line_column::<D>(&r.field).expect("checked"),
                r.along.clone(),
                r.field.clone(),
            ),
            None => (1, 4 + D, "s".to_string(), "u".to_string()),
        };
        let mut fig = Figure::new(&format!("{}: line probe {}", scene.case, probe.name), &xl, &yl);
        let times: Vec<f64> = rows.iter().map(|r| r[0]).fold(Vec::new(), |mut v, t| {
            if v.last() != Some(&t) {
                v.push(t);
            }
            v
        });
        for t in &times {
            let pts =
                rows.iter().filter(|r| r[0] == *t && r[ya].is_finite()).map(|r| (r[xa], r[ya])).collect();
            fig = fig.with(Series::line(&format!("t = {t:.3} s"), pts));
        }
        if let (Some(r), Some(last)) = (reference, times.last()) {
            fig = fig.with(Series::points(&r.source, r.points.iter().map(|p| (p[0], p[1])).collect()));
            let mut prof: Vec<(f64, f64)> =
                rows.iter().filter(|q| q[0] == *last && q[ya].is_finite()).map(|q| (q[xa], q[ya])).collect();
            prof.sort_by(|a, b| a.0.total_cmp(&b.0));
            reference_metrics(summary, &probe.name, &deviations(&prof, &r.points))?;
        }
        let svg = format!("line_{}.svg", probe.name);
        fig.write(&out.join(&svg))?;
        summary.files.extend([file, svg]);
    }
    Ok(result)
}

/// The default custom scene: still water 1 m deep in a tank 1 m wide,
/// with a solid block 0.2 m x 0.2 m held under water, probes at mid-depth,
/// at three-quarter depth and on the floor, one above the water (dry), a
/// free-surface gauge and a vertical line probe.
/// The generalized wall condition (Adami, Hu & Adams 2012) on 4 layers,
/// Antuono's delta-SPH, artificial viscosity alpha = 0.5 (the
/// `hydrostatic` case's choices), and the quintic spline at h = 1.2 dx,
/// whose kernel-gradient moment on the square start lattice is closer to
/// the identity than the cubic spline's at h = 1.3 dx (1.05 % off in the
/// vertical), so the start is closer to the discrete equilibrium.
pub fn default_scene() -> Scene {
    use crate::scene::{MethodChoice, Methods, Numerics, OutputOptions};
    use serde_json::json;
    Scene {
        case: "custom".into(),
        geometry: json!({
            "dimension": 2,
            "fluid": [{"shape": {"box": {"lo": [0.0, 0.0], "hi": [1.0, 1.0]}}}],
            "bodies": [
                {"name": "tank", "shape": {"tank": {"lo": [0.0, 0.0], "hi": [1.0, 1.5]}}},
                {"name": "block", "shape": {"box": {"lo": [0.4, 0.3], "hi": [0.6, 0.5]}}}
            ],
            "probes": [
                {"name": "mid", "point": [0.2, 0.5],
                 "reference": {"source": "rho0 g (H - y), in units of rho0 g H", "field": "p",
                               "points": [[0.0, 0.5], [0.5, 0.5], [1.0, 0.5]], "scale": [1.0, 9810.0]}},
                {"name": "deep", "point": [0.8, 0.25]},
                {"name": "floor", "point": [0.2, 0.0]},
                {"name": "air", "point": [0.5, 1.3]},
                {"name": "surface", "gauge": [0.2]},
                {"name": "column", "line": {"from": [0.1, 0.0], "to": [0.1, 1.0], "points": 41, "times": [0.5, 1.0],
                    "reference": {"source": "rho0 g (H - y)", "along": "y", "field": "p",
                        "points": [[0.0, 9810.0], [0.2, 7848.0], [0.4, 5886.0], [0.6, 3924.0], [0.8, 1962.0]]}}}
            ]
        }),
        numerics: Numerics {
            dx: 0.025,
            h_over_dx: 1.2,
            rho0: 1000.0,
            c0: None,
            gravity: 9.81,
            t_end: 1.0,
            dt: None,
            output_every: 0.01,
            snapshot_every: 0.25,
            max_density_error: 0.1,
            neighbour_skin: sph_core::DEFAULT_NEIGHBOUR_SKIN,
            max_steps: crate::scene::DEFAULT_MAX_STEPS,
            checkpoint_every: None,
            max_particles_out: None,
        },
        methods: Methods {
            kernel: MethodChoice::named(<sph_kernels::QuinticSpline as sph_core::Registered>::SPEC.name),
            boundary: MethodChoice::with(sph_boundary::GENERALIZED_WALLS.name, json!({"layers": 4})),
            density_diffusion: MethodChoice::named(
                <sph_core::diffusion::Antuono as sph_core::Registered>::SPEC.name,
            ),
            viscosity: MethodChoice::with(
                <sph_core::viscosity::ArtificialViscosity as sph_core::Registered>::SPEC.name,
                json!({"alpha": 0.5, "beta": 0.0}),
            ),
            regularisation: Vec::new(),
            ..Methods::default()
        },
        output: OutputOptions::default(),
        dir: None,
    }
}
