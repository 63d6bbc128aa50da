//! The seed report's 2D function approximation.
//!
//! `f = sin(5x) cos(3y)` on `[0, 4]^2` from 100 x 100 particles at cell
//! centres (`dx = 0.04`), `h = 1.3 dx`, cubic spline, summation density,
//! with its gradient, with and without 3 layers of ghost sampling points
//! around the square (carrying the exact f).

use std::path::Path;

use serde::{Deserialize, Serialize};
use sph_core::{Kernel, Result, SphError, Vector};
#[cfg(test)]
use sph_kernels::CubicSpline;
use sph_kernels::{with_kernel, KernelVisitor};

use super::approximation::{approximate, max_abs, rms};
use crate::output::{num, Csv, Summary};
use crate::plot::{Figure, Series};

/// Scene geometry of the 2D case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Function2dGeometry {
    /// Ghost layers around the square.
    pub ghost_layers: usize,
}

/// Parameters of the 2D case.
#[derive(Debug, Clone)]
pub struct Function2d {
    /// Particles per side.
    pub n: usize,
    /// Ghost layers around the square.
    pub ghost_layers: usize,
    /// h / dx.
    pub h_over_dx: f64,
    /// Kernel name.
    pub kernel: String,
}

impl Default for Function2d {
    fn default() -> Self {
        Self { n: 100, ghost_layers: 3, h_over_dx: 1.3, kernel: "cubic_spline".into() }
    }
}

/// Side of the square [0, 4]^2.
pub const SIDE: f64 = 4.0;

/// The field and its gradient.
pub fn field(x: &Vector<2>) -> (f64, Vector<2>) {
    let (a, b) = (5.0 * x[0], 3.0 * x[1]);
    (a.sin() * b.cos(), Vector::<2>::new(5.0 * a.cos() * b.cos(), -3.0 * a.sin() * b.sin()))
}

/// Errors of one variant.
#[derive(Debug, Clone, Copy)]
pub struct Errors2d {
    /// max |f_sph - f|.
    pub max_f: f64,
    /// RMS of f_sph - f.
    pub rms_f: f64,
    /// max |grad_sph - grad f|.
    pub max_grad: f64,
    /// RMS of |grad_sph - grad f|.
    pub rms_grad: f64,
}

/// Result of one variant at the real particles.
pub struct Variant2d {
    /// Positions.
    pub pos: Vec<Vector<2>>,
    /// SPH f.
    pub f: Vec<f64>,
    /// SPH gradient.
    pub grad: Vec<Vector<2>>,
}

/// Approximate the field on `n x n` particles with `layers` ghost layers.
pub fn run_variant<K: Kernel<2>>(k: &K, n: usize, layers: usize, h_over_dx: f64) -> Result<Variant2d> {
    let dx = SIDE / n as f64;
    let mut pos = Vec::with_capacity((n + 2 * layers) * (n + 2 * layers));
    for j in 0..n {
        for i in 0..n {
            pos.push(Vector::<2>::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx));
        }
    }
    let l = layers as i64;
    for j in -l..n as i64 + l {
        for i in -l..n as i64 + l {
            let inside = (0..n as i64).contains(&i) && (0..n as i64).contains(&j);
            if !inside {
                pos.push(Vector::<2>::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx));
            }
        }
    }
    let values: Vec<f64> = pos.iter().map(|x| field(x).0).collect();
    let a = approximate(k, &pos, n * n, &values, h_over_dx * dx, dx * dx)?;
    pos.truncate(n * n);
    Ok(Variant2d { pos, f: a.f, grad: a.grad })
}

impl Variant2d {
    /// The error norms.
    pub fn errors(&self) -> Errors2d {
        let ef: Vec<f64> = self.pos.iter().zip(&self.f).map(|(x, f)| f - field(x).0).collect();
        let eg: Vec<f64> = self.pos.iter().zip(&self.grad).map(|(x, g)| (g - field(x).1).norm()).collect();
        Errors2d {
            max_f: max_abs(ef.iter().copied()),
            rms_f: rms(&ef),
            max_grad: max_abs(eg.iter().copied()),
            rms_grad: rms(&eg),
        }
    }
}

impl Function2d {
    /// From a scene's geometry, `numerics.h_over_dx` and `methods.kernel`.
    pub fn from_scene(scene: &crate::scene::Scene) -> Result<Self> {
        let g: Function2dGeometry = scene.geometry()?;
        let dx = scene.numerics.dx;
        let n = (SIDE / dx).round();
        if !(4.0..=3000.0).contains(&n) {
            return Err(SphError::invalid(
                "numerics.dx",
                dx,
                format!("gives {n:.3e} particles per side of [0, 4]^2 (4 / dx); 4 to 3000 are allowed"),
            ));
        }
        if g.ghost_layers > 20 {
            return Err(SphError::invalid("geometry.ghost_layers", g.ghost_layers, "at most 20"));
        }
        Ok(Self {
            n: n as usize,
            ghost_layers: g.ghost_layers,
            h_over_dx: scene.numerics.h_over_dx,
            kernel: scene.methods.kernel.name.clone(),
        })
    }

    /// Run, writing `function2d.csv`, `errors_2d.csv` and `function_2d.svg`.
    pub fn run(&self, out: &Path, summary: &mut Summary) -> Result<()> {
        struct V<'a>(&'a Function2d, &'a Path, &'a mut Summary);
        impl KernelVisitor<2> for V<'_> {
            type Output = Result<()>;
            fn visit<K: Kernel<2>>(self, k: K) -> Result<()> {
                self.0.run_with(&k, self.1, self.2)
            }
        }
        with_kernel::<2, _>(&self.kernel, V(self, out, summary))?
    }

    fn run_with<K: Kernel<2>>(&self, k: &K, out: &Path, summary: &mut Summary) -> Result<()> {
        let plain = run_variant(k, self.n, 0, self.h_over_dx)?;
        let ghost = run_variant(k, self.n, self.ghost_layers, self.h_over_dx)?;
        let mut csv = Csv::new(&[
            "variant",
            "x",
            "y",
            "f_exact",
            "f_sph",
            "dfdx_exact",
            "dfdx_sph",
            "dfdy_exact",
            "dfdy_sph",
        ]);
        csv.comment(&format!(
            "function-2d: f = sin(5x) cos(3y) on [0,4]^2, {n}x{n} particles, h = {} dx, {}; ghost = {} ghost layers",
            self.h_over_dx,
            self.kernel,
            self.ghost_layers,
            n = self.n
        ));
        let mut table =
            Csv::new(&["variant", "max_error_f", "rms_error_f", "max_error_grad", "rms_error_grad"]);
        for (name, v) in [("no_ghost", &plain), ("ghost", &ghost)] {
            for i in 0..v.pos.len() {
                let (fe, ge) = field(&v.pos[i]);
                csv.row(&[
                    name.into(),
                    num(v.pos[i][0]),
                    num(v.pos[i][1]),
                    num(fe),
                    num(v.f[i]),
                    num(ge[0]),
                    num(v.grad[i][0]),
                    num(ge[1]),
                    num(v.grad[i][1]),
                ]);
            }
            let e = v.errors();
            table.row(&[name.into(), num(e.max_f), num(e.rms_f), num(e.max_grad), num(e.rms_grad)]);
            summary.metric(&format!("max_abs_error_f_{name}"), e.max_f)?;
            summary.metric(&format!("rms_error_f_{name}"), e.rms_f)?;
            summary.metric(&format!("max_abs_error_grad_{name}"), e.max_grad)?;
            summary.metric(&format!("rms_error_grad_{name}"), e.rms_grad)?;
        }
        csv.write(&out.join("function2d.csv"))?;
        table.write(&out.join("errors_2d.csv"))?;

        // A slice along the row nearest y = 2.
        let row = self.n / 2;
        let slice = |v: &Variant2d, f: &dyn Fn(&Variant2d, usize) -> f64| -> Vec<(f64, f64)> {
            (row * self.n..(row + 1) * self.n).map(|i| (v.pos[i][0], f(v, i))).collect()
        };
        let y = plain.pos[row * self.n][1];
        Figure::new(&format!("function-2d: df/dx along y = {y:.2}"), "x", "df/dx")
            .with(Series::line("exact", slice(&ghost, &|v, i| field(&v.pos[i]).1[0])))
            .with(Series::points("SPH, no ghosts", slice(&plain, &|v, i| v.grad[i][0])))
            .with(Series::points("SPH, 3 ghost layers", slice(&ghost, &|v, i| v.grad[i][0])))
            .write(&out.join("function_2d.svg"))?;
        summary.files.extend(["function2d.csv", "errors_2d.csv", "function_2d.svg"].map(String::from));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ghost_layers_reduce_the_gradient_error() {
        let plain = run_variant(&CubicSpline, 100, 0, 1.3).unwrap().errors();
        let ghost = run_variant(&CubicSpline, 100, 3, 1.3).unwrap().errors();
        assert!(plain.max_grad / ghost.max_grad > 5.0, "{plain:?} vs {ghost:?}");
        println!("{plain:?}\n{ghost:?}");
        assert!(ghost.max_f < 0.02, "{ghost:?}");
    }
}
