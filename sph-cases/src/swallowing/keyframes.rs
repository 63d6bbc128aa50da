//! Keyframes: contours from masks or CSV files, the synthetic follow-on
//! frames, pixels to SI units, resampling and alignment, Fourier low-pass,
//! area conservation, and the [`ContourMotion`] through them.

use std::path::Path;

use sph_boundary::contour::{
    align, check_simple, low_pass, make_ccw, perimeter, resample, signed_area, Point,
};
use sph_boundary::ContourMotion;
use sph_core::{Result, SphError};

use crate::output::{num, write_atomic};

/// Read a contour CSV: `#` comment lines, a header `x_px,y_px`, then one
/// vertex per line (pixels, image axes: y down).
pub fn read_contour_csv(path: &Path) -> Result<Vec<Point>> {
    let text = std::fs::read_to_string(path).map_err(|e| SphError::io(path, e))?;
    parse_contour_csv(&text, &path.display().to_string())
}

/// Parse the text of a contour CSV ([`read_contour_csv`]); `what` names it
/// in errors.
pub fn parse_contour_csv(text: &str, what: &str) -> Result<Vec<Point>> {
    let mut pts = Vec::new();
    let mut header = false;
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if !header {
            if line.replace(' ', "") != "x_px,y_px" {
                return Err(SphError::InvalidGeometry(format!(
                    "{what} line {}: expected the header `x_px,y_px`, found `{line}`",
                    ln + 1
                )));
            }
            header = true;
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let parse = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite());
        match cells.as_slice() {
            [x, y] => match (parse(x), parse(y)) {
                (Some(x), Some(y)) => pts.push(Point::new(x, y)),
                _ => {
                    return Err(SphError::InvalidGeometry(format!(
                        "{what} line {}: `{line}` is not two finite numbers",
                        ln + 1
                    )))
                }
            },
            _ => {
                return Err(SphError::InvalidGeometry(format!(
                    "{what} line {}: expected 2 columns, found {}",
                    ln + 1,
                    cells.len()
                )))
            }
        }
    }
    if pts.is_empty() {
        return Err(SphError::InvalidGeometry(format!("{what}: no contour points (an empty frame)")));
    }
    Ok(pts)
}

/// Write a contour CSV with `#` comment lines `comments` (atomically).
pub fn write_contour_csv(path: &Path, pts: &[Point], comments: &[String]) -> Result<()> {
    let mut s = String::new();
    for c in comments {
        s.push_str("# ");
        s.push_str(c);
        s.push('\n');
    }
    s.push_str("x_px,y_px\n");
    for p in pts {
        s.push_str(&format!("{},{}\n", num(p[0]), num(p[1])));
    }
    write_atomic(path, s.as_bytes())
}

/// Synthetic follow-on keyframes, standing in for the report's frames that
/// are not available (its Fig. 11a: over 3 frames at 7 frames/s the upper
/// end of the bolus is pushed down by about 90 px while the lower end
/// stays).
///
/// Frame `f = 1..frames-1` moves every vertex of `frame0` (pixels, y down)
/// down by `push_px (f / (frames - 1)) phi(s)`, where
/// `s = (y_low - y) / (y_low - y_top)` runs from 0 at the lowest point to 1
/// at the top and `phi(s) = 3 s^2 - 2 s^3` (smoothstep: the lower end stays
/// and moves off smoothly). The map stays one-to-one (no folding) while
/// `1.5 push_px < y_low - y_top`. These frames are SYNTHETIC: files written
/// from them say so in their header.
pub fn synthetic_frames(frame0: &[Point], frames: usize, push_px: f64) -> Result<Vec<Vec<Point>>> {
    if !(2..=MAX_KEYFRAMES).contains(&frames) {
        return Err(SphError::invalid(
            "geometry.synthetic_frames",
            frames,
            format!("need 2 to {MAX_KEYFRAMES} frames (the motion is interpolated between them)"),
        ));
    }
    let y_top = frame0.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let y_low = frame0.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    let span = y_low - y_top;
    if !(push_px.is_finite() && push_px >= 0.0 && 1.5 * push_px < span) {
        return Err(SphError::invalid(
            "geometry.synthetic_push_px",
            push_px,
            format!("must be >= 0 and below 2/3 of the contour's height ({span:.1} px), or the wall folds"),
        ));
    }
    Ok((1..frames)
        .map(|f| {
            let d = push_px * f as f64 / (frames - 1) as f64;
            frame0
                .iter()
                .map(|p| {
                    let s = (y_low - p[1]) / span;
                    Point::new(p[0], p[1] + d * s * s * (3.0 - 2.0 * s))
                })
                .collect()
        })
        .collect())
}

/// How keyframes become wall motion.
#[derive(Debug, Clone)]
pub struct PipelineParams {
    /// Pixel size (m/px).
    pub pixel_size: f64,
    /// Image height (px), for flipping y up.
    pub image_height_px: f64,
    /// Target spacing of the contour points (m): the particle spacing.
    pub dx: f64,
    /// Fourier harmonics kept (|m| <= harmonics).
    pub harmonics: usize,
    /// Restore the initial area by extending the lower segment.
    pub conserve_area: bool,
    /// The lower segment: points below this fraction of the height of
    /// keyframe 0 (from its lowest point).
    pub lower_fraction: f64,
    /// Area error allowed (relative) over the motion.
    pub area_tolerance: f64,
}

/// What the pipeline did, for the summary.
#[derive(Debug, Clone, Default)]
pub struct PipelineReport {
    /// Points per contour.
    pub n_points: usize,
    /// Largest distance between a traced keyframe and its Fourier
    /// low-pass (m).
    pub low_pass_deviation: f64,
    /// Extension of the lower segment at each keyframe (m).
    pub extension: Vec<f64>,
    /// Frames added between keyframes so that the area stays within the
    /// tolerance.
    pub added_frames: usize,
    /// Largest relative area error over the motion (sampled 64 times per
    /// interval).
    pub max_area_error: f64,
    /// Area of keyframe 0 (m^2).
    pub area0: f64,
}

/// Pixels (x right, y down) to metres (x right, y up).
pub fn to_si(p: &[Point], pixel_size: f64, image_height_px: f64) -> Vec<Point> {
    p.iter().map(|q| Point::new(q[0] * pixel_size, (image_height_px - q[1]) * pixel_size)).collect()
}

/// Move the points below `y_cut` down by `e` and resample at the same
/// count from the same first point.
fn extend_lower(c: &[Point], y_cut: f64, e: f64) -> Vec<Point> {
    let moved: Vec<Point> =
        c.iter().map(|p| if p[1] < y_cut { Point::new(p[0], p[1] - e) } else { *p }).collect();
    resample(&moved, c.len(), 0.0)
}

/// The extension `e` that restores `area0` (the seed report's remedy, its
/// section 5.2, solved to 1e-6 of the area instead of stepping 1.2 px at a
/// time and overshooting): the area grows with `e` by about the width of
/// the contour at the cut, so a secant iteration converges in a few steps.
fn restore_area(c: &[Point], y_cut: f64, area0: f64, what: &str) -> Result<(Vec<Point>, f64)> {
    let f = |e: f64| signed_area(&extend_lower(c, y_cut, e)) - area0;
    let (mut e0, mut f0) = (0.0, f(0.0));
    if f0.abs() <= 1e-6 * area0 {
        return Ok((c.to_vec(), 0.0));
    }
    let y_min = c.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let e_floor = -0.9 * (y_cut - y_min).max(0.0);
    let mut e1 = if f0 < 0.0 { 1e-3 * area0.sqrt() } else { 0.5 * e_floor };
    let mut f1 = f(e1);
    for _ in 0..60 {
        if f1.abs() <= 1e-6 * area0 {
            return Ok((extend_lower(c, y_cut, e1), e1));
        }
        let slope = (f1 - f0) / (e1 - e0);
        if !(slope.is_finite() && slope > 0.0) {
            break;
        }
        let e2 = (e1 - f1 / slope).max(e_floor);
        (e0, f0) = (e1, f1);
        e1 = e2;
        f1 = f(e1);
    }
    Err(SphError::InvalidGeometry(format!(
        "{what}: extending the lower segment cannot restore the initial area {area0:.6e} m^2 (the cut \
         line y = {y_cut:.6e} m does not cross the contour twice, or the area grew); change \
         geometry.lower_fraction or set geometry.area_correction to \"none\""
    )))
}

/// Keyframe contours (pixels, image axes) at `times` to a [`ContourMotion`]
/// in SI units:
///
/// 1. pixels to metres (y flipped up), each contour checked (simple, with
///    an area), made counter-clockwise;
/// 2. resampled uniformly in arc length to `n` points, `n` the longest
///    perimeter over `dx`, keyframe 0 starting at its lowest vertex, each
///    later one aligned to the one before ([`align`]);
/// 3. Fourier low-pass with `harmonics` harmonics ([`low_pass`]);
/// 4. with `conserve_area`, the lower segment of each keyframe extended
///    until the area of keyframe 0 is restored; between keyframes the
///    spline's area is checked at 64 times per interval and a corrected
///    frame is added at the midpoint of any interval off by more than
///    `area_tolerance / 4`, up to 8 rounds.
pub fn build_motion(
    times: &[f64],
    frames_px: &[Vec<Point>],
    names: &[String],
    p: &PipelineParams,
) -> Result<(ContourMotion, PipelineReport)> {
    if frames_px.is_empty() {
        return Err(SphError::InvalidGeometry("no keyframes".into()));
    }
    if !(p.pixel_size.is_finite() && p.pixel_size > 0.0) {
        return Err(SphError::invalid("geometry.pixel_size", p.pixel_size, "must be finite and > 0 (m/px)"));
    }
    if !(p.lower_fraction > 0.0 && p.lower_fraction < 0.5) {
        return Err(SphError::invalid("geometry.lower_fraction", p.lower_fraction, "must be in (0, 0.5)"));
    }
    if !(p.area_tolerance > 0.0 && p.area_tolerance < 1.0) {
        return Err(SphError::invalid("geometry.area_tolerance", p.area_tolerance, "must be in (0, 1)"));
    }
    if p.harmonics < 2 {
        return Err(SphError::invalid("geometry.harmonics", p.harmonics, "must be >= 2"));
    }
    if frames_px.len() > MAX_KEYFRAMES {
        return Err(SphError::InvalidGeometry(format!(
            "{} keyframes, more than the {MAX_KEYFRAMES} allowed",
            frames_px.len()
        )));
    }
    let mut si = Vec::with_capacity(frames_px.len());
    for (f, c) in frames_px.iter().enumerate() {
        let mut q = to_si(c, p.pixel_size, p.image_height_px);
        let what = format!("keyframe {f} ({})", names.get(f).map(String::as_str).unwrap_or("?"));
        check_simple(&q, &what)?;
        make_ccw(&mut q);
        si.push(q);
    }
    // the fluid fills frame 0: refuse a spacing that would give more
    // particles than a run allows before resampling at it
    let fluid = signed_area(&si[0]).abs() / (p.dx * p.dx);
    if !fluid.is_finite() || fluid > crate::runner::MAX_PARTICLES as f64 {
        return Err(SphError::invalid(
            "numerics.dx",
            p.dx,
            format!(
                "frame 0 ({:.3e} m^2 at geometry.pixel_size = {:.3e} m/px) would hold {fluid:.3e} fluid particles, \
                 more than the {} this build allows",
                signed_area(&si[0]).abs(),
                p.pixel_size,
                crate::runner::MAX_PARTICLES
            ),
        ));
    }
    // n from the longest perimeter (corrected frames are longer: two passes)
    let mut n = contour_points(perimeter(&si[0]), p.dx, f64::round)?;
    let mut pass = 0;
    loop {
        let (frames, report) = prepare(&si, n, names, p)?;
        let longest = frames.iter().map(|c| perimeter(c)).fold(0.0, f64::max);
        let n_new = contour_points(longest, p.dx, f64::ceil)?;
        pass += 1;
        if n_new <= n || pass == 2 {
            return densify(times, frames, report, p);
        }
        n = n_new;
    }
}

/// Most keyframes a motion may have (built-in or from files): a swallow
/// filmed at 30 frames/s for 30 s.
pub const MAX_KEYFRAMES: usize = 1000;

/// Most wall points a contour may be resampled to.
const MAX_CONTOUR_POINTS: f64 = 1e6;

/// Points for a contour of length `perimeter` (m) at spacing `dx`,
/// `perimeter / dx` rounded by `round` (at least 16); an error naming `numerics.dx` if there would be more than
/// [`MAX_CONTOUR_POINTS`] (or the perimeter is not finite, from an extreme
/// `geometry.pixel_size`).
fn contour_points(perimeter: f64, dx: f64, round: fn(f64) -> f64) -> Result<usize> {
    let n = round(perimeter / dx);
    if !(n.is_finite() && n <= MAX_CONTOUR_POINTS) {
        return Err(SphError::invalid(
            "numerics.dx",
            dx,
            format!(
                "the wall contour ({perimeter:.4e} m long) would need {n:.3e} points at this spacing, at most \
                 {MAX_CONTOUR_POINTS:e}: use a larger dx or a smaller geometry.pixel_size"
            ),
        ));
    }
    Ok((n as usize).max(16))
}

fn prepare(
    si: &[Vec<Point>],
    n: usize,
    names: &[String],
    p: &PipelineParams,
) -> Result<(Vec<Vec<Point>>, PipelineReport)> {
    let mut report = PipelineReport { n_points: n, ..Default::default() };
    // keyframe 0 from its lowest vertex
    let c0 = &si[0];
    let low =
        (0..c0.len()).min_by(|&a, &b| c0[a][1].total_cmp(&c0[b][1]).then(c0[a][0].total_cmp(&c0[b][0])));
    let mut rotated = c0.clone();
    rotated.rotate_left(low.unwrap_or(0));
    let mut frames = vec![resample(&rotated, n, 0.0)];
    for c in &si[1..] {
        let a = align(frames.last().expect("non-empty"), c);
        frames.push(a);
    }
    for c in frames.iter_mut() {
        let f = low_pass(c, p.harmonics);
        report.low_pass_deviation =
            c.iter().zip(&f).map(|(a, b)| (a - b).norm()).fold(report.low_pass_deviation, f64::max);
        *c = f;
    }
    let area0 = signed_area(&frames[0]);
    report.area0 = area0;
    if p.conserve_area {
        let y_min = frames[0].iter().map(|q| q[1]).fold(f64::INFINITY, f64::min);
        let y_max = frames[0].iter().map(|q| q[1]).fold(f64::NEG_INFINITY, f64::max);
        let y_cut = y_min + p.lower_fraction * (y_max - y_min);
        report.extension.push(0.0);
        for (f, c) in frames.iter_mut().enumerate().skip(1) {
            let what = format!("keyframe {f} ({})", names.get(f).map(String::as_str).unwrap_or("?"));
            let (fixed, e) = restore_area(c, y_cut, area0, &what)?;
            *c = fixed;
            report.extension.push(e);
        }
    }
    for (f, c) in frames.iter().enumerate() {
        check_simple(c, &format!("keyframe {f} after resampling and area correction"))?;
    }
    Ok((frames, report))
}

fn densify(
    times: &[f64],
    mut frames: Vec<Vec<Point>>,
    mut report: PipelineReport,
    p: &PipelineParams,
) -> Result<(ContourMotion, PipelineReport)> {
    let mut times = times.to_vec();
    let area0 = report.area0;
    let y_min = frames[0].iter().map(|q| q[1]).fold(f64::INFINITY, f64::min);
    let y_max = frames[0].iter().map(|q| q[1]).fold(f64::NEG_INFINITY, f64::max);
    let y_cut = y_min + p.lower_fraction * (y_max - y_min);
    let mut motion = ContourMotion::new(times.clone(), frames.clone())?;
    let worst_in = |m: &ContourMotion, a: f64, b: f64| -> f64 {
        (0..=64).map(|s| (m.area(a + (b - a) * s as f64 / 64.0) / area0 - 1.0).abs()).fold(0.0, f64::max)
    };
    if p.conserve_area {
        for _round in 0..8 {
            let mut inserts = Vec::new();
            for i in 0..times.len().saturating_sub(1) {
                if worst_in(&motion, times[i], times[i + 1]) > p.area_tolerance / 4.0 {
                    let tm = 0.5 * (times[i] + times[i + 1]);
                    let c = motion.contour(tm);
                    let (fixed, _) = restore_area(&c, y_cut, area0, &format!("added frame at t = {tm} s"))?;
                    inserts.push((i + 1, tm, fixed));
                }
            }
            if inserts.is_empty() {
                break;
            }
            for (at, tm, c) in inserts.into_iter().rev() {
                times.insert(at, tm);
                frames.insert(at, c);
                report.added_frames += 1;
            }
            motion = ContourMotion::new(times.clone(), frames.clone())?;
        }
    }
    report.max_area_error = times.windows(2).map(|w| worst_in(&motion, w[0], w[1])).fold(0.0, f64::max);
    Ok((motion, report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn ellipse_px(cx: f64, cy: f64, a: f64, b: f64, n: usize) -> Vec<Point> {
        (0..n)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / n as f64;
                Point::new(cx + a * t.cos(), cy + b * t.sin())
            })
            .collect()
    }

    fn params(conserve: bool) -> PipelineParams {
        PipelineParams {
            pixel_size: 1e-3,
            image_height_px: 200.0,
            dx: 2e-3,
            harmonics: 30,
            conserve_area: conserve,
            lower_fraction: 0.15,
            area_tolerance: 0.01,
        }
    }

    #[test]
    fn csv_round_trip_and_errors() {
        let dir = std::env::temp_dir().join(format!("sph-kf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let c = ellipse_px(50.0, 60.0, 20.0, 10.0, 40);
        let path = dir.join("f.csv");
        write_contour_csv(&path, &c, &["SYNTHETIC test frame".into()]).unwrap();
        let back = read_contour_csv(&path).unwrap();
        assert_eq!(back.len(), 40);
        assert!(back.iter().zip(&c).all(|(a, b)| (a - b).norm() < 1e-9));
        let e = parse_contour_csv("x_px,y_px\n1,2\n3\n", "f.csv").unwrap_err().to_string();
        assert!(e.contains("f.csv line 3"), "{e}");
        assert!(parse_contour_csv("# only\nx_px,y_px\n", "g.csv")
            .unwrap_err()
            .to_string()
            .contains("empty frame"));
        assert!(parse_contour_csv("x,y\n1,2\n", "h.csv").unwrap_err().to_string().contains("header"));
        assert!(parse_contour_csv("x_px,y_px\n1,nan\n", "h.csv").is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn synthetic_frames_push_the_top_and_keep_the_bottom() {
        let c = ellipse_px(100.0, 100.0, 20.0, 60.0, 200);
        let f = synthetic_frames(&c, 3, 30.0).unwrap();
        assert_eq!(f.len(), 2);
        let top = |q: &[Point]| q.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        let low = |q: &[Point]| q.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
        assert!((top(&f[0]) - (top(&c) + 15.0)).abs() < 1e-9);
        assert!((top(&f[1]) - (top(&c) + 30.0)).abs() < 1e-9);
        assert!((low(&f[1]) - low(&c)).abs() < 1e-9);
        assert!(synthetic_frames(&c, 3, 100.0).is_err());
    }

    #[test]
    fn pixels_become_metres_with_y_up() {
        let p = to_si(&[Point::new(10.0, 20.0)], 4e-4, 512.0);
        assert!((p[0] - Point::new(4e-3, 492.0 * 4e-4)).norm() < 1e-15);
    }

    #[test]
    fn a_translating_ellipse_keeps_its_shape_and_area() {
        // an ellipse moving 20 px right over 2 frames: no area change, no
        // correction, the contour moves rigidly
        let frames: Vec<Vec<Point>> =
            (0..3).map(|f| ellipse_px(80.0 + 10.0 * f as f64, 100.0, 40.0, 25.0, 300)).collect();
        let names = vec!["a".to_string(), "b".into(), "c".into()];
        let (m, rep) = build_motion(&[0.0, 0.1, 0.2], &frames, &names, &params(true)).unwrap();
        assert!(rep.max_area_error < 1e-3, "{rep:?}");
        // only resampling noise is corrected: below 1e-3 dx
        assert!(rep.extension.iter().all(|e| e.abs() < 2e-6), "{:?}", rep.extension);
        let (mut p, mut v) = (Vec::new(), Vec::new());
        m.eval(0.05, &mut p, &mut v);
        // rigid: every point moves at 10 px / 0.1 s = 0.1 m/s to the right
        let worst = v.iter().map(|u| (u - Point::new(0.1, 0.0)).norm()).fold(0.0, f64::max);
        assert!(worst < 0.02 * 0.1, "velocity error {worst} m/s");
        // the point spacing is about dx
        let spacing = perimeter(&p) / p.len() as f64;
        assert!(spacing <= 2e-3 && spacing > 1.8e-3, "{spacing}");
    }

    #[test]
    fn a_shrinking_contour_is_extended_to_its_initial_area() {
        // the synthetic push on an upright ellipse loses area; the lower
        // segment is extended until it is back, within the tolerance at
        // every time
        let c = ellipse_px(100.0, 100.0, 25.0, 70.0, 400);
        let mut frames = vec![c.clone()];
        frames.extend(synthetic_frames(&c, 3, 40.0).unwrap());
        let names = vec!["0".to_string(), "1".into(), "2".into()];
        let (m_none, rep_none) = build_motion(&[0.0, 0.1, 0.2], &frames, &names, &params(false)).unwrap();
        assert!(rep_none.max_area_error > 0.1, "the push removes area: {rep_none:?}");
        let (m, rep) = build_motion(&[0.0, 0.1, 0.2], &frames, &names, &params(true)).unwrap();
        assert!(rep.max_area_error <= 0.01, "{rep:?}");
        assert!(rep.extension[2] > rep.extension[1] && rep.extension[1] > 0.0, "{rep:?}");
        let a0 = m.area(0.0);
        for k in 0..=100 {
            let t = 0.2 * k as f64 / 100.0;
            assert!((m.area(t) / a0 - 1.0).abs() <= 0.01, "t = {t}: {}", m.area(t) / a0);
        }
        assert!((m_none.area(0.2) / a0 - 1.0).abs() > 0.1);
    }
}
