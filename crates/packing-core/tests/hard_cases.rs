//! The hard geometric cases of the settle kernel (docs/model.md section 3), one
//! test each.

mod common;
use common::*;
use packing_core::SettleError;
use packing_core::Settler;
use packing_core::Support;

/// A sphere dropped exactly onto the apex of another is in an unstable
/// equilibrium; it must roll off (in the direction the tie-break draws) and
/// come to rest on the base beside it.
#[test]
fn apex_landing_rolls_off() {
    for u in [0.0, 0.3, 0.77] {
        let (mut p, mut g) = scene(6.0, &[[3.0, 3.0, 0.5]]);
        let mut tie = || u;
        let mut s = Settler::new().with_trace();
        let out = drop_at(&mut p, &mut g, [3.0, 3.0, 4.0], &mut tie, &mut s).unwrap();
        assert_eq!(out.support, Support::Base);
        assert!((p.pos[1].z - 0.5).abs() < 1e-15);
        assert!(
            (dist(&p, 0, 1) - 1.0).abs() < 1e-12,
            "it rests touching the sphere it rolled off"
        );
        // It rolled off in the drawn direction.
        let a = std::f64::consts::TAU * u;
        let d = p.bbox.separation(&p.pos[0], &p.pos[1]);
        assert!(
            (d.x - a.cos()).abs() < 1e-9 && (d.y - a.sin()).abs() < 1e-9,
            "direction {d:?} for u = {u}"
        );
        // First segment: the fall ends exactly on the apex.
        assert!((s.trace()[0] - packing_core::geometry::Vec3::new(3.0, 3.0, 1.5)).norm() < 1e-12);
        assert_rests(&p, 1);
    }
}

/// Exactly on the symmetric saddle of two spheres (both met at the same
/// instant): unstable, it rolls off to one side or the other.
#[test]
fn symmetric_saddle_rolls_off() {
    let mut sides = Vec::new();
    for u in [0.1, 0.9] {
        let (mut p, mut g) = scene(6.0, &[[2.0, 3.0, 0.5], [3.2, 3.0, 0.5]]);
        let mut tie = || u;
        let mut s = Settler::new().with_trace();
        let out = drop_at(&mut p, &mut g, [2.6, 3.0, 4.0], &mut tie, &mut s).unwrap();
        let land = s.trace()[0];
        assert!(
            (land.z - (0.5 + 0.64f64.sqrt())).abs() < 1e-12,
            "lands on the saddle: {land:?}"
        );
        assert_eq!(out.support, Support::Base);
        assert!((dist(&p, 0, 2) - 1.0).abs() < 1e-12 && (dist(&p, 1, 2) - 1.0).abs() < 1e-12);
        sides.push((p.pos[2].y - 3.0).signum());
        assert_rests(&p, 2);
    }
    sides.sort_by(f64::total_cmp);
    assert_eq!(
        sides,
        vec![-1.0, 1.0],
        "the two draws of the tie-break give the two sides"
    );
}

/// A centre landing exactly over an edge of its support triangle: the third
/// contact's reaction is zero, so the sphere rolls off the edge away from it,
/// whatever the tie-break says.
#[test]
fn centre_on_an_edge_of_the_support_triangle() {
    for u in [0.1, 0.9] {
        // j, k on the base 1.6 apart; the saddle above them is at z = 1.1;
        // l on the base touches that point from +y.
        let (mut p, mut g) = scene(6.0, &[[2.0, 3.0, 0.5], [3.6, 3.0, 0.5], [2.8, 3.8, 0.5]]);
        let mut tie = || u;
        let mut s = Settler::new().with_trace();
        let out = drop_at(&mut p, &mut g, [2.8, 3.0, 4.0], &mut tie, &mut s).unwrap();
        let land = s.trace()[0];
        assert!(
            (land - packing_core::geometry::Vec3::new(2.8, 3.0, 1.1)).norm() < 1e-12,
            "{land:?}"
        );
        assert!(
            p.pos[3].y < 3.0,
            "rolled away from the third sphere: {:?}",
            p.pos[3]
        );
        assert_eq!(out.support, Support::Base);
        assert_rests(&p, 3);
    }
}

/// Three supports whose horizontal projections are collinear (all contact
/// normals in one vertical plane, the middle one vertical): gravity is
/// balanced, but the sphere can leave the plane. Keeping the outer pair would
/// drive it into the middle sphere; it must roll over the middle one.
#[test]
fn three_collinear_supports() {
    let zjk = 1.5 - (1.0f64 - 0.95 * 0.95).sqrt();
    for u in [0.2, 0.8] {
        let (mut p, mut g) = scene(6.0, &[[2.0, 3.0, zjk], [3.9, 3.0, zjk], [2.95, 3.0, 0.5]]);
        let mut tie = || u;
        let mut s = Settler::new().with_trace();
        drop_at(&mut p, &mut g, [2.95, 3.0, 4.0], &mut tie, &mut s).unwrap();
        let land = s.trace()[0];
        assert!(
            (land.z - 1.5).abs() < 1e-12,
            "lands touching all three: {land:?}"
        );
        assert!((dist(&p, 0, 3) - 1.0).abs() < 1e-9 || dist(&p, 0, 3) > 1.0);
        assert!(
            (p.pos[3].y - 3.0).abs() > 0.1,
            "it left the plane: {:?}",
            p.pos[3]
        );
        assert_rests(&p, 3);
    }
}

/// Three contacts met at the same instant, with the centre strictly inside
/// their triangle: stable at once, supported by those three.
#[test]
fn three_contacts_at_the_same_instant() {
    let s3 = 3f64.sqrt();
    let (a, cx, cy) = (1.2, 3.0, 3.0);
    let r = a / s3;
    let base: Vec<[f64; 3]> = (0..3)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / 3.0;
            [cx + r * t.cos(), cy + r * t.sin(), 0.5]
        })
        .collect();
    let (mut p, mut g) = scene(6.0, &base);
    let mut tie = || panic!("no tie to break");
    let mut s = Settler::new();
    let out = drop_at(&mut p, &mut g, [cx, cy, 4.0], &mut tie, &mut s).unwrap();
    assert_eq!(
        out.support,
        Support::Spheres([0, 1, 2].map(packing_core::SphereId))
    );
    assert_eq!(out.segments, 1);
    assert!((p.pos[3].z - (0.5 + (1.0 - r * r).sqrt())).abs() < 1e-12);
    assert_rests(&p, 3);
}

/// A sphere that rolls over the periodic boundary, comes to rest against an
/// image of a third sphere, and keeps exact image counters.
#[test]
fn rolling_across_the_periodic_boundary_against_an_image() {
    let l = 4.0;
    // A near x = 0, C near x = L: C's image sits at x = -0.8, 1.1 from A.
    let (mut p, mut g) = scene(l, &[[0.3, 2.0, 0.5], [3.2, 2.0, 0.5]]);
    let mut tie = || 0.25;
    let mut s = Settler::new();
    let out = drop_at(&mut p, &mut g, [0.05, 2.0, 4.0], &mut tie, &mut s).unwrap();
    assert_eq!(out.support, Support::Base);
    assert_eq!(
        p.image[2],
        [-1, 0],
        "crossed x = 0 once: {:?} {:?}",
        p.pos[2],
        p.image[2]
    );
    let unwrapped = p.unwrapped(2);
    assert!(
        (unwrapped.x - (-0.25)).abs() < 1e-12,
        "midway between A and C's image: {unwrapped:?}"
    );
    assert!(((unwrapped.y - 2.0).abs() - (1.0f64 - 0.55 * 0.55).sqrt()).abs() < 1e-12);
    assert!((dist(&p, 0, 2) - 1.0).abs() < 1e-12 && (dist(&p, 1, 2) - 1.0).abs() < 1e-12);
    assert_rests(&p, 2);
}

/// After rolling off a sphere's equator the fall starts tangent to it; it
/// must not be caught by that sphere again.
#[test]
fn no_recapture_by_the_sphere_just_left() {
    // A held in the air; B lands on it off-centre, rolls to its equator, falls.
    let (mut p, mut g) = scene(6.0, &[[3.0, 3.0, 2.5]]);
    let mut tie = || panic!("no tie to break");
    let mut s = Settler::new().with_trace();
    let out = drop_at(&mut p, &mut g, [3.3, 3.0, 6.0], &mut tie, &mut s).unwrap();
    assert_eq!(out.support, Support::Base);
    assert_eq!(s.trace().len(), 3, "fall, roll, fall: {:?}", s.trace());
    assert!(
        (p.pos[1] - packing_core::geometry::Vec3::new(4.0, 3.0, 0.5)).norm() < 1e-12,
        "{:?}",
        p.pos[1]
    );
}

/// Long chains of rolls in a narrow, deep column stay exact: the centre is
/// re-projected onto its contacts after every event.
#[test]
fn long_chains_of_rolls_stay_exact() {
    let (mut p, mut g) = scene(3.0, &[]);
    let mut rnd = packing_core::test_util::lcg(7);
    let mut s = Settler::new();
    let mut most = 0;
    for _ in 0..1500 {
        let (x, y) = (3.0 * rnd(), 3.0 * rnd());
        let z = p.max_height() + 2.0;
        let out = drop_at(&mut p, &mut g, [x, y, z], &mut rnd, &mut s).unwrap();
        most = most.max(out.segments);
    }
    let rep = packing_core::check::check_packing(&p);
    assert!(
        rep.is_ok() && rep.max_depth < 1e-12,
        "{:?} deepest {}",
        rep.unstable,
        rep.max_depth
    );
    assert!(most >= 4, "some settles took several segments ({most})");
}

/// A settle that cannot finish within its event bound returns an error
/// naming the sphere and its contacts, and leaves the sphere where it was.
#[test]
fn unfinished_settle_is_an_error_not_an_overlap() {
    let (mut p, mut g) = scene(6.0, &[[3.0, 3.0, 2.5]]);
    let mut tie = || 0.5;
    let mut s = Settler::new().with_max_events(1);
    let err = drop_at(&mut p, &mut g, [3.3, 3.0, 6.0], &mut tie, &mut s).unwrap_err();
    match err {
        SettleError::NoRest {
            sphere, contacts, ..
        } => {
            assert_eq!(sphere, 1);
            assert_eq!(contacts, vec![0], "it was rolling on sphere 0");
        }
        e => panic!("unexpected {e:?}"),
    }
    assert_eq!(p.pos[1].z, 6.0, "the failed sphere is left at its start");
    assert!(err_message_names_sphere());
}

fn err_message_names_sphere() -> bool {
    let e = SettleError::NoRest {
        sphere: 17,
        events: 3,
        position: [1.0, 2.0, 3.0],
        contacts: vec![4, 5],
    };
    let m = e.to_string();
    m.contains("sphere 17") && m.contains("[4, 5]")
}
