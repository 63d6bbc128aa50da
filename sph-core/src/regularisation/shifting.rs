//! Fickian particle shifting.

use super::{RegularisationTerm, RowScales};
use crate::pair::{DriftPair, PairData};
use crate::registry::{MethodSpec, ParamSpec, ParamValues, Registered};
use crate::{require_non_negative, Result, Vector};

/// Free-surface zone of particle shifting, as a fraction of the dimension
/// `D`: a fluid particle whose divergence of position
/// `div r_i = -sum_j (m_j/rho_j) r_ij . grad W_ij` is below
/// `SHIFTING_SURFACE_ZONE * D` is not shifted (Lind et al. 2012 restrict the
/// shift to the surface's tangent there; a truncated support makes the
/// normal taken from `grad C` cancel the whole shift, so none is applied).
/// Interior particles have `div r` close to `D`, surface ones about `D/2`;
/// 0.75 is the free-surface threshold of the ISPH projection (Lee et al.
/// 2008). A wider zone (0.9 D) also stops the shifting in the voids of a
/// disordered interior, where it is needed (the `cases` test
/// `particle_shifting_tames_the_taylor_green_breakdown` measures it).
pub const SHIFTING_SURFACE_ZONE: f64 = 0.75;

/// Particle shifting as a drift velocity, after Lind, Xu, Stansby & Rogers
/// (2012), J. Comput. Phys. 231:1499, eq. (13): the shift
/// `dr_i = -A h |v_i| dt grad C_i`, `grad C_i = sum_j (m_j / rho_j) grad W_ij`,
/// written as the velocity `-A h |v_i| grad C_i` added to `dx/dt`. It moves
/// particles down the gradient of their concentration, which keeps the
/// distribution isotropic (a remedy for the tensile instability); it
/// changes positions only, never velocities. Off in the free-surface zone
/// ([`SHIFTING_SURFACE_ZONE`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shifting {
    /// The coefficient A (1 to 6 usual).
    pub coefficient: f64,
}

impl Registered for Shifting {
    const SPEC: MethodSpec = MethodSpec {
        name: "shifting",
        description: "particle shifting, Lind et al. (2012), J. Comput. Phys. 231:1499; off at the free surface (div r < 0.75 D)",
        params: &[ParamSpec::number("coefficient", "1", "shifting coefficient A (1 to 6 usual)", 2.0, 0.0, 100.0)],
    };
}

impl RegularisationTerm for Shifting {
    /// `(grad C_i, div r_i)`.
    type Acc<const D: usize> = (Vector<D>, f64);

    fn start<const D: usize>() -> (Vector<D>, f64) {
        (Vector::<D>::zeros(), 0.0)
    }

    fn from_params(p: &ParamValues) -> Result<Self> {
        Ok(Self { coefficient: p.number("coefficient") })
    }

    fn check(&self) -> Result<()> {
        require_non_negative("shifting.coefficient", self.coefficient).map(|_| ())
    }

    #[inline(always)]
    fn pair<const D: usize>(&self, acc: &mut (Vector<D>, f64), _: &mut Vector<D>, p: &DriftPair<'_, D>) {
        let v_j = p.b.vol;
        acc.0 += p.grad() * v_j;
        acc.1 -= v_j * p.r2() * p.fac;
    }

    #[inline(always)]
    fn finish<const D: usize>(
        &self,
        acc: (Vector<D>, f64),
        corr: &mut Vector<D>,
        a: &PairData<D>,
        s: &RowScales<D>,
    ) {
        // none in the free-surface zone, where grad C is the surface's
        // and would push particles out of the fluid
        if acc.1 >= SHIFTING_SURFACE_ZONE * D as f64 {
            *corr += acc.0 * (-self.coefficient * s.h * a.v.norm());
        }
    }
}
