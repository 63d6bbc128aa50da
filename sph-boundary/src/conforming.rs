//! Particles that follow an outline (2D): layers at given distances on one
//! side of an open polyline or a closed polygon, each resampled at
//! arc-length spacing `dx`. The wall layers of polygon and polyline bodies
//! are made of them ([`crate::BodyShape`]), and so is the conforming fluid
//! fill of a closed contour ([`fill_conforming`], the swallowing bolus).
//!
//! A lattice fill leaves a staircase along a slanted or curved wall: gaps
//! and bunches of up to a spacing, which a fluid particle feels as a rough
//! wall and a projection (ISPH) cannot close. Layers laid along the outline
//! keep a spacing of `dx` along it and across it, as the offset-curve
//! particle generation of boundary-conforming SPH does (Domínguez et al.
//! 2011 generate DualSPHysics walls from the geometry's surface in the same
//! spirit; here the offsets are taken along the normals of a fine
//! resampling and cut where they fold).

use std::collections::HashMap;

use rayon::prelude::*;
use sph_core::{Result, SphError};

use crate::contour::{
    bounding_box, contains, distance, perimeter, polyline_distance, resample, signed_area, Point,
};

/// An outline and the side its layers lie on.
#[derive(Debug, Clone, Copy)]
pub struct Outline<'a> {
    points: &'a [Point],
    closed: bool,
    /// Layers to the left of the direction from vertex to vertex.
    left: bool,
    /// A closed outline runs counter-clockwise (its left is its inside).
    ccw: bool,
}

impl<'a> Outline<'a> {
    /// A closed polygon (either orientation), with the layers inside it if
    /// `inside`, else outside.
    pub fn polygon(points: &'a [Point], inside: bool) -> Self {
        // the left of a counter-clockwise polygon is its inside
        let ccw = signed_area(points) > 0.0;
        Self { points, closed: true, left: inside == ccw, ccw }
    }

    /// An open polyline, with the layers to the left of its direction from
    /// the first vertex to the last if `left`, else to the right.
    pub fn polyline(points: &'a [Point], left: bool) -> Self {
        Self { points, closed: false, left, ccw: false }
    }

    /// Distance from `x` to the outline.
    pub fn distance(&self, x: Point) -> f64 {
        if self.closed {
            distance(self.points, x)
        } else {
            polyline_distance(self.points, x).0
        }
    }

    /// True if `x` lies on the layers' side (for a polyline: the side of
    /// its nearest segment).
    pub fn on_side(&self, x: Point) -> bool {
        if self.closed {
            contains(self.points, x) == (self.left == self.ccw)
        } else {
            let side = polyline_distance(self.points, x).1;
            side != 0.0 && (side > 0.0) == self.left
        }
    }

    /// Arc length.
    fn length(&self) -> f64 {
        if self.closed {
            perimeter(self.points)
        } else {
            self.points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
        }
    }
}

/// A set of points that answers "is any of them nearer than `r` to `x`"
/// locally: a hash grid of cells of side `r` (the same comparison,
/// `|q - x|^2 < r^2`, as a search over all points).
#[derive(Debug, Clone)]
pub struct Near {
    r: f64,
    cells: HashMap<(i64, i64), Vec<Point>>,
}

impl Near {
    /// An empty set for the radius `r`.
    pub fn new(r: f64) -> Self {
        Self { r, cells: HashMap::new() }
    }
    fn cell(&self, x: Point) -> (i64, i64) {
        ((x[0] / self.r).floor() as i64, (x[1] / self.r).floor() as i64)
    }
    /// Add a point.
    pub fn add(&mut self, x: Point) {
        let c = self.cell(x);
        self.cells.entry(c).or_default().push(x);
    }
    /// True if a point of the set is nearer than `r` to `x`.
    pub fn any_within(&self, x: Point) -> bool {
        let (i, j) = self.cell(x);
        let r2 = self.r * self.r;
        (-1..=1).any(|a| {
            (-1..=1).any(|b| {
                self.cells.get(&(i + a, j + b)).is_some_and(|v| v.iter().any(|q| (q - x).norm_squared() < r2))
            })
        })
    }
}

/// The minimum spacing between particles of the layers: a point nearer
/// than `0.75 dx` to one already placed (where two layers or two runs of
/// one layer meet) is skipped.
pub const SKIP_SPACING: f64 = 0.75;

/// Layers along `outline` on its side, at the distances `offsets` from
/// it (in order; the first placed wins where two meet), each resampled at
/// arc-length spacing about `dx`.
///
/// Each layer is the outline's offset curve: the points of a resampling at
/// `dx/4` moved by the offset along their normal. An offset point that
/// lands off the layers' side, or nearer the outline than its offset less
/// `dx/20` or than `min_clearance` (where the offset folds: inside a convex
/// corner, across a narrow part), is dropped, and the curve is cut there.
/// Each stretch is resampled evenly at about `dx` in arc length: from end
/// to end where it was cut (the cut is where the neighbouring side's
/// layer ends, so a corner gets its particle once), half a spacing in from
/// an open outline's ends (each particle stands for a cell of width `dx`
/// along the wall), and evenly round a closed curve that was not cut.
/// Points nearer than [`SKIP_SPACING`]` dx` to one already placed are
/// skipped.
pub fn offset_layers(outline: &Outline, offsets: &[f64], dx: f64, min_clearance: f64) -> Result<Vec<Point>> {
    let p = outline.points;
    let per = outline.length();
    if p.len() < 2 || !(per.is_finite() && per > 0.0 && dx.is_finite() && dx > 0.0) {
        return Err(SphError::InvalidGeometry(format!(
            "conforming layers: an outline of {} vertices and length {per} at dx = {dx}",
            p.len()
        )));
    }
    // a fine resampling for the offsets (dx/4 along the outline), of at
    // most as many points as a fill may have
    let fine_count = 4.0 * per / dx;
    if fine_count > MAX_FILL_POINTS {
        return Err(SphError::invalid(
            "numerics.dx",
            dx,
            format!(
                "a wall outline of length {per} would be resampled at {fine_count:.3e} points (dx/4 apart), \
                 more than {MAX_FILL_POINTS}"
            ),
        ));
    }
    let fine = if outline.closed {
        resample(p, ((4.0 * per / dx).ceil() as usize).max(16), 0.0)
    } else {
        resample_open(p, ((4.0 * per / dx).ceil() as usize).max(4))
    };
    let n = fine.len();
    let sign = if outline.left { 1.0 } else { -1.0 };
    let mut placed = Vec::new();
    let mut near = Near::new(SKIP_SPACING * dx);
    for &off in offsets {
        let offset: Vec<Option<Point>> = (0..n)
            .map(|i| {
                let t = if outline.closed {
                    fine[(i + 1) % n] - fine[(i + n - 1) % n]
                } else {
                    fine[(i + 1).min(n - 1)] - fine[i.max(1) - 1]
                };
                let len = t.norm();
                if len == 0.0 {
                    return None;
                }
                // the left normal, turned to the layers' side
                let x = fine[i] + Point::new(-t[1], t[0]) * (sign * off / len);
                (outline.on_side(x) && outline.distance(x) >= (off - 0.05 * dx).max(min_clearance))
                    .then_some(x)
            })
            .collect();
        let runs = if outline.closed { cyclic_runs(&offset) } else { open_runs(&offset) };
        for run in runs {
            for x in evenly_spaced(&run, dx) {
                if !near.any_within(x) {
                    near.add(x);
                    placed.push(x);
                }
            }
        }
    }
    Ok(placed)
}

/// A polyline (at least two points) measured by arc length; `closed`
/// adds the segment from its last point back to its first.
struct ArcLength<'a> {
    p: &'a [Point],
    seg: Vec<f64>,
    total: f64,
}

impl<'a> ArcLength<'a> {
    fn new(p: &'a [Point], closed: bool) -> Self {
        let m = if closed { p.len() } else { p.len() - 1 };
        let seg: Vec<f64> = (0..m).map(|i| (p[(i + 1) % p.len()] - p[i]).norm()).collect();
        let total = seg.iter().sum();
        Self { p, seg, total }
    }

    /// The points at the arc lengths `s` (ascending) from the first
    /// point, linear along each segment.
    fn points(&self, s: impl Iterator<Item = f64>) -> Vec<Point> {
        let (p, seg) = (self.p, &self.seg);
        let (mut i, mut acc) = (0usize, 0.0);
        s.map(|s| {
            while i + 1 < seg.len() && acc + seg[i] < s {
                acc += seg[i];
                i += 1;
            }
            let f = if seg[i] > 0.0 { ((s - acc) / seg[i]).clamp(0.0, 1.0) } else { 0.0 };
            p[i] + (p[(i + 1) % p.len()] - p[i]) * f
        })
        .collect()
    }
}

/// `n + 1` points spaced uniformly in arc length along an open polyline,
/// from its first vertex to its last.
fn resample_open(p: &[Point], n: usize) -> Vec<Point> {
    let a = ArcLength::new(p, false);
    a.points((0..=n).map(|q| a.total * q as f64 / n as f64))
}

/// A stretch of consecutive kept offset points: the whole curve if
/// `closed`; `inset` says which of its two ends is an open outline's end
/// (resampled half a spacing in from it) rather than a cut.
struct Run {
    points: Vec<Point>,
    closed: bool,
    inset: [bool; 2],
}

/// The maximal cyclic runs of `Some` points (a closed outline).
fn cyclic_runs(p: &[Option<Point>]) -> Vec<Run> {
    let n = p.len();
    let Some(gap) = p.iter().position(|x| x.is_none()) else {
        return vec![Run { points: p.iter().flatten().copied().collect(), closed: true, inset: [false; 2] }];
    };
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    let open = |points| Run { points, closed: false, inset: [false; 2] };
    for k in 1..=n {
        match p[(gap + k) % n] {
            Some(x) => cur.push(x),
            None if !cur.is_empty() => runs.push(open(std::mem::take(&mut cur))),
            None => {}
        }
    }
    if !cur.is_empty() {
        runs.push(open(cur));
    }
    runs
}

/// The maximal runs of `Some` points along an open outline; a run that
/// reaches an end of the outline is inset there.
fn open_runs(p: &[Option<Point>]) -> Vec<Run> {
    let n = p.len();
    let mut runs = Vec::new();
    let mut start = None;
    for i in 0..=n {
        match (p.get(i).copied().flatten(), start) {
            (Some(_), None) => start = Some(i),
            (None, Some(s)) => {
                runs.push(Run {
                    points: p[s..i].iter().flatten().copied().collect(),
                    closed: false,
                    inset: [s == 0, i == n],
                });
                start = None;
            }
            _ => {}
        }
    }
    runs
}

/// Points at equal arc-length spacing close to `dx` along a run: a closed
/// one divided evenly (so that no gap is left where it closes); an open
/// one from end to end, or half a spacing in from an inset end.
fn evenly_spaced(run: &Run, dx: f64) -> Vec<Point> {
    let p = &run.points;
    if p.len() < 2 {
        return p.to_vec();
    }
    let a = ArcLength::new(p, run.closed);
    let total = a.total;
    let [e0, e1] = run.inset.map(|b| if b { 0.5 } else { 0.0 });
    let (n_out, step) = if run.closed {
        let count = (total / dx).round().max(1.0) as usize;
        (count, total / count as f64)
    } else if e0 + e1 == 0.0 {
        let count = (total / dx).round().max(1.0) as usize;
        (count + 1, total / count as f64)
    } else {
        let n_out = (total / dx + 1.0 - e0 - e1).round().max(1.0) as usize;
        (n_out, total / (n_out as f64 - 1.0 + e0 + e1))
    };
    a.points((0..n_out).map(|q| (e0 + q as f64) * step))
}

/// The largest number of lattice points [`fill`] considers.
const MAX_FILL_POINTS: f64 = 20_000_000.0;

/// Fluid lattice at spacing `dx` inside the closed contour `c`, no closer
/// than `dx/2` to it: the cell centres `lo + (i + 1/2) dx` from the lower
/// corner `lo` of its bounding box.
pub fn fill(c: &[Point], dx: f64) -> Result<Vec<Point>> {
    let (lo, hi) = bounding_box(c.iter());
    let count = |len: f64| (len / dx).round().max(0.0);
    let (nx, ny) = (count(hi[0] - lo[0]), count(hi[1] - lo[1]));
    if !(nx.is_finite() && ny.is_finite() && nx * ny <= MAX_FILL_POINTS) {
        return Err(SphError::invalid(
            "numerics.dx",
            dx,
            format!("gives more than {MAX_FILL_POINTS} lattice points in the contour's bounding box"),
        ));
    }
    let (nx, ny) = (nx as usize, ny as usize);
    let cand: Vec<Point> = (0..(nx + 1) * (ny + 1))
        .map(|k| {
            Point::new(lo[0] + ((k % (nx + 1)) as f64 + 0.5) * dx, lo[1] + ((k / (nx + 1)) as f64 + 0.5) * dx)
        })
        .collect();
    Ok(cand.into_par_iter().filter(|x| contains(c, *x) && distance(c, *x) >= 0.5 * dx).collect())
}

/// Number of wall-following layers of [`fill_conforming`].
pub const CONFORMING_LAYERS: usize = 2;

/// Fluid that follows the wall of a closed contour `c`:
/// [`CONFORMING_LAYERS`] [`offset_layers`] inside it at distances
/// `1.01 (k + 1/2) dx` (1 % further in, so that the offsets at a convex
/// vertex, a little nearer the chords, stay at least `dx/2` away), none
/// nearer than `dx/2` to the wall, then the lattice of [`fill`] inside,
/// kept only at least `(L + 1/4) dx` from the wall and [`SKIP_SPACING`]` dx`
/// from every layer particle. The layers close the lattice's gaps along
/// slanted and curved walls.
pub fn fill_conforming(c: &[Point], dx: f64) -> Result<Vec<Point>> {
    let per = perimeter(c);
    if !(per.is_finite() && per > 0.0 && dx > 0.0) {
        return Err(SphError::InvalidGeometry("conforming fill: empty contour".into()));
    }
    let mut ccw = c.to_vec();
    if signed_area(&ccw) < 0.0 {
        ccw.reverse();
    }
    let c = &ccw[..];
    let offsets: Vec<f64> = (0..CONFORMING_LAYERS).map(|k| 1.01 * (k as f64 + 0.5) * dx).collect();
    let mut placed = offset_layers(&Outline::polygon(c, true), &offsets, dx, 0.5 * dx)?;
    let mut near = Near::new(SKIP_SPACING * dx);
    for x in &placed {
        near.add(*x);
    }
    let inner = (CONFORMING_LAYERS as f64 + 0.25) * dx;
    let lattice: Vec<Point> =
        fill(c, dx)?.into_par_iter().filter(|x| distance(c, *x) >= inner && !near.any_within(*x)).collect();
    placed.extend(lattice);
    Ok(placed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(x: f64, y: f64) -> Point {
        Point::new(x, y)
    }

    /// A polyline along a lattice face gives the lattice rows under it,
    /// half a spacing in from its ends.
    #[test]
    fn a_straight_polyline_gives_lattice_rows() {
        let dx = 0.1;
        let line = [pt(0.0, 0.0), pt(1.0, 0.0)];
        let layers = offset_layers(&Outline::polyline(&line, false), &[0.5 * dx, 1.5 * dx], dx, 0.0).unwrap();
        assert_eq!(layers.len(), 20);
        for (k, x) in layers.iter().enumerate() {
            let (i, row) = (k % 10, k / 10);
            assert!((x[0] - (i as f64 + 0.5) * dx).abs() < 1e-12, "{x:?}");
            assert!((x[1] + (row as f64 + 0.5) * dx).abs() < 1e-12, "{x:?}");
        }
    }

    /// An outline too long for its dx is an error naming dx, before any
    /// allocation.
    #[test]
    fn a_huge_outline_is_refused() {
        let line = [pt(0.0, 0.0), pt(1e7, 0.0)];
        let e = offset_layers(&Outline::polyline(&line, false), &[0.5], 1.0, 0.0).unwrap_err().to_string();
        assert!(e.contains("numerics.dx") && e.contains("resampled"), "{e}");
    }

    /// Inside a square on lattice faces, the layers are the lattice points
    /// of the band, each corner once.
    #[test]
    fn a_square_gives_its_lattice_band() {
        let dx = 0.1;
        let sq = [pt(0.0, 0.0), pt(1.0, 0.0), pt(1.0, 1.0), pt(0.0, 1.0)];
        let layers = offset_layers(&Outline::polygon(&sq, true), &[0.5 * dx, 1.5 * dx], dx, 0.0).unwrap();
        // 10 x 10 cells less the 6 x 6 inside the band
        assert_eq!(layers.len(), 100 - 36);
        for x in &layers {
            for k in 0..2 {
                let i = x[k] / dx - 0.5;
                assert!((i - i.round()).abs() < 1e-9, "{x:?} off the lattice");
            }
        }
    }
}
