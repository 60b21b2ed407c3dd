//! What a phase of a shake cycle is: the trait every phase implements, the
//! report each returns, and why a phase can fail. Phases depend on this
//! module and on [`crate::bed`]; the cycle that composes them
//! ([`crate::cycle`]) depends on them, never the other way round.

use crate::bed::Bed;
use crate::rng::Stream;
use packing_core::SettleError;

/// The kinds of phase a cycle can hold (docs/model.md section 5), in the order a
/// cycle runs them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PhaseKind {
    /// Heights times 1 + eps, lateral shifts.
    Dilation,
    /// The downhill Monte Carlo.
    Consolidation,
    /// The nonsequential stabilization.
    Stabilization,
}

impl PhaseKind {
    /// A short name, for tables and messages.
    pub fn name(self) -> &'static str {
        match self {
            PhaseKind::Dilation => "dilation",
            PhaseKind::Consolidation => "consolidation",
            PhaseKind::Stabilization => "stabilization",
        }
    }
}

/// What a dilation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DilationReport {
    /// Whole-bed volume fraction after the dilation.
    pub phi_bed: f64,
    /// Lateral shifts kept (0 without lateral shifts).
    pub lateral_kept: u64,
}

/// What a Monte Carlo consolidation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConsolidationReport {
    /// Trials, N_MC (every trial counted).
    pub trials: u64,
    /// Trials accepted.
    pub accepted: u64,
    /// Acceptance of the last batch.
    pub last_acceptance: f64,
    /// Whole-bed volume fraction after the consolidation.
    pub phi_bed: f64,
}

/// What a stabilization did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StabilizationReport {
    /// Settle calls.
    pub settles: u64,
    /// Of those, calls for a sphere settled before in the same phase.
    pub resettles: u64,
    /// Passes over the bed (the passes reading; 0 for the queue).
    pub passes: u64,
    /// Settle calls the passes reading saved: spheres left where they were
    /// because nothing near them had moved since they last stayed put.
    pub skipped: u64,
}

/// The report of one phase, by kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PhaseReport {
    /// From a dilation.
    Dilation(DilationReport),
    /// From a consolidation.
    Consolidation(ConsolidationReport),
    /// From a stabilization.
    Stabilization(StabilizationReport),
}

impl PhaseReport {
    /// The kind of phase that made it.
    pub fn kind(&self) -> PhaseKind {
        match self {
            PhaseReport::Dilation(_) => PhaseKind::Dilation,
            PhaseReport::Consolidation(_) => PhaseKind::Consolidation,
            PhaseReport::Stabilization(_) => PhaseKind::Stabilization,
        }
    }
}

/// Why a phase, and so its cycle, failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CycleError {
    /// The kernel failed on one sphere.
    #[error(transparent)]
    Settle(#[from] SettleError),
    /// Stabilization did not finish within its bound.
    #[error(
        "stabilization did not finish after {settles} settle calls; most resettled spheres (id, count): {worst:?}"
    )]
    Stuck {
        /// Settle calls made.
        settles: u64,
        /// The spheres settled most often, with their counts.
        worst: Vec<(u32, u32)>,
    },
    /// The checkerboard found more spheres in a column than spheres that
    /// do not overlap can fill.
    #[error(
        "the checkerboard's column of sphere {sphere} holds more than its {capacity} slots, which only overlapping spheres can fill: the bed has overlaps"
    )]
    Crowded {
        /// A sphere of the overfull column.
        sphere: u32,
        /// The column's slots.
        capacity: usize,
    },
    /// A phase asked of a bed it does not take (a scheme of unit spheres
    /// on a bed with sizes).
    #[error("{0}")]
    Unsupported(String),
}

/// One phase of a cycle.
pub trait Phase: Send {
    /// Which kind of phase this is: its report and its timing are filed
    /// under it.
    fn kind(&self) -> PhaseKind;
    /// Applies the phase to the bed, drawing from `rng`, and says what it
    /// did.
    fn apply(&mut self, bed: &mut Bed, rng: &mut Stream) -> Result<PhaseReport, CycleError>;
}
