//! Named wall bodies, each with its own shape and prescribed motion, as a
//! scene file describes them: tanks with an open top and solid boxes
//! (dimension-generic). A [`BodySet`] is the [`WallGeometry`] of all of
//! them: its wall layers are the bodies' layers one after the other, and
//! its motion moves each body's particles by that body's motion.

use std::ops::Range;
use std::sync::Arc;

use sph_core::{Result, SphError, Vector};

use crate::conforming::{offset_layers, Near, Outline, SKIP_SPACING};
use crate::contour::Point;
use crate::motion::{Keyframed, Keyframes, Oscillation, Static, WallMotion};
use crate::registry::{Channel, WallGeometry};
use crate::{Plane, TankBox};

/// The shape of a wall body.
#[derive(Debug, Clone, PartialEq)]
pub enum BodyShape<const D: usize> {
    /// A tank: the fluid is inside `[lo, hi]`, the wall layers outside
    /// ([`TankBox::wall_layers`]).
    Tank(TankBox<D>),
    /// A plane channel (2D): walls along `y = 0` and `y = width` over
    /// `0 <= x <= length`, the fluid between them, the wall layers outside
    /// ([`Channel`]); with the first axis periodic over `length`, an
    /// endless channel.
    Channel(Channel),
    /// A solid box `[lo, hi]`: the fluid is outside, the wall layers fill
    /// the box to a depth of `layers dx` under its surface, on the lattice
    /// of cell centres `(i + 1/2) dx` (the fluid's), so a box whose faces
    /// lie on multiples of `dx` continues the fluid lattice.
    Solid {
        /// Lower corner.
        lo: Vector<D>,
        /// Upper corner.
        hi: Vector<D>,
    },
    /// A solid simple polygon (2D): the fluid is outside, the wall layers
    /// are the lattice points inside it within `layers dx` of its edges.
    Polygon(Vec<Point>),
    /// An open polyline wall (2D): a floor, a slope, a baffle. The wall
    /// layers are the lattice points within `layers dx` of it on its solid
    /// side: to the left of the direction from the first vertex to the
    /// last if `solid_left`, else to the right.
    Polyline {
        /// The vertices, in order.
        points: Vec<Point>,
        /// Which side is solid.
        solid_left: bool,
    },
}

/// How a polygon or polyline body is filled with wall particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fill {
    /// The fluid's lattice ([`BodyShape::wall_layers`]): a staircase along
    /// a slanted outline that continues the fluid lattice exactly.
    #[default]
    Lattice,
    /// Layers along the outline ([`BodyShape::conforming_layers`]).
    Conforming,
}

/// The number of vertices of a polygon or polyline.
fn outline_len<const D: usize>(s: &BodyShape<D>) -> usize {
    match s {
        BodyShape::Polygon(p) | BodyShape::Polyline { points: p, .. } => p.len(),
        _ => 0,
    }
}

/// A planar point as a point of `D` dimensions (the others zero).
fn lift<const D: usize>(p: Point) -> Vector<D> {
    let mut x = Vector::<D>::zeros();
    x[0] = p[0];
    x[1] = p[1];
    x
}

impl<const D: usize> BodyShape<D> {
    /// Check the shape.
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::Polygon(p) => {
                if D != 2 || p.len() < 3 || p.iter().any(|v| !(v[0].is_finite() && v[1].is_finite())) {
                    return Err(SphError::InvalidGeometry(format!(
                        "a polygon body needs D = 2 and at least 3 finite vertices ({} in {D}D)",
                        p.len()
                    )));
                }
                crate::contour::check_simple(p, "polygon body")
            }
            Self::Polyline { points, .. } => {
                if D != 2
                    || points.len() < 2
                    || points.iter().any(|v| !(v[0].is_finite() && v[1].is_finite()))
                {
                    return Err(SphError::InvalidGeometry(format!(
                        "a polyline body needs D = 2 and at least 2 finite vertices ({} in {D}D)",
                        points.len()
                    )));
                }
                Ok(())
            }
            Self::Channel(c) => {
                if D != 2 {
                    return Err(SphError::InvalidGeometry(format!("a channel body is 2D (here {D}D)")));
                }
                for (what, v) in [("length", c.length), ("width", c.width)] {
                    if !(v.is_finite() && v > 0.0) {
                        return Err(SphError::InvalidGeometry(format!(
                            "a channel's {what} must be finite and > 0 (here {v})"
                        )));
                    }
                }
                Ok(())
            }
            _ => {
                let (lo, hi) = self.corners(0.0);
                TankBox { lo, hi, open_top: false }.validate()
            }
        }
    }

    /// The bounding box of the shape's solid part, widened by `band`
    /// around polygons and polylines.
    pub fn corners(&self, band: f64) -> (Vector<D>, Vector<D>) {
        let planar = |pts: &[Point], band: f64| {
            let (a, b) = crate::contour::bounding_box(pts);
            let (mut lo, mut hi) = (Vector::<D>::zeros(), Vector::<D>::zeros());
            for k in 0..D.min(2) {
                lo[k] = a[k] - band;
                hi[k] = b[k] + band;
            }
            (lo, hi)
        };
        match self {
            Self::Tank(t) => (t.lo, t.hi),
            Self::Channel(c) => planar(&[Point::new(0.0, 0.0), Point::new(c.length, c.width)], 0.0),
            Self::Solid { lo, hi } => (*lo, *hi),
            Self::Polygon(p) => planar(p, 0.0),
            Self::Polyline { points, .. } => planar(points, band),
        }
    }

    /// True if `x` lies in the solid part of the body at its reference
    /// position (outside a tank's interior, below its open top's height
    /// for the sides; inside a solid box or polygon; on the solid side of
    /// a polyline), within `layers dx` of the wall surface for tanks and
    /// polylines.
    pub fn in_solid(&self, x: &Vector<D>, dx: f64, layers: usize) -> bool {
        let band = layers as f64 * dx;
        match self {
            Self::Tank(t) => {
                let mut inside = true;
                let mut within = true;
                for k in 0..D {
                    let top = if k == D - 1 && t.open_top { f64::INFINITY } else { t.hi[k] + band };
                    inside &= x[k] >= t.lo[k] && x[k] <= t.hi[k];
                    within &= x[k] >= t.lo[k] - band && x[k] <= top;
                }
                within && !inside
            }
            Self::Channel(c) => {
                let y = x[D - 1];
                (y < 0.0 && y >= -band) || (y > c.width && y <= c.width + band)
            }
            Self::Solid { lo, hi } => (0..D).all(|k| x[k] >= lo[k] && x[k] <= hi[k]),
            Self::Polygon(p) => crate::contour::contains(p, Point::new(x[0], x[1])),
            Self::Polyline { points, solid_left } => {
                let (d, side) = crate::contour::polyline_distance(points, Point::new(x[0], x[1]));
                d < band && (side > 0.0) == *solid_left && side != 0.0
            }
        }
    }

    /// Centres of `layers` layers of wall particles at spacing `dx`, on
    /// the lattice of cell centres `(i + 1/2) dx` (the fluid's), within
    /// `layers dx` of the surface in the solid (the channel's own rows for
    /// a channel): along a slanted or curved outline, a staircase that
    /// continues the fluid lattice.
    pub fn wall_layers(&self, dx: f64, layers: usize) -> Result<Vec<Vector<D>>> {
        match self {
            Self::Tank(t) => t.wall_layers(dx, layers),
            Self::Channel(c) => {
                self.validate()?;
                Ok(c.wall_layers(dx, layers)?.into_iter().map(lift).collect())
            }
            _ => {
                self.validate()?;
                let out = self.lattice_band(dx, layers)?;
                if out.is_empty() {
                    let (lo, hi) = self.corners(layers as f64 * dx);
                    return Err(SphError::InvalidGeometry(format!(
                        "a body spanning {:?} to {:?} holds no lattice point at dx = {dx}",
                        lo.as_slice(),
                        hi.as_slice()
                    )));
                }
                Ok(out)
            }
        }
    }

    /// Wall layers that follow the outline of a polygon or polyline
    /// ([`Fill::Conforming`]): layer `k` at `(k + 1/2) dx` under it, each
    /// resampled at arc-length spacing about `dx`
    /// ([`crate::conforming::offset_layers`]), and where those layers are
    /// cut (a sharp corner, a part thinner than the layers) the lattice
    /// points of the band that are at least [`SKIP_SPACING`]` dx` from
    /// them. Other shapes: [`BodyShape::wall_layers`].
    pub fn conforming_layers(&self, dx: f64, layers: usize) -> Result<Vec<Vector<D>>> {
        let outline = match self {
            Self::Polygon(p) => Outline::polygon(p, true),
            Self::Polyline { points, solid_left } => Outline::polyline(points, *solid_left),
            _ => return self.wall_layers(dx, layers),
        };
        self.validate()?;
        let offsets: Vec<f64> = (0..layers).map(|k| (k as f64 + 0.5) * dx).collect();
        let mut pts: Vec<Vector<D>> =
            offset_layers(&outline, &offsets, dx, 0.0)?.into_iter().map(lift).collect();
        let mut near = Near::new(SKIP_SPACING * dx);
        pts.iter().for_each(|x| near.add(Point::new(x[0], x[1])));
        let top_up = self.lattice_band(dx, layers)?;
        pts.extend(top_up.into_iter().filter(|x| !near.any_within(Point::new(x[0], x[1]))));
        if pts.is_empty() {
            return Err(SphError::InvalidGeometry(format!(
                "a body of {} vertices holds no wall particle at dx = {dx}",
                outline_len(self)
            )));
        }
        Ok(pts)
    }

    /// The points of the lattice of cell centres `(i + 1/2) dx` in the
    /// body's solid within `layers dx` of its surface (the wall layers of a
    /// box; where the outline-following layers of a polygon or polyline
    /// are cut).
    fn lattice_band(&self, dx: f64, layers: usize) -> Result<Vec<Vector<D>>> {
        let band = layers as f64 * dx;
        let (lo, hi) = self.corners(band);
        let first: [i64; D] = std::array::from_fn(|k| (lo[k] / dx - 0.5).ceil() as i64);
        let last: [i64; D] = std::array::from_fn(|k| (hi[k] / dx - 0.5).floor() as i64);
        let counts: [usize; D] = std::array::from_fn(|k| (last[k] - first[k] + 1).max(0) as usize);
        let total = counts
            .iter()
            .try_fold(1usize, |acc, &c| acc.checked_mul(c).filter(|&t| t <= 100_000_000))
            .ok_or_else(|| SphError::invalid("dx", dx, "too small for the body: too many wall particles"))?;
        let mut out = Vec::new();
        for idx in 0..total {
            let mut rem = idx;
            let mut x = Vector::<D>::zeros();
            for k in 0..D {
                x[k] = (first[k] + (rem % counts[k]) as i64) as f64 * dx + 0.5 * dx;
                rem /= counts[k];
            }
            let keep = match self {
                Self::Solid { lo, hi } => {
                    (0..D).map(|k| (x[k] - lo[k]).min(hi[k] - x[k])).fold(f64::INFINITY, f64::min) < band
                }
                Self::Polygon(p) => {
                    let q = Point::new(x[0], x[1]);
                    crate::contour::contains(p, q) && crate::contour::distance(p, q) < band
                }
                _ => self.in_solid(&x, dx, layers),
            };
            if keep {
                out.push(x);
            }
        }
        Ok(out)
    }

    /// Points on the wall surface at spacing about `ds` (Lennard-Jones
    /// walls): the faces of tanks and boxes, the outline of polygons and
    /// polylines.
    pub fn surface_points(&self, ds: f64) -> Result<Vec<Vector<D>>> {
        match self {
            Self::Tank(t) => t.surface_points(ds),
            Self::Channel(c) => {
                self.validate()?;
                Ok(c.surface_points(ds)?.into_iter().map(lift).collect())
            }
            Self::Solid { lo, hi } => TankBox { lo: *lo, hi: *hi, open_top: false }.surface_points(ds),
            Self::Polygon(p) => {
                let n = (crate::contour::perimeter(p) / ds).ceil().max(3.0) as usize;
                Ok(crate::contour::resample(p, n, 0.0).into_iter().map(lift).collect())
            }
            Self::Polyline { points, .. } => {
                let mut out = vec![lift(points[0])];
                for w in points.windows(2) {
                    let n = ((w[1] - w[0]).norm() / ds).ceil().max(1.0) as usize;
                    out.extend((1..=n).map(|k| lift(w[0] + (w[1] - w[0]) * (k as f64 / n as f64))));
                }
                Ok(out)
            }
        }
    }

    /// The reference point of the body's torque: the centre of its
    /// bounding box.
    pub fn centre(&self) -> Vector<D> {
        let (lo, hi) = self.corners(0.0);
        (lo + hi) * 0.5
    }
}

/// How a body moves.
#[derive(Debug, Clone, PartialEq)]
pub enum BodyMotion<const D: usize> {
    /// At rest.
    Fixed,
    /// `x = x0 + v t`.
    Velocity(Vector<D>),
    /// In place, moving tangentially at this velocity ([`Sliding`]).
    Sliding(Vector<D>),
    /// `x = x0 + A sin(2 pi f t)` ([`Oscillation`]).
    Sinusoidal {
        /// Amplitude (m).
        amplitude: Vector<D>,
        /// Frequency (Hz).
        frequency: f64,
    },
    /// Rotation at the angular velocity `omega` (rad/s) about `centre`: in
    /// the plane in 2D, about the axis `axis` (a unit vector) in 3D,
    /// counter-clockwise seen from where the axis points.
    Rotation {
        /// Centre of rotation (m).
        centre: Vector<D>,
        /// Angular velocity (rad/s).
        omega: f64,
        /// Unit axis (3D only; ignored in 2D).
        axis: [f64; 3],
    },
    /// Keyframes of displacement and (2D) angle ([`Keyframes`]).
    Keyframes(Arc<Keyframes<D>>),
}

impl<const D: usize> BodyMotion<D> {
    /// Check the parameters (`field` names the motion in messages).
    pub fn validate(&self, field: &str) -> Result<()> {
        let finite = |v: &Vector<D>| v.iter().all(|c| c.is_finite());
        match self {
            Self::Fixed => Ok(()),
            Self::Velocity(v) | Self::Sliding(v) if finite(v) => Ok(()),
            Self::Velocity(v) | Self::Sliding(v) => {
                Err(SphError::invalid(field, format!("{:?}", v.as_slice()), "must be finite"))
            }
            Self::Sinusoidal { amplitude, frequency } => {
                if !finite(amplitude) {
                    return Err(SphError::invalid(
                        format!("{field}.amplitude"),
                        format!("{:?}", amplitude.as_slice()),
                        "must be finite",
                    ));
                }
                if !(frequency.is_finite() && *frequency >= 0.0) {
                    return Err(SphError::invalid(
                        format!("{field}.frequency"),
                        frequency,
                        "must be finite and >= 0",
                    ));
                }
                Ok(())
            }
            Self::Rotation { centre, omega, axis } => {
                if !finite(centre) {
                    return Err(SphError::invalid(
                        format!("{field}.centre"),
                        format!("{:?}", centre.as_slice()),
                        "must be finite",
                    ));
                }
                if !omega.is_finite() {
                    return Err(SphError::invalid(format!("{field}.omega"), omega, "must be finite"));
                }
                let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
                if D == 3 && (n.is_nan() || (n - 1.0).abs() >= 1e-9) {
                    return Err(SphError::invalid(
                        format!("{field}.axis"),
                        format!("{axis:?}"),
                        "must be a unit vector",
                    ));
                }
                if D != 2 && D != 3 {
                    return Err(SphError::invalid(field, "rotation", "rotations are defined in 2D and 3D"));
                }
                Ok(())
            }
            Self::Keyframes(k) => {
                if D != 2 && k.rotates() {
                    return Err(SphError::invalid(field, "angle", "keyframe angles are 2D only"));
                }
                Ok(())
            }
        }
    }

    /// The motion of the given particles (their reference positions bound
    /// the speed of a rotation) as a [`WallMotion`].
    pub fn wall_motion(&self, particles: &[Vector<D>]) -> Box<dyn WallMotion<D>> {
        let reach = |c: &Vector<D>| particles.iter().fold(0.0f64, |m, x| m.max((x - c).norm()));
        match self {
            Self::Fixed => Box::new(Static),
            Self::Velocity(velocity) => Box::new(Translation { velocity: *velocity }),
            Self::Sliding(velocity) => Box::new(Sliding { velocity: *velocity }),
            Self::Sinusoidal { amplitude, frequency } => {
                Box::new(Oscillation { amplitude: *amplitude, omega: 2.0 * std::f64::consts::PI * frequency })
            }
            Self::Rotation { centre, omega, axis } => {
                Box::new(Rotation { centre: *centre, omega: *omega, axis: *axis, radius: reach(centre) })
            }
            Self::Keyframes(k) => Box::new(Keyframed { frames: k.clone(), radius: reach(&k.centre) }),
        }
    }
}

/// Uniform translation `x = x0 + v t` (a towed body, a moving lid).
#[derive(Debug, Clone, Copy)]
pub struct Translation<const D: usize> {
    /// Velocity (m/s).
    pub velocity: Vector<D>,
}

impl<const D: usize> WallMotion<D> for Translation<D> {
    fn state(&self, _k: usize, x0: &Vector<D>, t: f64) -> (Vector<D>, Vector<D>) {
        (x0 + self.velocity * t, self.velocity)
    }
    fn max_speed(&self, _t: f64) -> f64 {
        self.velocity.norm()
    }
}

/// A wall that keeps its place and moves along itself at `velocity` (the
/// lid of a driven cavity, a conveyor): `x = x0`, `v = velocity`. Meant
/// for a velocity tangent to the wall's surface.
#[derive(Debug, Clone, Copy)]
pub struct Sliding<const D: usize> {
    /// Tangential velocity (m/s).
    pub velocity: Vector<D>,
}

impl<const D: usize> WallMotion<D> for Sliding<D> {
    fn state(&self, _k: usize, x0: &Vector<D>, _t: f64) -> (Vector<D>, Vector<D>) {
        (*x0, self.velocity)
    }
    fn max_speed(&self, _t: f64) -> f64 {
        self.velocity.norm()
    }
}

/// Rigid rotation at angular velocity `omega` about `centre`:
/// `x = c + R(omega t) (x0 - c)`, `v = omega e x (x - c)` (2D: `e` the
/// out-of-plane unit vector; 3D: `axis`, Rodrigues' formula).
#[derive(Debug, Clone, Copy)]
pub struct Rotation<const D: usize> {
    /// Centre (m).
    pub centre: Vector<D>,
    /// Angular velocity (rad/s).
    pub omega: f64,
    /// Unit axis (3D).
    pub axis: [f64; 3],
    /// Bound on the particles' distance from the centre (m), for the
    /// speed bound `|omega| radius`.
    pub radius: f64,
}

impl<const D: usize> Rotation<D> {
    fn rotate(&self, r: &Vector<D>, t: f64) -> (Vector<D>, Vector<D>) {
        let (s, c) = (self.omega * t).sin_cos();
        let mut x = Vector::<D>::zeros();
        let mut v = Vector::<D>::zeros();
        if D == 2 {
            x[0] = c * r[0] - s * r[1];
            x[1] = s * r[0] + c * r[1];
            v[0] = -self.omega * x[1];
            v[1] = self.omega * x[0];
        } else if D == 3 {
            let k = Vector::<3>::new(self.axis[0], self.axis[1], self.axis[2]);
            let r3 = Vector::<3>::new(r[0], r[1], r[2]);
            let x3 = r3 * c + k.cross(&r3) * s + k * (k.dot(&r3) * (1.0 - c));
            let v3 = k.cross(&x3) * self.omega;
            for a in 0..3 {
                x[a] = x3[a];
                v[a] = v3[a];
            }
        }
        (x, v)
    }
}

impl<const D: usize> WallMotion<D> for Rotation<D> {
    fn state(&self, _k: usize, x0: &Vector<D>, t: f64) -> (Vector<D>, Vector<D>) {
        let (x, v) = self.rotate(&(x0 - self.centre), t);
        (self.centre + x, v)
    }
    /// The centripetal acceleration `-omega^2 r_perp`, `r_perp` the
    /// particle's offset from the axis.
    fn acceleration(&self, _k: usize, x0: &Vector<D>, t: f64) -> Vector<D> {
        let (r, _) = self.rotate(&(x0 - self.centre), t);
        let mut perp = r;
        if D == 3 {
            let along = r[0] * self.axis[0] + r[1] * self.axis[1] + r[2] * self.axis[2];
            for a in 0..3 {
                perp[a] -= along * self.axis[a];
            }
        }
        perp * (-self.omega * self.omega)
    }
    fn max_speed(&self, _t: f64) -> f64 {
        self.omega.abs() * self.radius
    }
}

/// A named body: its shape and motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Body<const D: usize> {
    /// Name (in `forces.csv` column names).
    pub name: String,
    /// Shape.
    pub shape: BodyShape<D>,
    /// Motion.
    pub motion: BodyMotion<D>,
    /// How a polygon or polyline is filled (other shapes: their lattice).
    pub fill: Fill,
}

impl<const D: usize> Body<D> {
    /// A body filled on the lattice ([`Fill::Lattice`]).
    pub fn new(name: impl Into<String>, shape: BodyShape<D>, motion: BodyMotion<D>) -> Self {
        Self { name: name.into(), shape, motion, fill: Fill::Lattice }
    }

    /// The body's wall particles at its reference position, by its fill.
    pub fn wall_layers(&self, dx: f64, layers: usize) -> Result<Vec<Vector<D>>> {
        match self.fill {
            Fill::Lattice => self.shape.wall_layers(dx, layers),
            Fill::Conforming => self.shape.conforming_layers(dx, layers),
        }
    }

    /// True if the body's wall follows its outline (a polygon or polyline
    /// with [`Fill::Conforming`]).
    pub fn conforming(&self) -> bool {
        self.fill == Fill::Conforming
            && matches!(self.shape, BodyShape::Polygon(_) | BodyShape::Polyline { .. })
    }
}

/// The bodies of a scene as one [`WallGeometry`]. The wall particles are
/// those of the bodies in order; [`BodySet::ranges`] says which belong to
/// which body after [`WallGeometry::wall_layers`].
#[derive(Debug, Clone, PartialEq)]
pub struct BodySet<const D: usize> {
    bodies: Vec<Body<D>>,
}

impl<const D: usize> BodySet<D> {
    /// From the bodies (names unique and non-empty).
    pub fn new(bodies: Vec<Body<D>>) -> Result<Self> {
        for (i, b) in bodies.iter().enumerate() {
            let field = format!("geometry.bodies[{i}]");
            if b.name.is_empty() || !b.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                return Err(SphError::invalid(
                    format!("{field}.name"),
                    format!("\"{}\"", b.name),
                    "must be non-empty letters, digits, '_' or '-' (it names CSV columns)",
                ));
            }
            if bodies[..i].iter().any(|o| o.name == b.name) {
                return Err(SphError::invalid(
                    format!("{field}.name"),
                    format!("\"{}\"", b.name),
                    "a body of that name comes earlier",
                ));
            }
            b.shape.validate().map_err(|e| SphError::InvalidGeometry(format!("{field}: {e}")))?;
            b.motion.validate(&format!("{field}.motion"))?;
        }
        Ok(Self { bodies })
    }

    /// The bodies.
    pub fn bodies(&self) -> &[Body<D>] {
        &self.bodies
    }

    /// The index ranges of each body's particles in
    /// [`WallGeometry::wall_layers`]`(dx, layers)`.
    pub fn ranges(&self, dx: f64, layers: usize) -> Result<Vec<Range<usize>>> {
        let mut start = 0;
        let mut out = Vec::with_capacity(self.bodies.len());
        for pts in self.layers_by_body(dx, layers)? {
            out.push(start..start + pts.len());
            start += pts.len();
        }
        Ok(out)
    }

    /// Each body's wall particles. Where bodies overlap at their reference
    /// positions (a shelf that runs into a tank's side wall), a particle
    /// nearer than [`crate::conforming::SKIP_SPACING`]` dx` to an earlier
    /// body's is left out: the earlier body keeps the place.
    fn layers_by_body(&self, dx: f64, layers: usize) -> Result<Vec<Vec<Vector<D>>>> {
        let mut taken: std::collections::HashMap<[i64; D], Vec<Vector<D>>> = std::collections::HashMap::new();
        let key = |x: &Vector<D>| -> [i64; D] { std::array::from_fn(|k| (x[k] / dx).floor() as i64) };
        let mut out = Vec::with_capacity(self.bodies.len());
        for b in &self.bodies {
            let pts = b.wall_layers(dx, layers)?;
            let kept: Vec<Vector<D>> = pts
                .into_iter()
                .filter(|x| {
                    let c = key(x);
                    let side = 3usize.pow(D as u32);
                    !(0..side).any(|idx| {
                        let mut rem = idx;
                        let n: [i64; D] = std::array::from_fn(|k| {
                            let o = (rem % 3) as i64 - 1;
                            rem /= 3;
                            c[k] + o
                        });
                        taken.get(&n).is_some_and(|v| v.iter().any(|y| (y - *x).norm() < SKIP_SPACING * dx))
                    })
                })
                .collect();
            out.push(kept);
            // the particles of this body block the later ones only
            for x in out.last().expect("pushed") {
                taken.entry(key(x)).or_default().push(*x);
            }
        }
        Ok(out)
    }

    /// True if `x` lies in the solid part of any body (at its reference
    /// position).
    pub fn in_solid(&self, x: &Vector<D>, dx: f64, layers: usize) -> bool {
        self.bodies.iter().any(|b| b.shape.in_solid(x, dx, layers))
    }

    /// True if `x` is nearer than `r` to the outline of a conforming
    /// polygon or polyline body ([`Body::conforming`], at its reference
    /// position): where the fluid lattice meets a wall that is not on it,
    /// the fluid keeps the clearance `dx/2` that it has from a lattice
    /// wall's face.
    pub fn near_outline(&self, x: &Vector<D>, r: f64) -> bool {
        let q = Point::new(x[0], x[1]);
        self.bodies.iter().filter(|b| b.conforming()).any(|b| match &b.shape {
            BodyShape::Polygon(p) => crate::contour::distance(p, q) < r,
            BodyShape::Polyline { points, .. } => crate::contour::polyline_distance(points, q).0 < r,
            _ => false,
        })
    }

    /// True if every body is at rest.
    pub fn all_fixed(&self) -> bool {
        self.bodies.iter().all(|b| b.motion == BodyMotion::Fixed)
    }
}

/// Each body's particles move by that body's motion.
struct PerBody<const D: usize> {
    ends: Vec<usize>,
    motions: Vec<Box<dyn WallMotion<D>>>,
}

impl<const D: usize> PerBody<D> {
    fn body(&self, k: usize) -> usize {
        self.ends.partition_point(|&e| e <= k).min(self.motions.len() - 1)
    }
}

impl<const D: usize> WallMotion<D> for PerBody<D> {
    fn state(&self, k: usize, x0: &Vector<D>, t: f64) -> (Vector<D>, Vector<D>) {
        self.motions[self.body(k)].state(k, x0, t)
    }
    fn acceleration(&self, k: usize, x0: &Vector<D>, t: f64) -> Vector<D> {
        self.motions[self.body(k)].acceleration(k, x0, t)
    }
    fn max_speed(&self, t: f64) -> f64 {
        self.motions.iter().fold(0.0, |m, w| m.max(w.max_speed(t)))
    }
    fn rigid(&self) -> bool {
        // each body is rigid, but bodies move against each other: the
        // neighbour lists of wall-wall pairs must follow
        self.motions.iter().all(|m| m.rigid()) && self.motions.len() <= 1
    }
}

impl<const D: usize> WallGeometry<D> for BodySet<D> {
    fn wall_layers(&self, dx: f64, layers: usize) -> Result<Vec<Vector<D>>> {
        Ok(self.layers_by_body(dx, layers)?.concat())
    }

    /// The planes of a single tank or channel at rest (mirror ghosts take
    /// no other bodies).
    fn planes(&self) -> Result<Vec<Plane<D>>> {
        match self.bodies.as_slice() {
            [Body { shape: BodyShape::Tank(t), motion: BodyMotion::Fixed, .. }] => t.planes(),
            [Body { shape: s @ BodyShape::Channel(c), motion: BodyMotion::Fixed, .. }] => {
                s.validate()?;
                Ok(c.planes()?
                    .into_iter()
                    .map(|q| Plane {
                        point: lift(q.point),
                        normal: lift(q.normal),
                    })
                    .collect())
            }
            _ => Err(SphError::invalid(
                "methods.boundary",
                "mirror ghosts",
                "mirror ghosts take one tank or channel at rest and no other body; use fixed_layers or generalized_walls",
            )),
        }
    }

    fn surface_points(&self, ds: f64) -> Result<Vec<Vector<D>>> {
        if !self.all_fixed() {
            return Err(SphError::invalid(
                "methods.boundary",
                "lennard_jones",
                "Lennard-Jones walls do not move; moving bodies need fixed_layers or generalized_walls",
            ));
        }
        let mut out = Vec::new();
        for b in &self.bodies {
            out.extend(b.shape.surface_points(ds)?);
        }
        Ok(out)
    }

    fn motion(&self, dx: f64, layers: usize) -> Result<Option<Box<dyn WallMotion<D>>>> {
        if self.all_fixed() {
            return Ok(None);
        }
        let per_body = self.layers_by_body(dx, layers)?;
        let mut ends = Vec::with_capacity(per_body.len());
        let mut end = 0;
        for pts in &per_body {
            end += pts.len();
            ends.push(end);
        }
        Ok(Some(Box::new(PerBody {
            ends,
            motions: self.bodies.iter().zip(&per_body).map(|(b, pts)| b.motion.wall_motion(pts)).collect(),
        })))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v2(x: f64, y: f64) -> Vector<2> {
        Vector::<2>::new(x, y)
    }

    /// A rotating body: positions `c + R(w t)(x0 - c)` and velocities
    /// `w e_z x (x - c)` against the formula, and the velocity against the
    /// central difference of the positions.
    #[test]
    fn a_rotating_body_follows_the_formula() {
        let (c, w) = (v2(0.5, 0.25), 1.7);
        let m = BodyMotion::Rotation { centre: c, omega: w, axis: [0.0, 0.0, 1.0] }.wall_motion(&[]);
        let x0 = v2(1.0, 0.25);
        for t in [0.0, 0.3, 1.1, 4.0] {
            let (x, v) = m.state(0, &x0, t);
            let exact = c + v2(0.5 * (w * t).cos(), 0.5 * (w * t).sin());
            assert!((x - exact).norm() < 1e-14, "t {t}: {x:?} against {exact:?}");
            let vexact = v2(-0.5 * w * (w * t).sin(), 0.5 * w * (w * t).cos());
            assert!((v - vexact).norm() < 1e-13, "t {t}: {v:?} against {vexact:?}");
            let e = 1e-6;
            let fd = (m.state(0, &x0, t + e).0 - m.state(0, &x0, t - e).0) / (2.0 * e);
            assert!((fd - v).norm() < 1e-8);
            let a = m.acceleration(0, &x0, t);
            assert!((a + (x - c) * (w * w)).norm() < 1e-12, "centripetal");
        }
        // 3D: about the z axis, the same as 2D in the x-y plane
        let m3 = BodyMotion::<3>::Rotation { centre: Vector::<3>::zeros(), omega: w, axis: [0.0, 0.0, 1.0] }
            .wall_motion(&[]);
        let (x, v) = m3.state(0, &Vector::<3>::new(1.0, 0.0, 2.0), 0.4);
        assert!((x - Vector::<3>::new((w * 0.4).cos(), (w * 0.4).sin(), 2.0)).norm() < 1e-14);
        assert!((v - Vector::<3>::new(-w * (w * 0.4).sin(), w * (w * 0.4).cos(), 0.0)).norm() < 1e-13);
    }

    /// An oscillating body: `x0 + A sin(2 pi f t)` and its derivative.
    #[test]
    fn an_oscillating_body_follows_the_formula() {
        let (a, f) = (v2(0.05, -0.02), 0.8);
        let m = BodyMotion::Sinusoidal { amplitude: a, frequency: f }.wall_motion(&[]);
        let w = 2.0 * std::f64::consts::PI * f;
        for t in [0.0, 0.17, 0.9, 3.3] {
            let (x, v) = m.state(0, &v2(1.0, 2.0), t);
            assert!((x - (v2(1.0, 2.0) + a * (w * t).sin())).norm() < 1e-15);
            assert!((v - a * (w * (w * t).cos())).norm() < 1e-14);
            assert!((m.acceleration(0, &v2(1.0, 2.0), t) + a * (w * w * (w * t).sin())).norm() < 1e-12);
        }
        assert!((m.max_speed(0.0) - a.norm() * w).abs() < 1e-14);
    }

    /// A channel body is the plane channel: the same wall particles, its
    /// solid within the layers above and below, its two walls as planes;
    /// outside 2D it is refused.
    #[test]
    fn a_channel_body_is_the_plane_channel() {
        let c = Channel { length: 1.0, width: 0.4 };
        let shape = BodyShape::<2>::Channel(c);
        let (dx, layers) = (0.05, 3);
        assert_eq!(shape.wall_layers(dx, layers).unwrap(), c.wall_layers(dx, layers).unwrap());
        assert!(shape.in_solid(&v2(0.3, -0.1), dx, layers) && shape.in_solid(&v2(7.0, 0.5), dx, layers));
        assert!(!shape.in_solid(&v2(0.3, 0.2), dx, layers) && !shape.in_solid(&v2(0.3, -0.2), dx, layers));
        let set = BodySet::new(vec![Body::new("walls", shape, BodyMotion::Fixed)]).unwrap();
        let planes = set.planes().unwrap();
        assert_eq!(planes.len(), 2);
        assert_eq!((planes[1].point[1], planes[1].normal[1]), (0.4, -1.0));
        assert!(BodyShape::<3>::Channel(c).wall_layers(dx, layers).is_err());
        assert!(BodyShape::<2>::Channel(Channel { length: 1.0, width: 0.0 }).validate().is_err());
    }

    /// Each body's particles move by its own motion, in the order of the
    /// bodies.
    #[test]
    fn each_body_moves_its_own_particles() {
        let set = BodySet::new(vec![
            Body {
                name: "tank".into(),
                shape: BodyShape::Tank(TankBox { lo: v2(0.0, 0.0), hi: v2(1.0, 1.0), open_top: true }),
                motion: BodyMotion::Fixed,
                fill: Fill::Lattice,
            },
            Body {
                name: "lid".into(),
                shape: BodyShape::Solid { lo: v2(0.0, 1.2), hi: v2(1.0, 1.3) },
                motion: BodyMotion::Velocity(v2(0.5, 0.0)),
                fill: Fill::Lattice,
            },
        ])
        .unwrap();
        let (dx, layers) = (0.1, 2);
        let pts = set.wall_layers(dx, layers).unwrap();
        let r = set.ranges(dx, layers).unwrap();
        assert_eq!(r[1].end, pts.len());
        assert_eq!(r[1].len(), 10, "a 1 m x 0.1 m lid holds one row of 10");
        let m = set.motion(dx, layers).unwrap().expect("a moving body");
        let (xt, vt) = m.state(r[0].start, &pts[r[0].start], 2.0);
        assert_eq!((xt, vt), (pts[r[0].start], v2(0.0, 0.0)));
        let k = r[1].start + 3;
        let (xl, vl) = m.state(k, &pts[k], 2.0);
        assert_eq!((xl, vl), (pts[k] + v2(1.0, 0.0), v2(0.5, 0.0)));
        assert!((m.max_speed(0.0) - 0.5).abs() < 1e-15);
        assert!(
            BodySet::new(vec![set.bodies()[0].clone(), set.bodies()[0].clone()]).is_err(),
            "names are unique"
        );
    }

    /// Where a shelf runs into a tank's side walls, the tank keeps the
    /// shared places: no two wall particles closer than 0.75 dx, with the
    /// shelf on the lattice or along its outline (on a lattice face, the
    /// same places).
    #[test]
    fn overlapping_bodies_share_no_wall_particle() {
        let dx = 0.1;
        for fill in [Fill::Lattice, Fill::Conforming] {
            let set = BodySet::new(vec![
                Body::new(
                    "tank",
                    BodyShape::Tank(TankBox { lo: v2(0.0, 0.0), hi: v2(1.0, 1.0), open_top: true }),
                    BodyMotion::Fixed,
                ),
                Body {
                    fill,
                    ..Body::new(
                        "shelf",
                        BodyShape::Polyline { points: vec![v2(0.0, 0.5), v2(1.0, 0.5)], solid_left: false },
                        BodyMotion::Fixed,
                    )
                },
            ])
            .unwrap();
            let pts = set.wall_layers(dx, 3).unwrap();
            for (i, a) in pts.iter().enumerate() {
                assert!(
                    pts[..i].iter().all(|b| (a - b).norm() >= SKIP_SPACING * dx),
                    "{fill:?}: particle {i} at {a:?} is doubled"
                );
            }
            let r = set.ranges(dx, 3).unwrap();
            assert_eq!(r[1].len(), 10 * 3, "{fill:?}: the shelf keeps its 10 columns of 3 inside the tank");
            let shelf = &pts[r[1].clone()];
            assert!(
                shelf.iter().all(|x| (0..3).any(|k| (x[1] - (0.45 - k as f64 * dx)).abs() < 1e-12)),
                "{fill:?}: rows at (k + 1/2) dx under the shelf"
            );
        }
    }

    /// A conforming triangle's wall: every particle of its layers at
    /// `(k + 1/2) dx` inside an edge (or on the lattice where the layers
    /// are cut at the corners), about `dx` apart, and each layer's count
    /// the length of its offset outline over `dx` within a bound from the
    /// way a layer is built. The layer is cut at each corner into one run
    /// per edge, resampled end to end into `round(L_run / dx) + 1` points.
    /// Per edge, against the inner parallel's edge length over `dx`:
    /// - the rounding and the run's extra end point: +1/2 to +3/2;
    /// - each cut lies within the `dx/4` resampling of the inner corner,
    ///   shortening the run by up to `dx/2` over its two ends: -1/2 to 0;
    /// - at each corner the second run's end point is skipped as a double:
    ///   -1 to 0 (one corner per edge);
    /// - an end point within the `dx/20` fold tolerance is nearer the other
    ///   edge than its layer's offset and is not counted on the layer:
    ///   -2 to 0 over its two ends.
    ///
    /// So each edge deviates by -3 to +3/2: a loose bound from this
    /// accounting (a first guess of one per edge failed); the test prints
    /// the deviations.
    #[test]
    fn a_conforming_polygon_wall_follows_its_edges() {
        let (dx, layers) = (0.02, 3);
        let tri = vec![v2(0.0, 0.0), v2(1.0, 0.0), v2(0.3, 0.6)];
        let shape = BodyShape::<2>::Polygon(tri.clone());
        let pts = shape.conforming_layers(dx, layers).unwrap();
        let (mut on_layers, mut counts) = (0usize, [0usize; 3]);
        for x in &pts {
            let q = Point::new(x[0], x[1]);
            assert!(crate::contour::contains(&tri, q), "{x:?} outside the triangle");
            let d = crate::contour::distance(&tri, q) / dx - 0.5;
            if (d - d.round()).abs() < 1e-9 && d.round() < layers as f64 {
                on_layers += 1;
                counts[d.round() as usize] += 1;
            }
            let nearest =
                pts.iter().filter(|y| *y != x).map(|y| (y - x).norm()).fold(f64::INFINITY, f64::min);
            assert!(nearest >= SKIP_SPACING * dx && nearest <= 1.05 * dx, "{x:?}: nearest {nearest}");
        }
        assert!(on_layers as f64 >= 0.95 * pts.len() as f64, "{on_layers} of {} on the layers", pts.len());
        // layer k: the triangle's inner parallel at (k + 1/2) dx; its
        // perimeter is P (1 - d / r) with r the inradius
        let (area, per) = (0.3, 1.0 + (0.3f64.powi(2) + 0.36).sqrt() + (0.49f64 + 0.36).sqrt());
        let r = 2.0 * area / per;
        for (k, &n) in counts.iter().enumerate() {
            let expected = per * (1.0 - (k as f64 + 0.5) * dx / r) / dx;
            println!("layer {k}: {n} particles on it, {expected:.2} from its length");
            let edges = tri.len() as f64;
            assert!(
                n as f64 - expected >= -3.0 * edges && n as f64 - expected <= 1.5 * edges,
                "layer {k}: {n} particles, {expected:.1} expected"
            );
        }
    }
}
