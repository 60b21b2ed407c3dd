//! Regression: under the passes reading of the stabilization, cycle 12 of a
//! deep bed (N 20000, L 8, eps 0.5, seed 1) left spheres 18642 and 18881
//! overlapping by 2.07e-3: the settle of 18642 in the 29th pass came to
//! rest on 18881, 19008 and 19226 at a distance 0.998 from 18881. It rolled
//! on 19008 and 19226, nearly opposite each other (a circle of radius
//! 0.005), from a start at distances 1 and 1 + 8e-11 from them: the circle
//! of unit distances passed 1.6e-8 from the start, and the segment began
//! with a jump onto it, past the point where the roll meets 18881 (6e-10
//! away). The roll now follows the circle through the start (`Circle::new`)
//! and meets 18881 after 1.3e-9.
//!
//! The bed is the run's bed before that settle (replayed with
//! `cargo run --release -p runner --example replay_cycle`), cropped to the
//! spheres within 5 of the settled one in height; the crop reproduces the
//! failure. Ids here: 112 is 18642; 300, 417, 579 are 18881, 19008, 19226.

mod common;
use common::*;
use packing_core::tolerance::OVERLAP_TOL;
use packing_core::{CellGrid, Packing, Settler, check};

fn bed() -> Packing {
    stored_bed(include_str!("data/rest_inside_a_support.txt"))
}

#[test]
fn a_settle_never_rests_inside_a_support() {
    let mut p = bed();
    assert!(check::check_overlaps(&p).is_ok(), "the stored bed overlaps");
    let mut g = CellGrid::from_positions(p.bbox, 1.0, &p.pos);
    let mut s = Settler::new();
    s.guard_projection(true);
    let mut tie = || -> f64 { panic!("no tie to break here") };
    let out = s.settle(&mut p, &mut g, 112, &mut tie).unwrap();
    let depth = 1.0 - dist(&p, 112, 300);
    assert!(depth <= OVERLAP_TOL, "{out:?}: 112 is {depth:e} inside 300");
}
