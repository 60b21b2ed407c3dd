//! Putting a resting centre at its contact distances from its three
//! supports (the last step of a settle that comes to rest).

use crate::geometry::Vec3;
use crate::tolerance::CONTACT_TOL;

/// Newton's stop in [`project_onto`]: residuals of the distance equations at
/// the round-off of a unit distance (a few ulps of 1), which further steps
/// cannot reduce near the origin. Far from it the doubles are too coarse to
/// meet it (2.8e-14 apart from 128 on), and the iteration stops instead at
/// the first step that does not lower the residual. A stopping rule of the iteration, not a tolerance of the
/// physics: whether the projection is taken is decided by [`CONTACT_TOL`].
const NEWTON_RESIDUAL: f64 = 1e-15;

/// Puts a resting centre at distance exactly 1 from its three supports
/// (Newton steps on the three distance equations; the corrections are at
/// round-off level, so two or three steps reach the fixed point). Rolling
/// segments need no such step: each path is built on its kept contacts, so
/// it starts at distance exactly 1 from them. Only the supports are used,
/// never a contact that is being left, which could pull the centre off them.
///
/// When the supports are nearly coplanar the step amplifies their residuals
/// (contacts are found within [`CONTACT_TOL`]): 4e-11 once became a move of
/// 3e-8, into a fourth contact. A step longer than `CONTACT_TOL` is
/// therefore not taken; the centre stays where the kernel found it, within
/// the tolerance of its supports, and a move that short cannot push it into
/// anything by more than that.
pub(super) fn project_onto(p: &mut Vec3, c: [Vec3; 3], sigma: [f64; 3]) {
    let start = *p;
    let residual = |q: Vec3| {
        let w = c.map(|ck| q - ck);
        let d = w.map(|wk| wk.norm());
        (
            w,
            d,
            nalgebra::Vector3::new(d[0] - sigma[0], d[1] - sigma[1], d[2] - sigma[2]),
        )
    };
    // The iterate with the smallest residual so far, the start first: a
    // step is kept only where it strictly lowers the residual, so that a
    // centre projected again moves only to a point of lower residual (in
    // practice it stays where it is, to the bit), and repeated projections
    // end. Far from the
    // origin the grid of doubles is coarser than NEWTON_RESIDUAL (spacing
    // 2.8e-14 from 128 on), no point meets it, and on a nearly flat tripod
    // a step from one grid point near the solution to another is 1e-11
    // long: taking the last step anyway made the passes reading move such
    // a sphere back and forth by more than MOVE_TOL for ever (1e6 spheres,
    // L = 222, docs/scale.md).
    let mut best = start;
    let (mut w, mut d, mut r) = residual(start);
    let mut best_r = r.amax();
    for _ in 0..4 {
        if best_r < NEWTON_RESIDUAL {
            break;
        }
        let j = nalgebra::Matrix3::from_rows(&[
            (w[0] / d[0]).transpose(),
            (w[1] / d[1]).transpose(),
            (w[2] / d[2]).transpose(),
        ]);
        let Some(inv) = j.try_inverse() else { break };
        let q = best - inv * r;
        (w, d, r) = residual(q);
        if r.amax() >= best_r {
            break;
        }
        (best, best_r) = (q, r.amax());
    }
    if (best - start).norm() <= CONTACT_TOL {
        *p = best;
    }
}

/// One of a resting sphere's three supports, as [`project_onto_mixed`]
/// takes them: a sphere (its centre and the pair's contact distance) or a
/// wall (its unit normal and the offset of the plane the centre must lie
/// on: the wall's offset plus the sphere's radius).
#[derive(Debug, Clone, Copy)]
pub(super) enum Constraint {
    Sphere(Vec3, f64),
    Plane(Vec3, f64),
}

/// [`project_onto`] with walls among the supports: the same Newton steps,
/// acceptance and bound, on the distance equations of the spheres and the
/// plane equations of the walls. Kept apart so that beds without walls keep
/// the arithmetic (and bits) of `project_onto`.
pub(super) fn project_onto_mixed(p: &mut Vec3, c: [Constraint; 3]) {
    let start = *p;
    let residual = |q: Vec3| {
        let mut rows = [Vec3::zeros(); 3];
        let mut r = nalgebra::Vector3::zeros();
        for (k, ck) in c.iter().enumerate() {
            match *ck {
                Constraint::Sphere(centre, sigma) => {
                    let w = q - centre;
                    let d = w.norm();
                    rows[k] = w / d;
                    r[k] = d - sigma;
                }
                Constraint::Plane(n, h) => {
                    rows[k] = n;
                    r[k] = n.dot(&q) - h;
                }
            }
        }
        (rows, r)
    };
    let mut best = start;
    let (mut rows, mut r) = residual(start);
    let mut best_r = r.amax();
    for _ in 0..4 {
        if best_r < NEWTON_RESIDUAL {
            break;
        }
        let j = nalgebra::Matrix3::from_rows(&[
            rows[0].transpose(),
            rows[1].transpose(),
            rows[2].transpose(),
        ]);
        let Some(inv) = j.try_inverse() else { break };
        let q = best - inv * r;
        (rows, r) = residual(q);
        if r.amax() >= best_r {
            break;
        }
        (best, best_r) = (q, r.amax());
    }
    if (best - start).norm() <= CONTACT_TOL {
        *p = best;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A well-conditioned tripod: the centre is put at distance 1 from all
    /// three to round-off. A nearly flat one (normals coplanar to 1e-4) with
    /// residuals of 4e-11: the Newton step would be some 1e-7 long and is not
    /// taken, so the centre moves by no more than the contact tolerance.
    #[test]
    fn projection_is_exact_on_a_tripod_and_bounded_on_a_flat_one() {
        let s = (8.0f64 / 9.0).sqrt();
        let tri = [
            Vec3::new(s, 0.0, 1.0 / 3.0),
            Vec3::new(-s / 2.0, s * 3f64.sqrt() / 2.0, 1.0 / 3.0),
            Vec3::new(-s / 2.0, -s * 3f64.sqrt() / 2.0, 1.0 / 3.0),
        ];
        let mut p = Vec3::new(3e-11, -2e-11, 1e-11);
        let c = tri.map(|n| Vec3::zeros() - n);
        project_onto(&mut p, c, [1.0; 3]);
        for ck in c {
            assert!(((p - ck).norm() - 1.0).abs() < 1e-15);
        }
        // Normals in the plane z = 0.99 x to within 1e-4, residuals 4e-11.
        let flat = [
            Vec3::new(0.5, 0.0, 0.495).normalize(),
            Vec3::new(-0.5, 0.5, -0.495 + 1e-4).normalize(),
            Vec3::new(-0.5, -0.5, -0.495).normalize(),
        ];
        let c = [
            Vec3::zeros() - flat[0] * (1.0 + 4e-11),
            Vec3::zeros() - flat[1],
            Vec3::zeros() - flat[2] * (1.0 - 4e-11),
        ];
        let mut p = Vec3::zeros();
        project_onto(&mut p, c, [1.0; 3]);
        assert!(p.norm() <= CONTACT_TOL, "moved by {}", p.norm());
    }

    /// Far from the origin (x = 200.3, where doubles are 2.8e-14 apart, so
    /// no point has residuals below NEWTON_RESIDUAL) on a nearly flat
    /// tripod (normals coplanar to 1e-3), projecting a projected centre
    /// again leaves it where it is, to the bit, for every start tried. The
    /// code before this test took the last Newton step even when it did not
    /// lower the residual: the centre hopped between grid points by up to
    /// 1e-11, above MOVE_TOL, and the passes reading of a 1e6-sphere bed
    /// (L = 222) never ended.
    #[test]
    fn projecting_far_from_the_origin_is_idempotent_on_a_flat_tripod() {
        let flat = [
            Vec3::new(0.8, 0.0, -0.6e-3).normalize(),
            Vec3::new(-0.4, 0.7, -0.1e-3).normalize(),
            Vec3::new(-0.4, -0.7, -1.6e-3).normalize(),
        ];
        let mut hops = 0;
        for k in 0..200 {
            let centre = Vec3::new(200.3 + 0.01 * k as f64, 150.7 - 0.003 * k as f64, 5.2);
            let c = flat.map(|n| centre - n);
            let t = k as f64 * 0.37;
            let mut p = centre + Vec3::new(t.sin(), t.cos(), (2.0 * t).sin()) * 3e-14;
            project_onto(&mut p, c, [1.0; 3]);
            for ck in c {
                assert!(((p - ck).norm() - 1.0).abs() < 1e-12);
            }
            let mut q = p;
            for _ in 0..5 {
                project_onto(&mut q, c, [1.0; 3]);
                if q != p {
                    hops += 1;
                }
            }
        }
        assert_eq!(hops, 0, "projected centres that moved when projected again");
    }
}
