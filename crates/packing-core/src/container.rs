//! Containers: the side walls of a bed (docs/model.md section 1.1).
//!
//! A container is a convex region built as a parry3d shape (a `Cuboid` for
//! the box, a `ConvexPolyhedron` for the tube and the hopper). The kernel
//! takes its side faces as planes, [`Wall`]s: a sphere of radius `r` may be
//! where `n . c >= offset + r` for every wall, `n` the wall's unit normal
//! pointing into the container. Seen from a centre, the container shrunk by
//! `r` is again a convex polyhedron with faces parallel to the walls, so every
//! wall contact is a contact with a plane and every kernel path stays a line
//! or a circle.
//!
//! **Embedding.** The bed stays in a box periodic in x and y (the grid and
//! the neighbour lists are unchanged). A container sits in its middle, in a
//! box of period twice its width plus [`Container::MARGIN`] largest
//! diameters a side: no sphere ever touches another's periodic image across
//! a wall, nothing wraps (image counters stay 0), and the minimum image of
//! two centres inside is their plain difference, so every distance an
//! analysis takes is the container's own.
//!
//! **Exactness.** The planes are taken from the parry3d shape once; the
//! kernel solves its events against them analytically. Verification and the
//! tests ask parry3d itself for distances and containment.

use crate::geometry::Vec3;
use crate::tolerance::CONTACT_TOL;
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{Cuboid, Triangle};
use solid::{polygon_area, polygon_corner, side_planes, side_triangles, stacked_rings};
use std::f64::consts::PI;
use std::sync::Arc;

mod solid;
#[cfg(test)]
mod tests;

pub use solid::Solid;

/// One side wall: the plane `normal . c = offset` with `normal` the unit
/// normal pointing into the container.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// Unit normal, into the container.
    pub normal: Vec3,
    /// The plane's offset along the normal.
    pub offset: f64,
}

impl Wall {
    /// How far a sphere of radius `r` centred at `c` is from touching the
    /// wall: positive inside, zero in contact, negative through it.
    #[inline]
    pub fn gap(&self, c: &Vec3, r: f64) -> f64 {
        self.normal.dot(c) - self.offset - r
    }
}

/// Whether a sphere at `gap` from a wall (see [`Wall::gap`]) touches it:
/// `gap <= CONTACT_TOL`, the rule [`crate::geometry::in_contact`] states for
/// pairs of spheres.
#[inline]
pub fn touches_wall(gap: f64) -> bool {
    gap <= CONTACT_TOL
}

/// What a container is, as a scene states it (lengths in the unit diameter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContainerKind {
    /// No side walls: periodic in x and y (the paper's bed).
    Periodic,
    /// Side walls at x = 0, x = `width` and y = 0, y = `width` of the
    /// container's own frame.
    Box {
        /// The inner side length.
        width: f64,
    },
    /// Side walls at x = 0 and x = `width` of the container's own frame,
    /// periodic in y with `period`, the box's period (a box periodic in y).
    Slab {
        /// The inner width between the two walls.
        width: f64,
        /// The period in y (and of the box).
        period: f64,
    },
    /// A regular `sides`-gon prism whose faces touch the circle of diameter
    /// `diameter` (the inner diameter at the faces' middles).
    Tube {
        /// The inner diameter at the faces.
        diameter: f64,
        /// The number of faces.
        sides: u32,
    },
    /// A regular `sides`-gon frustum narrowing downwards: inner diameter
    /// `diameter` at the base, walls at `angle` degrees from the vertical up
    /// to `height`, and a prism above that (so the region stays convex and
    /// bounded across).
    Hopper {
        /// The inner diameter at the base (at the faces).
        diameter: f64,
        /// The number of faces.
        sides: u32,
        /// The walls' angle from the vertical, in degrees.
        angle: f64,
        /// The height where the walls turn vertical.
        height: f64,
    },
}

/// Why a container cannot be built. Each names the key a scene sets.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContainerError {
    /// A length that is not finite and positive.
    #[error("{key} = {value} must be a finite positive length")]
    NotPositive {
        /// The scene key.
        key: &'static str,
        /// Its value.
        value: f64,
    },
    /// A tube or hopper narrower than two of the largest spheres.
    #[error(
        "diameter = {diameter} is too narrow: a tube or hopper must be at least 2 diameters of its largest sphere wide ({min})"
    )]
    TooNarrow {
        /// The diameter given.
        diameter: f64,
        /// The smallest allowed.
        min: f64,
    },
    /// A box narrower than one of the largest spheres.
    #[error("width = {width} is smaller than the largest sphere (diameter {min})")]
    BoxTooSmall {
        /// The width given.
        width: f64,
        /// The largest diameter.
        min: f64,
    },
    /// Fewer than 3 faces.
    #[error("sides = {0} must be at least 3 (a polygon needs three faces)")]
    TooFewSides(u32),
    /// More faces than the kernel scans cheaply.
    #[error("sides = {0} is above the limit of {max} faces", max = Container::MAX_SIDES)]
    TooManySides(u32),
    /// A box too small for the container and its margins.
    #[error("the box's period {period} is below the {least} the container and its margins need")]
    Period {
        /// The period given.
        period: f64,
        /// The least it may be.
        least: f64,
    },
    /// A hopper angle outside (0, 90) degrees.
    #[error(
        "angle = {0} must lie strictly between 0 and 90 degrees (0 is a tube, 90 a flat floor)"
    )]
    Angle(f64),
}

/// A container: its kind, its walls in the periodic box's frame, and the
/// parry3d shape they come from.
#[derive(Debug, Clone, PartialEq)]
pub struct Container {
    kind: ContainerKind,
    walls: Arc<[Wall]>,
    /// The shape in the box's frame: its side faces are the walls; its top
    /// (at [`Container::TOP`]) and bottom (the base) are not walls.
    solid: Option<Arc<Solid>>,
    /// The solid's side faces as parry3d triangles, for distances.
    sides: Arc<[Triangle]>,
    /// Where the container's frame starts in the box (x and y).
    origin: [f64; 2],
    /// The period of the box the container needs.
    period: f64,
}

impl Default for Container {
    fn default() -> Self {
        Self::periodic()
    }
}

impl Container {
    /// The margin between a container and the box's period, in largest
    /// diameters, on each side: two, so a sphere against one wall is more
    /// than a contact distance from any image of a sphere against the
    /// opposite wall, with room to spare for the grid's searches.
    pub const MARGIN: f64 = 2.0;

    /// The most faces a tube or hopper may have: every segment of the kernel
    /// checks every wall, so their number is kept to what a circle needs.
    pub const MAX_SIDES: u32 = 256;

    /// The height of the solid's top face. The bed is open upward: the top
    /// is not a wall, only where parry3d's shape ends; far above any bed.
    pub const TOP: f64 = 1.0e4;

    /// The periodic bed: no walls.
    pub fn periodic() -> Self {
        Self {
            kind: ContainerKind::Periodic,
            walls: Arc::from(Vec::new()),
            solid: None,
            sides: Arc::from(Vec::new()),
            origin: [0.0, 0.0],
            period: 0.0,
        }
    }

    /// The container of `kind` for spheres of largest diameter
    /// `largest_diameter`, placed in a box of the period
    /// [`Container::period`] with the margin [`Container::MARGIN`].
    pub fn new(kind: ContainerKind, largest_diameter: f64) -> Result<Self, ContainerError> {
        let extent = Self::extent(kind, largest_diameter)?;
        // A slab is periodic in y with its own period; the others get the
        // least that holds them.
        let period = match kind {
            ContainerKind::Slab { period, .. } => period,
            _ => Self::period_for(extent, largest_diameter),
        };
        Self::in_period(kind, period, largest_diameter)
    }

    /// The container of `kind` centred in a box of period `period` (at
    /// least its extent plus [`Container::MARGIN`] largest diameters a
    /// side): how a stored frame's container is rebuilt from its kind and
    /// its box.
    pub fn in_period(
        kind: ContainerKind,
        period: f64,
        largest_diameter: f64,
    ) -> Result<Self, ContainerError> {
        let extent = Self::extent(kind, largest_diameter)?;
        let least = Self::period_for(extent, largest_diameter);
        if kind == ContainerKind::Periodic {
            return Ok(Self::periodic());
        }
        if period.is_nan() || period < least {
            return Err(ContainerError::Period { period, least });
        }
        let c = 0.5 * period;
        let solid = match kind {
            ContainerKind::Periodic => unreachable!("handled above"),
            ContainerKind::Box { width } => {
                let half = 0.5 * width;
                let centre = Vec3::new(c, c, 0.5 * Self::TOP);
                Solid::Cuboid(
                    Cuboid::new(Vector::new(half, half, 0.5 * Self::TOP)),
                    centre,
                )
            }
            // Unbounded in y for parry3d's queries: as long as the top is
            // high, so that its y faces are never the nearest.
            ContainerKind::Slab { width, .. } => {
                let centre = Vec3::new(c, c, 0.5 * Self::TOP);
                Solid::Cuboid(
                    Cuboid::new(Vector::new(0.5 * width, Self::TOP, 0.5 * Self::TOP)),
                    centre,
                )
            }
            ContainerKind::Tube { diameter, sides } => {
                let corner = polygon_corner(diameter, sides);
                stacked_rings(c, sides, &[(0.0, corner), (Self::TOP, corner)])
            }
            ContainerKind::Hopper {
                diameter,
                sides,
                angle,
                height,
            } => {
                let top_diameter = hopper_diameter_at(diameter, angle, height);
                let (low, high) = (
                    polygon_corner(diameter, sides),
                    polygon_corner(top_diameter, sides),
                );
                stacked_rings(c, sides, &[(0.0, low), (height, high), (Self::TOP, high)])
            }
        };
        let origin = match kind {
            ContainerKind::Box { width } => [c - 0.5 * width, c - 0.5 * width],
            ContainerKind::Slab { width, .. } => [c - 0.5 * width, c],
            _ => [c, c],
        };
        Ok(Self::from_solid(kind, solid, origin, period))
    }

    /// The period of the box a container of width `extent` sits in: twice
    /// its width and the margins, so that the minimum image of any two
    /// centres inside is their plain difference (every analysis's distances
    /// are then the container's own) and no sphere touches an image.
    /// Rounded up to a multiple of 1/64, whose short decimal every reader
    /// (a manifest's JSON, a file's metadata) turns back into the same
    /// number.
    fn period_for(extent: f64, largest_diameter: f64) -> f64 {
        (2.0 * (extent + Self::MARGIN * largest_diameter) * 64.0).ceil() / 64.0
    }

    /// The container's width across (its largest, at the corners), after
    /// checking its keys.
    fn extent(kind: ContainerKind, largest_diameter: f64) -> Result<f64, ContainerError> {
        let positive = |key: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(ContainerError::NotPositive { key, value })
            }
        };
        match kind {
            ContainerKind::Periodic => Ok(0.0),
            ContainerKind::Box { width } | ContainerKind::Slab { width, .. } => {
                positive("width", width)?;
                if width < largest_diameter {
                    return Err(ContainerError::BoxTooSmall {
                        width,
                        min: largest_diameter,
                    });
                }
                Ok(width)
            }
            ContainerKind::Tube { diameter, sides } => {
                positive("diameter", diameter)?;
                check_sides(sides)?;
                check_width(diameter, largest_diameter)?;
                Ok(2.0 * polygon_corner(diameter, sides))
            }
            ContainerKind::Hopper {
                diameter,
                sides,
                angle,
                height,
            } => {
                positive("diameter", diameter)?;
                positive("height", height)?;
                check_sides(sides)?;
                check_width(diameter, largest_diameter)?;
                if !(angle > 0.0 && angle < 90.0) {
                    return Err(ContainerError::Angle(angle));
                }
                let top_diameter = hopper_diameter_at(diameter, angle, height);
                Ok(2.0 * polygon_corner(top_diameter, sides))
            }
        }
    }

    fn from_solid(kind: ContainerKind, solid: Solid, origin: [f64; 2], period: f64) -> Self {
        // A slab's cuboid has faces across y too; they are not walls.
        let y_walls = !matches!(kind, ContainerKind::Slab { .. });
        let walls = side_planes(&solid, y_walls);
        let sides = side_triangles(&solid, y_walls);
        Self {
            kind,
            walls: Arc::from(walls),
            sides: Arc::from(sides),
            solid: Some(Arc::new(solid)),
            origin,
            period,
        }
    }

    /// What the scene asked for.
    pub fn kind(&self) -> ContainerKind {
        self.kind
    }

    /// Whether the bed has side walls.
    #[inline]
    pub fn is_walled(&self) -> bool {
        !self.walls.is_empty()
    }

    /// The side walls (empty for the periodic bed).
    #[inline]
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// The parry3d shape, in the box's frame (none for the periodic bed).
    pub fn solid(&self) -> Option<&Solid> {
        self.solid.as_deref()
    }

    /// The solid's side faces as parry3d triangles (none for the periodic
    /// bed): what [`Container::boundary_distance`] measures from, and an
    /// oracle's shapes.
    pub fn side_faces(&self) -> &[Triangle] {
        &self.sides
    }

    /// The period of the box the container sits in (0 for the periodic bed,
    /// whose box the scene gives).
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Where the container's own frame starts in the box: the corner of a
    /// box container, the axis of a tube or hopper.
    pub fn origin(&self) -> [f64; 2] {
        self.origin
    }

    /// The smallest gap of a sphere of radius `r` at `c` to any wall
    /// (infinite without walls).
    #[inline]
    pub fn min_gap(&self, c: &Vec3, r: f64) -> f64 {
        self.walls
            .iter()
            .map(|w| w.gap(c, r))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether a sphere of radius `r` may be at `c`: through no wall,
    /// exactly (touching is allowed). The walls' rule of a trial move, as
    /// [`crate::geometry::overlapping`] is the pairs'.
    #[inline]
    pub fn admits(&self, c: &Vec3, r: f64) -> bool {
        self.walls.iter().all(|w| w.gap(c, r) >= 0.0)
    }

    /// The volume inside the container between heights `lo` and `lo +
    /// width` (`l * l * width` for the periodic bed, `l` its period): what
    /// a slab's volume fraction divides by. Exact for every kind (a
    /// hopper's cross-section grows as the square of the height).
    pub fn layer_volume(&self, lo: f64, width: f64, l: f64) -> f64 {
        match self.kind {
            ContainerKind::Periodic => l * l * width,
            ContainerKind::Hopper {
                diameter,
                sides,
                angle,
                height,
            } => {
                // A(z) = k (a + t z)^2 up to `height`, then constant.
                let t = (angle * PI / 180.0).tan();
                let k = sides as f64 * (PI / sides as f64).tan();
                let a = 0.5 * diameter;
                let cube = |z: f64| (a + t * z).powi(3) / (3.0 * t);
                let hi = lo + width;
                let (l0, l1) = (lo.clamp(0.0, height), hi.clamp(0.0, height));
                let slanted = k * (cube(l1) - cube(l0));
                let above = (hi.max(height) - lo.max(height)).max(0.0);
                slanted + self.area_at(height, l) * above
            }
            _ => self.area_at(lo, l) * width,
        }
    }

    /// The area of the container's cross-section at height `z` (the box's
    /// `L^2` for the periodic bed, `l` its period).
    pub fn area_at(&self, z: f64, l: f64) -> f64 {
        match self.kind {
            ContainerKind::Periodic => l * l,
            ContainerKind::Box { width } => width * width,
            ContainerKind::Slab { width, period } => width * period,
            ContainerKind::Tube { diameter, sides } => polygon_area(diameter, sides),
            ContainerKind::Hopper {
                diameter,
                sides,
                angle,
                height,
            } => {
                let zc = z.clamp(0.0, height);
                polygon_area(hopper_diameter_at(diameter, angle, zc), sides)
            }
        }
    }

    /// The signed distance from `c` to the container's boundary, by
    /// parry3d: positive inside, negative outside, infinite without walls.
    /// The boundary includes the base (a sphere is inside the container
    /// exactly when this is at least its radius); the top, at
    /// [`Container::TOP`], is far above any bed. Whether `c` is inside comes
    /// from the solid; the distance from its side faces as triangles (an
    /// exact projection: parry3d's projection of an interior point onto a
    /// polyhedron's boundary is not, it found 0.898 for a true 1.000).
    pub fn boundary_distance(&self, c: &Vec3) -> f64 {
        let Some(solid) = self.solid() else {
            return f64::INFINITY;
        };
        let p = Vector::new(c.x, c.y, c.z);
        let inside = match solid {
            Solid::Cuboid(cuboid, centre) => {
                cuboid.contains_local_point(p - Vector::new(centre.x, centre.y, centre.z))
            }
            Solid::Polyhedron(poly) => poly.contains_local_point(p),
        };
        let d = self
            .sides
            .iter()
            .map(|t| t.distance_to_local_point(p, false))
            .fold(c.z.abs(), f64::min);
        if inside { d } else { -d }
    }
}

/// A hopper's inner diameter (at its faces) at height `z` up to where its
/// walls turn vertical: `diameter` at the base, widening by 2 tan(angle)
/// per unit height.
fn hopper_diameter_at(diameter: f64, angle: f64, z: f64) -> f64 {
    diameter + 2.0 * z * (angle * PI / 180.0).tan()
}

fn check_sides(sides: u32) -> Result<(), ContainerError> {
    if sides < 3 {
        Err(ContainerError::TooFewSides(sides))
    } else if sides > Container::MAX_SIDES {
        Err(ContainerError::TooManySides(sides))
    } else {
        Ok(())
    }
}

fn check_width(diameter: f64, largest: f64) -> Result<(), ContainerError> {
    if diameter < 2.0 * largest {
        Err(ContainerError::TooNarrow {
            diameter,
            min: 2.0 * largest,
        })
    } else {
        Ok(())
    }
}
