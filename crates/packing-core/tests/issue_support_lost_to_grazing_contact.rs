//! Regression: a sphere at rest kept a support at 1 + 1.1e-9, just outside
//! the contact tolerance of the time (1e-9), so a later check found it unstable (cycle 127 of
//! the no-Monte-Carlo scene). Cause: the kernel re-projected the centre onto
//! every contact within tolerance, including one it was leaving; the pull of
//! that contact moved it off its supports. Now a resting centre is projected
//! onto its three supports only.

mod common;
use common::*;
use packing_core::{Settler, Support};

#[test]
fn a_grazing_contact_does_not_pull_a_resting_sphere_off_its_supports() {
    let (cx, cy) = (3.0, 3.0);
    let r = 1.2 / 3f64.sqrt();
    let mut fixed: Vec<[f64; 3]> = (0..3)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / 3.0;
            [cx + r * t.cos(), cy + r * t.sin(), 0.5]
        })
        .collect();
    let z_land = 0.5 + (1.0 - r * r).sqrt();
    // A sphere beside the landing point, between two supports, at
    // 1 + 9e-11 from it: within the contact tolerance, never pushed into.
    let (h, d): (f64, f64) = (1.0 + 5e-11, 1.0 + 9e-11);
    let dz = (d * d - h * h).sqrt();
    let t = std::f64::consts::PI / 3.0;
    fixed.push([cx + h * t.cos(), cy + h * t.sin(), z_land + dz]);
    let (mut p, mut g) = scene(6.0, &fixed);
    let mut tie = || 0.5;
    let out = drop_at(&mut p, &mut g, [cx, cy, 4.0], &mut tie, &mut Settler::new()).unwrap();
    assert_eq!(
        out.support,
        Support::Spheres([0, 1, 2].map(packing_core::SphereId))
    );
    for k in 0..3 {
        let e = (dist(&p, 4, k) - 1.0).abs();
        assert!(e < 1e-14, "support {k} at distance 1 + {e:e}");
    }
    assert_rests(&p, 4);
}
