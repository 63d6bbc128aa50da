//! Ghost (mirror) particles across straight walls.

use sph_core::{
    require_positive, Boundary, BoundaryParticles, MirrorPressure, Result, Slip, SphError, Vector,
};

use crate::geometry::TankBox;

/// A straight wall: the plane through `point` with unit `normal` pointing
/// into the fluid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane<const D: usize> {
    /// A point on the wall.
    pub point: Vector<D>,
    /// Unit normal into the fluid.
    pub normal: Vector<D>,
}

/// Ghost particles, Libersky et al. (1993), J. Comput. Phys. 109:67;
/// Colagrossi & Landrini (2003), J. Comput. Phys. 191:448.
///
/// Every fluid particle closer than the kernel support to a wall gets a
/// mirror image across it, regenerated each evaluation, with the same mass,
/// the source's pressure, continued hydrostatically across the wall by
/// default ([`MirrorPressure`]), and the mirrored velocity
/// `v' = v - 2 (v . n) n`. That is the velocity continuity and the
/// regularisers see, for either [`Slip`]: the wall's kinematic condition
/// is on the normal velocity only. Under no slip the viscous terms see
/// `v' = -v` instead, the split that the generalized wall condition makes
/// between its continuity and viscous velocities (Adami, Hu & Adams 2012,
/// J. Comput. Phys. 231:7057): a reversed tangential velocity in
/// continuity would compress and dilate the fluid along the wall. Near a
/// corner the images across each pair (and triple) of walls are added too,
/// so the kernel support is filled on every side. Valid for walls that meet
/// at right angles (a box); the planes are at rest.
#[derive(Debug, Clone)]
pub struct MirrorGhosts<const D: usize> {
    planes: Vec<Plane<D>>,
    radius: f64,
    slip: Slip,
    pressure: MirrorPressure,
    near: Vec<usize>,
    /// The walls each image of the last [`Boundary::particles`] was
    /// mirrored across, one bit per plane (index order, the order the
    /// reflections are applied in).
    walls_of: Vec<u32>,
}

impl<const D: usize> MirrorGhosts<D> {
    /// Mirror across `planes` for particles within `radius` (the kernel
    /// support) of a wall.
    pub fn new(planes: Vec<Plane<D>>, radius: f64, slip: Slip) -> Result<Self> {
        require_positive("ghost radius", radius)?;
        for (i, p) in planes.iter().enumerate() {
            if ((p.normal.norm() - 1.0).abs()) > 1e-9 {
                return Err(SphError::invalid(
                    format!("plane {i} normal"),
                    p.normal.norm(),
                    "must be a unit vector",
                ));
            }
        }
        if planes.len() > 16 {
            return Err(SphError::invalid("planes", planes.len(), "at most 16 walls"));
        }
        Ok(Self {
            planes,
            radius,
            slip,
            pressure: MirrorPressure::Hydrostatic,
            near: Vec::new(),
            walls_of: Vec::new(),
        })
    }

    /// The walls of a tank (floor, sides, lid unless open).
    pub fn tank(tank: &TankBox<D>, radius: f64, slip: Slip) -> Result<Self> {
        Self::new(crate::WallGeometry::planes(tank)?, radius, slip)
    }

    /// The same mirrors with the image pressure `pressure`.
    pub fn with_pressure(mut self, pressure: MirrorPressure) -> Self {
        self.pressure = pressure;
        self
    }

    fn mirror_velocity(v: Vector<D>, n: &Vector<D>) -> Vector<D> {
        v - n * (2.0 * v.dot(n))
    }
}

impl<const D: usize> Boundary<D> for MirrorGhosts<D> {
    fn name(&self) -> &'static str {
        match self.slip {
            Slip::FreeSlip => crate::registry::GHOST_FREE_SLIP.name,
            Slip::NoSlip => crate::registry::GHOST_NO_SLIP.name,
        }
    }

    fn mirror_viscous_slip(&self) -> Slip {
        self.slip
    }

    fn mirror_pressure(&self) -> MirrorPressure {
        self.pressure
    }

    /// `v - 2 (v . n) n` across each wall image `k` was mirrored across.
    fn mirror_vector(&self, k: usize, v: Vector<D>) -> Vector<D> {
        let Some(&walls) = self.walls_of.get(k) else { return v };
        self.planes
            .iter()
            .enumerate()
            .filter(|&(b, _)| walls & (1 << b) != 0)
            .fold(v, |v, (_, p)| Self::mirror_velocity(v, &p.normal))
    }

    fn particles(
        &mut self,
        _t: f64,
        fluid_pos: &[Vector<D>],
        fluid_vel: &[Vector<D>],
        fluid_mass: &[f64],
        out: &mut BoundaryParticles<D>,
    ) -> Result<()> {
        out.clear();
        self.walls_of.clear();
        for (i, x) in fluid_pos.iter().enumerate() {
            self.near.clear();
            for (k, p) in self.planes.iter().enumerate() {
                let d = (x - p.point).dot(&p.normal);
                if d >= 0.0 && d < self.radius {
                    self.near.push(k);
                }
            }
            // every non-empty subset of the near walls
            for mask in 1u32..(1u32 << self.near.len()) {
                let (mut xg, mut vg, mut walls) = (*x, fluid_vel[i], 0u32);
                for (b, &k) in self.near.iter().enumerate() {
                    if mask & (1 << b) != 0 {
                        let p = &self.planes[k];
                        let d = (xg - p.point).dot(&p.normal);
                        xg -= p.normal * (2.0 * d);
                        vg = Self::mirror_velocity(vg, &p.normal);
                        walls |= 1 << k;
                    }
                }
                out.push(xg, vg, fluid_mass[i], i as u32);
                self.walls_of.push(walls);
            }
        }
        Ok(())
    }
}
