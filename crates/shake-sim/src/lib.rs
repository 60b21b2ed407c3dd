//! Deposit and shake cycles of hard-sphere packings (docs/model.md sections 4-5),
//! built on `packing-core`'s settle kernel.
//!
//! Every random number comes from one named generator
//! ([`rand_xoshiro::Xoshiro256PlusPlus`]) seeded from the run's seed, and is
//! drawn in a fixed order, so a run is a pure function of its parameters and
//! its seed, whatever the number of threads. Each cycle draws from its own
//! stream, derived from the seed and the cycle number ([`rng::cycle_stream`]),
//! so a run resumed at any cycle continues bit for bit.
#![warn(missing_docs)]

pub mod bed;
pub mod checkerboard;
pub mod consolidate;
pub mod cycle;
pub mod deposit;
pub mod dilate;
pub mod floor;
pub mod footprint;
mod neighbours;
pub mod phase;
pub mod rng;
pub mod schedule;
pub mod sizes;
pub mod stabilize;
mod trial;
mod wall_lists;

pub use bed::Bed;
pub use cycle::{CycleReport, ShakeCycle, StageParams};
pub use deposit::{DepositError, DepositParams, deposit, deposit_in, deposit_sized};
pub use footprint::Footprint;
pub use phase::{
    ConsolidationReport, CycleError, DilationReport, Phase, PhaseKind, PhaseReport,
    StabilizationReport,
};
pub use schedule::{CycleDone, CycleFailed, Schedule};
pub use stabilize::StabilizationRule;
