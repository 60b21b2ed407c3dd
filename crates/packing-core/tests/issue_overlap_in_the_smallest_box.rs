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
use packing_core::Settler;
use packing_core::check::check_packing;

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
    let (mut p, mut g) = scene(l, &[]);
    let mut s = Settler::new().with_trace();
    let mut k = 0usize;
    let mut tie = || {
        k += 1;
        ties[k % ties.len()]
    };
    for (n, &(a, b)) in drops.iter().enumerate() {
        let start = p.max_height() + 1.5;
        drop_at(
            &mut p,
            &mut g,
            [a as f64 / 8.0 * l, b as f64 / 8.0 * l, start],
            &mut tie,
            &mut s,
        )
        .unwrap();
        let rep = check_packing(&p);
        assert!(
            rep.is_ok() && rep.max_depth < 1e-9,
            "after sphere {n}: {:?} {:?}; trace {:?}; pos {:?}",
            rep.overlaps,
            rep.unstable,
            s.trace(),
            p.pos
        );
    }
}
