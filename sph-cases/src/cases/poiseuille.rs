//! Transient plane Poiseuille flow, Morris, Fox & Zhu (1997), J. Comput.
//! Phys. 136:214, section 5.1: fluid between plates at z = 0 and z = L,
//! periodic in x, at rest at t = 0 and driven by a body force F along x,
//! with a physical (laminar) viscosity nu.
//!
//! The exact solution is the series
//! `u(z,t) = F/(2 nu) z (L - z) - sum_n 4 F L^2 / (nu pi^3 (2n+1)^3) sin((2n+1) pi z / L) exp(-(2n+1)^2 pi^2 nu t / L^2)`
//! (data/reference/poiseuille_transient_morris1997_series.csv). Metric: the
//! L2 relative error of the fluid velocities against it at t = 0.0225,
//! 0.1125, 0.225 and 1 s (the output time nearest each, with the exact
//! solution at that time).
//!
//! Under a generalised Newtonian viscosity (`power_law`, `carreau_yasuda`,
//! `herschel_bulkley`) the reference is the same start-up flow of the same
//! law `mu(gamma_dot)` solved in 1D ([`ChannelFlow`]: 200 finite-volume
//! cells, explicit), with the same metrics; a power law also gets the
//! closed-form steady profile ([`power_law_steady`]) at the end of the
//! run, `l2_rel_error_power_law_steady`.
//!
//! A yield-stress law (`herschel_bulkley` with `yield_stress > 0`) also
//! gets its plug: in the steady channel the stress is `rho F |z - L/2|`
//! whatever the law, so the fluid is unyielded where
//! `|z - L/2| < tau_y / (rho F)`, a plug of width `2 tau_y / (rho F)`
//! (Bird, Dai & Yarusso 1983, Rev. Chem. Eng. 1:1). The measured yield
//! surface is where the stress of the SPH profile reaches `tau_y`
//! (Mitsoulis 2007, Rheology Reviews, 135: the yield surface of a
//! regularised law lies where `|tau| = tau_y`), see [`plug_width`];
//! `plug_width_error_over_dx_max` is the worst deviation from the exact
//! width, in particle spacings, over every output from the time the 1D
//! solve of the law has settled (its centreline speed within 1 % of the
//! steady one) to the end.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::json;
use sph_core::{Particles, Result, SphError, Vector, Viscosity};

use super::custom::{self, BodyShapeSpec, BodySpec, CustomGeometry, DomainSpec, MotionSpec};
use crate::output::Summary;
use crate::plot::{Figure, Series};
use crate::runner::{run_scene, KernelInfo, Observer, RunOptions, RunOutput, Setup};
use crate::scene::{MethodChoice, Methods, Numerics, OutputOptions, Scene};

/// Channel geometry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoiseuilleGeometry {
    /// Plate distance L (m).
    pub channel_width: f64,
    /// Periodic length along x, in particle spacings.
    pub length_in_dx: usize,
    /// Body force per unit mass F (m/s^2).
    pub body_force: f64,
}

/// Times at which profiles are compared (s).
pub const PROFILE_TIMES: [f64; 4] = [0.0225, 0.1125, 0.225, 1.0];

/// The series solution u(z, t).
pub fn exact_velocity(z: f64, t: f64, l: f64, nu: f64, f: f64) -> f64 {
    let mut u = f / (2.0 * nu) * z * (l - z);
    for n in 0..400 {
        let k = (2 * n + 1) as f64;
        let decay = (-k * k * std::f64::consts::PI.powi(2) * nu * t / (l * l)).exp();
        if decay < 1e-300 {
            break;
        }
        u -= 4.0 * f * l * l / (nu * std::f64::consts::PI.powi(3) * k.powi(3))
            * (k * std::f64::consts::PI * z / l).sin()
            * decay;
    }
    u
}

/// Morris et al.'s setup: L = 1 mm, nu = 1e-6, F = 2e-4, 40 particles
/// across, quintic spline with h = dx, laminar viscosity, fixed wall layers.
pub fn default_scene() -> Scene {
    let l = 1e-3;
    Scene {
        case: "poiseuille".into(),
        geometry: json!({"channel_width": l, "length_in_dx": 16, "body_force": 2e-4}),
        numerics: Numerics {
            dx: l / 40.0,
            h_over_dx: 1.0,
            rho0: 1000.0,
            c0: None,
            gravity: 0.0,
            t_end: 1.0,
            dt: None,
            output_every: 0.0225 / 4.0,
            snapshot_every: 0.1125,
            max_density_error: 0.05,
            neighbour_skin: sph_core::DEFAULT_NEIGHBOUR_SKIN,
            max_steps: crate::scene::DEFAULT_MAX_STEPS,
            checkpoint_every: None,
            max_particles_out: None,
        },
        methods: Methods {
            kernel: MethodChoice::named(<sph_kernels::QuinticSpline as sph_core::Registered>::SPEC.name),
            viscosity: MethodChoice::with(
                <sph_core::viscosity::LaminarViscosity as sph_core::Registered>::SPEC.name,
                serde_json::json!({"nu": 1e-6}),
            ),
            regularisation: Vec::new(),
            ..Methods::default()
        },
        output: OutputOptions::default(),
        dir: None,
    }
}

/// Steady plane Poiseuille flow of a power-law fluid `mu = K gamma_dot^(n-1)`
/// between plates at z = 0 and z = L under a body force F (Bird, Stewart &
/// Lightfoot 2002, Transport Phenomena, 2nd ed., section 8.3):
///
/// ```text
/// u(z) = n / (n + 1) (rho F / K)^(1/n) [ (L/2)^((n+1)/n) - |z - L/2|^((n+1)/n) ]
/// ```
pub fn power_law_steady(z: f64, l: f64, rho: f64, f: f64, k: f64, n: f64) -> f64 {
    let e = (n + 1.0) / n;
    let s = f.signum();
    s * n / (n + 1.0) * (rho * f.abs() / k).powf(1.0 / n) * ((0.5 * l).powf(e) - (z - 0.5 * l).abs().powf(e))
}

/// The shear rate at which the viscosity law `visc` carries the shear
/// stress `tau >= 0`: the root of `mu(g) g = tau` (the flow curve rises
/// with `g` for every registered law), by bisection.
fn shear_rate_for(visc: &Viscosity, tau: f64) -> f64 {
    let stress = |g: f64| visc.dynamic_viscosity(g) * g;
    let mut hi = 1.0;
    while stress(hi) < tau && hi < 1e300 {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if stress(mid) < tau {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The start-up channel flow of a generalised Newtonian fluid in 1D:
/// `rho du/dt = d tau / dz + rho F`, `tau = mu(|du/dz|) du/dz`, no slip at
/// z = 0 and L, from rest. Finite volumes: `u` at the centres of
/// `cells` cells ([`ChannelFlow::CELLS`] for the case), the stress at their faces (the walls
/// half a cell from the outer centres), explicit Euler at
/// `dt = 0.2 dz^2 rho / mu_bound`, `mu_bound` the law's largest viscosity
/// (from its step limit), stable in every state (a thickening law at
/// rest has no viscosity to bound a step by). Profiles are
/// kept at `every` seconds and read linearly between them.
pub struct ChannelFlow {
    l: f64,
    cells: usize,
    every: f64,
    profiles: Vec<Vec<f64>>,
}

impl ChannelFlow {
    /// Cells across the channel.
    pub const CELLS: usize = 200;

    /// Solve on `cells` cells to `t_end`, keeping a profile every `every`
    /// seconds.
    pub fn solve(
        visc: &Viscosity,
        (rho, f, l): (f64, f64, f64),
        cells: usize,
        t_end: f64,
        every: f64,
    ) -> Result<Self> {
        let n = cells;
        let dz = l / n as f64;
        // the law's largest viscosity, from its step limit at h = 1, bounds
        // the work before any is done
        let mu_bound = 0.125 * rho / visc.time_step_limit(1.0, rho);
        let work = t_end / (0.2 * dz * dz * rho / mu_bound) * n as f64;
        if work.is_nan() || work > 2e10 {
            return Err(SphError::invalid(
                "methods.viscosity",
                visc.spec().name,
                format!(
                    "the 1D reference of this channel would take {work:.1e} cell updates (its largest \
                     viscosity {mu_bound:e} Pa s over {n} cells to t_end = {t_end} s): lower mu_max"
                ),
            ));
        }
        let mut u = vec![0.0; n];
        let mut tau = vec![0.0; n + 1];
        let mut profiles = vec![u.clone()];
        let (mut t, mut next) = (0.0, every);
        while t < t_end - 1e-12 * t_end {
            for (k, s) in tau.iter_mut().enumerate() {
                // the walls are no-slip half a cell beyond the outer centres
                let (left, right, width) = match k {
                    0 => (0.0, u[0], 0.5 * dz),
                    _ if k == n => (u[n - 1], 0.0, 0.5 * dz),
                    _ => (u[k - 1], u[k], dz),
                };
                let g = (right - left) / width;
                *s = visc.dynamic_viscosity(g.abs()) * g;
            }
            let dt = (0.2 * dz * dz * rho / mu_bound).min(next - t);
            for (k, v) in u.iter_mut().enumerate() {
                *v += dt * ((tau[k + 1] - tau[k]) / (dz * rho) + f);
            }
            t += dt;
            if t >= next - 1e-12 * every {
                profiles.push(u.clone());
                next += every;
            }
        }
        Ok(Self { l, cells, every, profiles })
    }

    /// The velocity at height `z` and time `t` (within the solved span).
    pub fn velocity(&self, z: f64, t: f64) -> f64 {
        let n = self.cells;
        let dz = self.l / n as f64;
        let at = |p: &[f64]| {
            // centres at (k + 1/2) dz, zero at the walls
            let x = z / dz - 0.5;
            if x <= 0.0 {
                p[0] * (z / (0.5 * dz)).max(0.0)
            } else if x >= (n - 1) as f64 {
                p[n - 1] * ((self.l - z) / (0.5 * dz)).max(0.0)
            } else {
                let k = x.floor() as usize;
                let w = x - k as f64;
                p[k] * (1.0 - w) + p[k + 1] * w
            }
        };
        let s = (t / self.every).max(0.0);
        let k = (s.floor() as usize).min(self.profiles.len() - 1);
        let w = s - k as f64;
        match self.profiles.get(k + 1) {
            Some(next) if w > 0.0 => at(&self.profiles[k]) * (1.0 - w) + at(next) * w,
            _ => at(&self.profiles[k]),
        }
    }
}

/// The width of the plug of a profile `(z, u)` across the channel (the
/// fluid particles; `dx` the lattice spacing): the particles are averaged
/// in rows of height `dx`, the shear rate between neighbouring rows is the
/// difference quotient of their mean speeds, and on each side of the
/// fastest row the yield surface is where that rate first reaches `g_c`,
/// the law's shear rate at the yield stress (from its flow curve), read
/// linearly between the rows' midpoints. `None` where a side has no
/// yielded rate (a fluid at rest, or no plug edge before the wall).
pub fn plug_width(prof: &[(f64, f64)], dx: f64, l: f64, g_c: f64) -> Option<f64> {
    let rows = (l / dx).round().max(1.0) as usize;
    let mut sum = vec![(0.0, 0.0, 0usize); rows];
    for &(z, u) in prof {
        let k = ((z / dx).floor().max(0.0) as usize).min(rows - 1);
        sum[k].0 += z;
        sum[k].1 += u;
        sum[k].2 += 1;
    }
    let mean: Vec<(f64, f64)> =
        sum.iter().filter(|r| r.2 > 0).map(|r| (r.0 / r.2 as f64, r.1 / r.2 as f64)).collect();
    if mean.len() < 3 {
        return None;
    }
    // (z, rate) at the midpoints between rows
    let rate: Vec<(f64, f64)> = mean
        .windows(2)
        .map(|w| (0.5 * (w[0].0 + w[1].0), ((w[1].1 - w[0].1) / (w[1].0 - w[0].0)).abs()))
        .collect();
    let fastest = (0..mean.len()).max_by(|&a, &b| mean[a].1.abs().total_cmp(&mean[b].1.abs()))?;
    // the first crossing of g_c walking from the fastest row's midpoints
    let edge = |ks: &mut dyn Iterator<Item = usize>| -> Option<f64> {
        let mut prev: Option<(f64, f64)> = None;
        for k in ks {
            let (z, g) = rate[k];
            if g >= g_c {
                return Some(match prev {
                    Some((z0, g0)) => z0 + (z - z0) * (g_c - g0) / (g - g0),
                    None => z,
                });
            }
            prev = Some((z, g));
        }
        None
    };
    let upper = edge(&mut (fastest..rate.len()))?;
    let lower = edge(&mut (0..fastest).rev())?;
    Some(upper - lower)
}

/// The centreline speed of the steady flow of a generalised Newtonian law
/// (for the case's sound speed), from its flow curve: the stress
/// `rho F (L/2 - z)` sets the shear rate at each height
/// ([`shear_rate_for`]), integrated from the wall to the centre by the
/// trapezoidal rule.
fn steady_max_velocity(visc: &Viscosity, rho: f64, f: f64, l: f64) -> f64 {
    let n = 2000;
    let dz = 0.5 * l / n as f64;
    let g = |k: usize| shear_rate_for(visc, rho * f.abs() * (0.5 * l - k as f64 * dz));
    (0..n).map(|k| 0.5 * (g(k) + g(k + 1)) * dz).sum()
}

/// What the case compares against: the series of a Newtonian viscosity,
/// or the 1D solve of a generalised Newtonian law.
enum Reference {
    Series { nu: f64 },
    Channel(ChannelFlow),
}

/// The viscosity the case can check: one with a kinematic viscosity, or a
/// generalised Newtonian law.
fn viscosity_law(scene: &Scene) -> Result<Result<f64, Viscosity>> {
    let m = scene.methods.resolve()?;
    let v = Viscosity::from_params(&m.viscosity)?;
    match v.kinematic_viscosity() {
        Some(nu) => Ok(Ok(nu)),
        None if v.needs_shear_rate() => Ok(Err(v)),
        None => Err(SphError::invalid(
            "methods.viscosity",
            format!("\"{}\"", v.spec().name),
            "Poiseuille flow needs a physical viscosity: `laminar` or a generalised Newtonian law",
        )),
    }
}

struct PoiseuilleObserver {
    l: f64,
    f: f64,
    reference: Reference,
    /// (t, profile of (z, u)) at every output
    profiles: Vec<(f64, Vec<(f64, f64)>)>,
}

impl PoiseuilleObserver {
    fn exact(&self, z: f64, t: f64) -> f64 {
        match &self.reference {
            Reference::Series { nu } => exact_velocity(z, t, self.l, *nu, self.f),
            Reference::Channel(c) => c.velocity(z, t),
        }
    }

    fn error(&self, t: f64, prof: &[(f64, f64)]) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for &(z, u) in prof {
            let e = self.exact(z, t);
            num += (u - e).powi(2);
            den += e * e;
        }
        (num / den).sqrt()
    }
}

impl Observer<2> for PoiseuilleObserver {
    fn columns(&self) -> Vec<String> {
        ["u_max", "u_max_exact", "l2_rel_error"].map(String::from).to_vec()
    }

    fn row(&mut self, t: f64, p: &Particles<2>, n: usize) -> Vec<f64> {
        let prof: Vec<(f64, f64)> = (0..n).map(|i| (p.pos[i][1], p.vel[i][0])).collect();
        let umax = prof.iter().fold(0.0f64, |m, q| m.max(q.1));
        let err = if t > 0.0 { self.error(t, &prof) } else { 0.0 };
        self.profiles.push((t, prof));
        vec![umax, self.exact(0.5 * self.l, t), err]
    }
    fn save(&self) -> serde_json::Value {
        serde_json::to_value(&self.profiles).unwrap_or_default()
    }
    fn restore(&mut self, saved: &serde_json::Value) -> Result<()> {
        self.profiles = serde_json::from_value(saved.clone())
            .map_err(|e| SphError::invalid("--resume", "the checkpoint's profiles", e.to_string()))?;
        Ok(())
    }
}

/// The plug metrics of a yield-stress law `v` (yield stress `tau_y`):
/// the exact width `2 tau_y / (rho F)`, the time from which the 1D solve
/// of the law has settled (centreline speed within 1 % of the steady
/// flow's), the worst deviation of the measured width ([`plug_width`])
/// from the exact one over the outputs from then on, and the width at
/// the end, both in particle spacings. Without a settled output (or
/// without a plug) the worst deviation is left out, so a gate on it fails.
fn plug_metrics(
    obs: &PoiseuilleObserver,
    v: &Viscosity,
    tau_y: f64,
    (rho, f, dx): (f64, f64, f64),
    summary: &mut Summary,
) -> Result<()> {
    let exact = 2.0 * tau_y / (rho * f.abs());
    summary.metric("plug_width_exact_over_dx", exact / dx)?;
    let steady = steady_max_velocity(v, rho, f, obs.l);
    let g_c = shear_rate_for(v, tau_y);
    let settled = obs.profiles.iter().position(|(t, _)| {
        obs.profiles
            .iter()
            .filter(|q| q.0 >= *t)
            .all(|q| (obs.exact(0.5 * obs.l, q.0) - steady).abs() <= 0.01 * steady.abs())
    });
    let Some(first) = settled else { return Ok(()) };
    summary.metric("plug_settled_at", obs.profiles[first].0)?;
    let widths: Vec<Option<f64>> =
        obs.profiles[first..].iter().map(|(_, prof)| plug_width(prof, dx, obs.l, g_c)).collect();
    if let Some(Some(w)) = widths.last() {
        summary.metric("plug_width_over_dx", w / dx)?;
    }
    if widths.iter().all(Option::is_some) {
        let worst = widths.iter().flatten().fold(0.0f64, |m, w| m.max((w - exact).abs()));
        summary.metric("plug_width_error_over_dx_max", worst / dx)?;
    }
    Ok(())
}

/// The case as a preset of the custom-scene builder: its geometry (the
/// fluid's lattice box in a channel as long, periodic along x) and its
/// sound speed.
fn preset(scene: &Scene, g: &PoiseuilleGeometry) -> Result<(CustomGeometry, f64)> {
    let n = &scene.numerics;
    let dx = n.dx;
    if !(g.channel_width.is_finite() && g.channel_width >= 2.0 * dx) {
        return Err(SphError::invalid(
            "geometry.channel_width",
            g.channel_width,
            format!("must be >= 2 dx = {}", 2.0 * dx),
        ));
    }
    if !g.body_force.is_finite() {
        return Err(SphError::invalid("geometry.body_force", g.body_force, "must be finite"));
    }
    let nx = g.length_in_dx;
    let lx = nx as f64 * dx;
    let ([_, nz], _) = crate::runner::lattice_counts([lx, g.channel_width], dx)?;
    let l = nz as f64 * dx;
    let umax = match viscosity_law(scene)? {
        Ok(nu) => g.body_force.abs() * l * l / (8.0 * nu),
        Err(v) => steady_max_velocity(&v, n.rho0, g.body_force, l),
    };
    let c0 = n.c0.unwrap_or((10.0 * umax).max(1e-12));
    let mut geometry = CustomGeometry::preset(
        Vector::<2>::new(lx, l),
        false,
        vec![BodySpec {
            name: "walls".into(),
            shape: BodyShapeSpec::Channel { length: lx, width: l },
            motion: MotionSpec::Fixed,
            fill: None,
            expected_force: None,
        }],
    );
    geometry.domain =
        Some(DomainSpec { lo: vec![0.0, -1.0], hi: vec![lx, 1.0], periodic: vec![true, false] });
    Ok((geometry, c0))
}

/// The case as a custom scene (`sph show poiseuille --as-custom`): the same
/// set-up, the body force as the gravity vector's first component, with
/// the custom case's probes and forces in place of the profile metrics
/// (the Lennard-Jones walls' default strength is the builder's there,
/// `c0^2 / 100`, not this case's `c0^2`).
pub fn as_custom(scene: &Scene) -> Result<Scene> {
    let g: PoiseuilleGeometry = scene.geometry()?;
    let (mut geometry, c0) = preset(scene, &g)?;
    let mut s = scene.clone();
    let gn = g.body_force.hypot(scene.numerics.gravity);
    if gn > 0.0 {
        geometry.gravity = Some(vec![g.body_force, -scene.numerics.gravity]);
        s.numerics.gravity = gn;
    }
    Ok(custom::scene_of(&s, &geometry, c0))
}

fn build(scene: &Scene, g: &PoiseuilleGeometry, k: &dyn KernelInfo<2>) -> Result<Setup<2>> {
    let (n, dx) = (&scene.numerics, scene.numerics.dx);
    let (geometry, c0) = preset(scene, g)?;
    let (lx, l) = (g.length_in_dx as f64 * dx, geometry.fluid_box_hi()[1]);
    let nx = g.length_in_dx;
    if lx < 3.0 * k.support() {
        return Err(SphError::invalid(
            "geometry.length_in_dx",
            nx,
            format!(
                "the periodic length {lx:e} m must be at least 3 kernel supports ({:e} m)",
                3.0 * k.support()
            ),
        ));
    }
    let mut preset = scene.clone();
    preset.numerics.c0 = Some(c0);
    let mut setup = custom::preset_setup::<2>(&preset, &geometry, k, Some(c0 * c0))?;
    // the body force drives the flow along the channel
    setup.config.gravity = Vector::<2>::new(g.body_force, -n.gravity);
    let m = (scene.methods.wall_layers() + 1) as f64 * dx;
    setup.config.bounds = Some((Vector::<2>::new(-1.0, -m), Vector::<2>::new(1.0, l + m)));
    Ok(setup)
}

/// Run the Poiseuille case.
pub fn run(scene: &Scene, out: &Path, opts: &RunOptions, summary: &mut Summary) -> Result<RunOutput> {
    let geom: PoiseuilleGeometry = scene.geometry()?;
    let dx = scene.numerics.dx;
    let l = (geom.channel_width / dx).round() * dx;
    let n = &scene.numerics;
    let law = viscosity_law(scene)?;
    let reference = match &law {
        Ok(nu) => Reference::Series { nu: *nu },
        Err(v) => Reference::Channel(ChannelFlow::solve(
            v,
            (n.rho0, geom.body_force, l),
            ChannelFlow::CELLS,
            n.t_end,
            (0.125 * n.output_every).min(n.t_end),
        )?),
    };
    let mut obs = PoiseuilleObserver { l, f: geom.body_force, reference, profiles: Vec::new() };
    let result = run_scene::<2>(scene, |k| build(scene, &geom, k), &mut obs, out, opts)?;
    let mut fig = Figure::new(
        &format!("poiseuille: u(z) at 4 times, {} particles across", (geom.channel_width / dx).round()),
        "u (m/s)",
        "z / L",
    );
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for (k, &target) in PROFILE_TIMES.iter().enumerate() {
        let Some((t, prof)) =
            obs.profiles.iter().min_by(|a, b| (a.0 - target).abs().total_cmp(&(b.0 - target).abs()))
        else {
            continue;
        };
        if (t - target).abs() > scene.numerics.output_every {
            continue; // the run ended before this time
        }
        let err = obs.error(*t, prof);
        summary.metric(&format!("l2_rel_error_t{target}"), err)?;
        worst = worst.max(err);
        compared += 1;
        let mut pts: Vec<(f64, f64)> = prof.iter().map(|&(z, u)| (u, z / l)).collect();
        pts.sort_by(|a, b| a.1.total_cmp(&b.1));
        pts.dedup_by(|a, b| (a.1 - b.1).abs() < 1e-3 * dx / l);
        fig = fig.with(Series::points(&format!("SPH t = {t:.4} s"), pts));
        let exact: Vec<(f64, f64)> = (0..=50)
            .map(|q| {
                let z = l * q as f64 / 50.0;
                (obs.exact(z, *t), z / l)
            })
            .collect();
        let name = match obs.reference {
            Reference::Series { .. } => "series solution",
            Reference::Channel(_) => "1D solve of the same law",
        };
        fig = fig.with(Series::line(if k == 0 { name } else { "" }, exact));
    }
    // a power law against its closed-form steady profile at the end
    if let (Err(Viscosity::PowerLaw(p)), Some((t, prof))) = (&law, obs.profiles.last()) {
        let (mut num, mut den) = (0.0, 0.0);
        for &(z, u) in prof {
            let e = power_law_steady(z, l, n.rho0, geom.body_force, p.consistency, p.index);
            num += (u - e).powi(2);
            den += e * e;
        }
        if *t > 0.0 {
            summary.metric("l2_rel_error_power_law_steady", (num / den).sqrt())?;
        }
    }
    if let Err(Viscosity::HerschelBulkley(hb)) = &law {
        if hb.yield_stress > 0.0 {
            let v = Viscosity::HerschelBulkley(*hb);
            plug_metrics(&obs, &v, hb.yield_stress, (n.rho0, geom.body_force, dx), summary)?;
        }
    }
    summary.metric("profiles_compared", compared as f64)?;
    if compared > 0 {
        summary.metric("l2_rel_error_max", worst)?;
    }
    fig.write(&out.join("profiles.svg"))?;
    summary.files.push("profiles.svg".into());
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::reference::table;

    #[test]
    fn series_matches_the_reference_table() {
        let rows = table(include_str!("../../../data/reference/poiseuille_transient_morris1997_series.csv"));
        let times = [0.0225, 0.045, 0.1125, 0.225, 0.45, 1.0];
        for r in &rows {
            let z = r[0] * 1e-3;
            for (k, &t) in times.iter().enumerate() {
                let u = exact_velocity(z, t, 1e-3, 1e-6, 2e-4);
                assert!(
                    (u - r[k + 1]).abs() <= 1e-9 * 2.5e-5 + 1e-6 * r[k + 1].abs(),
                    "z/L {} t {t}: {u} vs {}",
                    r[0],
                    r[k + 1]
                );
            }
        }
        assert!(rows.len() >= 20);
    }

    fn power_law(k: f64, n: f64, mu_max: f64) -> Viscosity {
        sph_core::viscosity::PowerLaw { consistency: k, index: n, mu_max }.into()
    }

    /// The 1D reference of a power law of index 1 is the Newtonian
    /// start-up flow: it meets the series at the case's profile times to
    /// 0.2 % of the centreline speed (a second-order scheme at 200 cells).
    #[test]
    fn the_channel_reference_meets_the_series_for_a_newtonian_law() {
        let (l, rho, f, nu) = (1e-3, 1000.0, 2e-4, 1e-6);
        let c = ChannelFlow::solve(&power_law(rho * nu, 1.0, 2.0 * rho * nu), (rho, f, l), 200, 1.0, 0.005)
            .unwrap();
        let umax = f * l * l / (8.0 * nu);
        for t in PROFILE_TIMES {
            for q in 0..=20 {
                let z = l * q as f64 / 20.0;
                let (a, b) = (c.velocity(z, t), exact_velocity(z, t, l, nu, f));
                assert!((a - b).abs() < 2e-3 * umax, "t {t} z {z}: {a} against {b}");
            }
        }
    }

    /// The case's Bingham law (validate's row): plastic viscosity 1 mPa s,
    /// yield stress 5e-5 Pa, Papanastasiou m = 1000 s.
    fn bingham() -> Viscosity {
        sph_core::viscosity::HerschelBulkley {
            yield_stress: 5e-5,
            consistency: 1e-3,
            index: 1.0,
            regularisation: 1e3,
            mu_max: 5.1e-2,
        }
        .into()
    }

    /// The plug measure meets the issue's one-spacing target on the
    /// settled 1D solve of the law (at 50 cells), sampled at the SPH's 40
    /// rows, four particles a row: a failing row is the SPH's. A Newtonian
    /// profile yields everywhere but at the centre, so its measured plug
    /// is far narrower; a fluid at rest has none.
    #[test]
    fn the_plug_measure_finds_the_yield_surface() {
        let (l, rho, f, dx) = (1e-3, 1000.0, 2e-4, 2.5e-5);
        let v = bingham();
        let c = ChannelFlow::solve(&v, (rho, f, l), 50, 0.6, 0.1).unwrap();
        let sample = |u: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
            (0..40).flat_map(|k| (0..4).map(move |_| (k as f64 + 0.5) * dx)).map(|z| (z, u(z))).collect()
        };
        let exact = 2.0 * 5e-5 / (rho * f);
        let g_c = shear_rate_for(&v, 5e-5);
        let w = plug_width(&sample(&|z| c.velocity(z, 0.6)), dx, l, g_c).unwrap();
        println!("plug {:.3} dx, exact {:.3} dx, g_c {g_c:e}", w / dx, exact / dx);
        assert!((w - exact).abs() < dx, "plug {w} against {exact}");
        let newtonian = plug_width(&sample(&|z| exact_velocity(z, 10.0, l, 1e-6, f)), dx, l, g_c).unwrap();
        assert!(newtonian < 0.5 * exact, "a Newtonian plug of {newtonian}");
        assert_eq!(plug_width(&sample(&|_| 0.0), dx, l, g_c), None);
    }

    /// A law whose largest viscosity would make the 1D reference run for
    /// hours is refused before it starts, naming the field.
    #[test]
    fn a_stiff_law_is_refused_before_its_reference_runs() {
        let e = ChannelFlow::solve(&power_law(1e-3, 0.5, 1e6), (1000.0, 2e-4, 1e-3), 200, 1.0, 0.01)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("methods.viscosity") && e.contains("mu_max"), "{e}");
    }

    /// Run long, the 1D reference of a power law (at 50 cells, to keep the
    /// test short) settles on the closed-form profile, thinning and
    /// thickening, to 0.5 % of its centreline speed (the cap mu_max acts
    /// only where the shear rate is below (K / mu_max)^(1/(1-n)), within
    /// 2.4 % of the width of the centreline here), and the flow-curve
    /// centreline speed is the closed form's.
    #[test]
    fn the_channel_reference_settles_on_the_power_law_profile() {
        let (l, rho, f) = (1e-3, 1000.0, 2e-4);
        for (k, n, mu_max) in [(2.2e-4, 0.5, 1e-2), (3.16e-3, 1.5, 3e-3)] {
            let v = power_law(k, n, mu_max);
            let c = ChannelFlow::solve(&v, (rho, f, l), 50, 4.0, 0.5).unwrap();
            let umax = power_law_steady(0.5 * l, l, rho, f, k, n);
            for q in 0..=40 {
                let z = l * q as f64 / 40.0;
                let (a, b) = (c.velocity(z, 4.0), power_law_steady(z, l, rho, f, k, n));
                assert!((a - b).abs() < 5e-3 * umax, "n {n} z {z}: {a} against {b}");
            }
            let s = steady_max_velocity(&v, rho, f, l);
            assert!((s - umax).abs() < 5e-3 * umax, "n {n}: flow-curve centre speed {s} against {umax}");
        }
    }
}
