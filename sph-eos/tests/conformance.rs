//! The conformance suite of the equation-of-state registry: every
//! registered EOS, built from its scene defaults, is checked here, so that
//! registering one is what puts it under test.
//!
//! A pointwise (weakly compressible) EOS must be invertible and
//! thermodynamically consistent on the range a WCSPH run visits
//! (|rho/rho0 - 1| up to 5 %): `density_from_pressure(pressure(rho)) = rho`
//! to 1e-12 relative (round-off of a power and a root), `c^2 = dp/drho` by
//! central differences to 1e-6 (the difference's truncation error at a
//! step of 1e-4 rho0), `p` increasing, and `p(rho0)` the background
//! pressure (0 unless a parameter sets one). An incompressible model must
//! say so and give `rho0` at every pressure, with a positive speed scale
//! for the time step and for the artificial viscosity.

use sph_core::registry::{parse_params, ParamDefault, ParamKind, RawValue};
use sph_core::EquationOfState;
use sph_eos::{AnyEos, EosContext, EOS};

const RHO0: f64 = 1000.0;
const C0: f64 = 20.0;

/// Every entry, built from its defaults (a required parameter at the
/// middle of its range).
fn registered() -> Vec<(&'static str, AnyEos)> {
    EOS.iter()
        .map(|entry| {
            let given: Vec<(&str, RawValue)> = entry
                .spec
                .params
                .iter()
                .filter_map(|p| match (p.default, p.kind) {
                    (ParamDefault::Required, ParamKind::Number { lo, hi }) => Some((
                        p.name,
                        RawValue::Number(if lo > 0.0 { (lo * hi).sqrt() } else { 0.5 * (lo + hi) }),
                    )),
                    _ => None,
                })
                .collect();
            let p = parse_params("methods.eos", &entry.spec, &given).unwrap();
            let eos = (entry.build)(&p, &EosContext { rho0: RHO0, c0: C0 })
                .unwrap_or_else(|e| panic!("{}: its defaults do not build: {e}", entry.spec.name));
            (entry.spec.name, eos)
        })
        .collect()
}

#[test]
fn every_registered_eos_round_trips_or_is_incompressible() {
    let all = registered();
    assert!(all.len() >= 4, "the registry lists {} entries", all.len());
    for (name, eos) in all {
        assert_eq!(eos.rest_density(), RHO0, "{name}: rest density");
        assert!(eos.viscosity_speed(RHO0) > 0.0, "{name}: viscosity speed");
        if eos.incompressible() {
            for p in [-1e4, 0.0, 1.0, 1e5] {
                assert_eq!(
                    eos.density_from_pressure(p),
                    RHO0,
                    "{name}: incompressible, yet rho({p}) != rho0"
                );
            }
            assert!(eos.sound_speed(RHO0) > 0.0, "{name}: no speed scale for the time step");
            println!("{name}: incompressible");
            continue;
        }
        let p0 = eos.pressure(RHO0);
        let mut worst: f64 = 0.0;
        for k in 0..=40 {
            let rho = RHO0 * (0.95 + 0.1 * k as f64 / 40.0);
            let back = eos.density_from_pressure(eos.pressure(rho));
            worst = worst.max((back / rho - 1.0).abs());
            let d = 1e-4 * RHO0;
            let (lo, hi) = (eos.pressure(rho - d), eos.pressure(rho + d));
            assert!(hi > lo, "{name}: p not increasing at rho = {rho}");
            let c2 = eos.sound_speed(rho).powi(2);
            let dpdrho = (hi - lo) / (2.0 * d);
            assert!(
                (c2 / dpdrho - 1.0).abs() < 1e-6,
                "{name}: c^2 = {c2}, dp/drho = {dpdrho} at rho = {rho}"
            );
        }
        assert!(worst < 1e-12, "{name}: rho(p(rho)) off by {worst:e}");
        assert!(p0.abs() < 1e-9 * RHO0 * C0 * C0, "{name}: p(rho0) = {p0} with no background pressure");
        println!("{name}: round trip within {worst:e}");
    }
}
