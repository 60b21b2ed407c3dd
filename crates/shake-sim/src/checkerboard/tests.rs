//! Tests of `checkerboard`.

use super::board::*;
use super::*;
use crate::dilate::Dilation;
use crate::phase::Phase;
use crate::rng::cycle_stream;
use crate::{DepositParams, deposit};
use packing_core::geometry::Vec3;
use std::sync::atomic::Ordering::Relaxed;

fn dilated(n: usize, box_length: f64, eps: f64) -> Bed {
    let p = deposit(
        &DepositParams {
            n,
            box_length,
            seed: 7,
        },
        |_| {},
    )
    .unwrap();
    let mut bed = Bed::new(p);
    Dilation { eps, lateral: true }
        .apply(&mut bed, &mut cycle_stream(7, 1))
        .unwrap();
    bed
}

/// Every sphere once, in the column and layer of its position, the
/// layers in order, and a domain's list of spheres pointing at them.
fn check_layout(board: &Board, n_spheres: usize) {
    let mut seen = vec![false; n_spheres];
    for col in 0..board.n * board.n {
        let base = col * board.col_cap;
        for cz in 0..board.nz {
            let (a, b) = (board.layer_start(col, cz), board.layer_start(col, cz + 1));
            assert!(
                a <= b && b <= board.col_cap,
                "column {col} layer {cz}: {a}..{b}"
            );
            for s in base + a..base + b {
                let r = board.get(s);
                let at = board.column(r.y) * board.n + board.column(r.x);
                assert_eq!((at, board.layer_of(r.z)), (col, cz), "slot {s} at {r:?}");
                let i = board.id[s].load(Relaxed) as usize;
                assert!(!seen[i], "sphere {i} twice");
                seen[i] = true;
            }
        }
    }
    assert!(seen.iter().all(|&s| s), "a sphere is missing");
}

/// The board's overlap test against every sphere's nearest image, at
/// points near the spheres, in a box of three cells a side (27 slots a
/// cell, a neighbour column on both sides the same across the edge),
/// the paper's and one whose cells are just over a diameter.
#[test]
fn the_board_finds_the_overlaps_a_brute_force_finds() {
    for (n, l) in [(150, 4.0), (1300, 8.0), (2500, 12.01)] {
        let bed = dilated(n, l, 0.5);
        let board = Board::new(&bed).unwrap();
        check_layout(&board, n);
        let pos = &bed.packing.pos;
        let mut rng = crate::rng::stream(3, 3);
        let (mut hits, mut misses) = (0, 0);
        for q in 0..board.n * board.n * board.col_cap {
            let (col, k) = (q / board.col_cap, q % board.col_cap);
            if k >= board.layer_start(col, board.nz) {
                continue;
            }
            for _ in 0..4 {
                let step = Vec3::new(
                    rng.random::<f64>() * 2.0 - 1.0,
                    rng.random::<f64>() * 2.0 - 1.0,
                    rng.random::<f64>() * 2.0 - 1.0,
                ) * 0.35;
                let r = board.get(q) + step;
                let (x, y) = (board.wrap(r.x).0, board.wrap(r.y).0);
                let r = Vec3::new(x, y, r.z.max(0.5));
                let me = board.id[q].load(Relaxed) as usize;
                let brute = (0..n).any(|j| {
                    j != me && bed.packing.bbox.separation(&r, &pos[j]).norm_squared() < 1.0
                });
                let (xs, ys) = (
                    board.axis(board.column(x), x),
                    board.axis(board.column(y), y),
                );
                assert_eq!(
                    board.overlaps(q, &r, &xs, &ys).is_some(),
                    brute,
                    "L = {l}: sphere {me} at {r:?}"
                );
                if brute { hits += 1 } else { misses += 1 }
            }
        }
        assert!(
            hits > 50 && misses > 50,
            "L = {l}: {hits} overlaps, {misses} free"
        );
    }
}

/// Long steps move spheres across layers, columns and the box's edge
/// every few trials: the board's layout holds after every domain, and
/// what it writes back has no overlap.
#[test]
fn the_board_keeps_its_layout_through_long_steps() {
    for (n, l) in [(600, 6.0), (2000, 16.5)] {
        let mut bed = dilated(n, l, 0.5);
        let board = Board::new(&bed).unwrap();
        let m = domains_per_side(l);
        let edges: Vec<usize> = (0..=m).map(|j| j * board.n / m).collect();
        let mut accepted = 0;
        for batch in 0..6u64 {
            let shift = [
                (batch as usize * 5) % board.n,
                (batch as usize * 3) % board.n,
            ];
            for k in 0..m * m {
                let (jx, jy) = (k % m, k / m);
                let dom = Domain {
                    x0: (edges[jx] + shift[0]) % board.n,
                    wx: edges[jx + 1] - edges[jx],
                    y0: (edges[jy] + shift[1]) % board.n,
                    wy: edges[jy + 1] - edges[jy],
                };
                accepted +=
                    board.run_domain(&dom, 0.25, 2, &mut crate::rng::stream(batch, k as u64));
                check_layout(&board, n);
            }
        }
        assert!(accepted > n as u64 / 2, "L = {l}: {accepted} accepted");
        let before: Vec<Vec3> = (0..n).map(|i| bed.packing.unwrapped(i)).collect();
        board.write_back(&mut bed);
        let check = packing_core::check::check_overlaps(&bed.packing);
        assert!(
            check.overlaps.is_empty(),
            "L = {l}: {:?}",
            &check.overlaps[..1]
        );
        // The images follow the crossings: no sphere jumps by a period
        // (12 trials a sphere on average, 48 bounding any: a bound below
        // L = 16.5, where a crossing counted the wrong way shows).
        for (i, b) in before.iter().enumerate() {
            let u = bed.packing.unwrapped(i);
            assert!((u.x - b.x).abs() < 0.25 * 12.0 * 4.0 && (u.y - b.y).abs() < 0.25 * 12.0 * 4.0);
        }
    }
}

/// The hints change no decision: domains run with their hints, and
/// the same domains on a board that never tests them, from the same
/// streams, leave the same bits, while the hints rejected many trials.
/// (Seen to fail with the check that a hint's slot holds a sphere
/// removed: a slot past its column's end keeps a stale copy of a sphere
/// that has moved.)
#[test]
fn hints_change_no_decision() {
    let bed = dilated(1300, 8.0, 0.5);
    let with = Board::new(&bed).unwrap();
    let without = Board {
        hints: false,
        ..Board::new(&bed).unwrap()
    };
    let m = domains_per_side(8.0);
    let edges: Vec<usize> = (0..=m).map(|j| j * with.n / m).collect();
    for batch in 0..8u64 {
        for k in 0..m * m {
            let (jx, jy) = (k % m, k / m);
            let dom = Domain {
                x0: (edges[jx] + batch as usize) % with.n,
                wx: edges[jx + 1] - edges[jx],
                y0: (edges[jy] + 2 * batch as usize) % with.n,
                wy: edges[jy + 1] - edges[jy],
            };
            let a = with.run_domain(&dom, 0.05, 3, &mut crate::rng::stream(batch, k as u64));
            let b = without.run_domain(&dom, 0.05, 3, &mut crate::rng::stream(batch, k as u64));
            assert_eq!(a, b, "batch {batch}, domain {k}: accepted");
        }
    }
    let hits = with.hint_hits.load(Relaxed);
    assert!(hits > 1000, "the hints rejected {hits} trials");
    assert_eq!(without.hint_hits.load(Relaxed), 0);
    for s in 0..with.pos.len() {
        assert_eq!(with.get(s), without.get(s), "slot {s}");
        assert_eq!(
            with.id[s].load(Relaxed),
            without.id[s].load(Relaxed),
            "slot {s}"
        );
    }
}

#[test]
fn a_column_holds_every_sphere_that_fits_and_an_overfull_one_is_refused() {
    // k^2 prisms a slab, k = 2 for sides near a diameter: slabs of
    // sqrt(0.999^2 - 1/2) = 0.7054 for a = 1.
    assert_eq!(column_capacity(1.0, 30.0), 4 * 43);
    assert_eq!(column_capacity(1.0, 0.0), 4);
    // Wider columns, thinner slabs; at 4/3 (L = 4) k = 3 is fewer.
    assert!(column_capacity(8.0 / 7.0, 30.0) > column_capacity(1.0, 30.0));
    assert_eq!(column_capacity(4.0 / 3.0, 0.0), 9);
    let mut bed = dilated(1300, 8.0, 0.5);
    let cap = Board::new(&bed).unwrap().col_cap;
    let top = bed.packing.max_height();
    for i in 0..=cap {
        let z = 0.5 + (top - 0.5) * i as f64 / cap as f64;
        bed.packing.pos[i] = Vec3::new(3.0, 3.0, z);
    }
    assert!(
        matches!(Board::new(&bed), Err(CycleError::Crowded { capacity, .. }) if capacity == cap)
    );
}
