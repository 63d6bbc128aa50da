//! Neighbour management: the boundary particles at time t, all particles
//! laid out fluid first, and the neighbour lists (Verlet candidates kept
//! while no particle has moved half the skin, filtered each evaluation).

use std::time::Instant;

use rayon::prelude::*;

use super::{DensityMode, SphState, SphSystem};
use crate::boundary::NO_SOURCE;
use crate::{par, Boundary, EquationOfState, Kernel, ParticleKind, Result, SphError, Vector};

/// Where the Verlet candidate lists were built.
#[derive(Debug, Clone, Default)]
pub(super) struct VerletState<const D: usize> {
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

impl<const D: usize> VerletState<D> {
    /// No list is valid any more.
    pub(super) fn forget(&mut self) {
        self.pos.clear();
    }
}

impl<const D: usize, K: Kernel<D>, E: EquationOfState, B: Boundary<D>> SphSystem<D, K, E, B> {
    /// Assemble all particles at time `t` from state `s` and build the
    /// neighbour lists.
    pub(super) fn assemble(&mut self, t: f64, s: &SphState<D>) -> Result<()> {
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
        let (radius, skin, split) = self.search_settings();
        // fluid then boundary particles (large arrays in parallel chunks,
        // see `par`)
        let all = &mut self.all;
        let n = nf + b.len();
        let zero = Vector::<D>::zeros();
        // with room: the mirror ghosts' count varies from step to step
        par::resize_with_room(&mut all.pos, n, zero);
        par::copy(&mut all.pos[..nf], &s.pos);
        par::copy(&mut all.pos[nf..], &b.pos);
        par::resize_with_room(&mut all.vel, n, zero);
        par::copy(&mut all.vel[..nf], &s.vel);
        par::copy(&mut all.vel[nf..], &b.vel);
        par::resize_with_room(&mut all.mass, n, 0.0);
        par::copy(&mut all.mass[..nf], &self.fluid_mass);
        par::copy(&mut all.mass[nf..], &b.mass);
        if self.kind_layout != (nf, nw, n) {
            all.kind.clear();
            par::reserve_with_room(&mut all.kind, n);
            all.kind.resize(nf, ParticleKind::Fluid);
            all.kind.resize(nf + nw, ParticleKind::Wall);
            all.kind.resize(n, ParticleKind::Ghost);
            self.kind_layout = (nf, nw, n);
        }
        par::resize_with_room(&mut all.rho, n, 0.0);
        par::fill(&mut all.rho, 0.0);
        par::resize_with_room(&mut all.p, n, 0.0);
        par::fill(&mut all.p, 0.0);
        par::assign(&mut self.source, &b.source);
        let h = self.config.h;
        let domain = &self.config.domain;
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
                par::assign(&mut v.pos, &all.pos);
                par::assign(&mut v.source, &self.source);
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

    /// The kernel's support radius, the Verlet skin (0: no Verlet lists)
    /// and the split of the rows (see `NeighbourList::build_candidates`).
    fn search_settings(&self) -> (f64, f64, usize) {
        let nf = self.n_fluid();
        let radius = self.kernel.support(self.config.h);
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
        (radius, skin, split)
    }

    /// What the Verlet candidate lists were built from: the position of
    /// every particle (fluid, walls, ghosts) at that search and the
    /// boundary's sources then; both empty where no list is valid. A
    /// checkpoint saves them ([`crate::Continuation`]).
    pub fn neighbour_reference(&self) -> (&[Vector<D>], &[u32]) {
        (&self.verlet.pos, &self.verlet.source)
    }

    /// The drift's shift that the last pressure solve predicted (under an
    /// incompressible scheme with a drift regularisation other than the
    /// transport velocity), which the next drift applies
    /// at the same positions; empty where none is valid. It was computed
    /// from the velocities of that evaluation (a leapfrog's half-step
    /// ones), which a checkpoint does not hold, so it saves the shift.
    pub fn drift_shift(&self) -> &[Vector<D>] {
        if self.shift_valid {
            &self.shift
        } else {
            &[]
        }
    }

    /// Take back a shift that [`Self::drift_shift`] gave (empty: none).
    pub fn restore_drift_shift(&mut self, shift: Vec<Vector<D>>) {
        self.shift_valid = !shift.is_empty();
        self.shift = shift;
    }

    /// Build the candidate lists again from a reference that
    /// [`Self::neighbour_reference`] gave, as the run that saved it had
    /// them: the same search over the same positions, so the same lists
    /// in the same order. An empty reference forgets the lists; one of
    /// another particle count than the boundary gives now is an error.
    pub fn restore_neighbour_reference(&mut self, pos: Vec<Vector<D>>, source: Vec<u32>) -> Result<()> {
        let (radius, skin, split) = self.search_settings();
        if pos.is_empty() || skin == 0.0 {
            self.forget_neighbours();
            return Ok(());
        }
        let nw = self.boundary.n_wall_particles();
        let rows = self.n_fluid() + nw;
        if pos.len() != self.n_fluid() + source.len() || source.len() < nw {
            return Err(SphError::InvalidGeometry(format!(
                "the neighbour reference holds {} positions and {} boundary sources, which do not fit {rows} fluid and wall particles",
                pos.len(),
                source.len()
            )));
        }
        let domain = &self.config.domain;
        self.cells.rebuild(&pos, radius + skin, domain)?;
        self.nlist.build_candidates(&pos, rows, radius + skin, domain, &self.cells, split);
        self.stats.candidate_pairs = self.nlist.n_candidates();
        let v = &mut self.verlet;
        v.pos = pos;
        v.source = source;
        v.rows = rows;
        v.split = split;
        self.evaluated_at = None;
        self.shift_valid = false;
        Ok(())
    }
}
