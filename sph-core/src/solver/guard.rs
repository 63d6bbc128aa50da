//! The guard: a state with a non-finite value, a particle outside the
//! bounds or a density error over the limit stops the run, naming the
//! first bad particle (the same for any thread count).

use rayon::prelude::*;

use super::OutOfBounds;
use super::{DensityMode, SphState, SphSystem};
use crate::{Boundary, EquationOfState, Kernel, Result, SphError, Vector};

impl<const D: usize, K: Kernel<D>, E: EquationOfState, B: Boundary<D>> SphSystem<D, K, E, B> {
    /// Fluid densities as the guard sees them: integrated, or summed in the
    /// last evaluation (`None` before the first one); for a projection the
    /// density it measured.
    pub(super) fn fluid_density(&self, s: &SphState<D>, i: usize) -> Option<f64> {
        if self.eos.incompressible() {
            // a projection's measured (summation) density of interior particles
            return self.all.rho.get(i).copied();
        }
        match self.config.density {
            DensityMode::Continuity => Some(s.rho[i]),
            DensityMode::Summation { .. } => self.all.rho.get(i).copied(),
        }
    }

    /// Whether the guard's densities are the summed ones of the last
    /// evaluation (summation density under a weakly compressible model),
    /// not a part of the state: then a state that has not been evaluated
    /// is checked without them.
    pub(super) fn guard_reads_summed_density(&self) -> bool {
        !self.eos.incompressible() && matches!(self.config.density, DensityMode::Summation { .. })
    }

    /// Check state `s` after step `step` at time `t`: finite values, inside
    /// the bounds, density error and speed under their limits.
    pub fn check(&self, t: f64, step: u64, s: &SphState<D>) -> Result<()> {
        let rho0 = self.eos.rest_density();
        let max_speed = self.config.max_mach.map(|m| m * self.eos.viscosity_speed(rho0));
        // particles outside the bounds are the guard's only under `Stop`;
        // under `Remove` the simulation takes them out after the check
        let stop_bounds =
            self.config.bounds.as_ref().filter(|_| self.config.out_of_bounds == OutOfBounds::Stop);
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
            if let Some(max) = max_speed {
                if v.norm_squared() > max * max {
                    return Some(bad(
                        i,
                        "speed |v|",
                        format!(
                            "{:.4e} m/s (limit {max:.4e} m/s: {} x the sound speed c0)",
                            v.norm(),
                            self.config.max_mach.unwrap_or(0.0)
                        ),
                    ));
                }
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
            if let Some((lo, hi)) = stop_bounds {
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
        let densities: Option<&[f64]> = if self.eos.incompressible() {
            Some(&self.all.rho)
        } else {
            match self.config.density {
                DensityMode::Continuity => Some(&s.rho),
                DensityMode::Summation { .. } => Some(&self.all.rho),
            }
        };
        let max_err = self.config.max_density_error;
        let bounds = stop_bounds.map(|(lo, hi)| {
            let open: [bool; D] = std::array::from_fn(|k| !self.config.domain.periodic[k]);
            (lo, hi, open)
        });
        let good = |i: usize| -> bool {
            let (x, v) = (&s.pos[i], &s.vel[i]);
            let mut ok = x.iter().all(|c| c.is_finite()) && v.iter().all(|c| c.is_finite());
            if let Some(max) = max_speed {
                ok &= v.norm_squared() <= max * max;
            }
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

    /// The fluid rows of `s` outside [`crate::SphConfig::bounds`] along a
    /// non-periodic axis, in index order (none without bounds).
    pub fn outside(&self, s: &SphState<D>) -> Vec<usize> {
        let Some((lo, hi)) = &self.config.bounds else { return Vec::new() };
        let periodic = self.config.domain.periodic;
        let out = |x: &Vector<D>| (0..D).any(|k| !periodic[k] && (x[k] < lo[k] || x[k] > hi[k]));
        s.pos.par_iter().enumerate().filter(|(_, x)| out(x)).map(|(i, _)| i).collect()
    }

    /// Take the fluid rows `out` (ascending, no repeats) out of the system
    /// and of its state `s`: positions, velocities and densities, their
    /// masses, and the rows of what the pressure model carries to the next
    /// step (a warm start; its wall rows stay). The neighbour lists are
    /// forgotten, as the rows renumber. Returns the masses taken out.
    pub fn remove_fluid(&mut self, s: &mut SphState<D>, out: &[usize]) -> Vec<f64> {
        let nf = self.n_fluid();
        debug_assert!(out.windows(2).all(|w| w[0] < w[1]) && out.last().is_none_or(|&i| i < nf));
        if out.is_empty() {
            return Vec::new();
        }
        let mut keep = vec![true; nf];
        out.iter().for_each(|&i| keep[i] = false);
        fn retain<T>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = keep.iter();
            v.retain(|_| *k.next().unwrap_or(&true));
        }
        let masses = out.iter().map(|&i| self.fluid_mass[i]).collect();
        retain(&mut self.fluid_mass, &keep);
        retain(&mut s.pos, &keep);
        retain(&mut s.vel, &keep);
        retain(&mut s.rho, &keep);
        self.eos.remove_fluid(&keep);
        self.forget_neighbours();
        masses
    }
}
