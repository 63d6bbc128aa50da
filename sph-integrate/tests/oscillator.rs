//! Conformance of every integrator on the harmonic oscillator
//! `x'' = -omega^2 x` (exact solution `x = cos(omega t)`).

use sph_core::{DynamicalSystem, Integrator, OdeState, Result};
use sph_integrate::{AnyIntegrator, Euler, Leapfrog, Rk4};

#[derive(Clone, Debug)]
struct Xv {
    x: f64,
    v: f64,
}

impl OdeState for Xv {
    fn axpy(&mut self, a: f64, r: &Self) {
        self.x += a * r.x;
        self.v += a * r.v;
    }
    fn kick(&mut self, a: f64, r: &Self) {
        self.v += a * r.v;
    }
    fn drift(&mut self, a: f64, r: &Self) {
        self.x += a * r.x;
    }
    fn zeros_like(&self) -> Self {
        Xv { x: 0.0, v: 0.0 }
    }
    fn assign(&mut self, o: &Self) {
        *self = o.clone();
    }
}

struct Oscillator {
    omega: f64,
}

impl DynamicalSystem for Oscillator {
    type State = Xv;
    fn rate(&mut self, _t: f64, _dt: f64, s: &Xv, r: &mut Xv) -> Result<()> {
        r.x = s.v;
        r.v = -self.omega * self.omega * s.x;
        Ok(())
    }
}

fn run<I: Integrator<Xv>>(mut integ: I, dt: f64, t_end: f64) -> Xv {
    let mut sys = Oscillator { omega: 2.0 };
    let mut s = Xv { x: 1.0, v: 0.0 };
    let n = (t_end / dt).round() as usize;
    for k in 0..n {
        integ.step(&mut sys, k as f64 * dt, dt, &mut s).unwrap();
    }
    s
}

fn error(s: &Xv, t: f64) -> f64 {
    let w: f64 = 2.0;
    ((s.x - (w * t).cos()).powi(2) + (s.v / w + (w * t).sin()).powi(2)).sqrt()
}

/// Observed order from the errors at dt and dt/2, dt/4 (least squares).
fn observed_order(make: impl Fn() -> AnyIntegrator<Xv>, dt0: f64) -> f64 {
    let t_end = 2.0;
    let dts = [dt0, dt0 / 2.0, dt0 / 4.0, dt0 / 8.0];
    let errs: Vec<f64> = dts.iter().map(|&dt| error(&run(make(), dt, t_end), t_end)).collect();
    let xs: Vec<f64> = dts.iter().map(|d| d.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let mx = xs.iter().sum::<f64>() / 4.0;
    let my = ys.iter().sum::<f64>() / 4.0;
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

/// Every registered integrator shows its stated order on the oscillator.
/// The first step is chosen by the order so that the errors at dt0 / 8
/// stay far above round-off and dt0 is in the asymptotic range.
#[test]
fn every_registered_integrator_has_its_order() {
    assert!(!sph_integrate::INTEGRATORS.is_empty());
    for e in sph_integrate::INTEGRATORS {
        let dt0 = match e.order {
            1 => 1e-3,
            2 => 1e-2,
            _ => 2e-2,
        };
        let order = observed_order(|| AnyIntegrator::by_name(e.spec.name).unwrap(), dt0);
        println!("{}: observed order {order:.3}", e.spec.name);
        assert!(
            (order - e.order as f64).abs() <= 0.15,
            "{}: observed order {order}, expected {}",
            e.spec.name,
            e.order
        );
    }
}

fn energy(s: &Xv) -> f64 {
    0.5 * s.v * s.v + 0.5 * 4.0 * s.x * s.x
}

#[test]
fn leapfrog_energy_is_bounded_while_euler_grows() {
    let dt = 0.01;
    let steps = 100_000;
    let e0 = energy(&Xv { x: 1.0, v: 0.0 });
    let mut sys = Oscillator { omega: 2.0 };
    let (mut lf, mut eu) = (Leapfrog::default(), Euler::default());
    let (mut s_lf, mut s_eu) = (Xv { x: 1.0, v: 0.0 }, Xv { x: 1.0, v: 0.0 });
    let mut max_dev_first_half: f64 = 0.0;
    let mut max_dev_second_half: f64 = 0.0;
    let mut euler_at_half = 0.0;
    for k in 0..steps {
        let t = k as f64 * dt;
        lf.step(&mut sys, t, dt, &mut s_lf).unwrap();
        eu.step(&mut sys, t, dt, &mut s_eu).unwrap();
        let dev = (energy(&s_lf) / e0 - 1.0).abs();
        if k < steps / 2 {
            max_dev_first_half = max_dev_first_half.max(dev);
        } else {
            max_dev_second_half = max_dev_second_half.max(dev);
        }
        if k == steps / 2 {
            euler_at_half = energy(&s_eu) / e0;
        }
    }
    // Leapfrog: bounded O((omega dt)^2) oscillation, no secular drift.
    assert!(max_dev_first_half < 1e-3, "leapfrog energy error {max_dev_first_half}");
    assert!(
        max_dev_second_half <= 1.01 * max_dev_first_half,
        "leapfrog energy drifts: {max_dev_first_half} then {max_dev_second_half}"
    );
    // Euler: energy multiplied by (1 + omega^2 dt^2) each step.
    let euler_end = energy(&s_eu) / e0;
    assert!(
        euler_at_half > 2.0 && euler_end > euler_at_half * 2.0,
        "euler energy {euler_at_half} -> {euler_end}"
    );
}

#[test]
fn rk4_matches_exact_solution_closely() {
    let s = run(Rk4::default(), 1e-2, 2.0);
    assert!(error(&s, 2.0) < 1e-8);
}

#[test]
fn unknown_integrator_lists_the_known() {
    let e = AnyIntegrator::<Xv>::by_name("verlet").unwrap_err().to_string();
    assert!(e.contains("leapfrog, rk4, euler") && e.contains("methods.integrator"), "{e}");
}
