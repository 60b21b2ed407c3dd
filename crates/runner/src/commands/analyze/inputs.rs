//! What the analysis stage works on: the passes by their command-line names,
//! the run's inputs, and the key every table is checked against. A leaf of
//! `analyze`: the modules that compute and write the tables depend on it.

use analysis::{PassKind, PassParams};
use packing_core::Packing;
use std::path::{Path, PathBuf};

/// The passes, in the order they run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum PassName {
    /// Bulk volume fraction per frame, and its height profile.
    Volume,
    /// Bulk coordination: mean c and P(n) per frame.
    Coordination,
    /// Contact autocorrelation z(t).
    Contacts,
    /// Pair distributions h(r) and g(z).
    Pairs,
    /// Displacement correlations H(r) and G(z) over one cycle.
    Displacement,
    /// Delaunay holes, their clusters, and a slice for pictures.
    Holes,
    /// Surface width sigma^2 and bed height z0 per frame.
    Surface,
    /// Bridges (spheres that support each other) per frame.
    Bridges,
    /// Steady-state means with block-averaging error bars.
    Steady,
}

impl PassName {
    /// The pass in the analysis crate, which owns its identity.
    pub fn kind(self) -> PassKind {
        match self {
            PassName::Volume => PassKind::Volume,
            PassName::Coordination => PassKind::Coordination,
            PassName::Contacts => PassKind::Contacts,
            PassName::Pairs => PassKind::Pairs,
            PassName::Displacement => PassKind::Displacement,
            PassName::Holes => PassKind::Holes,
            PassName::Surface => PassKind::Surface,
            PassName::Bridges => PassKind::Bridges,
            PassName::Steady => PassKind::Steady,
        }
    }

    /// The command-line name of an analysis pass.
    pub fn of(kind: PassKind) -> Self {
        match kind {
            PassKind::Volume => PassName::Volume,
            PassKind::Coordination => PassName::Coordination,
            PassKind::Contacts => PassName::Contacts,
            PassKind::Pairs => PassName::Pairs,
            PassKind::Displacement => PassName::Displacement,
            PassKind::Holes => PassName::Holes,
            PassKind::Surface => PassName::Surface,
            PassKind::Bridges => PassName::Bridges,
            PassKind::Steady => PassName::Steady,
        }
    }

    /// Every pass, in running order.
    pub fn all() -> [PassName; 9] {
        PassKind::ALL.map(PassName::of)
    }

    /// The name used in file names and metadata.
    pub fn name(self) -> &'static str {
        self.kind().name()
    }

    /// The pass's version: bumped whenever what it computes changes, which
    /// makes every table it wrote stale.
    pub fn version(self) -> u32 {
        self.kind().version()
    }

    /// The tables the pass writes.
    pub fn tables(self) -> &'static [&'static str] {
        self.kind().tables()
    }
}

/// The passes whose per-frame tables `steady` summarizes.
pub(super) fn summarized() -> [PassName; 5] {
    PassKind::SUMMARIZED.map(PassName::of)
}

/// Everything a pass needs: the run, its frames (read once, when a pass
/// needs them) and the steady-state window.
pub(super) struct RunInputs {
    pub(super) dir: PathBuf,
    pub(super) run_id: String,
    pub(super) fingerprint: String,
    pub(super) from_cycle: u64,
    pub(super) box_length: f64,
    pub(super) frames: Option<Vec<(u64, Packing)>>,
    /// Every pass's parameters: what the passes compute with and what
    /// their tables are keyed on.
    pub(super) params: PassParams,
}

/// What a table must match to be up to date.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Key {
    pub(super) version: u32,
    pub(super) params: String,
    pub(super) input: String,
}

pub(super) fn table_path(dir: &Path, table: &str) -> PathBuf {
    dir.join("analysis").join(format!("{table}.parquet"))
}
