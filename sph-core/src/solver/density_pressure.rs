//! Densities and pressures of all particles, with what the pressure model
//! and the pressure gradient need: no-slip wall velocities, the predicted
//! velocity of a projection, the Bonet-Lok gradient correction.

use rayon::prelude::*;

use super::{DensityMode, PressureGradient, SphState, SphSystem};
use crate::eos::PressureContext;
use crate::integrate::OdeState;
use crate::pair_loops::bonet_lok;
use crate::{
    par, Boundary, Domain, EquationOfState, Kernel, MirrorPressure, NeighbourList, PairGeometry, Result,
    Slip, Vector, WallPressure,
};

impl<const D: usize, K: Kernel<D>, E: EquationOfState, B: Boundary<D>> SphSystem<D, K, E, B> {
    /// Densities and pressures of all particles.
    pub(super) fn densities_and_pressures(&mut self, t: f64, s: &SphState<D>, dt: f64) -> Result<()> {
        let nf = self.n_fluid();
        let nw = self.boundary.n_wall_particles();
        let rho0 = self.eos.rest_density();
        let projection = self.eos.incompressible();
        match self.config.density {
            // a projection is incompressible: every density is rho0 (it
            // reports the compression it measures instead, see `evaluate`)
            _ if projection => self.all.rho[..nf + nw].fill(rho0),
            DensityMode::Continuity => par::copy(&mut self.all.rho[..nf + nw], &s.rho),
            DensityMode::Summation { clamp } => {
                // seed eq. (13) with the kernel values of the neighbour list
                let (nl, mass) = (&self.nlist, &self.all.mass);
                let self_term = self.kernel.w(0.0, self.config.h);
                self.all.rho[..nf + nw].par_iter_mut().enumerate().with_max_len(par::ROWS_PER_TASK).for_each(
                    |(i, rho)| {
                        let mut s = mass[i] * self_term;
                        for (&j, &w) in nl.neighbours(i).iter().zip(nl.kernel_values(i)) {
                            s += mass[j as usize] * w;
                        }
                        *rho = if clamp && i < nf { s.max(rho0) } else { s };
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
        if let Some(slip) = self.wall_viscous_slip() {
            self.extrapolate_wall_velocities(slip);
        }
        self.mirror_offsets();
        if self.eos.incompressible() {
            self.predict_velocity(s, dt)?;
            if self.shift_in_prediction() {
                self.predict_shift();
            }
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
            mirror_offset: &self.mirror_dp,
            mirror_reflection: &self.mirror_r,
            predicted_velocity: if self.eos.incompressible() { Some(&self.predicted) } else { None },
            velocity: &self.all.vel,
            shift: if self.shift_valid { &self.shift } else { &[] },
            self_kernel: self.kernel.w(0.0, self.config.h),
            gravity: self.config.gravity,
            difference_gradient: self.difference_gradient(),
            dt,
            step: self.step,
        };
        self.eos.update_pressure(&ctx, &mut self.all.p)?;
        if let Some(it) = self.eos.last_iterations() {
            self.stats.pressure_solves += 1;
            self.stats.pressure_iterations += it as u64;
            self.stats.pressure_iterations_max = self.stats.pressure_iterations_max.max(it as u64);
        }
        if !projection && matches!(self.boundary.wall_pressure(), WallPressure::Extrapolated(_)) {
            self.extrapolate_wall_pressures(t);
        }
        if self.difference_gradient() {
            self.gradient_correction();
        }
        self.mirror_pressures(projection);
        Ok(())
    }

    /// The pressure offset `p_g - p_i` of each mirror image `g` of fluid
    /// particle `i` into `mirror_dp`, as the boundary's [`MirrorPressure`]
    /// says: `rho_i g . (x_g - x_i)` for the hydrostatic image (the
    /// pressure of a column under gravity at the mirrored point), none
    /// (empty) for mirrors that copy their source's pressure.
    fn mirror_offsets(&mut self) {
        let nf = self.n_fluid();
        let nw = self.boundary.n_wall_particles();
        self.mirror_dp.clear();
        if self.boundary.mirror_pressure() != MirrorPressure::Hydrostatic || self.source.len() <= nw {
            return;
        }
        let g = self.config.gravity;
        let (pos, rho) = (&self.all.pos, &self.all.rho);
        par::reserve_with_room(&mut self.mirror_dp, self.source.len());
        self.mirror_dp.resize(nw, 0.0);
        self.mirror_dp.extend(self.source.iter().enumerate().skip(nw).map(|(k, &src)| {
            let (i, m) = (src as usize, nf + k);
            rho[i] * g.dot(&(pos[m] - pos[i]))
        }));
    }

    /// Pressure and density of each mirror image `g` of fluid particle
    /// `i`: `p_g = p_i + mirror_dp` (see [`Self::mirror_offsets`]). A
    /// weakly compressible image takes `rho_g = rho(p_g)` (where that
    /// pressure is a tension beyond the EOS's range, the image keeps the
    /// source's density). Under a projection every density stays `rho0`:
    /// the pressure model has solved with the offsets on its known side.
    fn mirror_pressures(&mut self, projection: bool) {
        let nf = self.n_fluid();
        let nw = self.boundary.n_wall_particles();
        for (k, &src) in self.source.iter().enumerate().skip(nw) {
            let (i, m) = (src as usize, nf + k);
            let Some(&dp) = self.mirror_dp.get(k) else {
                self.all.p[m] = self.all.p[i];
                continue;
            };
            let p = self.all.p[i] + dp;
            self.all.p[m] = p;
            if projection {
                continue;
            }
            // a tension beyond the EOS's range keeps the source's density
            let rho = self.eos.density_from_pressure(p);
            if rho.is_finite() && rho > 0.0 {
                self.all.rho[m] = rho;
            }
        }
    }

    /// The wall velocity the viscous terms see, if it is not the wall's
    /// own: the boundary's slip under the generalized wall condition, no
    /// slip for a viscosity that asks for no-slip walls.
    pub(super) fn wall_viscous_slip(&self) -> Option<Slip> {
        match self.boundary.wall_pressure() {
            WallPressure::Extrapolated(slip) => Some(slip),
            WallPressure::OwnDensity if self.config.viscosity.no_slip_walls() => Some(Slip::NoSlip),
            WallPressure::OwnDensity => None,
        }
    }

    /// Wall velocities for the viscous terms, Adami, Hu & Adams (2012), J.
    /// Comput. Phys. 231:7057, eqs. (22)-(23): with
    /// `v~ = sum_f v_f W_wf / sum_f W_wf` the fluid velocity interpolated at
    /// the wall particle, it moves with `2 v_w - v~` for no slip, so that
    /// the velocity vanishes (relative to the wall) at the wall surface
    /// rather than at the wall particles. For free slip it takes the
    /// tangential part of `v~` and the normal part of its own velocity,
    /// `v~ - ((v~ - v_w) . n) n`, with the wall normal estimated from its
    /// fluid neighbours, `n = sum_f (x_f - x_w) W_wf / |...|`: no shear
    /// from the wall, while a fluid particle that moves towards it still
    /// feels an artificial viscosity. Continuity uses the wall's own
    /// velocity.
    pub(super) fn extrapolate_wall_velocities(&mut self, slip: Slip) {
        let nf = self.n_fluid();
        let nw = self.boundary.n_wall_particles();
        let (all, nl, domain) = (&self.all, &self.nlist, &self.config.domain);
        self.wall_visc_vel.resize(nw, Vector::<D>::zeros());
        self.wall_visc_vel.par_iter_mut().enumerate().for_each(|(k, out)| {
            let i = nf + k;
            let (mut num, mut den, mut toward) = (Vector::<D>::zeros(), 0.0, Vector::<D>::zeros());
            for (&j, &w) in nl.neighbours(i).iter().zip(nl.kernel_values(i)) {
                let j = j as usize;
                if j < nf {
                    num += all.vel[j] * w;
                    den += w;
                    toward += domain.min_image(all.pos[j] - all.pos[i]) * w;
                }
            }
            let vw = all.vel[i];
            *out = match slip {
                _ if den <= 0.0 => vw,
                Slip::NoSlip => vw * 2.0 - num / den,
                Slip::FreeSlip => {
                    let vf = num / den;
                    match toward.try_normalize(0.0) {
                        Some(n) => vf - n * (vf - vw).dot(&n),
                        None => vw,
                    }
                }
            };
        });
    }

    /// The generalized wall condition, Adami, Hu & Adams (2012), eq. (27)
    /// ([`WallPressure::Extrapolated`]): each wall particle's pressure
    /// from its fluid neighbours at time `t`,
    /// `p_w = (sum_f p_f W_wf + (g - a_w) . sum_f rho_f (x_w - x_f) W_wf) / sum_f W_wf`,
    /// clamped at `p_w >= 0` (0 without fluid neighbours), and its density
    /// from the inverse EOS.
    pub(super) fn extrapolate_wall_pressures(&mut self, t: f64) {
        let nf = self.n_fluid();
        let nw = self.boundary.n_wall_particles();
        let (all, nl, domain, eos) = (&mut self.all, &self.nlist, &self.config.domain, &self.eos);
        let (gravity, boundary) = (self.config.gravity, &self.boundary);
        let (pos, rho) = (&all.pos, &all.rho);
        let (p_fluid, p_wall) = all.p.split_at_mut(nf);
        p_wall[..nw].par_iter_mut().enumerate().with_max_len(par::ROWS_PER_TASK).for_each(|(k, out)| {
            let i = nf + k;
            let g = gravity - boundary.wall_acceleration(k, t);
            let (mut sw, mut num) = (0.0, 0.0);
            for (&j, &w) in nl.neighbours(i).iter().zip(nl.kernel_values(i)) {
                let j = j as usize;
                if j < nf {
                    sw += w;
                    num += (p_fluid[j] + rho[j] * g.dot(&domain.min_image(pos[i] - pos[j]))) * w;
                }
            }
            *out = if sw > 0.0 { (num / sw).max(0.0) } else { 0.0 };
        });
        let rho0 = eos.rest_density();
        all.rho[nf..nf + nw]
            .par_iter_mut()
            .zip(&all.p[nf..nf + nw])
            .with_max_len(par::ROWS_PER_TASK)
            .for_each(|(r, &p)| *r = if p > 0.0 { eos.density_from_pressure(p) } else { rho0 });
    }

    /// True where the pressure gradient is the corrected difference form.
    pub(super) fn difference_gradient(&self) -> bool {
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
    pub(super) fn gradient_correction(&mut self) {
        let nf = self.n_fluid();
        let (all, nl, domain) = (&self.all, &self.nlist, &self.config.domain);
        self.grad_correction.resize(nf, nalgebra::SMatrix::<f64, D, D>::identity());
        self.grad_correction.par_iter_mut().enumerate().for_each(|(i, out)| {
            let m = moment_matrix(nl, domain, i, |j| (all.pos[j], all.mass[j] / all.rho[j]), |_, _, _| {});
            *out = bonet_lok(&m);
        });
    }

    /// The renormalised density gradient of every fluid row (Antuono et
    /// al. 2010, eq. 7), from the drift loop's records (`pair_data`, which
    /// [`Self::gather`] has filled from `all`):
    /// `<grad rho>^L_i = L_i sum_j V_j (rho_j - rho_i) grad W_ij` with the
    /// Bonet & Lok matrix `L_i = (sum_j V_j grad W_ij (x_j - x_i)^T)^-1`
    /// (the identity where it cannot be inverted), over all neighbours.
    /// The records hold each particle's position, density and volume in
    /// one place, which this loop over the neighbours reads at random.
    ///
    /// With `keep_moments` the matrices before inversion are kept in
    /// `moments` for the drift loop, whose delta-plus shifting reads the
    /// same matrix (its `B_i`, [`crate::regularisation::DeltaPlusShifting`])
    /// instead of summing it again pair by pair.
    pub(super) fn renormalised_density_gradient(&mut self, keep_moments: bool) {
        let nf = self.n_fluid();
        let (data, nl, domain) = (&self.pair_data, &self.nlist, &self.config.domain);
        self.density_gradient.resize(nf, Vector::<D>::zeros());
        let row = |i: usize, out: &mut Vector<D>| {
            let rho_i = data[i].rho;
            let mut g = Vector::<D>::zeros();
            let m = moment_matrix(
                nl,
                domain,
                i,
                |j| (data[j].x, data[j].vol),
                |j, grad, vj| g += grad * (vj * (data[j].rho - rho_i)),
            );
            *out = bonet_lok(&m) * g;
            m
        };
        if keep_moments {
            self.moments.resize(nf, nalgebra::SMatrix::<f64, D, D>::zeros());
            self.density_gradient
                .par_iter_mut()
                .zip(self.moments.par_iter_mut())
                .enumerate()
                .with_max_len(par::ROWS_PER_TASK)
                .for_each(|(i, (out, m))| *m = row(i, out));
        } else {
            self.moments.clear();
            self.density_gradient.par_iter_mut().enumerate().with_max_len(par::ROWS_PER_TASK).for_each(
                |(i, out)| {
                    row(i, out);
                },
            );
        }
    }

    /// `u* = v + dt a*` with every term but pressure (for projections).
    ///
    /// Wall particles keep their own velocity. A mirror image `g` of fluid
    /// particle `i` takes its own (mirrored) velocity plus its share of
    /// `dt a*_i`: the image's acceleration is its source's, mirrored, the
    /// same relation its velocity and position have. Under hydrostatic
    /// image pressures ([`MirrorPressure::Hydrostatic`]) gravity is not
    /// mirrored, `u*_g = v_g + dt (R (a*_i - g) + g)` with `R` the
    /// reflection (kept for the pressure model,
    /// [`crate::PressureContext::mirror_reflection`]): the image's
    /// pressure gradient, continued across the wall, is not mirrored
    /// either, so that in still water `u*_g = u*_i` and the mirror pairs
    /// ask for no more than the hydrostatic pressure.
    pub(super) fn predict_velocity(&mut self, s: &SphState<D>, dt: f64) -> Result<()> {
        let mut r = std::mem::take(&mut self.scratch);
        if r.vel.len() != s.vel.len() {
            r = s.zeros_like();
        }
        self.force_pass(&mut r.vel, false, dt)?;
        self.predicted.clear();
        self.predicted.extend_from_slice(&self.all.vel);
        for (u, a) in self.predicted.iter_mut().zip(&r.vel) {
            *u += a * dt;
        }
        let nf = self.n_fluid();
        let nw = self.boundary.n_wall_particles();
        let g = if self.boundary.mirror_pressure() == MirrorPressure::Hydrostatic {
            self.config.gravity
        } else {
            Vector::<D>::zeros()
        };
        self.mirror_r.clear();
        if self.source.len() > nw {
            par::reserve_with_room(&mut self.mirror_r, self.source.len());
            let boundary = &self.boundary;
            self.mirror_r.extend((0..self.source.len()).map(|k| {
                let mut r = nalgebra::SMatrix::<f64, D, D>::zeros();
                for c in 0..D {
                    let mut e = Vector::<D>::zeros();
                    e[c] = 1.0;
                    r.set_column(c, &boundary.mirror_vector(k, e));
                }
                r
            }));
        }
        for (k, &src) in self.source.iter().enumerate().skip(nw) {
            let a = r.vel[src as usize];
            self.predicted[nf + k] += (self.mirror_r[k] * (a - g) + g) * dt;
        }
        self.scratch = r;
        Ok(())
    }

    /// Whether the pressure solve of an incompressible model sees the
    /// regularisation's drift correction ([`PressureContext::shift`]):
    /// under an incompressible model with XSPH, shifting or delta-plus
    /// shifting on, and without the transport-velocity formulation (whose
    /// `dv~` needs the step's pressure field).
    ///
    /// A shift `du_i` moves particles by `dt du_i` on top of the velocity
    /// the solve made divergence-free, and so compresses or dilates the
    /// fluid by `dt sum_j m_j (du_i - du_j) . grad W_ij` unless the solve
    /// sees it (applied after the solve, delta-plus shifting was the
    /// larger part of DFSPH's density error on the default dam break). So
    /// the density the solve makes `rho0` is that of the positions the
    /// step reaches, with the drift velocity `u* + dt a(p) + du`, and the
    /// drift applies the same `du`, computed once at the solve's positions
    /// ([`SphSystem::predict_shift`]). The divergence-free part of DFSPH
    /// sees the velocity alone. XSPH is evaluated at `u*`, not at the
    /// half-step velocity of the drift. A choice of this code: Sun et al.
    /// (2017) neglect the shift in the continuity equation of their weakly
    /// compressible model.
    pub(super) fn shift_in_prediction(&self) -> bool {
        let reg = &self.config.regularisation;
        self.eos.incompressible() && reg.is_active() && reg.transport_velocity.is_none()
    }

    /// The drift correction `du = dx/dt - u*` of the fluid at the
    /// predicted velocity `u*`, into [`SphSystem::shift`] (valid until
    /// the positions change).
    fn predict_shift(&mut self) {
        let t0 = std::time::Instant::now();
        let nf = self.n_fluid();
        let mut r = std::mem::take(&mut self.scratch);
        std::mem::swap(&mut self.all.vel, &mut self.predicted);
        self.drift_pass(&mut r);
        std::mem::swap(&mut self.all.vel, &mut self.predicted);
        self.shift.resize(nf, Vector::<D>::zeros());
        self.shift.par_iter_mut().zip(&self.predicted[..nf]).zip(&r.pos[..nf]).for_each(|((du, u), dx)| {
            *du = dx - u;
        });
        self.scratch = r;
        self.shift_valid = true;
        self.stats.t_drift += t0.elapsed().as_secs_f64();
    }
}

/// The moment matrix of row `i`, `B_i = sum_j V_j grad W_ij (x_j - x_i)^T`
/// (Bonet & Lok 1999), from each particle's position and volume
/// `at(j) = (x_j, V_j)`, calling `each(j, grad W_ij, V_j)` for every
/// neighbour on the way.
fn moment_matrix<const D: usize>(
    nl: &NeighbourList,
    domain: &Domain<D>,
    i: usize,
    at: impl Fn(usize) -> (Vector<D>, f64),
    mut each: impl FnMut(usize, Vector<D>, f64),
) -> nalgebra::SMatrix<f64, D, D> {
    let periodic = domain.any_periodic();
    let x_i = at(i).0;
    let mut m = nalgebra::SMatrix::<f64, D, D>::zeros();
    for (&j, &fac) in nl.neighbours(i).iter().zip(nl.grad_factors(i)) {
        let j = j as usize;
        let (x_j, vj) = at(j);
        let mut d = x_i - x_j;
        if periodic {
            d = domain.min_image(d);
        }
        let grad = d * fac;
        // grad W_ij (x_j - x_i)^T = (d fac)(-d)^T, the order of operations
        // of `DeltaPlusShifting::pair`, which sums the same matrix where
        // this pass does not run
        m -= grad * d.transpose() * vj;
        each(j, grad, vj);
    }
    m
}
