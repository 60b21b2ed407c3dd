//! The bulk slab.

use crate::surface::surface_of;
use packing_core::Packing;

/// Distance (diameters) the bulk keeps from the base and from the bed height:
/// within about five diameters of either the packing is layered (docs/model.md
/// section 4).
pub const BULK_MARGIN: f64 = 5.0;

/// A horizontal slab `lo <= z < hi` of centre heights (or of volume).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slab {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// Why a slab cannot be formed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SlabError {
    /// The bed is too shallow for a bulk.
    #[error("the bed is too shallow for a bulk slab: bed height {z0:.3} leaves [{lo:.3}, {hi:.3})")]
    TooShallow {
        /// Bed height.
        z0: f64,
        /// Lower bound it would have.
        lo: f64,
        /// Upper bound it would have.
        hi: f64,
    },
    /// No spheres.
    #[error("the configuration has no spheres")]
    Empty,
}

impl Slab {
    /// Whether a centre height lies in the slab.
    #[inline]
    pub fn contains(&self, z: f64) -> bool {
        z >= self.lo && z < self.hi
    }

    /// Thickness.
    pub fn thickness(&self) -> f64 {
        self.hi - self.lo
    }

    /// The bulk slab of a packing: from `margin` above the base to `margin`
    /// below its bed height z0.
    pub fn bulk(packing: &Packing, margin: f64) -> Result<Slab, SlabError> {
        if packing.is_empty() {
            return Err(SlabError::Empty);
        }
        let z0 = surface_of(packing).z0;
        let (lo, hi) = (margin, z0 - margin);
        if hi <= lo {
            return Err(SlabError::TooShallow { z0, lo, hi });
        }
        Ok(Slab { lo, hi })
    }
}
