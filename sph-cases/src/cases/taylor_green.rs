//! The 2D Taylor-Green vortex on a periodic box (Adami, Hu & Adams 2013
//! setup; data/reference/taylor_green_2d_re100_decay.csv):
//!
//! ```text
//! u = -U e^{bt} cos(2 pi x/L) sin(2 pi y/L),  v = U e^{bt} sin(2 pi x/L) cos(2 pi y/L)
//! p = -(rho U^2 / 4) e^{2bt} (cos(4 pi x/L) + cos(4 pi y/L)),  b = -8 pi^2 nu / L^2
//! ```
//!
//! The kinetic energy decays as `E(t) = E(0) exp(2 b t) = exp(-16 pi^2 t / Re)`
//! (Re = U L / nu). Metric: the relative error of the fitted decay rate
//! (least squares of ln E against t) against `2b`. No walls: the case
//! has no walls (`methods.boundary` must be `none`).

use std::f64::consts::PI;

const NEEDS_LAMINAR: &str = "Taylor-Green needs `laminar` (nu = U L / Re)";
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::json;
use sph_core::{EquationOfState, Particles, Result, SphError, Vector};

use super::custom::{self, CustomGeometry, DomainSpec};
use crate::output::Summary;
use crate::plot::{FieldPlot, Figure, Scale, Series};
use crate::runner::{
    fluid_totals, laminar_nu, run_scene, KernelInfo, Observer, RunOptions, RunOutput, Setup,
};
use crate::scene::{MethodChoice, Methods, Numerics, OutputOptions, Scene};

/// Box and velocity scale.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaylorGreenGeometry {
    /// Box side L (m).
    pub box_size: f64,
    /// Velocity scale U (m/s).
    pub u0: f64,
    /// Random displacement of each particle from the lattice, as a
    /// fraction of dx along each axis (uniform in `[-f/2, f/2]`, from a
    /// fixed seed). A perfect lattice in the vortex's strain is an
    /// unstable arrangement; a perturbed start, as in PySPH's Taylor-Green
    /// example (`--perturb`), lets the regularisation reach an isotropic
    /// distribution before the lattice collapses.
    #[serde(default)]
    pub perturbation: f64,
    /// Pseudo-time packing iterations on the perturbed start before the
    /// velocities are set ([`crate::cases::packing::relax`]); 0: none.
    #[serde(default)]
    pub packing_iterations: usize,
}

/// Re = 100 (U = L = 1, nu = 0.01), 50 x 50 particles, summation
/// density, laminar viscosity, Tait with c0 = 10 U, and the formulation
/// the validation recommends for this vortex: the transport velocity
/// (Adami, Hu & Adams 2013), Wendland C4 at h = 2 dx, from a packed
/// start (a lattice displaced by up to dx/2, then 300 packing
/// iterations). At h = 1.5 dx the disorder of the particles adds a
/// dissipation that costs more accuracy than the 1.8x neighbours of
/// h = 2 dx cost time (the validation's Taylor-Green rows).
pub fn default_scene() -> Scene {
    Scene {
        case: "taylor-green".into(),
        geometry: json!({"box_size": 1.0, "u0": 1.0, "perturbation": 1.0, "packing_iterations": 300}),
        numerics: Numerics {
            dx: 0.02,
            h_over_dx: 2.0,
            rho0: 1.0,
            c0: None,
            gravity: 0.0,
            t_end: 1.0,
            dt: None,
            output_every: 0.01,
            snapshot_every: 0.25,
            max_density_error: 0.2,
            neighbour_skin: sph_core::DEFAULT_NEIGHBOUR_SKIN,
            max_steps: crate::scene::DEFAULT_MAX_STEPS,
            checkpoint_every: None,
            max_particles_out: None,
        },
        methods: Methods {
            kernel: MethodChoice::named(<sph_kernels::WendlandC4 as sph_core::Registered>::SPEC.name),
            boundary: MethodChoice::named(sph_boundary::NO_WALLS.name),
            viscosity: MethodChoice::with(
                <sph_core::viscosity::LaminarViscosity as sph_core::Registered>::SPEC.name,
                json!({"nu": 0.01}),
            ),
            density: MethodChoice::named(sph_core::methods::DENSITY_SUMMATION.name),
            regularisation: vec![MethodChoice::named(
                <sph_core::regularisation::TransportVelocity as sph_core::Registered>::SPEC.name,
            )],
            ..Methods::default()
        },
        output: OutputOptions::default(),
        dir: None,
    }
}

/// Time and (x, y, |v|) of every particle, wrapped into the box.
type SpeedSnapshot = (f64, Vec<(f64, f64, f64)>);

struct TgObserver {
    rho0: f64,
    e0: Option<f64>,
    box_size: f64,
    snapshots: Vec<SpeedSnapshot>,
}

impl Observer<2> for TgObserver {
    fn columns(&self) -> Vec<String> {
        ["kinetic_energy", "energy_ratio", "max_speed", "max_density_error"].map(String::from).to_vec()
    }

    fn row(&mut self, _t: f64, p: &Particles<2>, n: usize) -> Vec<f64> {
        let (_, err, ke) = fluid_totals(p, n, self.rho0);
        let e0 = *self.e0.get_or_insert(ke);
        let vmax = p.vel[..n].iter().fold(0.0f64, |m, v| m.max(v.norm()));
        vec![ke, ke / e0, vmax, err]
    }
    fn save(&self) -> serde_json::Value {
        serde_json::json!({"e0_bits": self.e0.map(f64::to_bits)})
    }
    fn restore(&mut self, saved: &serde_json::Value) -> Result<()> {
        self.e0 = saved["e0_bits"].as_u64().map(f64::from_bits);
        Ok(())
    }

    fn snapshot(&mut self, t: f64, p: &Particles<2>, n: usize) {
        let l = self.box_size;
        let pts =
            (0..n).map(|i| (p.pos[i][0].rem_euclid(l), p.pos[i][1].rem_euclid(l), p.vel[i].norm())).collect();
        self.snapshots.push((t, pts));
    }
}

fn build(scene: &Scene, g: &TaylorGreenGeometry, k: &dyn KernelInfo<2>) -> Result<Setup<2>> {
    let n = &scene.numerics;
    let dx = n.dx;
    if !(g.box_size.is_finite() && g.box_size >= 4.0 * dx) {
        return Err(SphError::invalid(
            "geometry.box_size",
            g.box_size,
            format!("must be >= 4 dx = {}", 4.0 * dx),
        ));
    }
    if !(g.u0.is_finite() && g.u0 > 0.0) {
        return Err(SphError::invalid("geometry.u0", g.u0, "must be finite and > 0"));
    }
    if !(g.perturbation.is_finite() && (0.0..=1.0).contains(&g.perturbation)) {
        return Err(SphError::invalid(
            "geometry.perturbation",
            g.perturbation,
            "must be in [0, 1] (a fraction of dx)",
        ));
    }
    if g.packing_iterations > 10_000 {
        return Err(SphError::invalid(
            "geometry.packing_iterations",
            g.packing_iterations,
            "must be at most 10000",
        ));
    }
    laminar_nu(scene, NEEDS_LAMINAR)?;
    if scene.methods.boundary.name != sph_boundary::NO_WALLS.name {
        return Err(SphError::invalid(
            "methods.boundary",
            format!("\"{}\"", scene.methods.boundary.name),
            "Taylor-Green is a periodic box without walls: use \"none\"",
        ));
    }
    let ([m, _], _) = crate::runner::lattice_counts([g.box_size, g.box_size], dx)?;
    let l = m as f64 * dx;
    if l < 3.0 * k.support() {
        return Err(SphError::invalid("geometry.box_size", g.box_size, "must be at least 3 kernel supports"));
    }
    let c0 = n.c0.unwrap_or(10.0 * g.u0);
    // the preset: the fluid's lattice box, periodic both ways, no walls,
    // built by the custom-scene builder at this sound speed
    let mut geometry = CustomGeometry::preset(Vector::<2>::new(l, l), false, Vec::new());
    geometry.domain = Some(DomainSpec { lo: vec![0.0, 0.0], hi: vec![l, l], periodic: vec![true, true] });
    let mut preset = scene.clone();
    preset.numerics.c0 = Some(c0);
    let mut setup = custom::preset_setup::<2>(&preset, &geometry, k, None)?;
    let (u, rho0) = (g.u0, n.rho0);
    let w = 2.0 * PI / l;
    let domain = setup.config.domain;
    // each lattice point (i + 1/2, j + 1/2) dx moved by `perturbation`
    // times its offset, in lattice units, then packed
    for (q, x) in setup.pos.iter_mut().enumerate() {
        let [sx, sy] = offsets(q as u64);
        let (i, j) = ((x[0] / dx - 0.5).round(), (x[1] / dx - 0.5).round());
        *x = domain.wrap(Vector::<2>::new(
            (i + 0.5 + g.perturbation * sx) * dx,
            (j + 0.5 + g.perturbation * sy) * dx,
        ));
    }
    k.relax(&domain, &mut setup.pos, g.packing_iterations)?;
    let eos = &setup.eos;
    for (q, x) in setup.pos.iter().enumerate() {
        setup.vel[q] = Vector::<2>::new(
            -u * (w * x[0]).cos() * (w * x[1]).sin(),
            u * (w * x[0]).sin() * (w * x[1]).cos(),
        );
        let p = -0.25 * rho0 * u * u * ((2.0 * w * x[0]).cos() + (2.0 * w * x[1]).cos());
        setup.rho[q] = eos.density_from_pressure(p + eos.pressure(rho0));
    }
    setup.config.gravity = Vector::<2>::zeros();
    setup.config.bounds = None;
    Ok(setup)
}

/// Two numbers in `[-1/2, 1/2)` for particle `q`, from the SplitMix64
/// generator (Steele, Lea & Flood 2014) seeded with `q`: the same start on
/// every machine and thread count.
fn offsets(q: u64) -> [f64; 2] {
    let mut z = q.wrapping_mul(2).wrapping_add(0x9e37_79b9_7f4a_7c15);
    std::array::from_fn(|_| {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut x = z;
        x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        x ^= x >> 31;
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    })
}

/// Least-squares slope of `ln y` against `t`.
pub fn log_slope(series: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = series.iter().filter(|p| p.1 > 0.0).map(|p| (p.0, p.1.ln())).collect();
    let n = pts.len() as f64;
    let mt = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
    sxy / sxx
}

/// Run the Taylor-Green vortex.
pub fn run(scene: &Scene, out: &Path, opts: &RunOptions, summary: &mut Summary) -> Result<RunOutput> {
    let geom: TaylorGreenGeometry = scene.geometry()?;
    let l = (geom.box_size / scene.numerics.dx).round() * scene.numerics.dx;
    let mut obs = TgObserver { rho0: scene.numerics.rho0, e0: None, box_size: l, snapshots: Vec::new() };
    let result = run_scene::<2>(scene, |k| build(scene, &geom, k), &mut obs, out, opts)?;
    let ratio = result.column("energy_ratio");
    let nu = laminar_nu(scene, NEEDS_LAMINAR)?;
    let re = geom.u0 * l / nu;
    let exact_rate = -16.0 * PI * PI * nu / (l * l);
    let rate = log_slope(&ratio);
    summary.metric("reynolds", re)?;
    summary.metric("decay_rate_exact", exact_rate)?;
    // a run stopped before a second output time has no decay rate; its
    // summary names the error that stopped it
    if rate.is_finite() {
        summary.metric("decay_rate", rate)?;
        summary.metric("decay_rate_rel_error", (rate - exact_rate).abs() / exact_rate.abs())?;
    }
    let density = result.column("max_density_error");
    summary.metric("max_density_error", density.iter().fold(0.0f64, |m, p| m.max(p.1)))?;
    if let Some(last) = ratio.last().filter(|l| l.0 > 0.0) {
        let exact = (exact_rate * last.0).exp();
        summary.metric("final_energy_rel_error", (last.1 - exact).abs() / exact)?;
    }
    let mut fig = Figure::new(&format!("taylor-green: kinetic energy, Re = {re:.0}"), "t (s)", "E / E0")
        .with(Series::points("SPH", ratio.clone()))
        .with(Series::line(
            "exp(-16 pi^2 t / Re)",
            ratio.iter().map(|p| (p.0, (exact_rate * p.0).exp())).collect(),
        ));
    fig.y_scale = Scale::Log;
    fig.write(&out.join("energy.svg"))?;
    summary.files.push("energy.svg".into());
    for (k, (t, pts)) in obs.snapshots.iter().enumerate() {
        let file = format!("speed_{k}.svg");
        FieldPlot {
            title: format!("taylor-green speed at t = {t:.3} s"),
            field: "|v| (m/s)".into(),
            points: pts.clone(),
            walls: Vec::new(),
            range: Some((0.0, l, 0.0, l)),
        }
        .write(&out.join(&file))?;
        summary.files.push(file);
    }
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::reference::table;

    #[test]
    fn reference_table_is_the_formula() {
        for r in table(include_str!("../../../data/reference/taylor_green_2d_re100_decay.csv")) {
            let e = (-16.0 * PI * PI * r[0] / 100.0).exp();
            assert!((e - r[2]).abs() < 1e-9, "t {}: {e} vs {}", r[0], r[2]);
        }
    }
}
