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

/// How a wall moves relative to the fluid in the viscous terms: the
/// velocity a mirror takes, or the one a wall particle shows the viscous
/// pair terms under the generalized wall condition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slip {
    /// No shear stress at the wall: tangential velocity kept.
    FreeSlip,
    /// Zero velocity (relative to the wall) at the wall surface.
    NoSlip,
}

/// Where the density and the pressure of wall particles come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WallPressure {
    /// Their own density, integrated by continuity (or summed) like the
    /// fluid's and clamped at `rho >= rho0`, and the pressure of the EOS
    /// (Gotoh & Sakai 1999; the seed's walls). Wall particles show the
    /// viscous terms their own velocity, or the no-slip velocity for a
    /// viscosity that asks for no-slip walls.
    OwnDensity,
    /// The generalized wall boundary condition of Adami, Hu & Adams
    /// (2012), J. Comput. Phys. 231:7057, eq. (27): the pressure of wall
    /// particle `w` is extrapolated from its fluid neighbours `f`,
    ///
    /// ```text
    /// p_w = ( sum_f p_f W_wf + (g - a_w) . sum_f rho_f (x_w - x_f) W_wf ) / sum_f W_wf
    /// ```
    ///
    /// with the wall's own acceleration `a_w`, clamped at `p_w >= 0` (walls
    /// never pull the fluid, as with [`WallPressure::OwnDensity`]), and
    /// its density follows from the inverse EOS, `rho_w = rho(p_w)`. In the
    /// viscous terms the wall moves with `2 v_w - v~` (no slip, eq. 23) or
    /// with `v~` (free slip: no viscous force from the wall), where `v~`
    /// is the fluid velocity interpolated at the wall particle (eq. 22).
    /// The continuity equation sees the wall's own velocity. Under an
    /// incompressible scheme, which extrapolates the wall pressure itself,
    /// only the wall velocity applies.
    Extrapolated(Slip),
}

/// The pressure of a mirror image, from its source's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MirrorPressure {
    /// The source's pressure and density, `p_g = p_i` (Libersky et al.
    /// 1993; Colagrossi & Landrini 2003).
    Mirrored,
    /// The source's pressure continued hydrostatically across the wall,
    /// `p_g = p_i + rho_i g . (x_g - x_i)`, and the density of the EOS at
    /// that pressure: the hydrostatic term of the generalized wall
    /// condition (Adami, Hu & Adams 2012, J. Comput. Phys. 231:7057, eq.
    /// 27) taken at the image point. A plain mirror folds the hydrostatic
    /// gradient back at the wall, so the SPH pressure gradient has no
    /// normal part there and the fluid next to a floor carries its weight
    /// on its own image's kernel gradient only, which vanishes as the
    /// particle nears the plane.
    Hydrostatic,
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

    /// Where the walls' density and pressure come from; by default their
    /// own ([`WallPressure::OwnDensity`]).
    fn wall_pressure(&self) -> WallPressure {
        WallPressure::OwnDensity
    }

    /// How mirror images move in the viscous terms. Their own velocity
    /// (the one continuity and the regularisers see) is the free-slip
    /// mirror, which keeps the tangential velocity; under
    /// [`Slip::NoSlip`] the viscous terms see the source's velocity
    /// reversed instead. Default: free slip (no mirrors, or mirrors that
    /// keep the tangential velocity everywhere).
    fn mirror_viscous_slip(&self) -> Slip {
        Slip::FreeSlip
    }

    /// How mirror images take their pressure; default
    /// [`MirrorPressure::Mirrored`] (it matters only where there are
    /// mirrors).
    fn mirror_pressure(&self) -> MirrorPressure {
        MirrorPressure::Mirrored
    }

    /// The vector boundary particle `k` of the last [`Boundary::particles`]
    /// sees where its source fluid particle sees `v`: for a mirror image,
    /// `v` reflected across the walls it was mirrored across (what the
    /// image's own velocity is of its source's). Default: `v` (no mirrors).
    fn mirror_vector(&self, _k: usize, v: Vector<D>) -> Vector<D> {
        v
    }

    /// Acceleration of wall particle `k` at time `t` (the generalized
    /// wall condition needs it); default at rest.
    fn wall_acceleration(&self, _k: usize, _t: f64) -> Vector<D> {
        Vector::<D>::zeros()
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
    fn wall_pressure(&self) -> WallPressure {
        (**self).wall_pressure()
    }
    fn wall_acceleration(&self, k: usize, t: f64) -> Vector<D> {
        (**self).wall_acceleration(k, t)
    }
    fn mirror_viscous_slip(&self) -> Slip {
        (**self).mirror_viscous_slip()
    }
    fn mirror_pressure(&self) -> MirrorPressure {
        (**self).mirror_pressure()
    }
    fn mirror_vector(&self, k: usize, v: Vector<D>) -> Vector<D> {
        (**self).mirror_vector(k, v)
    }
}
