//! Closed contours (simple polygons) in 2D: area, orientation, point
//! location, uniform arc-length resampling, Fourier-descriptor low-pass and
//! start-point alignment. Used to build moving walls from image contours
//! ([`crate::ContourMotion`], [`crate::ContourWalls`]).
//!
//! A contour is a slice of vertices, closed implicitly (the last vertex
//! joins the first). Counter-clockwise (positive area) is the convention
//! for the fluid inside.

use std::f64::consts::PI;

use sph_core::{Result, SphError, Vector};

/// A point of the plane.
pub type Point = Vector<2>;

/// Signed area by the shoelace formula, `A = 1/2 sum (x_i y_{i+1} - x_{i+1} y_i)`:
/// positive for a counter-clockwise contour.
pub fn signed_area(p: &[Point]) -> f64 {
    let n = p.len();
    let mut s = 0.0;
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        s += a[0] * b[1] - b[0] * a[1];
    }
    0.5 * s
}

/// Length of the closed polygon.
pub fn perimeter(p: &[Point]) -> f64 {
    let n = p.len();
    (0..n).map(|i| (p[(i + 1) % n] - p[i]).norm()).sum()
}

/// Centroid of the enclosed area (for a non-degenerate contour).
pub fn centroid(p: &[Point]) -> Point {
    let n = p.len();
    let (mut cx, mut cy, mut a) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (u, v) = (p[i], p[(i + 1) % n]);
        let c = u[0] * v[1] - v[0] * u[1];
        a += c;
        cx += (u[0] + v[0]) * c;
        cy += (u[1] + v[1]) * c;
    }
    Point::new(cx / (3.0 * a), cy / (3.0 * a))
}

/// Lower and upper corners of the box around `points` (infinite for none).
pub fn bounding_box<'a>(points: impl IntoIterator<Item = &'a Point>) -> (Point, Point) {
    points
        .into_iter()
        .fold((Point::repeat(f64::INFINITY), Point::repeat(f64::NEG_INFINITY)), |(lo, hi), p| {
            (lo.inf(p), hi.sup(p))
        })
}

/// True if `x` is inside the polygon (crossing-number rule; points on an
/// edge may go either way).
pub fn contains(p: &[Point], x: Point) -> bool {
    let n = p.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (p[i], p[j]);
        if (a[1] > x[1]) != (b[1] > x[1]) {
            let xc = a[0] + (x[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if x[0] < xc {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Distance from `x` to the open polyline `p`, and the cross product of
/// the nearest segment's direction with `x` less its nearest point
/// (positive to the left).
pub fn polyline_distance(p: &[Point], x: Point) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    for w in p.windows(2) {
        let (a, ab) = (w[0], w[1] - w[0]);
        let l2 = ab.norm_squared();
        let s = if l2 > 0.0 { ((x - a).dot(&ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
        let d = (a + ab * s - x).norm();
        if d < best.0 {
            best = (d, ab[0] * (x - a)[1] - ab[1] * (x - a)[0]);
        }
    }
    best
}

/// Distance from `x` to the polygon's edges.
pub fn distance(p: &[Point], x: Point) -> f64 {
    let n = p.len();
    let mut d2 = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        let ab = b - a;
        let l2 = ab.norm_squared();
        let s = if l2 > 0.0 { ((x - a).dot(&ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
        d2 = d2.min((a + ab * s - x).norm_squared());
    }
    d2.sqrt()
}

fn cross(a: Point, b: Point) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Whether edges `i` and `j` of the closed polyline `p` (edge `k` from
/// `p[k]` to `p[k + 1]`) touch or cross.
fn edges_meet(p: &[Point], i: usize, j: usize) -> bool {
    let n = p.len();
    let (a, b) = (p[i], p[(i + 1) % n]);
    let (c, d) = (p[j], p[(j + 1) % n]);
    if c[0].max(d[0]) < a[0].min(b[0])
        || c[0].min(d[0]) > a[0].max(b[0])
        || c[1].max(d[1]) < a[1].min(b[1])
        || c[1].min(d[1]) > a[1].max(b[1])
    {
        return false;
    }
    let (r, s) = (b - a, d - c);
    let den = cross(r, s);
    let qp = c - a;
    if den.abs() > 1e-300 {
        let t = cross(qp, s) / den;
        let u = cross(qp, r) / den;
        (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)
    } else {
        // parallel: overlapping if collinear and the projections meet
        cross(qp, r).abs() <= 1e-12 * r.norm() * qp.norm().max(1e-300) && {
            let l2 = r.norm_squared();
            let t0 = qp.dot(&r) / l2;
            let t1 = (d - a).dot(&r) / l2;
            t0.max(t1) >= 0.0 && t0.min(t1) <= 1.0
        }
    }
}

/// The first pair `(i, j)`, `i < j`, in that order, of non-adjacent edges
/// of the closed polyline `p` that touch or cross, if any.
///
/// The edges are binned on a grid of cells about two edge lengths wide
/// (at most about `4 n` cells), and only edges sharing a cell are tested:
/// `O(n log n)` for a contour whose edges are of similar length, where
/// testing every pair would be `n^2` (a minute at `n = 3e5`). An edge
/// whose bounding box covers more than [`LONG_EDGE_CELLS`] cells is tested
/// against every edge.
fn first_crossing(p: &[Point]) -> Option<(usize, usize)> {
    let n = p.len();
    let adjacent = |i: usize, j: usize| j == i + 1 || (i == 0 && j == n - 1);
    let (lo, hi) = bounding_box(p);
    let extent = hi - lo;
    let mean_edge = perimeter(p) / n as f64;
    let cell = (2.0 * mean_edge).max((extent[0] * extent[1] / (4.0 * n as f64)).sqrt());
    if !(cell.is_finite() && cell > 0.0) {
        // all points on one spot: no edge has a length to cross with (the
        // area test refuses the contour)
        return None;
    }
    let cells = |x: f64, k: usize| (((x - lo[k]) / cell).floor().max(0.0) as u64).min(u32::MAX as u64);
    let width = cells(hi[0], 0) + 1;
    let mut binned: Vec<(u64, u32)> = Vec::with_capacity(2 * n);
    let mut long = Vec::new();
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        let (x0, x1) = (cells(a[0].min(b[0]), 0), cells(a[0].max(b[0]), 0));
        let (y0, y1) = (cells(a[1].min(b[1]), 1), cells(a[1].max(b[1]), 1));
        if (x1 - x0 + 1) * (y1 - y0 + 1) > LONG_EDGE_CELLS {
            long.push(i);
            continue;
        }
        for y in y0..=y1 {
            for x in x0..=x1 {
                binned.push((y * width + x, i as u32));
            }
        }
    }
    binned.sort_unstable();
    let mut best: Option<(usize, usize)> = None;
    let mut consider = |i: usize, j: usize| {
        let (i, j) = (i.min(j), i.max(j));
        let earlier = match best {
            None => true,
            Some(b) => (i, j) < b,
        };
        if i != j && !adjacent(i, j) && earlier && edges_meet(p, i, j) {
            best = Some((i, j));
        }
    };
    for group in binned.chunk_by(|a, b| a.0 == b.0) {
        for (k, &(_, i)) in group.iter().enumerate() {
            for &(_, j) in &group[k + 1..] {
                consider(i as usize, j as usize);
            }
        }
    }
    for &i in &long {
        for j in 0..n {
            consider(i, j);
        }
    }
    best
}

/// Cells an edge's bounding box may cover before [`first_crossing`] tests
/// it against every edge instead.
const LONG_EDGE_CELLS: u64 = 64;

/// Check that `p` is a usable contour: at least 3 finite vertices, a
/// non-zero area, and no two non-adjacent edges that touch or cross.
/// `what` names the contour in the error (e.g. "keyframe 2").
pub fn check_simple(p: &[Point], what: &str) -> Result<()> {
    let n = p.len();
    if n < 3 {
        return Err(SphError::InvalidGeometry(format!("{what}: a contour needs >= 3 points, got {n}")));
    }
    if let Some(i) = p.iter().position(|x| !(x[0].is_finite() && x[1].is_finite())) {
        return Err(SphError::InvalidGeometry(format!("{what}: point {i} is not finite ({:?})", p[i])));
    }
    if let Some((i, j)) = first_crossing(p) {
        let (a, c) = (p[i], p[j]);
        return Err(SphError::InvalidGeometry(format!(
            "{what}: the contour crosses itself (edge {i} from ({:.6e}, {:.6e}) meets edge {j} from \
             ({:.6e}, {:.6e}))",
            a[0], a[1], c[0], c[1]
        )));
    }
    let area = signed_area(p);
    let scale = perimeter(p);
    if area.abs().partial_cmp(&(1e-12 * scale * scale)) != Some(std::cmp::Ordering::Greater) {
        return Err(SphError::InvalidGeometry(format!("{what}: the contour encloses no area")));
    }
    Ok(())
}

/// Reverse the vertex order if the contour runs clockwise.
pub fn make_ccw(p: &mut [Point]) {
    if signed_area(p) < 0.0 {
        p.reverse();
    }
}

/// `n` points spaced uniformly in arc length along the closed polygon,
/// the first at arc length `start` (taken modulo the perimeter) from
/// vertex 0.
pub fn resample(p: &[Point], n: usize, start: f64) -> Vec<Point> {
    let m = p.len();
    let mut cum = Vec::with_capacity(m + 1);
    cum.push(0.0);
    for i in 0..m {
        let l = cum[i] + (p[(i + 1) % m] - p[i]).norm();
        cum.push(l);
    }
    let total = cum[m];
    let step = total / n as f64;
    let mut out = Vec::with_capacity(n);
    let mut seg = 0;
    let s0 = start.rem_euclid(total);
    // walk once around from s0, wrapping the arc position
    let mut wrapped = false;
    for k in 0..n {
        let mut s = s0 + k as f64 * step;
        if s >= total {
            s -= total;
            if !wrapped {
                wrapped = true;
                seg = 0;
            }
        }
        while seg + 1 < m && cum[seg + 1] <= s {
            seg += 1;
        }
        let len = cum[seg + 1] - cum[seg];
        let f = if len > 0.0 { (s - cum[seg]) / len } else { 0.0 };
        out.push(p[seg] + (p[(seg + 1) % m] - p[seg]) * f);
    }
    out
}

/// Fourier descriptors of a closed contour sampled at `n` points (taken as
/// `z_k = x_k + i y_k`): `Z_m = (1/n) sum_k z_k exp(-2 pi i m k / n)` for
/// `m = -M..=M`, returned as `(re, im)` pairs in the order `-M..=M`
/// (Zahn & Roskies 1972; Granlund 1972, IEEE Trans. Comput. C-21:195).
pub fn descriptors(p: &[Point], harmonics: usize) -> Vec<(f64, f64)> {
    let n = p.len();
    let mm = harmonics as i64;
    (-mm..=mm)
        .map(|m| {
            let (mut re, mut im) = (0.0, 0.0);
            for (k, z) in p.iter().enumerate() {
                let a = -2.0 * PI * ((m * k as i64).rem_euclid(n as i64)) as f64 / n as f64;
                let (s, c) = a.sin_cos();
                re += z[0] * c - z[1] * s;
                im += z[0] * s + z[1] * c;
            }
            (re / n as f64, im / n as f64)
        })
        .collect()
}

/// The contour rebuilt at `n` parameter values from descriptors `-M..=M`
/// ([`descriptors`]): `z_k = sum_m Z_m exp(2 pi i m k / n)`.
pub fn from_descriptors(z: &[(f64, f64)], n: usize) -> Vec<Point> {
    let mm = (z.len() / 2) as i64;
    (0..n)
        .map(|k| {
            let (mut x, mut y) = (0.0, 0.0);
            for (idx, &(re, im)) in z.iter().enumerate() {
                let m = idx as i64 - mm;
                let a = 2.0 * PI * ((m * k as i64).rem_euclid(n as i64)) as f64 / n as f64;
                let (s, c) = a.sin_cos();
                x += re * c - im * s;
                y += re * s + im * c;
            }
            Point::new(x, y)
        })
        .collect()
}

/// Low-pass filter: keep the descriptors `|m| <= harmonics` of the `n`
/// points and rebuild them (removes pixel noise; a contour with
/// `harmonics >= n / 2` comes back unchanged).
pub fn low_pass(p: &[Point], harmonics: usize) -> Vec<Point> {
    let n = p.len();
    if 2 * harmonics + 1 >= n {
        return p.to_vec();
    }
    from_descriptors(&descriptors(p, harmonics), n)
}

/// Resample `p` at `reference.len()` points uniformly in arc length, with
/// the starting point chosen so that the points lie closest (least squares)
/// to those of `reference`: a consistent starting point across frames. The
/// shift is searched over whole samples, then refined by a parabola
/// through the three best.
///
/// Up to [`EXACT_ALIGN_POINTS`] points every shift is tried (`n^2` work).
/// Above, the search runs coarse to fine, in `O(n log n)`: every shift
/// that is a multiple of a stride `2^L` is tried on every `2^L`-th point
/// (at most `EXACT_ALIGN_POINTS / 2` of them), then the stride is halved
/// and the two neighbours each side of the best shift are tried, down to
/// stride 1. It finds the exact search's shift where the cost varies
/// smoothly with the shift, as it does for two frames of one contour.
pub fn align(reference: &[Point], p: &[Point]) -> Vec<Point> {
    let n = reference.len();
    let total = perimeter(p);
    let step = total / n as f64;
    let base = resample(p, n, 0.0);
    // the cost of a start shifted by `shift` samples, over every
    // `stride`-th point
    let cost = |shift: usize, stride: usize| -> f64 {
        (0..n).step_by(stride).map(|k| (base[(k + shift) % n] - reference[k]).norm_squared()).sum()
    };
    let mut stride = 1;
    while n / stride > EXACT_ALIGN_POINTS {
        stride *= 2;
    }
    let argmin = |shifts: &mut dyn Iterator<Item = usize>, stride: usize| -> usize {
        let mut best = (f64::INFINITY, 0);
        for s in shifts {
            let c = cost(s, stride);
            if c < best.0 {
                best = (c, s);
            }
        }
        best.1
    };
    let mut best = argmin(&mut (0..n).step_by(stride), stride);
    while stride > 1 {
        stride /= 2;
        let b = best;
        best = argmin(
            &mut (1..=2)
                .rev()
                .map(|j| (b + n - (j * stride) % n) % n)
                .chain((0..=2).map(|j| (b + j * stride) % n)),
            stride,
        );
    }
    let (cm, c0, cp) = (cost((best + n - 1) % n, 1), cost(best, 1), cost((best + 1) % n, 1));
    let den = cm - 2.0 * c0 + cp;
    let frac = if den > 0.0 { (0.5 * (cm - cp) / den).clamp(-0.5, 0.5) } else { 0.0 };
    resample(p, n, (best as f64 + frac) * step)
}

/// Contours up to this many points are aligned by trying every shift
/// ([`align`]).
pub const EXACT_ALIGN_POINTS: usize = 4096;

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn ellipse(a: f64, b: f64, n: usize, phase: f64) -> Vec<Point> {
        (0..n)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / n as f64 + phase;
                Point::new(a * t.cos(), b * t.sin())
            })
            .collect()
    }

    #[test]
    fn area_perimeter_centroid_of_a_circle() {
        let mut c = ellipse(2.0, 2.0, 2000, 0.0);
        for p in &mut c {
            *p += Point::new(1.0, -3.0);
        }
        assert_relative_eq!(signed_area(&c), PI * 4.0, max_relative = 1e-5);
        assert_relative_eq!(perimeter(&c), 4.0 * PI, max_relative = 1e-5);
        let g = centroid(&c);
        assert!((g - Point::new(1.0, -3.0)).norm() < 1e-9);
        c.reverse();
        assert!(signed_area(&c) < 0.0);
        make_ccw(&mut c);
        assert!(signed_area(&c) > 0.0);
    }

    #[test]
    fn contains_and_distance() {
        let c = ellipse(2.0, 1.0, 400, 0.0);
        assert!(contains(&c, Point::new(0.0, 0.0)));
        assert!(contains(&c, Point::new(1.9, 0.0)));
        assert!(!contains(&c, Point::new(2.1, 0.0)));
        assert!(!contains(&c, Point::new(0.0, 1.05)));
        assert_relative_eq!(distance(&c, Point::new(3.0, 0.0)), 1.0, epsilon = 1e-9);
        assert_relative_eq!(distance(&c, Point::new(0.0, 0.5)), 0.5, epsilon = 1e-4);
    }

    #[test]
    fn self_crossing_and_degenerate_contours_are_refused() {
        let eight =
            vec![Point::new(0.0, 0.0), Point::new(1.0, 1.0), Point::new(1.0, 0.0), Point::new(0.0, 1.0)];
        let e = check_simple(&eight, "keyframe 3").unwrap_err().to_string();
        assert!(e.contains("keyframe 3") && e.contains("crosses itself"), "{e}");
        let line = vec![Point::new(0.0, 0.0), Point::new(1.0, 0.0), Point::new(2.0, 0.0)];
        assert!(check_simple(&line, "f").unwrap_err().to_string().contains("no area"));
        assert!(check_simple(&line[..2], "f").is_err());
        let nan = vec![Point::new(0.0, 0.0), Point::new(f64::NAN, 0.0), Point::new(0.0, 1.0)];
        assert!(check_simple(&nan, "f").unwrap_err().to_string().contains("not finite"));
        check_simple(&ellipse(2.0, 1.0, 300, 0.0), "ellipse").unwrap();
    }

    #[test]
    fn resampling_is_uniform_in_arc_length() {
        // a square with unevenly spaced vertices
        let sq = vec![
            Point::new(0.0, 0.0),
            Point::new(0.3, 0.0),
            Point::new(1.0, 0.0),
            Point::new(1.0, 1.0),
            Point::new(0.0, 1.0),
        ];
        let r = resample(&sq, 40, 0.05);
        assert_eq!(r.len(), 40);
        assert!((r[0] - Point::new(0.05, 0.0)).norm() < 1e-12);
        // spacing is 0.1 along the edges (chords cut corners only there)
        for k in 0..40 {
            let d = (r[(k + 1) % 40] - r[k]).norm();
            assert!(d <= 0.1 + 1e-12 && d > 0.07, "{k}: {d}");
        }
        // the four cut corners lose 4 (0.1 - 0.05 sqrt 2)
        assert_relative_eq!(perimeter(&r), 4.0 - 0.4 + 0.2 * 2f64.sqrt(), max_relative = 1e-9);
    }

    #[test]
    fn low_pass_keeps_an_ellipse_and_removes_noise() {
        let e = ellipse(3.0, 1.0, 256, 0.0);
        // an ellipse sampled uniformly in angle is exactly m = +-1
        let z = descriptors(&e, 3);
        assert_relative_eq!(z[3 + 1].0, 2.0, epsilon = 1e-12); // (a + b)/2
        assert_relative_eq!(z[3 - 1].0, 1.0, epsilon = 1e-12); // (a - b)/2
        let noisy: Vec<Point> =
            e.iter().enumerate().map(|(k, p)| p + Point::new(0.0, 0.01 * (-1.0f64).powi(k as i32))).collect();
        let f = low_pass(&noisy, 20);
        let err = f.iter().zip(&e).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        assert!(err < 1e-9, "{err}");
        assert_eq!(low_pass(&e, 200), e);
    }

    #[test]
    fn alignment_recovers_a_shifted_start() {
        let n = 200;
        let reference = resample(&ellipse(2.0, 1.0, 4000, 0.0), n, 0.0);
        // the same ellipse traced from another start, 10.3 samples on
        let total = perimeter(&reference);
        let shifted = resample(&ellipse(2.0, 1.0, 4000, 0.0), n, 10.3 * total / n as f64);
        let a = align(&reference, &shifted);
        let err = a.iter().zip(&reference).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max);
        assert!(err < 0.03 * total / n as f64, "max offset {err} vs spacing {}", total / n as f64);
    }

    /// Every pair of non-adjacent edges, in order: the reference for
    /// [`first_crossing`].
    fn first_crossing_by_every_pair(p: &[Point]) -> Option<(usize, usize)> {
        let n = p.len();
        (0..n)
            .flat_map(|i| (i + 2..n).map(move |j| (i, j)))
            .find(|&(i, j)| !(i == 0 && j == n - 1) && edges_meet(p, i, j))
    }

    #[test]
    fn binned_crossing_test_finds_the_first_crossing_of_every_pair_test() {
        // wobbly outlines, some folded over themselves by a large wobble or
        // a displaced vertex, from a fixed-seed generator
        let mut seed = 12345u64;
        let mut rand = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut crossed = 0;
        for case in 0..200 {
            let n = 20 + (rand() * 300.0) as usize;
            let amp = rand() * 0.6;
            let k = 2.0 + (rand() * 20.0).floor();
            let mut p: Vec<Point> = (0..n)
                .map(|m| {
                    let t = 2.0 * PI * m as f64 / n as f64;
                    let r = 1.0 + amp * (k * t).sin();
                    Point::new(
                        r * t.cos() * (1.0 + 3.0 * rand() * (case % 2) as f64 / n as f64),
                        0.3 * r * t.sin(),
                    )
                })
                .collect();
            if case % 3 == 0 {
                let m = (rand() * n as f64) as usize % n;
                p[m] = Point::new(2.0 * rand() - 1.0, 0.6 * rand() - 0.3);
            }
            let expect = first_crossing_by_every_pair(&p);
            crossed += expect.is_some() as usize;
            assert_eq!(first_crossing(&p), expect, "case {case}");
        }
        assert!(crossed > 20 && crossed < 180, "{crossed} of 200 cross: a test of both outcomes");
    }

    #[test]
    fn coarse_to_fine_alignment_recovers_a_far_shift() {
        // above EXACT_ALIGN_POINTS: the O(n log n) search, with the start
        // moved a third of the way round, on a wobbly outline
        let n = 5 * EXACT_ALIGN_POINTS + 123;
        let outline: Vec<Point> = (0..20_000)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / 20_000.0;
                let r = 1.0 + 0.2 * (3.0 * t).cos() + 0.05 * (7.0 * t).sin();
                Point::new(2.0 * r * t.cos(), r * t.sin())
            })
            .collect();
        let reference = resample(&outline, n, 0.0);
        let total = perimeter(&reference);
        let shifted = resample(&outline, n, (n as f64 / 3.0 + 0.3) * total / n as f64);
        let a = align(&reference, &shifted);
        let err = a.iter().zip(&reference).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max);
        assert!(err < 0.05 * total / n as f64, "max offset {err} vs spacing {}", total / n as f64);
    }
}
