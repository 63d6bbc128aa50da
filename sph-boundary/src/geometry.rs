//! Particle and point layouts for rectangular tanks.

use sph_core::{require_positive, Result, SphError, Vector};

/// An axis-aligned tank `[lo, hi]`; the last axis is vertical.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TankBox<const D: usize> {
    /// Lower corner (inner wall surface).
    pub lo: Vector<D>,
    /// Upper corner (inner wall surface).
    pub hi: Vector<D>,
    /// True for a tank without a lid.
    pub open_top: bool,
}

impl<const D: usize> TankBox<D> {
    /// Check the box.
    pub fn validate(&self) -> Result<()> {
        for k in 0..D {
            if !(self.hi[k] - self.lo[k] > 0.0 && (self.hi[k] - self.lo[k]).is_finite()) {
                return Err(SphError::invalid(
                    format!("tank size[{k}]"),
                    self.hi[k] - self.lo[k],
                    "must be finite and > 0",
                ));
            }
        }
        Ok(())
    }

    /// Wall particles: `layers` layers of a lattice of spacing `dx` outside
    /// the tank, the first at `dx/2` from the inner surface (so the lattice
    /// continues the fluid's, whose particles sit at cell centres). The
    /// corners are filled; with an open top the side walls end at `hi`.
    pub fn wall_layers(&self, dx: f64, layers: usize) -> Result<Vec<Vector<D>>> {
        self.validate()?;
        require_positive("dx", dx)?;
        if layers == 0 {
            return Err(SphError::invalid("wall_layers", 0, "need at least one layer"));
        }
        let mut n = [0usize; D];
        let mut lo_ext = [0.0; D];
        for k in 0..D {
            let cells = ((self.hi[k] - self.lo[k]) / dx).round() as usize;
            let top_layers = if k == D - 1 && self.open_top { 0 } else { layers };
            n[k] = cells.saturating_add(layers).saturating_add(top_layers);
            lo_ext[k] = self.lo[k] - layers as f64 * dx;
        }
        let total = n
            .iter()
            .try_fold(1usize, |acc, &c| acc.checked_mul(c).filter(|&t| t <= 100_000_000))
            .ok_or_else(|| SphError::invalid("dx", dx, "too small for the tank: too many wall particles"))?;
        let mut out = Vec::new();
        for idx in 0..total {
            let mut rem = idx;
            let mut x = Vector::<D>::zeros();
            let mut inside = true;
            for k in 0..D {
                let i = rem % n[k];
                rem /= n[k];
                x[k] = lo_ext[k] + (i as f64 + 0.5) * dx;
                if x[k] < self.lo[k] || x[k] > self.hi[k] {
                    inside = false;
                }
            }
            if !inside {
                out.push(x);
            }
        }
        Ok(out)
    }

    /// Points on the inner wall surfaces at spacing `ds` (for Lennard-Jones
    /// walls): the floor, the side walls, and the lid unless open.
    pub fn surface_points(&self, ds: f64) -> Result<Vec<Vector<D>>> {
        self.validate()?;
        require_positive("ds", ds)?;
        let n: [usize; D] =
            std::array::from_fn(|k| (((self.hi[k] - self.lo[k]) / ds).round() as usize).saturating_add(1));
        let total = n
            .iter()
            .try_fold(1usize, |acc, &c| acc.checked_mul(c).filter(|&t| t <= 100_000_000))
            .ok_or_else(|| SphError::invalid("ds", ds, "too small for the tank"))?;
        let mut out = Vec::new();
        for idx in 0..total {
            let mut rem = idx;
            let mut x = Vector::<D>::zeros();
            let mut on_surface = false;
            for k in 0..D {
                let i = rem % n[k];
                rem /= n[k];
                let step = (self.hi[k] - self.lo[k]) / (n[k] - 1) as f64;
                x[k] = self.lo[k] + i as f64 * step;
                let top = i == n[k] - 1 && !(k == D - 1 && self.open_top);
                if i == 0 || top {
                    on_surface = true;
                }
            }
            if on_surface {
                out.push(x);
            }
        }
        Ok(out)
    }
}
