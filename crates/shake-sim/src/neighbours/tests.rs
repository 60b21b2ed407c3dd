//! The records: shifts, nearest periods, every neighbour listed.

use super::*;

#[test]
fn the_nearest_period_is_round_away_from_halves() {
    for t in [
        0.0, 0.3, 0.49, 0.51, 1.2, 1.7, -0.3, -0.49, -0.51, -1.2, -2.7, 12.4,
    ] {
        assert_eq!(nearest_period(t), f64::round(t), "t = {t}");
    }
    // Only the sign of a zero may differ from `round`'s, which the
    // squares of the pair test cannot see.
}

#[test]
fn a_shift_survives_its_slot() {
    for s in [[0, 0], [1, -1], [-1, 1], [-3, 2], [i16::MIN, i16::MAX]] {
        assert_eq!(unpack_shift(pack_shift(s)), [s[0] as f64, s[1] as f64]);
    }
}

/// Sphere i's list as a set of (neighbour, shift), the shift computed
/// from the positions where the entries carry none.
fn listed(nb: &Neighbours, i: usize) -> Vec<(u32, [i64; 2])> {
    let l = nb.bbox.length();
    let ri = nb.reference(i);
    let mut out: Vec<(u32, [i64; 2])> = if nb.wide {
        nb.entries(i)
            .chunks_exact(2)
            .map(|e| {
                let [sx, sy] = unpack_shift(e[1]);
                (e[0], [sx as i64, sy as i64])
            })
            .collect()
    } else {
        nb.entries(i)
            .iter()
            .map(|&j| {
                let rj = nb.reference(j as usize);
                let k = |d: f64| nearest_period(d / l) as i64;
                (j, [k(ri.x - rj.x), k(ri.y - rj.y)])
            })
            .collect()
    };
    out.sort_unstable();
    out
}

/// The same set by brute force: every other sphere at every image
/// within two periods of the nearest whose reference is within
/// `1 + skin` of i's.
fn every_neighbour(nb: &Neighbours, i: usize) -> Vec<(u32, [i64; 2])> {
    let l = nb.bbox.length();
    let ri = nb.reference(i);
    let mut out = Vec::new();
    for j in (0..nb.len()).filter(|&j| j != i) {
        let rj = nb.reference(j);
        let near = |d: f64| (d / l).round() as i64;
        let (kx, ky) = (near(ri.x - rj.x), near(ri.y - rj.y));
        for sx in kx - 2..=kx + 2 {
            for sy in ky - 2..=ky + 2 {
                let d = ri - rj - Vec3::new(l * sx as f64, l * sy as f64, 0.0);
                if d.norm_squared() <= (1.0 + nb.skin + SEARCH_MARGIN).powi(2) {
                    out.push((j as u32, [sx, sy]));
                }
            }
        }
    }
    out.sort_unstable();
    out
}

/// The records hold exactly the lists their definition gives, after
/// building and after many refreshes (which remove and add entries in
/// both directions and grow the records), in a box where entries carry
/// their shifts and a neighbour is listed at two images, and in one
/// where they do not; unwrapped positions several periods out included.
#[test]
fn the_records_hold_every_neighbour_within_the_skin_and_no_other() {
    use rand::{RngExt, SeedableRng};
    // L = 9.9: a box where a query's distance test across the boundary
    // can differ in its last bit between the two directions.
    for (l, skin, n) in [
        (3.0, 0.8, 60),
        (8.0, SKIN, 400),
        (8.0, 1.2, 300),
        (9.9, SKIN, 600),
    ] {
        let bbox = packing_core::PeriodicBox::new(l).unwrap();
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(l as u64);
        let height = n as f64 / (l * l);
        let mut pos: Vec<Vec3> = (0..n)
            .map(|_| {
                // Unwrapped: up to three periods out either way.
                let k = |r: &mut rand_xoshiro::Xoshiro256PlusPlus| {
                    l * (r.random_range(-3..=3) as f64) + r.random::<f64>() * l
                };
                let (x, y) = (k(&mut rng), k(&mut rng));
                Vec3::new(x, y, 0.5 + rng.random::<f64>() * height)
            })
            .collect();
        let mut nb = Neighbours::build(bbox, &pos, &[], skin);
        assert_eq!(nb.wide, Neighbours::narrow(l, skin));
        let stride = nb.stride;
        for step in 0..3000 {
            let i = rng.random_range(0..n);
            // Crowd the bed's bottom so that lists outgrow their records.
            let u = Vec3::new(
                pos[i].x + rng.random::<f64>() - 0.5,
                pos[i].y + rng.random::<f64>() - 0.5,
                0.5 + (pos[i].z - 0.5) * 0.8,
            );
            pos[i] = u;
            nb.refresh(i, u);
            if step % 500 == 0 || step == 2999 {
                for (k, p) in pos.iter().enumerate() {
                    let r = nb.reference(k);
                    let q = Neighbours::reference_at(p);
                    assert!(
                        [r.x, r.y, r.z].map(f64::to_bits) == [q.x, q.y, q.z].map(f64::to_bits),
                        "L {l}, sphere {k}: reference {r:?} for {p:?}"
                    );
                    let mine = listed(&nb, k);
                    assert_eq!(mine, every_neighbour(&nb, k), "L {l}, sphere {k}");
                    // Symmetric: k on each neighbour's list at the
                    // opposite shift.
                    for &(j, [sx, sy]) in &mine {
                        assert!(
                            listed(&nb, j as usize).contains(&(k as u32, [-sx, -sy])),
                            "L {l}: {j} on {k}'s list, not {k} on {j}'s"
                        );
                    }
                }
                if nb.wide && l < 3.5 {
                    let twice = (0..n).any(|k| {
                        let m = listed(&nb, k);
                        m.windows(2).any(|w| w[0].0 == w[1].0)
                    });
                    assert!(twice, "L {l}: no neighbour listed at two images");
                }
            }
        }
        assert!(nb.stride > stride, "L {l}: the records never grew");
    }
}

#[test]
fn a_box_is_narrow_where_a_list_could_reach_half_of_it() {
    assert!(!Neighbours::narrow(8.0, SKIN));
    assert!(Neighbours::narrow(8.0, skin_for(0.5)));
    assert!(Neighbours::narrow(5.0, skin_for(0.2)));
    assert!(Neighbours::narrow(3.0, SKIN));
    assert!(!Neighbours::narrow(3.3, SKIN));
}
