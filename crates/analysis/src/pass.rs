//! Each pass's identity: its name, the version of what it computes, the
//! tables it fills and the parameters its result depends on. A cache (the
//! runner's) keys every table on these, so they live here, beside the
//! passes, and nowhere else.
//!
//! Parameters are plain structs with a `Default` that says why each value
//! is what it is. With the `serde` feature they serialize from the struct
//! itself, so that a field added to a pass's parameters changes the key of
//! its tables without anyone having to remember to.

use crate::slab::BULK_MARGIN;
use crate::{ContactParams, DisplacementParams, HoleParams, PairParams};

/// The passes, in the order they run (the steady-state summary last, since
/// it reads the others' tables).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PassKind {
    /// Bulk volume fraction and its height profile.
    Volume,
    /// Bulk coordination and P(n).
    Coordination,
    /// The contact autocorrelation z(t).
    Contacts,
    /// h(r) and g(z).
    Pairs,
    /// H(r) and G(z).
    Displacement,
    /// Delaunay holes, their clusters and a slice.
    Holes,
    /// Surface width and bed height.
    Surface,
    /// Bridges (mutual supports).
    Bridges,
    /// Steady-state means with block-averaging errors.
    Steady,
}

impl PassKind {
    /// Every pass, in running order.
    pub const ALL: [PassKind; 9] = [
        PassKind::Volume,
        PassKind::Coordination,
        PassKind::Contacts,
        PassKind::Pairs,
        PassKind::Displacement,
        PassKind::Holes,
        PassKind::Surface,
        PassKind::Bridges,
        PassKind::Steady,
    ];

    /// The passes the steady-state summary reads.
    pub const SUMMARIZED: [PassKind; 5] = [
        PassKind::Volume,
        PassKind::Coordination,
        PassKind::Holes,
        PassKind::Surface,
        PassKind::Bridges,
    ];

    /// The pass's name, as tables and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            PassKind::Volume => "volume",
            PassKind::Coordination => "coordination",
            PassKind::Contacts => "contacts",
            PassKind::Pairs => "pairs",
            PassKind::Displacement => "displacement",
            PassKind::Holes => "holes",
            PassKind::Surface => "surface",
            PassKind::Bridges => "bridges",
            PassKind::Steady => "steady",
        }
    }

    /// The version of what the pass computes: bumped whenever its results
    /// change, which makes every table it wrote stale.
    pub fn version(self) -> u32 {
        match self {
            PassKind::Volume => crate::volume::VERSION,
            PassKind::Pairs => crate::pairs::VERSION,
            PassKind::Holes => crate::holes::VERSION,
            PassKind::Steady => crate::steady::VERSION,
            _ => 1,
        }
    }

    /// The tables the pass writes, its main table first.
    pub fn tables(self) -> &'static [&'static str] {
        match self {
            PassKind::Volume => &["volume", "volume_profile"],
            PassKind::Coordination => &["coordination", "coordination_pn"],
            PassKind::Contacts => &["contacts"],
            PassKind::Pairs => &["pairs"],
            PassKind::Displacement => &["displacement"],
            PassKind::Holes => &["holes", "hole_clusters", "hole_slice"],
            PassKind::Surface => &["surface"],
            PassKind::Bridges => &["bridges", "bridge_sizes"],
            PassKind::Steady => &["steady"],
        }
    }
}

/// Parameters of the passes that measure the bulk slab and nothing else
/// (coordination, surface, bridges).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct BulkParams {
    /// Distance of the bulk slab from the base and from the surface.
    pub margin: f64,
}

impl Default for BulkParams {
    /// The bulk slab of docs/model.md section 7 ([`BULK_MARGIN`]).
    fn default() -> Self {
        Self {
            margin: BULK_MARGIN,
        }
    }
}

/// Parameters of the volume pass.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct VolumeParams {
    /// Distance of the bulk slab from the base and from the surface.
    pub margin: f64,
    /// Width of the layers of the height profile and of the slope of phi
    /// over the bulk slab.
    pub profile_width: f64,
}

impl Default for VolumeParams {
    /// The bulk slab of docs/model.md section 7; layers of 0.1, a tenth of a
    /// diameter, fine enough to resolve the layering at the base.
    fn default() -> Self {
        Self {
            margin: BULK_MARGIN,
            profile_width: crate::volume::LAYER,
        }
    }
}

/// The parameters of every pass, as one value: what the runner computes
/// with and what it keys the tables on.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PassParams {
    /// Volume.
    pub volume: VolumeParams,
    /// Coordination, surface and bridges.
    pub bulk: BulkParams,
    /// Contacts.
    pub contacts: ContactParams,
    /// Pairs.
    pub pairs: PairParams,
    /// Displacement.
    pub displacement: DisplacementParams,
    /// Holes.
    pub holes: HoleParams,
}
