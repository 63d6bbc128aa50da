//! A measure of particle-to-particle pressure noise: how far each fluid
//! particle's pressure sits from its neighbours' smoothed one.

use sph_core::{CellList, Domain, Kernel, Particles};
use sph_kernels::WendlandC2;

/// The pressure noise of the fluid (the first `n_fluid` particles of `p`),
/// over `scale` (a case passes `rho0 g H`):
///
/// ```text
/// noise = sqrt( (1/N) sum_i (p_i - p~_i)^2 ) / scale,
/// p~_i = sum_j p_j W_ij V_j / sum_j W_ij V_j   (Shepard, fluid j, self included)
/// ```
///
/// with `V_j = m_j / rho_j` and the Wendland C2 kernel at smoothing length
/// `h`, whatever kernel the run uses, so that the measure compares
/// formulations rather than kernels. A smooth field (hydrostatic,
/// linear) gives nearly 0; a pressure speckled from particle to particle
/// gives the size of the speckle. NaN if the fluid spans too many cells
/// for a neighbour search.
pub fn pressure_noise<const D: usize>(p: &Particles<D>, n_fluid: usize, h: f64, scale: f64) -> f64 {
    if n_fluid == 0 {
        return 0.0;
    }
    let k = WendlandC2;
    let pos = &p.pos[..n_fluid];
    let radius = Kernel::<D>::support(&k, h);
    let domain = Domain::open();
    let Ok(cells) = CellList::build(pos, radius, &domain) else {
        return f64::NAN;
    };
    let r2max = radius * radius;
    let w0 = Kernel::<D>::w(&k, 0.0, h);
    let mut sum2 = 0.0;
    for i in 0..n_fluid {
        let vi = p.mass[i] / p.rho[i];
        let (mut num, mut den) = (p.p[i] * w0 * vi, w0 * vi);
        // the cells around i directly (no neighbour list is kept: each pair
        // is used once), in the cell list's order
        cells.for_each_candidate(&pos[i], |j| {
            let r2 = (pos[i] - pos[j]).norm_squared();
            if j != i && r2 < r2max {
                let w = Kernel::<D>::w(&k, r2.sqrt(), h) * p.mass[j] / p.rho[j];
                num += p.p[j] * w;
                den += w;
            }
        });
        let d = p.p[i] - num / den;
        sum2 += d * d;
    }
    (sum2 / n_fluid as f64).sqrt() / scale
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::{ParticleKind, Vector};

    /// A lattice block with pressure `f(x)`.
    fn block(f: impl Fn(Vector<2>) -> f64) -> Particles<2> {
        let (n, dx) = (20, 0.01);
        let mut p = Particles::new();
        for k in 0..n * n {
            let x = Vector::<2>::new((k % n) as f64 * dx, (k / n) as f64 * dx);
            p.pos.push(x);
            p.vel.push(Vector::<2>::zeros());
            p.mass.push(0.1);
            p.rho.push(1000.0);
            p.p.push(f(x));
            p.kind.push(ParticleKind::Fluid);
        }
        p
    }

    /// A linear field is smooth in the interior: its noise is the edge
    /// rows' one-sided Shepard bias only, far below a checkerboard of the
    /// same amplitude, whose smoothed value is about its mean.
    #[test]
    fn a_checkerboard_is_noise_and_a_linear_field_is_not() {
        let h = 0.013;
        let linear = pressure_noise(&block(|x| 1000.0 * x[1]), 400, h, 200.0);
        let checker = pressure_noise(
            &block(|x| {
                if ((x[0] / 0.01).round() + (x[1] / 0.01).round()) as i64 % 2 == 0 {
                    100.0
                } else {
                    -100.0
                }
            }),
            400,
            h,
            200.0,
        );
        println!("noise: linear {linear:.3e}, checkerboard {checker:.3e}");
        // the checkerboard's smoothed value is close to 0 in the interior:
        // its noise is close to its amplitude 100 over the scale 200
        assert!(checker > 0.25, "checkerboard noise {checker}");
        assert!(linear < 0.1 * checker, "linear field noise {linear} against {checker}");
    }
}
