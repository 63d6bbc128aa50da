//! The boundary trait: what a wall contributes each step.

use crate::{Result, Vector};

/// Marks a boundary particle whose density is its own (a wall particle), as
/// opposed to a mirror of a fluid particle.
pub const NO_SOURCE: u32 = u32::MAX;

/// Boundary particles that join the neighbour set for one rate evaluation.
///
/// The first [`Boundary::n_wall_particles`] entries are wall particles whose
/// density is integrated (or summed) like the fluid's; the rest are mirror
/// images of fluid particle `source[k]` and carry its density and pressure.
#[derive(Debug, Clone, Default)]
pub struct BoundaryParticles<const D: usize> {
    /// Positions.
    pub pos: Vec<Vector<D>>,
    /// Velocities (prescribed wall velocity, or the mirrored velocity).
    pub vel: Vec<Vector<D>>,
    /// Masses.
    pub mass: Vec<f64>,
    /// Fluid particle mirrored, or [`NO_SOURCE`] for a wall particle.
    pub source: Vec<u32>,
}

impl<const D: usize> BoundaryParticles<D> {
    /// Remove all, keeping allocations.
    pub fn clear(&mut self) {
        self.pos.clear();
        self.vel.clear();
        self.mass.clear();
        self.source.clear();
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Append one.
    pub fn push(&mut self, pos: Vector<D>, vel: Vector<D>, mass: f64, source: u32) {
        self.pos.push(pos);
        self.vel.push(vel);
        self.mass.push(mass);
        self.source.push(source);
    }
}

/// A wall model.
///
/// Each rate evaluation the solver calls [`Boundary::particles`] with the
/// fluid state at time `t`, adds what it returns to the neighbour set, and
/// adds [`Boundary::add_accelerations`] to the fluid's accelerations.
pub trait Boundary<const D: usize>: Send + Sync {
    /// The name used in scene files.
    fn name(&self) -> &'static str;

    /// Number of wall particles (with a density of their own, integrated or
    /// summed like the fluid's). Constant over a run.
    fn n_wall_particles(&self) -> usize {
        0
    }

    /// Write the boundary particles at time `t`: the wall particles first
    /// (exactly `n_wall_particles()`), then any mirror images.
    fn particles(
        &mut self,
        t: f64,
        fluid_pos: &[Vector<D>],
        fluid_vel: &[Vector<D>],
        fluid_mass: &[f64],
        out: &mut BoundaryParticles<D>,
    ) -> Result<()>;

    /// Add wall forces per unit mass to `acc` (Lennard-Jones); default none.
    fn add_accelerations(&mut self, _t: f64, _fluid_pos: &[Vector<D>], _acc: &mut [Vector<D>]) -> Result<()> {
        Ok(())
    }

    /// Largest wall speed at time `t` (for the time step); default 0.
    fn max_wall_speed(&self, _t: f64) -> f64 {
        0.0
    }

    /// True if the wall particles keep their mutual distances (at rest or in
    /// rigid motion): then wall-wall pairs add nothing to the continuity
    /// equation (`v_ij . grad W_ij = 0`) and the solver skips them.
    fn rigid(&self) -> bool {
        true
    }

    /// True if wall-wall pairs enter the walls' continuity density. By
    /// default only for walls that deform (for rigid walls they add
    /// nothing). A deforming wall whose particle masses follow its local
    /// spacing (so its mass per length is fixed) leaves them out: its
    /// density should answer the fluid, not its own re-spacing.
    fn wall_pairs_in_continuity(&self) -> bool {
        !self.rigid()
    }
}

/// No walls: free space or a fully periodic box.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoBoundary;

impl<const D: usize> Boundary<D> for NoBoundary {
    fn name(&self) -> &'static str {
        "none"
    }

    fn particles(
        &mut self,
        _t: f64,
        _fluid_pos: &[Vector<D>],
        _fluid_vel: &[Vector<D>],
        _fluid_mass: &[f64],
        out: &mut BoundaryParticles<D>,
    ) -> Result<()> {
        out.clear();
        Ok(())
    }
}

impl<const D: usize> Boundary<D> for Box<dyn Boundary<D>> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn n_wall_particles(&self) -> usize {
        (**self).n_wall_particles()
    }
    fn particles(
        &mut self,
        t: f64,
        fluid_pos: &[Vector<D>],
        fluid_vel: &[Vector<D>],
        fluid_mass: &[f64],
        out: &mut BoundaryParticles<D>,
    ) -> Result<()> {
        (**self).particles(t, fluid_pos, fluid_vel, fluid_mass, out)
    }
    fn add_accelerations(&mut self, t: f64, fluid_pos: &[Vector<D>], acc: &mut [Vector<D>]) -> Result<()> {
        (**self).add_accelerations(t, fluid_pos, acc)
    }
    fn max_wall_speed(&self, t: f64) -> f64 {
        (**self).max_wall_speed(t)
    }
    fn rigid(&self) -> bool {
        (**self).rigid()
    }
    fn wall_pairs_in_continuity(&self) -> bool {
        (**self).wall_pairs_in_continuity()
    }
}
