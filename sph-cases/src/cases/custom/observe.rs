//! What a custom scene observes while it runs: point and line probes
//! (Shepard-interpolated from the fluid, [`probe_weights`]), free-surface
//! gauges, and the force and torque on each wall body, written as the
//! diagnostics' columns, `probes.csv`, `forces.csv` and the line probes'
//! profiles.

use super::*;

/// `W(r)` and `dW/dr` of the scene's kernel at its smoothing length.
pub(crate) type KernelFn = Box<dyn Fn(f64) -> (f64, f64)>;

/// The scene's kernel at its smoothing length, and its support radius.
pub(crate) fn kernel_fn<const D: usize>(scene: &Scene) -> Result<(KernelFn, f64)> {
    struct Visit(f64);
    impl<const D: usize> sph_kernels::KernelVisitor<D> for Visit {
        type Output = (KernelFn, f64);
        fn visit<K: Kernel<D>>(self, k: K) -> Self::Output {
            let h = self.0;
            let support = k.support(h);
            (Box::new(move |r| (k.w(r, h), k.dw_dr(r, h))), support)
        }
    }
    sph_kernels::with_kernel::<D, _>(&scene.methods.kernel.name, Visit(scene.h()))
}

/// The weights `phi_j` of a probe's reading `f(x) = sum_j phi_j f_j`
/// from the fluid particles at offsets `d_j = x_j - x` with volumes `V_j`:
/// first-order moving least squares (the corrected Shepard
/// interpolation), `phi_j = V_j W_j [1, d_j] . M^-1 e_0` with the moment
/// matrix `M = sum_j V_j W_j [1, d_j] [1, d_j]^T`, exact for a linear
/// field, also where the support is cut (a probe on a wall surface
/// extrapolates the fluid's profile to it). Where `M` is singular (fewer
/// than `D + 1` particles in general position) it falls back to Shepard's
/// `phi_j = V_j W_j / sum_k V_k W_k`; `None` where no particle is within
/// the support (a dry probe).
pub fn probe_weights<const D: usize>(
    pts: &[(Vector<D>, f64)],
    kernel: &dyn Fn(f64) -> (f64, f64),
) -> Option<Vec<f64>> {
    let w: Vec<f64> = pts.iter().map(|(d, v)| v * kernel(d.norm()).0).collect();
    let wsum: f64 = w.iter().sum();
    if wsum.is_nan() || wsum <= 0.0 {
        return None;
    }
    let n = D + 1;
    let basis = |d: &Vector<D>| {
        let mut b = [0.0f64; 4];
        b[0] = 1.0;
        b[1..=D].copy_from_slice(d.as_slice());
        b
    };
    // the moment matrix, scaled by the support so its entries are O(1)
    let scale = pts.iter().fold(0.0f64, |m, (d, _)| m.max(d.norm())).max(f64::MIN_POSITIVE);
    let mut m = [[0.0f64; 5]; 4];
    for ((d, _), wj) in pts.iter().zip(&w) {
        let b = basis(&(d / scale));
        for r in 0..n {
            for c in 0..n {
                m[r][c] += wj / wsum * b[r] * b[c];
            }
        }
    }
    m[0][n] = 1.0;
    // Gauss-Jordan with partial pivoting on [M | e_0]
    let mut singular = false;
    for col in 0..n {
        let piv = (col..n).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs())).expect("rows");
        if m[piv][col].abs() < 1e-8 {
            singular = true;
            break;
        }
        m.swap(col, piv);
        for r in 0..n {
            if r != col {
                let f = m[r][col] / m[col][col];
                let pivot_row = m[col];
                for (x, p) in m[r][col..=n].iter_mut().zip(&pivot_row[col..=n]) {
                    *x -= f * p;
                }
            }
        }
    }
    if singular {
        return Some(w.iter().map(|wj| wj / wsum).collect());
    }
    let e: Vec<f64> = (0..n).map(|r| m[r][n] / m[r][r]).collect();
    Some(
        pts.iter()
            .zip(&w)
            .map(|((d, _), wj)| {
                let b = basis(&(d / scale));
                wj / wsum * (0..n).map(|k| e[k] * b[k]).sum::<f64>()
            })
            .collect(),
    )
}

/// The viscous pair acceleration `dv_i/dt` of pair `(a, b)` under `v`.
fn viscous_pair<const D: usize>(
    v: &Viscosity,
    a: &PairData<D>,
    b: &PairData<D>,
    grad: Vector<D>,
    h: f64,
) -> Vector<D> {
    struct Visit<'a, const D: usize> {
        a: &'a PairData<D>,
        b: &'a PairData<D>,
        grad: Vector<D>,
        h: f64,
    }
    impl<const D: usize> ViscosityVisitor for Visit<'_, D> {
        type Output = Vector<D>;
        fn visit<V: ViscosityModel>(self, v: V) -> Vector<D> {
            let r_ij = self.a.x - self.b.x;
            let r2 = r_ij.norm_squared();
            match V::FORM {
                PairForm::Off => Vector::<D>::zeros(),
                PairForm::Radial => {
                    let p = RadialPair {
                        h: self.h,
                        eta2: 0.01 * self.h * self.h,
                        vr: (self.a.v - self.b.v).dot(&r_ij),
                        r2,
                        m_j: self.b.m,
                        rho_i: self.a.rho,
                        rho_j: self.b.rho,
                        c_i: self.a.c,
                        c_j: self.b.c,
                    };
                    self.grad * v.radial(&p)
                }
                PairForm::Vector => {
                    v.vector(&ForcePair { a: self.a, b: self.b, r_ij, r2, grad: self.grad, h: self.h })
                }
            }
        }
    }
    v.visit(Visit { a, b, grad, h })
}

pub(super) struct CustomObserver<const D: usize> {
    pub(super) rho0: f64,
    pub(super) h: f64,
    pub(super) kernel: KernelFn,
    pub(super) support: f64,
    pub(super) eos: sph_eos::AnyEos,
    pub(super) viscosity: Viscosity,
    pub(super) probes: Vec<Probe<D>>,
    pub(super) bodies: Vec<(String, Range<usize>, Vector<D>, BodyMotion<D>)>,
    pub(super) dx: f64,
    /// Per probe (line probes only): how many of its times are sampled,
    /// and the rows `time, s, x.., p, rho, u..` so far.
    pub(super) lines: Vec<(usize, Vec<Vec<f64>>)>,
    pub(super) domain: Domain<D>,
}

impl<const D: usize> CustomObserver<D> {
    pub(super) fn probe_columns(&self) -> Vec<String> {
        let mut c = Vec::new();
        for p in &self.probes {
            let n = &p.name;
            match p.kind {
                ProbeKind::Point(_) => {
                    c.push(format!("{n}_p"));
                    c.push(format!("{n}_rho"));
                    c.extend(VEL[..D].iter().map(|a| format!("{n}_{a}")));
                }
                ProbeKind::Gauge(..) => c.push(format!("{n}_eta")),
                ProbeKind::Line(..) => {}
            }
        }
        c
    }

    pub(super) fn force_columns(&self) -> Vec<String> {
        let mut c = Vec::new();
        for (n, ..) in &self.bodies {
            for part in ["f", "fp", "fv"] {
                c.extend(AXES[..D].iter().map(|a| format!("{n}_{part}{a}")));
            }
            if D == 2 {
                c.push(format!("{n}_tz"));
            } else {
                c.extend(AXES.iter().map(|a| format!("{n}_t{a}")));
            }
        }
        c
    }

    /// A gauge's free-surface elevation: the highest point of its vertical
    /// line where the fluid's kernel sum `sum_j V_j W(x - x_j)` (1 inside
    /// the fluid, about 1/2 at a free surface) reaches 1/2, sampled every
    /// dx/4 from the top down and interpolated linearly between samples;
    /// `NaN` where the line meets no fluid.
    fn gauge(&self, probe: &Probe<D>, t: f64, fluid: &[Vector<D>], p: &Particles<D>, n: usize) -> f64 {
        let ProbeKind::Gauge(x0, bottom, top) = probe.kind else { return f64::NAN };
        let x = probe.at(&x0, t);
        let horizontal = |d: &Vector<D>| d.as_slice()[..D - 1].iter().map(|c| c * c).sum::<f64>().sqrt();
        let column: Vec<usize> =
            (0..n).filter(|&j| horizontal(&self.domain.min_image(fluid[j] - x)) <= self.support).collect();
        let Some(zmax) = column.iter().map(|&j| fluid[j][D - 1]).reduce(f64::max) else { return f64::NAN };
        let fraction = |z: f64| {
            let mut at = x;
            at[D - 1] = z;
            column
                .iter()
                .map(|&j| {
                    let r = self.domain.min_image(fluid[j] - at).norm();
                    if r <= self.support {
                        (self.kernel)(r).0 * p.mass[j] / p.rho[j]
                    } else {
                        0.0
                    }
                })
                .sum::<f64>()
        };
        let step = 0.25 * self.dx;
        let (mut z, mut above) = ((zmax + self.support).min(top + self.support), 0.0);
        while z >= bottom - self.support {
            let f = fraction(z);
            if f >= 0.5 {
                // between z (inside) and z + step (outside, fraction `above`)
                return z + step * (f - 0.5) / (f - above).max(f64::MIN_POSITIVE);
            }
            above = f;
            z -= step;
        }
        f64::NAN
    }

    /// The body's centre at time `t` (the torque's reference point).
    fn centre(&self, c0: &Vector<D>, m: &BodyMotion<D>, t: f64) -> Vector<D> {
        m.wall_motion(&[]).state(0, c0, t).0
    }
}

impl<const D: usize> Observer<D> for CustomObserver<D> {
    fn columns(&self) -> Vec<String> {
        let mut c: Vec<String> =
            ["kinetic_energy", "max_speed", "mass", "max_density_error"].map(String::from).to_vec();
        c.extend(self.probe_columns());
        c.extend(self.force_columns());
        c
    }

    fn save(&self) -> serde_json::Value {
        let bits = |r: &Vec<f64>| r.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
        serde_json::json!({"lines": self.lines.iter().map(|(k, rows)| serde_json::json!([k, rows.iter().map(bits).collect::<Vec<_>>()])).collect::<Vec<_>>()})
    }

    fn restore(&mut self, saved: &serde_json::Value) -> Result<()> {
        let bad =
            || SphError::InvalidGeometry("the checkpoint's line-probe records do not match the scene".into());
        let lines = saved["lines"].as_array().ok_or_else(bad)?;
        if lines.len() != self.lines.len() {
            return Err(bad());
        }
        for (slot, v) in self.lines.iter_mut().zip(lines) {
            let k = v[0].as_u64().ok_or_else(bad)? as usize;
            let rows = v[1].as_array().ok_or_else(bad)?;
            let rows = rows
                .iter()
                .map(|r| {
                    r.as_array()
                        .ok_or_else(bad)?
                        .iter()
                        .map(|b| b.as_u64().map(f64::from_bits).ok_or_else(bad))
                        .collect::<Result<Vec<f64>>>()
                })
                .collect::<Result<Vec<_>>>()?;
            *slot = (k, rows);
        }
        Ok(())
    }

    fn row(&mut self, t: f64, p: &Particles<D>, n: usize) -> Vec<f64> {
        let (mass, err, ke) = fluid_totals(p, n, self.rho0);
        let vmax = p.vel[..n].iter().fold(0.0f64, |m, v| m.max(v.norm()));
        let mut out = vec![ke, vmax, mass, err];
        // fluid positions wrapped into a periodic domain for the grid
        let fluid: Vec<Vector<D>> = p.pos[..n].iter().map(|x| self.domain.wrap(*x)).collect();
        let grid = PointGrid::new(&fluid, self.support);
        let mut near = Vec::new();
        let sample = |x: &Vector<D>, out: &mut Vec<f64>, near: &mut Vec<usize>| {
            let x = self.domain.wrap(*x);
            grid.within(&x, self.support, near);
            let pts: Vec<(Vector<D>, f64)> =
                near.iter().map(|&j| (self.domain.min_image(fluid[j] - x), p.mass[j] / p.rho[j])).collect();
            match probe_weights(&pts, &self.kernel) {
                Some(phi) => {
                    let at =
                        |f: &dyn Fn(usize) -> f64| near.iter().zip(&phi).map(|(&j, w)| w * f(j)).sum::<f64>();
                    out.push(at(&|j| p.p[j]));
                    out.push(at(&|j| p.rho[j]));
                    for a in 0..D {
                        out.push(at(&|j| p.vel[j][a]));
                    }
                }
                None => out.extend([f64::NAN; 5][..2 + D].iter().copied()),
            }
        };
        for (k, probe) in self.probes.iter().enumerate() {
            match &probe.kind {
                ProbeKind::Point(x) => sample(&probe.at(x, t), &mut out, &mut near),
                ProbeKind::Gauge(..) => out.push(self.gauge(probe, t, &fluid, p, n)),
                ProbeKind::Line(a, b, points, times, _) => {
                    let done = &mut self.lines[k];
                    if done.0 < times.len() && t >= times[done.0] - 1e-9 * times[done.0].abs().max(1.0) {
                        while done.0 < times.len() && t >= times[done.0] - 1e-9 * times[done.0].abs().max(1.0)
                        {
                            done.0 += 1;
                        }
                        let len = (b - a).norm();
                        for q in 0..*points {
                            let f = q as f64 / (*points - 1) as f64;
                            let x = probe.at(&(a + (b - a) * f), t);
                            let mut row = vec![t, f * len];
                            row.extend(x.iter().copied());
                            sample(&x, &mut row, &mut near);
                            done.1.push(row);
                        }
                    }
                }
            }
        }
        let data = |i: usize| {
            // a generalised Newtonian model reads the fluid particle's own
            // viscosity there (walls: -1, the partner's)
            let c = if !self.viscosity.needs_shear_rate() {
                self.eos.viscosity_speed(p.rho[i])
            } else if i < p.mu.len() {
                p.mu[i]
            } else {
                -1.0
            };
            PairData::new(p.pos[i], p.vel[i], p.mass[i], p.rho[i], p.p[i] / (p.rho[i] * p.rho[i]), c)
        };
        for (_, range, c0, motion) in &self.bodies {
            let centre = self.centre(c0, motion, t);
            let (mut fp, mut fv) = (Vector::<D>::zeros(), Vector::<D>::zeros());
            let mut torque = [0.0f64; 3];
            for k in range.clone() {
                let j = n + k;
                if j >= p.pos.len() {
                    break;
                }
                let b = data(j);
                grid.within(&self.domain.wrap(b.x), self.support, &mut near);
                for &i in &near {
                    let mut a = data(i);
                    let r_ij = self.domain.min_image(a.x - b.x);
                    a.x = b.x + r_ij;
                    let r = r_ij.norm();
                    if r <= 0.0 {
                        continue;
                    }
                    let grad = r_ij * ((self.kernel)(r).1 / r);
                    let f_p = grad * (a.m * b.m * (a.pq + b.pq));
                    let f_v = -viscous_pair(&self.viscosity, &a, &b, grad, self.h) * a.m;
                    fp += f_p;
                    fv += f_v;
                    let arm = self.domain.min_image(b.x - centre);
                    let f = f_p + f_v;
                    if D == 2 {
                        torque[2] += arm[0] * f[1] - arm[1] * f[0];
                    } else {
                        torque[0] += arm[1] * f[2] - arm[2] * f[1];
                        torque[1] += arm[2] * f[0] - arm[0] * f[2];
                        torque[2] += arm[0] * f[1] - arm[1] * f[0];
                    }
                }
            }
            out.extend((fp + fv).iter().copied());
            out.extend(fp.iter().copied());
            out.extend(fv.iter().copied());
            if D == 2 {
                out.push(torque[2]);
            } else {
                out.extend(torque);
            }
        }
        out
    }
}
