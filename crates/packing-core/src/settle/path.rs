//! The three kinds of segment a settle is made of, each parametrized by its
//! path length `s >= 0` from the segment's start: where it is after `s`, and
//! at which length it ends by itself (contact lost, lowest point, base)
//! unless a new contact comes first. Their event solvers are in
//! [`super::events`].

use crate::container::Wall;
use crate::geometry::Vec3;
use crate::stability::Face;
use crate::tolerance::{ANGLE_WINDOW, CONTACT_TOL};
use std::f64::consts::{FRAC_PI_2, TAU};

/// A sphere the moving one touches: its id, the centre of the touching
/// image, in the frame of the moving sphere, and the pair's contact distance
/// (the sum of the radii).
#[derive(Debug, Clone, Copy)]
pub(super) struct Contact {
    /// The sphere's id.
    pub(super) id: u32,
    /// Centre of the touching image, in the frame of the moving sphere.
    pub(super) centre: Vec3,
    /// The pair's contact distance.
    pub(super) sigma: f64,
}

/// A wall the moving sphere touches: its index in the container's walls
/// and its plane.
#[derive(Debug, Clone, Copy)]
pub(super) struct WallContact {
    /// The wall's index among the container's walls.
    pub(super) index: u16,
    /// Its plane.
    pub(super) wall: Wall,
}

/// `x.rem_euclid(TAU)`, to the bit, without the library's `fmod` for the
/// usual `|x| < TAU` (where `x % TAU` is `x` itself).
#[inline]
pub(super) fn rem_tau(x: f64) -> f64 {
    if x.abs() < TAU {
        if x < 0.0 { x + TAU } else { x }
    } else {
        x.rem_euclid(TAU)
    }
}

/// The first angle `x >= x0` congruent to `x_root` modulo 2 pi. For a contact
/// touching at the start, roots within [`ANGLE_WINDOW`] of `x0` are its own
/// (it is being left) and are skipped; for any other sphere a root that
/// round-off put just before `x0` counts as `x0`.
#[inline]
pub(super) fn first_root(x_root: f64, x0: f64, in_contact: bool) -> f64 {
    let d = rem_tau(x_root - x0);
    if in_contact {
        if !(ANGLE_WINDOW..=TAU - ANGLE_WINDOW).contains(&d) {
            f64::INFINITY
        } else {
            x0 + d
        }
    } else if d > TAU - ANGLE_WINDOW {
        x0
    } else {
        x0 + d
    }
}

/// A vertical fall from `start` of a sphere of radius `radius`, ending at
/// the latest after `limit` (the first wall it meets; infinite without).
#[derive(Debug, Clone, Copy)]
pub(super) struct Fall {
    pub(super) start: Vec3,
    pub(super) radius: f64,
    pub(super) limit: f64,
}

/// A straight slide from `start` along the unit direction `dir` (downward):
/// down one wall, or along the edge of two. It ends at the base, at the
/// first wall it meets (`limit`), or at the first sphere.
#[derive(Debug, Clone, Copy)]
pub(super) struct Line {
    pub(super) start: Vec3,
    pub(super) dir: Vec3,
    pub(super) radius: f64,
    pub(super) limit: f64,
}

/// A roll on one sphere: the meridian of the sphere of radius `sigma` (the
/// pair's contact distance) around the kept contact's centre `centre`,
/// `centre + sigma (sin(theta) out + cos(theta) e_z)`, from the start's
/// angle `theta0` (given by its sine and cosine) down to the equator,
/// `theta = pi/2`, where the contact is lost. `out` is the horizontal unit
/// vector of the roll's direction; the path length is `sigma theta`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Meridian {
    pub(super) centre: Vec3,
    pub(super) sigma: f64,
    /// The height of the moving sphere's centre on the base: its radius.
    /// Below a contact smaller than the moving sphere, the base comes
    /// before the equator.
    pub(super) base: f64,
    pub(super) out: Vec3,
    pub(super) sin0: f64,
    pub(super) cos0: f64,
    /// The angle of the first wall met, if one comes before the equator.
    pub(super) wall: Option<f64>,
}

/// A roll on two spheres: the circle of points at the contact distances
/// from both kept centres, `centre + radius (cos(phi) to_lowest + sin(phi) across)`, with
/// `phi = phi0 + sense psi` for the angle `psi >= 0` travelled (path length
/// `radius psi`). `to_lowest` points from the circle's centre to its lowest
/// point; `across = axis x to_lowest`; `start` is `(cos(phi0), sin(phi0))`;
/// `tilt` is the horizontal part of the unit axis (the sine of its angle to
/// the vertical); the reaction of the higher contact vanishes where
/// `cos(phi) = -kappa`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Circle {
    pub(super) centre: Vec3,
    pub(super) radius: f64,
    pub(super) to_lowest: Vec3,
    pub(super) across: Vec3,
    pub(super) phi0: f64,
    pub(super) start: (f64, f64),
    pub(super) sense: f64,
    pub(super) tilt: f64,
    pub(super) kappa: f64,
    /// The height of the moving sphere's centre on the base: its radius.
    pub(super) base: f64,
    /// The path length at which it meets a wall (infinite if none).
    pub(super) limit: f64,
}

/// A segment's path.
#[derive(Debug, Clone, Copy)]
pub(super) enum Path {
    Fall(Fall),
    Line(Line),
    Meridian(Meridian),
    Circle(Circle),
}

impl Path {
    /// The path from `p` of a sphere of radius `radius` that keeps the
    /// contacts of `face`, starting along `dir`. Indices below
    /// `contacts.len()` are spheres, the others the touching `walls` after
    /// them. Every wall of `all` it does not touch limits the path where it
    /// is met (see [`Path::limit_by_walls`]).
    pub(super) fn new(
        p: &Vec3,
        radius: f64,
        face: Face,
        contacts: &[Contact],
        walls: &[WallContact],
        dir: &Vec3,
    ) -> Path {
        let ns = contacts.len();
        let wall = |k: usize| &walls[k - ns];
        let fall = Path::Fall(Fall {
            start: *p,
            radius,
            limit: f64::INFINITY,
        });
        // Down a wall, or along the edge of two: a fall where the walls are
        // vertical (the direction is then -e_z exactly), else a line.
        let slide = || {
            if dir.x == 0.0 && dir.y == 0.0 {
                fall
            } else {
                Path::Line(Line {
                    start: *p,
                    dir: dir.normalize(),
                    radius,
                    limit: f64::INFINITY,
                })
            }
        };
        match face {
            Face::Free => fall,
            Face::One(a) if a < ns => Path::Meridian(Meridian::new(p, radius, &contacts[a], dir)),
            Face::One(_) => slide(),
            Face::Two(a, b) if a < ns && b < ns => {
                Path::Circle(Circle::new(p, radius, &contacts[a], &contacts[b], dir))
            }
            Face::Two(a, b) if a < ns || b < ns => {
                let (s, w) = if a < ns { (a, b) } else { (b, a) };
                Path::Circle(Circle::about_wall(
                    p,
                    radius,
                    &contacts[s],
                    &wall(w).wall,
                    dir,
                ))
            }
            Face::Two(_, _) => slide(),
        }
    }

    /// The position after a path length `s`.
    pub(super) fn at(&self, s: f64) -> Vec3 {
        match self {
            Path::Fall(fall) => fall.at(s),
            Path::Line(line) => line.at(s),
            Path::Meridian(meridian) => meridian.at(s),
            Path::Circle(circle) => circle.at(s),
        }
    }
}

impl Line {
    /// The length at which the slide meets the base or its first wall.
    pub(super) fn natural_end(&self) -> f64 {
        let base = if self.dir.z < 0.0 {
            (self.start.z - self.radius) / -self.dir.z
        } else {
            f64::INFINITY
        };
        base.min(self.limit).max(0.0)
    }

    pub(super) fn at(&self, s: f64) -> Vec3 {
        self.start + self.dir * s
    }
}

impl Fall {
    /// The length at which the fall meets the base.
    pub(super) fn natural_end(&self) -> f64 {
        (self.start.z - self.radius).min(self.limit)
    }

    pub(super) fn at(&self, s: f64) -> Vec3 {
        let p0 = self.start;
        Vec3::new(p0.x, p0.y, p0.z - s)
    }
}

impl Meridian {
    fn new(p: &Vec3, radius: f64, contact: &Contact, dir: &Vec3) -> Meridian {
        let centre = contact.centre;
        let normal = (p - centre).normalize();
        let dir_h = Vec3::new(dir.x, dir.y, 0.0);
        let dir_h_len = dir_h.norm();
        let out = if dir_h_len > 0.0 {
            dir_h / dir_h_len
        } else {
            Vec3::x()
        };
        // The start's angle from the top, in [0, pi/2], as its sine and
        // cosine: the kernel never needs the angle itself.
        let along = normal.dot(&out).max(0.0);
        let (sin0, cos0) = if normal.z > 0.0 {
            // Both are at most 1: no need for hypot's guards.
            let r = (along * along + normal.z * normal.z).sqrt();
            (along / r, normal.z / r)
        } else {
            (1.0, 0.0)
        };
        Meridian {
            centre,
            sigma: contact.sigma,
            base: radius,
            out,
            sin0,
            cos0,
            wall: None,
        }
    }

    pub(super) fn at(&self, s: f64) -> Vec3 {
        let Meridian {
            centre: c,
            sigma,
            out: h,
            sin0,
            cos0,
            ..
        } = *self;
        let angle = s / sigma;
        let (sin_s, cos_s) = angle.sin_cos();
        let (sin_t, cos_t) = (sin0 * cos_s + cos0 * sin_s, cos0 * cos_s - sin0 * sin_s);
        if cos_t <= 0.0 || angle >= FRAC_PI_2 {
            // The equator exactly, so the contact just left is level.
            Vec3::new(c.x + h.x * sigma, c.y + h.y * sigma, c.z)
        } else {
            self.point(sin_t, cos_t)
        }
    }

    /// The point at the angle whose sine and cosine are given.
    pub(super) fn point(&self, sin_t: f64, cos_t: f64) -> Vec3 {
        // sigma multiplies the sine and cosine, not their sum: for unit
        // spheres (sigma = 1) the same arithmetic as the unit meridian's.
        self.centre + self.out * (sin_t * self.sigma) + Vec3::z() * (cos_t * self.sigma)
    }
}

impl Circle {
    fn new(p: &Vec3, sphere_radius: f64, a: &Contact, b: &Contact, dir: &Vec3) -> Circle {
        let (centre_a, centre_b) = (a.centre, b.centre);
        let (sa, sb) = (a.sigma, b.sigma);
        let between = centre_b - centre_a;
        let dist = between.norm();
        let axis = between / dist;
        // The circle's centre lies on the axis at `along` from a: halfway
        // for equal contact distances (for unit spheres the arithmetic of the
        // unit circle), else where the two spheres of radii sa and sb meet.
        let (centre, radius, along) = if sa == sb {
            (
                (centre_a + centre_b) * 0.5,
                (sa * sa - 0.25 * dist * dist).max(0.0).sqrt(),
                0.5 * dist,
            )
        } else {
            let along = (dist * dist + (sa - sb) * (sa + sb)) / (2.0 * dist);
            (
                centre_a + axis * along,
                ((sa - along) * (sa + along)).max(0.0).sqrt(),
                along,
            )
        };
        let mut circle = Circle::through(p, sphere_radius, centre, radius, axis, dir);
        let (radius, tilt) = (circle.radius, circle.tilt);
        // One reaction vanishes where cos(phi) = -kappa (see `natural_end`):
        // kappa = rho |a_z| / (x tilt), x the distance along the axis from
        // the lower contact to the circle's centre. Where x <= 0 (a large
        // sphere rolling on a small and a large one) the higher reaction
        // grows towards the lowest point and never vanishes on the way.
        circle.kappa = if sa == sb {
            2.0 * axis.z.abs() * radius / (dist * tilt)
        } else {
            let from_lower = if axis.z > 0.0 { along } else { dist - along };
            if from_lower > 0.0 {
                axis.z.abs() * radius / (from_lower * tilt)
            } else {
                f64::INFINITY
            }
        };
        circle
    }

    /// The circle about the unit `axis` through `centre` of radius
    /// `radius`, from `p` in the sense of `dir`, or, where `p` lies off it
    /// by more than the contact tolerance, the circle through `p` about the
    /// same axis (see [`Circle::new`]); `kappa` 0 for the caller to set.
    fn through(
        p: &Vec3,
        sphere_radius: f64,
        mut centre: Vec3,
        mut radius: f64,
        axis: Vec3,
        dir: &Vec3,
    ) -> Circle {
        let tilt = (1.0 - axis.z * axis.z).max(0.0).sqrt();
        let to_lowest = (Vec3::new(0.0, 0.0, -1.0) + axis * axis.z) / tilt;
        let across = axis.cross(&to_lowest);
        let mut w0 = p - centre;
        let (mut wc, mut ws) = (w0.dot(&to_lowest), w0.dot(&across));
        // The circle of points at distance exactly 1 from both contacts
        // passes within round-off of p when the contacts are far from
        // opposite; when they are nearly opposite its radius is small and
        // p, at distances within CONTACT_TOL of 1, lies off it by up to
        // CONTACT_TOL / radius (1.6e-8 at radius 0.005: cycle 12 of a deep
        // bed, tests/issue_rest_inside_a_support.rs). The segment would then
        // start with a jump onto the circle, past a sphere it should have
        // met. When that jump exceeds the contact tolerance, the roll
        // follows the circle through p about the same axis instead: it
        // keeps both contacts at the distances they have.
        let axial = w0.dot(&axis);
        let wr = (wc * wc + ws * ws).sqrt();
        if axial.hypot(wr - radius) > CONTACT_TOL {
            centre += axis * axial;
            radius = wr;
            w0 = p - centre;
            (wc, ws) = (w0.dot(&to_lowest), w0.dot(&across));
        }
        let phi0 = ws.atan2(wc);
        let wr = (wc * wc + ws * ws).sqrt();
        let start = if wr > 0.0 {
            (wc / wr, ws / wr)
        } else {
            (1.0, 0.0)
        };
        // The tangent of increasing phi, up to the factor radius > 0, which
        // the sign below does not need.
        let tangent = across * wc - to_lowest * ws;
        let sense = if dir.dot(&tangent) >= 0.0 { 1.0 } else { -1.0 };
        Circle {
            centre,
            radius,
            base: sphere_radius,
            to_lowest,
            across,
            phi0,
            start,
            sense,
            tilt,
            kappa: 0.0,
            limit: f64::INFINITY,
        }
    }

    /// A roll on sphere `a` while sliding on `wall`: the circle of points at
    /// the contact distance from `a`'s centre on the plane parallel to the
    /// wall at the moving sphere's radius, about the wall's normal. With `u`
    /// the sphere's contact normal, `n` the wall's and `w` the unit vector
    /// from the circle's centre to the point, the reactions are (weight 1)
    /// `lambda_u = sigma w_z / rho` and `lambda_n = n_z - w_z d0 / rho`,
    /// `d0` the signed distance from `a`'s centre to the plane along `n`
    /// (docs/model.md section 3.1). `lambda_u` vanishes at `w_z = 0`, i.e.
    /// `cos(phi) = 0`: `kappa = 0`, or `lambda_n` first where a wall leans
    /// over the sphere (`n_z < 0`; no container has one).
    pub(super) fn about_wall(
        p: &Vec3,
        sphere_radius: f64,
        a: &Contact,
        wall: &Wall,
        dir: &Vec3,
    ) -> Circle {
        let n = wall.normal;
        let d0 = wall.offset + sphere_radius - n.dot(&a.centre);
        let centre = a.centre + n * d0;
        let radius = ((a.sigma - d0) * (a.sigma + d0)).max(0.0).sqrt();
        let mut circle = Circle::through(p, sphere_radius, centre, radius, n, dir);
        if d0 < 0.0 && n.z < 0.0 {
            circle.kappa = (-n.z * circle.radius / (circle.tilt * -d0)).max(0.0);
        }
        circle
    }

    /// The length at which the roll ends without meeting a new sphere: its
    /// lowest point, the loss of the higher contact's reaction, or the base.
    pub(super) fn natural_end(&self) -> f64 {
        let Circle {
            centre: m,
            radius: rho,
            phi0,
            sense: sigma,
            tilt,
            kappa,
            base,
            ..
        } = *self;
        // Angle travelled to the lowest point (phi = 0).
        let psi_low = rem_tau(-sigma * phi0);
        let mut best = psi_low;
        // The reaction of the higher contact vanishes at cos(phi) = -kappa,
        // where the sphere starts to roll on the lower one alone.
        if kappa < 1.0 {
            best = best.min((psi_low - (-kappa).acos()).max(0.0));
        }
        // The base: m_z - rho tilt cos(phi) = the sphere's radius.
        let cos_base = (m.z - base) / (rho * tilt);
        if cos_base <= 1.0 {
            let hit = psi_low - cos_base.max(-1.0).acos();
            if hit >= 0.0 {
                best = best.min(hit);
            }
        }
        (best * rho).min(self.limit)
    }

    pub(super) fn at(&self, s: f64) -> Vec3 {
        let phi = self.phi0 + self.sense * s / self.radius;
        let (sin_phi, cos_phi) = phi.sin_cos();
        self.point(cos_phi, sin_phi)
    }

    /// The point at the angle phi whose cosine and sine are given.
    pub(super) fn point(&self, cos_phi: f64, sin_phi: f64) -> Vec3 {
        self.centre + (self.to_lowest * cos_phi + self.across * sin_phi) * self.radius
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A contact between unit spheres.
    fn unit(id: u32, centre: Vec3) -> Contact {
        Contact {
            id,
            centre,
            sigma: 1.0,
        }
    }

    /// The circle of a roll on two nearly opposite contacts (radius 0.005)
    /// passes through the start even when the start is off the circle of
    /// unit distances by more than the contact tolerance (here 1.6e-8, from
    /// distances 1 and 1 + 8e-11), and keeps both distances along the arc.
    /// On well-separated contacts it is the circle of unit distances, as
    /// before (which the bits of earlier runs need).
    #[test]
    fn a_roll_starts_where_the_sphere_is() {
        let rho: f64 = 0.005;
        let dist = 2.0 * (1.0 - rho * rho).sqrt();
        let axis = Vec3::new(0.995, 0.0, 0.0998).normalize();
        let (a, b) = (
            Vec3::new(0.3, 0.2, 0.1),
            Vec3::new(0.3, 0.2, 0.1) + axis * dist,
        );
        let dir = Vec3::new(0.0, 1.0, -0.2).normalize();
        // A start at distance 1 from a and 1 + 8e-11 from b.
        let (ra, rb) = (1.0, 1.0 + 8e-11);
        let x = (dist * dist + ra * ra - rb * rb) / (2.0 * dist);
        let out = axis.cross(&Vec3::y()).normalize();
        let p = a + axis * x + out * (ra * ra - x * x).sqrt();
        let mid = (a + b) * 0.5;
        assert!(((p - a).norm() - ra).abs() < 1e-14 && ((p - b).norm() - rb).abs() < 1e-14);
        let naive_radius = (1.0 - 0.25 * (b - a).norm_squared()).sqrt();
        let off = ((p - mid).norm() - naive_radius).abs();
        assert!(
            off > 10.0 * CONTACT_TOL,
            "the start is only {off:e} off the unit circle"
        );
        let c = Circle::new(&p, 0.5, &unit(0, a), &unit(1, b), &dir);
        assert!(
            (c.at(0.0) - p).norm() < 1e-15,
            "the roll starts {:e} from the sphere",
            (c.at(0.0) - p).norm()
        );
        for s in [1e-4, 1e-3, 5e-3] {
            let q = c.at(s);
            assert!(((q - a).norm() - (p - a).norm()).abs() < 1e-14);
            assert!(((q - b).norm() - (p - b).norm()).abs() < 1e-14);
        }
        // Well separated contacts: the circle of unit distances.
        let (a, b) = (Vec3::new(-0.5, 0.0, 0.0), Vec3::new(0.5, 0.0, 0.0));
        let p = Vec3::new(0.0, 0.0, 0.75f64.sqrt() + 5e-11);
        let c = Circle::new(&p, 0.5, &unit(0, a), &unit(1, b), &dir);
        assert_eq!(c.radius, 0.75f64.sqrt());
        assert_eq!(c.centre, Vec3::zeros());
    }

    /// The shortcut gives the library's answer to the bit, on the edges
    /// (signed zeros, +-TAU and their neighbours, tiny negatives) and on a
    /// sweep over several turns.
    #[test]
    fn rem_tau_is_rem_euclid() {
        let mut xs = vec![
            0.0,
            -0.0,
            TAU,
            -TAU,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            -1e-300,
            1e300,
            -1e300,
        ];
        for k in [-2.0, -1.0, 1.0, 2.0] {
            let x: f64 = k * TAU;
            xs.extend([x.next_up(), x.next_down()]);
        }
        xs.extend((-40_000..40_000).map(|i| i as f64 * 7.3e-4 + 1e-9));
        for x in xs {
            assert_eq!(
                rem_tau(x).to_bits(),
                x.rem_euclid(TAU).to_bits(),
                "x = {x:e}"
            );
        }
    }
}
