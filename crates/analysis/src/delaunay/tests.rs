//! Tests of `delaunay`.

use super::*;

use packing_core::test_util::lcg;

fn volume(p: &[[f64; 3]], t: [u32; 4]) -> f64 {
    let [a, b, c, d] = t.map(|i| p[i as usize]);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let w = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
    (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
        + u[2] * (v[0] * w[1] - v[1] * w[0]))
        .abs()
        / 6.0
}

/// Every tetrahedron positive, neighbours symmetric and sharing a face,
/// and no point strictly inside any circumsphere (brute force, exact).
fn check(p: &[[f64; 3]], tr: &Triangulation) {
    for (t, &v) in tr.tets.iter().enumerate() {
        let o = orient3d(
            c3(&p[v[0] as usize]),
            c3(&p[v[1] as usize]),
            c3(&p[v[2] as usize]),
            c3(&p[v[3] as usize]),
        );
        assert!(o > 0.0, "tet {t} {v:?} not positive: {o}");
        for (k, &n) in tr.neighbours[t].iter().enumerate() {
            if n == NONE {
                continue;
            }
            let back = tr.neighbours[n as usize]
                .iter()
                .position(|&m| m as usize == t);
            assert!(back.is_some(), "tet {t} -> {n} not symmetric");
            let shared = v
                .iter()
                .enumerate()
                .filter(|&(s, w)| s != k && tr.tets[n as usize].contains(w))
                .count();
            assert_eq!(shared, 3, "tets {t} and {n} do not share a face");
        }
        for (q, pq) in p.iter().enumerate() {
            if v.contains(&(q as u32)) {
                continue;
            }
            let s = insphere(
                c3(&p[v[0] as usize]),
                c3(&p[v[1] as usize]),
                c3(&p[v[2] as usize]),
                c3(&p[v[3] as usize]),
                c3(pq),
            );
            assert!(
                s <= 0.0,
                "point {q} inside the circumsphere of tet {t} {v:?}"
            );
        }
    }
}

#[test]
fn random_points_give_an_empty_sphere_triangulation() {
    let mut r = lcg(3);
    let p: Vec<[f64; 3]> = (0..400)
        .map(|_| [r() * 4.0, r() * 4.0, r() * 4.0])
        .collect();
    let tr = triangulate(&p).unwrap();
    check(&p, &tr);
    // Random points: about 6.5 tetrahedra per point in the bulk, fewer
    // with the hull.
    assert!(
        tr.tets.len() > 4 * p.len() && tr.tets.len() < 7 * p.len(),
        "{}",
        tr.tets.len()
    );
}

/// A simple cubic lattice: every cube's eight corners are cospherical,
/// the worst degenerate case. The triangulation must still fill the
/// hull exactly with positive tetrahedra that all share a cube's sphere.
#[test]
fn simple_cubic_lattice_is_triangulated_without_flat_tetrahedra() {
    let n = 5;
    let mut p = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                p.push([i as f64, j as f64, k as f64]);
            }
        }
    }
    let tr = triangulate(&p).unwrap();
    check(&p, &tr);
    let total: f64 = tr.tets.iter().map(|&t| volume(&p, t)).sum();
    let side = (n - 1) as f64;
    assert!((total - side.powi(3)).abs() < 1e-9, "volume {total}");
    for &t in &tr.tets {
        let [a, b, c, d] = t.map(|i| p[i as usize]);
        let (_, r) = circumsphere(a, b, c, d);
        assert!((r - 3f64.sqrt() / 2.0).abs() < 1e-12, "radius {r}");
    }
}

/// Nearly cospherical input: the simple cubic lattice jittered by
/// 1e-13, where every floating-point filter fails and the exact
/// arithmetic decides. Still a valid empty-sphere triangulation that
/// fills the hull.
#[test]
fn a_jittered_lattice_is_decided_exactly() {
    let mut r = lcg(5);
    let n = 5;
    let mut p = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                p.push([i as f64, j as f64, k as f64].map(|c| c + 1e-13 * (r() - 0.5)));
            }
        }
    }
    let tr = triangulate(&p).unwrap();
    check(&p, &tr);
    let total: f64 = tr.tets.iter().map(|&t| volume(&p, t)).sum();
    assert!((total - 64.0).abs() < 1e-9, "volume {total}");
}

#[test]
fn bad_input_is_an_error() {
    assert_eq!(triangulate(&[[0.0; 3]; 3]), Err(DelaunayError::Flat));
    let flat: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, (i * i) as f64, 0.0]).collect();
    assert_eq!(triangulate(&flat), Err(DelaunayError::Flat));
    let mut p = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    p.push([1.0, 0.0, 0.0]);
    assert_eq!(
        triangulate(&p),
        Err(DelaunayError::Duplicate {
            first: 1,
            second: 4
        })
    );
    p[4] = [f64::NAN, 0.0, 0.0];
    assert_eq!(triangulate(&p), Err(DelaunayError::NonFinite { index: 4 }));
}

#[test]
fn circumsphere_of_a_regular_tetrahedron() {
    let s = 1.0 / 2f64.sqrt();
    let (c, r) = circumsphere(
        [1.0, 0.0, -s],
        [-1.0, 0.0, -s],
        [0.0, 1.0, s],
        [0.0, -1.0, s],
    );
    assert!(c.iter().all(|x| x.abs() < 1e-15));
    assert!((r - (1.5f64).sqrt()).abs() < 1e-15);
}
