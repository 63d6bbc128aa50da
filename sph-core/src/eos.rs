//! The equation-of-state trait: how pressure follows from the state.
//!
//! Tait and Desbrun are pointwise `p(rho)` closures with a sound speed. A
//! pressure projection (ISPH) is not pointwise: it needs the neighbour graph,
//! the time step and the velocity predicted without pressure, and solves a
//! linear system. Both fit [`EquationOfState::update_pressure`]: its default
//! is the pointwise loop, and the solver builds the predicted velocity only
//! when [`EquationOfState::incompressible`] says so, so pointwise
//! models pay nothing for the other kind.

use nalgebra::SMatrix;

use crate::{PairGeometry, ParticleKind, Result, Vector};

/// What a non-pointwise pressure model may use (the pointwise ones read
/// only `rho`).
#[derive(Debug, Clone, Copy)]
pub struct PressureContext<'a, const D: usize> {
    /// Positions, periodicity and the neighbour lists of the rows (fluid,
    /// then wall particles).
    pub geom: PairGeometry<'a, D>,
    /// Masses of all particles.
    pub mass: &'a [f64],
    /// Densities of all particles.
    pub rho: &'a [f64],
    /// Kinds of all particles: the first `n_fluid` are fluid, then wall
    /// particles (rows of the neighbour list too), then mirror ghosts.
    pub kind: &'a [ParticleKind],
    /// Number of fluid particles.
    pub n_fluid: usize,
    /// For each boundary particle (index `n_fluid + k`), the fluid particle
    /// it mirrors, or [`crate::NO_SOURCE`] for a wall particle. The solver
    /// copies a mirror's pressure from its source after `update_pressure`.
    pub source: &'a [u32],
    /// For each boundary particle (index `n_fluid + k`), what a mirror
    /// ghost's pressure adds to its source's, `p_g - p_i` (0 for a wall
    /// particle): the hydrostatic image `rho_i g . (x_g - x_i)` of
    /// [`crate::MirrorPressure::Hydrostatic`]. Empty where mirrors take
    /// their source's pressure. A pressure model that couples the fluid
    /// to mirrors (a projection) moves it to the known side; the solver
    /// adds it after `update_pressure`. See [`PressureContext::mirror_offset`].
    pub mirror_offset: &'a [f64],
    /// For each boundary particle, the linear map `R` from its source's
    /// vectors to its own (a mirror image's reflection across its walls,
    /// the identity for a wall particle); empty unless `incompressible()`
    /// and mirrors are present. The image's velocity is `R v_i`; its
    /// pressure acceleration is `R (a_i + g_h) - g_h`, with `g_h` the
    /// gravity under hydrostatic image pressures (non-empty
    /// `mirror_offset`) and 0 otherwise: the hydrostatic part of the
    /// image's pressure is continued across the wall, not mirrored.
    pub mirror_reflection: &'a [SMatrix<f64, D, D>],
    /// Velocity predicted without the pressure force, `u* = v + dt a*`
    /// (all particles; wall particles carry their own velocity, mirror
    /// images their own plus their share of `dt a*`, see
    /// [`Self::mirror_reflection`]). `None`
    /// unless `incompressible()`.
    pub predicted_velocity: Option<&'a [Vector<D>]>,
    /// The velocity `v` of every row at the step's state, before the
    /// prediction (wall particles their own, mirror images their mirrored
    /// source's): the velocity that moved the particles to where they are.
    pub velocity: &'a [Vector<D>],
    /// The drift correction `du` of the fluid rows (XSPH, shifting) that
    /// the step's drift adds to the velocity, `dx/dt = v + du`: a model
    /// that predicts the density at the step's new positions adds its
    /// density change, `dt sum_j m_j (du_i - du_j) . grad W_ij` (`du = 0`
    /// off the fluid). Empty where the drift adds none.
    pub shift: &'a [Vector<D>],
    /// The kernel's self-contribution `W(0, h)` (for summation densities).
    pub self_kernel: f64,
    /// Body force per unit mass (gravity), for wall-pressure extrapolation.
    pub gravity: Vector<D>,
    /// True when the solver applies the corrected difference pressure
    /// gradient, false for the symmetric one.
    pub difference_gradient: bool,
    /// Current time step.
    pub dt: f64,
    /// Current step number.
    pub step: u64,
}

impl<const D: usize> PressureContext<'_, D> {
    /// The pressure particle `j` adds to its source's: a mirror ghost's
    /// entry of [`Self::mirror_offset`], 0 for every other particle.
    #[inline]
    pub fn mirror_offset(&self, j: usize) -> f64 {
        match j.checked_sub(self.n_fluid) {
            Some(k) => self.mirror_offset.get(k).copied().unwrap_or(0.0),
            None => 0.0,
        }
    }

    /// The gravity `g_h` that a mirror image's acceleration keeps
    /// unmirrored (see [`Self::mirror_reflection`]).
    #[inline]
    pub fn mirror_gravity(&self) -> Vector<D> {
        if self.mirror_offset.is_empty() {
            Vector::<D>::zeros()
        } else {
            self.gravity
        }
    }
}

/// An equation of state (or pressure model) for the fluid.
pub trait EquationOfState: Send + Sync {
    /// The name used in scene files.
    fn name(&self) -> &'static str;

    /// Rest density `rho0` (kg/m^D).
    fn rest_density(&self) -> f64;

    /// Pointwise pressure `p(rho)`.
    fn pressure(&self, rho: f64) -> f64;

    /// Speed of sound `c(rho) = sqrt(dp/drho)`; sets the acoustic time step
    /// and the artificial viscosity.
    fn sound_speed(&self, rho: f64) -> f64;

    /// The speed `c` in the artificial viscosity (Monaghan 1992,
    /// `Pi_ij = -alpha c h mu_ij / rho_ij`). Default: the sound speed. An
    /// incompressible model, whose `sound_speed` is a flow speed, returns
    /// the sound speed a weakly compressible run of the case would use, so
    /// that one `alpha` means one viscosity under every model.
    fn viscosity_speed(&self, rho: f64) -> f64 {
        self.sound_speed(rho)
    }

    /// Inverse of `p(rho)`: the density at pressure `p`, used to start a
    /// column in hydrostatic balance.
    fn density_from_pressure(&self, p: f64) -> f64;

    /// True for an incompressible pressure model (a projection or an
    /// implicit pressure solve). The solver then keeps every density at
    /// `rho0` and integrates none, hands the model the predicted velocity
    /// `u* = v + dt a*` (every term but pressure) in
    /// [`PressureContext::predicted_velocity`], reports and guards the
    /// density the model measured ([`Self::measured_density`]) and, without
    /// a user time step, takes the step again from the flow speed before
    /// every step. False (the default): a pointwise `p(rho)` of the
    /// integrated or summed density.
    fn incompressible(&self) -> bool {
        false
    }

    /// True if the pressure gradient defaults to the corrected difference
    /// form for this model (when the configuration names none). Default:
    /// false, the symmetric form.
    fn difference_gradient_by_default(&self) -> bool {
        false
    }

    /// For a projection (incompressible: the solver keeps every density at
    /// `rho0`), the density it measured in the last solve for each row of
    /// the neighbour list: a summation density where that is meaningful,
    /// `rho0` elsewhere. The solver reports it (outputs, the density guard).
    /// Default `None`.
    fn measured_density(&self) -> Option<&[f64]> {
        None
    }

    /// What the model carries from one step to the next (a last pressure
    /// for a warm start), for a checkpoint. Default: nothing.
    fn carried(&self) -> Vec<f64> {
        Vec::new()
    }

    /// Take back what [`Self::carried`] gave, in a run resumed from a
    /// checkpoint. Default: nothing to take.
    fn restore_carried(&mut self, _carried: &[f64]) {}

    /// The pressure of the initial state, one value per fluid particle,
    /// where the scene starts every fluid particle from one (a hydrostatic
    /// start: `rho0 g` times the depth below its region's top): a model
    /// that carries its pressure from step to step may take it as the last
    /// pressure of its first solve. Called once, before the first step; a
    /// resumed run then restores [`Self::carried`] over it. Default:
    /// ignored.
    fn start_pressure(&mut self, _p: &[f64]) {}

    /// Fluid particles were taken out of the run: `keep[i]` says whether
    /// fluid particle `i` stays. Default: [`Self::carried`] compacted as
    /// one value per row with the fluid rows first (those beyond
    /// `keep.len()` are kept), when it holds at least one per fluid
    /// particle. A model that carries another layout overrides this.
    fn remove_fluid(&mut self, keep: &[bool]) {
        let mut carried = self.carried();
        if carried.len() >= keep.len() && !carried.is_empty() {
            let mut k = keep.iter();
            carried.retain(|_| *k.next().unwrap_or(&true));
            self.restore_carried(&carried);
        }
    }

    /// The velocity CFL number `C` of a scheme that takes its time step
    /// from the flow speed alone, `dt <= C h / |v|max`, as IISPH and DFSPH
    /// do (Ihmsen et al. 2014, sec. 4; Bender & Koschier 2017, sec. 5),
    /// in place of the acoustic CFL (capped by the viscous and body-force
    /// limits). Default `None`: the acoustic CFL with [`Self::sound_speed`].
    fn velocity_cfl(&self) -> Option<f64> {
        None
    }

    /// Iterations of the last pressure solve (all its sweeps), for an
    /// iterative pressure model; `None` for a pointwise EOS or a direct
    /// solve. The solver counts them per solve (mean and max in the
    /// summary, the mean between outputs in diagnostics.csv).
    fn last_iterations(&self) -> Option<usize> {
        None
    }

    /// Fill `p` for all particles. Default: the pointwise `p(rho)`.
    fn update_pressure<const D: usize>(&mut self, ctx: &PressureContext<'_, D>, p: &mut [f64]) -> Result<()>
    where
        Self: Sized,
    {
        crate::par::zip_apply(p, ctx.rho, |p, &rho| *p = self.pressure(rho));
        Ok(())
    }
}
