//! Geometry and stability of packings of equal hard spheres on a hard, flat
//! base, periodic in x and y (docs/model.md sections 1-3 and 6).
//!
//! **Units.** The sphere diameter is 1. Heights are the heights of sphere
//! centres; a sphere resting on the base has its centre at z = 1/2. Gravity
//! points along -z. All arithmetic is `f64`.
//!
//! **Conventions.** For a pair (i, j), `r_ij = r_j - r_i` under the minimum
//! image in x and y. A contact normal points from the other centre towards the
//! sphere it belongs to. Every tolerance lives in [`tolerance`].
//!
//! This crate has no randomness, no files and no command line: where the
//! kernel needs to break a tie between equivalent downhill directions it asks
//! the caller through [`settle::TieBreak`].
#![warn(missing_docs)]

pub mod check;
pub mod container;
pub mod geometry;
pub mod grid;
pub mod packing;
pub mod settle;
pub mod stability;
#[cfg(any(test, feature = "test-support"))]
pub mod test_util;
pub mod tolerance;

pub use container::{Container, ContainerKind, Wall};
pub use geometry::{BoxError, PeriodicBox};
pub use grid::{CellGrid, GridSize};
pub use packing::{Packing, SphereId, Support, WalledSupport};
pub use settle::{SettleError, SettleOutcome, Settler, TieBreak};
