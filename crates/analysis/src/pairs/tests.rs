//! Tests of `pairs`.

use super::*;
use packing_core::geometry::Vec3;
use packing_core::test_util::lcg;
use packing_core::{PeriodicBox, Support};

/// The contact peaks are read from the bin that ends at 1, [1 - bin, 1),
/// whose centre is 1 - bin / 2, for the default bin and coarser ones.
#[test]
fn contact_peaks_read_the_bin_that_ends_at_one() {
    for bin in [PairParams::default().bin, 0.1, 0.25] {
        let params = PairParams {
            bin,
            ..PairParams::default()
        };
        let n = (3.0 / bin).round() as usize;
        let centres: Vec<f64> = (0..n).map(|k| (k as f64 + 0.5) * bin).collect();
        let d = PairDistributions {
            params,
            r: centres.clone(),
            h: centres.clone(),
            z: centres.clone(),
            g: centres.iter().map(|c| 10.0 * c).collect(),
            frames: 1,
        };
        let (h, g) = d.contact_peaks();
        assert!((h - (1.0 - 0.5 * bin)).abs() < 1e-12, "bin {bin}: h at {h}");
        assert!(
            (g - 10.0 * (1.0 - 0.5 * bin)).abs() < 1e-11,
            "bin {bin}: g at {g}"
        );
    }
}

/// The column loop makes the calls of the loop over every pair, in
/// the same order with the same bins: random centres in boxes of 3 to
/// 31 (one column a side to 31, reaches wider and narrower than the
/// box), with points on the cell edges and at the slab's height
/// bounds.
#[test]
fn the_column_loop_makes_the_calls_of_the_loop_over_every_pair() {
    let mut u = lcg(11);
    for (l, n, bin, nr, nz) in [
        (3.0, 60, 0.1, 15, 30),
        (8.0, 900, 0.02, 200, 250),
        (12.5, 700, 0.1, 30, 50),
        (31.0, 1500, 0.02, 500, 250),
    ] {
        let mut pk = Packing::new(PeriodicBox::new(l).unwrap());
        for k in 0..n {
            let mut at = Vec3::new(l * u(), l * u(), 6.0 * u());
            if k % 7 == 0 {
                // On a column's edge, and half a diameter above another.
                at.x = (at.x.floor()).min(l - 1.0);
                at.z = pk.pos.last().map_or(at.z, |r| r.z + 0.5);
            }
            pk.push(at, Support::None);
        }
        let slab = Slab { lo: 1.0, hi: 5.0 };
        let bins = PairBins { bin, nr, nz };
        let calls = [(); 2].map(|_| std::cell::RefCell::new(Vec::new()));
        for_each_bulk_pair(
            &pk,
            &slab,
            bins,
            |i| calls[0].borrow_mut().push((i, usize::MAX, None, None)),
            |i, j, b| calls[0].borrow_mut().push((i, j, b.slab, b.cylinder)),
        );
        every_bulk_pair(
            &pk,
            &slab,
            bins,
            |i| calls[1].borrow_mut().push((i, usize::MAX, None, None)),
            |i, j, b| calls[1].borrow_mut().push((i, j, b.slab, b.cylinder)),
        );
        let [fast, all] = calls.map(|c| c.into_inner());
        assert!(all.len() > 2 * n, "L = {l}: too few pairs to test");
        assert!(fast == all, "L = {l}: the loops differ");
    }
}

/// The merged totals are the per-sphere counts of a binary search in
/// the sorted heights, added up: random heights, and heights on a grid
/// of the bin (thresholds that fall on heights).
#[test]
fn the_expectations_totals_are_the_per_sphere_counts() {
    let mut u = lcg(5);
    for grid in [false, true] {
        let l = 5.0;
        let mut pk = Packing::new(PeriodicBox::new(l).unwrap());
        for _ in 0..800 {
            let z = if grid {
                0.5 + (400.0 * u()).floor() * 0.02
            } else {
                0.5 + 8.0 * u()
            };
            pk.push(Vec3::new(l * u(), l * u(), z), Support::None);
        }
        let slab = Slab { lo: 2.0, hi: 6.5 };
        let (bin, nz) = (0.02, 250);
        let mut zs: Vec<f64> = pk.pos.iter().map(|q| q.z).collect();
        zs.sort_by(f64::total_cmp);
        let lt = |x: f64| zs.partition_point(|&z| z < x) as u64;
        let le = |x: f64| zs.partition_point(|&z| z <= x) as u64;
        let (mut window, mut at_height) = (0u64, vec![0u64; nz]);
        for r in pk.pos.iter().filter(|r| slab.contains(r.z)) {
            window += lt(r.z + 0.5) - lt(r.z - 0.5) - 1;
            for (k, n) in at_height.iter_mut().enumerate() {
                let (a, b) = (k as f64 * bin, (k + 1) as f64 * bin);
                *n += lt(r.z + b) - lt(r.z + a) + le(r.z - a) - le(r.z - b);
                if k == 0 {
                    *n -= 2;
                }
            }
        }
        assert!(window > 0 && at_height.iter().all(|&n| n > 0));
        assert_eq!(
            ideal_totals(&pk, &slab, bin, nz),
            (window, at_height),
            "grid {grid}"
        );
    }
}

/// Uncorrelated points: h and g are 1 within the noise, at every
/// separation, across the periodic boundary.
#[test]
fn random_points_give_one() {
    let l = 8.0;
    let mut u = lcg(3);
    let mut pk = Packing::new(PeriodicBox::new(l).unwrap());
    for _ in 0..6000 {
        pk.push(Vec3::new(l * u(), l * u(), 30.0 * u()), Support::None);
    }
    let mut pass = Pairs::new(PairParams {
        bin: 0.25,
        z_max: 4.0,
        margin: 5.0,
        ..PairParams::default()
    });
    pass.accumulate(&pk).unwrap();
    let d = pass.finish();
    for (r, h) in d.r.iter().zip(&d.h).filter(|(r, _)| **r > 0.5) {
        assert!((h - 1.0).abs() < 0.08, "h({r}) = {h}");
    }
    for (z, g) in d.z.iter().zip(&d.g) {
        assert!((g - 1.0).abs() < 0.12, "g({z}) = {g}");
    }
}

/// A simple cubic lattice: in-plane neighbours only at 1, sqrt 2, 2, ...;
/// along a column only at whole separations.
#[test]
fn simple_cubic_peaks_where_the_lattice_has_neighbours() {
    let l = 6.0;
    let mut pk = Packing::new(PeriodicBox::new(l).unwrap());
    for iz in 0..16 {
        for iy in 0..6 {
            for ix in 0..6 {
                pk.push(
                    Vec3::new(ix as f64 + 0.5, iy as f64 + 0.5, iz as f64 + 0.5),
                    Support::None,
                );
            }
        }
    }
    let mut pass = Pairs::new(PairParams {
        bin: 0.05,
        z_max: 3.0,
        margin: 5.0,
        ..PairParams::default()
    });
    pass.accumulate(&pk).unwrap();
    let d = pass.finish();
    let at = |xs: &[f64], ys: &[f64], x: f64| {
        ys[xs.iter().position(|&c| (c - x).abs() < 0.026).unwrap()]
    };
    assert!(
        at(&d.r, &d.h, 1.025) > 10.0 && at(&d.r, &d.h, 1.425) > 5.0,
        "peaks at 1 and sqrt 2"
    );
    assert_eq!(at(&d.r, &d.h, 0.725), 0.0);
    assert_eq!(at(&d.r, &d.h, 1.225), 0.0);
    // Along z every layer holds 36 spheres but the column only 2 at +/- 1:
    // g = 2 / (72 pi / 4 / 36) = 1.27 in the contact bin.
    let g1 = at(&d.z, &d.g, 1.025);
    assert!((g1 - 8.0 / (2.0 * PI)).abs() < 1e-9, "g(1) = {g1}");
    assert!((at(&d.z, &d.g, 2.025) - g1).abs() < 1e-9);
    assert_eq!(at(&d.z, &d.g, 0.525), 0.0);
    assert_eq!(at(&d.z, &d.g, 1.525), 0.0);
}

/// Merging per-frame passes gives what one pass over both frames gives,
/// up to the order of the floating-point sums (the runner always merges
/// per-frame passes in frame order, so its bits do not depend on the
/// thread count).
#[test]
fn merge_equals_one_pass_over_both_frames() {
    let l = 6.0;
    let mut u = lcg(9);
    let frame = |u: &mut dyn FnMut() -> f64| {
        let mut pk = Packing::new(PeriodicBox::new(l).unwrap());
        for _ in 0..800 {
            pk.push(Vec3::new(l * u(), l * u(), 20.0 * u()), Support::None);
        }
        pk
    };
    let (a, b) = (frame(&mut u), frame(&mut u));
    let params = PairParams::default();
    let mut one = Pairs::new(params);
    one.accumulate(&a).unwrap();
    one.accumulate(&b).unwrap();
    let mut first = Pairs::new(params);
    first.accumulate(&a).unwrap();
    let mut second = Pairs::new(params);
    second.accumulate(&b).unwrap();
    first.merge(second);
    let (m, o) = (first.finish(), one.finish());
    assert_eq!((m.r.len(), m.z.len(), m.frames), (o.r.len(), o.z.len(), 2));
    for (x, y) in m.h.iter().chain(&m.g).zip(o.h.iter().chain(&o.g)) {
        assert!((x - y).abs() <= 1e-12 * y.abs().max(1.0), "{x} vs {y}");
    }
}
