//! Measurement passes over stored configurations (docs/model.md section 7).
//!
//! Each pass is a compute object: parameters go into its constructor, frames
//! are fed in with `accumulate`, and `finish` consumes it and returns an
//! immutable result, so a result can never be read before it is computed.
//! Passes never mutate a configuration and know nothing of files: each
//! says what its tables hold ([`registry::PASSES`], [`steady::output`], as
//! [`Table`]s of typed columns), and the runner reads frames and writes
//! those tables.
//!
//! Unless stated, a pass measures the *bulk*: the slab from
//! [`BULK_MARGIN`] diameters above the base to [`BULK_MARGIN`] below the
//! bed height z0 of the surface pass ([`surface::SurfaceWidth`]). Every
//! result records its slab.
#![warn(missing_docs)]

pub mod bridges;
pub mod compaction;
pub mod compute;
pub mod contacts;
pub mod coordination;
pub mod delaunay;
pub mod displacement;
pub mod frame;
pub mod holes;
pub mod pairs;
pub mod pass;
pub mod registry;
pub mod segregation;
pub mod slab;
pub mod steady;
pub mod surface;
pub mod table;
mod union_find;
pub mod volume;
pub mod walls;

pub use bridges::{BridgeFrame, bridges_of};
pub use contacts::{Autocorrelation, ContactAutocorrelation, ContactFrame, ContactParams};
pub use coordination::{Coordination, CoordinationFrame};
pub use displacement::{DisplacementCorrelations, DisplacementParams, Displacements};
pub use frame::{FrameMeasures, measure_frame};
pub use holes::{Hole, HoleFrame, HoleParams, Holes, SMALLEST_HOLE};
pub use pairs::{PairDistributions, PairParams, Pairs};
pub use pass::{BulkParams, FrameNeed, Pass, Source, VolumeParams};
pub use registry::PASSES;
pub use slab::{BULK_MARGIN, Slab, SlabError};
pub use steady::{
    SteadyRow, SteadyValue, block_average, default_window, inhomogeneous, mean_over_seeds,
    stage_windows, transient_cut,
};
pub use surface::{SurfaceFrame, SurfaceWidth};
pub use table::{Column, PassOutput, Table};
pub use volume::{
    Homogeneity, VolumeFraction, VolumeFrame, homogeneity, sphere_volume_between, volume_profile,
};
