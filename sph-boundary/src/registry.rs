//! The boundary registry: each wall model's spec (name, description,
//! parameters) and its constructor over a [`WallGeometry`], the shape of
//! the walls that a case gives (a tank, a channel). A case names no wall
//! model itself: it hands its geometry to [`build_boundary`].

use sph_core::registry::{MethodSpec, ParamSpec, ParamValues};
use sph_core::{Boundary, MirrorPressure, NoBoundary, Result, SphError, Vector, WallPressure};

use crate::motion::WallMotion;
use crate::{FixedLayers, LennardJones, MirrorGhosts, Plane, Slip, TankBox};

/// The shape of a case's walls, as each wall model needs it.
pub trait WallGeometry<const D: usize> {
    /// Centres of `layers` layers of wall particles at spacing `dx`
    /// outside the fluid (fixed layers).
    fn wall_layers(&self, dx: f64, layers: usize) -> Result<Vec<Vector<D>>>;
    /// The walls as planes with their normals into the fluid (mirror
    /// ghosts).
    fn planes(&self) -> Result<Vec<Plane<D>>>;
    /// Points on the wall surfaces at spacing `ds` (Lennard-Jones).
    fn surface_points(&self, ds: f64) -> Result<Vec<Vector<D>>>;
    /// The prescribed motion of the particles of
    /// [`WallGeometry::wall_layers`]`(dx, layers)`, by their index; `None`:
    /// at rest (the default).
    fn motion(&self, _dx: f64, _layers: usize) -> Result<Option<Box<dyn WallMotion<D>>>> {
        Ok(None)
    }
}

impl<const D: usize> WallGeometry<D> for TankBox<D> {
    fn wall_layers(&self, dx: f64, layers: usize) -> Result<Vec<Vector<D>>> {
        TankBox::wall_layers(self, dx, layers)
    }
    fn planes(&self) -> Result<Vec<Plane<D>>> {
        self.validate()?;
        let mut planes = Vec::new();
        for k in 0..D {
            let mut n = Vector::<D>::zeros();
            n[k] = 1.0;
            planes.push(Plane { point: self.lo, normal: n });
            if !(k == D - 1 && self.open_top) {
                planes.push(Plane { point: self.hi, normal: -n });
            }
        }
        Ok(planes)
    }
    fn surface_points(&self, ds: f64) -> Result<Vec<Vector<D>>> {
        TankBox::surface_points(self, ds)
    }
}

/// Two walls `y = 0` (the last axis) and `y = width`, periodic along the
/// first axis over `0..length` (2D): a plane channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    /// Periodic length (m).
    pub length: f64,
    /// Distance between the walls (m).
    pub width: f64,
}

impl WallGeometry<2> for Channel {
    fn wall_layers(&self, dx: f64, layers: usize) -> Result<Vec<Vector<2>>> {
        let nx = (self.length / dx).round() as usize;
        let mut walls = Vec::with_capacity(2 * layers * nx);
        for j in 0..layers {
            for i in 0..nx {
                let x = (i as f64 + 0.5) * dx;
                walls.push(Vector::<2>::new(x, -(j as f64 + 0.5) * dx));
                walls.push(Vector::<2>::new(x, self.width + (j as f64 + 0.5) * dx));
            }
        }
        Ok(walls)
    }
    fn planes(&self) -> Result<Vec<Plane<2>>> {
        Ok(vec![
            Plane { point: Vector::<2>::zeros(), normal: Vector::<2>::new(0.0, 1.0) },
            Plane { point: Vector::<2>::new(0.0, self.width), normal: Vector::<2>::new(0.0, -1.0) },
        ])
    }
    fn surface_points(&self, ds: f64) -> Result<Vec<Vector<2>>> {
        let m = (self.length / ds).round() as usize;
        let mut pts = Vec::with_capacity(2 * m);
        for i in 0..m {
            let x = (i as f64 + 0.5) * ds;
            pts.push(Vector::<2>::new(x, 0.0));
            pts.push(Vector::<2>::new(x, self.width));
        }
        Ok(pts)
    }
}

/// What a wall model's constructor takes from the case besides the
/// geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryContext {
    /// Particle spacing (m).
    pub dx: f64,
    /// Mass of a fluid particle (wall particles get the same).
    pub mass: f64,
    /// Kernel support `kappa h` (m).
    pub support: f64,
    /// The case's Lennard-Jones strength when the scene gives none (m^2/s^2).
    pub lj_strength: f64,
}

/// Fixed wall-particle layers (Gotoh & Sakai; the seed's walls).
pub const FIXED_LAYERS: MethodSpec = MethodSpec {
    name: "fixed_layers",
    description: "layers of wall particles with their own continuity density (seed section 3.5)",
    params: &[ParamSpec::integer("layers", "1", "number of wall-particle layers", 4, 1, 10)],
};

/// Fixed wall-particle layers with the generalized wall condition
/// (Adami, Hu & Adams 2012).
pub const GENERALIZED_WALLS: MethodSpec = MethodSpec {
    name: "generalized_walls",
    description:
        "layers of wall particles with the pressure extrapolated from the fluid (Adami, Hu & Adams 2012)",
    params: &[
        ParamSpec::integer("layers", "1", "number of wall-particle layers", 4, 1, 10),
        ParamSpec::choice("slip", "wall velocity in the viscous terms", "no_slip", &["no_slip", "free_slip"]),
    ],
};

/// The image pressure of the mirror ghosts ([`MirrorPressure`]).
const GHOST_PRESSURE: ParamSpec = ParamSpec::choice(
    "pressure",
    "hydrostatic: the source's pressure plus rho g . (x_image - x_source); mirrored: the source's",
    "hydrostatic",
    &["hydrostatic", "mirrored"],
);

/// Mirror ghosts, free slip.
pub const GHOST_FREE_SLIP: MethodSpec = MethodSpec {
    name: "ghost_free_slip",
    description: "mirror ghosts across straight walls (Libersky et al. 1993), tangential velocity kept",
    params: &[GHOST_PRESSURE],
};

/// Mirror ghosts, no slip.
pub const GHOST_NO_SLIP: MethodSpec = MethodSpec {
    name: "ghost_no_slip",
    description:
        "mirror ghosts across straight walls (Libersky et al. 1993), velocity reversed in the viscous terms",
    params: &[GHOST_PRESSURE],
};

/// Lennard-Jones repulsion (Monaghan 1994).
pub const LENNARD_JONES: MethodSpec = MethodSpec {
    name: "lennard_jones",
    description: "repulsive Lennard-Jones force (12, 4) from wall points at dx/2, Monaghan (1994); weakly compressible schemes only",
    params: &[ParamSpec::derived(
        "strength",
        "m^2/s^2",
        "strength D of the force",
        "the case's: 5 g H in a tank, c0^2 in a channel",
        1e-12,
        1e12,
    )],
};

/// No walls (periodic boxes, open space).
pub const NO_WALLS: MethodSpec =
    MethodSpec { name: "none", description: "no walls (periodic boxes, open space)", params: &[] };

fn fixed_layers<const D: usize>(
    p: &ParamValues,
    g: &dyn WallGeometry<D>,
    ctx: &BoundaryContext,
) -> Result<Box<dyn Boundary<D>>> {
    let layers = p.number("layers") as usize;
    let walls = FixedLayers::new(g.wall_layers(ctx.dx, layers)?, ctx.mass)?;
    Ok(Box::new(match g.motion(ctx.dx, layers)? {
        Some(m) => walls.with_boxed_motion(m),
        None => walls,
    }))
}

/// The `slip` of a [`GENERALIZED_WALLS`] choice.
pub fn generalized_walls_slip(p: &ParamValues) -> Result<Slip> {
    match p.name("slip") {
        "no_slip" => Ok(Slip::NoSlip),
        "free_slip" => Ok(Slip::FreeSlip),
        other => Err(SphError::invalid(
            "boundary.slip",
            other,
            "not a wall slip of the generalized walls (no_slip, free_slip)",
        )),
    }
}

fn generalized_walls<const D: usize>(
    p: &ParamValues,
    g: &dyn WallGeometry<D>,
    ctx: &BoundaryContext,
) -> Result<Box<dyn Boundary<D>>> {
    let layers = p.number("layers") as usize;
    let slip = generalized_walls_slip(p)?;
    let mut walls = FixedLayers::new(g.wall_layers(ctx.dx, layers)?, ctx.mass)?;
    if let Some(m) = g.motion(ctx.dx, layers)? {
        walls = walls.with_boxed_motion(m);
    }
    Ok(Box::new(walls.with_pressure(WallPressure::Extrapolated(slip))))
}

fn ghosts<const D: usize>(
    p: &ParamValues,
    g: &dyn WallGeometry<D>,
    ctx: &BoundaryContext,
    slip: Slip,
) -> Result<Box<dyn Boundary<D>>> {
    let pressure = match p.name("pressure") {
        "hydrostatic" => MirrorPressure::Hydrostatic,
        "mirrored" => MirrorPressure::Mirrored,
        other => {
            return Err(SphError::invalid(
                "boundary.pressure",
                other,
                "not an image pressure of the mirror ghosts (hydrostatic, mirrored)",
            ))
        }
    };
    Ok(Box::new(MirrorGhosts::new(g.planes()?, ctx.support, slip)?.with_pressure(pressure)))
}

fn ghost_free_slip<const D: usize>(
    p: &ParamValues,
    g: &dyn WallGeometry<D>,
    ctx: &BoundaryContext,
) -> Result<Box<dyn Boundary<D>>> {
    ghosts(p, g, ctx, Slip::FreeSlip)
}

fn ghost_no_slip<const D: usize>(
    p: &ParamValues,
    g: &dyn WallGeometry<D>,
    ctx: &BoundaryContext,
) -> Result<Box<dyn Boundary<D>>> {
    ghosts(p, g, ctx, Slip::NoSlip)
}

fn lennard_jones<const D: usize>(
    p: &ParamValues,
    g: &dyn WallGeometry<D>,
    ctx: &BoundaryContext,
) -> Result<Box<dyn Boundary<D>>> {
    let ds = ctx.dx / 2.0;
    let strength = p.optional("strength").unwrap_or(ctx.lj_strength);
    Ok(Box::new(LennardJones::new(g.surface_points(ds)?, ds, strength)?))
}

fn no_walls<const D: usize>(
    _p: &ParamValues,
    _g: &dyn WallGeometry<D>,
    _ctx: &BoundaryContext,
) -> Result<Box<dyn Boundary<D>>> {
    Ok(Box::new(NoBoundary))
}

/// The registry: each wall model's spec and constructor once. This is all
/// a new wall model adds here; it generates [`BOUNDARIES`] and
/// [`build_boundary`].
macro_rules! registry {
    ($($spec:expr => $build:ident),* $(,)?) => {
        /// The wall models, as `sph list` prints them and the scene
        /// validation and the still-water conformance test read them.
        pub const BOUNDARIES: &[MethodSpec] = &[$($spec),*];

        /// The wall model registered as `p.spec.name` around `geometry`.
        pub fn build_boundary<const D: usize>(
            p: &ParamValues,
            geometry: &dyn WallGeometry<D>,
            ctx: &BoundaryContext,
        ) -> Result<Box<dyn Boundary<D>>> {
            $(
                if p.spec.name == $spec.name {
                    return $build::<D>(p, geometry, ctx);
                }
            )*
            Err(SphError::invalid("methods.boundary", p.spec.name, "not a registered wall model"))
        }
    };
}

registry! {
    FIXED_LAYERS => fixed_layers,
    GENERALIZED_WALLS => generalized_walls,
    GHOST_FREE_SLIP => ghost_free_slip,
    GHOST_NO_SLIP => ghost_no_slip,
    LENNARD_JONES => lennard_jones,
    NO_WALLS => no_walls,
}
