//! Tests of `grid`.

use super::*;

/// Every pair within `r` found by the grid, against all pairs with the
/// minimum image, including across the periodic boundary.
#[test]
fn grid_matches_brute_force_across_boundary() {
    for &l in &[3.0, 3.7, 8.0] {
        let bbox = PeriodicBox::new(l).unwrap();
        // A deterministic scatter that puts many points near the edges.
        let mut pos = Vec::new();
        let mut next = crate::test_util::lcg(12345);
        for _ in 0..300 {
            let edge = |u: f64| {
                if u < 0.5 {
                    u * 0.2
                } else {
                    l - (1.0 - u) * 0.2
                }
            };
            let x = if next() < 0.5 {
                edge(next())
            } else {
                next() * l
            };
            let y = if next() < 0.5 {
                edge(next())
            } else {
                next() * l
            };
            pos.push(Vec3::new(
                x.min(l * (1.0 - 1e-16)),
                y.min(l * (1.0 - 1e-16)),
                next() * 6.0,
            ));
        }
        let grid = CellGrid::from_positions(bbox, 1.0, &pos);
        let r = 1.0;
        for i in 0..pos.len() {
            let mut got: Vec<(u32, i64)> = Vec::new();
            grid.for_each_within(pos[i], r, |j, q, d| {
                if j as usize != i {
                    assert!((d - (q - pos[i]).norm()).abs() < 1e-12);
                    got.push((j, (d * 1e9) as i64));
                }
            });
            got.sort();
            let mut want: Vec<(u32, i64)> = (0..pos.len())
                .filter(|&j| j != i)
                .filter_map(|j| {
                    let d = bbox.separation(&pos[i], &pos[j]).norm();
                    (d <= r).then_some((j as u32, (d * 1e9) as i64))
                })
                .collect();
            want.sort();
            assert_eq!(got, want, "L = {l}, sphere {i} at {:?}", pos[i]);
        }
    }
}

/// Crowded (overlapping) input in one cell is still found, moved and
/// removed correctly, also across a re-layout to more layers.
#[test]
fn crowded_cells_stay_consistent() {
    let bbox = PeriodicBox::new(3.0).unwrap();
    let mut pos: Vec<Vec3> = (0..10)
        .map(|k| Vec3::new(0.5 + 0.01 * k as f64, 0.5, 0.5))
        .collect();
    let mut g = CellGrid::from_positions(bbox, 1.0, &pos);
    let count = |g: &CellGrid, c: Vec3| {
        let mut v = Vec::new();
        g.for_each_within(c, 0.3, |j, _, _| v.push(j));
        v.sort();
        v
    };
    assert_eq!(count(&g, pos[0]), (0..10).collect::<Vec<_>>());
    g.remove(1);
    g.remove(8);
    pos[3] = Vec3::new(0.52, 0.5, 40.5); // forces a re-layout to more layers
    g.update(3, &pos[3]);
    assert_eq!(
        count(&g, Vec3::new(0.5, 0.5, 0.5)),
        vec![0, 2, 4, 5, 6, 7, 9]
    );
    assert_eq!(count(&g, pos[3]), vec![3]);
    pos[5].z = 0.55;
    g.update(5, &pos[5]);
    let mut z5 = 0.0;
    g.for_each_within(pos[5], 0.01, |j, q, _| {
        if j == 5 {
            z5 = q.z
        }
    });
    assert_eq!(z5, 0.55, "the grid's copy follows the update");
}

/// A long random sequence of inserts, moves (within a cell, across cells,
/// to new layers) and removals, with a third of the spheres crowded into
/// one column so that it outgrows its room: after every step each query
/// finds exactly the spheres a brute-force search over the live ones does.
#[test]
fn random_edits_match_brute_force() {
    let l = 4.0;
    let bbox = PeriodicBox::new(l).unwrap();
    let mut next = crate::test_util::lcg(99);
    let n = 90;
    let mut live: Vec<Option<Vec3>> = vec![None; n];
    let mut g = CellGrid::new(bbox, 1.0);
    for step in 0..3000 {
        let i = (next() * n as f64) as usize;
        let crowded = i.is_multiple_of(3);
        let z = next() * if step > 1500 { 30.0 } else { 6.0 };
        let p = if crowded {
            Vec3::new(1.2 + 0.5 * next(), 2.1 + 0.5 * next(), z)
        } else {
            Vec3::new(next() * l, next() * l, z)
        };
        match (live[i], next() < 0.2) {
            (Some(_), true) => {
                g.remove(i as u32);
                live[i] = None;
            }
            (Some(q), false) if next() < 0.3 => {
                // A small move, usually within the same cell.
                let r = Vec3::new(q.x, q.y, (q.z + 0.01).min(29.9));
                g.update(i as u32, &r);
                live[i] = Some(r);
            }
            (Some(_), false) => {
                g.update(i as u32, &p);
                live[i] = Some(p);
            }
            (None, _) => {
                g.insert(i as u32, &p, 0.5);
                live[i] = Some(p);
            }
        }
        let c = Vec3::new(next() * l, next() * l, next() * 8.0);
        let r = 1.3;
        let mut got: Vec<u32> = Vec::new();
        g.for_each_within(c, r, |j, q, d| {
            assert!((d - (q - c).norm()).abs() < 1e-12);
            got.push(j);
        });
        got.sort();
        let want: Vec<u32> = (0..n)
            .filter(|&j| live[j].is_some_and(|q| bbox.separation(&c, &q).norm() <= r))
            .map(|j| j as u32)
            .collect();
        assert_eq!(got, want, "step {step}, query at {c:?}");
    }
}

#[test]
fn update_and_remove_keep_the_grid_consistent() {
    let bbox = PeriodicBox::new(4.0).unwrap();
    let mut pos = vec![Vec3::new(0.5, 0.5, 0.5), Vec3::new(3.9, 3.9, 0.5)];
    let mut g = CellGrid::from_positions(bbox, 1.0, &pos);
    let mut found = Vec::new();
    g.for_each_within(pos[0], 1.0, |j, _, _| found.push(j));
    found.sort();
    assert_eq!(found, vec![0, 1], "image across the corner");
    pos[1] = Vec3::new(2.0, 2.0, 5.5);
    g.update(1, &pos[1]);
    found.clear();
    g.for_each_within(pos[0], 1.0, |j, _, _| found.push(j));
    assert_eq!(found, vec![0]);
    g.remove(0);
    found.clear();
    g.for_each_within(pos[0], 1.0, |j, _, _| found.push(j));
    assert!(found.is_empty());
    assert!(g.top_near(2.0, 2.0, 0.1) >= 5.5);
}
