//! The periodic box and the contact predicates.

use crate::tolerance::CONTACT_TOL;
use nalgebra::Vector3;

/// A 3-vector of f64, the one vector type of the workspace.
pub type Vec3 = Vector3<f64>;

/// The smallest supported repeat length. Below it one sphere can touch two
/// periodic images of another (docs/model.md section 1).
pub const MIN_BOX: f64 = 3.0;

/// Why a box cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoxError {
    /// The repeat length is not a finite number of at least [`MIN_BOX`].
    #[error(
        "box length L = {0} is not allowed: it must be a finite number >= 3 (below 3 a sphere can touch two images of another)"
    )]
    TooSmall(f64),
}

/// A box periodic in x and y with repeat length `l`, open upward, with a hard
/// base at z = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicBox {
    l: f64,
}

impl PeriodicBox {
    /// A box of repeat length `l`; `l` must be finite and at least 3.
    pub fn new(l: f64) -> Result<Self, BoxError> {
        if l.is_finite() && l >= MIN_BOX {
            Ok(Self { l })
        } else {
            Err(BoxError::TooSmall(l))
        }
    }

    /// The repeat length.
    #[inline]
    pub fn length(&self) -> f64 {
        self.l
    }

    /// Wraps one coordinate into `[0, L)`, returning the wrapped value and the
    /// number of periods removed (to add to an image counter).
    #[inline]
    pub fn wrap_coord(&self, x: f64) -> (f64, i32) {
        let k = (x / self.l).floor();
        let mut w = x - k * self.l;
        let mut k = k as i32;
        // x slightly below a multiple of L can round to exactly L.
        if w >= self.l {
            w -= self.l;
            k += 1;
        }
        if w < 0.0 {
            w = 0.0;
        }
        (w, k)
    }

    /// The minimum-image version of a separation vector (x and y only).
    #[inline]
    pub fn min_image(&self, mut d: Vec3) -> Vec3 {
        d.x -= self.l * (d.x / self.l).round();
        d.y -= self.l * (d.y / self.l).round();
        d
    }

    /// `r_ij = r_j - r_i` under the minimum image.
    #[inline]
    pub fn separation(&self, ri: &Vec3, rj: &Vec3) -> Vec3 {
        self.min_image(rj - ri)
    }
}

/// The radius of a sphere of the unit diameter: every sphere of a scene
/// without sizes, and the length unit's half.
pub const UNIT_RADIUS: f64 = 0.5;

/// The contact distance of two unit spheres, `0.5 + 0.5 = 1` exactly: what
/// the Monte Carlo's schemes decide pairs with (they take unit spheres
/// only, see `shake_sim::consolidate`).
pub const UNIT_SIGMA: f64 = UNIT_RADIUS + UNIT_RADIUS;

/// The centre distance out to which two spheres whose radii sum to `sigma`
/// touch: `sigma + CONTACT_TOL`.
#[inline]
pub fn contact_range(sigma: f64) -> f64 {
    sigma + CONTACT_TOL
}

/// Whether two spheres whose radii sum to `sigma` and whose centres are
/// `d2` apart (the squared distance) touch, or overlap:
/// `d2 <= (sigma + CONTACT_TOL)^2`. The one contact rule of the workspace:
/// the kernel, the checks and the passes all decide contacts with it, on
/// squared distances, so they agree to the bit. (For unit spheres, sigma =
/// 0.5 + 0.5 = 1 exactly.)
#[inline]
pub fn in_contact(d2: f64, sigma: f64) -> bool {
    let range = contact_range(sigma);
    d2 <= range * range
}

/// Whether two spheres whose radii sum to `sigma` and whose centres are
/// `d2` apart (squared) overlap: `d2 < sigma^2`, exactly, with no
/// tolerance. The rule of a trial move: the Monte Carlo (both schemes) and
/// the dilation's lateral shifts refuse a move that would make it true, and
/// spheres that touch (`d2 = sigma^2`) do not overlap. Where [`in_contact`]
/// decides what supports what, this decides what may move; the stored
/// configurations are checked against [`crate::tolerance::OVERLAP_TOL`]
/// besides.
#[inline]
pub fn overlapping(d2: f64, sigma: f64) -> bool {
    d2 < sigma * sigma
}

/// Whether a sphere of radius `r` with centre height `z` touches (or
/// overlaps) the base, which it touches at `z = r`: `z <= r + CONTACT_TOL`.
#[inline]
pub fn on_base(z: f64, r: f64) -> bool {
    z <= r + CONTACT_TOL
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_small_and_non_finite_boxes() {
        assert!(PeriodicBox::new(2.999).is_err());
        assert!(PeriodicBox::new(f64::NAN).is_err());
        assert!(PeriodicBox::new(f64::INFINITY).is_err());
        assert!(PeriodicBox::new(-8.0).is_err());
        assert!(PeriodicBox::new(3.0).is_ok());
    }

    #[test]
    fn wrap_and_min_image() {
        let b = PeriodicBox::new(8.0).unwrap();
        assert_eq!(b.wrap_coord(9.5), (1.5, 1));
        assert_eq!(b.wrap_coord(-0.5), (7.5, -1));
        assert!(b.wrap_coord(-1e-17).0 < 8.0);
        let d = b.min_image(Vec3::new(7.5, -7.0, 3.0));
        assert!((d - Vec3::new(-0.5, 1.0, 3.0)).norm() < 1e-15);
    }

    #[test]
    fn contact_predicates() {
        for sigma in [1.0, 0.5 + 1.5, 0.35 + 0.6] {
            let s2 = sigma * sigma;
            assert!(in_contact(s2, sigma) && !overlapping(s2, sigma));
            assert!(in_contact(0.25 * s2, sigma) && overlapping(0.25 * s2, sigma));
            assert!(in_contact((sigma + 0.5 * CONTACT_TOL).powi(2), sigma));
            assert!(!in_contact((sigma + 2.0 * CONTACT_TOL).powi(2), sigma));
            assert!(!in_contact(f64::NAN, sigma) && !overlapping(f64::NAN, sigma));
        }
        // Unit spheres: sigma = 0.5 + 0.5 is 1 exactly, and so is its square.
        assert_eq!(UNIT_RADIUS + UNIT_RADIUS, 1.0);
        for r in [0.5, 1.5, 0.3] {
            assert!(on_base(r, r) && on_base(0.8 * r, r) && on_base(r + 0.5 * CONTACT_TOL, r));
            assert!(!on_base(r + 2.0 * CONTACT_TOL, r));
        }
    }
}
