//! Neighbour search: a cell-linked list with a counting sort, a compressed
//! neighbour list built from it in parallel, and a brute-force search kept as
//! the test reference.
//!
//! The cell size is at least the search radius (the kernel support), so the
//! neighbours of a particle lie in its own cell and the `3^D - 1` cells
//! around it. Particles are bucketed by a stable counting sort, so within a
//! cell they appear in increasing index order and every neighbour list comes
//! out in the same order whatever the number of threads.

use rayon::prelude::*;

use crate::{Domain, Kernel, Result, SphError, Vector};

/// Rows handled by one parallel task when filling the neighbour list.
const BLOCK: usize = 256;

/// Most cells per particle a cell list may span (above [`MIN_CELL_CAP`]).
/// A tank, a channel or a bolus spans about one cell per particle; 32
/// leaves room for sparse scenes.
pub const MAX_CELLS_PER_PARTICLE: usize = 32;

/// Cells a cell list may always span, whatever the particle count (4 M:
/// 32 MB of cell offsets).
pub const MIN_CELL_CAP: usize = 1 << 22;

/// A point in short scientific form, for messages.
fn short_vec<const D: usize>(x: &[f64; D]) -> String {
    let parts: Vec<String> = x.iter().map(|v| format!("{v:.3e}")).collect();
    format!("({})", parts.join(", "))
}

/// Cell-linked list over a set of positions.
#[derive(Debug, Clone, Default)]
pub struct CellList<const D: usize> {
    grid: Grid<D>,
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for cell `c`.
    cell_start: Vec<usize>,
    /// Particle indices in cell order.
    sorted: Vec<u32>,
    /// Linear cell index of each particle.
    cell_of: Vec<usize>,
    /// Scratch for the counting sort.
    fill: Vec<usize>,
}

/// Geometry of the cell grid.
#[derive(Debug, Clone, Copy)]
struct Grid<const D: usize> {
    origin: [f64; D],
    cell_size: [f64; D],
    dims: [usize; D],
    periodic: [bool; D],
}

impl<const D: usize> Default for Grid<D> {
    fn default() -> Self {
        Self { origin: [0.0; D], cell_size: [1.0; D], dims: [1; D], periodic: [false; D] }
    }
}

impl<const D: usize> Grid<D> {
    #[inline]
    fn cell_coords(&self, x: &Vector<D>) -> [usize; D] {
        let mut c = [0usize; D];
        for k in 0..D {
            let mut f = ((x[k] - self.origin[k]) / self.cell_size[k]).floor();
            if self.periodic[k] {
                f = f.rem_euclid(self.dims[k] as f64);
            }
            c[k] = (f.max(0.0) as usize).min(self.dims[k] - 1);
        }
        c
    }

    #[inline]
    fn linear(&self, c: &[usize; D]) -> usize {
        let mut idx = 0;
        for k in (0..D).rev() {
            idx = idx * self.dims[k] + c[k];
        }
        idx
    }
}

impl<const D: usize> CellList<D> {
    /// Bucket `pos` into cells of size >= `radius`.
    ///
    /// Along periodic axes of `domain` the box is split into whole cells (at
    /// least 3, else an error); along open axes the cells cover the bounding
    /// box of the positions.
    pub fn build(pos: &[Vector<D>], radius: f64, domain: &Domain<D>) -> Result<Self> {
        let mut cl = Self::default();
        cl.rebuild(pos, radius, domain)?;
        Ok(cl)
    }

    /// Rebuild in place, reusing allocations.
    pub fn rebuild(&mut self, pos: &[Vector<D>], radius: f64, domain: &Domain<D>) -> Result<()> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(SphError::invalid("search radius", radius, "must be finite and > 0"));
        }
        if pos.len() >= u32::MAX as usize {
            return Err(SphError::InvalidGeometry(format!(
                "{} particles: at most {} are supported",
                pos.len(),
                u32::MAX - 1
            )));
        }
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        for (i, x) in pos.iter().enumerate() {
            for k in 0..D {
                if !x[k].is_finite() {
                    return Err(SphError::Unstable {
                        time: f64::NAN,
                        step: 0,
                        particle: i,
                        quantity: "position",
                        value: format!("{:?}", x.as_slice()),
                    });
                }
                lo[k] = lo[k].min(x[k]);
                hi[k] = hi[k].max(x[k]);
            }
        }
        // the cell array is bounded by the particle count, so that
        // scattered particles (a run going unstable within a step, before
        // the guard sees it) give an error instead of a huge allocation
        let max_cells = (MAX_CELLS_PER_PARTICLE * pos.len()).max(MIN_CELL_CAP);
        let mut total: usize = 1;
        for k in 0..D {
            self.grid.periodic[k] = domain.periodic[k];
            if domain.periodic[k] {
                let l = domain.length(k);
                let n = (l / radius).floor();
                let n = if n <= max_cells as f64 { n as usize } else { max_cells + 1 };
                if n < 3 {
                    return Err(SphError::invalid(
                        format!("domain length along axis {k}"),
                        l,
                        format!("a periodic axis must be at least 3 search radii ({radius}) long"),
                    ));
                }
                self.grid.origin[k] = domain.lo[k];
                self.grid.cell_size[k] = l / n as f64;
                self.grid.dims[k] = n;
            } else {
                if pos.is_empty() {
                    lo[k] = 0.0;
                    hi[k] = 0.0;
                }
                // in f64 first: a span of more than 2^64 radii would
                // saturate the cast and wrap the + 1 to 0 cells
                let n = ((hi[k] - lo[k]) / radius).floor() + 1.0;
                let n = if n <= max_cells as f64 { n as usize } else { max_cells + 1 };
                self.grid.origin[k] = lo[k];
                self.grid.cell_size[k] = radius;
                self.grid.dims[k] = n;
            }
            total = total.checked_mul(self.grid.dims[k]).filter(|&t| t <= max_cells).ok_or_else(|| {
                SphError::InvalidGeometry(format!(
                    "the particles span more than {max_cells} cells of size {radius:.3e} (bounding box {} to {}): \
                     they have scattered, or the scene is mostly empty space",
                    short_vec(&lo),
                    short_vec(&hi),
                ))
            })?;
        }
        crate::par::resize_with_room(&mut self.cell_of, pos.len(), 0);
        let grid = self.grid;
        self.cell_of
            .par_iter_mut()
            .zip(pos.par_iter())
            .for_each(|(c, x)| *c = grid.linear(&grid.cell_coords(x)));
        // Stable counting sort.
        self.cell_start.clear();
        // the cells follow the particles' bounding box, which a spreading
        // fluid widens: room for twice as many (the cells are a few times
        // fewer than the particles)
        if self.cell_start.capacity() < total + 1 {
            self.cell_start.reserve_exact(2 * (total + 1));
        }
        self.cell_start.resize(total + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c + 1] += 1;
        }
        for c in 0..total {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.clear();
        crate::par::resize_with_room(&mut self.sorted, pos.len(), 0);
        self.fill.clear();
        if self.fill.capacity() < total {
            self.fill.reserve_exact(2 * total);
        }
        self.fill.extend_from_slice(&self.cell_start[..total]);
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.sorted[self.fill[c]] = i as u32;
            self.fill[c] += 1;
        }
        Ok(())
    }

    /// Number of cells.
    pub fn n_cells(&self) -> usize {
        self.cell_start.len().saturating_sub(1)
    }

    /// Particle indices in cell order (a permutation of `0..n`).
    pub fn cell_order(&self) -> &[u32] {
        &self.sorted
    }

    /// Call `f(j)` for every particle `j` in the cells around `x` (its own
    /// cell and the adjacent ones): a superset of the neighbours within the
    /// search radius, in a fixed order.
    #[inline]
    pub fn for_each_candidate(&self, x: &Vector<D>, mut f: impl FnMut(usize)) {
        self.for_each_candidate_run(x, true, |js| js.iter().for_each(|&j| f(j as usize)));
    }

    /// The candidates of [`CellList::for_each_candidate`], in the same
    /// order, as runs of consecutive entries of the cell order: the cells
    /// along axis 0 are adjacent in it (axis 0 varies fastest in the
    /// linear cell index), so each of the `3^(D-1)` rows of the stencil is
    /// one run unless it wraps around a periodic axis 0. With `merge`
    /// false each cell is a run of its own: its particles in increasing
    /// index order (the counting sort is stable).
    #[inline]
    pub fn for_each_candidate_run(&self, x: &Vector<D>, merge: bool, mut f: impl FnMut(&[u32])) {
        let g = &self.grid;
        let c = g.cell_coords(x);
        let n_rows = 3usize.pow(D as u32 - 1);
        let dim0 = g.dims[0] as isize;
        let (lo0, hi0) = (c[0] as isize - 1, c[0] as isize + 1);
        // a periodic axis 0 of at least 3 cells wraps at most one cell
        let wraps = g.periodic[0] && (lo0 < 0 || hi0 >= dim0);
        let (lo0, hi0) = (lo0.max(0) as usize, hi0.min(dim0 - 1) as usize);
        'rows: for o in 0..n_rows {
            let mut rem = o;
            let mut nc = c;
            for k in 1..D {
                let off = (rem % 3) as isize - 1;
                rem /= 3;
                let v = c[k] as isize + off;
                let dim = g.dims[k] as isize;
                nc[k] = if g.periodic[k] {
                    v.rem_euclid(dim) as usize
                } else if v < 0 || v >= dim {
                    continue 'rows;
                } else {
                    v as usize
                };
            }
            if wraps || !merge {
                for off in -1..=1isize {
                    let v = c[0] as isize + off;
                    if !g.periodic[0] && (v < 0 || v >= dim0) {
                        continue;
                    }
                    nc[0] = v.rem_euclid(dim0) as usize;
                    let cell = g.linear(&nc);
                    f(&self.sorted[self.cell_start[cell]..self.cell_start[cell + 1]]);
                }
            } else {
                nc[0] = lo0;
                let first = g.linear(&nc);
                nc[0] = hi0;
                let last = g.linear(&nc);
                f(&self.sorted[self.cell_start[first]..self.cell_start[last + 1]]);
            }
        }
    }
}

/// Neighbour lists of a set of rows: the neighbours of row `i` are
/// `neighbours(i)`, every `j != i` with `|x_i - x_j| < radius`
/// (minimum-image distance along periodic axes), in a fixed order (the cell
/// order of the search), so that every pair loop over them gives the same
/// result whatever the number of threads.
///
/// Built with [`NeighbourList::build_with_kernel`] or
/// [`NeighbourList::filter_with_kernel`] it also keeps, per pair, the kernel
/// value `W_ij` and the gradient factor `(dW/dr)/r` (so that
/// `grad W_ij = r_ij (dW/dr)/r`): the pair loops of a step then evaluate the
/// kernel once per pair, here.
///
/// **Verlet lists.** [`NeighbourList::build_candidates`] keeps, per row,
/// the candidates within a larger radius `kappa h + skin` (Verlet 1967,
/// Phys. Rev. 159:98); [`NeighbourList::filter_with_kernel`] then takes the
/// pairs within `kappa h` from those candidates alone, without the cell
/// list, and stays exact as long as no particle has moved more than
/// `skin / 2` since the candidates were built (two particles closing in on
/// each other then close the gap by at most `skin`). The caller tracks the
/// displacements (the solver does, see `SphConfig::neighbour_skin`).
///
/// Rows are stored in blocks of 256, each filled by one parallel task and
/// kept where it was written (no gather into one array).
#[derive(Debug, Clone, Default)]
pub struct NeighbourList {
    blocks: Vec<Block>,
    rows: usize,
    pairs: usize,
    with_kernel: bool,
    /// Number of positions the candidates were built on (`None`: no
    /// candidate lists).
    candidates_for: Option<usize>,
    /// Candidates per row each block has room for (see
    /// [`NeighbourList::build_candidates`]).
    room: usize,
}

#[derive(Debug, Clone, Default)]
struct Block {
    /// `start[l]..start[l + 1]` indexes `idx`, `w`, `fac` for local row `l`.
    start: Vec<u32>,
    idx: Vec<u32>,
    w: Vec<f64>,
    fac: Vec<f64>,
    /// Verlet candidates: `cand_start[l]..cand_start[l + 1]` indexes `cand`.
    cand_start: Vec<u32>,
    cand: Vec<u32>,
    /// Candidates the block has room for, in `cand` and in the filter's
    /// arrays (see [`NeighbourList::build_candidates`]).
    room: usize,
    /// The most candidates of one row in the last search.
    longest: usize,
}

/// `(W_ij, (dW/dr)/r)` of a pair at distance `r` (zero gradient for
/// coincident particles).
#[inline(always)]
fn pair_values<const D: usize, K: Kernel<D>>(kernel: &K, r: f64, h: f64, inv_h: f64) -> (f64, f64) {
    let tiny = 1e-12 * h;
    let (w, fac) = kernel.w_and_grad_factor(r.max(tiny), h, inv_h);
    (w, if r > tiny { fac } else { 0.0 })
}

/// Call `f(j, r_ij^2)` for every particle `j != i` of the cells around
/// particle `i` within `sqrt(r2max)` (only `j < split` for rows
/// `i >= split`), in the cell list's order.
#[inline(always)]
fn search_row<const D: usize>(
    pos: &[Vector<D>],
    i: usize,
    split: usize,
    r2max: f64,
    domain: &Domain<D>,
    cells: &CellList<D>,
    mut f: impl FnMut(u32, f64),
) {
    let xi = pos[i];
    let max_j = if i >= split { split } else { usize::MAX };
    let periodic = domain.any_periodic();
    cells.for_each_candidate(&xi, |j| {
        if j != i && j < max_j {
            let mut d = xi - pos[j];
            if periodic {
                d = domain.min_image(d);
            }
            let r2 = d.norm_squared();
            if r2 < r2max {
                f(j as u32, r2);
            }
        }
    });
}

/// Append to `out` every particle `j != i` of the cells around particle
/// `i` within `sqrt(r2max)` (only `j < split` for rows `i >= split`), in
/// the order of [`search_row`]: each run of candidates is written whole
/// and compacted without branches (about a third of the candidates fall
/// outside, which a branch would mispredict).
#[inline(always)]
fn search_row_into<const D: usize>(
    pos: &[Vector<D>],
    i: usize,
    split: usize,
    r2max: f64,
    domain: &Domain<D>,
    cells: &CellList<D>,
    out: &mut Vec<u32>,
) {
    let xi = pos[i];
    let max_j = if i >= split { split } else { usize::MAX };
    // a row that keeps only j < split (a wall row) takes the prefix of
    // each cell below split: a cell lists its particles in index order
    let prefix = max_j < pos.len();
    let periodic = domain.any_periodic();
    cells.for_each_candidate_run(&xi, !prefix, |js| {
        let js = if prefix { &js[..js.partition_point(|&j| (j as usize) < max_j)] } else { js };
        if periodic {
            compact_run(js, i, r2max, out, |j| domain.min_image(xi - pos[j]));
        } else {
            compact_run(js, i, r2max, out, |j| xi - pos[j]);
        }
    });
}

/// Append the `j != i` of `js` with `|d(j)|^2 < r2max` to `out`, in order.
#[inline(always)]
fn compact_run<const D: usize>(
    js: &[u32],
    i: usize,
    r2max: f64,
    out: &mut Vec<u32>,
    d: impl Fn(usize) -> Vector<D>,
) {
    let start = out.len();
    out.resize(start + js.len(), 0);
    let dst = &mut out[start..];
    let mut n = 0;
    for (k, &j) in js.iter().enumerate() {
        let keep = (j as usize != i) & (d(j as usize).norm_squared() < r2max);
        // n <= k < dst.len()
        dst[n.min(k)] = j;
        n += usize::from(keep);
    }
    out.truncate(start + n);
}

/// Loop-invariant values of the filter.
struct FilterConsts {
    r2max: f64,
    inv_h: f64,
    kappa: f64,
    s_w: f64,
    s_dw: f64,
    tiny: f64,
}

/// Filter the candidates of the `rows` rows from `first` held by `blk`:
/// the pairs within the support, then their kernel values.
#[inline(always)]
fn filter_block<const D: usize, K: Kernel<D>>(
    blk: &mut Block,
    first: usize,
    rows: usize,
    pos: &[Vector<D>],
    kernel: &K,
    domain: &Domain<D>,
    fc: &FilterConsts,
) {
    let periodic = domain.any_periodic();
    // as long as the room the search reserved for the candidates
    // (`build_candidates`), so that a later search's fit without another
    // allocation
    let cap = blk.room.max(blk.cand.len());
    if blk.idx.len() < cap {
        blk.idx.resize(cap, 0);
        blk.w.resize(cap, 0.0);
        blk.fac.resize(cap, 0.0);
    }
    let mut n = 0usize;
    for l in 0..rows {
        let xi = pos[first + l];
        let (c0, c1) = (blk.cand_start[l] as usize, blk.cand_start[l + 1] as usize);
        for &j in &blk.cand[c0..c1] {
            let mut d = xi - pos[j as usize];
            if periodic {
                d = domain.min_image(d);
            }
            let r2 = d.norm_squared();
            // written always, kept if inside (no branch to mispredict); n
            // stays below the candidate count, the buffers' length
            blk.idx[n] = j;
            blk.fac[n] = r2;
            n += usize::from(r2 < fc.r2max);
        }
        blk.start[l + 1] = n as u32;
    }
    // The kernel values of the whole block in a second, branch-free loop
    // over contiguous arrays, which the compiler vectorises (square roots
    // and divisions two or four at a time). Every pair here is inside the
    // support (up to rounding, hence the clamp of q to kappa, where the
    // shapes vanish or are cut).
    for (w, fac) in blk.w[..n].iter_mut().zip(blk.fac[..n].iter_mut()) {
        let r = fac.sqrt();
        let (f, df) = kernel.shape_and_derivative((r * fc.inv_h).min(fc.kappa));
        *w = fc.s_w * f;
        let g = fc.s_dw * df / r.max(fc.tiny);
        *fac = if r > fc.tiny { g } else { 0.0 };
    }
}

/// [`filter_block`] compiled with AVX2 (see [`crate::simd`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn filter_block_avx2<const D: usize, K: Kernel<D>>(
    blk: &mut Block,
    first: usize,
    rows: usize,
    pos: &[Vector<D>],
    kernel: &K,
    domain: &Domain<D>,
    fc: &FilterConsts,
) {
    filter_block(blk, first, rows, pos, kernel, domain, fc)
}

impl NeighbourList {
    /// An empty list.
    pub fn new() -> Self {
        Self::default()
    }

    /// Build the neighbour lists of the first `rows` particles of `pos`
    /// against all of `pos`, using `cells` (built on `pos`).
    pub fn build<const D: usize>(
        &mut self,
        pos: &[Vector<D>],
        rows: usize,
        radius: f64,
        domain: &Domain<D>,
        cells: &CellList<D>,
    ) {
        self.build_from_cells(pos, rows, radius, domain, cells, usize::MAX, None::<(&NoKernel, f64)>);
    }

    /// As [`NeighbourList::build`] with the search radius `kappa h` of
    /// `kernel`, keeping `W_ij` and `(dW/dr)/r` per pair; rows `i >= split`
    /// keep only the neighbours `j < split` (wall rows that need only their
    /// fluid neighbours; `usize::MAX` for none).
    #[allow(clippy::too_many_arguments)]
    pub fn build_with_kernel<const D: usize, K: Kernel<D>>(
        &mut self,
        pos: &[Vector<D>],
        rows: usize,
        kernel: &K,
        h: f64,
        domain: &Domain<D>,
        cells: &CellList<D>,
        split: usize,
    ) {
        self.build_from_cells(pos, rows, kernel.support(h), domain, cells, split, Some((kernel, h)));
    }

    /// Verlet candidate lists: for each of the first `rows` particles of
    /// `pos`, every `j != i` within `radius` (the kernel support plus a
    /// skin), with the `split` rule of [`NeighbourList::build_with_kernel`].
    /// `cells` must be built on `pos` with a cell size of at least
    /// `radius`. The neighbour lists themselves are empty until
    /// [`NeighbourList::filter_with_kernel`].
    pub fn build_candidates<const D: usize>(
        &mut self,
        pos: &[Vector<D>],
        rows: usize,
        radius: f64,
        domain: &Domain<D>,
        cells: &CellList<D>,
        split: usize,
    ) {
        let rows = rows.min(pos.len());
        let r2max = radius * radius;
        self.blocks.resize_with(rows.div_ceil(BLOCK), Block::default);
        self.blocks.par_iter_mut().enumerate().with_max_len(1).for_each(|(b, blk)| {
            blk.cand.clear();
            blk.cand_start.clear();
            blk.cand_start.push(0);
            blk.start.clear();
            blk.start.push(0);
            blk.longest = 0;
            for i in b * BLOCK..((b + 1) * BLOCK).min(rows) {
                let before = blk.cand.len();
                search_row_into(pos, i, split, r2max, domain, cells, &mut blk.cand);
                blk.longest = blk.longest.max(blk.cand.len() - before);
                blk.cand_start.push(blk.cand.len() as u32);
                blk.start.push(0);
            }
        });
        // Room in every block for each of its rows to hold `room`
        // candidates, and two rows more for the search's scratch (a run of
        // cells before it is compacted). `room` is a quarter more than the
        // longest row of any block so far: a row at the free surface that
        // later moves into the fluid, or a compression, then finds the room
        // there, and later searches and filters allocate nothing. A block
        // reserves again (at the `room` of that time) only when one of its
        // own rows outgrows the room it has.
        let most = self.blocks.iter().map(|b| b.longest).max().unwrap_or(0);
        if most > self.room {
            self.room = most + most / 4;
        }
        let room = self.room;
        self.blocks.par_iter_mut().enumerate().with_max_len(1).for_each(|(b, blk)| {
            let rows_here = ((b + 1) * BLOCK).min(rows) - b * BLOCK + 2;
            if blk.room < rows_here * blk.longest.max(1) {
                blk.room = rows_here * room;
                if blk.cand.capacity() < blk.room {
                    blk.cand.reserve_exact(blk.room - blk.cand.len());
                }
            }
        });
        self.rows = rows;
        self.pairs = 0;
        self.with_kernel = false;
        self.candidates_for = Some(pos.len());
    }

    /// The neighbour lists (within the support `kappa h` of `kernel`, with
    /// `W_ij` and `(dW/dr)/r`) taken from the candidate lists of the last
    /// [`NeighbourList::build_candidates`], at the positions `pos` (the same
    /// particles, moved by at most half the skin). An error if there are no
    /// candidate lists for this many particles.
    pub fn filter_with_kernel<const D: usize, K: Kernel<D>>(
        &mut self,
        pos: &[Vector<D>],
        kernel: &K,
        h: f64,
        domain: &Domain<D>,
    ) -> Result<()> {
        if self.candidates_for != Some(pos.len()) {
            return Err(SphError::InvalidGeometry(format!(
                "neighbour candidates were built for {:?} particles, not {}",
                self.candidates_for,
                pos.len()
            )));
        }
        let radius = kernel.support(h);
        let inv_h = 1.0 / h;
        let s_w = kernel.sigma() * inv_h.powi(D as i32);
        let fc = FilterConsts {
            r2max: radius * radius,
            inv_h,
            kappa: kernel.support_factor(),
            s_w,
            s_dw: s_w * inv_h,
            tiny: 1e-12 * h,
        };
        let rows = self.rows;
        let avx2 = crate::simd::use_avx2();
        // one block (256 rows) per task: see `par::ROWS_PER_TASK`
        self.blocks.par_iter_mut().enumerate().with_max_len(1).for_each(|(b, blk)| {
            let rows_here = ((b + 1) * BLOCK).min(rows) - b * BLOCK;
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: `use_avx2` checked that this CPU has AVX2; the
                // twin is the same function compiled with it enabled.
                unsafe { filter_block_avx2(blk, b * BLOCK, rows_here, pos, kernel, domain, &fc) };
                return;
            }
            let _ = avx2;
            filter_block(blk, b * BLOCK, rows_here, pos, kernel, domain, &fc);
        });
        self.pairs = self.blocks.iter().map(|b| *b.start.last().unwrap_or(&0) as usize).sum();
        self.with_kernel = true;
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn build_from_cells<const D: usize, K: Kernel<D>>(
        &mut self,
        pos: &[Vector<D>],
        rows: usize,
        radius: f64,
        domain: &Domain<D>,
        cells: &CellList<D>,
        split: usize,
        kernel: Option<(&K, f64)>,
    ) {
        let rows = rows.min(pos.len());
        let r2max = radius * radius;
        self.blocks.resize_with(rows.div_ceil(BLOCK), Block::default);
        self.blocks.par_iter_mut().enumerate().with_max_len(1).for_each(|(b, blk)| {
            blk.idx.clear();
            blk.w.clear();
            blk.fac.clear();
            blk.start.clear();
            blk.start.push(0);
            blk.cand.clear();
            blk.cand_start.clear();
            for i in b * BLOCK..((b + 1) * BLOCK).min(rows) {
                search_row(pos, i, split, r2max, domain, cells, |j, r2| {
                    blk.idx.push(j);
                    if let Some((k, h)) = kernel {
                        let (w, fac) = pair_values(k, r2.sqrt(), h, 1.0 / h);
                        blk.w.push(w);
                        blk.fac.push(fac);
                    }
                });
                blk.start.push(blk.idx.len() as u32);
            }
        });
        self.rows = rows;
        self.pairs = self.blocks.iter().map(|b| b.idx.len()).sum();
        self.with_kernel = kernel.is_some();
        self.candidates_for = None;
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    #[inline(always)]
    fn range(&self, i: usize) -> (&Block, std::ops::Range<usize>) {
        let b = &self.blocks[i / BLOCK];
        let l = i % BLOCK;
        (b, b.start[l] as usize..b.start[l + 1] as usize)
    }

    /// Neighbours of row `i`.
    #[inline]
    pub fn neighbours(&self, i: usize) -> &[u32] {
        let (b, r) = self.range(i);
        &b.idx[r]
    }

    /// Kernel values `W_ij` of row `i` (lists built with a kernel).
    #[inline]
    pub fn kernel_values(&self, i: usize) -> &[f64] {
        let (b, r) = self.range(i);
        &b.w[r]
    }

    /// Gradient factors `(dW/dr)/r` of row `i` (lists built with a kernel).
    #[inline]
    pub fn grad_factors(&self, i: usize) -> &[f64] {
        let (b, r) = self.range(i);
        &b.fac[r]
    }

    /// Row `i` at once: neighbours, `W_ij` and `(dW/dr)/r` (lists built with
    /// a kernel).
    #[inline(always)]
    pub fn row(&self, i: usize) -> (&[u32], &[f64], &[f64]) {
        let (b, r) = self.range(i);
        (&b.idx[r.clone()], &b.w[r.clone()], &b.fac[r])
    }

    /// True if the per-pair kernel values are stored.
    pub fn has_kernel_values(&self) -> bool {
        self.with_kernel
    }

    /// Total number of (directed) neighbour pairs.
    pub fn n_pairs(&self) -> usize {
        self.pairs
    }

    /// Total number of (directed) Verlet candidate pairs (0 without
    /// candidate lists).
    pub fn n_candidates(&self) -> usize {
        if self.candidates_for.is_none() {
            return 0;
        }
        self.blocks.iter().map(|b| b.cand.len()).sum()
    }
}

/// A kernel type for lists built without one (never evaluated).
#[derive(Debug, Clone)]
struct NoKernel;

impl<const D: usize> Kernel<D> for NoKernel {
    fn name(&self) -> &'static str {
        "none"
    }
    fn support_factor(&self) -> f64 {
        1.0
    }
    fn sigma(&self) -> f64 {
        0.0
    }
    fn shape(&self, _q: f64) -> f64 {
        0.0
    }
    fn shape_derivative(&self, _q: f64) -> f64 {
        0.0
    }
}

/// Brute-force neighbours of `i`: every `j != i` within `radius`, in index
/// order. O(N) per particle; the reference the cell list is tested against.
pub fn brute_force_neighbours<const D: usize>(
    pos: &[Vector<D>],
    i: usize,
    radius: f64,
    domain: &Domain<D>,
) -> Vec<usize> {
    let r2 = radius * radius;
    (0..pos.len()).filter(|&j| j != i && domain.min_image(pos[i] - pos[j]).norm_squared() < r2).collect()
}
