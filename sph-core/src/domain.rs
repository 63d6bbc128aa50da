//! The simulation box: which axes are periodic, and the minimum-image rule.

use crate::{Result, SphError, Vector};

/// Periodicity of the simulation space.
///
/// Along a periodic axis `k` the space is the interval `[lo[k], hi[k])` and a
/// displacement is taken as its minimum image; along an open axis `lo`/`hi`
/// are ignored by the neighbour search (the bounding box of the particles is
/// used instead).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain<const D: usize> {
    /// Lower corner (only used along periodic axes).
    pub lo: Vector<D>,
    /// Upper corner (only used along periodic axes).
    pub hi: Vector<D>,
    /// Which axes wrap around.
    pub periodic: [bool; D],
}

impl<const D: usize> Domain<D> {
    /// Open space: no axis is periodic.
    pub fn open() -> Self {
        Self { lo: Vector::<D>::zeros(), hi: Vector::<D>::zeros(), periodic: [false; D] }
    }

    /// A box `[lo, hi)` periodic along the axes flagged in `periodic`.
    pub fn periodic(lo: Vector<D>, hi: Vector<D>, periodic: [bool; D]) -> Result<Self> {
        for k in 0..D {
            if periodic[k] && !(hi[k] - lo[k] > 0.0 && (hi[k] - lo[k]).is_finite()) {
                return Err(SphError::invalid(
                    format!("domain.hi[{k}] - domain.lo[{k}]"),
                    hi[k] - lo[k],
                    "a periodic axis needs a finite length > 0",
                ));
            }
        }
        Ok(Self { lo, hi, periodic })
    }

    /// True if any axis is periodic.
    pub fn any_periodic(&self) -> bool {
        self.periodic.iter().any(|&p| p)
    }

    /// Length of axis `k`.
    pub fn length(&self, k: usize) -> f64 {
        self.hi[k] - self.lo[k]
    }

    /// Minimum-image displacement: `d` shifted by whole box lengths along
    /// periodic axes so that each component lies in `[-L/2, L/2]`.
    #[inline]
    pub fn min_image(&self, mut d: Vector<D>) -> Vector<D> {
        for k in 0..D {
            if self.periodic[k] {
                let l = self.hi[k] - self.lo[k];
                d[k] -= l * (d[k] / l).round();
            }
        }
        d
    }

    /// Wrap a position into the box along periodic axes.
    #[inline]
    pub fn wrap(&self, mut x: Vector<D>) -> Vector<D> {
        for k in 0..D {
            if self.periodic[k] {
                let l = self.hi[k] - self.lo[k];
                x[k] = self.lo[k] + (x[k] - self.lo[k]).rem_euclid(l);
                if x[k] >= self.hi[k] {
                    x[k] = self.lo[k];
                }
            }
        }
        x
    }
}
