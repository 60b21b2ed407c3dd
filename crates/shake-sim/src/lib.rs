//! Deposit and shake cycles of hard-sphere packings (model.md sections 4-5),
//! built on `packing-core`'s settle kernel.
//!
//! Every random number comes from one named generator
//! ([`rand_xoshiro::Xoshiro256PlusPlus`]) seeded from the run's seed, and is
//! drawn in a fixed order, so a run is a pure function of its parameters and
//! its seed, whatever the number of threads.
#![warn(missing_docs)]

pub mod deposit;
pub mod rng;

pub use deposit::{DepositError, DepositParams, deposit};
