//! A packing: the box, the sphere centres with their image counters, and the
//! supports each sphere came to rest on.

use crate::container::Container;
use crate::geometry::{PeriodicBox, UNIT_RADIUS, Vec3};

/// The identity of a sphere: its index in the packing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct SphereId(pub u32);

impl SphereId {
    /// The index into the packing's arrays.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// What a sphere rests on, as the settle kernel left it (docs/model.md section 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Support {
    /// Not settled (yet): for example right after a dilation.
    None,
    /// Touching the hard base.
    Base,
    /// A stable set of three spheres, in increasing id order.
    Spheres([SphereId; 3]),
    /// A stable set of three contacts of which one or more are walls of the
    /// container.
    Walled(WalledSupport),
}

/// Three supports of which one or more are walls: the spheres in
/// increasing id order, then the walls (indices into the container's
/// walls) in increasing order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WalledSupport {
    spheres: [SphereId; 2],
    walls: [u16; 3],
    sphere_count: u8,
}

impl WalledSupport {
    /// The support of `spheres` (at most 2) and `walls` (3 in all with the
    /// spheres, one at least), each sorted here.
    pub fn new(spheres: &[SphereId], walls: &[u16]) -> Self {
        assert!(
            spheres.len() <= 2 && spheres.len() + walls.len() == 3,
            "three supports, one or more of them walls"
        );
        let mut s = [SphereId(0); 2];
        s[..spheres.len()].copy_from_slice(spheres);
        s[..spheres.len()].sort();
        let mut w = [0; 3];
        w[..walls.len()].copy_from_slice(walls);
        w[..walls.len()].sort();
        Self {
            spheres: s,
            walls: w,
            sphere_count: spheres.len() as u8,
        }
    }
}

impl Support {
    /// The supporting spheres, if any.
    pub fn spheres(&self) -> &[SphereId] {
        match self {
            Support::Spheres(s) => s,
            Support::Walled(w) => &w.spheres[..w.sphere_count as usize],
            _ => &[],
        }
    }

    /// The supporting walls (indices into the container's walls), if any.
    pub fn walls(&self) -> &[u16] {
        match self {
            Support::Walled(w) => &w.walls[..3 - w.sphere_count as usize],
            _ => &[],
        }
    }
}

/// Hard spheres in a periodic box. `pos` holds x and y wrapped into
/// `[0, L)`; `image` counts how many periods each sphere has crossed, so the
/// unwrapped position `pos + L * image` is exact across boundary crossings.
/// `radius` holds each sphere's radius, 1/2 unless the scene gives sizes.
#[derive(Debug, Clone, PartialEq)]
pub struct Packing {
    /// The periodic box.
    pub bbox: PeriodicBox,
    /// Wrapped centres.
    pub pos: Vec<Vec3>,
    /// Image counters in x and y.
    pub image: Vec<[i32; 2]>,
    /// The supports each sphere came to rest on.
    pub support: Vec<Support>,
    /// Each sphere's radius: a single-precision number (see
    /// [`Packing::push_sized`]).
    pub radius: Vec<f64>,
    /// The side walls, if any ([`Container::periodic`] has none).
    pub container: Container,
}

/// Why a radius cannot be a sphere's.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RadiusError {
    /// Not a positive finite number.
    #[error("radius {0} is not a positive finite number")]
    NotPositive(f64),
    /// Not a single-precision number.
    #[error(
        "radius {0} is not a single-precision number (radii are rounded to f32 when drawn, so that the sum of two is exact in f64)"
    )]
    NotSingle(f64),
}

/// Checks that `r` can be a sphere's radius: positive, finite and a
/// single-precision number. Radii are kept to f32 values so that the sum of
/// two radii, the contact distance of a pair, is exact in f64 (two 24-bit
/// significands of nearby exponents add without rounding), and so that the
/// cell grid can keep each radius in the padding of its entries.
pub fn check_radius(r: f64) -> Result<f64, RadiusError> {
    if !(r.is_finite() && r > 0.0) {
        Err(RadiusError::NotPositive(r))
    } else if (r as f32) as f64 != r {
        Err(RadiusError::NotSingle(r))
    } else {
        Ok(r)
    }
}

impl Packing {
    /// An empty packing in `bbox`.
    pub fn new(bbox: PeriodicBox) -> Self {
        Self {
            bbox,
            pos: Vec::new(),
            image: Vec::new(),
            support: Vec::new(),
            radius: Vec::new(),
            container: Container::periodic(),
        }
    }

    /// An empty packing inside `container`, in the periodic box of the
    /// container's period (see [`Container`]).
    pub fn in_container(container: Container) -> Result<Self, crate::BoxError> {
        let bbox = PeriodicBox::new(container.period())?;
        Ok(Self {
            container,
            ..Self::new(bbox)
        })
    }

    /// Number of spheres.
    #[inline]
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are no spheres.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Appends a sphere of the unit diameter at `r` (x, y wrapped here) and
    /// returns its id.
    pub fn push(&mut self, r: Vec3, support: Support) -> SphereId {
        self.push_sized(r, UNIT_RADIUS, support)
    }

    /// Appends a sphere of radius `radius` at `r` (x, y wrapped here) and
    /// returns its id. The radius must pass [`check_radius`]; a caller that
    /// draws radii rounds them to f32 first.
    pub fn push_sized(&mut self, r: Vec3, radius: f64, support: Support) -> SphereId {
        debug_assert_eq!(check_radius(radius), Ok(radius));
        let id = SphereId(self.pos.len() as u32);
        self.radius.push(radius);
        let (x, ix) = self.bbox.wrap_coord(r.x);
        let (y, iy) = self.bbox.wrap_coord(r.y);
        self.pos.push(Vec3::new(x, y, r.z));
        self.image.push([ix, iy]);
        self.support.push(support);
        id
    }

    /// Moves sphere `i` to `r`, given in any periodic frame: x and y are
    /// wrapped and the image counter updated by the periods crossed.
    pub fn set_position(&mut self, i: usize, r: Vec3) {
        let (x, ix) = self.bbox.wrap_coord(r.x);
        let (y, iy) = self.bbox.wrap_coord(r.y);
        self.pos[i] = Vec3::new(x, y, r.z);
        self.image[i][0] += ix;
        self.image[i][1] += iy;
    }

    /// The unwrapped centre of sphere `i`.
    #[inline]
    pub fn unwrapped(&self, i: usize) -> Vec3 {
        let l = self.bbox.length();
        let p = self.pos[i];
        Vec3::new(
            p.x + l * self.image[i][0] as f64,
            p.y + l * self.image[i][1] as f64,
            p.z,
        )
    }

    /// Whether every sphere has the unit diameter (true when empty).
    pub fn all_unit(&self) -> bool {
        self.radius.iter().all(|&r| r == UNIT_RADIUS)
    }

    /// The largest radius, or 1/2 for an empty packing.
    pub fn largest_radius(&self) -> f64 {
        self.radius
            .iter()
            .copied()
            .reduce(f64::max)
            .unwrap_or(UNIT_RADIUS)
    }

    /// The volume inside the bed between heights `lo` and `lo + width`:
    /// `L^2 width` in the periodic box, the container's own inside walls
    /// ([`Container::layer_volume`]). What every volume fraction divides by.
    #[inline]
    pub fn layer_volume(&self, lo: f64, width: f64) -> f64 {
        self.container.layer_volume(lo, width, self.bbox.length())
    }

    /// The area of the bed's cross-section at height `z`: `L^2` in the
    /// periodic box, the container's inside its walls.
    #[inline]
    pub fn cross_section(&self, z: f64) -> f64 {
        self.container.area_at(z, self.bbox.length())
    }

    /// The highest centre, or 0 for an empty packing.
    pub fn max_height(&self) -> f64 {
        self.pos.iter().map(|p| p.z).fold(0.0, f64::max)
    }

    /// The pairs `(i, j)`, `i < j`, of spheres each of which is among the
    /// other's supports: the mutual supports that bridges are made of, in
    /// increasing order of `i` (then of `j`'s place in `i`'s triple). A
    /// sequential deposit has none.
    pub fn mutual_supports(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.support.iter().enumerate().flat_map(move |(i, s)| {
            s.spheres().iter().filter_map(move |j| {
                let mutual = j.index() > i
                    && self.support[j.index()]
                        .spheres()
                        .contains(&SphereId(i as u32));
                mutual.then_some((i as u32, j.0))
            })
        })
    }

    /// How many [`Packing::mutual_supports`] there are.
    pub fn mutual_support_pairs(&self) -> usize {
        self.mutual_supports().count()
    }
}
