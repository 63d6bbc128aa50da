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
        let mut total: usize = 1;
        for k in 0..D {
            self.grid.periodic[k] = domain.periodic[k];
            if domain.periodic[k] {
                let l = domain.length(k);
                let n = (l / radius).floor() as usize;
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
                let n = ((hi[k] - lo[k]) / radius).floor() as usize + 1;
                self.grid.origin[k] = lo[k];
                self.grid.cell_size[k] = radius;
                self.grid.dims[k] = n;
            }
            total =
                total.checked_mul(self.grid.dims[k]).filter(|&t| t < (1usize << 40)).ok_or_else(|| {
                    SphError::InvalidGeometry(format!(
                        "the particles span too many cells of size {radius} (bounding box {lo:?} to {hi:?})"
                    ))
                })?;
        }
        self.cell_of.resize(pos.len(), 0);
        let grid = self.grid;
        self.cell_of
            .par_iter_mut()
            .zip(pos.par_iter())
            .for_each(|(c, x)| *c = grid.linear(&grid.cell_coords(x)));
        // Stable counting sort.
        self.cell_start.clear();
        self.cell_start.resize(total + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c + 1] += 1;
        }
        for c in 0..total {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.clear();
        self.sorted.resize(pos.len(), 0);
        self.fill.clear();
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
        let g = &self.grid;
        let c = g.cell_coords(x);
        let n_offsets = 3usize.pow(D as u32);
        'offsets: for o in 0..n_offsets {
            let mut rem = o;
            let mut nc = [0usize; D];
            for k in 0..D {
                let off = (rem % 3) as isize - 1;
                rem /= 3;
                let v = c[k] as isize + off;
                let dim = g.dims[k] as isize;
                nc[k] = if g.periodic[k] {
                    v.rem_euclid(dim) as usize
                } else if v < 0 || v >= dim {
                    continue 'offsets;
                } else {
                    v as usize
                };
            }
            let cell = g.linear(&nc);
            for &j in &self.sorted[self.cell_start[cell]..self.cell_start[cell + 1]] {
                f(j as usize);
            }
        }
    }
}

/// Compressed (CSR) neighbour list: the neighbours of row `i` are
/// `neighbours(i)`, every `j != i` with `|x_i - x_j| < radius`
/// (minimum-image distance along periodic axes), in cell order.
///
/// Built with [`NeighbourList::build_with_kernel`] it also keeps, per pair,
/// the kernel value `W_ij` and the gradient factor `(dW/dr)/r` (so that
/// `grad W_ij = r_ij (dW/dr)/r`): the pair loops of a step then evaluate the
/// kernel once per pair, here.
#[derive(Debug, Clone, Default)]
pub struct NeighbourList {
    start: Vec<usize>,
    idx: Vec<u32>,
    w: Vec<f64>,
    fac: Vec<f64>,
    blocks: Vec<Block>,
}

#[derive(Debug, Clone, Default)]
struct Block {
    idx: Vec<u32>,
    w: Vec<f64>,
    fac: Vec<f64>,
    counts: Vec<u32>,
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
        self.build_impl(pos, rows, radius, domain, cells, usize::MAX, None::<(&NoKernel, f64)>);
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
        self.build_impl(pos, rows, kernel.support(h), domain, cells, split, Some((kernel, h)));
    }

    #[allow(clippy::too_many_arguments)]
    fn build_impl<const D: usize, K: Kernel<D>>(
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
        let n_blocks = rows.div_ceil(BLOCK);
        self.blocks.resize_with(n_blocks, Block::default);
        let periodic = domain.any_periodic();
        self.blocks.par_iter_mut().enumerate().for_each(|(b, blk)| {
            blk.idx.clear();
            blk.w.clear();
            blk.fac.clear();
            blk.counts.clear();
            let end = ((b + 1) * BLOCK).min(rows);
            for i in b * BLOCK..end {
                let xi = pos[i];
                let before = blk.idx.len();
                let max_j = if i >= split { split } else { usize::MAX };
                cells.for_each_candidate(&xi, |j| {
                    if j != i && j < max_j {
                        let mut d = xi - pos[j];
                        if periodic {
                            d = domain.min_image(d);
                        }
                        let r2 = d.norm_squared();
                        if r2 < r2max {
                            blk.idx.push(j as u32);
                            if let Some((k, h)) = kernel {
                                let r = r2.sqrt();
                                blk.w.push(k.w(r, h));
                                // coincident particles: no gradient
                                blk.fac.push(if r > 1e-12 * h { k.dw_dr(r, h) / r } else { 0.0 });
                            }
                        }
                    }
                });
                blk.counts.push((blk.idx.len() - before) as u32);
            }
        });
        self.start.clear();
        self.start.reserve(rows + 1);
        self.start.push(0);
        self.idx.clear();
        self.w.clear();
        self.fac.clear();
        let mut s = 0usize;
        for blk in &self.blocks {
            for &c in &blk.counts {
                s += c as usize;
                self.start.push(s);
            }
            self.idx.extend_from_slice(&blk.idx);
            self.w.extend_from_slice(&blk.w);
            self.fac.extend_from_slice(&blk.fac);
        }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// Neighbours of row `i`.
    #[inline]
    pub fn neighbours(&self, i: usize) -> &[u32] {
        &self.idx[self.start[i]..self.start[i + 1]]
    }

    /// Kernel values `W_ij` of row `i` (lists built with a kernel).
    #[inline]
    pub fn kernel_values(&self, i: usize) -> &[f64] {
        &self.w[self.start[i]..self.start[i + 1]]
    }

    /// Gradient factors `(dW/dr)/r` of row `i` (lists built with a kernel).
    #[inline]
    pub fn grad_factors(&self, i: usize) -> &[f64] {
        &self.fac[self.start[i]..self.start[i + 1]]
    }

    /// True if the per-pair kernel values are stored.
    pub fn has_kernel_values(&self) -> bool {
        self.w.len() == self.idx.len() && self.fac.len() == self.idx.len()
    }

    /// Total number of (directed) neighbour pairs.
    pub fn n_pairs(&self) -> usize {
        self.idx.len()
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
