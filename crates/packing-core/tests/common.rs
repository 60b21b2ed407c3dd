//! Helpers shared by the kernel's integration tests.
#![allow(dead_code)]

use packing_core::check::check_packing;
use packing_core::geometry::Vec3;
use packing_core::{CellGrid, Packing, PeriodicBox, SettleError, SettleOutcome, Settler, Support};

/// A packing of fixed spheres (not necessarily stable: the kernel holds all
/// other spheres where they are) and its grid.
pub fn scene(l: f64, fixed: &[[f64; 3]]) -> (Packing, CellGrid) {
    let bbox = PeriodicBox::new(l).unwrap();
    let mut p = Packing::new(bbox);
    for r in fixed {
        p.push(Vec3::new(r[0], r[1], r[2]), Support::None);
    }
    let g = CellGrid::from_positions(bbox, 1.0, &p.pos);
    (p, g)
}

/// Adds a sphere at `r` and settles it with `tie` as the tie-break source.
pub fn drop_at(
    p: &mut Packing,
    g: &mut CellGrid,
    r: [f64; 3],
    tie: &mut impl FnMut() -> f64,
    settler: &mut Settler,
) -> Result<SettleOutcome, SettleError> {
    let id = p.push(Vec3::new(r[0], r[1], r[2]), Support::None);
    settler.settle(p, g, id.index(), tie)
}

/// Minimum-image distance between spheres i and j.
pub fn dist(p: &Packing, i: usize, j: usize) -> f64 {
    p.bbox.separation(&p.pos[i], &p.pos[j]).norm()
}

/// No overlap deeper than `1e-12` anywhere, and sphere `i` stable.
pub fn assert_rests(p: &Packing, i: usize) {
    let rep = check_packing(p);
    assert!(
        rep.overlaps.is_empty() && rep.max_depth < 1e-12,
        "overlaps: {:?}, deepest {}",
        rep.overlaps,
        rep.max_depth
    );
    assert!(
        !rep.unstable.iter().any(|(k, _)| *k as usize == i),
        "sphere {i} is not stable: {:?} at {:?}",
        rep.unstable,
        p.pos[i]
    );
}
