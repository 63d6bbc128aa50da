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

#[cfg(test)]
mod tests {
    use super::*;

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
