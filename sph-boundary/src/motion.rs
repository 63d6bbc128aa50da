//! Prescribed wall motion.

use sph_core::{Result, SphError, Vector};

/// Where a wall particle is and how fast it moves at time `t`, given its
/// reference position `x0` (and its index, for sampled motion).
pub trait WallMotion<const D: usize>: Send + Sync {
    /// Position and velocity of particle `k` (reference position `x0`).
    fn state(&self, k: usize, x0: &Vector<D>, t: f64) -> (Vector<D>, Vector<D>);
    /// Largest speed of any particle at time `t` (for the time step).
    fn max_speed(&self, t: f64) -> f64;
    /// Acceleration of particle `k` at time `t` (for the wall pressure of
    /// the generalized wall condition). By default zero: right for walls at
    /// rest and for motions whose velocity is piecewise constant.
    fn acceleration(&self, _k: usize, _x0: &Vector<D>, _t: f64) -> Vector<D> {
        Vector::<D>::zeros()
    }
    /// True if the particles keep their mutual distances (rest, rigid
    /// motion).
    fn rigid(&self) -> bool {
        true
    }
}

/// Walls at rest.
#[derive(Debug, Clone, Copy, Default)]
pub struct Static;

impl<const D: usize> WallMotion<D> for Static {
    fn state(&self, _k: usize, x0: &Vector<D>, _t: f64) -> (Vector<D>, Vector<D>) {
        (*x0, Vector::<D>::zeros())
    }
    fn max_speed(&self, _t: f64) -> f64 {
        0.0
    }
}

/// Rigid translation `x = x0 + A sin(omega t)`, `v = A omega cos(omega t)`
/// (a shaken tank, a piston).
#[derive(Debug, Clone, Copy)]
pub struct Oscillation<const D: usize> {
    /// Amplitude vector (m).
    pub amplitude: Vector<D>,
    /// Angular frequency (rad/s).
    pub omega: f64,
}

impl<const D: usize> WallMotion<D> for Oscillation<D> {
    fn state(&self, _k: usize, x0: &Vector<D>, t: f64) -> (Vector<D>, Vector<D>) {
        let (s, c) = (self.omega * t).sin_cos();
        (x0 + self.amplitude * s, self.amplitude * (self.omega * c))
    }
    fn acceleration(&self, _k: usize, _x0: &Vector<D>, t: f64) -> Vector<D> {
        self.amplitude * (-self.omega * self.omega * (self.omega * t).sin())
    }
    fn max_speed(&self, _t: f64) -> f64 {
        self.amplitude.norm() * self.omega.abs()
    }
}

/// Rigid motion given by closures `x = x0 + d(t)`, `v = d'(t)`.
pub struct RigidMotion<const D: usize> {
    displacement: Box<dyn Fn(f64) -> Vector<D> + Send + Sync>,
    velocity: Box<dyn Fn(f64) -> Vector<D> + Send + Sync>,
    max_speed: f64,
}

impl<const D: usize> RigidMotion<D> {
    /// From a displacement and its derivative; `max_speed` bounds |d'(t)|.
    pub fn new(
        displacement: impl Fn(f64) -> Vector<D> + Send + Sync + 'static,
        velocity: impl Fn(f64) -> Vector<D> + Send + Sync + 'static,
        max_speed: f64,
    ) -> Self {
        Self { displacement: Box::new(displacement), velocity: Box::new(velocity), max_speed }
    }
}

impl<const D: usize> WallMotion<D> for RigidMotion<D> {
    fn state(&self, _k: usize, x0: &Vector<D>, t: f64) -> (Vector<D>, Vector<D>) {
        (x0 + (self.displacement)(t), (self.velocity)(t))
    }
    /// The central difference of the velocity over `2 e`,
    /// `e = 1e-6 max(1, |t|)` s.
    fn acceleration(&self, _k: usize, _x0: &Vector<D>, t: f64) -> Vector<D> {
        let e = 1e-6 * t.abs().max(1.0);
        ((self.velocity)(t + e) - (self.velocity)(t - e)) / (2.0 * e)
    }
    fn max_speed(&self, _t: f64) -> f64 {
        self.max_speed
    }
}

/// Motion sampled at keyframes: `positions[f][k]` is particle `k` at
/// `times[f]`. Positions are interpolated linearly; the velocity is the
/// slope of the current interval, so integrating it reproduces the
/// keyframes exactly, and the acceleration is zero between keyframes (the
/// jumps at keyframes are not seen). Before the first and after the last keyframe the walls
/// rest at the end positions.
#[derive(Debug, Clone)]
pub struct Sampled<const D: usize> {
    times: Vec<f64>,
    positions: Vec<Vec<Vector<D>>>,
}

impl<const D: usize> Sampled<D> {
    /// From keyframes (at least one; strictly increasing times; the same
    /// particle count in every frame).
    pub fn new(times: Vec<f64>, positions: Vec<Vec<Vector<D>>>) -> Result<Self> {
        if times.is_empty() || times.len() != positions.len() {
            return Err(SphError::InvalidGeometry(format!(
                "sampled motion needs one position set per time ({} times, {} sets)",
                times.len(),
                positions.len()
            )));
        }
        for w in times.windows(2) {
            if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
                return Err(SphError::invalid(
                    "times",
                    format!("{} then {}", w[0], w[1]),
                    "must increase strictly",
                ));
            }
        }
        let n = positions[0].len();
        if let Some(f) = positions.iter().position(|p| p.len() != n) {
            return Err(SphError::InvalidGeometry(format!(
                "keyframe {f} has {} particles, keyframe 0 has {n}",
                positions[f].len()
            )));
        }
        Ok(Self { times, positions })
    }

    /// Read from CSV text with columns `t,particle,x[,y[,z]]` (`#` comments
    /// and a header line allowed).
    pub fn from_csv(text: &str) -> Result<Self> {
        let mut rows: Vec<(f64, usize, Vector<D>)> = Vec::new();
        for (ln, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') || line.starts_with('t') {
                continue;
            }
            let cols: Vec<&str> = line.split(',').map(str::trim).collect();
            if cols.len() != 2 + D {
                return Err(SphError::InvalidGeometry(format!(
                    "line {}: expected {} columns (t,particle,coordinates), found {}",
                    ln + 1,
                    2 + D,
                    cols.len()
                )));
            }
            let num = |c: &str, what: &str| -> Result<f64> {
                c.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                    SphError::invalid(format!("line {} {what}", ln + 1), c, "not a finite number")
                })
            };
            let t = num(cols[0], "t")?;
            let k: usize = cols[1].parse().map_err(|_| {
                SphError::invalid(format!("line {} particle", ln + 1), cols[1], "not an index")
            })?;
            let mut x = Vector::<D>::zeros();
            for d in 0..D {
                x[d] = num(cols[2 + d], "coordinate")?;
            }
            rows.push((t, k, x));
        }
        let mut times: Vec<f64> = rows.iter().map(|r| r.0).collect();
        times.sort_by(f64::total_cmp);
        times.dedup();
        let n = rows.iter().map(|r| r.1 + 1).max().unwrap_or(0);
        let mut positions = vec![vec![Vector::<D>::repeat(f64::NAN); n]; times.len()];
        for (t, k, x) in rows {
            let f = times.partition_point(|&s| s < t);
            positions[f][k] = x;
        }
        for (f, frame) in positions.iter().enumerate() {
            if let Some(k) = frame.iter().position(|x| x[0].is_nan()) {
                return Err(SphError::InvalidGeometry(format!("particle {k} missing at t = {}", times[f])));
            }
        }
        Self::new(times, positions)
    }

    /// Number of particles per keyframe.
    pub fn n_particles(&self) -> usize {
        self.positions[0].len()
    }

    /// Positions at the first keyframe.
    pub fn first(&self) -> &[Vector<D>] {
        &self.positions[0]
    }
}

impl<const D: usize> WallMotion<D> for Sampled<D> {
    fn rigid(&self) -> bool {
        false
    }

    fn state(&self, k: usize, _x0: &Vector<D>, t: f64) -> (Vector<D>, Vector<D>) {
        let n = self.times.len();
        if n == 1 || t <= self.times[0] {
            return (self.positions[0][k], Vector::<D>::zeros());
        }
        if t >= self.times[n - 1] {
            return (self.positions[n - 1][k], Vector::<D>::zeros());
        }
        let f = self.times.partition_point(|&s| s <= t) - 1;
        let (t0, t1) = (self.times[f], self.times[f + 1]);
        let (a, b) = (self.positions[f][k], self.positions[f + 1][k]);
        let v = (b - a) / (t1 - t0);
        (a + v * (t - t0), v)
    }

    fn max_speed(&self, _t: f64) -> f64 {
        let mut m: f64 = 0.0;
        for f in 0..self.times.len().saturating_sub(1) {
            let dt = self.times[f + 1] - self.times[f];
            for k in 0..self.n_particles() {
                m = m.max((self.positions[f + 1][k] - self.positions[f][k]).norm() / dt);
            }
        }
        m
    }
}

/// A natural cubic spline through `(t_i, y_i)`: twice continuously
/// differentiable, the second derivative zero at the end keys; a straight
/// line through two keys (Press et al., Numerical Recipes, 3rd ed., 3.3).
#[derive(Debug, Clone, PartialEq)]
struct Spline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the keys.
    m: Vec<f64>,
}

impl Spline {
    /// The spline through the keys (`t` strictly increasing, two or more).
    fn new(t: &[f64], y: Vec<f64>) -> Self {
        let n = t.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            // the tridiagonal system for M_1..M_{n-2} (Thomas algorithm):
            // h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1}
            //   = 6 ((y_{i+1} - y_i) / h_i - (y_i - y_{i-1}) / h_{i-1})
            let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            let (mut c, mut d) = (vec![0.0; n], vec![0.0; n]);
            for i in 1..n - 1 {
                let rhs = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
                let diag = 2.0 * (h[i - 1] + h[i]) - h[i - 1] * c[i - 1];
                c[i] = h[i] / diag;
                d[i] = (rhs - h[i - 1] * d[i - 1]) / diag;
            }
            for i in (1..n - 1).rev() {
                m[i] = d[i] - c[i] * m[i + 1];
            }
        }
        Self { t: t.to_vec(), y, m }
    }

    /// Value, slope and curvature at `t`; before the first key and after
    /// the last, the end value with zero derivatives.
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        let n = self.t.len();
        if t < self.t[0] {
            return (self.y[0], 0.0, 0.0);
        }
        if t > self.t[n - 1] {
            return (self.y[n - 1], 0.0, 0.0);
        }
        let i = (self.t.partition_point(|&s| s <= t) - 1).min(n - 2);
        self.on_segment(i, (t - self.t[i]) / (self.t[i + 1] - self.t[i]))
    }

    /// Value, slope and curvature at the fraction `b` of segment `i`.
    fn on_segment(&self, i: usize, b: f64) -> (f64, f64, f64) {
        let h = self.t[i + 1] - self.t[i];
        let a = 1.0 - b;
        let (y0, y1, m0, m1) = (self.y[i], self.y[i + 1], self.m[i], self.m[i + 1]);
        let y = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let dy = (y1 - y0) / h + (-(3.0 * a * a - 1.0) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        (y, dy, a * m0 + b * m1)
    }

    /// The largest |slope| over the keys' span: on each segment the slope
    /// is quadratic, so at an end or where the curvature vanishes.
    fn max_abs_slope(&self) -> f64 {
        let mut best = 0.0f64;
        for i in 0..self.t.len() - 1 {
            let (m0, m1) = (self.m[i], self.m[i + 1]);
            let mut at = vec![0.0, 1.0];
            if m0 != m1 {
                let b = m0 / (m0 - m1);
                if b > 0.0 && b < 1.0 {
                    at.push(b);
                }
            }
            for b in at {
                best = best.max(self.on_segment(i, b).1.abs());
            }
        }
        best
    }
}

/// A rigid motion from keyframes: at times `t_i`, the body's displacement
/// `d_i` from its reference position and (2D) its angle `theta_i` (rad,
/// counter-clockwise) about `centre` (a point of the body at its reference
/// position), each interpolated by a natural cubic spline, so positions,
/// velocities and accelerations are continuous:
/// `x = c + d(t) + R(theta(t)) (x0 - c)`,
/// `v = d'(t) + theta'(t) e_z x R (x0 - c)`,
/// `a = d''(t) + theta'' e_z x R (x0 - c) - theta'^2 R (x0 - c)`.
/// Before the first key and after the last the body rests at the end
/// keys' placement. A wavemaker's paddle, a recorded wall motion
/// (DualSPHysics' motion files play the same role).
#[derive(Debug, Clone, PartialEq)]
pub struct Keyframes<const D: usize> {
    displacement: Vec<Spline>,
    angle: Option<Spline>,
    /// Centre of the rotation (m).
    pub centre: Vector<D>,
}

impl<const D: usize> Keyframes<D> {
    /// Read CSV text: `#` comments, a header `time,x,y` (2D, with an
    /// optional fourth column `angle`) or `time,x,y,z` (3D), then one row
    /// per key, the times strictly increasing. `source` names the file in
    /// messages.
    pub fn from_csv(text: &str, centre: Vector<D>, source: &str) -> Result<Self> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !(l.trim().is_empty() || l.trim_start().starts_with('#')));
        let axes = ["x", "y", "z"];
        let header: Vec<String> = match lines.next() {
            Some((_, l)) => l.split(',').map(|c| c.trim().to_string()).collect(),
            None => {
                return Err(SphError::invalid(source, "(empty)", "a keyframe file needs a header and rows"))
            }
        };
        let mut expected: Vec<&str> = std::iter::once("time").chain(axes[..D].iter().copied()).collect();
        if D == 2 && header.len() == 4 {
            expected.push("angle");
        }
        if header != expected {
            return Err(SphError::invalid(
                source,
                format!("header \"{}\"", header.join(",")),
                format!(
                    "must be \"{}\"{}",
                    expected[..D + 1].join(","),
                    if D == 2 { " or with a fourth column \"angle\" (rad)" } else { "" }
                ),
            ));
        }
        let cols = expected.len();
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for (ln, line) in lines {
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            if cells.len() != cols {
                return Err(SphError::invalid(
                    format!("{source} line {}", ln + 1),
                    line.trim(),
                    format!("needs {cols} columns ({})", expected.join(",")),
                ));
            }
            let mut row = Vec::with_capacity(cols);
            for (c, cell) in cells.iter().enumerate() {
                let v = cell.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                    SphError::invalid(
                        format!("{source} line {} {}", ln + 1, expected[c]),
                        cell,
                        "not a finite number",
                    )
                })?;
                row.push(v);
            }
            if let Some(prev) = rows.last() {
                if row[0] <= prev[0] {
                    return Err(SphError::invalid(
                        format!("{source} line {} time", ln + 1),
                        row[0],
                        format!("must be later than the row before ({})", prev[0]),
                    ));
                }
            }
            rows.push(row);
        }
        if rows.len() < 2 {
            return Err(SphError::invalid(source, format!("{} rows", rows.len()), "needs at least 2 keys"));
        }
        if centre.iter().any(|c| !c.is_finite()) {
            return Err(SphError::invalid(
                format!("{source} centre"),
                format!("{:?}", centre.as_slice()),
                "must be finite",
            ));
        }
        let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
        let column = |c: usize| Spline::new(&t, rows.iter().map(|r| r[c]).collect());
        Ok(Self {
            displacement: (1..=D).map(column).collect(),
            angle: (cols == D + 2).then(|| column(D + 1)),
            centre,
        })
    }

    /// The first and last key times (s).
    pub fn span(&self) -> (f64, f64) {
        let t = &self.displacement[0].t;
        (t[0], t[t.len() - 1])
    }

    /// True if the keys turn the body.
    pub fn rotates(&self) -> bool {
        self.angle.is_some()
    }

    /// The largest speed of a point at most `radius` from the centre.
    pub fn max_speed_within(&self, radius: f64) -> f64 {
        let v: f64 = self.displacement.iter().map(|s| s.max_abs_slope().powi(2)).sum::<f64>().sqrt();
        v + self.angle.as_ref().map_or(0.0, |a| a.max_abs_slope() * radius)
    }

    /// Position, velocity and acceleration of the point `x0` at `t`.
    pub fn kinematics(&self, x0: &Vector<D>, t: f64) -> (Vector<D>, Vector<D>, Vector<D>) {
        let (mut x, mut v, mut acc) = (Vector::<D>::zeros(), Vector::<D>::zeros(), Vector::<D>::zeros());
        for (k, s) in self.displacement.iter().enumerate() {
            let (d, dd, ddd) = s.eval(t);
            x[k] = d;
            v[k] = dd;
            acc[k] = ddd;
        }
        let r = x0 - self.centre;
        match &self.angle {
            None => x += x0,
            Some(a) => {
                let (th, w, al) = a.eval(t);
                let (sn, cs) = th.sin_cos();
                let mut rr = r;
                rr[0] = cs * r[0] - sn * r[1];
                rr[1] = sn * r[0] + cs * r[1];
                let mut perp = Vector::<D>::zeros();
                perp[0] = -rr[1];
                perp[1] = rr[0];
                x += self.centre + rr;
                v += perp * w;
                acc += perp * al - rr * (w * w);
            }
        }
        (x, v, acc)
    }
}

/// A [`Keyframes`] motion of particles at most `radius` from its centre.
#[derive(Debug, Clone)]
pub struct Keyframed<const D: usize> {
    /// The keys.
    pub frames: std::sync::Arc<Keyframes<D>>,
    /// Bound on the particles' distance from the centre (m).
    pub radius: f64,
}

impl<const D: usize> WallMotion<D> for Keyframed<D> {
    fn state(&self, _k: usize, x0: &Vector<D>, t: f64) -> (Vector<D>, Vector<D>) {
        let (x, v, _) = self.frames.kinematics(x0, t);
        (x, v)
    }
    fn acceleration(&self, _k: usize, x0: &Vector<D>, t: f64) -> Vector<D> {
        self.frames.kinematics(x0, t).2
    }
    fn max_speed(&self, _t: f64) -> f64 {
        self.frames.max_speed_within(self.radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Keys sampled from a smooth path: the spline passes through them,
    /// follows the path between them, and its velocity and acceleration are
    /// the derivatives of its positions (central differences); with two
    /// keys of the angle it is the uniform rotation.
    #[test]
    fn keyframes_interpolate_smoothly_and_their_derivatives_agree() {
        let path = |t: f64| (0.1 * (3.0 * t).sin(), 0.05 * t * t, 0.4 * t);
        let mut text = String::from("# a test path\ntime,x,y,angle\n");
        let n = 41;
        for i in 0..n {
            let t = 2.0 * i as f64 / (n - 1) as f64;
            let (x, y, a) = path(t);
            text.push_str(&format!("{t},{x},{y},{a}\n"));
        }
        let c = Vector::<2>::new(0.5, 0.2);
        let k = Keyframes::<2>::from_csv(&text, c, "test").unwrap();
        assert_eq!(k.span(), (0.0, 2.0));
        let x0 = Vector::<2>::new(0.8, 0.2);
        let exact = |t: f64| {
            let (dx, dy, a) = path(t);
            let r = x0 - c;
            Vector::<2>::new(
                c[0] + dx + a.cos() * r[0] - a.sin() * r[1],
                c[1] + dy + a.sin() * r[0] + a.cos() * r[1],
            )
        };
        for i in 0..n {
            let t = 2.0 * i as f64 / (n - 1) as f64;
            assert!((k.kinematics(&x0, t).0 - exact(t)).norm() < 1e-12, "at the key t = {t}");
        }
        let m = Keyframed { frames: std::sync::Arc::new(k.clone()), radius: 0.3 };
        let h = 1e-5;
        for t in [0.13, 0.77, 1.21, 1.93] {
            let (x, v) = m.state(0, &x0, t);
            // a cubic spline at key spacing 0.05 follows the path to
            // O(spacing^4) in position
            assert!((x - exact(t)).norm() < 1e-5, "t = {t}: {}", (x - exact(t)).norm());
            let dv = (m.state(0, &x0, t + h).0 - m.state(0, &x0, t - h).0) / (2.0 * h);
            assert!((v - dv).norm() < 1e-8, "velocity at t = {t}");
            let da = (m.state(0, &x0, t + h).1 - m.state(0, &x0, t - h).1) / (2.0 * h);
            assert!((m.acceleration(0, &x0, t) - da).norm() < 1e-6, "acceleration at t = {t}");
            assert!(v.norm() <= m.max_speed(t), "the speed bound holds at t = {t}");
        }
        // after the last key the body rests there
        assert_eq!(m.state(0, &x0, 3.0).0, k.kinematics(&x0, 2.0).0);
        assert_eq!(m.state(0, &x0, 3.0).1, Vector::<2>::zeros());
        // two keys of the angle: the uniform rotation at omega = 0.7 rad/s
        let k2 = Keyframes::<2>::from_csv("time,x,y,angle\n0,0,0,0\n2,0,0,1.4\n", c, "test").unwrap();
        let rot = crate::bodies::Rotation::<2> { centre: c, omega: 0.7, axis: [0.0, 0.0, 1.0], radius: 0.3 };
        for t in [0.0, 0.5, 1.3, 2.0] {
            let (a, b) = (k2.kinematics(&x0, t), rot.state(0, &x0, t));
            assert!((a.0 - b.0).norm() < 1e-14 && (a.1 - b.1).norm() < 1e-14, "t = {t}");
            assert!((a.2 - rot.acceleration(0, &x0, t)).norm() < 1e-13, "t = {t}");
        }
        assert!(
            (Keyframed { frames: std::sync::Arc::new(k2), radius: 0.3 }.max_speed(0.0) - 0.21).abs() < 1e-14
        );
    }

    /// Bad keyframe files name the line and the reason.
    #[test]
    fn keyframes_reject_bad_files() {
        let c = Vector::<2>::zeros();
        for (text, says) in [
            ("", "header"),
            ("t,x,y\n0,0,0\n1,0,0\n", "must be \"time,x,y\""),
            ("time,x,y\n0,0,0\n", "at least 2 keys"),
            ("time,x,y\n0,0,0\n0,1,0\n", "line 3 time"),
            ("time,x,y\n0,0,0\n1,nan,0\n", "line 3 x"),
            ("time,x,y\n0,0,0\n1,0\n", "needs 3 columns"),
        ] {
            let e = Keyframes::<2>::from_csv(text, c, "f.csv").unwrap_err().to_string();
            assert!(e.contains(says) || (says == "header" && e.contains("empty")), "{text:?}: {e}");
        }
        let e = Keyframes::<3>::from_csv("time,x,y,angle\n0,0,0,0\n1,0,0,0\n", Vector::<3>::zeros(), "f")
            .unwrap_err()
            .to_string();
        assert!(e.contains("time,x,y,z"), "{e}");
    }

    #[test]
    fn sampled_motion_interpolates_and_its_velocity_integrates_to_the_keyframes() {
        let text = "# t,particle,x,y\nt,particle,x,y\n0,0,0,0\n0,1,1,0\n0.5,0,0.1,0.2\n0.5,1,1,0.3\n1.0,0,0.1,0.4\n1.0,1,0.9,0.3\n";
        let m = Sampled::<2>::from_csv(text).unwrap();
        assert_eq!(m.n_particles(), 2);
        let x0 = Vector::<2>::zeros();
        let (x, v) = m.state(0, &x0, 0.25);
        assert!((x - Vector::<2>::new(0.05, 0.1)).norm() < 1e-14);
        assert!((v - Vector::<2>::new(0.2, 0.4)).norm() < 1e-14);
        // integrate the velocity with small steps: reproduces the last keyframe
        let mut y = m.first()[1];
        let dt = 1e-3;
        for k in 0..1000 {
            y += m.state(1, &x0, (k as f64 + 0.5) * dt).1 * dt;
        }
        assert!((y - Vector::<2>::new(0.9, 0.3)).norm() < 1e-12, "{y:?}");
        // rests outside the keyframe range
        assert_eq!(m.state(1, &x0, 2.0).1, Vector::<2>::zeros());
        // fastest: particle 1 rising 0.3 in 0.5 s
        assert!((m.max_speed(0.0) - 0.6).abs() < 1e-12);
    }

    #[test]
    fn sampled_motion_rejects_bad_files() {
        let e = Sampled::<2>::from_csv("0,0,0\n").unwrap_err().to_string();
        assert!(e.contains("expected 4 columns"), "{e}");
        let e = Sampled::<2>::from_csv("0,0,0,x\n").unwrap_err().to_string();
        assert!(e.contains("not a finite number"), "{e}");
        let e = Sampled::<2>::from_csv("0,0,0,0\n0,1,0,0\n1,0,1,1\n").unwrap_err().to_string();
        assert!(e.contains("particle 1 missing at t = 1"), "{e}");
        let e = Sampled::<1>::new(vec![1.0, 1.0], vec![vec![], vec![]]).unwrap_err().to_string();
        assert!(e.contains("increase strictly"), "{e}");
    }

    #[test]
    fn oscillation_velocity_is_the_derivative_of_position() {
        let m = Oscillation { amplitude: Vector::<2>::new(0.01, 0.0), omega: 3.0 };
        let x0 = Vector::<2>::new(1.0, 2.0);
        let (t, e) = (0.4, 1e-6);
        let fd = (m.state(0, &x0, t + e).0 - m.state(0, &x0, t - e).0) / (2.0 * e);
        assert!((fd - m.state(0, &x0, t).1).norm() < 1e-8);
        assert!((m.max_speed(0.0) - 0.03).abs() < 1e-15);
        let fd = (m.state(0, &x0, t + e).1 - m.state(0, &x0, t - e).1) / (2.0 * e);
        assert!((fd - m.acceleration(0, &x0, t)).norm() < 1e-7);
    }

    #[test]
    fn rigid_motion_acceleration_is_the_derivative_of_its_velocity() {
        // d(t) = (t^3, 0): v = (3 t^2, 0), a = (6 t, 0)
        let m = RigidMotion::<2>::new(
            |t| Vector::<2>::new(t * t * t, 0.0),
            |t| Vector::<2>::new(3.0 * t * t, 0.0),
            10.0,
        );
        let a = m.acceleration(0, &Vector::<2>::zeros(), 0.5);
        assert!((a - Vector::<2>::new(3.0, 0.0)).norm() < 1e-6, "{a}");
    }
}
