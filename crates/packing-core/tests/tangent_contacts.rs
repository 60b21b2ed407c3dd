//! Contacts a roll is tangent to, found by the lattice property test
//! (`properties.rs`) with other case seeds; each case is the minimal drop
//! sequence proptest reduced it to.
//!
//! Tangential roots are ill-conditioned (1e-16 in a distance moves them by
//! 1e-8), so beds of lattice drops carry near-tangencies at the 1e-8 level,
//! where the first-order choice of a roll is a coin toss; the kernel decides
//! them at second order (`stability::pair_allowed`, `TANGENT_TOL`).

mod common;
use common::*;

fn lattice(l: f64, drops: &[(u32, u32)], ties: &[f64]) -> Result<(), String> {
    let drops: Vec<(f64, f64)> = drops
        .iter()
        .map(|&(a, b)| (a as f64 / 8.0, b as f64 / 8.0))
        .collect();
    drop_sequence(l, &drops, ties)
}

/// Sphere 8 touches two lower spheres and a level one with normals coplanar
/// to 1e-8. The roll on one lower sphere and the level one is tangent to
/// the other lower sphere but curves into it: it used to be taken, its
/// re-entry fell inside the window for contacts being left, and it ended
/// 0.006 deep. The saddle of the two lower spheres curves away from the
/// level one and is the roll taken now.
#[test]
fn a_roll_that_curves_into_a_tangent_contact_is_not_taken() {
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
    lattice(3.0, &drops, &[0.0, 0.8629515321653968]).unwrap();
}

/// Sphere 8 rolls down the saddle of two spheres and meets, level with it,
/// a sphere 1.2e-8 lower: the saddle pushes into it to first order by 1e-8
/// and leaves it at second order (a dip of 1e-16), so it stays allowed;
/// the roll on one saddle sphere and the level one goes the same way to
/// 1e-8 but descends slower at second order, and its level contact bears no
/// weight. Choosing it by a rate larger by 3e-9 made zero-length segments
/// until the event bound.
#[test]
fn a_saddle_that_grazes_a_level_sphere_is_still_rolled_down() {
    let drops = [
        (3, 7),
        (4, 7),
        (1, 7),
        (0, 3),
        (6, 7),
        (4, 0),
        (3, 2),
        (3, 0),
        (0, 0),
    ];
    lattice(4.0, &drops, &[0.0]).unwrap();
}
