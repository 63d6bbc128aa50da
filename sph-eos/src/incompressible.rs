//! What the incompressible schemes ([`crate::Projection`], [`crate::Iisph`],
//! [`crate::Dfsph`]) share: helper functions and one small measurement type, no state of
//! each other's.

use rayon::prelude::*;
use sph_core::{ParticleKind, PressureContext, Result, SphError, Vector, NO_SOURCE};

/// The predicted velocity `u*`, after checking what every scheme needs of
/// the solver: a predicted velocity, a finite positive time step and
/// kernel values in the neighbour list.
pub(crate) fn predicted_velocity<'a, const D: usize>(
    ctx: &PressureContext<'a, D>,
) -> Result<&'a [Vector<D>]> {
    let u = ctx.predicted_velocity.ok_or_else(|| SphError::SolverFailed {
        step: ctx.step,
        reason: "the projection needs the predicted velocity".into(),
        residual: f64::NAN,
    })?;
    if !(ctx.dt.is_finite() && ctx.dt > 0.0) {
        return Err(SphError::SolverFailed {
            step: ctx.step,
            reason: format!("time step {}", ctx.dt),
            residual: f64::NAN,
        });
    }
    if !ctx.geom.neighbours.has_kernel_values() {
        return Err(SphError::SolverFailed {
            step: ctx.step,
            reason: "the neighbour list carries no kernel values".into(),
            residual: f64::NAN,
        });
    }
    Ok(u)
}

/// An error unless the solver applies the symmetric pressure force, the
/// one that `scheme` (a matrix-free scheme: "DFSPH", ...) solves for.
pub(crate) fn require_symmetric_gradient<const D: usize>(
    ctx: &PressureContext<'_, D>,
    scheme: &str,
) -> Result<()> {
    if ctx.difference_gradient {
        return Err(SphError::invalid(
            "pressure_gradient",
            "difference",
            format!("{scheme} solves for the symmetric pressure force: use the symmetric gradient"),
        ));
    }
    Ok(())
}

/// The column of neighbour `j` in a pressure vector over the neighbour
/// list's rows (fluid, then walls): itself for a row, its source for a
/// mirror ghost, `None` for a boundary particle with no source.
#[inline]
pub(crate) fn column<const D: usize>(ctx: &PressureContext<'_, D>, j: usize) -> Option<usize> {
    let rows = ctx.geom.neighbours.rows();
    if j < rows {
        Some(j)
    } else {
        match ctx.source.get(j - ctx.n_fluid) {
            Some(&s) if s != NO_SOURCE => Some(s as usize),
            _ => None,
        }
    }
}

/// The sums of Adami, Hu & Adams (2012), J. Comput. Phys. 231:7057,
/// eq. (27), at wall row `i`, for the wall pressure extrapolated from the
/// fluid,
///
/// ```text
/// p_w sum_f W_wf = sum_f p_f W_wf + g . sum_f rho_f (x_w - x_f) W_wf
/// ```
///
/// (wall acceleration left out: walls at rest): calls `each(f, W_wf)` for
/// every fluid neighbour in list order and returns `(sum_f W_wf,
/// g . sum_f rho_f (x_w - x_f) W_wf)`.
#[inline]
pub(crate) fn adami_wall_sums<const D: usize>(
    ctx: &PressureContext<'_, D>,
    i: usize,
    mut each: impl FnMut(usize, f64),
) -> (f64, f64) {
    let nl = ctx.geom.neighbours;
    let (pos, rho, domain) = (ctx.geom.pos, ctx.rho, ctx.geom.domain);
    let (mut sw, mut gsum) = (0.0, 0.0);
    for (&j, &w) in nl.neighbours(i).iter().zip(nl.kernel_values(i)) {
        let j = j as usize;
        if j < ctx.n_fluid {
            sw += w;
            gsum += rho[j] * ctx.gravity.dot(&domain.min_image(pos[i] - pos[j])) * w;
            each(j, w);
        }
    }
    (sw, gsum)
}

/// Each fluid particle's summation density in the first solve that saw it
/// interior, against which later ones measure compression (so that
/// neither the lattice's kernel sum nor gaps next to the walls read as
/// compression).
#[derive(Debug, Clone)]
pub(crate) struct DensityReference {
    /// Per fluid particle (NaN: not yet interior).
    reference: Vec<f64>,
    /// The mean of the first solve's references (for particles that become
    /// interior later), NaN before it.
    pub(crate) mean: f64,
    /// `m_j / rho_j` of every particle of the step (scratch).
    volume: Vec<f64>,
    /// `rho0 / S_i^0` of each fluid particle (see [`Self::kappa`]).
    kappa: Vec<f64>,
    /// The buffers [`Self::measure`] fills and hands out, once they are
    /// given back ([`Self::recycle`]).
    spare_free: Vec<bool>,
    spare_measured: Vec<f64>,
}

impl Default for DensityReference {
    fn default() -> Self {
        Self {
            reference: Vec::new(),
            mean: f64::NAN,
            volume: Vec::new(),
            kappa: Vec::new(),
            spare_free: Vec::new(),
            spare_measured: Vec::new(),
        }
    }
}

impl DensityReference {
    /// Free-surface flags of the rows (fluid with `div r < threshold D`,
    /// `div r_i = -sum_j (m_j/rho_j) r_ij . grad W_ij`), and the measured
    /// density `rho0 S_i / S_i^0` of interior fluid particles (no
    /// free-surface particle in their support; NaN elsewhere), `S_i` the
    /// kernel sum with the self term; sets the references on first use.
    pub(crate) fn measure<const D: usize>(
        &mut self,
        ctx: &PressureContext<'_, D>,
        surface_threshold: f64,
        rho0: f64,
    ) -> (Vec<bool>, Vec<f64>) {
        let nl = ctx.geom.neighbours;
        let rows = nl.rows();
        let nf = ctx.n_fluid;
        let (pos, mass, rho, domain) = (ctx.geom.pos, ctx.mass, ctx.rho, ctx.geom.domain);
        // 1. free surface (fluid rows only), by the divergence of position
        let threshold = surface_threshold * D as f64;
        self.volume.clear();
        self.volume.extend(mass.iter().zip(rho).map(|(&m, &r)| m / r));
        let volume = &self.volume;
        let mut free = std::mem::take(&mut self.spare_free);
        free.resize(rows, false);
        free.par_iter_mut().enumerate().for_each(|(i, out)| {
            *out = false;
            if i >= nf || ctx.kind[i] != ParticleKind::Fluid {
                return;
            }
            let mut div_r = 0.0;
            for (&j, &fac) in nl.neighbours(i).iter().zip(nl.grad_factors(i)) {
                let j = j as usize;
                let d = domain.min_image(pos[i] - pos[j]);
                div_r -= volume[j] * d.norm_squared() * fac;
            }
            *out = div_r < threshold;
        });
        // summation density of interior fluid particles: no free-surface
        // particle in their support, so the kernel sum is not truncated
        let w0 = ctx.self_kernel;
        let mut measured = std::mem::take(&mut self.spare_measured);
        measured.resize(rows, 0.0);
        let is_free = &free;
        measured.par_iter_mut().enumerate().for_each(|(i, out)| {
            *out = f64::NAN;
            if i >= nf
                || is_free[i]
                || nl.neighbours(i).iter().any(|&j| (j as usize) < nf && is_free[j as usize])
            {
                return;
            }
            let mut s = mass[i] * w0;
            for (&j, &w) in nl.neighbours(i).iter().zip(nl.kernel_values(i)) {
                s += mass[j as usize] * w;
            }
            *out = s;
        });
        // compression relative to the particle's own first summation density
        if self.reference.len() != nf {
            self.reference = measured[..nf.min(rows)].to_vec();
            self.reference.resize(nf, f64::NAN);
            let known: Vec<f64> = self.reference.iter().copied().filter(|r| r.is_finite()).collect();
            self.mean = if known.is_empty() { rho0 } else { known.iter().sum::<f64>() / known.len() as f64 };
        }
        for (i, r) in measured.iter_mut().enumerate().take(nf.min(rows)) {
            if r.is_finite() {
                if !self.reference[i].is_finite() {
                    self.reference[i] = self.mean;
                }
                *r *= rho0 / self.reference[i];
            }
        }
        (free, measured)
    }

    /// Gives back the buffers of a [`Self::measure`], for the next one to
    /// fill (a step then allocates none).
    pub(crate) fn recycle(&mut self, free: Vec<bool>, measured: Vec<f64>) {
        self.spare_free = free;
        self.spare_measured = measured;
    }

    /// Fluid particles were taken out of the run (`keep[i]` false): their
    /// references are dropped and the mean is kept, so that the others
    /// go on measuring against the same references (a run resumed after
    /// the removal, which sets them from the initial state, then measures
    /// alike).
    pub(crate) fn remove_fluid(&mut self, keep: &[bool]) {
        if self.reference.len() == keep.len() {
            retain_fluid_rows(&mut self.reference, keep);
        }
    }

    /// The factor `kappa_i = rho0 / S_i^0` that makes each fluid
    /// particle's kernel sum `S_i` its density: its own reference where it
    /// has one, the first solve's mean before that (after
    /// [`Self::measure`]). A particle that starts beside a wall whose
    /// particles do not continue the lattice (a conforming fill) has a
    /// kernel sum of its own at rest, which the mean would read as
    /// compression.
    pub(crate) fn kappa(&mut self, rho0: f64) -> &[f64] {
        let mean = self.mean;
        self.kappa.clear();
        self.kappa.extend(self.reference.iter().map(|&r| rho0 / if r.is_finite() { r } else { mean }));
        &self.kappa
    }
}

/// How the implicit schemes ([`crate::Iisph`], [`crate::Dfsph`]) treat
/// a fluid without free surface, `(enclosed, walled)`:
/// - `enclosed`: declared so (`surface_threshold = 0`) or periodic along
///   every axis: the projection alone gives the pressure (without the
///   clamp's `p = 0` points the Jacobi iteration has no anchor there);
/// - `walled`: no free-surface particle, yet walls bound the fluid
///   somewhere (a bolus that fills the space its walls enclose): the
///   Jacobi iteration runs from the projection's pressure lifted to a
///   minimum of zero ([`lifted_start`]), which anchors the smooth part
///   that Jacobi cannot build. The projection alone would apply its
///   pressure, whose Laplacian is not the symmetric force's, through the
///   symmetric force: the swallowing bolus, walled in at its start, then
///   blew up within five steps.
pub(crate) fn enclosure<const D: usize>(
    ctx: &PressureContext<'_, D>,
    threshold: f64,
    free: &[bool],
) -> (bool, bool) {
    let enclosed = threshold == 0.0 || ctx.geom.domain.periodic.iter().all(|&p| p);
    let no_free = !free[..ctx.n_fluid.min(free.len())].contains(&true);
    (enclosed, !enclosed && no_free)
}

/// The fluid's first iterate from the projection's pressure `pl`: clamped
/// at zero, or where the fluid is `walled` ([`enclosure`]; no free
/// surface, so the projection's pressure level is its own choice) lifted
/// by its minimum first, so that its gradient is kept whole.
pub(crate) fn lifted_start(pl: &[f64], walled: bool, out: &mut Vec<f64>) {
    let lift = if walled { pl.iter().copied().fold(0.0, f64::min) } else { 0.0 };
    out.clear();
    out.extend(pl.iter().map(|&q| (q - lift).max(0.0)));
}

/// Drops the values of the fluid particles taken out of the run
/// (`keep[i]` false) from a vector with one value per row, the fluid rows
/// first; rows past `keep.len()` stay. A vector shorter than the fluid
/// (none yet) is left alone.
pub(crate) fn retain_fluid_rows(values: &mut Vec<f64>, keep: &[bool]) {
    if values.len() >= keep.len() {
        let mut k = keep.iter();
        values.retain(|_| *k.next().unwrap_or(&true));
    }
}

/// The measured density of the implicit schemes ([`crate::Iisph`],
/// [`crate::Dfsph`]) after a solve, one value per row, which the solver
/// reports and guards (`EquationOfState::measured_density`): the
/// summation density `rho_now` (relative to the particle's own kernel sum
/// at rest, [`DensityReference::kappa`]) of a fluid particle where it exceeds `rho0`
/// (compression, anywhere), and a deficit only for interior particles
/// under pressure; `rho0` elsewhere. Where the clamp holds `p = 0`, or the
/// free surface cuts the support, a deficit is a truncated support, not
/// an error. Rows past the fluid (walls) read `rho0`.
pub(crate) fn measured_after_solve(
    measured: &mut Vec<f64>,
    rho_now: &[f64],
    p: &[f64],
    interior: &[f64],
    rho0: f64,
    rows: usize,
) {
    measured.clear();
    measured.extend(rho_now.iter().enumerate().map(|(i, &r)| {
        if r > rho0 || (p[i] > 0.0 && interior[i].is_finite()) {
            r
        } else {
            rho0
        }
    }));
    measured.resize(rows, rho0);
}

/// The [`sph_core::EquationOfState`] methods every incompressible scheme
/// answers the same way, from its fields `rho0` and `v_ref`.
macro_rules! incompressible_eos_methods {
    () => {
        fn rest_density(&self) -> f64 {
            self.rho0
        }

        /// Not pointwise: the pressure comes from the solve. Returns 0.
        fn pressure(&self, _rho: f64) -> f64 {
            0.0
        }

        /// Incompressible: the density at any pressure is `rho0`.
        fn density_from_pressure(&self, _p: f64) -> f64 {
            self.rho0
        }

        /// The reference speed `v_ref` (the largest expected flow speed):
        /// without a velocity CFL number (`velocity_cfl`) the solver's
        /// acoustic CFL becomes `dt <= 0.25 h / (v_ref + |v|max)`.
        fn sound_speed(&self, _rho: f64) -> f64 {
            self.v_ref
        }

        /// `10 v_ref`: the sound speed of the weakly compressible rule
        /// (`c0 = 10 v_ref`), so that the artificial viscosity's `alpha`
        /// gives the same viscosity `alpha c0 h / 8` as under Tait (with
        /// `v_ref` it would be ten times weaker).
        fn viscosity_speed(&self, _rho: f64) -> f64 {
            10.0 * self.v_ref
        }

        fn incompressible(&self) -> bool {
            true
        }

        fn measured_density(&self) -> Option<&[f64]> {
            Some(&self.measured)
        }
    };
}
pub(crate) use incompressible_eos_methods;
