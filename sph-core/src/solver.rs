//! The generic WCSPH solver: an SPH particle system written as a
//! [`DynamicalSystem`], and the [`Simulation`] loop that advances it with any
//! [`Integrator`], picks the time step from the stability limits and stops a
//! run that goes bad.
//!
//! One rate evaluation does, in order: boundary particles at time t (wall
//! layers at their prescribed positions, mirror ghosts regenerated), the
//! neighbour lists (Verlet lists: the cell list is searched only when some
//! particle has moved half the skin since the last search, see
//! [`SphConfig::neighbour_skin`]; otherwise the candidates are filtered),
//! densities (summation, seed eq. 13, or the integrated ones, eq. 14),
//! pressures (the EOS; a projection gets the predicted velocity), then the
//! force loop over the fluid rows: pressure (eq. 15), artificial
//! (eqs. 16-19) or laminar (Morris 1997) viscosity. The drift rates
//! (continuity, eq. 14, with delta-SPH; XSPH, eq. 29; shifting) are a
//! second loop, which the leapfrog runs at the half-step velocities. Each
//! loop is compiled once per set of terms (`pair_loops`): a term that is
//! off is not in it.

use std::time::Instant;

use rayon::prelude::*;

use crate::boundary::{Boundary, BoundaryParticles, NO_SOURCE};
use crate::eos::{EquationOfState, PressureContext};
use crate::integrate::{DynamicalSystem, Integrator, OdeState};
use crate::pair_loops::{
    drift_dispatch, forces_dispatch, wall_continuity, DriftParams, ForceParams, PairData, P_DIFFERENCE,
    P_NONE, P_SYMMETRIC, V_ARTIFICIAL, V_LAMINAR, V_NONE,
};
use crate::par;
use crate::{
    require_non_negative, require_positive, CellList, Domain, Kernel, NeighbourList, PairGeometry,
    ParticleKind, Particles, Result, SphError, Vector,
};

/// How the density is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DensityMode {
    /// `rho_i = sum_j m_j W_ij` each evaluation (seed eq. 13).
    Summation,
    /// `rho` integrated from the continuity equation (seed eq. 14).
    Continuity,
}

/// The discrete pressure gradient of the momentum equation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PressureGradient {
    /// `-sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad W_ij` (seed eq. 15;
    /// Monaghan 1992): conserves momentum exactly, and repels any two
    /// particles under positive pressure, which resists clumping; not exact
    /// for a uniform pressure on a disordered arrangement.
    Symmetric,
    /// `-(1/rho_i) L_i sum_j (m_j/rho_j) (p_j - p_i) grad W_ij` with the
    /// Bonet & Lok (1999) correction `L_i` (see the solver): exact for a
    /// linear pressure field, also where the support is cut, but no
    /// repulsion between particles at equal pressure, and momentum is not
    /// conserved exactly.
    CorrectedDifference,
}

/// The viscosity term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Viscosity {
    /// Inviscid.
    None,
    /// Monaghan artificial viscosity (seed eqs. 16-19).
    Artificial {
        /// Linear coefficient.
        alpha: f64,
        /// Quadratic coefficient.
        beta: f64,
    },
    /// Physical laminar viscosity (Morris, Fox & Zhu 1997).
    Laminar {
        /// Kinematic viscosity (m^2/s).
        nu: f64,
    },
}

/// Free-surface zone of particle shifting, as a fraction of the dimension
/// `D`: a fluid particle whose divergence of position
/// `div r_i = -sum_j (m_j/rho_j) r_ij . grad W_ij` is below
/// `SHIFTING_SURFACE_ZONE * D` is not shifted (Lind et al. 2012 restrict the
/// shift to the surface's tangent there; a truncated support makes the
/// normal taken from `grad C` cancel the whole shift, so none is applied).
/// Interior particles have `div r` close to `D`, surface ones about `D/2`;
/// 0.75 is the free-surface threshold of the ISPH projection (Lee et al.
/// 2008). A wider zone (0.9 D) also stops the shifting in the voids of a
/// disordered interior, where it is needed: the Taylor-Green decay-rate
/// error with A = 20 went from 0.16 to 0.51 (`cases` test
/// `particle_shifting_tames_the_taylor_green_breakdown`).
pub const SHIFTING_SURFACE_ZONE: f64 = 0.75;

/// The terms and parameters of an SPH system.
#[derive(Debug, Clone)]
pub struct SphConfig<const D: usize> {
    /// Smoothing length (m).
    pub h: f64,
    /// Body force per unit mass (m/s^2).
    pub gravity: Vector<D>,
    /// Summation or continuity density.
    pub density: DensityMode,
    /// Viscosity model.
    pub viscosity: Viscosity,
    /// XSPH epsilon, or `None` for no correction.
    pub xsph: Option<f64>,
    /// delta-SPH coefficient (typically 0.1), or `None`.
    pub density_diffusion: Option<f64>,
    /// Particle-shifting coefficient A (typically 1 to 6), or `None`.
    /// Switched off at the free surface (`div r < 0.75 D`, see
    /// [`SHIFTING_SURFACE_ZONE`]), where the concentration gradient is the
    /// surface's own and would push particles out of the fluid.
    pub shifting: Option<f64>,
    /// The pressure gradient; `None` picks by the pressure model:
    /// [`PressureGradient::Symmetric`] for an equation of state,
    /// [`PressureGradient::CorrectedDifference`] for a projection.
    pub pressure_gradient: Option<PressureGradient>,
    /// Periodicity.
    pub domain: Domain<D>,
    /// Fluid particles must stay inside this box (non-periodic axes only),
    /// else the run stops. `None`: unbounded.
    pub bounds: Option<(Vector<D>, Vector<D>)>,
    /// The run stops when `|rho / rho0 - 1|` of a fluid particle exceeds
    /// this.
    pub max_density_error: f64,
    /// Verlet skin of the neighbour lists, as a fraction of the kernel
    /// support `kappa h`: candidates within `(1 + skin) kappa h` are kept
    /// and re-used until some particle has moved more than half the skin
    /// since they were found (see [`NeighbourList`]); 0 searches the cell
    /// list at every evaluation. Either way the lists hold exactly the
    /// pairs within `kappa h`; only the order of a row (and so the last
    /// bits of its sums) can differ. Along a periodic axis the skin is cut
    /// so that the axis still holds three search radii.
    pub neighbour_skin: f64,
}

/// Default [`SphConfig::neighbour_skin`]: 0.2 of the support (candidate
/// lists 1.44x the neighbours in 2D; `cargo xtask bench` for the trade-off).
pub const DEFAULT_NEIGHBOUR_SKIN: f64 = 0.2;

impl<const D: usize> SphConfig<D> {
    /// Defaults: no gravity, continuity density, no viscosity, no XSPH, no
    /// diffusion, open space, no bounds, density limit 0.1.
    pub fn new(h: f64) -> Self {
        Self {
            h,
            gravity: Vector::<D>::zeros(),
            density: DensityMode::Continuity,
            viscosity: Viscosity::None,
            xsph: None,
            density_diffusion: None,
            shifting: None,
            pressure_gradient: None,
            domain: Domain::open(),
            bounds: None,
            max_density_error: 0.1,
            neighbour_skin: DEFAULT_NEIGHBOUR_SKIN,
        }
    }

    /// Check every parameter; the error names the field.
    pub fn validate(&self) -> Result<()> {
        require_positive("h", self.h)?;
        for k in 0..D {
            if !self.gravity[k].is_finite() {
                return Err(SphError::invalid(format!("gravity[{k}]"), self.gravity[k], "must be finite"));
            }
        }
        match self.viscosity {
            Viscosity::None => {}
            Viscosity::Artificial { alpha, beta } => {
                require_non_negative("alpha", alpha)?;
                require_non_negative("beta", beta)?;
            }
            Viscosity::Laminar { nu } => {
                require_positive("nu", nu)?;
            }
        }
        if let Some(e) = self.xsph {
            require_non_negative("xsph", e)?;
            if e > 1.0 {
                return Err(SphError::invalid(
                    "xsph",
                    e,
                    "epsilon above 1 over-corrects; use 0 to 1 (0.5 usual)",
                ));
            }
        }
        if let Some(d) = self.density_diffusion {
            require_non_negative("density_diffusion", d)?;
        }
        if let Some(a) = self.shifting {
            require_non_negative("shifting", a)?;
        }
        require_positive("max_density_error", self.max_density_error)?;
        require_non_negative("neighbour_skin", self.neighbour_skin)?;
        if self.neighbour_skin > 1.0 {
            return Err(SphError::invalid(
                "neighbour_skin",
                self.neighbour_skin,
                "a fraction of the kernel support: 0 to 1 (0.2 usual)",
            ));
        }
        if let Some((lo, hi)) = &self.bounds {
            for k in 0..D {
                if lo[k].partial_cmp(&hi[k]) != Some(std::cmp::Ordering::Less) {
                    return Err(SphError::invalid(
                        format!("bounds[{k}]"),
                        format!("{} .. {}", lo[k], hi[k]),
                        "lower bound must be below the upper bound",
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The integrated state: fluid positions and velocities, and the densities
/// of the fluid followed by those of the wall particles. Drift part:
/// positions and densities; kick part: velocities.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SphState<const D: usize> {
    /// Fluid positions (drift part).
    pub pos: Vec<Vector<D>>,
    /// Fluid velocities (kick part).
    pub vel: Vec<Vector<D>>,
    /// Fluid then wall densities (drift part).
    pub rho: Vec<f64>,
}

impl<const D: usize> OdeState for SphState<D> {
    fn axpy(&mut self, a: f64, r: &Self) {
        self.drift(a, r);
        self.kick(a, r);
    }

    fn kick(&mut self, a: f64, r: &Self) {
        par::zip_apply(&mut self.vel, &r.vel, |v, dv| *v += dv * a);
    }

    /// Positions and densities drift together: both rates depend on the
    /// velocity only, so the (velocity, density) acoustic pair is integrated
    /// like (velocity, position) and the leapfrog stays symplectic for sound
    /// waves. (Kicking the density with the velocity makes that pair a
    /// forward-Euler step, which is unstable.)
    fn drift(&mut self, a: f64, r: &Self) {
        par::zip_apply(&mut self.pos, &r.pos, |x, dx| *x += dx * a);
        par::zip_apply(&mut self.rho, &r.rho, |x, dx| *x += a * dx);
    }

    fn zeros_like(&self) -> Self {
        Self {
            pos: vec![Vector::<D>::zeros(); self.pos.len()],
            vel: vec![Vector::<D>::zeros(); self.vel.len()],
            rho: vec![0.0; self.rho.len()],
        }
    }

    fn assign(&mut self, other: &Self) {
        par::assign(&mut self.pos, &other.pos);
        par::assign(&mut self.vel, &other.vel);
        par::assign(&mut self.rho, &other.rho);
    }
}

/// The stability limits on the time step, in seconds (`INFINITY` where a
/// term is off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeStepLimits {
    /// Acoustic CFL, seed eq. (28): `0.25 h / (c_max + |v|_max)`.
    pub acoustic: f64,
    /// Viscous diffusion (Morris et al. 1997): `0.125 h^2 / nu`.
    pub viscous: f64,
    /// Body force (Monaghan 1992): `0.25 sqrt(h / |g|)`.
    pub body_force: f64,
}

impl TimeStepLimits {
    /// The smallest limit and its name.
    pub fn min(&self) -> (f64, &'static str) {
        let mut best = (self.acoustic, "acoustic CFL (0.25 h / (c + |v|))");
        if self.viscous < best.0 {
            best = (self.viscous, "viscous (0.125 h^2 / nu)");
        }
        if self.body_force < best.0 {
            best = (self.body_force, "body-force (0.25 sqrt(h / |g|))");
        }
        best
    }
}

/// Counters and accumulated wall-clock seconds per phase (for benchmarks).
#[derive(Debug, Clone, Copy, Default)]
pub struct EvalStats {
    /// Rate evaluations so far.
    pub evaluations: u64,
    /// Neighbour pairs (directed) in the last evaluation.
    pub pairs: usize,
    /// Boundary particles, cell list and neighbour lists (with the kernel
    /// values per pair).
    pub t_neighbours: f64,
    /// Of which: boundary particles and the cell list.
    pub t_cell_list: f64,
    /// Densities (summation) and pressures (EOS or projection).
    pub t_density_pressure: f64,
    /// Accelerations (pressure, viscosity, gravity, wall forces).
    pub t_forces: f64,
    /// Drift rates (continuity, delta-SPH, XSPH).
    pub t_drift: f64,
    /// Cell-list searches (all of them without a Verlet skin; with one,
    /// the evaluations whose candidate lists were out of date).
    pub neighbour_searches: u64,
    /// Verlet candidate pairs (directed) of the last search (0 without a
    /// skin).
    pub candidate_pairs: usize,
}

/// Where the Verlet candidate lists were built.
#[derive(Debug, Clone, Default)]
struct VerletState<const D: usize> {
    /// Positions of all particles at the last search (empty: none valid).
    pos: Vec<Vector<D>>,
    /// Boundary sources at the last search (the ghost set must not change).
    source: Vec<u32>,
    /// Rows and split of that search.
    rows: usize,
    split: usize,
}

/// Particles per task of the Verlet lists' staleness test (a reduction
/// that is computed, not only copied: parallel from ~8 k particles).
const MOVE_CHUNK: usize = 4096;

/// An SPH particle system: kernel + EOS + boundary + the terms of
/// [`SphConfig`], with the fluid's masses. Implements [`DynamicalSystem`].
pub struct SphSystem<const D: usize, K, E, B> {
    /// The smoothing kernel.
    pub kernel: K,
    /// The equation of state.
    pub eos: E,
    /// The wall model.
    pub boundary: B,
    /// Terms and parameters.
    pub config: SphConfig<D>,
    fluid_mass: Vec<f64>,
    /// All particles of the last evaluation: fluid, walls, ghosts.
    all: Particles<D>,
    bparts: BoundaryParticles<D>,
    source: Vec<u32>,
    /// `(fluid, wall, all)` counts `all.kind` was laid out for.
    kind_layout: (usize, usize, usize),
    cells: CellList<D>,
    nlist: NeighbourList,
    verlet: VerletState<D>,
    pair_data: Vec<PairData<D>>,
    wall_visc_vel: Vec<Vector<D>>,
    grad_correction: Vec<nalgebra::SMatrix<f64, D, D>>,
    predicted: Vec<Vector<D>>,
    scratch: SphState<D>,
    step: u64,
    stats: EvalStats,
}

impl<const D: usize, K: Kernel<D>, E: EquationOfState, B: Boundary<D>> SphSystem<D, K, E, B> {
    /// A system of fluid particles with masses `fluid_mass`.
    pub fn new(kernel: K, eos: E, boundary: B, config: SphConfig<D>, fluid_mass: Vec<f64>) -> Result<Self> {
        config.validate()?;
        for (i, &m) in fluid_mass.iter().enumerate() {
            if !(m.is_finite() && m > 0.0) {
                return Err(SphError::invalid(format!("mass[{i}]"), m, "must be finite and > 0"));
            }
        }
        require_positive("rho0", eos.rest_density())?;
        Ok(Self {
            kernel,
            eos,
            boundary,
            config,
            fluid_mass,
            all: Particles::new(),
            bparts: BoundaryParticles::default(),
            source: Vec::new(),
            kind_layout: (0, 0, 0),
            cells: CellList::default(),
            nlist: NeighbourList::new(),
            verlet: VerletState::default(),
            pair_data: Vec::new(),
            wall_visc_vel: Vec::new(),
            grad_correction: Vec::new(),
            predicted: Vec::new(),
            scratch: SphState::default(),
            step: 0,
            stats: EvalStats::default(),
        })
    }

    /// Number of fluid particles.
    pub fn n_fluid(&self) -> usize {
        self.fluid_mass.len()
    }

    /// Fluid masses.
    pub fn fluid_mass(&self) -> &[f64] {
        &self.fluid_mass
    }

    /// The initial state: given positions and velocities, every density at
    /// `rho0` (fluid and walls).
    pub fn initial_state(&self, pos: Vec<Vector<D>>, vel: Vec<Vector<D>>) -> Result<SphState<D>> {
        let n = self.n_fluid();
        if pos.len() != n || vel.len() != n {
            return Err(SphError::InvalidGeometry(format!(
                "{} positions and {} velocities for {n} fluid particles",
                pos.len(),
                vel.len()
            )));
        }
        let rho = vec![self.eos.rest_density(); n + self.boundary.n_wall_particles()];
        Ok(SphState { pos, vel, rho })
    }

    /// All particles (fluid, walls, ghosts) with density and pressure, as
    /// of the last rate evaluation.
    pub fn particles(&self) -> &Particles<D> {
        &self.all
    }

    /// Counters.
    pub fn stats(&self) -> EvalStats {
        self.stats
    }

    /// Zero the counters and phase timings (e.g. after the set-up
    /// evaluations, before a timed loop).
    pub fn reset_stats(&mut self) {
        self.stats = EvalStats {
            pairs: self.stats.pairs,
            candidate_pairs: self.stats.candidate_pairs,
            ..EvalStats::default()
        };
    }

    /// The time-step limits for state `s` at time `t`.
    pub fn time_step_limits(&self, t: f64, s: &SphState<D>) -> TimeStepLimits {
        let h = self.config.h;
        let rho0 = self.eos.rest_density();
        let c_max =
            s.rho.iter().fold(self.eos.sound_speed(rho0), |c, &r| c.max(self.eos.sound_speed(r.max(rho0))));
        let v_max = s.vel.iter().fold(0.0f64, |m, v| m.max(v.norm())).max(self.boundary.max_wall_speed(t));
        let acoustic = if c_max + v_max > 0.0 { 0.25 * h / (c_max + v_max) } else { f64::INFINITY };
        let viscous = match self.config.viscosity {
            Viscosity::Laminar { nu } => 0.125 * h * h / nu,
            _ => f64::INFINITY,
        };
        let g = self.config.gravity.norm();
        let body_force = if g > 0.0 { 0.25 * (h / g).sqrt() } else { f64::INFINITY };
        TimeStepLimits { acoustic, viscous, body_force }
    }

    /// Assemble all particles at time `t` from state `s` and build the
    /// neighbour lists.
    fn assemble(&mut self, t: f64, s: &SphState<D>) -> Result<()> {
        let nf = self.n_fluid();
        let nw = self.boundary.n_wall_particles();
        if s.pos.len() != nf || s.vel.len() != nf || s.rho.len() != nf + nw {
            return Err(SphError::InvalidGeometry(format!(
                "state has {} positions, {} velocities, {} densities; expected {nf}, {nf}, {}",
                s.pos.len(),
                s.vel.len(),
                s.rho.len(),
                nf + nw
            )));
        }
        let t0 = Instant::now();
        self.boundary.particles(t, &s.pos, &s.vel, &self.fluid_mass, &mut self.bparts)?;
        let b = &self.bparts;
        if b.len() < nw || b.source[..nw].iter().any(|&s| s != NO_SOURCE) {
            return Err(SphError::InvalidGeometry(format!(
                "boundary `{}` returned {} particles, expected its {nw} wall particles first",
                self.boundary.name(),
                b.len()
            )));
        }
        // fluid then boundary particles (large arrays in parallel chunks,
        // see `par`)
        let all = &mut self.all;
        let n = nf + b.len();
        let zero = Vector::<D>::zeros();
        all.pos.resize(n, zero);
        par::copy(&mut all.pos[..nf], &s.pos);
        par::copy(&mut all.pos[nf..], &b.pos);
        all.vel.resize(n, zero);
        par::copy(&mut all.vel[..nf], &s.vel);
        par::copy(&mut all.vel[nf..], &b.vel);
        all.mass.resize(n, 0.0);
        par::copy(&mut all.mass[..nf], &self.fluid_mass);
        par::copy(&mut all.mass[nf..], &b.mass);
        if self.kind_layout != (nf, nw, n) {
            all.kind.clear();
            all.kind.resize(nf, ParticleKind::Fluid);
            all.kind.resize(nf + nw, ParticleKind::Wall);
            all.kind.resize(n, ParticleKind::Ghost);
            self.kind_layout = (nf, nw, n);
        }
        all.rho.resize(n, 0.0);
        par::fill(&mut all.rho, 0.0);
        all.p.resize(n, 0.0);
        par::fill(&mut all.p, 0.0);
        par::assign(&mut self.source, &b.source);
        let h = self.config.h;
        let radius = self.kernel.support(h);
        let domain = &self.config.domain;
        // Wall rows need their wall neighbours only for a summation density
        // or walls whose own re-spacing enters their continuity density.
        let split =
            if self.config.density == DensityMode::Continuity && !self.boundary.wall_pairs_in_continuity() {
                nf
            } else {
                usize::MAX
            };
        let mut skin = self.config.neighbour_skin * radius;
        for k in 0..D {
            if domain.periodic[k] {
                // three cells of the skinned radius along the axis
                skin = skin.min(domain.length(k) / 3.0 - radius).max(0.0);
            }
        }
        if skin == 0.0 {
            self.cells.rebuild(&all.pos, radius, domain)?;
            self.stats.t_cell_list += t0.elapsed().as_secs_f64();
            self.nlist.build_with_kernel(&all.pos, nf + nw, &self.kernel, h, domain, &self.cells, split);
            self.stats.neighbour_searches += 1;
            self.verlet.pos.clear();
        } else {
            let v = &self.verlet;
            let half2 = 0.25 * skin * skin;
            let stale = v.pos.len() != all.pos.len()
                || v.rows != nf + nw
                || v.split != split
                || v.source != self.source
                || all.pos.par_chunks(MOVE_CHUNK).zip(v.pos.par_chunks(MOVE_CHUNK)).with_max_len(1).any(
                    |(x, x0)| {
                        // the largest squared move of the chunk (a reduction
                        // the compiler vectorises; NaN is caught by the guard)
                        x.iter().zip(x0).fold(0.0f64, |m, (x, x0)| m.max((x - x0).norm_squared())) > half2
                    },
                );
            if stale {
                self.cells.rebuild(&all.pos, radius + skin, domain)?;
                self.nlist.build_candidates(&all.pos, nf + nw, radius + skin, domain, &self.cells, split);
                let v = &mut self.verlet;
                v.pos.clone_from(&all.pos);
                v.source.clone_from(&self.source);
                v.rows = nf + nw;
                v.split = split;
                self.stats.neighbour_searches += 1;
                self.stats.candidate_pairs = self.nlist.n_candidates();
            }
            self.stats.t_cell_list += t0.elapsed().as_secs_f64();
            self.nlist.filter_with_kernel(&all.pos, &self.kernel, h, domain)?;
        }
        self.stats.pairs = self.nlist.n_pairs();
        Ok(())
    }

    /// Densities and pressures of all particles.
    fn densities_and_pressures(&mut self, s: &SphState<D>, dt: f64) -> Result<()> {
        let nf = self.n_fluid();
        let nw = self.boundary.n_wall_particles();
        let rho0 = self.eos.rest_density();
        let projection = self.eos.needs_predicted_velocity();
        match self.config.density {
            // a projection is incompressible: every density is rho0 (it
            // reports the compression it measures instead, see `evaluate`)
            _ if projection => self.all.rho[..nf + nw].fill(rho0),
            DensityMode::Continuity => par::copy(&mut self.all.rho[..nf + nw], &s.rho),
            DensityMode::Summation => {
                // seed eq. (13) with the kernel values of the neighbour list
                let (nl, mass) = (&self.nlist, &self.all.mass);
                let self_term = self.kernel.w(0.0, self.config.h);
                self.all.rho[..nf + nw].par_iter_mut().enumerate().with_max_len(par::ROWS_PER_TASK).for_each(
                    |(i, rho)| {
                        let mut s = mass[i] * self_term;
                        for (&j, &w) in nl.neighbours(i).iter().zip(nl.kernel_values(i)) {
                            s += mass[j as usize] * w;
                        }
                        *rho = s;
                    },
                );
            }
        }
        // Wall particles never pull the fluid (Gotoh & Sakai; as the seed).
        for r in &mut self.all.rho[nf..nf + nw] {
            *r = r.max(rho0);
        }
        for (k, &src) in self.source.iter().enumerate().skip(nw) {
            self.all.rho[nf + k] = self.all.rho[src as usize];
        }
        if matches!(self.config.viscosity, Viscosity::Laminar { .. }) {
            self.extrapolate_wall_velocities();
        }
        if self.eos.needs_predicted_velocity() {
            self.predict_velocity(s, dt)?;
        }
        let geom = PairGeometry {
            pos: &self.all.pos,
            domain: &self.config.domain,
            neighbours: &self.nlist,
            h: self.config.h,
        };
        let ctx = PressureContext {
            geom,
            mass: &self.all.mass,
            rho: &self.all.rho,
            kind: &self.all.kind,
            n_fluid: nf,
            source: &self.source,
            predicted_velocity: if self.eos.needs_predicted_velocity() {
                Some(&self.predicted)
            } else {
                None
            },
            self_kernel: self.kernel.w(0.0, self.config.h),
            gravity: self.config.gravity,
            difference_gradient: self.difference_gradient(),
            dt,
            step: self.step,
        };
        self.eos.update_pressure(&ctx, &mut self.all.p)?;
        if self.difference_gradient() {
            self.gradient_correction();
        }
        for (k, &src) in self.source.iter().enumerate().skip(nw) {
            self.all.p[nf + k] = self.all.p[src as usize];
        }
        Ok(())
    }

    /// No-slip for the laminar viscosity, Adami, Hu & Adams (2012), J.
    /// Comput. Phys. 231:7057, eqs. (22)-(23): in the viscous term a wall
    /// particle moves with `2 v_w - v~`, where `v~ = sum_f v_f W_wf / sum_f W_wf`
    /// is the fluid velocity interpolated at it, so that the velocity
    /// vanishes (relative to the wall) at the wall surface rather than at the
    /// wall particles. Continuity still uses the wall's own velocity.
    fn extrapolate_wall_velocities(&mut self) {
        let nf = self.n_fluid();
        let nw = self.boundary.n_wall_particles();
        let (all, nl) = (&self.all, &self.nlist);
        self.wall_visc_vel.resize(nw, Vector::<D>::zeros());
        self.wall_visc_vel.par_iter_mut().enumerate().for_each(|(k, out)| {
            let i = nf + k;
            let (mut num, mut den) = (Vector::<D>::zeros(), 0.0);
            for (&j, &w) in nl.neighbours(i).iter().zip(nl.kernel_values(i)) {
                let j = j as usize;
                if j < nf {
                    num += all.vel[j] * w;
                    den += w;
                }
            }
            let vw = all.vel[i];
            *out = if den > 0.0 { vw * 2.0 - num / den } else { vw };
        });
    }

    /// True where the pressure gradient is the corrected difference form.
    fn difference_gradient(&self) -> bool {
        match self.config.pressure_gradient {
            Some(g) => g == PressureGradient::CorrectedDifference,
            None => self.eos.difference_gradient_by_default(),
        }
    }

    /// Kernel-gradient correction for the projection's pressure gradient,
    /// Bonet & Lok (1999), Comput. Methods Appl. Mech. Eng. 180:97:
    /// `L_i = (sum_j V_j grad W_ij (x_j - x_i)^T)^-1`, so that
    /// `L_i sum_j V_j (p_j - p_i) grad W_ij` is exact for a linear pressure,
    /// also at the free surface and next to walls where the support is cut.
    /// A particle whose matrix cannot be inverted keeps the identity.
    fn gradient_correction(&mut self) {
        let nf = self.n_fluid();
        let (all, nl, domain) = (&self.all, &self.nlist, &self.config.domain);
        self.grad_correction.resize(nf, nalgebra::SMatrix::<f64, D, D>::identity());
        self.grad_correction.par_iter_mut().enumerate().for_each(|(i, out)| {
            let mut m = nalgebra::SMatrix::<f64, D, D>::zeros();
            for (&j, &fac) in nl.neighbours(i).iter().zip(nl.grad_factors(i)) {
                let j = j as usize;
                let d = domain.min_image(all.pos[i] - all.pos[j]);
                // grad W_ij (x_j - x_i)^T = (d fac)(-d)^T
                m -= (d * fac) * d.transpose() * (all.mass[j] / all.rho[j]);
            }
            *out = m
                .try_inverse()
                .filter(|l| l.iter().all(|x| x.is_finite()))
                .unwrap_or_else(nalgebra::SMatrix::identity);
        });
    }

    /// `u* = v + dt a*` with every term but pressure (for projections).
    fn predict_velocity(&mut self, s: &SphState<D>, dt: f64) -> Result<()> {
        let mut r = std::mem::take(&mut self.scratch);
        if r.vel.len() != s.vel.len() {
            r = s.zeros_like();
        }
        self.force_pass(&mut r.vel, false);
        self.predicted.clear();
        self.predicted.extend_from_slice(&self.all.vel);
        for (u, a) in self.predicted.iter_mut().zip(&r.vel) {
            *u += a * dt;
        }
        self.scratch = r;
        Ok(())
    }

    /// Gather what the loops read of each particle into `pair_data`: for
    /// the force loop (`Some(pressure term)`) or the drift loop (`None`).
    fn gather(&mut self, force: Option<u8>) {
        let nf = self.n_fluid();
        let nw = self.boundary.n_wall_particles();
        let all = &self.all;
        let eos = &self.eos;
        let artificial = force.is_some() && matches!(self.config.viscosity, Viscosity::Artificial { .. });
        let laminar = force.is_some() && matches!(self.config.viscosity, Viscosity::Laminar { .. });
        let wall_visc = &self.wall_visc_vel;
        let n = all.len();
        self.pair_data.resize(n, PairData::default());
        self.pair_data
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .with_max_len(8 * par::ROWS_PER_TASK)
            .for_each(|(i, g)| {
                let rho = all.rho[i];
                let v = if laminar && i >= nf && i < nf + nw { wall_visc[i - nf] } else { all.vel[i] };
                let pq = match force {
                    Some(P_SYMMETRIC) => all.p[i] / (rho * rho),
                    Some(P_DIFFERENCE) => all.p[i],
                    _ => 0.0,
                };
                let c = if artificial { eos.viscosity_speed(rho) } else { 0.0 };
                *g = PairData { x: all.pos[i], v, m: all.mass[i], rho, pq, c };
            });
    }

    /// Accelerations of the fluid into `out`, with the pressure term if
    /// `pressure` (the projection's prediction leaves it out).
    fn force_pass(&mut self, out: &mut [Vector<D>], pressure: bool) {
        let p = match (pressure, self.difference_gradient()) {
            (false, _) => P_NONE,
            (true, false) => P_SYMMETRIC,
            (true, true) => P_DIFFERENCE,
        };
        self.gather(Some(p));
        let (v, alpha, beta, nu) = match self.config.viscosity {
            Viscosity::None => (V_NONE, 0.0, 0.0, 0.0),
            Viscosity::Artificial { alpha, beta } => (V_ARTIFICIAL, alpha, beta, 0.0),
            Viscosity::Laminar { nu } => (V_LAMINAR, 0.0, 0.0, nu),
        };
        let prm = ForceParams {
            gravity: self.config.gravity,
            h: self.config.h,
            alpha,
            beta,
            nu,
            domain: &self.config.domain,
            correction: &self.grad_correction,
        };
        forces_dispatch(p, v, &self.nlist, &self.pair_data, &prm, out);
    }

    /// The drift rates (continuity with delta-SPH, XSPH, shifting) into
    /// `r.pos` and `r.rho`, at the velocities and densities in `all`.
    fn drift_pass(&mut self, r: &mut SphState<D>) {
        self.gather(None);
        let nf = self.n_fluid();
        let cfg = &self.config;
        let continuity = cfg.density == DensityMode::Continuity;
        let prm = DriftParams {
            h: cfg.h,
            n_fluid: nf,
            c0: self.eos.sound_speed(self.eos.rest_density()),
            continuity,
            xsph: cfg.xsph,
            delta: cfg.density_diffusion,
            shifting: cfg.shifting,
            domain: &cfg.domain,
        };
        let (rho_fluid, rho_wall) = r.rho.split_at_mut(nf);
        drift_dispatch(&self.nlist, &self.pair_data, &prm, &mut r.pos, rho_fluid);
        wall_continuity(&self.nlist, &self.pair_data, nf, continuity, &cfg.domain, rho_wall);
    }

    /// One evaluation at `(t, s)`: the accelerations, and the drift part
    /// too if `drift`.
    fn evaluate(&mut self, t: f64, dt: f64, s: &SphState<D>, r: &mut SphState<D>, drift: bool) -> Result<()> {
        let t0 = Instant::now();
        self.assemble(t, s)?;
        let t1 = Instant::now();
        self.densities_and_pressures(s, dt)?;
        let t2 = Instant::now();
        self.force_pass(&mut r.vel, true);
        if drift {
            self.drift_pass(r);
        }
        self.boundary.add_accelerations(t, &s.pos, &mut r.vel)?;
        if self.eos.needs_predicted_velocity() {
            // incompressible: no density evolves; report the measured one
            r.rho.iter_mut().for_each(|d| *d = 0.0);
            let nf = self.n_fluid();
            if let Some(m) = self.eos.measured_density() {
                if m.len() >= nf {
                    self.all.rho[..nf].copy_from_slice(&m[..nf]);
                }
            }
        }
        let t3 = Instant::now();
        self.stats.t_neighbours += (t1 - t0).as_secs_f64();
        self.stats.t_density_pressure += (t2 - t1).as_secs_f64();
        self.stats.t_forces += (t3 - t2).as_secs_f64();
        self.stats.evaluations += 1;
        Ok(())
    }

    /// Fluid densities as the guard sees them: integrated, or summed in the
    /// last evaluation (`None` before the first one); for a projection the
    /// density it measured.
    fn fluid_density(&self, s: &SphState<D>, i: usize) -> Option<f64> {
        if self.eos.needs_predicted_velocity() {
            // a projection's measured (summation) density of interior particles
            return self.all.rho.get(i).copied();
        }
        match self.config.density {
            DensityMode::Continuity => Some(s.rho[i]),
            DensityMode::Summation => self.all.rho.get(i).copied(),
        }
    }

    /// Check state `s` after step `step` at time `t`: finite values, inside
    /// the bounds, density error under the limit.
    pub fn check(&self, t: f64, step: u64, s: &SphState<D>) -> Result<()> {
        let rho0 = self.eos.rest_density();
        let bad = |particle: usize, quantity: &'static str, value: String| SphError::Unstable {
            time: t,
            step,
            particle,
            quantity,
            value,
        };
        // in parallel, in chunks; the first bad particle (lowest index) is
        // reported, so the error is the same for any thread count
        let particle = |i: usize| -> Option<SphError> {
            let (x, v) = (&s.pos[i], &s.vel[i]);
            if x.iter().any(|c| !c.is_finite()) {
                return Some(bad(i, "position", format!("{:?}", x.as_slice())));
            }
            if v.iter().any(|c| !c.is_finite()) {
                return Some(bad(i, "velocity", format!("{:?}", v.as_slice())));
            }
            if let Some(rho) = self.fluid_density(s, i) {
                if !rho.is_finite() || rho <= 0.0 {
                    return Some(bad(i, "density", format!("{rho}")));
                }
                let err = (rho / rho0 - 1.0).abs();
                if err > self.config.max_density_error {
                    return Some(bad(
                        i,
                        "density error |rho/rho0 - 1|",
                        format!(
                            "{err:.4} ({}, limit {})",
                            if rho > rho0 { "compressed" } else { "dilated" },
                            self.config.max_density_error
                        ),
                    ));
                }
            }
            if let Some((lo, hi)) = &self.config.bounds {
                for k in 0..D {
                    if !self.config.domain.periodic[k] && (x[k] < lo[k] || x[k] > hi[k]) {
                        return Some(bad(
                            i,
                            "position outside the domain",
                            format!("{:?} (bounds {:?} to {:?})", x.as_slice(), lo.as_slice(), hi.as_slice()),
                        ));
                    }
                }
            }
            None
        };
        // The same tests as a bool, with the density source and the
        // bounded axes looked up once, not per particle; only a chunk that
        // fails is searched again with `particle`, which builds the error.
        // (At 25 k particles this took the check from ~0.16 to ~0.12 ms a
        // step on one thread; the rest is reading the state, 1 MB.)
        let densities: Option<&[f64]> = if self.eos.needs_predicted_velocity() {
            Some(&self.all.rho)
        } else {
            match self.config.density {
                DensityMode::Continuity => Some(&s.rho),
                DensityMode::Summation => Some(&self.all.rho),
            }
        };
        let max_err = self.config.max_density_error;
        let bounds = self.config.bounds.as_ref().map(|(lo, hi)| {
            let open: [bool; D] = std::array::from_fn(|k| !self.config.domain.periodic[k]);
            (lo, hi, open)
        });
        let good = |i: usize| -> bool {
            let (x, v) = (&s.pos[i], &s.vel[i]);
            let mut ok = x.iter().all(|c| c.is_finite()) && v.iter().all(|c| c.is_finite());
            if let Some(&rho) = densities.and_then(|d| d.get(i)) {
                ok &= rho.is_finite() && rho > 0.0 && (rho / rho0 - 1.0).abs() <= max_err;
            }
            if let Some((lo, hi, open)) = &bounds {
                for k in 0..D {
                    ok &= !open[k] || (x[k] >= lo[k] && x[k] <= hi[k]);
                }
            }
            ok
        };
        const CHUNK: usize = 4096;
        let first = (0..s.pos.len().div_ceil(CHUNK))
            .into_par_iter()
            .with_max_len(1)
            .filter_map(|c| {
                let range = c * CHUNK..((c + 1) * CHUNK).min(s.pos.len());
                if range.clone().all(good) {
                    return None;
                }
                range.into_iter().find(|&i| particle(i).is_some())
            })
            .min();
        if let Some(e) = first.and_then(particle) {
            return Err(e);
        }
        for (k, rho) in s.rho.iter().enumerate().skip(s.pos.len()) {
            if !rho.is_finite() {
                return Err(bad(k, "wall density", format!("{rho}")));
            }
        }
        Ok(())
    }

    /// Evaluate the system at `(t, s)` without stepping, so that
    /// [`SphSystem::particles`] holds densities and pressures of `s`.
    pub fn refresh(&mut self, t: f64, dt: f64, s: &SphState<D>) -> Result<()> {
        let mut r = std::mem::take(&mut self.scratch);
        if r.vel.len() != s.vel.len() || r.rho.len() != s.rho.len() {
            r = s.zeros_like();
        }
        let out = self.rate(t, dt, s, &mut r);
        self.scratch = r;
        out
    }
}

impl<const D: usize, K: Kernel<D>, E: EquationOfState, B: Boundary<D>> DynamicalSystem
    for SphSystem<D, K, E, B>
{
    type State = SphState<D>;

    fn rate(&mut self, t: f64, dt: f64, s: &SphState<D>, r: &mut SphState<D>) -> Result<()> {
        self.evaluate(t, dt, s, r, true)
    }

    fn kick_rate(&mut self, t: f64, dt: f64, s: &SphState<D>, r: &mut SphState<D>) -> Result<()> {
        self.evaluate(t, dt, s, r, false)
    }

    fn drift_rate(&mut self, t: f64, _dt: f64, s: &SphState<D>, r: &mut SphState<D>) -> Result<()> {
        let nf = self.n_fluid();
        if self.config.xsph.is_none()
            && self.config.shifting.is_none()
            && self.config.density == DensityMode::Summation
        {
            r.pos.par_iter_mut().zip(s.vel.par_iter()).for_each(|(dx, v)| *dx = *v);
            r.rho.iter_mut().for_each(|d| *d = 0.0);
            return Ok(());
        }
        // Positions are those of the last evaluation: reuse its neighbours,
        // with the new (half-step) fluid velocities and the densities of the
        // state.
        par::copy(&mut self.all.vel[..nf], &s.vel);
        // Boundary velocities follow: mirrors of the new fluid velocities,
        // walls at the half-step time (their positions stay those of the
        // neighbour lists).
        self.boundary.particles(t, &s.pos, &s.vel, &self.fluid_mass, &mut self.bparts)?;
        if nf + self.bparts.len() != self.all.len() {
            return Err(SphError::InvalidGeometry(format!(
                "boundary `{}` changed its particle count within a step ({} then {})",
                self.boundary.name(),
                self.all.len() - nf,
                self.bparts.len()
            )));
        }
        par::copy(&mut self.all.vel[nf..], &self.bparts.vel);
        if self.config.density == DensityMode::Continuity {
            let nw = self.boundary.n_wall_particles();
            par::copy(&mut self.all.rho[..nf + nw], &s.rho);
        }
        let t0 = Instant::now();
        self.drift_pass(r);
        if self.eos.needs_predicted_velocity() {
            r.rho.iter_mut().for_each(|d| *d = 0.0);
        }
        self.stats.t_drift += t0.elapsed().as_secs_f64();
        Ok(())
    }
}

/// Why the output callback of [`Simulation::run_until`] is called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputReason {
    /// The initial state.
    Initial,
    /// A scheduled output time.
    Scheduled,
    /// The end time was reached.
    Final,
    /// The run went bad: this is the last good state, the error follows.
    LastGood,
}

/// A system, its integrator and its state, advanced with a fixed time step.
pub struct Simulation<const D: usize, K, E, B, I> {
    /// The particle system.
    pub system: SphSystem<D, K, E, B>,
    /// The time integrator.
    pub integrator: I,
    /// The current state.
    pub state: SphState<D>,
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Time step (s): the last one taken (see `adaptive`).
    pub dt: f64,
    /// Re-evaluate `dt` from the stability limits before every step (set
    /// for a projection without a user dt: its velocity CFL follows the
    /// flow speed, which a WCSPH sound speed dwarfs).
    pub adaptive: bool,
    last_good: SphState<D>,
}

impl<const D: usize, K, E, B, I> Simulation<D, K, E, B, I>
where
    K: Kernel<D>,
    E: EquationOfState,
    B: Boundary<D>,
    I: Integrator<SphState<D>>,
{
    /// Set up a run. `dt = None` takes the smallest stability limit; a
    /// given `dt` above it is refused with an error naming the limit. For a
    /// projection (ISPH) with `dt = None` the limit is taken again before
    /// every step, with the current largest speed (`adaptive`): the
    /// velocity CFL `0.25 h / (v_ref + |v|max)` at the start would be
    /// exceeded twice over once the dam-break surge runs at 2 sqrt(g H).
    /// The step then depends on the state only (a maximum over particles),
    /// so runs stay the same for any thread count.
    pub fn new(
        system: SphSystem<D, K, E, B>,
        integrator: I,
        state: SphState<D>,
        dt: Option<f64>,
    ) -> Result<Self> {
        let (max, limit) = system.time_step_limits(0.0, &state).min();
        let adaptive = dt.is_none() && system.eos.needs_predicted_velocity();
        let dt = match dt {
            None => max,
            Some(dt) => {
                require_positive("dt", dt)?;
                if dt > max {
                    return Err(SphError::TimeStepTooLarge { dt, limit, max });
                }
                dt
            }
        };
        if !dt.is_finite() {
            return Err(SphError::invalid(
                "dt",
                dt,
                "no stability limit applies (no sound speed, viscosity or gravity): give dt explicitly",
            ));
        }
        system.check(0.0, 0, &state)?;
        let last_good = state.clone();
        Ok(Self { system, integrator, state, time: 0.0, step: 0, dt, adaptive, last_good })
    }

    /// One step. On a bad state the state is rolled back to the last good
    /// one and the error returned.
    pub fn advance(&mut self) -> Result<()> {
        if self.adaptive {
            let (max, _) = self.system.time_step_limits(self.time, &self.state).min();
            if max.is_finite() && max > 0.0 {
                self.dt = max;
            }
        }
        self.last_good.assign(&self.state);
        self.system.step = self.step + 1;
        let t = self.time;
        let result = self
            .integrator
            .step(&mut self.system, t, self.dt, &mut self.state)
            .and_then(|_| self.system.check(t + self.dt, self.step + 1, &self.state));
        match result {
            Ok(()) => {
                self.step += 1;
                self.time = t + self.dt;
                Ok(())
            }
            Err(e) => {
                self.state.assign(&self.last_good);
                self.integrator.reset();
                let e = match e {
                    SphError::Unstable { particle, quantity, value, .. } => SphError::Unstable {
                        time: t + self.dt,
                        step: self.step + 1,
                        particle,
                        quantity,
                        value,
                    },
                    other => other,
                };
                Err(e)
            }
        }
    }

    /// Advance to `t_end`, calling `output` at the start, every
    /// `output_every` seconds of simulated time, and at the end. If a step
    /// fails, `output` gets the last good state (`OutputReason::LastGood`)
    /// and the step's error is returned.
    pub fn run_until(
        &mut self,
        t_end: f64,
        output_every: f64,
        mut output: impl FnMut(&mut Self, OutputReason) -> Result<()>,
    ) -> Result<()> {
        require_positive("output_every", output_every)?;
        output(self, OutputReason::Initial)?;
        let mut next_output = self.time + output_every;
        let eps = 1e-9 * self.dt;
        while self.time < t_end - eps {
            if let Err(e) = self.advance() {
                output(self, OutputReason::LastGood)?;
                return Err(e);
            }
            if self.time >= next_output - eps && self.time < t_end - eps {
                output(self, OutputReason::Scheduled)?;
                next_output = ((self.time / output_every + 1e-9).floor() + 1.0) * output_every;
            }
        }
        output(self, OutputReason::Final)
    }

    /// Refresh densities and pressures of all particles for the current
    /// state (for output).
    pub fn refresh(&mut self) -> Result<&Particles<D>> {
        self.system.refresh(self.time, self.dt, &self.state)?;
        Ok(self.system.particles())
    }
}
