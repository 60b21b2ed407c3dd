//! The measures of one configuration that a run records for every cycle
//! (`cycles.parquet`) and a deposit prints: the bulk volume fraction with
//! its slab and homogeneity, the bulk coordination, the surface, and the
//! mutual-support pairs. One function, so the two agree by construction.

use crate::coordination::CoordinationFrame;
use crate::slab::{BULK_MARGIN, SlabError};
use crate::surface::{SurfaceFrame, surface_of};
use crate::volume::VolumeFrame;
use crate::{Coordination, VolumeFraction};
use packing_core::Packing;

/// A configuration's per-cycle measures.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameMeasures {
    /// The bulk volume fraction, its slab and homogeneity, or why there is
    /// no bulk.
    pub volume: Result<VolumeFrame, SlabError>,
    /// The bulk coordination and P(n), or why there is no bulk.
    pub coordination: Result<CoordinationFrame, SlabError>,
    /// The bed height and surface width.
    pub surface: SurfaceFrame,
    /// Pairs of spheres that support each other.
    pub mutual_supports: u64,
}

/// The measures of `packing` after `cycle`, in the bulk slab of
/// [`BULK_MARGIN`] (the volume and the coordination in parallel; the
/// values do not depend on the number of threads).
pub fn measure_frame(cycle: u64, packing: &Packing) -> FrameMeasures {
    let (volume, coordination) = rayon::join(
        || {
            let mut v = VolumeFraction::new(BULK_MARGIN);
            v.accumulate(cycle, packing).map(|_| v.finish()[0])
        },
        || {
            let mut c = Coordination::new(BULK_MARGIN);
            c.accumulate(cycle, packing).map(|_| c.finish().remove(0))
        },
    );
    FrameMeasures {
        volume,
        coordination,
        surface: surface_of(packing),
        mutual_supports: packing.mutual_support_pairs() as u64,
    }
}
