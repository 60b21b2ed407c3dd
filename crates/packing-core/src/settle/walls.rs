//! The walls of a container in a settle: where a path first meets a wall
//! it does not touch (docs/model.md section 3, walls). Each kind of path
//! solves it analytically: a linear equation along a line, `A cos + B sin
//! = C` along an arc.

use super::path::{Path, WallContact, first_root};
use crate::container::Wall;
use std::f64::consts::FRAC_PI_2;

/// Below this, the plane of a roll's circle is parallel to a touching wall
/// to round-off: it is the wall the roll keeps. Not a tolerance of the
/// physics: any other wall a roll touches makes an angle with its circle's
/// plane that no round-off comes near (its normal and the kept contacts'
/// normals are independent).
const KEPT_WALL: f64 = 1e-12;

impl Path {
    /// Limits the path at the first wall of `all` it meets. `touching` are
    /// the walls in contact at the start: along an arc, a root of one of
    /// those within [`crate::tolerance::ANGLE_WINDOW`] of the start is its
    /// own (the wall is being left); along a line such a wall is never met.
    /// Kept walls are among them.
    pub(super) fn limit_by_walls(&mut self, all: &[Wall], touching: &[WallContact]) {
        if all.is_empty() {
            return;
        }
        let touches = |k: usize| touching.iter().any(|w| w.index as usize == k);
        match self {
            Path::Fall(fall) => {
                for (k, w) in all.iter().enumerate() {
                    if w.normal.z > 0.0 && !touches(k) {
                        let s = (w.gap(&fall.start, fall.radius) / w.normal.z).max(0.0);
                        fall.limit = fall.limit.min(s);
                    }
                }
            }
            Path::Line(line) => {
                for (k, w) in all.iter().enumerate() {
                    let rate = w.normal.dot(&line.dir);
                    if rate < 0.0 && !touches(k) {
                        let s = (w.gap(&line.start, line.radius) / -rate).max(0.0);
                        line.limit = line.limit.min(s);
                    }
                }
            }
            Path::Meridian(m) => {
                let t0 = m.sin0.atan2(m.cos0);
                let mut best = f64::INFINITY;
                for (k, w) in all.iter().enumerate() {
                    // Every point of the arc is within sigma of the centre:
                    // a wall further than that from it is never met (the
                    // one test most walls of a container take).
                    if w.gap(&m.centre, m.base) > m.sigma {
                        continue;
                    }
                    // gap = n.c - offset - r + sigma (A sin t + B cos t), zero
                    // where R cos(t - alpha) = K, falling through it at
                    // t = alpha + beta.
                    let (a, b) = (w.normal.dot(&m.out), w.normal.z);
                    let big_k = (w.offset + m.base - w.normal.dot(&m.centre)) / m.sigma;
                    let amp = a.hypot(b);
                    if amp <= 0.0 || big_k.abs() > amp {
                        continue;
                    }
                    let root = a.atan2(b) + (big_k / amp).acos();
                    let t = first_root(root, t0, touches(k));
                    best = best.min(t);
                }
                if best < FRAC_PI_2 {
                    m.wall = Some(best);
                }
            }
            Path::Circle(c) => {
                let mut best = f64::INFINITY;
                for (k, w) in all.iter().enumerate() {
                    // gap = G + rho R cos(phi - beta), falling through zero
                    // (in the sense travelled) at phi = beta + sense gamma;
                    // never zero where G > rho (R <= 1), as for most walls.
                    let g = w.normal.dot(&c.centre) - w.offset - c.base;
                    if g > c.radius {
                        continue;
                    }
                    let (a, b) = (w.normal.dot(&c.to_lowest), w.normal.dot(&c.across));
                    let amp = a.hypot(b);
                    // The wall a roll keeps (its circle lies in a plane
                    // parallel to it: amp is round-off) has no root.
                    if amp <= 0.0 || (touches(k) && amp < KEPT_WALL) || g.abs() > c.radius * amp {
                        continue;
                    }
                    let gamma = (-g / (c.radius * amp)).clamp(-1.0, 1.0).acos();
                    let phi_root = b.atan2(a) + c.sense * gamma;
                    let psi = first_root(c.sense * phi_root, c.sense * c.phi0, touches(k))
                        - c.sense * c.phi0;
                    best = best.min(psi * c.radius);
                }
                c.limit = c.limit.min(best);
            }
        }
    }
}
