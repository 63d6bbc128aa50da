//! Lennard-Jones repulsive wall force.

use sph_core::{require_positive, Boundary, BoundaryParticles, CellList, Domain, Result, SphError, Vector};

/// Repulsive Lennard-Jones wall force, Monaghan (1994), J. Comput. Phys.
/// 110:399, eq. (4.4):
///
/// ```text
/// f(r) = D [ (r0 / r)^p1 - (r0 / r)^p2 ] r / |r|^2    for |r| < r0, else 0
/// ```
///
/// per unit mass, on each fluid particle from each wall point within `r0`,
/// `p1 = 12`, `p2 = 4`, `D` of the order of the largest squared speed
/// (`5 g H` for a column of height H). The wall points take no part in the
/// density or pressure sums, so fluid next to a wall sees a truncated kernel.
#[derive(Debug, Clone)]
pub struct LennardJones<const D: usize> {
    points: Vec<Vector<D>>,
    r0: f64,
    strength: f64,
    p1: i32,
    p2: i32,
    cells: CellList<D>,
}

impl<const D: usize> LennardJones<D> {
    /// Wall points `points`, cut-off `r0`, strength `D` (m^2/s^2).
    pub fn new(points: Vec<Vector<D>>, r0: f64, strength: f64) -> Result<Self> {
        require_positive("lj_r0", r0)?;
        require_positive("lj_strength", strength)?;
        if points.is_empty() {
            return Err(SphError::InvalidGeometry("Lennard-Jones wall without points".into()));
        }
        let cells = CellList::build(&points, r0, &Domain::open())?;
        Ok(Self { points, r0, strength, p1: 12, p2: 4, cells })
    }

    /// The wall points.
    pub fn points(&self) -> &[Vector<D>] {
        &self.points
    }

    /// The force per unit mass on a particle at `r` from a wall point
    /// (`r = x_fluid - x_wall`).
    #[inline]
    pub fn force(&self, r: &Vector<D>) -> Vector<D> {
        let r2 = r.norm_squared();
        if r2 >= self.r0 * self.r0 || r2 == 0.0 {
            return Vector::<D>::zeros();
        }
        let q = self.r0 / r2.sqrt();
        r * (self.strength * (q.powi(self.p1) - q.powi(self.p2)) / r2)
    }
}

impl<const D: usize> Boundary<D> for LennardJones<D> {
    fn name(&self) -> &'static str {
        crate::registry::LENNARD_JONES.name
    }

    fn particles(
        &mut self,
        _t: f64,
        _fluid_pos: &[Vector<D>],
        _fluid_vel: &[Vector<D>],
        _fluid_mass: &[f64],
        out: &mut BoundaryParticles<D>,
    ) -> Result<()> {
        out.clear();
        Ok(())
    }

    fn add_accelerations(&mut self, _t: f64, fluid_pos: &[Vector<D>], acc: &mut [Vector<D>]) -> Result<()> {
        use rayon::prelude::*;
        let this = &*self;
        acc.par_iter_mut().zip(fluid_pos.par_iter()).for_each(|(a, x)| {
            let mut f = Vector::<D>::zeros();
            this.cells.for_each_candidate(x, |j| f += this.force(&(x - this.points[j])));
            *a += f;
        });
        Ok(())
    }
}
