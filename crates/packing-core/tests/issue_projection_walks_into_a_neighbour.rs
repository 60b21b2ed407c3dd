//! Regression: under the passes reading of the stabilization, cycle 116 of
//! the no-Monte-Carlo scene (N 1300, L 8, eps 0.5, seed 1) left spheres 854
//! and 1193 overlapping by 1.05e-9, past `OVERLAP_TOL`. Sphere 854 was at
//! rest; each settle projected it onto its three supports, a step of about
//! 1e-10 that happened to point into 1193, and settled about ten times a
//! cycle it walked in. With `Settler::guard_projection` (the passes
//! reading's) a projection that would bring a centre closer to a contact it
//! overlaps is not taken.
//!
//! The bed is stored to the bit (`data/projection_walks_into_a_neighbour.txt`),
//! as the run left it before the settle that crossed the bound.

mod common;
use common::*;
use packing_core::tolerance::OVERLAP_TOL;
use packing_core::{CellGrid, Packing, Settler};

fn bed() -> Packing {
    stored_bed(include_str!("data/projection_walks_into_a_neighbour.txt"))
}

/// The overlap of 854 and 1193 after settling 854, with or without the guard.
fn overlap_after_settle(guard: bool) -> (f64, f64) {
    let mut p = bed();
    let before = 1.0 - dist(&p, 854, 1193);
    let mut g = CellGrid::from_positions(p.bbox, 1.0, &p.pos);
    let mut s = Settler::new();
    s.guard_projection(guard);
    let mut tie = || -> f64 { panic!("no tie to break here") };
    s.settle(&mut p, &mut g, 854, &mut tie).unwrap();
    (before, 1.0 - dist(&p, 854, 1193))
}

#[test]
fn a_guarded_projection_does_not_walk_into_a_neighbour() {
    let (before, unguarded) = overlap_after_settle(false);
    assert!(
        before > 0.9e-9 && unguarded > OVERLAP_TOL,
        "{before:e} -> {unguarded:e}"
    );
    let (_, guarded) = overlap_after_settle(true);
    assert!(guarded <= before, "{before:e} -> {guarded:e}");
}
