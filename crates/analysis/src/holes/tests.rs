//! Tests of `holes`.

use super::*;
use packing_core::{PeriodicBox, Support};

/// A lattice of touching spheres (nearest-neighbour distance 1) filling
/// an integer-periodic box in x and y, `layers` layers high from z = 0.5.
fn packing_of(l: f64, pts: Vec<Vec3>) -> Packing {
    let mut p = Packing::new(PeriodicBox::new(l).unwrap());
    for r in pts {
        p.push(r, Support::None);
    }
    p
}

/// FCC with (001) layers: conventional cube a = sqrt 2, `k` cells
/// across. Returns the packing and the slab of the middle cells.
fn fcc(k: usize, layers: usize) -> Packing {
    let a = 2f64.sqrt();
    let mut pts = Vec::new();
    for iz in 0..layers {
        for ix in 0..k {
            for iy in 0..k {
                for (bx, by, bz) in [
                    (0.0, 0.0, 0.0),
                    (0.5, 0.5, 0.0),
                    (0.5, 0.0, 0.5),
                    (0.0, 0.5, 0.5),
                ] {
                    // Shifted off the box edges so that no hole centre
                    // falls on x = 0 or y = 0 (up to rounding).
                    pts.push(Vec3::new(
                        0.1 + (ix as f64 + bx) * a,
                        0.13 + (iy as f64 + by) * a,
                        0.5 + (iz as f64 + bz) * a,
                    ));
                }
            }
        }
    }
    packing_of(k as f64 * a, pts)
}

/// HCP: triangular layers of touching spheres, ABAB stacked sqrt(2/3)
/// apart, `n` x `n` spheres a layer.
fn hcp_layers(n: usize, layers: usize) -> Vec<Vec3> {
    let h = (2.0f64 / 3.0).sqrt();
    let s3 = 3f64.sqrt();
    let mut pts = Vec::new();
    for iz in 0..layers {
        let shift = if iz % 2 == 0 {
            (0.0, 0.0)
        } else {
            (0.5, s3 / 6.0)
        };
        for j in 0..n {
            for i in 0..n {
                let x = i as f64 + 0.5 * (j % 2) as f64 + shift.0;
                let y = j as f64 * s3 / 2.0 + shift.1;
                pts.push(Vec3::new(x, y, 0.5 + iz as f64 * h));
            }
        }
    }
    pts
}

fn counts(holes: &[Hole]) -> (usize, usize, usize) {
    let tet = sqrt6_4();
    let oct = (2f64.sqrt() - 1.0) / 2.0;
    let mut c = (0, 0, 0);
    for h in holes {
        if (h.radius - tet).abs() < 1e-9 {
            c.0 += 1;
        } else if (h.radius - oct).abs() < 1e-9 {
            c.1 += 1;
        } else {
            c.2 += 1;
        }
    }
    c
}

fn sqrt6_4() -> f64 {
    6f64.sqrt() / 4.0 - 0.5
}

#[test]
fn smallest_hole_constant() {
    assert!((SMALLEST_HOLE - sqrt6_4()).abs() < 1e-16);
}

/// FCC has two tetrahedral holes (radius sqrt6/4 - 1/2) and one
/// octahedral hole ((sqrt2 - 1)/2) per sphere; the octahedra are six
/// cospherical centres, so each must come out as one hole. Counted in
/// a slab of whole conventional cells: 4 spheres, 8 tetrahedral and 4
/// octahedral holes per cell.
#[test]
fn fcc_holes_have_the_two_radii_in_the_right_numbers() {
    let (k, layers) = (3, 6);
    let p = fcc(k, layers);
    let a = 2f64.sqrt();
    // Two whole cells in z, away from the base and the top; the bounds
    // avoid hole centres (at multiples of a/4 from 0.5).
    let slab = Slab {
        lo: 0.5 + 2.0 * a + 0.1,
        hi: 0.5 + 4.0 * a + 0.1,
    };
    let (holes, _, _) = holes_in(&p, slab, &HoleParams::default()).unwrap();
    let cells = k * k * 2;
    let (t, o, other) = counts(&holes);
    assert_eq!(
        (t, o, other),
        (8 * cells, 4 * cells, 0),
        "tetrahedral, octahedral, other"
    );
    for h in &holes {
        let expect = if h.tetrahedra == 1 { 1 } else { 4 };
        assert_eq!(h.tetrahedra, expect, "{h:?}");
        assert!(h.centre.x >= 0.0 && h.centre.x < p.bbox.length());
    }
    // A tetrahedral hole (0.112) and its octahedral neighbour (0.207)
    // are a sqrt(3) / 4 = 0.612 apart: they do not overlap, so every
    // hole of FCC is a cluster of its own.
    let f = HoleFrame {
        cycle: 0,
        slab,
        holes,
        tetrahedra: 0,
        image_band: 1.5,
    };
    assert!(f.cluster_sizes().iter().all(|&s| s == 1));
    assert!((f.smallest().unwrap() - sqrt6_4()).abs() < 1e-12);
}

/// HCP has the same holes as FCC, two tetrahedral and one octahedral per
/// sphere. A triangular layer is not periodic in a square box, so the
/// lattice is finite and its holes are counted in a central region far
/// from its hull.
#[test]
fn hcp_holes_have_the_two_radii_in_the_right_numbers() {
    let (n, layers) = (14, 8);
    let pts = hcp_layers(n, layers);
    let h = (2.0f64 / 3.0).sqrt();
    // Layers 3..5 (two A-B periods of holes between layer 2 and 6).
    let slab = Slab {
        lo: 0.5 + 2.0 * h + 1e-3,
        hi: 0.5 + 6.0 * h + 1e-3,
    };
    // Central region in x, y: whole periods of the lattice (1 in x,
    // sqrt 3 in y), bounds away from hole and sphere positions.
    let s3 = 3f64.sqrt();
    let (x0, y0) = (3.0 + 0.01, 2.0 * s3 + 0.01);
    let inside = |v: &Vec3| v.x >= x0 && v.x < x0 + 6.0 && v.y >= y0 && v.y < y0 + 3.0 * s3;
    let raw: Vec<[f64; 3]> = pts.iter().map(|v| [v.x, v.y, v.z]).collect();
    let keep = |c: &[f64; 3]| inside(&Vec3::new(c[0], c[1], c[2])) && slab.contains(c[2]);
    let (central, _, _) = holes_of_points(&raw, keep, CIRCUMCENTRE_TOL).unwrap();
    let spheres = pts
        .iter()
        .filter(|v| inside(v) && slab.contains(v.z))
        .count();
    let (t, o, other) = counts(&central);
    assert_eq!(other, 0, "radii other than the two lattice holes");
    assert_eq!(t, 2 * spheres, "tetrahedral holes per sphere");
    assert_eq!(o, spheres, "octahedral holes per sphere");
}

/// Simple cubic: each cube's eight centres are cospherical, one hole of
/// radius sqrt3/2 - 1/2 per cube, found across the periodic boundary.
#[test]
fn simple_cubic_has_one_hole_per_cube() {
    let (k, layers) = (4, 7);
    let mut pts = Vec::new();
    for iz in 0..layers {
        for ix in 0..k {
            for iy in 0..k {
                pts.push(Vec3::new(ix as f64, iy as f64, 0.5 + iz as f64));
            }
        }
    }
    let p = packing_of(k as f64, pts);
    let slab = Slab { lo: 2.5, hi: 5.5 };
    let (holes, _, _) = holes_in(&p, slab, &HoleParams::default()).unwrap();
    assert_eq!(holes.len(), k * k * 3, "one hole per cube");
    let r = 3f64.sqrt() / 2.0 - 0.5;
    for h in &holes {
        assert!((h.radius - r).abs() < 1e-12, "{h:?}");
        // Each cube is split into 5 or 6 tetrahedra.
        assert!((5..=6).contains(&h.tetrahedra), "{h:?}");
        let fx = h.centre.x - h.centre.x.floor();
        assert!((fx - 0.5).abs() < 1e-12, "{h:?}");
    }
    // Neighbouring cube holes are 1 apart with radii 0.366: they do not
    // overlap (0.732 < 1), so every hole is its own cluster.
    let f = HoleFrame {
        cycle: 0,
        slab,
        holes,
        tetrahedra: 0,
        image_band: 1.5,
    };
    assert_eq!(f.cluster_sizes(), vec![1; k * k * 3]);
}

/// Clusters across the periodic boundary: two chains of overlapping
/// holes placed by hand.
#[test]
fn clusters_join_across_the_boundary() {
    let p = packing_of(4.0, vec![]);
    let mk = |x: f64, y: f64, r: f64| Hole {
        centre: Vec3::new(x, y, 10.0),
        radius: r,
        tetrahedra: 1,
        cluster: 0,
    };
    let mut holes = vec![
        mk(0.1, 1.0, 0.2),
        mk(3.8, 1.0, 0.2),
        mk(2.0, 2.0, 0.3),
        mk(2.0, 2.5, 0.3),
        mk(2.0, 3.5, 0.1),
    ];
    label_clusters(&p, &mut holes);
    let c: Vec<u32> = holes.iter().map(|h| h.cluster).collect();
    assert_eq!(c, vec![0, 0, 1, 1, 2]);
}

/// The cell-grid path against all pairs, on many random holes in a box
/// wide enough for the grid (periodic boundary included), with a few
/// holes larger than the cells.
#[test]
fn cluster_grid_matches_all_pairs() {
    let p = packing_of(6.0, vec![]);
    let mut r = packing_core::test_util::lcg(7);
    let mut holes: Vec<Hole> = (0..400)
        .map(|_| Hole {
            centre: Vec3::new(6.0 * r(), 6.0 * r(), 3.0 + 4.0 * r()),
            // Mostly small, a few large ones (which the grid handles
            // separately).
            radius: if r() < 0.01 {
                0.4 + 0.3 * r()
            } else {
                0.05 + 0.25 * r()
            },
            tetrahedra: 1,
            cluster: 0,
        })
        .collect();
    // Large holes at the low edges, whose partners lie across the
    // boundary several cells away.
    for (x, y, z, r) in [
        (0.05, 3.0, 5.0, 0.65),
        (3.0, 0.05, 4.0, 0.6),
        (0.1, 0.1, 6.0, 0.7),
    ] {
        holes.push(Hole {
            centre: Vec3::new(x, y, z),
            radius: r,
            tetrahedra: 1,
            cluster: 0,
        });
    }
    label_clusters(&p, &mut holes);
    // Brute force: union over all overlapping pairs, labelled the same
    // way (clusters numbered in the order of their first hole).
    let mut sets = UnionFind::new(holes.len());
    for i in 0..holes.len() {
        for j in i + 1..holes.len() {
            let d = p.bbox.separation(&holes[i].centre, &holes[j].centre).norm();
            if d < holes[i].radius + holes[j].radius {
                sets.union(i as u32, j as u32);
            }
        }
    }
    let mut label = vec![NONE; holes.len()];
    let mut next = 0;
    let mut expect = Vec::new();
    for i in 0..holes.len() {
        let root = sets.find(i as u32) as usize;
        if label[root] == NONE {
            label[root] = next;
            next += 1;
        }
        expect.push(label[root]);
    }
    let got: Vec<u32> = holes.iter().map(|h| h.cluster).collect();
    assert_eq!(got, expect);
    assert!(
        next > 20 && next < 390,
        "a mix of joined and single holes: {next} clusters"
    );
}

/// A large hole joined to one only across the boundary, several cells
/// away (the cells are sized by the many tiny holes elsewhere).
#[test]
fn a_large_hole_reaches_across_the_boundary() {
    let p = packing_of(6.0, vec![]);
    let mk = |x: f64, y: f64, z: f64, r: f64| Hole {
        centre: Vec3::new(x, y, z),
        radius: r,
        tetrahedra: 1,
        cluster: 0,
    };
    let mut holes: Vec<Hole> = (0..300)
        .map(|k| mk(0.2 * (k % 30) as f64, 0.2 * (k / 30) as f64, 20.0, 0.05))
        .collect();
    holes.push(mk(0.05, 3.0, 5.0, 0.65));
    // Partners as small as the cells' holes: only the large hole's own
    // search can find them.
    holes.push(mk(5.4, 3.0, 5.0, 0.05));
    holes.push(mk(5.4, 3.0, 6.0, 0.05));
    label_clusters(&p, &mut holes);
    let c: Vec<u32> = holes[300..].iter().map(|h| h.cluster).collect();
    assert_eq!(c[0], c[1], "the pair 0.65 apart across x = 0 overlaps");
    assert_ne!(c[0], c[2], "the hole above it does not");
}

#[test]
fn slice_cuts_spheres_and_holes() {
    let p = packing_of(
        4.0,
        vec![Vec3::new(1.0, 3.9, 1.0), Vec3::new(2.0, 1.0, 1.0)],
    );
    let holes = [Hole {
        centre: Vec3::new(1.0, 0.1, 2.0),
        radius: 0.3,
        tetrahedra: 1,
        cluster: 0,
    }];
    let s = slice(&p, &holes, 0.0);
    assert_eq!(s.len(), 2);
    assert!(!s[0].hole && (s[0].radius - (0.25f64 - 0.01).sqrt()).abs() < 1e-12);
    assert!(s[1].hole && (s[1].radius - (0.09f64 - 0.01).sqrt()).abs() < 1e-12);
}
