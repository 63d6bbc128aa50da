//! Fixed wall-particle layers.

use rayon::prelude::*;
use sph_core::{Boundary, BoundaryParticles, Result, SphError, Vector, WallPressure, NO_SOURCE};

use crate::geometry::TankBox;
use crate::motion::{Static, WallMotion};

/// Fixed wall-particle layers, Gotoh & Sakai (1999), Coastal Eng. J. 41:303,
/// as in the seed report (its section 3.7, Fig. 4).
///
/// Several layers of particles lie along the walls. They take part in the
/// neighbour sums: their density is integrated by the continuity equation
/// (or summed, with summation density) like the fluid's and clamped at
/// `rho >= rho0`; their pressure follows from the EOS, so a fluid particle
/// that comes close raises their density and is pushed back by the
/// symmetric pressure force. Under Antuono's delta-SPH
/// ([`sph_core::diffusion::Antuono`]) their density also diffuses with the
/// fluid's, towards the continuation of the fluid's density profile, so
/// that it does not drift where continuity alone leaves it. Their
/// positions and velocities are prescribed by a [`WallMotion`] (at rest by
/// default) and enter the viscous terms.
///
/// With [`FixedLayers::with_pressure`]`(`[`WallPressure::Extrapolated`]`)`
/// the same layers take the generalized wall condition of Adami, Hu &
/// Adams (2012) instead: pressure extrapolated from the fluid with the
/// wall's acceleration, density from the inverse EOS, and a no-slip or
/// free-slip wall velocity in the viscous terms.
pub struct FixedLayers<const D: usize> {
    x0: Vec<Vector<D>>,
    mass: f64,
    motion: Box<dyn WallMotion<D>>,
    pressure: WallPressure,
}

impl<const D: usize> FixedLayers<D> {
    /// Wall particles at reference positions `x0`, each of mass `mass`, at rest.
    pub fn new(x0: Vec<Vector<D>>, mass: f64) -> Result<Self> {
        if !(mass.is_finite() && mass > 0.0) {
            return Err(SphError::invalid("wall mass", mass, "must be finite and > 0"));
        }
        if let Some(i) = x0.iter().position(|x| x.iter().any(|c| !c.is_finite())) {
            return Err(SphError::InvalidGeometry(format!("wall particle {i} has a non-finite position")));
        }
        Ok(Self { x0, mass, motion: Box::new(Static), pressure: WallPressure::OwnDensity })
    }

    /// `layers` layers around a tank, spacing `dx`, mass `mass` each.
    pub fn tank(tank: &TankBox<D>, dx: f64, layers: usize, mass: f64) -> Result<Self> {
        Self::new(tank.wall_layers(dx, layers)?, mass)
    }

    /// Give the walls a prescribed motion.
    pub fn with_motion(mut self, motion: impl WallMotion<D> + 'static) -> Self {
        self.motion = Box::new(motion);
        self
    }

    /// Give the walls a prescribed motion chosen at run time.
    pub fn with_boxed_motion(mut self, motion: Box<dyn WallMotion<D>>) -> Self {
        self.motion = motion;
        self
    }

    /// Where the wall density and pressure come from (their own density by
    /// default).
    pub fn with_pressure(mut self, pressure: WallPressure) -> Self {
        self.pressure = pressure;
        self
    }

    /// Reference positions.
    pub fn reference_positions(&self) -> &[Vector<D>] {
        &self.x0
    }
}

impl<const D: usize> Boundary<D> for FixedLayers<D> {
    fn name(&self) -> &'static str {
        match self.pressure {
            WallPressure::OwnDensity => crate::registry::FIXED_LAYERS.name,
            WallPressure::Extrapolated(_) => crate::registry::GENERALIZED_WALLS.name,
        }
    }

    fn wall_pressure(&self) -> WallPressure {
        self.pressure
    }

    fn wall_acceleration(&self, k: usize, t: f64) -> Vector<D> {
        self.motion.acceleration(k, &self.x0[k], t)
    }

    fn n_wall_particles(&self) -> usize {
        self.x0.len()
    }

    fn particles(
        &mut self,
        t: f64,
        _fluid_pos: &[Vector<D>],
        _fluid_vel: &[Vector<D>],
        _fluid_mass: &[f64],
        out: &mut BoundaryParticles<D>,
    ) -> Result<()> {
        let n = self.x0.len();
        out.pos.resize(n, Vector::<D>::zeros());
        out.vel.resize(n, Vector::<D>::zeros());
        out.mass.clear();
        out.mass.resize(n, self.mass);
        out.source.clear();
        out.source.resize(n, NO_SOURCE);
        let motion = &self.motion;
        out.pos
            .par_iter_mut()
            .zip(out.vel.par_iter_mut())
            .zip(self.x0.par_iter())
            .enumerate()
            .with_min_len(1024)
            .for_each(|(k, ((x, v), x0))| {
                (*x, *v) = motion.state(k, x0, t);
            });
        Ok(())
    }

    fn max_wall_speed(&self, t: f64) -> f64 {
        self.motion.max_speed(t)
    }

    fn rigid(&self) -> bool {
        self.motion.rigid()
    }
}
