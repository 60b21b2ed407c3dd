//! The kernel with spheres of unequal radii: analytic rests, the contact
//! events of each kind of segment against parry3d's shape casts between
//! balls of their own radii, the grid's bands against brute force, and
//! random polydisperse deposits whose every sphere an independent check
//! (distances from parry3d) finds stable and clear of overlaps.

mod common;
use common::env_or;
use packing_core::check::check_packing;
use packing_core::geometry::Vec3;
use packing_core::stability::is_stable;
use packing_core::test_util::lcg;
use packing_core::tolerance::CONTACT_TOL;
use packing_core::{CellGrid, Packing, PeriodicBox, SettleOutcome, Settler, Support};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::{
    NonlinearRigidMotion, ShapeCastOptions, cast_shapes, cast_shapes_nonlinear, distance,
};
use parry3d_f64::shape::Ball;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use std::f64::consts::{FRAC_PI_2, TAU};

fn v(p: Vec3) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

/// A radius rounded to the f32 the packing keeps.
fn single(r: f64) -> f64 {
    r as f32 as f64
}

/// Fixed spheres (centre, radius) and a grid for them and for a moving
/// sphere of radius up to `moving`.
fn scene(l: f64, fixed: &[(Vec3, f64)], moving: f64) -> (Packing, CellGrid) {
    let bbox = PeriodicBox::new(l).unwrap();
    let mut p = Packing::new(bbox);
    for &(c, r) in fixed {
        p.push_sized(c, r, Support::None);
    }
    let radii = fixed.iter().map(|f| f.1).chain([moving]);
    let mut g = CellGrid::for_radii(bbox, radii);
    for (i, c) in p.pos.iter().enumerate() {
        g.insert(i as u32, c, p.radius[i] as f32);
    }
    (p, g)
}

/// Adds a sphere of radius `r` at `c` and settles it.
fn drop(p: &mut Packing, g: &mut CellGrid, c: Vec3, r: f64, s: &mut Settler) -> SettleOutcome {
    let id = p.push_sized(c, r, Support::None);
    let mut tie = lcg(5);
    s.settle(p, g, id.index(), &mut tie).unwrap()
}

/// A small sphere dropped on the shoulder of a large one on the base rolls
/// down it to the equator of their contact sphere (radius R + r), where the
/// contact is lost, and falls to the base: it rests there at horizontal
/// distance R + r from the large one's centre. A large sphere dropped on
/// the shoulder of a small one meets the base before that equator, still
/// touching it: at horizontal distance 2 sqrt(R r).
#[test]
fn a_small_sphere_rolls_off_a_large_one_to_the_base() {
    for (big, small) in [(1.5, 0.5), (2.5, 0.5), (0.75, 0.5), (0.5, 0.25)] {
        let c = Vec3::new(5.0, 5.0, big);
        let (mut p, mut g) = scene(12.0, &[(c, big)], small);
        let mut s = Settler::new();
        let out = drop(
            &mut p,
            &mut g,
            c + Vec3::new(0.3, 0.2, 2.0 * big + 3.0),
            small,
            &mut s,
        );
        assert_eq!(out.support, Support::Base);
        let q = p.pos[1];
        let horizontal = ((q.x - c.x).powi(2) + (q.y - c.y).powi(2)).sqrt();
        assert!((q.z - small).abs() < 1e-12, "z = {}", q.z);
        assert!(
            (horizontal - (big + small)).abs() < 1e-12,
            "R = {big}, r = {small}: {horizontal} from the axis"
        );
        assert!(check_packing(&p).is_ok());
        // The other way round: the large sphere on the small one.
        let c = Vec3::new(5.0, 5.0, small);
        let (mut p, mut g) = scene(12.0, &[(c, small)], big);
        let out = drop(
            &mut p,
            &mut g,
            c + Vec3::new(0.2, -0.1, 2.0 * big + 3.0),
            big,
            &mut s,
        );
        assert_eq!(out.support, Support::Base);
        let q = p.pos[1];
        let horizontal = ((q.x - c.x).powi(2) + (q.y - c.y).powi(2)).sqrt();
        assert!((q.z - big).abs() < 1e-12, "z = {}", q.z);
        assert!(
            (horizontal - 2.0 * (big * small).sqrt()).abs() < 1e-9,
            "R = {small} under r = {big}: {horizontal} from the axis"
        );
        assert!(((q - c).norm() - (big + small)).abs() < 1e-9);
        assert!(check_packing(&p).is_ok());
    }
}

/// A sphere of radius r dropped over the centre of three touching spheres
/// of radius R on the base rests on them at height R + sqrt((R + r)^2 -
/// (2R / sqrt 3)^2), whenever it is too large to fall through.
#[test]
fn a_sphere_rests_on_a_tripod_of_another_size_at_the_analytic_height() {
    for (big, r) in [(0.5, 0.5), (0.5, 1.5), (1.5, 0.5), (0.75, 0.3), (1.0, 2.5)] {
        let r = single(r);
        let centre = Vec3::new(6.0, 6.0, big);
        let c = 2.0 * big / 3f64.sqrt();
        let fixed: Vec<(Vec3, f64)> = (0..3)
            .map(|k| {
                let a = TAU * k as f64 / 3.0;
                (centre + Vec3::new(c * a.cos(), c * a.sin(), 0.0), big)
            })
            .collect();
        if r <= c - big {
            continue; // it would fall through the hole
        }
        let (mut p, mut g) = scene(16.0, &fixed, r);
        let mut s = Settler::new();
        let top = Vec3::new(centre.x, centre.y, 10.0);
        let out = drop(&mut p, &mut g, top, r, &mut s);
        let want = big + ((big + r).powi(2) - c * c).sqrt();
        assert!(
            matches!(out.support, Support::Spheres(_)),
            "{:?}",
            out.support
        );
        assert!(
            (p.pos[3].z - want).abs() < 1e-12,
            "R = {big}, r = {r}: z = {}, want {want}",
            p.pos[3].z
        );
    }
}

/// Random obstacles of random radii near `c`, none overlapping each other
/// or `keep`, none touching the moving sphere (radius `rm`) at `p`.
fn obstacles(
    rng: &mut impl FnMut() -> f64,
    c: Vec3,
    keep: &[(Vec3, f64)],
    p: Vec3,
    rm: f64,
    count: usize,
) -> Vec<(Vec3, f64)> {
    let mut out: Vec<(Vec3, f64)> = Vec::new();
    let mut tries = 0;
    while out.len() < count && tries < 3000 {
        tries += 1;
        let r = single(0.25 + 1.0 * rng());
        let q = c + Vec3::new(6.0 * rng() - 3.0, 6.0 * rng() - 3.0, 4.0 * rng() - 3.5);
        if q.z < r || (q - p).norm() < r + rm + 0.05 {
            continue;
        }
        if keep
            .iter()
            .chain(out.iter())
            .all(|&(k, rk)| (q - k).norm() >= r + rk)
        {
            out.push((q, r));
        }
    }
    out
}

/// The first time of impact of a motion of a ball of radius `rm` against
/// fixed balls, up to `end`.
fn first_hit(motion: &NonlinearRigidMotion, rm: f64, obs: &[(Vec3, f64)], end: f64) -> Option<f64> {
    obs.iter()
        .filter_map(|&(q, r)| {
            let still = NonlinearRigidMotion::constant_position(Pose::from_translation(v(q)));
            cast_shapes_nonlinear(
                motion,
                &Ball::new(rm),
                &still,
                &Ball::new(r),
                0.0,
                end,
                true,
            )
            .unwrap()
            .map(|h| h.time_of_impact)
        })
        .reduce(f64::min)
}

#[test]
fn fall_events_between_unequal_spheres_match_parry() {
    let mut rng = lcg(101);
    let mut compared = 0;
    for _ in 0..300 {
        let rm = single(0.25 + 1.0 * rng());
        let p = Vec3::new(8.0, 8.0, 6.0 + 2.0 * rng());
        let obs = obstacles(&mut rng, Vec3::new(8.0, 8.0, 3.5), &[], p, rm, 14);
        let hit = obs
            .iter()
            .filter_map(|&(q, r)| {
                cast_shapes(
                    &Pose::from_translation(v(p)),
                    Vector::new(0.0, 0.0, -1.0),
                    &Ball::new(rm),
                    &Pose::from_translation(v(q)),
                    Vector::ZERO,
                    &Ball::new(r),
                    ShapeCastOptions::with_max_time_of_impact(20.0),
                )
                .unwrap()
                .map(|h| h.time_of_impact)
            })
            .reduce(f64::min);
        let Some(toi) = hit else { continue };
        let (mut pk, mut g) = scene(16.0, &obs, rm);
        let mut s = Settler::new().with_trace();
        drop(&mut pk, &mut g, p, rm, &mut s);
        let kernel = p.z - s.trace()[0].z;
        assert!(
            (kernel - toi).abs() < 1e-6,
            "fall of r = {rm} from {p:?}: kernel {kernel}, parry {toi}"
        );
        compared += 1;
    }
    assert!(compared > 100, "only {compared} falls compared");
}

#[test]
fn one_sphere_roll_events_between_unequal_spheres_match_parry() {
    let mut rng = lcg(202);
    let mut compared = 0;
    for _ in 0..500 {
        let (ra, rm) = (single(0.3 + 1.2 * rng()), single(0.25 + 1.0 * rng()));
        let sigma = ra + rm;
        let a = Vec3::new(8.0, 8.0, 4.0);
        let (th, az) = (0.15 + 1.2 * rng(), TAU * rng());
        let h = Vec3::new(az.cos(), az.sin(), 0.0);
        let p = a + (h * th.sin() + Vec3::z() * th.cos()) * sigma;
        let obs = obstacles(&mut rng, a, &[(a, ra)], p, rm, 12);
        // A rotation about the horizontal axis through a, at unit angular
        // rate: the angle rolled is the time.
        let axis = Vec3::z().cross(&h);
        let motion = NonlinearRigidMotion::new(
            Pose::from_translation(v(p)),
            v(a - p),
            Vector::ZERO,
            v(axis),
        );
        let Some(toi) = first_hit(&motion, rm, &obs, FRAC_PI_2 - th) else {
            continue;
        };
        let mut fixed = vec![(a, ra)];
        fixed.extend(obs.iter().copied());
        let (mut pk, mut g) = scene(16.0, &fixed, rm);
        let mut s = Settler::new().with_trace();
        drop(&mut pk, &mut g, p, rm, &mut s);
        let q = s.trace()[0] - a;
        assert!(
            (q.norm() - sigma).abs() < 1e-12,
            "the first segment rolls on the sphere"
        );
        let kernel = (p - a).angle(&q);
        assert!(
            (kernel - toi).abs() < 1e-6,
            "roll of r = {rm} on R = {ra} from {p:?}: kernel {kernel}, parry {toi}"
        );
        compared += 1;
    }
    assert!(compared > 100, "only {compared} rolls compared");
}

#[test]
fn two_sphere_roll_events_between_unequal_spheres_match_parry() {
    let mut rng = lcg(303);
    let (mut compared, mut rolls) = (0, 0);
    for _ in 0..1500 {
        let (ra, rb, rm) = (
            single(0.3 + 1.0 * rng()),
            single(0.3 + 1.0 * rng()),
            single(0.25 + 1.0 * rng()),
        );
        let (sa, sb) = (ra + rm, rb + rm);
        let a = Vec3::new(8.0, 8.0, 4.0);
        let dl = (ra + rb) * (1.02 + 0.3 * rng());
        if dl >= sa + sb {
            continue;
        }
        let tilt = 0.3 * (rng() - 0.5);
        let b = a + Vec3::new(dl * tilt.cos(), 0.0, dl * tilt.sin());
        let ax = (b - a).normalize();
        let along = (dl * dl + sa * sa - sb * sb) / (2.0 * dl);
        let m = a + ax * along;
        let rho = (sa * sa - along * along).sqrt();
        let e1 = (Vec3::new(0.0, 0.0, -1.0) + ax * ax.z).normalize();
        let e2 = ax.cross(&e1);
        let phi0 = std::f64::consts::PI - (0.1 + 0.6 * rng());
        let p = m + (e1 * phi0.cos() + e2 * phi0.sin()) * rho;
        let obs = obstacles(&mut rng, m, &[(a, ra), (b, rb)], p, rm, 12);
        let mut fixed = vec![(a, ra), (b, rb)];
        fixed.extend(obs.iter().copied());
        let (mut pk, mut g) = scene(16.0, &fixed, rm);
        let mut s = Settler::new().with_trace();
        drop(&mut pk, &mut g, p, rm, &mut s);
        let q = s.trace()[0];
        if ((q - a).norm() - sa).abs() > 1e-12
            || ((q - b).norm() - sb).abs() > 1e-12
            || (q - p).norm() < 1e-9
        {
            continue; // the first segment was not a roll on both
        }
        rolls += 1;
        let axis = e1.cross(&e2) * -1.0;
        let motion = NonlinearRigidMotion::new(
            Pose::from_translation(v(p)),
            v(m - p),
            Vector::ZERO,
            v(axis),
        );
        let kernel = (p - m).angle(&(q - m));
        match first_hit(&motion, rm, &obs, phi0) {
            Some(t) if t < kernel + 1e-6 => {
                assert!(
                    (kernel - t).abs() < 1e-6,
                    "circle roll from {p:?}: kernel {kernel}, parry {t}"
                );
                compared += 1;
            }
            // The kernel stopped earlier (a reaction vanished, or the base):
            // then no obstacle may be met before.
            Some(t) => assert!(t > kernel, "passed through an obstacle at {t} < {kernel}"),
            None => {}
        }
    }
    assert!(
        rolls > 200 && compared > 40,
        "{rolls} rolls, {compared} compared"
    );
}

/// The contacts the grid finds across its bands of radii (a few large
/// spheres among small ones, in a box narrow enough for periodic images)
/// are those of a brute-force search over all pairs and images.
#[test]
fn grid_bands_find_every_contact_of_a_brute_force_search() {
    let mut rng = lcg(404);
    for l in [9.0, 11.5] {
        let bbox = PeriodicBox::new(l).unwrap();
        let mut p = Packing::new(bbox);
        while p.len() < 400 {
            let r = if p.len().is_multiple_of(50) {
                1.5
            } else {
                single(0.4 + 0.2 * rng())
            };
            let c = Vec3::new(l * rng(), l * rng(), 6.0 * rng());
            p.push_sized(c, r, Support::None);
        }
        let g = CellGrid::from_packing(&p);
        assert!(g.levels() >= 2);
        for i in 0..p.len() {
            let mut got: Vec<u32> = Vec::new();
            g.for_each_contact(p.pos[i], p.radius[i], i as u32, |j, q, d, sigma| {
                assert!((d - (q - p.pos[i]).norm()).abs() < 1e-12);
                assert_eq!(sigma, p.radius[i] + p.radius[j as usize]);
                got.push(j);
            });
            got.sort();
            let want: Vec<u32> = (0..p.len())
                .filter(|&j| j != i)
                .filter(|&j| {
                    let s = p.radius[i] + p.radius[j];
                    bbox.separation(&p.pos[i], &p.pos[j]).norm() <= s + CONTACT_TOL
                })
                .map(|j| j as u32)
                .collect();
            assert_eq!(got, want, "sphere {i} (r = {}) in L = {l}", p.radius[i]);
        }
    }
}

/// Whether sphere `i` is stable, with its contacts found by parry3d's
/// distances between balls of the two radii (every periodic image), not by
/// the grid; and whether it overlaps anything by more than `depth`.
fn parry_check(p: &Packing, i: usize, depth: f64) -> Result<(), String> {
    let l = p.bbox.length();
    let (ci, ri) = (p.pos[i], p.radius[i]);
    let mut normals = Vec::new();
    for j in (0..p.len()).filter(|&j| j != i) {
        for sx in -1..=1 {
            for sy in -1..=1 {
                let cj = p.pos[j] + Vec3::new(sx as f64 * l, sy as f64 * l, 0.0);
                let gap = distance(
                    &Pose::from_translation(v(ci)),
                    &Ball::new(ri),
                    &Pose::from_translation(v(cj)),
                    &Ball::new(p.radius[j]),
                )
                .unwrap()
                .distance;
                // parry reports 0 for overlapping balls: the depth from the centres.
                let overlap = ri + p.radius[j] - (ci - cj).norm();
                if overlap > depth {
                    return Err(format!("spheres {i} and {j} overlap by {overlap}"));
                }
                if gap <= CONTACT_TOL {
                    normals.push((ci - cj).normalize());
                }
            }
        }
    }
    if ri - ci.z > depth {
        return Err(format!("sphere {i} is {} into the base", ri - ci.z));
    }
    if !is_stable(&normals, normals.len(), ci.z - ri <= CONTACT_TOL) {
        return Err(format!(
            "sphere {i} (r = {ri}) is not stable on {} contacts",
            normals.len()
        ));
    }
    Ok(())
}

/// The radius of the k-th sphere of a polydisperse deposit of `kind`.
fn radius_of(kind: u8, k: usize, u: f64) -> f64 {
    match kind {
        // A continuous spread of 1 : 1.5 in diameter.
        0 => single(0.5 + 0.25 * u),
        // Two sizes 1 : 3, one large in five.
        1 => {
            if u < 0.2 {
                1.5
            } else {
                0.5
            }
        }
        // A large intruder, 1 : 5, dropped first among unit spheres.
        _ => {
            if k == 0 {
                2.5
            } else {
                0.5
            }
        }
    }
}

fn polydisperse_deposit(
    kind: u8,
    l: f64,
    drops: &[(f64, f64, f64)],
    ties: &[f64],
) -> Result<(), String> {
    let bbox = PeriodicBox::new(l).unwrap();
    let radii: Vec<f64> = drops
        .iter()
        .enumerate()
        .map(|(k, d)| radius_of(kind, k, d.2))
        .collect();
    let mut g = CellGrid::for_radii(bbox, radii.iter().copied());
    let mut p = Packing::new(bbox);
    let mut s = Settler::new();
    let mut t = 0usize;
    let mut tie = || {
        t += 1;
        ties[t % ties.len()]
    };
    for (n, (&(fx, fy, _), &r)) in drops.iter().zip(&radii).enumerate() {
        let start = p.max_height() + p.largest_radius() + r + 0.5;
        let id = p.push_sized(Vec3::new(fx * l, fy * l, start), r, Support::None);
        let out = s
            .settle(&mut p, &mut g, id.index(), &mut tie)
            .map_err(|e| format!("sphere {n}: {e}"))?;
        if out.drop < 0.0 {
            return Err(format!("sphere {n} rose"));
        }
        let rep = check_packing(&p);
        if !(rep.is_ok() && rep.max_depth < 1e-9) {
            return Err(format!(
                "after sphere {n} (r = {r}) in L = {l}: overlaps {:?}, unstable {:?}, deepest {}",
                rep.overlaps, rep.unstable, rep.max_depth
            ));
        }
        parry_check(&p, n, 1e-9).map_err(|e| format!("after sphere {n} in L = {l}: {e}"))?;
    }
    // At the end, every sphere once more by the independent check.
    for i in 0..p.len() {
        parry_check(&p, i, 1e-9).map_err(|e| format!("at the end, L = {l}: {e}"))?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        // POWDER_SIZES_CASES and POWDER_PROPTEST_SEED explore further.
        cases: env_or("POWDER_SIZES_CASES", 24) as u32,
        rng_seed: RngSeed::Fixed(env_or("POWDER_PROPTEST_SEED", 7)),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Random polydisperse deposits of each kind: after every sphere nothing
    /// overlaps and every sphere is stable, by the packing's check and by
    /// the parry3d one.
    #[test]
    fn polydisperse_deposits_keep_the_invariants(
        kind in 0u8..3,
        l in 9.5f64..12.0,
        drops in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), 1..90),
        ties in prop::collection::vec(0.0f64..1.0, 1..8),
    ) {
        polydisperse_deposit(kind, l, &drops, &ties).map_err(TestCaseError::fail)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: env_or("POWDER_SIZES_CASES", 24) as u32,
        rng_seed: RngSeed::Fixed(env_or("POWDER_PROPTEST_SEED", 8)),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Drop points on a coarse lattice of an integer box, with sizes whose
    /// sums are exact: spheres land on apexes, saddles and edges, and in
    /// exact rows on the base.
    #[test]
    fn polydisperse_lattice_drops_keep_the_invariants(
        kind in 1u8..3,
        l in 9u32..13,
        drops in prop::collection::vec((0u32..8, 0u32..8, 0.0f64..1.0), 1..90),
        ties in prop::collection::vec(0.0f64..1.0, 1..8),
    ) {
        let drops: Vec<(f64, f64, f64)> = drops
            .iter()
            .map(|&(a, b, u)| (a as f64 / 8.0, b as f64 / 8.0, u))
            .collect();
        polydisperse_deposit(kind, l as f64, &drops, &ties).map_err(TestCaseError::fail)?;
    }
}
