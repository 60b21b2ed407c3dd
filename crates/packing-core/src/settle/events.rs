//! The event solvers: where each kind of segment ([`super::path`]) first
//! meets a sphere it does not keep, or ends by itself.
//!
//! Each solver collects the sphere images the segment could meet from the
//! grid (a ball around the arc travelled, or a vertical cylinder for a fall)
//! and leaves them in the scan's candidates, which therefore also hold every
//! contact at the position returned. Along an arc, the roots of a contact
//! equation `A cos + B sin = C` are found and compared as sines and cosines;
//! angles are used only on the rare arcs longer than [`SINES_ARC`].

use super::path::{Circle, Fall, Line, Meridian, first_root};
use super::scan::{Bands, Scan};
use crate::geometry::{UNIT_SIGMA, Vec3, contact_range};
use crate::tolerance::{ANGLE_WINDOW, SINES_ARC};
use std::f64::consts::PI;

impl Fall {
    /// The position at the fall's first event: the first sphere below whose
    /// ball (of the pair's contact distance) the vertical line enters, or
    /// the base. A separating contact can never be met again along a line.
    #[inline(always)]
    pub(super) fn first_event<const UNIT: bool>(&self, scan: &mut Scan<UNIT>) -> Vec3 {
        let p = self.start;
        let grid = scan.grid;
        let reach = scan.reach();
        let mut drop = self.natural_end();
        // Search the smallest band downward in slabs, from the highest
        // centre that can be met (none above the start, none above the
        // local column tops); stop once nothing lower can be met first.
        let mut top = p.z.min(grid.top_near(p.x, p.y, reach));
        let mut scanned = 0;
        let layer = grid.layer_height();
        loop {
            // Whole layers of cells, from the one holding top - 2 reach up;
            // the box's ends lie inside layers, so the next slab starts at
            // the layer below and no layer is read twice (its spheres would
            // be candidates, and contacts, twice).
            let floor = grid.layer_floor(top - 2.0 * reach);
            scan.collect_at(
                Bands::Smallest,
                p,
                0.0,
                true,
                Vec3::new(p.x - reach, p.y - reach, floor + 0.5 * layer),
                Vec3::new(p.x + reach, p.y + reach, top),
            );
            drop = drop.min(Self::first_drop(scan, &p, scanned));
            scanned = scan.cands.len();
            // Done once nothing lower can be met first, or the lowest layer
            // (which holds everything below it) has been read.
            if floor < p.z - drop - reach || floor <= 0.0 {
                break;
            }
            top = floor - 0.5 * layer;
        }
        // The larger bands hold few spheres: their whole column below the
        // start, once.
        if grid.levels() > 1 {
            scan.collect_at(
                Bands::Larger,
                p,
                0.0,
                true,
                Vec3::new(p.x - reach, p.y - reach, f64::NEG_INFINITY),
                Vec3::new(p.x + reach, p.y + reach, p.z),
            );
            drop = drop.min(Self::first_drop(scan, &p, scanned));
        }
        self.at(drop)
    }

    /// The shortest drop from `p` to a contact with the candidates from
    /// `from` on (infinite if none is below).
    #[inline(always)]
    fn first_drop<const UNIT: bool>(scan: &Scan<UNIT>, p: &Vec3, from: usize) -> f64 {
        let mut drop = f64::INFINITY;
        for (id, q, rq) in &scan.cands[from..] {
            let sigma = scan.sigma(*rq);
            let from_other = p - q;
            let horizontal2 = from_other.x * from_other.x + from_other.y * from_other.y;
            let sigma2 = sigma * sigma;
            if horizontal2 >= sigma2 || from_other.z < 0.0 || scan.is_contact(*id, q) {
                continue;
            }
            let drop_to_contact = (from_other.z - (sigma2 - horizontal2).sqrt()).max(0.0);
            drop = drop.min(drop_to_contact);
        }
        drop
    }
}

impl Line {
    /// The position at the slide's first event: the first sphere whose ball
    /// (of the pair's contact distance) the line enters, or its natural end
    /// (the base or a wall). Along a line a separating contact is never met
    /// again. The candidates are those near the whole segment, collected once.
    pub(super) fn first_event<const UNIT: bool>(&self, scan: &mut Scan<UNIT>) -> Vec3 {
        let p = self.start;
        let mut s_end = self.natural_end();
        if !s_end.is_finite() {
            // A horizontal slide: no descent, nothing to follow.
            return p;
        }
        let end = self.at(s_end);
        let reach = contact_range(scan.reach());
        let (lo, hi) = (p.inf(&end), p.sup(&end));
        let pad = Vec3::repeat(reach);
        scan.collect((p + end) * 0.5, 0.5 * s_end, false, lo - pad, hi + pad);
        for &(id, q, rq) in scan.cands.iter() {
            if scan.is_contact(id, &q) {
                continue;
            }
            let sigma = scan.sigma(rq);
            let w = p - q;
            let along = self.dir.dot(&w);
            if along >= 0.0 {
                continue;
            }
            // |w + s d|^2 = sigma^2, the entering root.
            let c = w.norm_squared() - sigma * sigma;
            let disc = along * along - c;
            if disc < 0.0 {
                continue;
            }
            let s = (-along - disc.sqrt()).max(0.0);
            s_end = s_end.min(s);
        }
        self.at(s_end)
    }
}

impl Meridian {
    /// The position at the meridian's first event, starting from `p`: the
    /// first sphere the arc meets, or the equator, where the contact is lost.
    #[inline(always)]
    pub(super) fn first_event<const UNIT: bool>(&self, scan: &mut Scan<UNIT>, p: &Vec3) -> Vec3 {
        let Meridian {
            centre: c,
            sigma: sa,
            base,
            out: h,
            sin0,
            cos0,
            ..
        } = *self;
        let sa = if UNIT { UNIT_SIGMA } else { sa };
        // The arc's end: the equator, or, rolling on a sphere smaller than
        // the moving one, the base (where c_z + sa cos t = the moving
        // sphere's radius), which comes first when the contact's centre is
        // below that radius. Unit spheres on unit spheres never meet the
        // base before the equator.
        let (sin_end, cos_end) = if !UNIT && base > c.z {
            let cos_base = ((base - c.z) / sa).min(cos0);
            (
                ((1.0 - cos_base) * (1.0 + cos_base)).max(0.0).sqrt(),
                cos_base,
            )
        } else {
            (1.0, 0.0)
        };
        // A wall met before that end ends the arc there.
        let (sin_end, cos_end) = match self.wall {
            Some(t) if t < sin_end.atan2(cos_end) => t.sin_cos(),
            _ => (sin_end, cos_end),
        };
        // The arc c + sa (sin(t) h + cos(t) e_z), t from theta0 to pi/2, lies
        // in the box spanned by its ends' coordinates (sin t runs over
        // [sin0, 1], cos t over [0, cos0]), and, being at most a half turn,
        // within half its chord of the chord's midpoint. A sphere it can
        // meet lies within its contact distance of both.
        let (x_start, x_end) = (c.x + h.x * (sin0 * sa), c.x + h.x * (sin_end * sa));
        let (y_start, y_end) = (c.y + h.y * (sin0 * sa), c.y + h.y * (sin_end * sa));
        let end = Vec3::new(x_end, y_end, c.z + cos_end * sa);
        let reach = contact_range(scan.reach());
        scan.collect(
            (p + end) * 0.5,
            0.5 * (end - p).norm(),
            false,
            Vec3::new(
                x_start.min(x_end) - reach,
                y_start.min(y_end) - reach,
                c.z - reach,
            ),
            Vec3::new(
                x_start.max(x_end) + reach,
                y_start.max(y_end) + reach,
                c.z + cos0 * sa + reach,
            ),
        );
        // The first event, as the sine and cosine of its angle t on the
        // meridian: the equator, where the contact is lost, unless a root
        // comes first. Roots are found and compared as sines and cosines (the
        // arc is less than a quarter turn, so two signs of sines place a root
        // inside it): no trigonometry.
        let (mut sin_event, mut cos_event) = (sin_end, cos_end);
        for &(id, q, rq) in scan.cands.iter() {
            let sq = scan.sigma(rq);
            let to_other = q - c;
            let dist2 = to_other.norm_squared();
            let apart = sa + sq;
            if dist2 >= apart * apart || scan.is_kept(&q) {
                continue;
            }
            // Contact where u . D = (|D|^2 + sa^2 - sq^2) / (2 sa), u = sin(t)
            // h + cos(t) e_z, i.e. where A sin t + B cos t = k; for equal
            // contact distances, |D|^2 / (2 sa) (for unit spheres the same
            // arithmetic as |D|^2 / 2).
            let (a, b) = (h.dot(&to_other), to_other.z);
            let k = if UNIT || sq == sa {
                0.5 * dist2 / sa
            } else {
                (dist2 + (sa - sq) * (sa + sq)) / (2.0 * sa)
            };
            // Cheap rejection: the largest value of A sin t + B cos t on the
            // arc still searched is at an end unless the peak t = atan2(A, B)
            // lies inside, after the start and before the end.
            let peak_inside = a * cos0 - b * sin0 >= 0.0 && b * sin_event - a * cos_event >= 0.0;
            if !peak_inside && a * sin0 + b * cos0 < k && a * sin_event + b * cos_event < k {
                continue;
            }
            let amplitude2 = a * a + b * b;
            if k * k > amplitude2 {
                continue;
            }
            // f = |D|^2 - 2 R cos(t - alpha) decreases through the root
            // t = alpha - beta, alpha = atan2(A, B), cos(beta) = k / R.
            let amplitude = amplitude2.sqrt();
            let (sin_alpha, cos_alpha) = (a / amplitude, b / amplitude);
            let cos_beta = (k / amplitude).min(1.0);
            let sin_beta = ((1.0 - cos_beta) * (1.0 + cos_beta)).max(0.0).sqrt();
            let (sin_root, cos_root) = (
                sin_alpha * cos_beta - cos_alpha * sin_beta,
                cos_alpha * cos_beta + sin_alpha * sin_beta,
            );
            // The root's angle after the start, delta = t - theta0.
            let sin_delta = sin_root * cos0 - cos_root * sin0;
            let cos_delta = cos_root * cos0 + sin_root * sin0;
            if cos_delta > 0.0 && sin_delta.abs() < ANGLE_WINDOW {
                if scan.is_contact(id, &q) {
                    // A contact touching at the start: this root is its own,
                    // and it is being left.
                    continue;
                }
                if sin_delta <= 0.0 {
                    // Round-off put the root just before the start: the
                    // sphere is met at once.
                    (sin_event, cos_event) = (sin0, cos0);
                    continue;
                }
            }
            // After the start and before the event so far.
            if sin_delta > 0.0 && sin_event * cos_root - cos_event * sin_root > 0.0 {
                (sin_event, cos_event) = (sin_root, cos_root);
            }
        }
        self.point(sin_event, cos_event)
    }
}

impl Circle {
    /// The position at the circle's first event, starting from `p`: the first
    /// sphere the arc meets, or its natural end (see
    /// [`Circle::natural_end`]).
    #[inline(always)]
    pub(super) fn first_event<const UNIT: bool>(&self, scan: &mut Scan<UNIT>, p: &Vec3) -> Vec3 {
        let Circle {
            centre: m,
            radius: rho,
            to_lowest: e1,
            across: e2,
            phi0,
            start: (cos_start, sin_start),
            sense: sigma,
            ..
        } = *self;
        let mut psi_event = self.natural_end() / rho;
        // The arc's ends in the (e1, e2) plane: for a cheap rejection of
        // candidates, and the far end for the query.
        let (mut sin_event, mut cos_event) = (phi0 + sigma * psi_event).sin_cos();
        let mut short_arc = psi_event <= PI;
        // Whether roots are compared by sines (below), and whether a sphere
        // is met before the natural end.
        let mut by_sines = psi_event <= SINES_ARC;
        let mut met = false;
        self.collect_candidates(scan, p, (cos_event, sin_event), short_arc);
        for &(id, q, rq) in scan.cands.iter() {
            if scan.is_kept(&q) {
                continue;
            }
            let sq = scan.sigma(rq);
            let to_other = q - m;
            let dist2 = to_other.norm_squared();
            let reach_of_circle = rho + sq;
            if dist2 >= reach_of_circle * reach_of_circle {
                continue;
            }
            // Contact where A cos(phi) + B sin(phi) = k.
            let (a, b) = (e1.dot(&to_other), e2.dot(&to_other));
            let amplitude2 = a * a + b * b;
            let k = (dist2 + rho * rho - sq * sq) / (2.0 * rho);
            if (k > 0.0 && k * k > amplitude2) || amplitude2 <= 0.0 {
                continue;
            }
            // Cheap rejection: on an arc shorter than a half turn the largest
            // value of A cos + B sin is at an end unless the peak direction
            // (A, B) lies between the ends. The far end moves back to each
            // earlier root found, so spheres that cannot be reached before the
            // best event so far are skipped without trigonometry.
            if short_arc {
                let peak_inside = sigma * (cos_start * b - sin_start * a) >= 0.0
                    && sigma * (a * sin_event - b * cos_event) >= 0.0;
                if !peak_inside
                    && a * cos_start + b * sin_start < k
                    && a * cos_event + b * sin_event < k
                {
                    continue;
                }
            }
            // f decreases (in psi) through phi_root = beta - sigma gamma,
            // beta = atan2(B, A), cos(gamma) = k / R; its cosine and sine come
            // from those ratios.
            let amplitude = amplitude2.sqrt();
            let (cos_beta, sin_beta) = (a / amplitude, b / amplitude);
            let cos_gamma = (k / amplitude).clamp(-1.0, 1.0);
            let sin_gamma = sigma * ((1.0 - cos_gamma) * (1.0 + cos_gamma)).max(0.0).sqrt();
            let (cos_root, sin_root) = (
                cos_beta * cos_gamma + sin_beta * sin_gamma,
                sin_beta * cos_gamma - cos_beta * sin_gamma,
            );
            if by_sines {
                // The root's angle after the start, psi = sigma (phi_root -
                // phi0), as a sine and a cosine; on an arc of less than a half
                // turn two signs of sines place it inside.
                let cos_psi = cos_root * cos_start + sin_root * sin_start;
                let sin_psi = sigma * (sin_root * cos_start - cos_root * sin_start);
                if cos_psi > 0.0 && sin_psi.abs() < ANGLE_WINDOW {
                    if scan.is_contact(id, &q) {
                        // Its own root: a contact being left.
                        continue;
                    }
                    if sin_psi <= 0.0 {
                        // Round-off put the root just before the start: the
                        // sphere is met at once.
                        (cos_event, sin_event, met) = (cos_start, sin_start, true);
                        continue;
                    }
                }
                if sin_psi > 0.0 && sigma * (sin_event * cos_root - cos_event * sin_root) > 0.0 {
                    (cos_event, sin_event, met) = (cos_root, sin_root, true);
                }
            } else {
                // A longer arc (rare): compare angles.
                let phi_root = sin_root.atan2(cos_root);
                let psi = first_root(sigma * phi_root, sigma * phi0, scan.is_contact(id, &q))
                    - sigma * phi0;
                if psi < psi_event {
                    psi_event = psi;
                    (cos_event, sin_event) = if psi == 0.0 {
                        (cos_start, sin_start)
                    } else {
                        (cos_root, sin_root)
                    };
                    met = true;
                    short_arc = psi_event <= PI;
                    by_sines = psi_event <= SINES_ARC;
                }
            }
        }
        if met {
            self.point(cos_event, sin_event)
        } else {
            self.at(psi_event * rho)
        }
    }

    /// Collects into `scan` the spheres the arc from `p` could meet before
    /// its far end `(cos_event, sin_event)`: near the chord of a short arc
    /// (at most a half turn) and within reach of the whole circle along
    /// each axis, or, for a longer arc, near the whole circle.
    #[inline(always)]
    fn collect_candidates<const UNIT: bool>(
        &self,
        scan: &mut Scan<UNIT>,
        p: &Vec3,
        (cos_event, sin_event): (f64, f64),
        short_arc: bool,
    ) {
        let Circle {
            centre: m,
            radius: rho,
            to_lowest: e1,
            across: e2,
            tilt,
            ..
        } = *self;
        let reach = scan.reach();
        let reach_of_circle = rho + reach;
        if short_arc {
            // The arc travelled, at most a half turn in practice, lies within
            // half its chord of the chord's midpoint, and the whole circle
            // within rho sqrt(e1_k^2 + e2_k^2) of m along each axis; only
            // spheres within their contact distance of both can be met.
            let end = self.point(cos_event, sin_event);
            let mid = (p + end) * 0.5;
            let half_chord = 0.5 * (end - p).norm();
            let r = half_chord + reach;
            let reach = contact_range(reach);
            let half = |k: usize| rho * (e1[k] * e1[k] + e2[k] * e2[k]).sqrt() + reach;
            let (hx, hy, hz) = (half(0), half(1), half(2));
            scan.collect(
                mid,
                half_chord,
                false,
                Vec3::new(
                    (mid.x - r).max(m.x - hx),
                    (mid.y - r).max(m.y - hy),
                    (mid.z - r).max(m.z - hz),
                ),
                Vec3::new(
                    (mid.x + r).min(m.x + hx),
                    (mid.y + r).min(m.y + hy),
                    (mid.z + r).min(m.z + hz),
                ),
            );
        } else {
            let (lo, hi) = (
                Vec3::new(
                    m.x - reach_of_circle,
                    m.y - reach_of_circle,
                    m.z - rho * tilt - reach,
                ),
                Vec3::new(m.x + reach_of_circle, m.y + reach_of_circle, p.z + reach),
            );
            scan.collect(m, rho, false, lo, hi);
        }
    }
}
