//! The incompressible pressure projection (ISPH): a Poisson equation for
//! the pressure that makes the predicted velocity divergence free, solved
//! with faer.

use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::Solve;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, SymmetricOrdering};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, Mat, Side};
use nalgebra::SMatrix;
use rayon::prelude::*;
use sph_core::par::{reserve_with_room, resize_with_room};
use sph_core::registry::{MethodSpec, ParamSpec, ParamValues, Registered};
use sph_core::{
    require_non_negative, require_positive, EquationOfState, ParticleKind, PressureContext, Result, SphError,
    Vector,
};

use crate::incompressible::{
    adami_wall_sums, column, incompressible_eos_methods, predicted_velocity, retain_fluid_rows,
    DensityReference,
};
use crate::{AnyEos, EosContext};

/// One assembled row of the pressure equation: diagonal, right-hand side,
/// off-diagonal entries (unknown column, value).
/// How the pressure Poisson equation is solved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PressureSolver {
    /// Sparse direct factorisation with faer: Cholesky (the matrix is
    /// symmetric positive definite with wall unknowns), or LU with
    /// [`WallPressure::Extrapolated`] (unsymmetric rows). The symbolic
    /// analysis is redone each step, since the neighbour pattern changes;
    /// the Cholesky factor takes its fill-reducing order from the
    /// positions by nested dissection (see `ordering.rs`), which costs less
    /// than faer's minimum-degree analysis and gives larger dense blocks
    /// (periodic domains, whose wrap-around couplings cross every cut, keep
    /// the minimum-degree order). The default.
    Cholesky,
    /// Jacobi-preconditioned conjugate gradients over the same matrix (a
    /// faer sparse matrix), started from the last step's pressure.
    ConjugateGradient {
        /// Relative residual at which to stop.
        tolerance: f64,
        /// Iteration limit (then an error).
        max_iterations: usize,
    },
}

/// How fixed wall particles get their pressure in the projection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WallPressure {
    /// Wall particles are unknowns of the pressure equation, with their own
    /// velocity in the divergence (Shao & Lo 2003): a symmetric system
    /// (Cholesky or CG). Wall particles see only fluid neighbours, so a wall
    /// particle under a thin or sparse flow has few equations behind its
    /// pressure, which turns noisy there. The default.
    Unknowns,
    /// Wall particles take the fluid pressure extrapolated to them, Adami,
    /// Hu & Adams (2012), J. Comput. Phys. 231:7057, eq. (27):
    ///
    /// ```text
    /// p_w sum_f W_wf = sum_f p_f W_wf + g . sum_f rho_f (x_w - x_f) W_wf
    /// ```
    ///
    /// one row per wet wall particle (dry ones: `p = 0`), solved together
    /// with the fluid rows. Eq. (27) already holds gravity (the Neumann
    /// condition `dp/dn = rho g . n`), so in the divergence of the fluid rows
    /// a wall pair sees the relative velocity `u*_f - dt g - v_w`: a fluid
    /// at rest gives no wall source (the gravity part would otherwise count
    /// twice), while fluid moving into the wall still does. Smooth wall pressures;
    /// the system is not symmetric (sparse LU; CG is refused). Walls at rest
    /// only (the formula needs the wall acceleration otherwise), and the
    /// fluid needs a free surface (an enclosed fluid with these Neumann
    /// walls is singular).
    Extrapolated,
}

/// The Dirichlet value of the projection's free-surface particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SurfacePressure {
    /// `p = 0` at every free-surface particle (Lee et al. 2008). The
    /// outermost particles sit about half a spacing inside the surface, so
    /// the whole column reads low by the pressure of that half layer,
    /// `rho g dx / 2` in still water. The default.
    Zero,
    /// `p = 0` half a particle spacing outside each free-surface particle,
    /// along its outward normal: the particle takes
    ///
    /// ```text
    /// p_s,i = -(dx_i / 2) n_i . <grad p>_i,   n_i = -sum_j V_j grad W_ij / |...|
    /// ```
    ///
    /// with `dx_i = (m_i / rho0)^(1/D)` and `<grad p>_i = L_i sum_j V_j
    /// (p_j - p_i) grad W_ij` the gradient with the Bonet & Lok (1999)
    /// correction `L_i = (sum_j V_j (r_j - r_i) (x) grad W_ij)^-1`, exact
    /// for a linear field also where the support is cut. The gradient is
    /// that of a first solve with `p = 0` at the surface; the values
    /// `p_s` then enter the right-hand side of a second solve of the same
    /// system (the Cholesky or LU factor is reused; CG starts from the
    /// first solution). In a column at rest the
    /// first solve's field is the hydrostatic one shifted by the half
    /// layer, whose gradient is exact, so the second is hydrostatic.
    /// `p_s` is clamped to `[0, max_j p_j]` over the particle's
    /// neighbours, and is 0 where `L_i` is near singular (fewer neighbours
    /// than span the dimensions) or the support is not cut (no normal).
    ///
    /// Not the default: it removes the half layer's offset where the
    /// kernel's discrete balance is itself exact (the quintic spline at
    /// h = dx, as in the validation report's still-tank rows for each
    /// scheme), but with the cubic spline at h = 1.3 dx, whose discrete
    /// balance sits about 1 % below the hydrostatic pressure, a column
    /// started at the exact level is not in that balance and rearranges
    /// sooner. With `isph_projection` the particles apply `p_s`
    /// themselves; `iisph` starts its surface particles at its clamp's 0
    /// and `dfsph` takes it in its cold start only.
    Extrapolated,
}

/// Counters of the projections so far.
#[derive(Debug, Clone, Copy, Default)]
pub struct ProjectionStats {
    /// Number of solves.
    pub solves: u64,
    /// Seconds spent assembling and solving.
    pub seconds: f64,
    /// Unknowns of the last solve.
    pub unknowns: usize,
    /// Free-surface particles of the last solve.
    pub free_surface: usize,
    /// Relative residual of the last solve.
    pub residual: f64,
    /// CG or Jacobi iterations of the last solve (0 for Cholesky).
    pub iterations: usize,
    /// Implicit solves that stopped on a stall (the mean density error fell
    /// by less than 1 % over 50 iterations) short of the tolerances.
    pub stalled: u64,
}

/// The incompressible pressure projection of Cummins & Rudman (1999), J.
/// Comput. Phys. 152:584, and Shao & Lo (2003), Adv. Water Resour. 26:787
/// (registered as `isph_projection`; [`crate::Iisph`] also runs one for its
/// initial guess and for enclosed fluids).
///
/// Each step the solver predicts the velocity without pressure,
/// `u* = v + dt a*` (viscosity, gravity, wall forces), and this model solves
/// the pressure Poisson equation
///
/// ```text
/// div( grad p / rho )_i = div(u*)_i / dt + gamma (rho0 - rho*_i) / (rho0 dt^2)
/// ```
///
/// with the SPH Laplacian of Shao & Lo (2003, eq. 13; Cummins & Rudman's
/// form with `8 / (rho_i + rho_j)^2 = 1 / rho_ij^2` of the pair-mean density)
///
/// ```text
/// div( grad p / rho )_i = sum_j m_ij 8 / (rho_i + rho_j)^2 (p_i - p_j) r_ij . grad W_ij / (|r_ij|^2 + 0.01 h^2)
/// ```
///
/// (`m_ij` the pair-mean mass, so the matrix is symmetric) and the
/// divergence `div(u*)_i = -(1/rho_i) sum_j m_j (u*_i - u*_j) . grad W_ij`,
/// where `u*` includes the drift's shift `du` of the fluid (XSPH,
/// shifting; [`PressureContext::shift`]), so that the velocity that moves
/// the particles is the one made divergence-free.
/// The fluid is incompressible: the solver keeps every density at `rho0`
/// (none is integrated), and `rho*_i = rho0 S_i / S_i^0` measures the
/// compression of *interior* particles (no free-surface particle in their
/// support, so the kernel sum is not cut by the surface), with
/// `S_i = sum_j m_j W_ij` (self included) and `S_i^0` the particle's own
/// `S` in the first projection that saw it interior (the mean of the first
/// solve's for particles that become interior later): relative to the
/// start, so that neither the lattice's kernel sum nor gaps next to the
/// walls read as compression. The source combines the divergence-free condition
/// (Cummins & Rudman) with a weak density-invariant term on interior
/// particles (Shao & Lo; `gamma`, default 0.05), which pulls a compressed or
/// dilated particle arrangement back over long runs.
///
/// Within a kernel support of the free surface (the *band*: not free, yet
/// a free-surface particle in the support) the kernel sum is cut by the
/// surface and measures nothing, so the divergence-free condition alone
/// would leave the band's spacing free to drift: in a still tank the top
/// rows rise off the column, a fraction of a spacing in a few seconds.
/// With `surface_band = c > 0` (the registered scheme's default 0.01) a
/// band particle carries instead a continuity ratio `r_i = rho_i / rho0`,
///
/// ```text
/// r_i <- clamp( r_i (1 - dt tr(G_i L_i)), 1 - c, 1 + c ),
/// G_i = sum_j V_j (v_j - v_i) (x) grad W_ij,   L_i = ( sum_j V_j (x_j - x_i) (x) grad W_ij )^-1
/// ```
///
/// over its fluid neighbours, `v` the velocity that moves the particles
/// (the step's state plus the drift's shift): the velocity divergence
/// with the Bonet & Lok (1999) correction, exact for a linear field also
/// where the surface or a wall cuts the support (without it, the strain
/// of a collapsing column reads as dilation; with the walls' pairs in
/// it, fluid sliding down a wall at rest does). The ratio starts at the
/// particle's measured one where it leaves the interior, and at 1 where
/// it leaves the surface; it is not advanced where `L_i` is near singular
/// (its Frobenius norm above 10). It enters the source as the interior's
/// does, `gamma (1 - r_i) / dt^2`. The bound `c` keeps the accumulated
/// error of the discrete divergence in a violent flow (a dam break's
/// front) from turning into large tensile pressures. The band's ratios are
/// carried across a checkpoint. `rho*` (or `rho0`
/// where it is not measured) is what [`EquationOfState::measured_density`]
/// returns and the solver reports and guards. The solver then applies the
/// pressure force, which makes the velocity (nearly) divergence free.
///
/// Free surface: a fluid particle whose divergence of position
/// `div(r)_i = -sum_j (m_j/rho_j) r_ij . grad W_ij` is below
/// `surface_threshold * D` (default 0.75 D: 1.5 in 2D, as Lee et al. 2008,
/// J. Comput. Phys. 227:8417) gets `p = 0` (Dirichlet), or the value
/// that puts `p = 0` half a spacing outside it ([`SurfacePressure`]). Walls (see
/// [`WallPressure`]): by default fixed wall layers are unknowns of the same
/// equation (their own velocity in the divergence), so they push the fluid
/// back through the pressure force; or they take the fluid pressure
/// extrapolated to them (Adami et al. 2012), solved together with it;
/// mirror ghosts take their source particle's pressure (the column of the
/// source) plus their offset ([`PressureContext::mirror_offset`]: the
/// hydrostatic image, so that the wall's normal pressure gradient is
/// `rho g . n`, not 0), which the right-hand side carries; Lennard-Jones walls add no unknowns and push by their force.
/// A fluid region without any free surface (enclosed) has a pure Neumann
/// problem: the mean of its sources is removed (they must sum to zero for a
/// solution to exist; wall motion and discretisation leave a remainder),
/// then the level is fixed at one particle and the zero-mean level taken.
///
/// `sound_speed` returns the reference speed `v_ref` (the largest expected
/// flow speed) and the artificial viscosity takes `10 v_ref` (see
/// `incompressible_eos_methods`).
#[derive(Debug, Clone)]
pub struct Projection {
    pub(crate) rho0: f64,
    pub(crate) v_ref: f64,
    /// Weight of the density-invariant source term.
    pub density_relaxation: f64,
    /// Free-surface threshold on div(r), as a fraction of D.
    pub surface_threshold: f64,
    /// The linear solver.
    pub solver: PressureSolver,
    /// Wall pressure treatment.
    pub walls: WallPressure,
    /// The free-surface particles' pressure.
    pub surface: SurfacePressure,
    /// Bound `c` of the free-surface band's density-invariant term (0:
    /// off, the divergence alone there): see [`Projection`].
    pub surface_band: f64,
    /// Velocity CFL number `C` of the time step `C h / |v|max` when it is
    /// the scheme itself (`isph_projection`'s `cfl`); 0, the default: the
    /// reference-speed rule `0.25 h / (v_ref + |v|max)` (at 0.3 the
    /// swallowing case's moving walls compress the bolus past the
    /// density guard).
    pub cfl: f64,
    stats: ProjectionStats,
    last_p: Vec<f64>,
    unknown_of: Vec<usize>,
    equations: Equations,
    rhs: Vec<f64>,
    measured: Vec<f64>,
    reference: DensityReference,
    /// Elimination order of the unknowns (see [`crate::ordering`]): the
    /// forward permutation, its inverse, and scratch.
    forward: Vec<usize>,
    inverse: Vec<usize>,
    points: Vec<[f64; 3]>,
    /// Values of the Cholesky factor (reused).
    factor: Vec<f64>,
    /// The rows of the step's equations before assembly (reused).
    assembly: RowBuffers,
    /// Each row's free-surface value of [`SurfacePressure::Extrapolated`]
    /// (0 off the surface), and the second solve's right-hand side.
    surface_p: Vec<f64>,
    surface_rhs: Vec<f64>,
    /// CG's solution and work vectors (reused).
    cg_x: Vec<f64>,
    cg_scratch: CgScratch,
    /// Each fluid particle's continuity ratio `rho / rho0` in the
    /// free-surface band ([`Self::surface_band`]; its measured ratio
    /// elsewhere, 1 on the surface). Empty while the band term is off.
    band: Vec<f64>,
}

/// Each unknown's row of the pressure equations as computed, before
/// [`Equations::push_row`] sorts it: the row of unknown `k` (particle
/// `of[k]`) has diagonal and right-hand side `db[k]` and its off-diagonal
/// entries at `entries[slot[k]..slot[k] + count[k]]`, its slot holding one
/// entry per neighbour and one for the diagonal. Kept between steps, so
/// that the rows are computed in parallel without a buffer per row.
#[derive(Debug, Clone, Default)]
struct RowBuffers {
    of: Vec<usize>,
    slot: Vec<usize>,
    count: Vec<usize>,
    db: Vec<(f64, f64)>,
    entries: Vec<(usize, f64)>,
    band_new: Vec<f64>,
}

/// A raw pointer to [`RowBuffers::entries`], written at disjoint slots by
/// the rows' parallel tasks.
struct EntryOut(*mut (usize, f64));
// SAFETY: each task writes only its own row's slot `slot[k]..slot[k + 1]`,
// and the slots of different rows do not overlap.
unsafe impl Sync for EntryOut {}
unsafe impl Send for EntryOut {}

/// The projection's parameters (also those of the implicit scheme's
/// initial guess).
pub(crate) const PROJECTION_PARAMS: [ParamSpec; 5] = [
    ParamSpec::number(
        "surface_threshold",
        "1",
        "free surface where div r < threshold D; 0 declares the fluid enclosed",
        0.75,
        0.0,
        1.0,
    ),
    ParamSpec::choice(
        "solver",
        "linear solver of the projection: sparse Cholesky (faer) or Jacobi-preconditioned CG",
        "cholesky",
        &["cholesky", "cg"],
    ),
    ParamSpec::choice(
        "walls",
        "wall pressure: wall particles as unknowns, or extrapolated from the fluid (Adami 2012; cholesky only)",
        "unknowns",
        &["unknowns", "extrapolated"],
    ),
    ParamSpec::number("density_relaxation", "1", "density-invariant weight gamma", 0.05, 0.0, 10.0),
    ParamSpec::choice(
        "surface_pressure",
        "free-surface particles' pressure: 0, or 0 extrapolated half a spacing outside them (a second solve)",
        "zero",
        &["zero", "extrapolated"],
    ),
];

/// The bound of `isph_projection`'s band term (see [`Projection`]).
const SURFACE_BAND_PARAM: ParamSpec = ParamSpec::number(
    "surface_band",
    "1",
    "density-invariant term within a support of the free surface: bound c of its continuity ratio, 1 +- c (0: off)",
    0.01,
    0.0,
    0.1,
);

/// The velocity CFL number of `iisph` and `isph_projection` (0: the
/// reference-speed step).
pub(crate) const CFL_PARAM: ParamSpec = ParamSpec::number(
    "cfl",
    "1",
    "velocity CFL number C of dt = C h / |v|max (0: 0.25 h / (v_ref + |v|max))",
    0.0,
    0.0,
    1.0,
);

impl Registered for Projection {
    const SPEC: MethodSpec = MethodSpec {
        name: "isph_projection",
        description:
            "ISPH pressure projection, Cummins & Rudman (1999) / Shao & Lo (2003): SPH Laplacian solved with faer",
        params: &[
            PROJECTION_PARAMS[0],
            PROJECTION_PARAMS[1],
            PROJECTION_PARAMS[2],
            PROJECTION_PARAMS[3],
            PROJECTION_PARAMS[4],
            SURFACE_BAND_PARAM,
            CFL_PARAM,
        ],
    };
}

impl Projection {
    /// The projection for rest density `rho0` and reference speed `v_ref`,
    /// with its defaults: Cholesky, wall unknowns, `gamma = 0.05`, surface
    /// threshold 0.75, `p = 0` at the free surface.
    pub fn new(rho0: f64, v_ref: f64) -> Result<Self> {
        require_positive("rho0", rho0)?;
        require_positive("v_ref", v_ref)?;
        Ok(Self {
            rho0,
            v_ref,
            density_relaxation: 0.05,
            surface_threshold: 0.75,
            solver: PressureSolver::Cholesky,
            walls: WallPressure::Unknowns,
            surface: SurfacePressure::Zero,
            cfl: 0.0,
            stats: ProjectionStats::default(),
            last_p: Vec::new(),
            unknown_of: Vec::new(),
            equations: Equations::default(),
            rhs: Vec::new(),
            measured: Vec::new(),
            reference: DensityReference::default(),
            forward: Vec::new(),
            inverse: Vec::new(),
            points: Vec::new(),
            factor: Vec::new(),
            assembly: RowBuffers::default(),
            surface_p: Vec::new(),
            surface_rhs: Vec::new(),
            cg_x: Vec::new(),
            cg_scratch: CgScratch::default(),
            band: Vec::new(),
            surface_band: 0.0,
        })
    }

    /// The projection of checked scene parameters `p` (those of
    /// [`PROJECTION_PARAMS`], also part of `iisph`'s).
    pub(crate) fn from_params(p: &ParamValues, ctx: &EosContext) -> Result<Self> {
        let mut proj = Self::new(ctx.rho0, ctx.c0 / 10.0)?;
        if p.name("solver") == "cg" {
            proj = proj
                .with_solver(PressureSolver::ConjugateGradient { tolerance: 1e-8, max_iterations: 5000 })?;
        }
        if p.name("walls") == "extrapolated" {
            proj = proj
                .with_walls(WallPressure::Extrapolated)
                .map_err(|e| SphError::invalid("methods.eos.walls", "\"extrapolated\"", format!("{e}")))?;
        }
        proj = proj.with_density_relaxation(p.number("density_relaxation"))?;
        proj.surface_threshold = p.number("surface_threshold");
        if p.name("surface_pressure") == "extrapolated" {
            proj.surface = SurfacePressure::Extrapolated;
        }
        Ok(proj)
    }

    /// Registry constructor (the reference speed is `c0 / 10`, the case's
    /// flow-speed scale).
    pub(crate) fn build(p: &ParamValues, ctx: &EosContext) -> Result<AnyEos> {
        let mut proj = Self::from_params(p, ctx)?.with_surface_band(p.number("surface_band"))?;
        proj.cfl = p.number("cfl");
        Ok(AnyEos::Projection(Box::new(proj)))
    }

    /// The same projection with another linear solver.
    pub fn with_solver(mut self, solver: PressureSolver) -> Result<Self> {
        if let PressureSolver::ConjugateGradient { tolerance, max_iterations } = solver {
            require_positive("isph tolerance", tolerance)?;
            if max_iterations == 0 {
                return Err(SphError::invalid("isph max_iterations", 0, "must be > 0"));
            }
        }
        check_solver_walls(solver, self.walls)?;
        self.solver = solver;
        Ok(self)
    }

    /// The same projection with another wall-pressure treatment.
    /// [`WallPressure::Extrapolated`] with the conjugate-gradient solver is
    /// refused (the system is not symmetric).
    pub fn with_walls(mut self, walls: WallPressure) -> Result<Self> {
        check_solver_walls(self.solver, walls)?;
        self.walls = walls;
        Ok(self)
    }

    /// The same projection with another free-surface value.
    pub fn with_surface(mut self, surface: SurfacePressure) -> Self {
        self.surface = surface;
        self
    }

    /// The same projection with the free-surface band's term bounded by
    /// `c` (0 to 1; 0: off), see [`Projection`].
    pub fn with_surface_band(mut self, c: f64) -> Result<Self> {
        require_non_negative("surface_band", c)?;
        if c >= 1.0 {
            return Err(SphError::invalid("surface_band", c, "must be below 1 (a ratio bound 1 +- c)"));
        }
        self.surface_band = c;
        Ok(self)
    }

    /// The same projection with density-relaxation weight `gamma` (>= 0).
    pub fn with_density_relaxation(mut self, gamma: f64) -> Result<Self> {
        require_non_negative("density_relaxation", gamma)?;
        self.density_relaxation = gamma;
        Ok(self)
    }

    /// Counters of the solves so far.
    pub fn stats(&self) -> ProjectionStats {
        self.stats
    }

    /// What a scheme that owns this projection carries across a
    /// checkpoint: the scheme's own values, then what the projection
    /// carries ([`EquationOfState::carried`]: CG's start), then the count
    /// of the scheme's own values. [`split_carried`] takes it apart.
    pub(crate) fn carry_with(&self, own: &[f64]) -> Vec<f64> {
        let mut c = own.to_vec();
        c.extend(self.carried());
        c.push(own.len() as f64);
        c
    }

    /// The pressure of the last solve (rows of its neighbour list).
    pub(crate) fn last_pressure(&self) -> &[f64] {
        &self.last_p
    }

    /// The density the last solve measured (see
    /// [`EquationOfState::measured_density`]).
    pub(crate) fn measured(&self) -> &[f64] {
        &self.measured
    }

    /// The projection, given this step's free-surface flags and measured
    /// densities (`DensityReference::measure`; the implicit scheme has
    /// them already), of the predicted velocity plus `shift`, the drift's
    /// correction of the fluid rows (see [`PressureContext::shift`];
    /// empty for the velocity alone).
    pub(crate) fn project_measured<const D: usize>(
        &mut self,
        ctx: &PressureContext<'_, D>,
        p: &mut [f64],
        free: &mut [bool],
        measured: &[f64],
        shift: &[Vector<D>],
    ) -> Result<()> {
        let start = Instant::now();
        let u = predicted_velocity(ctx)?;
        let v = ctx.velocity;
        let nl = ctx.geom.neighbours;
        let rows = nl.rows();
        let nf = ctx.n_fluid;
        let h = ctx.geom.h;
        let dt = ctx.dt;
        let (pos, mass, rho, domain) = (ctx.geom.pos, ctx.mass, ctx.rho, ctx.geom.domain);
        let extrapolated = self.walls == WallPressure::Extrapolated;
        if extrapolated {
            for i in nf..rows {
                if ctx.kind[i] != ParticleKind::Wall {
                    continue;
                }
                if u[i].norm_squared() > 0.0 {
                    return Err(SphError::SolverFailed {
                        step: ctx.step,
                        reason: format!(
                            "extrapolated wall pressure needs walls at rest; wall particle {} moves",
                            i - nf
                        ),
                        residual: f64::NAN,
                    });
                }
                // dry: no fluid in its support (so none sees it)
                if !nl.neighbours(i).iter().any(|&j| (j as usize) < nf) {
                    free[i] = true;
                }
            }
        }
        self.unknown_of.clear();
        let mut n_unknowns = 0usize;
        for &f in free.iter() {
            self.unknown_of.push(if f { usize::MAX } else { n_unknowns });
            if !f {
                n_unknowns += 1;
            }
        }
        let n_free = (0..nf.min(rows)).filter(|&i| free[i]).count();
        if extrapolated && n_free == 0 && nf > 0 {
            return Err(SphError::SolverFailed {
                step: ctx.step,
                reason: "extrapolated wall pressure needs a free surface (enclosed fluid: use wall unknowns)"
                    .into(),
                residual: f64::NAN,
            });
        }
        // enclosed fluid (no free surface): the equation fixes p only up to
        // a constant; handled after assembly
        let enclosed = n_free == 0 && n_unknowns > 1;
        // 2. matrix and right-hand side
        let eta2 = 0.01 * h * h;
        let gamma = self.density_relaxation;
        let rho0 = self.rho0;
        let unknown_of = &self.unknown_of;
        let measured_ref = measured;
        // each unknown's row into its slot (room for one entry per
        // neighbour and the diagonal)
        let asm = &mut self.assembly;
        // every per-unknown buffer has room for all rows, and the entries
        // a quarter more than the step needs: none grows from step to step
        asm.of.clear();
        reserve_with_room(&mut asm.of, rows);
        asm.of.extend((0..rows).filter(|&i| unknown_of[i] != usize::MAX));
        asm.slot.clear();
        reserve_with_room(&mut asm.slot, rows + 1);
        asm.slot.push(0);
        let mut room = 0;
        for &i in &asm.of {
            room += nl.neighbours(i).len() + 1;
            asm.slot.push(room);
        }
        resize_with_room(&mut asm.entries, room, (0, 0.0));
        reserve_with_room(&mut asm.count, rows);
        asm.count.resize(asm.of.len(), 0);
        reserve_with_room(&mut asm.db, rows);
        asm.db.resize(asm.of.len(), (0.0, 0.0));
        asm.band_new.clear();
        reserve_with_room(&mut asm.band_new, rows);
        asm.band_new.resize(asm.of.len(), f64::NAN);
        let band_bound = self.surface_band;
        let band_on = band_bound > 0.0;
        if band_on && self.band.len() != nf {
            self.band.clear();
            self.band.resize(nf, 1.0);
        }
        let band = &self.band;
        let out = EntryOut(asm.entries.as_mut_ptr());
        let (out, slot) = (&out, &asm.slot);
        (&mut asm.db[..], &mut asm.count[..], &mut asm.band_new[..])
            .into_par_iter()
            .zip(&asm.of[..])
            .enumerate()
            .for_each(|(k, ((db, count, band_new), &i))| {
                let base = slot[k];
                let mut n = 0;
                let mut put = |c: usize, v: f64| {
                    // SAFETY: `base + n` lies in row k's slot (at most one
                    // entry per neighbour), which only this task writes
                    // (see `EntryOut`), inside `entries` (sized to the
                    // slots above)
                    unsafe { *out.0.add(base + n) = (c, v) };
                    n += 1;
                };
                if extrapolated && i >= nf && ctx.kind[i] == ParticleKind::Wall {
                    // Adami et al. (2012) eq. (27), a row of the system
                    let (sw, b) = adami_wall_sums(ctx, i, |j, w| {
                        if unknown_of[j] != usize::MAX {
                            put(unknown_of[j], -w);
                        }
                    });
                    (*db, *count) = ((sw, b), n);
                    return;
                }
                let (mut diag, mut div, mut lift) = (0.0, 0.0, 0.0);
                let in_band = band_on && i < nf && !measured_ref[i].is_finite();
                let (mut m_band, mut g_band) = (SMatrix::<f64, D, D>::zeros(), SMatrix::<f64, D, D>::zeros());
                let du = |k: usize| if k < nf && k < shift.len() { shift[k] } else { Vector::<D>::zeros() };
                let du_i = du(i);
                for (&j, &fac) in nl.neighbours(i).iter().zip(nl.grad_factors(i)) {
                    let j = j as usize;
                    let d = domain.min_image(pos[i] - pos[j]);
                    let r2 = d.norm_squared();
                    if extrapolated && j >= nf {
                        div += mass[j] * (u[i] + du_i - ctx.gravity * dt - u[j]).dot(&d) * fac;
                    } else {
                        div += mass[j] * (u[i] + du_i - u[j] - du(j)).dot(&d) * fac;
                    }
                    if in_band && j < nf {
                        let vol = mass[j] / rho[j];
                        m_band -= (vol * fac) * d * d.transpose();
                        g_band += (vol * fac) * (v[j] + du(j) - v[i] - du_i) * d.transpose();
                    }
                    let Some(col) = column(ctx, j) else { continue };
                    // a mirror's pressure `p_col + offset`: the offset's
                    // part of `a (p_i - p_j)` is known
                    let offset = ctx.mirror_offset(j);
                    if col == i && offset == 0.0 {
                        continue; // a particle's own mirror: no pressure difference
                    }
                    let a = laplacian_weight(mass[i] + mass[j], rho[i] + rho[j], r2, fac, eta2);
                    lift += a * offset;
                    if col == i {
                        continue;
                    }
                    diag += a;
                    if unknown_of[col] != usize::MAX {
                        put(unknown_of[col], -a);
                    }
                }
                let div = -div / rho[i];
                // density invariance where the summation density is a
                // measure of compression (interior fluid); elsewhere the
                // divergence alone
                let rs = measured_ref[i];
                let relax = if rs.is_finite() {
                    gamma * (rho0 - rs) / (rho0 * dt * dt)
                } else if in_band {
                    // near-surface band: the continuity ratio, advanced by
                    // the divergence of the velocity that moves the particles
                    match corrected_divergence(&m_band, &g_band) {
                        Some(div_v) => {
                            let r = (band[i] * (1.0 - dt * div_v)).clamp(1.0 - band_bound, 1.0 + band_bound);
                            *band_new = r;
                            gamma * (1.0 - r) / (dt * dt)
                        }
                        None => 0.0,
                    }
                } else {
                    0.0
                };
                let source = div / dt + relax;
                let b = if lift != 0.0 { lift - source } else { -source };
                (*db, *count) = ((diag, b), n);
            });
        if band_on {
            for (k, &i) in asm.of.iter().enumerate() {
                if i < nf && asm.band_new[k].is_finite() {
                    self.band[i] = asm.band_new[k];
                }
            }
            for i in 0..nf.min(rows) {
                if free[i] {
                    self.band[i] = 1.0;
                } else if measured[i].is_finite() {
                    self.band[i] = measured[i] / rho0;
                }
            }
        }
        // the first row assembled (1 where the enclosed fluid's first
        // unknown is pinned)
        let mut first = 0;
        if enclosed {
            // Pure Neumann problem: the rows sum to zero, so a solution exists
            // only if the sources do. Their sum is the discrete net volume
            // change (wall motion, discretisation error), which a pinned
            // level alone would pile up next to the pinned particle: spread
            // it over the fluid rows in proportion to their diagonals (any
            // split with the same sum makes the system compatible; a share
            // per row would give a wall particle with one neighbour at the
            // kernel's edge, diagonal ~1e-5 of the others', a pressure of
            // share / diagonal, hundreds of MPa), then fix the level at the
            // first unknown (p = 0 there; the fluid's zero-mean level is
            // taken after the solve).
            let fluid_row = |k: usize| asm.of[k] < nf && ctx.kind[asm.of[k]] == ParticleKind::Fluid;
            let total: f64 = asm.db.iter().map(|r| r.1).sum();
            let weight: f64 =
                asm.db.iter().enumerate().filter(|&(k, r)| fluid_row(k) && r.0 > 0.0).map(|(_, r)| r.0).sum();
            if weight > 0.0 {
                for k in 0..asm.db.len() {
                    let r = &mut asm.db[k];
                    if fluid_row(k) && r.0 > 0.0 {
                        r.1 -= total * r.0 / weight;
                    }
                }
            }
            first = 1;
            for k in first..asm.of.len() {
                let row = &mut asm.entries[asm.slot[k]..asm.slot[k] + asm.count[k]];
                let mut kept = 0;
                for e in 0..row.len() {
                    if row[e].0 != 0 {
                        row[kept] = (row[e].0 - 1, row[e].1);
                        kept += 1;
                    }
                }
                asm.count[k] = kept;
            }
            let pinned = self.unknown_of.iter().position(|&k| k == 0);
            self.unknown_of.iter_mut().for_each(|k| {
                if *k != usize::MAX {
                    *k = k.wrapping_sub(1);
                }
            });
            if let Some(i) = pinned {
                self.unknown_of[i] = usize::MAX;
            }
            n_unknowns -= 1;
        }
        let unknown_of = &self.unknown_of;
        self.equations.clear();
        self.equations.reserve(rows, room);
        self.rhs.clear();
        reserve_with_room(&mut self.rhs, rows);
        for (k, row) in (first..asm.of.len()).enumerate() {
            let (diag, b) = asm.db[row];
            if !(diag.is_finite() && b.is_finite()) {
                return Err(SphError::SolverFailed {
                    step: ctx.step,
                    reason: format!("non-finite pressure equation for unknown {k}"),
                    residual: f64::NAN,
                });
            }
            // an unknown without neighbours: p = 0
            let diag = if diag > 0.0 { diag } else { 1.0 };
            let (start, n) = (asm.slot[row], asm.count[row]);
            asm.entries[start + n] = (k, diag);
            self.equations.push_row(&mut asm.entries[start..start + n + 1]);
            self.rhs.push(b);
        }
        // 3. solve (twice with extrapolated surface values: the second
        // with the first's surface values in its right-hand side)
        let surface = SurfaceSolve {
            on: self.surface == SurfacePressure::Extrapolated && n_free > 0 && !enclosed,
            extrapolated,
            of: &self.assembly.of,
            eta2,
            rho0,
        };
        let mut resolved = false;
        let x = if n_unknowns == 0 {
            Vec::new()
        } else {
            // the rows as faer's columns: the matrix itself where it is
            // symmetric (wall unknowns), its transpose with extrapolated walls
            let eq = &self.equations;
            let a = SparseColMatRef::<usize, f64>::new(
                SymbolicSparseColMatRef::new_checked(n_unknowns, n_unknowns, &eq.ptr, None, &eq.col),
                &eq.val,
            );
            match self.solver {
                PressureSolver::Cholesky if extrapolated => {
                    let lu = a.sp_lu().map_err(|e| SphError::SolverFailed {
                        step: ctx.step,
                        reason: format!("LU factorisation failed: {e:?} (singular pressure system)"),
                        residual: f64::NAN,
                    })?;
                    // `a` is the transpose of the unsymmetric system
                    let solve = |rhs: &[f64]| {
                        let mut b = Mat::<f64>::from_fn(n_unknowns, 1, |i, _| rhs[i]);
                        lu.solve_transpose_in_place(b.as_mut());
                        (0..n_unknowns).map(|i| b[(i, 0)]).collect::<Vec<f64>>()
                    };
                    self.stats.iterations = 0;
                    let (x, twice) = surface.solve(
                        ctx,
                        solve,
                        &self.unknown_of,
                        free,
                        &self.rhs,
                        &mut self.surface_p,
                        &mut self.surface_rhs,
                    );
                    resolved = twice;
                    x
                }
                PressureSolver::Cholesky => {
                    let failed = |e: String| SphError::SolverFailed {
                        step: ctx.step,
                        reason: format!("Cholesky factorisation failed: {e} (singular pressure system)"),
                        residual: f64::NAN,
                    };
                    let ordering = if domain.any_periodic() {
                        SymmetricOrdering::Amd
                    } else {
                        order_unknowns(
                            pos,
                            unknown_of,
                            &self.equations,
                            &mut self.points,
                            &mut self.forward,
                            &mut self.inverse,
                        );
                        SymmetricOrdering::Custom(PermRef::<usize>::new_checked(
                            &self.forward,
                            &self.inverse,
                            n_unknowns,
                        ))
                    };
                    let symbolic =
                        factorize_symbolic_cholesky(a.symbolic(), Side::Lower, ordering, Default::default())
                            .map_err(|e| failed(format!("{e:?}")))?;
                    let par = faer::get_global_parallelism();
                    self.factor.clear();
                    self.factor.resize(symbolic.len_val(), 0.0);
                    let mut stack = MemBuffer::new(
                        symbolic
                            .factorize_numeric_llt_scratch::<f64>(par, Default::default())
                            .or(symbolic.solve_in_place_scratch::<f64>(1, par)),
                    );
                    let llt = symbolic
                        .factorize_numeric_llt(
                            &mut self.factor,
                            a.as_ref(),
                            Side::Lower,
                            Default::default(),
                            par,
                            MemStack::new(&mut stack),
                            Default::default(),
                        )
                        .map_err(|e| failed(format!("{e:?}")))?;
                    let solve = |rhs: &[f64]| {
                        let mut b = Mat::<f64>::from_fn(n_unknowns, 1, |i, _| rhs[i]);
                        llt.solve_in_place_with_conj(Conj::No, b.as_mut(), par, MemStack::new(&mut stack));
                        (0..n_unknowns).map(|i| b[(i, 0)]).collect::<Vec<f64>>()
                    };
                    self.stats.iterations = 0;
                    let (x, twice) = surface.solve(
                        ctx,
                        solve,
                        &self.unknown_of,
                        free,
                        &self.rhs,
                        &mut self.surface_p,
                        &mut self.surface_rhs,
                    );
                    resolved = twice;
                    x
                }
                PressureSolver::ConjugateGradient { tolerance, max_iterations } => {
                    // the solution vector is kept between solves
                    let mut x = std::mem::take(&mut self.cg_x);
                    x.clear();
                    reserve_with_room(&mut x, rows);
                    x.resize(n_unknowns, 0.0);
                    if self.last_p.len() == rows {
                        for i in 0..rows {
                            if unknown_of[i] != usize::MAX {
                                x[unknown_of[i]] = self.last_p[i];
                            }
                        }
                    }
                    let scratch = &mut self.cg_scratch;
                    let (mut it, mut res) =
                        jacobi_cg(&self.equations, &self.rhs, &mut x, tolerance, max_iterations, scratch);
                    if res <= tolerance
                        && surface.prepare(
                            ctx,
                            &self.unknown_of,
                            free,
                            &x,
                            &self.rhs,
                            &mut self.surface_p,
                            &mut self.surface_rhs,
                        )
                    {
                        resolved = true;
                        let first = it;
                        (it, res) = jacobi_cg(
                            &self.equations,
                            &self.surface_rhs,
                            &mut x,
                            tolerance,
                            max_iterations,
                            &mut self.cg_scratch,
                        );
                        it += first;
                    }
                    self.stats.iterations = it;
                    if res.is_nan() || res > tolerance {
                        return Err(SphError::SolverFailed {
                            step: ctx.step,
                            reason: format!("conjugate gradients did not converge in {it} iterations"),
                            residual: res,
                        });
                    }
                    x
                }
            }
        };
        if resolved {
            std::mem::swap(&mut self.rhs, &mut self.surface_rhs);
        }
        let residual = self.equations.relative_residual(&self.rhs, &x);
        if !residual.is_finite() || residual > 1e-4 {
            return Err(SphError::SolverFailed {
                step: ctx.step,
                reason: "pressure solve inaccurate".into(),
                residual,
            });
        }
        for i in 0..rows {
            p[i] = match unknown_of[i] {
                usize::MAX if resolved => self.surface_p[i],
                usize::MAX => 0.0,
                k => x[k],
            };
        }
        // CG's next solution vector (a factorisation's is its own each step)
        self.cg_x = x;
        if n_free == 0 && nf.min(rows) > 0 {
            // enclosed: the level is arbitrary; take the one with a zero
            // fluid mean (the walls' unknowns left out: their few weakly
            // coupled rows would set it), since a uniform offset only adds
            // the symmetric force's zeroth-order error
            let n = nf.min(rows);
            let mean = p[..n].iter().sum::<f64>() / n as f64;
            p[..rows].iter_mut().for_each(|v| *v -= mean);
        }
        self.last_p.clear();
        self.last_p.extend_from_slice(&p[..rows]);
        self.measured.clear();
        self.measured.extend(measured.iter().map(|&r| if r.is_finite() { r } else { rho0 }));
        self.stats.solves += 1;
        self.stats.unknowns = n_unknowns;
        self.stats.free_surface = n_free;
        self.stats.residual = residual;
        self.stats.seconds += start.elapsed().as_secs_f64();
        Ok(())
    }
}

/// The pair weight `a_ij` of the projection's Laplacian (the matrix entry
/// is `-a_ij`, the diagonal `sum_j a_ij`), from the pair's summed masses
/// and densities, `|r_ij|^2` and the kernel's `grad W_ij = fac r_ij`.
#[inline]
fn laplacian_weight(mass_sum: f64, rho_sum: f64, r2: f64, fac: f64, eta2: f64) -> f64 {
    -0.5 * mass_sum * 8.0 / (rho_sum * rho_sum) * r2 * fac / (r2 + eta2)
}

/// What the second solve of [`SurfacePressure::Extrapolated`] needs from
/// the assembly: whether it runs, the wall treatment, the assembled rows'
/// particles, the Laplacian's `eta^2` and `rho0`.
struct SurfaceSolve<'a> {
    on: bool,
    extrapolated: bool,
    of: &'a [usize],
    eta2: f64,
    rho0: f64,
}

impl SurfaceSolve<'_> {
    /// `solve(rhs)`, then, where [`Self::prepare`] gives the free-surface
    /// particles values, `solve` again on the right-hand side with them
    /// (`surface_rhs`); true when it solved twice.
    #[allow(clippy::too_many_arguments)]
    fn solve<const D: usize>(
        &self,
        ctx: &PressureContext<'_, D>,
        mut solve: impl FnMut(&[f64]) -> Vec<f64>,
        unknown_of: &[usize],
        free: &[bool],
        rhs: &[f64],
        surface_p: &mut Vec<f64>,
        surface_rhs: &mut Vec<f64>,
    ) -> (Vec<f64>, bool) {
        let x = solve(rhs);
        if self.prepare(ctx, unknown_of, free, &x, rhs, surface_p, surface_rhs) {
            (solve(surface_rhs), true)
        } else {
            (x, false)
        }
    }

    /// From the first solution `x` (unknowns; `p = 0` at the surface), each
    /// free-surface fluid particle's value `p_s` (see
    /// [`SurfacePressure::Extrapolated`]) into `surface_p` (one per row, 0
    /// elsewhere), and `rhs` with the known `p_s` moved to it into
    /// `second`. False (nothing to solve again) when off or when every
    /// `p_s` is 0.
    #[allow(clippy::too_many_arguments)]
    fn prepare<const D: usize>(
        &self,
        ctx: &PressureContext<'_, D>,
        unknown_of: &[usize],
        free: &[bool],
        x: &[f64],
        rhs: &[f64],
        surface_p: &mut Vec<f64>,
        second: &mut Vec<f64>,
    ) -> bool {
        if !self.on {
            return false;
        }
        let nl = ctx.geom.neighbours;
        let rows = nl.rows();
        let nf = ctx.n_fluid.min(rows);
        let (pos, mass, rho, domain) = (ctx.geom.pos, ctx.mass, ctx.rho, ctx.geom.domain);
        let value = |c: usize| if unknown_of[c] == usize::MAX { 0.0 } else { x[unknown_of[c]] };
        surface_p.clear();
        surface_p.resize(rows, 0.0);
        surface_p[..nf].par_iter_mut().enumerate().for_each(|(i, ps)| {
            if !free[i] || ctx.kind[i] != ParticleKind::Fluid {
                return;
            }
            let (mut moment, mut sum, mut outward) =
                (SMatrix::<f64, D, D>::zeros(), Vector::<D>::zeros(), Vector::<D>::zeros());
            let mut highest = 0.0f64;
            for (&j, &fac) in nl.neighbours(i).iter().zip(nl.grad_factors(i)) {
                let j = j as usize;
                let Some(c) = column(ctx, j) else { continue };
                let d = domain.min_image(pos[i] - pos[j]);
                let v = mass[j] / rho[j];
                let pj = value(c) + ctx.mirror_offset(j);
                highest = highest.max(pj);
                // grad W_ij = fac d; (r_j - r_i) (x) grad W_ij = -fac d d^T
                moment -= (v * fac) * d * d.transpose();
                sum += (v * (pj - value(i)) * fac) * d;
                outward -= (v * fac) * d;
            }
            // near singular: the inverse's size against the mean moment's
            let scale = moment.trace() / D as f64;
            let Some(l) = moment.try_inverse() else { return };
            let dx = (mass[i] / self.rho0).powf(1.0 / D as f64);
            let conditioned = (l.norm() * scale).is_finite() && l.norm() * scale < 1e3;
            if !conditioned || outward.norm().is_nan() || outward.norm() <= 1e-3 * scale / dx {
                return;
            }
            let gradient = l * sum;
            let n = outward / outward.norm();
            let extrapolated = -0.5 * dx * n.dot(&gradient);
            *ps = if extrapolated.is_finite() { extrapolated.clamp(0.0, highest) } else { 0.0 };
        });
        if surface_p.iter().all(|&v| v == 0.0) {
            return false;
        }
        second.clear();
        reserve_with_room(second, rows);
        second.extend_from_slice(rhs);
        // right-hand side k is assembled row k (a free surface is present,
        // so no enclosed fluid's row is pinned and left out)
        let surface_p = &surface_p[..];
        second.par_iter_mut().zip(self.of).for_each(|(b, &i)| {
            if self.extrapolated && i >= ctx.n_fluid && ctx.kind[i] == ParticleKind::Wall {
                // the wall row's `- sum_f W_wf p_f`
                adami_wall_sums(ctx, i, |j, w| {
                    if unknown_of[j] == usize::MAX {
                        *b += w * surface_p[j];
                    }
                });
                return;
            }
            for (&j, &fac) in nl.neighbours(i).iter().zip(nl.grad_factors(i)) {
                let j = j as usize;
                let Some(c) = column(ctx, j) else { continue };
                if c == i || unknown_of[c] != usize::MAX || surface_p[c] == 0.0 {
                    continue;
                }
                let r2 = domain.min_image(pos[i] - pos[j]).norm_squared();
                *b += laplacian_weight(mass[i] + mass[j], rho[i] + rho[j], r2, fac, self.eta2) * surface_p[c];
            }
        });
        true
    }
}

/// The nested-dissection elimination order of the unknowns
/// ([`crate::ordering`]) into `forward` (position to unknown) and `inverse`,
/// with the longest coupling of the assembled `equations` as the
/// separator width. `unknown_of` maps rows to unknowns (`usize::MAX`: none).
fn order_unknowns<const D: usize>(
    pos: &[Vector<D>],
    unknown_of: &[usize],
    equations: &Equations,
    points: &mut Vec<[f64; 3]>,
    forward: &mut Vec<usize>,
    inverse: &mut Vec<usize>,
) {
    points.clear();
    for (i, &k) in unknown_of.iter().enumerate() {
        if k != usize::MAX {
            let mut x = [0.0; 3];
            x[..D].copy_from_slice(pos[i].as_slice());
            points.push(x);
        }
    }
    let mut width2 = 0.0f64;
    for k in 0..equations.ptr.len() - 1 {
        for &c in &equations.col[equations.ptr[k]..equations.ptr[k + 1]] {
            width2 = width2.max((0..3).map(|a| (points[k][a] - points[c][a]).powi(2)).sum::<f64>());
        }
    }
    crate::ordering::nested_dissection(points, width2.sqrt(), forward);
    inverse.clear();
    inverse.resize(forward.len(), 0);
    for (q, &k) in forward.iter().enumerate() {
        inverse[k] = q;
    }
}

/// CG needs the symmetric system of wall unknowns; extrapolated wall rows
/// are unsymmetric.
fn check_solver_walls(solver: PressureSolver, walls: WallPressure) -> Result<()> {
    if walls == WallPressure::Extrapolated && solver != PressureSolver::Cholesky {
        return Err(SphError::invalid(
            "isph walls",
            "extrapolated",
            "the extrapolated wall rows make the system unsymmetric: use the direct solver, not CG",
        ));
    }
    Ok(())
}

/// The assembled pressure equations, row by row (compressed sparse rows:
/// the entries of row `k` are `ptr[k]..ptr[k + 1]`, their columns sorted and
/// each once), built in place each step without a sort of the whole matrix.
#[derive(Debug, Clone)]
struct Equations {
    ptr: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
}

impl Default for Equations {
    fn default() -> Self {
        Self { ptr: vec![0], col: Vec::new(), val: Vec::new() }
    }
}

impl Equations {
    fn clear(&mut self) {
        self.ptr.truncate(1);
        self.col.clear();
        self.val.clear();
    }

    /// Room for `rows` rows and `entries` entries (see
    /// [`reserve_with_room`]).
    fn reserve(&mut self, rows: usize, entries: usize) {
        reserve_with_room(&mut self.ptr, rows + 1);
        reserve_with_room(&mut self.col, entries);
        reserve_with_room(&mut self.val, entries);
    }

    /// Appends a row of entries (column, value), sorting them and summing
    /// those of one column (a mirror ghost and its source).
    fn push_row(&mut self, entries: &mut [(usize, f64)]) {
        entries.sort_unstable_by_key(|e| e.0);
        let start = self.col.len();
        for &(c, v) in entries.iter() {
            if self.col.len() > start && self.col.last() == Some(&c) {
                *self.val.last_mut().unwrap() += v;
            } else {
                self.col.push(c);
                self.val.push(v);
            }
        }
        self.ptr.push(self.col.len());
    }

    /// Row `k` of the matrix times `x`.
    #[inline]
    fn row_times(&self, k: usize, x: &[f64]) -> f64 {
        let mut s = 0.0;
        for e in self.ptr[k]..self.ptr[k + 1] {
            s += self.val[e] * x[self.col[e]];
        }
        s
    }

    /// `A x` into `out`, its rows in parallel.
    fn times(&self, x: &[f64], out: &mut [f64]) {
        out.par_iter_mut().enumerate().for_each(|(k, o)| *o = self.row_times(k, x));
    }

    /// The diagonal entry of row `k` (1 where the row has none).
    fn diagonal(&self, k: usize) -> f64 {
        (self.ptr[k]..self.ptr[k + 1]).find(|&e| self.col[e] == k).map_or(1.0, |e| self.val[e])
    }

    /// `||A x - b|| / ||b||`.
    fn relative_residual(&self, b: &[f64], x: &[f64]) -> f64 {
        let mut nr = 0.0;
        for (k, bk) in b.iter().enumerate() {
            let ax = self.row_times(k, x);
            nr += (ax - bk) * (ax - bk);
        }
        let nb = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        if nb > 0.0 {
            nr.sqrt() / nb
        } else {
            nr.sqrt()
        }
    }
}

/// The vectors of [`jacobi_cg`], kept between solves (no allocation once
/// they have their size).
#[derive(Debug, Clone, Default)]
struct CgScratch {
    diag: Vec<f64>,
    ax: Vec<f64>,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    ap: Vec<f64>,
}

/// Jacobi-preconditioned conjugate gradients on the (symmetric) assembled
/// equations `a`, parallel mat-vec, from `x` (the solution on return).
/// Returns the iterations and the relative residual.
fn jacobi_cg(
    a: &Equations,
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    max_it: usize,
    s: &mut CgScratch,
) -> (usize, f64) {
    let n = b.len();
    let matvec = |v: &[f64], out: &mut [f64]| a.times(v, out);
    let nb = b.iter().map(|v| v * v).sum::<f64>().sqrt();
    if nb == 0.0 {
        x.fill(0.0);
        return (0, 0.0);
    }
    let CgScratch { diag, ax, r, z, p, ap } = s;
    for v in [&mut *diag, &mut *ax, &mut *r, &mut *z, &mut *p, &mut *ap] {
        reserve_with_room(v, n);
    }
    diag.clear();
    diag.extend((0..n).map(|k| a.diagonal(k)));
    ax.resize(n, 0.0);
    matvec(x, ax);
    r.clear();
    r.extend(b.iter().zip(ax.iter()).map(|(b, a)| b - a));
    z.clear();
    z.extend(r.iter().zip(diag.iter()).map(|(r, d)| r / d));
    p.clear();
    p.extend_from_slice(z);
    let mut rz: f64 = r.iter().zip(z.iter()).map(|(a, b)| a * b).sum();
    ap.resize(n, 0.0);
    for it in 0..max_it {
        let res = r.iter().map(|v| v * v).sum::<f64>().sqrt() / nb;
        if res <= tol {
            return (it, res);
        }
        matvec(p, ap);
        let pap: f64 = p.iter().zip(ap.iter()).map(|(a, b)| a * b).sum();
        if pap.is_nan() || pap <= 0.0 {
            return (it, f64::NAN);
        }
        let alpha = rz / pap;
        for i in 0..n {
            x[i] += alpha * p[i];
            r[i] -= alpha * ap[i];
            z[i] = r[i] / diag[i];
        }
        let rz_new: f64 = r.iter().zip(z.iter()).map(|(a, b)| a * b).sum();
        let beta = rz_new / rz;
        rz = rz_new;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
    }
    let res = r.iter().map(|v| v * v).sum::<f64>().sqrt() / nb;
    (max_it, res)
}

/// The scheme's own values and its projection's, from what
/// [`Projection::carry_with`] gave; `None` for anything else (an empty
/// vector, a count that does not fit).
pub(crate) fn split_carried(carried: &[f64]) -> Option<(&[f64], &[f64])> {
    let (&count, rest) = carried.split_last()?;
    let own = count as usize;
    (count >= 0.0 && count.fract() == 0.0 && own <= rest.len()).then(|| rest.split_at(own))
}

impl EquationOfState for Projection {
    fn name(&self) -> &'static str {
        Self::SPEC.name
    }

    incompressible_eos_methods!();

    fn velocity_cfl(&self) -> Option<f64> {
        (self.cfl > 0.0).then_some(self.cfl)
    }

    /// Under `solver = cg` the last solve's pressure, CG's start in the
    /// next step (so that a resumed run iterates from the same start);
    /// nothing under Cholesky, which needs none.
    fn carried(&self) -> Vec<f64> {
        let mut c = match self.solver {
            PressureSolver::ConjugateGradient { .. } => self.last_p.clone(),
            PressureSolver::Cholesky => Vec::new(),
        };
        if self.surface_band > 0.0 {
            // the band's ratios, then their count
            c.extend_from_slice(&self.band);
            c.push(self.band.len() as f64);
        }
        c
    }

    fn restore_carried(&mut self, carried: &[f64]) {
        let mut carried = carried;
        self.band.clear();
        if self.surface_band > 0.0 {
            if let Some((&count, rest)) = carried.split_last() {
                let n = count as usize;
                if count >= 0.0 && count.fract() == 0.0 && n <= rest.len() {
                    let (p, band) = rest.split_at(rest.len() - n);
                    self.band.extend_from_slice(band);
                    carried = p;
                }
            }
        }
        self.last_p = carried.to_vec();
    }

    /// The last pressure's and the density references' rows of the
    /// particles taken out are dropped.
    fn remove_fluid(&mut self, keep: &[bool]) {
        retain_fluid_rows(&mut self.last_p, keep);
        retain_fluid_rows(&mut self.band, keep);
        self.reference.remove_fluid(keep);
    }

    /// The CG iterations of the last solve (`None` under Cholesky).
    fn last_iterations(&self) -> Option<usize> {
        matches!(self.solver, PressureSolver::ConjugateGradient { .. }).then_some(self.stats.iterations)
    }

    /// The corrected difference gradient, for which the projection's
    /// Laplacian is the consistent pair.
    fn difference_gradient_by_default(&self) -> bool {
        true
    }

    fn update_pressure<const D: usize>(&mut self, ctx: &PressureContext<'_, D>, p: &mut [f64]) -> Result<()> {
        let (mut free, measured) = self.reference.measure(ctx, self.surface_threshold, self.rho0);
        let solved = self.project_measured(ctx, p, &mut free, &measured, ctx.shift);
        self.reference.recycle(free, measured);
        solved
    }
}

/// The divergence `tr(G M^-1)` of a velocity field from its first
/// moments over a particle's neighbours, `M = sum_j V_j (x_j - x_i) (x)
/// grad W_ij` and `G = sum_j V_j (v_j - v_i) (x) grad W_ij`: exact for a
/// linear field also where the support is cut (Bonet & Lok 1999). `None`
/// where `M` is near singular (the inverse's Frobenius norm above 10,
/// against the full support's sqrt(D)).
fn corrected_divergence<const D: usize>(m: &SMatrix<f64, D, D>, g: &SMatrix<f64, D, D>) -> Option<f64> {
    let l = m.try_inverse()?;
    (l.norm() <= 10.0).then(|| (g * l).trace()).filter(|d| d.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The band's divergence is exact for a linear velocity field on a
    /// lattice whose support the free surface cuts (the plain SPH
    /// divergence is not there), and `None` for a support too thin to
    /// span the plane.
    #[test]
    fn corrected_divergence_is_exact_for_a_linear_field_in_a_cut_support() {
        // the cubic spline on a half lattice: rows below the particle only
        let (dx, h) = (0.1, 0.13);
        let grad = |d: Vector<2>| {
            let q = d.norm() / h;
            let dw = if q < 1.0 {
                -3.0 * q + 2.25 * q * q
            } else if q < 2.0 {
                -0.75 * (2.0 - q).powi(2)
            } else {
                0.0
            };
            10.0 / (7.0 * std::f64::consts::PI * h * h) * dw / (h * d.norm().max(1e-300))
        };
        let a = nalgebra::Matrix2::new(0.3, -1.2, 0.7, 0.5); // divergence 0.8
        let vel = |x: Vector<2>| a * x;
        let vol = dx * dx;
        let (mut m, mut g, mut plain) = (SMatrix::<f64, 2, 2>::zeros(), SMatrix::<f64, 2, 2>::zeros(), 0.0);
        for ix in -3i32..=3 {
            for iy in -3i32..=0 {
                if ix == 0 && iy == 0 {
                    continue;
                }
                let xj = Vector::<2>::new(ix as f64 * dx, iy as f64 * dx);
                let d = -xj; // x_i - x_j with x_i = 0
                let fac = grad(d);
                m -= (vol * fac) * d * d.transpose();
                g += (vol * fac) * (vel(xj) - vel(Vector::<2>::zeros())) * d.transpose();
                plain -= vol * (vel(Vector::<2>::zeros()) - vel(xj)).dot(&d) * fac;
            }
        }
        let div = corrected_divergence(&m, &g).expect("a half support spans the plane");
        assert!((div - 0.8).abs() < 1e-12, "corrected divergence {div}, exact 0.8");
        assert!((plain - 0.8).abs() > 0.05, "the plain divergence {plain} should miss in a cut support");
        // one row only: the moment has no extent across it
        let d = Vector::<2>::new(dx, 0.0);
        let thin = -(vol * grad(d)) * d * d.transpose();
        assert!(corrected_divergence(&thin, &SMatrix::<f64, 2, 2>::zeros()).is_none());
    }
}
