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

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::json;
use sph_core::{Particles, Result, SphError, Vector};

use super::custom::{self, BodyShapeSpec, BodySpec, CustomGeometry, DomainSpec, MotionSpec};
use crate::output::Summary;
use crate::plot::{Figure, Series};
use crate::runner::{laminar_nu, run_scene, KernelInfo, Observer, RunOptions, RunOutput, Setup};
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

struct PoiseuilleObserver {
    l: f64,
    nu: f64,
    f: f64,
    /// (t, profile of (z, u)) at every output
    profiles: Vec<(f64, Vec<(f64, f64)>)>,
}

impl PoiseuilleObserver {
    fn error(&self, t: f64, prof: &[(f64, f64)]) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for &(z, u) in prof {
            let e = exact_velocity(z, t, self.l, self.nu, self.f);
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
        vec![umax, exact_velocity(0.5 * self.l, t, self.l, self.nu, self.f), err]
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
    let nu =
        laminar_nu(scene, "Poiseuille flow needs a viscosity model with a kinematic viscosity (`laminar`)")?;
    let nx = g.length_in_dx;
    let lx = nx as f64 * dx;
    let ([_, nz], _) = crate::runner::lattice_counts([lx, g.channel_width], dx)?;
    let l = nz as f64 * dx;
    let umax = g.body_force.abs() * l * l / (8.0 * nu);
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
    let mut obs = PoiseuilleObserver {
        l,
        nu: laminar_nu(
            scene,
            "Poiseuille flow needs a viscosity model with a kinematic viscosity (`laminar`)",
        )?,
        f: geom.body_force,
        profiles: Vec::new(),
    };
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
                (exact_velocity(z, *t, l, obs.nu, obs.f), z / l)
            })
            .collect();
        fig = fig.with(Series::line(if k == 0 { "series solution" } else { "" }, exact));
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
}
