//! The seed report's 1D function approximation (its section 4.1).
//!
//! `f = sin x` and `f' = cos x` from 200 equally spaced particles on
//! `[0, 4 pi]` (`x_i = (i + 1/2) dx`, `dx = 4 pi / 200 = 0.0628`),
//! `h = 1.3 dx`, cubic spline, density by summation, with and without 4
//! ghost sampling points at each end (same spacing, carrying the exact
//! `sin x`). A refinement study at fixed `h/dx` gives the observed order of
//! the interior error of `f`.

use std::path::Path;

use serde::{Deserialize, Serialize};
use sph_core::{Kernel, Result, SphError, Vector};
#[cfg(test)]
use sph_kernels::CubicSpline;
use sph_kernels::{with_kernel, KernelVisitor};

use super::approximation::{approximate, max_abs, observed_order};
use crate::output::{num, Csv, Summary};
use crate::plot::{Figure, Scale, Series};

/// Scene geometry of the 1D case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Function1dGeometry {
    /// Ghost points added at each end.
    pub ghosts: usize,
}

/// Parameters of the 1D case.
#[derive(Debug, Clone)]
pub struct Function1d {
    /// Number of real particles.
    pub n: usize,
    /// Ghost points added at each end.
    pub ghosts: usize,
    /// h / dx.
    pub h_over_dx: f64,
    /// Resolutions of the refinement study (particle counts).
    pub refinement: Vec<usize>,
    /// Kernel name.
    pub kernel: String,
}

impl Default for Function1d {
    fn default() -> Self {
        Self {
            n: 200,
            ghosts: 4,
            h_over_dx: 1.3,
            refinement: vec![100, 200, 400, 800, 1600],
            kernel: "cubic_spline".into(),
        }
    }
}

/// One variant's result on the real particles.
pub struct Variant1d {
    /// Particle positions.
    pub x: Vec<f64>,
    /// SPH estimate of f.
    pub f: Vec<f64>,
    /// SPH estimate of f'.
    pub df: Vec<f64>,
}

/// Length of the interval [0, 4 pi].
pub const LENGTH: f64 = 4.0 * std::f64::consts::PI;

/// Approximate sin on `n` particles over [0, 4 pi] with `ghosts` ghost
/// points at each end.
pub fn run_variant<K: Kernel<1>>(k: &K, n: usize, ghosts: usize, h_over_dx: f64) -> Result<Variant1d> {
    let dx = LENGTH / n as f64;
    let h = h_over_dx * dx;
    let mut pos: Vec<Vector<1>> = (0..n).map(|i| Vector::<1>::new((i as f64 + 0.5) * dx)).collect();
    for g in 0..ghosts {
        pos.push(Vector::<1>::new(-(g as f64 + 0.5) * dx));
        pos.push(Vector::<1>::new(LENGTH + (g as f64 + 0.5) * dx));
    }
    let field: Vec<f64> = pos.iter().map(|x| x[0].sin()).collect();
    // rho0 = 1: m = rho0 dx
    let a = approximate(k, &pos, n, &field, h, dx)?;
    Ok(Variant1d {
        x: pos[..n].iter().map(|x| x[0]).collect(),
        f: a.f,
        df: a.grad.iter().map(|g| g[0]).collect(),
    })
}

impl Variant1d {
    /// max |f_sph - sin x|.
    pub fn max_error_f(&self) -> f64 {
        max_abs(self.x.iter().zip(&self.f).map(|(x, f)| f - x.sin()))
    }
    /// max |f'_sph - cos x|.
    pub fn max_error_df(&self) -> f64 {
        max_abs(self.x.iter().zip(&self.df).map(|(x, d)| d - x.cos()))
    }
    /// max |f_sph - sin x| over particles at least `margin` from both ends.
    pub fn interior_error_f(&self, margin: f64) -> f64 {
        max_abs(
            self.x
                .iter()
                .zip(&self.f)
                .filter(|(x, _)| **x >= margin && **x <= LENGTH - margin)
                .map(|(x, f)| f - x.sin()),
        )
    }
}

impl Function1d {
    /// From a scene's geometry, `numerics.h_over_dx` and `methods.kernel`.
    pub fn from_scene(scene: &crate::scene::Scene) -> Result<Self> {
        let g: Function1dGeometry = scene.geometry()?;
        let dx = scene.numerics.dx;
        let n = (LENGTH / dx).round();
        if !(4.0..=1e6).contains(&n) {
            return Err(SphError::invalid(
                "numerics.dx",
                dx,
                format!("gives {n:.3e} particles on [0, 4 pi] (4 pi / dx); 4 to 1e6 are allowed"),
            ));
        }
        if g.ghosts > 100 {
            return Err(SphError::invalid("geometry.ghosts", g.ghosts, "at most 100 per end"));
        }
        Ok(Self {
            n: n as usize,
            ghosts: g.ghosts,
            h_over_dx: scene.numerics.h_over_dx,
            kernel: scene.methods.kernel.name.clone(),
            ..Self::default()
        })
    }

    /// Run the case, writing `function.csv`, `convergence.csv`,
    /// `function_1d.svg`, `convergence_1d.svg` into `out`.
    pub fn run(&self, out: &Path, summary: &mut Summary) -> Result<()> {
        struct V<'a>(&'a Function1d, &'a Path, &'a mut Summary);
        impl KernelVisitor<1> for V<'_> {
            type Output = Result<()>;
            fn visit<K: Kernel<1>>(self, k: K) -> Result<()> {
                self.0.run_with(&k, self.1, self.2)
            }
        }
        with_kernel::<1, _>(&self.kernel, V(self, out, summary))?
    }

    fn run_with<K: Kernel<1>>(&self, k: &K, out: &Path, summary: &mut Summary) -> Result<()> {
        let plain = run_variant(k, self.n, 0, self.h_over_dx)?;
        let ghost = run_variant(k, self.n, self.ghosts, self.h_over_dx)?;

        let mut csv = Csv::new(&["variant", "x", "f_exact", "f_sph", "df_exact", "df_sph"]);
        csv.comment(&format!(
            "function-1d: f = sin x on [0, 4 pi], {} particles, h = {} dx, {}, summation density; ghost = {} ghost points per end",
            self.n, self.h_over_dx, self.kernel, self.ghosts
        ));
        for (name, v) in [("no_ghost", &plain), ("ghost", &ghost)] {
            for i in 0..v.x.len() {
                let x = v.x[i];
                csv.row(&[name.into(), num(x), num(x.sin()), num(v.f[i]), num(x.cos()), num(v.df[i])]);
            }
        }
        csv.write(&out.join("function.csv"))?;

        summary.metric("max_abs_error_f_no_ghost", plain.max_error_f())?;
        summary.metric("max_abs_error_df_no_ghost", plain.max_error_df())?;
        summary.metric("max_abs_error_f_ghost", ghost.max_error_f())?;
        summary.metric("max_abs_error_df_ghost", ghost.max_error_df())?;
        summary.metric("ghost_reduction_df", plain.max_error_df() / ghost.max_error_df())?;

        // Refinement at fixed h/dx: interior error of f (particles farther
        // than 1 from the ends, outside the reach of the boundary at every
        // resolution).
        let mut conv = Csv::new(&["n", "dx", "interior_max_error_f"]);
        let (mut dxs, mut errs) = (Vec::new(), Vec::new());
        for &n in &self.refinement {
            let v = run_variant(k, n, 0, self.h_over_dx)?;
            let dx = LENGTH / n as f64;
            let e = v.interior_error_f(1.0);
            conv.row(&[n.to_string(), num(dx), num(e)]);
            dxs.push(dx);
            errs.push(e);
        }
        let order = observed_order(&dxs, &errs);
        conv.comment(&format!("observed order of convergence (least squares) = {order:.4}"));
        conv.write(&out.join("convergence.csv"))?;
        summary.metric("convergence_order_f", order)?;

        let pts = |v: &Variant1d, f: fn(&Variant1d, usize) -> f64| -> Vec<(f64, f64)> {
            (0..v.x.len()).map(|i| (v.x[i], f(v, i))).collect()
        };
        Figure::new("function-1d: SPH estimates of sin x and cos x (cubic spline, h = 1.3 dx)", "x", "value")
            .with(Series::line("sin x", pts(&ghost, |v, i| v.x[i].sin())))
            .with(Series::line("cos x", pts(&ghost, |v, i| v.x[i].cos())))
            .with(Series::points("f, no ghosts", pts(&plain, |v, i| v.f[i])))
            .with(Series::points("f', no ghosts", pts(&plain, |v, i| v.df[i])))
            .with(Series::points("f', 4 ghosts per end", pts(&ghost, |v, i| v.df[i])))
            .write(&out.join("function_1d.svg"))?;
        let title = format!(
            "function-1d: error of f' (max {:.3} without ghosts, {:.4} with: {:.1}x smaller)",
            plain.max_error_df(),
            ghost.max_error_df(),
            plain.max_error_df() / ghost.max_error_df()
        );
        let mut fig_err = Figure::new(&title, "x", "|f'_sph - cos x|")
            .with(Series::line("no ghosts", pts(&plain, |v, i| (v.df[i] - v.x[i].cos()).abs())))
            .with(Series::line("4 ghosts per end", pts(&ghost, |v, i| (v.df[i] - v.x[i].cos()).abs())));
        fig_err.y_scale = Scale::Log;
        fig_err.write(&out.join("error_1d.svg"))?;
        let mut fig = Figure::new(
            &format!("function-1d: interior error of f, observed order {order:.2}"),
            "dx",
            "max interior |f_sph - sin x|",
        )
        .with(Series::points("SPH", dxs.iter().copied().zip(errs.iter().copied()).collect()))
        .with(Series::line("slope 2", dxs.iter().map(|&d| (d, errs[0] * (d / dxs[0]).powi(2))).collect()));
        fig.x_scale = Scale::Log;
        fig.y_scale = Scale::Log;
        fig.write(&out.join("convergence_1d.svg"))?;
        summary.files.extend(
            ["function.csv", "convergence.csv", "function_1d.svg", "error_1d.svg", "convergence_1d.svg"]
                .map(String::from),
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ghost_points_cut_the_derivative_error_tenfold() {
        let plain = run_variant(&CubicSpline, 200, 0, 1.3).unwrap();
        let ghost = run_variant(&CubicSpline, 200, 4, 1.3).unwrap();
        let (e0, e1) = (plain.max_error_df(), ghost.max_error_df());
        // the seed's code gave 0.486 and 0.0177
        assert!(e0 > 0.1, "no-ghost f' error {e0} should show the boundary deficiency");
        assert!(e0 / e1 >= 10.0, "ghost reduction {} < 10 (errors {e0}, {e1})", e0 / e1);
    }

    #[test]
    fn interior_error_converges_at_second_order() {
        let ns = [100, 200, 400, 800];
        let dxs: Vec<f64> = ns.iter().map(|&n| LENGTH / n as f64).collect();
        let errs: Vec<f64> =
            ns.iter().map(|&n| run_variant(&CubicSpline, n, 0, 1.3).unwrap().interior_error_f(1.0)).collect();
        let order = observed_order(&dxs, &errs);
        assert!((order - 2.0).abs() < 0.2, "observed order {order}, errors {errs:?}");
    }
}
