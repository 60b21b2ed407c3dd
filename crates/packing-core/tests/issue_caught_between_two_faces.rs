//! Regression: under the passes reading of the stabilization, sphere 90 of
//! a 300-sphere bed (L 5, seed 4, cycle 3 at eps 0.3) touched five spheres
//! at distance 1 to round-off. The steepest descent chose the roll on 98
//! and 65, whose path ended where it started (the reaction of 98, the
//! higher contact, vanishes there); chosen again from the same place, it
//! ran the settle out of events ("did not come to rest within 10000 kernel
//! events"). The only other way down, the roll on 98 and 93, needs 98 to
//! pull too. Now a settle still moving after `RESCUE_AFTER` events excludes
//! the faces that lead nowhere and takes the physical descent, which finds
//! none: the sphere is at rest on 65, 93 and 98, and the check agrees.
//!
//! The bed is stored to the bit (`data/caught_between_two_faces.txt`), as
//! the run left it before the failing settle.

mod common;
use common::*;
use packing_core::{CellGrid, Packing, Settler, SphereId, Support};

fn bed() -> Packing {
    stored_bed(include_str!("data/caught_between_two_faces.txt"))
}

#[test]
fn a_sphere_caught_between_two_faces_comes_to_rest() {
    let mut p = bed();
    let mut g = CellGrid::from_positions(p.bbox, 1.0, &p.pos);
    let start = p.pos[90];
    let mut tie = || -> f64 { panic!("no tie to break here") };
    let out = Settler::new()
        .settle(&mut p, &mut g, 90, &mut tie)
        .expect("comes to rest");
    assert_eq!(
        out.support,
        Support::Spheres([65, 93, 98].map(SphereId)),
        "{out:?}"
    );
    assert!((p.pos[90] - start).norm() < 1e-12, "it was at rest already");
    for k in [65, 93, 98] {
        assert!((dist(&p, 90, k) - 1.0).abs() < 1e-12);
    }
    assert_rests(&p, 90);
}
