//! Stability and the downhill direction of one sphere, from the unit normals
//! of its contacts (docs/model.md section 2).
//!
//! Gravity is `g = -e_z` per unit weight. A direction `d` is *allowed* when it
//! does not push into any contact: `d . n_i >= 0` for every contact normal
//! `n_i` (normal = from the other centre towards this one). The sphere moves
//! along the steepest allowed descent: the projection of `g` onto the cone of
//! allowed directions. That projection lies on a face of the cone spanned by
//! at most two active contacts, so it is the largest of the candidate
//! projections (free, one contact kept, two kept) that is itself allowed:
//! for a candidate `P_F g` the distance to `g` is `sqrt(1 - |P_F g|^2)`.
//!
//! A sphere is *stable* when no allowed direction goes down or sideways,
//! which is the case exactly when `e_z` lies strictly inside the cone spanned
//! by the normals. If the projection is zero but `e_z` lies on the cone's
//! boundary (a sphere on an apex, on the symmetric saddle of two spheres, on
//! an edge of its support triangle, or on three supports whose horizontal
//! projections are collinear) there is a horizontal allowed direction: the
//! equilibrium is unstable and the sphere rolls off along it.

use crate::geometry::Vec3;
use crate::tolerance::{
    DEGENERATE_PAIR, DIRECTION_TOL, GRAZE_TOL, REACTION_TOL, SAME_ESCAPE, TANGENT_TOL, TIE_RATE,
};

/// The contacts a motion keeps, as indices into the normals slice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Face {
    /// No contact kept: free fall.
    Free,
    /// Rolling on one contact.
    One(usize),
    /// Rolling on two contacts.
    Two(usize, usize),
}

/// The steepest allowed descent: the face it keeps and the unit direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Descent {
    /// The contacts kept during the motion.
    pub face: Face,
    /// Unit direction of the motion at the current position.
    pub dir: Vec3,
    /// Rate of descent, `-dir_z` times the unprojected length: `|P g|`.
    pub rate: f64,
}

/// Whether both reactions of a sphere held by two contacts are positive:
/// `e_z = la n_a + lb n_b + (tangential part)` with `la, lb > REACTION_TOL`.
fn pair_reactions_positive(na: &Vec3, nb: &Vec3) -> bool {
    let c = na.dot(nb);
    let den = 1.0 - c * c;
    let la = (na.z - c * nb.z) / den;
    let lb = (nb.z - c * na.z) / den;
    la > REACTION_TOL && lb > REACTION_TOL
}

#[inline]
fn allowed(d: &Vec3, normals: &[Vec3], skip: &[usize]) -> bool {
    normals
        .iter()
        .enumerate()
        .all(|(i, n)| skip.contains(&i) || d.dot(n) >= -DIRECTION_TOL)
}

/// Whether a roll on the sphere contact `a` alone along the unit direction
/// `d` is allowed by every other contact, the sphere contacts being the
/// first `spheres` normals. Outside the tangent band the first order decides,
/// as for every face. Inside it, a sphere contact k whose normal makes an
/// obtuse angle with `n_a` is curved away from: along the great circle about
/// a the squared distance to k changes by 2 sigma_k e t + c t^2 (arc length
/// t, e = d . n_k), with c = 1 - (sigma_k / sigma_a) n_k . n_a >= 1 whatever
/// the radii, so the roll dips into k by at most sigma_k e^2 / 2, under
/// sigma_k [`GRAZE_TOL`] / 2 when e^2 <= `GRAZE_TOL`. Such a roll is the way
/// down of a sphere at the point where the reaction of k vanishes, where the
/// first order says "into k" by round-off (2.8e-11 in the stored case of
/// tests/issue_rescue_rolls_into_a_support.rs). Walls are judged to first
/// order: a slide has no curvature to leave them by.
#[inline]
fn single_allowed(d: &Vec3, normals: &[Vec3], spheres: usize, a: usize) -> bool {
    normals.iter().enumerate().all(|(k, n)| {
        if k == a {
            return true;
        }
        let e = d.dot(n);
        e >= -DIRECTION_TOL
            || (a < spheres && k < spheres && e * e <= GRAZE_TOL && n.dot(&normals[a]) <= 0.0)
    })
}

/// Whether a roll on contacts `a` and `b` along the unit direction `d` is
/// allowed by every other contact k. Clear of the tangent band
/// (|d . n_k| >= [`TANGENT_TOL`]) the first order decides, as for the other
/// faces. Inside it the circle's second order does: with s = n_a + n_b, the
/// squared distance to k's centre changes by 2 e t + c t^2 along the arc
/// length t, e = d . n_k and c = 1 - 2 s . n_k / |s|^2 (the circle's
/// curvature vector is -2 s / |s|^2). If c <= 0 the roll curves into k and
/// would re-enter it within the window where it is taken for a contact
/// being left: not allowed. If c > 0 it curves away, and is allowed unless
/// it dips into k (e < 0) by more than [`GRAZE_TOL`] (the dip is e^2 / 2c).
#[inline]
fn pair_allowed(d: &Vec3, normals: &[Vec3], a: usize, b: usize) -> bool {
    let s = normals[a] + normals[b];
    normals.iter().enumerate().all(|(k, n)| {
        if k == a || k == b {
            return true;
        }
        let e = d.dot(n);
        if e.abs() >= TANGENT_TOL {
            return e > 0.0;
        }
        let c = 1.0 - 2.0 * s.dot(n) / s.norm_squared();
        if c > 0.0 {
            e >= -DIRECTION_TOL || e * e <= 2.0 * GRAZE_TOL * c
        } else {
            // Curving in: re-entry after an arc of 2 e / |c|, blocked when that
            // falls inside the window (later re-entries are found as events).
            2.0 * e >= -c * TANGENT_TOL
        }
    })
}

/// The vertical acceleration of the roll on contacts `a` and `b` at unit
/// speed: the z component of the circle's curvature vector, -2 s / |s|^2
/// with s = n_a + n_b. Of two rolls tied in rate (the same direction: a
/// tangent third contact), the one with the lower value descends faster.
#[inline]
fn pair_fall(normals: &[Vec3], a: usize, b: usize) -> f64 {
    let s = normals[a] + normals[b];
    -2.0 * s.z / s.norm_squared()
}

/// The steepest allowed descent, or `None` when gravity is balanced to first
/// order (the projection of `g` onto the allowed cone is shorter than
/// [`REACTION_TOL`]).
pub fn steepest_descent(normals: &[Vec3]) -> Option<Descent> {
    // The same search, compiled for each of the usual contact counts: with
    // the count known the loops unroll, and their exits cost no mispredicted
    // branches (a settle calls this after every event).
    match normals.len() {
        1 => descent_among(
            <&[Vec3; 1]>::try_from(normals).expect("one normal"),
            0,
            &[],
            false,
        ),
        2 => descent_among(
            <&[Vec3; 2]>::try_from(normals).expect("two normals"),
            0,
            &[],
            false,
        ),
        3 => descent_among(
            <&[Vec3; 3]>::try_from(normals).expect("three normals"),
            0,
            &[],
            false,
        ),
        _ => descent_among(normals, 0, &[], false),
    }
}

/// The steepest allowed descent that keeps none of the faces `excluded`,
/// among the rolls that real contacts can make: a roll on two contacts
/// counts only when both reactions are positive (a roll whose higher
/// contact would have to pull is the roll on the lower one, and leads
/// nowhere if that one is blocked). [`steepest_descent`] takes the fastest
/// allowed roll and leaves reactions to the path, which ends where the
/// reaction vanishes; the two agree but at the boundary between two faces,
/// where the path of the face chosen ends where it starts. The kernel's
/// rescue for a sphere caught there excludes the faces that led nowhere
/// and asks this for the next way down; and a sphere for which this finds
/// none (and no horizontal escape) is stable ([`is_stable`]).
pub fn physical_descent(normals: &[Vec3], spheres: usize, excluded: &[Face]) -> Option<Descent> {
    descent_among(normals, spheres, excluded, true)
}

/// The search of [`steepest_descent`] and, with `physical`, of
/// [`physical_descent`] (whose first `spheres` normals are sphere
/// contacts, the rest walls).
#[inline(always)]
fn descent_among(
    normals: &[Vec3],
    spheres: usize,
    excluded: &[Face],
    physical: bool,
) -> Option<Descent> {
    let g = Vec3::new(0.0, 0.0, -1.0);
    if allowed(&g, normals, &[]) && !excluded.contains(&Face::Free) {
        return Some(Descent {
            face: Face::Free,
            dir: g,
            rate: 1.0,
        });
    }
    let mut best: Option<Descent> = None;
    for (a, na) in normals.iter().enumerate() {
        // Keeping a contact only helps when gravity pushes into it.
        if na.z <= 0.0 {
            continue;
        }
        let d = g + na * na.z;
        let face = Face::One(a);
        let rate = d.norm();
        if rate <= REACTION_TOL || best.is_some_and(|b| b.rate >= rate) || excluded.contains(&face)
        {
            continue;
        }
        let dir = d / rate;
        // The physical reading takes the roll on a at the vanishing of a
        // tangent contact's reaction (see single_allowed).
        let ok = if physical {
            single_allowed(&dir, normals, spheres, a)
        } else {
            allowed(&dir, normals, &[a])
        };
        if ok {
            best = Some(Descent { face, dir, rate });
        }
    }
    for a in 0..normals.len() {
        for b in a + 1..normals.len() {
            let t = normals[a].cross(&normals[b]);
            let tn = t.norm();
            // Nearly parallel or antiparallel normals (a sphere squeezed
            // between two opposite contacts): the circle of the pair shrinks
            // to a point and there is no roll on both.
            if tn <= DEGENERATE_PAIR || excluded.contains(&Face::Two(a, b)) {
                continue;
            }
            let t = t / tn;
            let d = t * t.dot(&g);
            let rate = d.norm();
            if rate <= REACTION_TOL {
                continue;
            }
            // Keeping two contacts never descends faster than keeping one of
            // them, so a two-contact face beats a one-contact face only where
            // that one is not allowed, or where the two tie (the sphere is exactly
            // where a reaction vanishes or a contact is grazed): then the
            // second order decides, through the sign of both reactions.
            let dir = d / rate;
            // Two rolls on pairs that go the same way to within the tangent
            // band (a third contact is tangent to both) tie whatever their
            // rates, which then differ by round-off's near-tangency alone;
            // the one that descends faster at second order is taken. (Rates
            // differ by less than directions do, which spares the norm.)
            if let Some(bst) = best {
                let same_way = matches!(bst.face, Face::Two(..))
                    && (bst.rate - rate).abs() <= TANGENT_TOL
                    && (bst.dir - dir).norm() <= TANGENT_TOL;
                let better = rate > bst.rate + TIE_RATE && !same_way;
                let tie = (bst.rate - rate).abs() <= TIE_RATE || same_way;
                let prefer = tie
                    && match bst.face {
                        Face::One(_) => pair_reactions_positive(&normals[a], &normals[b]),
                        Face::Two(x, y) => pair_fall(normals, a, b) < pair_fall(normals, x, y),
                        Face::Free => false,
                    };
                if !(better || prefer) {
                    continue;
                }
            }
            // See physical_descent.
            let pulls = physical && !pair_reactions_positive(&normals[a], &normals[b]);
            if !pulls && pair_allowed(&dir, normals, a, b) {
                best = Some(Descent {
                    face: Face::Two(a, b),
                    dir,
                    rate,
                });
            }
        }
    }
    best
}

/// Horizontal unit directions along which a first-order equilibrium can be
/// left without pushing into any contact (second-order descent), merged when
/// closer than [`SAME_ESCAPE`]. Empty when the sphere is strictly stable. When no
/// contact constrains a horizontal move (a sphere exactly on an apex) the
/// answer is `[Vec3::zeros()]`: every horizontal direction is free.
pub fn horizontal_escapes(normals: &[Vec3]) -> Vec<Vec3> {
    let mut out = Vec::new();
    horizontal_escapes_into(normals, &mut out);
    out
}

/// [`horizontal_escapes`] into a caller's buffer (cleared first), without
/// allocating once the buffer has grown.
pub fn horizontal_escapes_into(normals: &[Vec3], out: &mut Vec<Vec3>) {
    out.clear();
    let mut constrained = false;
    for n in normals {
        let h = Vec3::new(n.x, n.y, 0.0);
        if h.norm() <= DIRECTION_TOL {
            continue;
        }
        constrained = true;
        let u = h.normalize();
        for cand in [Vec3::new(-u.y, u.x, 0.0), Vec3::new(u.y, -u.x, 0.0)] {
            // Every normal takes part in the test: one whose horizontal part
            // is shorter than DIRECTION_TOL passes it anyway (|cand| = 1).
            let ok = normals
                .iter()
                .all(|k| cand.dot(&Vec3::new(k.x, k.y, 0.0)) >= -DIRECTION_TOL);
            if ok && !out.iter().any(|o| (o - cand).norm() < SAME_ESCAPE) {
                out.push(cand);
            }
        }
    }
    if !constrained {
        out.push(Vec3::zeros());
    }
}

/// Whether a sphere with these contact normals (its sphere contacts' first,
/// `spheres` of them, then its walls') is stable (docs/model.md section 2):
/// touching the base, or `e_z` strictly inside the cone of the normals.
pub fn is_stable(normals: &[Vec3], spheres: usize, on_base: bool) -> bool {
    on_base
        || clearly_stable_triple(normals)
        || (physical_descent(normals, spheres, &[]).is_none()
            && horizontal_escapes(normals).is_empty())
}

/// The reactions `lambda` with `lambda_a n_a + lambda_b n_b + lambda_c n_c =
/// e_z` (weight balanced by three contacts), or `None` for coplanar normals.
pub fn reactions(na: &Vec3, nb: &Vec3, nc: &Vec3) -> Option<[f64; 3]> {
    let det = na.dot(&nb.cross(nc));
    if det.abs() <= REACTION_TOL {
        return None;
    }
    let ez = Vec3::z();
    Some([
        ez.dot(&nb.cross(nc)) / det,
        na.dot(&ez.cross(nc)) / det,
        na.dot(&nb.cross(&ez)) / det,
    ])
}

/// The smallest `|det N|` of three normals for [`clearly_stable_triple`].
/// With [`SHORTCUT_MIN_REACTION`], where the shortcut applies: not a
/// tolerance of the physics, since inside these bounds the general tests
/// are proved to give the same answer, so they decide only how often the
/// search is skipped. Smaller bounds would break the proof; larger ones
/// would take the shortcut less often.
const SHORTCUT_MIN_DET: f64 = 0.01;

/// The smallest reaction for [`clearly_stable_triple`] (see
/// [`SHORTCUT_MIN_DET`]).
const SHORTCUT_MIN_REACTION: f64 = 1e-6;

/// Whether three contact normals hold a sphere so clearly that
/// [`steepest_descent`] returns `None`, [`horizontal_escapes`] is empty and
/// [`support_triple`] is `[0, 1, 2]`: a shortcut for the common case of a
/// sphere coming to rest on three, with the same answer.
///
/// Conditions: `|det N| >= 0.01` (`SHORTCUT_MIN_DET`; N has the normals as
/// rows) and every reaction `lambda_k >= 1e-6` (`SHORTCUT_MIN_REACTION`) in
/// `e_z = sum lambda_k n_k`. Proof that the
/// general tests agree: each `|lambda_k| <= 1 / |det N| <= 100` (a cofactor
/// of unit rows is at most 1), so `Lambda = sum lambda_k <= 300`.
/// - A descent direction `d` (unit, `d_z = -rate`) that is allowed has every
///   `d . n_k >= -t`, `t` = [`DIRECTION_TOL`], so `-rate = d . e_z >= -Lambda
///   t = -3e-10`, below [`REACTION_TOL`]: no face with a larger rate is
///   allowed, and free fall (`n_k,z <= t` for all k) would give `1 <= Lambda
///   t`. So `steepest_descent` finds nothing.
/// - A horizontal unit `h` with every `h . n_k >= -t` has `0 = h . e_z =
///   sum lambda_k h . n_k`, so each `h . n_j <= Lambda t / lambda_j <= 3e-4`;
///   then `|N h| <= 3e-4 sqrt 3` and `1 = |h| <= |N^-1| |N h| <= (3 /
///   |det N|) 5.2e-4 < 0.16`, a contradiction: no escape exists.
/// - `support_triple` of three normals is `[0, 1, 2]` whenever their
///   reactions are at least `-REACTION_TOL`.
pub fn clearly_stable_triple(normals: &[Vec3]) -> bool {
    let [na, nb, nc] = normals else {
        return false;
    };
    let (bc, ca, ab) = (nb.cross(nc), nc.cross(na), na.cross(nb));
    let det = na.dot(&bc);
    if det.abs() < SHORTCUT_MIN_DET {
        return false;
    }
    // lambda_k = (e_z . cofactor_k) / det.
    let lo = SHORTCUT_MIN_REACTION * det.abs();
    [bc.z, ca.z, ab.z].iter().all(|&c| c * det.signum() >= lo)
}

/// The support triple of a stable sphere: among the triples of contacts whose
/// cone holds `e_z`, the one whose smallest reaction is largest (the first in
/// index order on ties). This is the documented rule for spheres touching
/// more than three others.
pub fn support_triple(normals: &[Vec3]) -> Option<[usize; 3]> {
    let mut best: Option<([usize; 3], f64)> = None;
    let m = normals.len();
    for a in 0..m {
        for b in a + 1..m {
            for c in b + 1..m {
                if let Some(l) = reactions(&normals[a], &normals[b], &normals[c]) {
                    let lo = l[0].min(l[1]).min(l[2]);
                    if lo >= -REACTION_TOL && best.is_none_or(|(_, v)| lo > v) {
                        best = Some(([a, b, c], lo));
                    }
                }
            }
        }
    }
    best.map(|(t, _)| t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(x: f64, y: f64, z: f64) -> Vec3 {
        Vec3::new(x, y, z).normalize()
    }

    #[test]
    fn no_contact_falls() {
        let d = steepest_descent(&[]).unwrap();
        assert_eq!(d.face, Face::Free);
    }

    #[test]
    fn one_lower_contact_rolls_away_from_it() {
        let n = unit(1.0, 0.0, 1.0);
        let d = steepest_descent(&[n]).unwrap();
        assert_eq!(d.face, Face::One(0));
        assert!(d.dir.x > 0.0 && d.dir.z < 0.0 && d.dir.dot(&n).abs() < 1e-15);
    }

    #[test]
    fn contact_above_the_equator_is_left() {
        let d = steepest_descent(&[unit(1.0, 0.0, -0.2)]).unwrap();
        assert_eq!(d.face, Face::Free);
    }

    #[test]
    fn tripod_is_stable_and_apex_is_not() {
        let s = (8.0f64 / 9.0).sqrt();
        let tri = [
            unit(s, 0.0, 1.0 / 3.0),
            unit(-s / 2.0, s * 3f64.sqrt() / 2.0, 1.0 / 3.0),
            unit(-s / 2.0, -s * 3f64.sqrt() / 2.0, 1.0 / 3.0),
        ];
        assert!(is_stable(&tri, tri.len(), false));
        assert_eq!(support_triple(&tri), Some([0, 1, 2]));
        let apex = [Vec3::z()];
        assert!(steepest_descent(&apex).is_none());
        assert_eq!(horizontal_escapes(&apex), vec![Vec3::zeros()]);
        assert!(!is_stable(&apex, apex.len(), false));
    }

    #[test]
    fn saddle_and_edge_are_unstable() {
        let saddle = [unit(0.6, 0.0, 0.8), unit(-0.6, 0.0, 0.8)];
        assert!(steepest_descent(&saddle).is_none());
        let e = horizontal_escapes(&saddle);
        assert_eq!(e.len(), 2, "{e:?}");
        assert!(
            e.iter()
                .all(|d| d.x.abs() < 1e-15 && (d.y.abs() - 1.0).abs() < 1e-15)
        );
        // Third contact on the -y side (its normal points to +y): the only
        // escape is away from it.
        let edge = [saddle[0], saddle[1], unit(0.0, 0.7, 0.7)];
        assert!(steepest_descent(&edge).is_none());
        let e = horizontal_escapes(&edge);
        assert_eq!(e.len(), 1, "{e:?}");
        assert!(e[0].y > 0.99);
        assert!(!is_stable(&edge, edge.len(), false));
    }

    /// The shortcut agrees with the general tests on random triples,
    /// weighted towards the margins (one reaction near zero, nearly
    /// coplanar normals), and it does fire on ordinary resting triples.
    #[test]
    fn clearly_stable_triple_agrees_with_the_general_tests() {
        let mut uniform = crate::test_util::lcg(7);
        let mut next = || uniform() * 2.0 - 1.0;
        let mut fired = 0;
        for trial in 0..200_000 {
            let mut n: Vec<Vec3> = (0..3)
                .map(|_| unit(next(), next(), next().abs() + 0.05))
                .collect();
            if trial % 3 == 1 {
                // Put e_z near the plane of two normals: a reaction near 0.
                let w = n[0] + n[1] * (0.5 + 0.5 * next());
                n[2] = unit(-w.x + 1e-5 * next(), -w.y + 1e-5 * next(), w.z.abs());
            } else if trial % 3 == 2 {
                // Nearly coplanar normals.
                n[2] = (n[0] * 0.6 + n[1] * 0.4 + Vec3::new(next(), next(), next()) * 0.004)
                    .normalize();
            }
            if clearly_stable_triple(&n) {
                fired += 1;
                assert!(steepest_descent(&n).is_none(), "{n:?}");
                assert!(horizontal_escapes(&n).is_empty(), "{n:?}");
                assert_eq!(support_triple(&n), Some([0, 1, 2]), "{n:?}");
            }
        }
        assert!(fired > 10_000, "the shortcut fired {fired} times");
    }

    #[test]
    fn four_in_a_square_is_stable() {
        let c = 0.5f64.sqrt();
        let sq = [
            unit(c, 0.0, c),
            unit(-c, 0.0, c),
            unit(0.0, c, c),
            unit(0.0, -c, c),
        ];
        assert!(is_stable(&sq, sq.len(), false));
        assert!(support_triple(&sq).is_some());
    }
}
