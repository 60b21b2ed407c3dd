//! A container's parry3d shape and what the kernel and the checks take from
//! it: its side faces as planes and as triangles.

use super::{Container, Wall};
use crate::geometry::Vec3;
use parry3d_f64::math::Vector;
use parry3d_f64::shape::{ConvexPolyhedron, Cuboid, Triangle};
use std::f64::consts::PI;

/// The parry3d shape of a container, placed in the box's frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Solid {
    /// A cuboid centred at `centre`.
    Cuboid(Cuboid, Vec3),
    /// A convex polyhedron, in the box's frame.
    Polyhedron(ConvexPolyhedron),
}

/// The distance from a regular `sides`-gon's centre to its corners when its
/// faces touch the circle of diameter `diameter`.
pub(super) fn polygon_corner(diameter: f64, sides: u32) -> f64 {
    0.5 * diameter / (PI / sides as f64).cos()
}

/// The area of that polygon.
pub(super) fn polygon_area(diameter: f64, sides: u32) -> f64 {
    let apothem = 0.5 * diameter;
    sides as f64 * apothem * apothem * (PI / sides as f64).tan()
}

/// The convex polyhedron of regular `sides`-gons about the axis `(c, c)`,
/// one per `(height, corner distance)` of `rings`, bottom to top, joined
/// face to face: a prism (two rings) or a frustum under a prism (three).
/// Built from its faces (parry3d's `from_convex_mesh`), which it merges into
/// polygons, rather than from a hull search over coplanar rings.
pub(super) fn stacked_rings(c: f64, sides: u32, rings: &[(f64, f64)]) -> Solid {
    let n = sides as usize;
    let points: Vec<Vector> = rings
        .iter()
        .flat_map(|&(z, corner)| {
            (0..n).map(move |k| {
                let a = 2.0 * PI * k as f64 / n as f64;
                Vector::new(c + corner * a.cos(), c + corner * a.sin(), z)
            })
        })
        .collect();
    let id = |ring: usize, k: usize| (ring * n + k % n) as u32;
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    // Faces wound counter-clockwise seen from outside.
    for k in 1..n - 1 {
        triangles.push([id(0, 0), id(0, k + 1), id(0, k)]);
    }
    let last = rings.len() - 1;
    for k in 1..n - 1 {
        triangles.push([id(last, 0), id(last, k), id(last, k + 1)]);
    }
    for ring in 0..last {
        for k in 0..n {
            let (a0, a1) = (id(ring, k), id(ring, k + 1));
            let (b0, b1) = (id(ring + 1, k), id(ring + 1, k + 1));
            triangles.push([a0, a1, b1]);
            triangles.push([a0, b1, b0]);
        }
    }
    Solid::Polyhedron(
        ConvexPolyhedron::from_convex_mesh(points, &triangles)
            .expect("stacked regular polygons make a convex polyhedron"),
    )
}

/// The side faces of a solid (not its base or top) as triangles, fanned
/// from each face's first corner.
pub(super) fn side_triangles(solid: &Solid, y_walls: bool) -> Vec<Triangle> {
    match solid {
        Solid::Cuboid(cuboid, centre) => {
            let h = cuboid.half_extents;
            let corner =
                |sx: f64, sy: f64, z: f64| Vector::new(centre.x + sx * h.x, centre.y + sy * h.y, z);
            let (lo, hi) = (0.0, Container::TOP);
            let quads = [
                [(-1.0, -1.0), (1.0, -1.0)],
                [(1.0, -1.0), (1.0, 1.0)],
                [(1.0, 1.0), (-1.0, 1.0)],
                [(-1.0, 1.0), (-1.0, -1.0)],
            ];
            // The faces across y are the first and the third.
            quads
                .iter()
                .enumerate()
                .filter(|(k, _)| y_walls || k % 2 == 1)
                .map(|(_, q)| q)
                .flat_map(|[(ax, ay), (bx, by)]| {
                    let (a0, b0) = (corner(*ax, *ay, lo), corner(*bx, *by, lo));
                    let (a1, b1) = (corner(*ax, *ay, hi), corner(*bx, *by, hi));
                    [Triangle::new(a0, b0, b1), Triangle::new(a0, b1, a1)]
                })
                .collect()
        }
        Solid::Polyhedron(poly) => poly
            .faces()
            .iter()
            .filter(|f| f.normal.z.abs() < 1.0 - 1e-9)
            .flat_map(|f| {
                let first = f.first_vertex_or_edge as usize;
                let ids =
                    &poly.vertices_adj_to_face()[first..first + f.num_vertices_or_edges as usize];
                let pt = |k: usize| poly.points()[ids[k] as usize];
                (1..ids.len() - 1).map(move |k| Triangle::new(pt(0), pt(k), pt(k + 1)))
            })
            .collect(),
    }
}

/// The side faces of a solid as inward planes. The base (normal -z) and the
/// top (+z) are not walls. A normal component below round-off of the
/// hull's cross products (1e-12) is set to 0, so that a vertical wall is
/// exactly vertical and a fall never meets it.
pub(super) fn side_planes(solid: &Solid, y_walls: bool) -> Vec<Wall> {
    let faces: Vec<(Vec3, Vec3)> = match solid {
        Solid::Cuboid(cuboid, centre) => {
            let h = cuboid.half_extents;
            [Vec3::x(), -Vec3::x(), Vec3::y(), -Vec3::y()]
                .into_iter()
                .take(if y_walls { 4 } else { 2 })
                .map(|n| {
                    let point = centre + n.component_mul(&Vec3::new(h.x, h.y, h.z));
                    (n, point)
                })
                .collect()
        }
        Solid::Polyhedron(poly) => poly
            .faces()
            .iter()
            .map(|f| {
                let v = poly.vertices_adj_to_face()[f.first_vertex_or_edge as usize];
                let p = poly.points()[v as usize];
                (
                    Vec3::new(f.normal.x, f.normal.y, f.normal.z),
                    Vec3::new(p.x, p.y, p.z),
                )
            })
            .collect(),
    };
    faces
        .into_iter()
        .filter(|(n, _)| n.z.abs() < 1.0 - 1e-9)
        .map(|(outward, point)| {
            let mut n = -outward;
            for k in 0..3 {
                if n[k].abs() < 1e-12 {
                    n[k] = 0.0;
                }
            }
            let n = n.normalize();
            Wall {
                normal: n,
                offset: n.dot(&point),
            }
        })
        .collect()
}
