//! A bed against its container's walls (docs/model.md section 7.11): the
//! volume fraction against the distance from the nearest wall, where hard
//! spheres layer, and the contacts with walls counted apart from the
//! contacts between spheres.
//!
//! **Distance from the wall.** A centre's distance `s` from the nearest
//! wall plane (the kernel's planes). In a box or a tube, the points at
//! distances in `[a, b)` from the walls make a shell between two regular
//! polygons of the container's shape (its inner parallel bodies), whose
//! area is exact. A sphere's volume in a shell is its slab-cut volume
//! along the nearest wall's normal (exact against one flat wall; near a
//! box's corners or a polygon's edges, where two walls are nearly as
//! close, an approximation, which is why the profile stops a diameter short
//! of the middle, where the shells curve as tightly as a sphere). Spheres
//! are taken whole where their centres
//! lie in the bulk slab, as the layering is horizontal and the slab tall.
//! A hopper's walls are not vertical: its shells are not prisms, and it
//! has no profile.

use crate::slab::Slab;
use crate::volume::sphere_volume_between;
use packing_core::container::touches_wall;
use packing_core::{CellGrid, ContainerKind, Packing};
use std::f64::consts::PI;

/// The width of a shell of the profile, in diameters: a twentieth, fine
/// enough to resolve the first layering peak (about a diameter wide).
pub const SHELL: f64 = 0.05;

/// One shell of the profile of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shell {
    /// The shell's distances from the wall, `[lo, lo + SHELL)`.
    pub lo: f64,
    /// The volume fraction in the shell.
    pub phi: f64,
    /// The centres in the shell per unit volume, times the unit sphere's
    /// volume `pi / 6` (the volume fraction the centres alone would make).
    pub centres: f64,
}

/// The contacts of a frame's bulk spheres, with walls counted apart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallContacts {
    /// Spheres whose centres lie in the bulk slab.
    pub spheres: usize,
    /// Their mean number of sphere contacts.
    pub sphere_contacts: f64,
    /// Their mean number of wall contacts.
    pub wall_contacts: f64,
    /// The fraction of them touching a wall.
    pub at_wall: f64,
    /// The mean sphere contacts of those touching a wall.
    pub sphere_contacts_at_wall: f64,
    /// The mean sphere contacts of the others.
    pub sphere_contacts_inside: f64,
}

/// The area of the container's cross-section at distance at least `s`
/// from every wall, if the container has vertical walls.
fn inner_area(kind: ContainerKind, s: f64) -> Option<f64> {
    match kind {
        ContainerKind::Box { width } => Some((width - 2.0 * s).max(0.0).powi(2)),
        ContainerKind::Slab { width, period } => Some((width - 2.0 * s).max(0.0) * period),
        ContainerKind::Tube { diameter, sides } => {
            let apothem = (0.5 * diameter - s).max(0.0);
            Some(sides as f64 * apothem * apothem * (PI / sides as f64).tan())
        }
        ContainerKind::Periodic | ContainerKind::Hopper { .. } => None,
    }
}

/// The distance of the centre `c` from the nearest wall.
fn wall_distance(p: &Packing, i: usize) -> f64 {
    p.container.min_gap(&p.pos[i], 0.0)
}

/// The volume fraction against the distance from the nearest wall, in
/// shells of [`SHELL`] from the wall to a diameter short of the container's
/// middle, over the
/// spheres whose centres lie in `slab`. Empty for a periodic bed or a
/// hopper.
pub fn wall_profile(p: &Packing, slab: Slab) -> Vec<Shell> {
    let kind = p.container.kind();
    let across = match kind {
        ContainerKind::Box { width } | ContainerKind::Slab { width, .. } => width,
        ContainerKind::Tube { diameter, .. } => diameter,
        ContainerKind::Periodic | ContainerKind::Hopper { .. } => return Vec::new(),
    };
    // Up to a diameter short of the middle: nearer the axis the shells curve
    // as tightly as a sphere, and the slab cut stops being a fair share.
    let shells = ((0.5 * across - 1.0) / SHELL).floor().max(0.0) as usize;
    let (mut volume, mut centres) = (vec![0.0; shells], vec![0usize; shells]);
    for i in 0..p.len() {
        if !slab.contains(p.pos[i].z) {
            continue;
        }
        let (s, r) = (wall_distance(p, i), p.radius[i]);
        let k0 = ((s - r) / SHELL).floor().max(0.0) as usize;
        let k1 = (((s + r) / SHELL).floor() as usize).min(shells.saturating_sub(1));
        for (k, v) in volume.iter_mut().enumerate().take(k1 + 1).skip(k0) {
            let lo = k as f64 * SHELL;
            *v += sphere_volume_between(s, r, lo, lo + SHELL);
        }
        let k = (s / SHELL).floor() as usize;
        if k < shells {
            centres[k] += 1;
        }
    }
    let height = slab.thickness();
    (0..shells)
        .map(|k| {
            let lo = k as f64 * SHELL;
            let area =
                inner_area(kind, lo).unwrap_or(0.0) - inner_area(kind, lo + SHELL).unwrap_or(0.0);
            let shell = area * height;
            Shell {
                lo,
                phi: volume[k] / shell,
                centres: centres[k] as f64 * PI / 6.0 / shell,
            }
        })
        .collect()
}

/// The contacts of the spheres whose centres lie in `slab`, sphere
/// contacts and wall contacts apart.
pub fn wall_contacts(p: &Packing, slab: Slab) -> WallContacts {
    let grid = CellGrid::from_packing(p);
    let (mut spheres, mut sphere_sum, mut wall_sum, mut at_wall) = (0usize, 0usize, 0usize, 0usize);
    let (mut at_wall_sum, mut inside_sum) = (0usize, 0usize);
    for i in 0..p.len() {
        let c = p.pos[i];
        if !slab.contains(c.z) {
            continue;
        }
        let r = p.radius[i];
        let mut with_spheres = 0;
        grid.for_each_contact(c, r, i as u32, |_, _, _, _| with_spheres += 1);
        let with_walls = p
            .container
            .walls()
            .iter()
            .filter(|w| touches_wall(w.gap(&c, r)))
            .count();
        spheres += 1;
        sphere_sum += with_spheres;
        wall_sum += with_walls;
        if with_walls > 0 {
            at_wall += 1;
            at_wall_sum += with_spheres;
        } else {
            inside_sum += with_spheres;
        }
    }
    let per = |sum: usize, count: usize| {
        if count > 0 {
            sum as f64 / count as f64
        } else {
            f64::NAN
        }
    };
    WallContacts {
        spheres,
        sphere_contacts: per(sphere_sum, spheres),
        wall_contacts: per(wall_sum, spheres),
        at_wall: per(at_wall, spheres),
        sphere_contacts_at_wall: per(at_wall_sum, at_wall),
        sphere_contacts_inside: per(inside_sum, spheres - at_wall),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use packing_core::geometry::Vec3;
    use packing_core::{Container, Support};

    /// A layer of spheres on the base of a box, touching the wall x = x0:
    /// the profile's first shells hold their volume, with the shells'
    /// areas exact; their contacts with the wall are counted apart.
    #[test]
    fn a_row_against_a_wall_fills_the_first_shells() {
        let c = Container::new(ContainerKind::Box { width: 6.0 }, 1.0).unwrap();
        let [x0, y0] = c.origin();
        let mut p = Packing::in_container(c).unwrap();
        // Four in a row along the wall x = x0, clear of the walls in y.
        for k in 0..4 {
            p.push(Vec3::new(x0 + 0.5, y0 + 1.5 + k as f64, 0.5), Support::Base);
        }
        let slab = Slab { lo: 0.0, hi: 1.0 };
        let prof = wall_profile(&p, slab);
        assert_eq!(prof.len(), 40);
        // The spheres' whole volume, summed over the shells' volumes.
        let total: f64 = prof
            .iter()
            .map(|s| {
                s.phi
                    * (inner_area(p.container.kind(), s.lo).unwrap()
                        - inner_area(p.container.kind(), s.lo + SHELL).unwrap())
            })
            .sum();
        assert!((total - 4.0 * PI / 6.0).abs() < 1e-9, "{total}");
        assert!(prof[25].phi == 0.0 && prof[5].phi > 0.0);
        // All four centres in the shell [0.5, 0.55).
        assert!(prof[10].centres > 0.0 && prof.iter().filter(|s| s.centres > 0.0).count() == 1);
        let wc = wall_contacts(&p, slab);
        assert_eq!(wc.spheres, 4);
        assert!((wc.wall_contacts - 1.0).abs() < 1e-12, "{wc:?}");
        assert!((wc.sphere_contacts - 6.0 / 4.0).abs() < 1e-12, "{wc:?}");
        assert_eq!(wc.at_wall, 1.0);
    }
}
