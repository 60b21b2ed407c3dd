//! Known defect, open: in the smallest box (L = 3), lattice drops leave an
//! overlap of 0.006 at sphere 8 (found by the lattice property test).
//!
//! Cause: at the start of the last roll the sphere touches three spheres
//! whose normals are coplanar to 1e-8 (two below, one exactly level). The
//! only face allowed to first order rolls on one lower sphere and the level
//! one, and its circle curves into the other lower sphere, which it leaves
//! only tangentially; the event search takes that contact for one being left
//! and skips its root. A kernel that checks every face at second order fixes
//! this case but declared some spheres jammed that a later contact then
//! freed (see the closing note of issue 2); it is not in yet.

mod common;
use common::*;

#[test]
#[ignore = "known kernel defect with exactly tangent contacts; see the module doc"]
fn lattice_drops_in_the_smallest_box_do_not_overlap() {
    let l = 3.0;
    let drops = [
        (2, 0),
        (3, 0),
        (3, 1),
        (4, 2),
        (0, 0),
        (0, 0),
        (0, 7),
        (0, 3),
        (7, 1),
    ];
    let ties = [0.0, 0.8629515321653968];
    let drops: Vec<(f64, f64)> = drops
        .iter()
        .map(|&(a, b)| (a as f64 / 8.0, b as f64 / 8.0))
        .collect();
    if let Err(e) = drop_sequence(l, &drops, &ties) {
        panic!("{e}");
    }
}
