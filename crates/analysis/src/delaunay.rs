//! Delaunay triangulation of points in three dimensions, for the holes pass.
//!
//! Incremental Bowyer–Watson: points are inserted in the order of a Morton
//! (Z-order) curve, so that each is found by a short walk from the previous
//! one; each insertion removes the tetrahedra whose circumsphere strictly
//! contains the new point (the *conflict* region) and joins the new point to
//! the boundary of that cavity. Every decision goes through Shewchuk's exact
//! predicates (`robust::orient3d`, `robust::insphere`), so the combinatorics
//! never depend on rounding.
//!
//! **Degenerate (cospherical) input.** A tetrahedron is in conflict only if
//! the point is *strictly* inside its circumsphere. With that rule the cavity
//! is star-shaped from the new point even when five or more points are
//! cospherical (a point on the shared face's plane inside one circumsphere is
//! inside the neighbour's too), so every new tetrahedron has a strictly
//! positive volume and the result is *a* Delaunay triangulation: where points
//! are cospherical (a cube of a simple cubic lattice, an octahedron of FCC)
//! it splits the common empty sphere into several tetrahedra that share it.
//! No symbolic perturbation is needed for that; the holes pass merges such
//! tetrahedra back into one hole.
//!
//! The points are enclosed in a large auxiliary tetrahedron whose four
//! corners are removed at the end. A tetrahedron of the result is a Delaunay
//! tetrahedron of the points (its circumsphere holds no point); near the
//! convex hull a few Delaunay tetrahedra whose huge circumspheres would reach
//! the auxiliary corners can be missing. Interior tetrahedra with small
//! circumspheres, the only ones a hole can come from, are all there.

use robust::{Coord3D, insphere, orient3d};

/// No tetrahedron: the outside of the hull.
pub const NONE: u32 = u32::MAX;

/// Why points cannot be triangulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DelaunayError {
    /// A coordinate is NaN or infinite.
    #[error("point {index} has a non-finite coordinate")]
    NonFinite {
        /// Index of the point.
        index: usize,
    },
    /// Two points coincide.
    #[error("points {first} and {second} coincide")]
    Duplicate {
        /// The point already inserted.
        first: usize,
        /// The point that repeats it.
        second: usize,
    },
    /// Fewer than four points, or all of them coplanar.
    #[error("no tetrahedron: fewer than four points, or all coplanar")]
    Flat,
    /// The cavity of a point lost its consistency: the exact predicates are
    /// exact only when their products do not underflow, which subnormal
    /// coordinates (below 2.2e-308) make them do.
    #[error(
        "the triangulation became inconsistent at point {index} (coordinates too small for the exact predicates, such as subnormal numbers)"
    )]
    Inconsistent {
        /// Index of the point being inserted.
        index: usize,
    },
}

/// A Delaunay triangulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Triangulation {
    /// Each tetrahedron's vertices (indices into the input points), ordered
    /// so that `robust::orient3d` of them is positive.
    pub tets: Vec<[u32; 4]>,
    /// `neighbours[t][k]` is the tetrahedron across the face of `t` opposite
    /// its vertex `k`, or [`NONE`] on the hull.
    pub neighbours: Vec<[u32; 4]>,
}

#[derive(Debug, Clone, Copy)]
struct Tet {
    v: [u32; 4],
    n: [u32; 4],
}

/// A face of the cavity's boundary: the new tetrahedron's vertices (the old
/// one's with vertex `k` replaced by the new point), the tetrahedron outside
/// and which of its faces is the shared one.
#[derive(Debug, Clone, Copy)]
struct BoundaryFace {
    v: [u32; 4],
    k: usize,
    outside: u32,
    outside_face: usize,
}

#[inline]
fn c3(p: &[f64; 3]) -> Coord3D<f64> {
    Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

/// Spreads the low 10 bits of `x` to every third bit.
#[inline]
fn spread(mut x: u64) -> u64 {
    x &= 0x3ff;
    x = (x | (x << 16)) & 0x0300_00ff;
    x = (x | (x << 8)) & 0x0300_f00f;
    x = (x | (x << 4)) & 0x030c_30c3;
    (x | (x << 2)) & 0x0924_9249
}

struct Builder {
    /// Four auxiliary corners, then the input points.
    pts: Vec<[f64; 3]>,
    tets: Vec<Tet>,
    free: Vec<u32>,
    /// Per tetrahedron: `2 g` in conflict with insertion `g`, `2 g + 1`
    /// tested and not in conflict.
    stamp: Vec<u32>,
    generation: u32,
    last: u32,
    walk_state: u64,
    stack: Vec<u32>,
    cavity: Vec<u32>,
    boundary: Vec<BoundaryFace>,
    /// Open-addressing table of the cavity's edges: (key, tet, face,
    /// insertion that wrote the slot). Stale slots count as empty, so the
    /// table is never cleared.
    edges: Vec<(u64, u32, u32, u32)>,
}

impl Builder {
    fn orient(&self, v: [u32; 4]) -> f64 {
        let p = &self.pts;
        orient3d(
            c3(&p[v[0] as usize]),
            c3(&p[v[1] as usize]),
            c3(&p[v[2] as usize]),
            c3(&p[v[3] as usize]),
        )
    }

    fn in_conflict(&self, t: u32, q: usize) -> bool {
        let p = &self.pts;
        let v = self.tets[t as usize].v;
        insphere(
            c3(&p[v[0] as usize]),
            c3(&p[v[1] as usize]),
            c3(&p[v[2] as usize]),
            c3(&p[v[3] as usize]),
            c3(&p[q]),
        ) > 0.0
    }

    fn alloc(&mut self, tet: Tet) -> u32 {
        if let Some(t) = self.free.pop() {
            self.tets[t as usize] = tet;
            t
        } else {
            self.tets.push(tet);
            self.stamp.push(0);
            self.tets.len() as u32 - 1
        }
    }

    /// The tetrahedron that contains point `q` (closed), by a visibility
    /// walk from the last one made; faces are tried from a varying start so
    /// the walk cannot cycle.
    fn locate(&mut self, q: usize) -> u32 {
        let mut t = self.last;
        let mut steps = 0usize;
        'walk: loop {
            steps += 1;
            if steps > 4 * self.tets.len() + 16 {
                return self.locate_by_scan(q);
            }
            self.walk_state ^= self.walk_state << 13;
            self.walk_state ^= self.walk_state >> 7;
            self.walk_state ^= self.walk_state << 17;
            let start = (self.walk_state >> 32) as usize;
            let tet = self.tets[t as usize];
            for j in 0..4 {
                let k = (start + j) & 3;
                let mut v = tet.v;
                v[k] = q as u32;
                if self.orient(v) < 0.0 {
                    let next = tet.n[k];
                    if next != NONE {
                        t = next;
                        continue 'walk;
                    }
                }
            }
            return t;
        }
    }

    fn locate_by_scan(&self, q: usize) -> u32 {
        (0..self.tets.len() as u32)
            .find(|&t| {
                let tet = self.tets[t as usize];
                tet.v[0] != NONE
                    && (0..4).all(|k| {
                        let mut v = tet.v;
                        v[k] = q as u32;
                        self.orient(v) >= 0.0
                    })
            })
            .unwrap_or(self.last)
    }

    /// Inserts point `q`: removes the tetrahedra in conflict with it and
    /// joins it to the boundary of that cavity.
    fn insert(&mut self, q: usize) -> Result<(), DelaunayError> {
        let t0 = self.locate(q);
        if !self.in_conflict(t0, q) {
            return Err(self.duplicate_of(t0, q));
        }
        self.dig_cavity(t0, q)?;
        for i in 0..self.cavity.len() {
            let c = self.cavity[i];
            self.tets[c as usize].v = [NONE; 4];
            self.free.push(c);
        }
        self.fill_cavity();
        Ok(())
    }

    /// The error of a point `q` inside (or on) tetrahedron `t0` but not
    /// strictly inside its circumsphere: only a vertex of it can be there.
    fn duplicate_of(&self, t0: u32, q: usize) -> DelaunayError {
        let v = self.tets[t0 as usize].v;
        let first = v
            .iter()
            .copied()
            .find(|&w| self.pts[w as usize] == self.pts[q])
            .unwrap_or(v[0]);
        DelaunayError::Duplicate {
            first: first as usize - 4,
            second: q - 4,
        }
    }

    /// Collects the conflict region of `q` from `t0` into `cavity`, and the
    /// faces of its boundary into `boundary`.
    fn dig_cavity(&mut self, t0: u32, q: usize) -> Result<(), DelaunayError> {
        self.generation += 1;
        let (hit, miss) = (2 * self.generation, 2 * self.generation + 1);
        self.stack.clear();
        self.cavity.clear();
        self.boundary.clear();
        self.stamp[t0 as usize] = hit;
        self.stack.push(t0);
        while let Some(c) = self.stack.pop() {
            self.cavity.push(c);
            let tet = self.tets[c as usize];
            for k in 0..4 {
                let nb = tet.n[k];
                let conflict = if nb == NONE {
                    false
                } else if self.stamp[nb as usize] == hit {
                    continue;
                } else if self.stamp[nb as usize] == miss {
                    false
                } else if self.in_conflict(nb, q) {
                    self.stamp[nb as usize] = hit;
                    self.stack.push(nb);
                    continue;
                } else {
                    self.stamp[nb as usize] = miss;
                    false
                };
                debug_assert!(!conflict);
                let outside_face = if nb == NONE {
                    0
                } else {
                    let n = self.tets[nb as usize].n;
                    // Symmetric adjacency, unless underflow fooled a predicate.
                    (0..4)
                        .find(|&f| n[f] == c)
                        .ok_or(DelaunayError::Inconsistent { index: q - 4 })?
                };
                let mut v = tet.v;
                v[k] = q as u32;
                self.boundary.push(BoundaryFace {
                    v,
                    k,
                    outside: nb,
                    outside_face,
                });
            }
        }
        Ok(())
    }

    /// Makes a new tetrahedron of each boundary face and links them to the
    /// outside and to each other.
    fn fill_cavity(&mut self) {
        // Room for every edge (1.5 per face) at a load of at most 1/4.
        let need = (6 * self.boundary.len()).next_power_of_two().max(64);
        if self.edges.len() < need {
            self.edges = vec![(0, 0, 0, 0); need];
        }
        // Hash into the first `need` slots only: a small table stays in cache
        // even after one large cavity made the vector long.
        let mask = need - 1;
        for i in 0..self.boundary.len() {
            let f = self.boundary[i];
            let mut n = [NONE; 4];
            n[f.k] = f.outside;
            let t = self.alloc(Tet { v: f.v, n });
            if f.outside != NONE {
                self.tets[f.outside as usize].n[f.outside_face] = t;
            }
            // The three faces through the new point: the one opposite
            // position j holds the new point and the edge of the two other
            // old vertices; the new tetrahedron on that edge is the neighbour.
            for j in 0..4 {
                if j == f.k {
                    continue;
                }
                self.link_edge(t, f, j, mask);
            }
            self.last = t;
        }
    }

    /// Links the new tetrahedron `t` (of face `f`) across its face opposite
    /// position `j` to the other new tetrahedron on that face's old edge,
    /// through the edge table (the first `mask + 1` slots).
    fn link_edge(&mut self, t: u32, f: BoundaryFace, j: usize, mask: usize) {
        let stamp = self.generation;
        let (a, b) = {
            let mut e = [0u32; 2];
            let mut m = 0;
            for (s, &w) in f.v.iter().enumerate() {
                if s != j && s != f.k {
                    e[m] = w;
                    m += 1;
                }
            }
            (e[0].min(e[1]), e[0].max(e[1]))
        };
        let key = (u64::from(a) << 32) | u64::from(b);
        let mut h = (key.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40) as usize & mask;
        loop {
            let e = self.edges[h];
            if e.3 != stamp {
                self.edges[h] = (key, t, j as u32, stamp);
                break;
            }
            if e.0 == key {
                // The edge's second face: link, and leave the slot
                // (an edge is on exactly two new tetrahedra).
                self.tets[t as usize].n[j] = e.1;
                self.tets[e.1 as usize].n[e.2 as usize] = t;
                break;
            }
            h = (h + 1) & mask;
        }
    }
}

/// The Delaunay triangulation of `points`.
pub fn triangulate(points: &[[f64; 3]]) -> Result<Triangulation, DelaunayError> {
    if let Some(index) = points.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(DelaunayError::NonFinite { index });
    }
    if points.len() < 4 {
        return Err(DelaunayError::Flat);
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let extent = (0..3).map(|a| hi[a] - lo[a]).fold(1.0f64, f64::max);
    let centre = [0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a]));
    // The corners of a regular tetrahedron whose inscribed sphere (radius
    // s / sqrt 3) is well outside the points' bounding sphere (radius
    // extent sqrt 3 / 2): with s = 5 extent every corner is more than
    // 1.9 extent from every point. Nearer corners would leave out more hull
    // tetrahedra; farther ones make the predicates near the hull fall back
    // to exact arithmetic more often (a measured 7 % of the time at 30).
    let s = 5.0 * extent;
    let corners = [
        [1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
    ]
    .map(|d: [f64; 3]| [0, 1, 2].map(|a| centre[a] + s * d[a]));
    let mut pts = Vec::with_capacity(points.len() + 4);
    pts.extend_from_slice(&corners);
    pts.extend_from_slice(points);
    let mut b = Builder {
        pts,
        tets: Vec::with_capacity(7 * points.len() + 16),
        free: Vec::new(),
        stamp: Vec::with_capacity(7 * points.len() + 16),
        generation: 0,
        last: 0,
        walk_state: 0x9e37_79b9_7f4a_7c15,
        stack: Vec::new(),
        cavity: Vec::new(),
        boundary: Vec::new(),
        edges: Vec::new(),
    };
    let mut first = [0u32, 1, 2, 3];
    if b.orient(first) < 0.0 {
        first.swap(0, 1);
    }
    b.tets.push(Tet {
        v: first,
        n: [NONE; 4],
    });
    b.stamp.push(0);

    // Morton order of the points quantized to 1024 levels per axis; ties
    // (and equal keys) broken by index, so the order is deterministic.
    let scale = 1023.0 / extent;
    let mut order: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let q = [0, 1, 2].map(|a| ((p[a] - lo[a]) * scale) as u64);
            (
                spread(q[0]) | (spread(q[1]) << 1) | (spread(q[2]) << 2),
                i as u32,
            )
        })
        .collect();
    order.sort_unstable();
    for &(_, i) in &order {
        b.insert(i as usize + 4)?;
    }

    // Keep the tetrahedra of input points only; renumber them.
    let mut new_id = vec![NONE; b.tets.len()];
    let mut tets = Vec::new();
    for (t, tet) in b.tets.iter().enumerate() {
        if tet.v[0] != NONE && tet.v.iter().all(|&w| w >= 4) {
            new_id[t] = tets.len() as u32;
            tets.push(tet.v.map(|w| w - 4));
        }
    }
    if tets.is_empty() {
        return Err(DelaunayError::Flat);
    }
    let neighbours = b
        .tets
        .iter()
        .enumerate()
        .filter(|(t, _)| new_id[*t] != NONE)
        .map(|(_, tet)| {
            tet.n
                .map(|n| if n == NONE { NONE } else { new_id[n as usize] })
        })
        .collect();
    Ok(Triangulation { tets, neighbours })
}

/// Centre and radius of the sphere through the four points `a, b, c, d`
/// (infinite radius if they are coplanar).
pub fn circumsphere(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> ([f64; 3], f64) {
    let sub = |p: [f64; 3], q: [f64; 3]| [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
    let dot = |p: [f64; 3], q: [f64; 3]| p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
    let cross = |p: [f64; 3], q: [f64; 3]| {
        [
            p[1] * q[2] - p[2] * q[1],
            p[2] * q[0] - p[0] * q[2],
            p[0] * q[1] - p[1] * q[0],
        ]
    };
    let (u, v, w) = (sub(b, a), sub(c, a), sub(d, a));
    let (vw, wu, uv) = (cross(v, w), cross(w, u), cross(u, v));
    let det = 2.0 * dot(u, vw);
    if det == 0.0 {
        return ([f64::NAN; 3], f64::INFINITY);
    }
    let (nu, nv, nw) = (dot(u, u), dot(v, v), dot(w, w));
    let off = [0, 1, 2].map(|k| (nu * vw[k] + nv * wu[k] + nw * uv[k]) / det);
    (
        [a[0] + off[0], a[1] + off[1], a[2] + off[2]],
        dot(off, off).sqrt(),
    )
}

#[cfg(test)]
mod tests;
