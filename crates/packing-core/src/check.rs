//! Invariant checks from positions alone: no overlap, every sphere stable.
//!
//! These never look at stored supports: contacts are recomputed from the
//! centres ([`CellGrid::for_each_contact`]), so a check of a file cannot be fooled by
//! support columns that disagree with the positions.

use crate::container::touches_wall;
use crate::geometry::on_base;
use crate::grid::CellGrid;
use crate::packing::Packing;
use crate::stability;
use crate::tolerance::OVERLAP_TOL;

/// One overlapping pair, or a sphere overlapping the base (`j` and `wall`
/// both `None`) or a wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Overlap {
    /// The first sphere.
    pub i: u32,
    /// The second sphere, or `None` for the base or a wall.
    pub j: Option<u32>,
    /// The wall (index into the container's walls), if it is one.
    pub wall: Option<u16>,
    /// How far the pair is inside contact: the sum of the radii minus the
    /// distance, or the radius minus `z`.
    pub depth: f64,
}

impl std::fmt::Display for Overlap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.j, self.wall) {
            (Some(j), _) => write!(
                f,
                "spheres {} and {j} overlap by {:.3e}",
                self.i, self.depth
            ),
            (None, Some(w)) => write!(
                f,
                "sphere {} overlaps wall {w} by {:.3e}",
                self.i, self.depth
            ),
            (None, None) => write!(
                f,
                "sphere {} overlaps the base by {:.3e}",
                self.i, self.depth
            ),
        }
    }
}

/// What a check found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CheckReport {
    /// Spheres checked.
    pub spheres: usize,
    /// Touching pairs (sphere-sphere, within the contact tolerance).
    pub contacts: usize,
    /// Spheres touching the base.
    pub on_base: usize,
    /// Sphere-wall contacts (within the contact tolerance).
    pub wall_contacts: usize,
    /// Spheres that parry3d finds outside the container by more than
    /// [`OVERLAP_TOL`] (an oracle independent of the walls' planes), with
    /// how far.
    pub outside: Vec<(u32, f64)>,
    /// Overlaps beyond [`OVERLAP_TOL`].
    pub overlaps: Vec<Overlap>,
    /// Spheres that are not stable, with their number of contacts.
    pub unstable: Vec<(u32, usize)>,
    /// Largest sum of the radii minus the distance over all pairs closer
    /// than that (0 if none).
    pub max_depth: f64,
    /// Non-finite positions.
    pub non_finite: Vec<u32>,
}

impl CheckReport {
    /// Whether nothing overlaps and every sphere is stable.
    pub fn is_ok(&self) -> bool {
        self.overlaps.is_empty()
            && self.unstable.is_empty()
            && self.non_finite.is_empty()
            && self.outside.is_empty()
    }
}

/// Checks overlaps only (valid at any phase of a cycle).
pub fn check_overlaps(packing: &Packing) -> CheckReport {
    check(packing, false)
}

/// Checks overlaps and the stability of every sphere (after a deposit or a
/// stabilization).
pub fn check_packing(packing: &Packing) -> CheckReport {
    check(packing, true)
}

fn check(packing: &Packing, stability_too: bool) -> CheckReport {
    let mut rep = CheckReport {
        spheres: packing.len(),
        ..Default::default()
    };
    for (i, p) in packing.pos.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            rep.non_finite.push(i as u32);
        }
    }
    if !rep.non_finite.is_empty() {
        return rep;
    }
    let grid = CellGrid::from_packing(packing);
    let mut normals = Vec::new();
    for i in 0..packing.len() {
        let p = packing.pos[i];
        let r = packing.radius[i];
        normals.clear();
        grid.for_each_contact(p, r, i as u32, |j, q, d, sigma| {
            let depth = sigma - d;
            if depth > rep.max_depth {
                rep.max_depth = depth;
            }
            if depth > OVERLAP_TOL && (j as usize) > i {
                rep.overlaps.push(Overlap {
                    i: i as u32,
                    j: Some(j),
                    wall: None,
                    depth,
                });
            }
            if (j as usize) > i {
                rep.contacts += 1;
            }
            normals.push((p - q).normalize());
        });
        let base_depth = r - p.z;
        if base_depth > OVERLAP_TOL {
            rep.overlaps.push(Overlap {
                i: i as u32,
                j: None,
                wall: None,
                depth: base_depth,
            });
        }
        let sphere_contacts = normals.len();
        for (k, w) in packing.container.walls().iter().enumerate() {
            let gap = w.gap(&p, r);
            if -gap > OVERLAP_TOL {
                rep.overlaps.push(Overlap {
                    i: i as u32,
                    j: None,
                    wall: Some(k as u16),
                    depth: -gap,
                });
            }
            if touches_wall(gap) {
                rep.wall_contacts += 1;
                normals.push(w.normal);
            }
        }
        if packing.container.is_walled() {
            let out = r - packing.container.boundary_distance(&p);
            if out > OVERLAP_TOL {
                rep.outside.push((i as u32, out));
            }
        }
        let on_base = on_base(p.z, r);
        if on_base {
            rep.on_base += 1;
        }
        if stability_too && !stability::is_stable(&normals, sphere_contacts, on_base) {
            rep.unstable.push((i as u32, normals.len()));
        }
    }
    rep
}
