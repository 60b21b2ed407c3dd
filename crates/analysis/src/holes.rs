//! Holes (docs/model.md section 7.6): the empty spheres that touch four packed
//! spheres and overlap none. For equal spheres these are the circumspheres
//! of the Delaunay tetrahedra of the centres, shrunk by the sphere radius
//! 1/2; the periodic images in x and y are triangulated with the box.
//!
//! Where five or more centres are cospherical (an octahedron of FCC, a cube
//! of a simple cubic lattice) the Delaunay triangulation splits one empty
//! sphere into several tetrahedra; adjacent tetrahedra whose circumcentres
//! agree to [`HoleParams::merge_tol`] are one hole. Two holes *overlap* when
//! their centres are closer than the sum of their radii; the connected sets
//! of overlapping holes are the hole clusters.

use crate::delaunay::{self, DelaunayError, NONE};
use crate::slab::{Slab, SlabError};
use crate::union_find::UnionFind;
use packing_core::Packing;
use packing_core::geometry::Vec3;
use packing_core::tolerance::CIRCUMCENTRE_TOL;

/// The radius of the smallest possible hole, the one inside a regular
/// tetrahedron of touching spheres: sqrt(6)/4 - 1/2 (diameter 0.2247).
pub const SMALLEST_HOLE: f64 = 0.112_372_435_695_794_5;

/// Parameters of the holes pass.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct HoleParams {
    /// Margin of the bulk slab (see [`crate::BULK_MARGIN`]); a hole is in the
    /// bulk when its centre is.
    pub margin: f64,
    /// Width of the band of periodic images added around the box before
    /// triangulating, and of the layers kept above and below the slab. A
    /// hole centred in the box and the slab is exact when its circumradius
    /// is below this width (every centre that could lie inside its sphere is
    /// then present); the pass widens the band and triangulates again when a
    /// bulk hole is larger.
    pub image_band: f64,
    /// Circumcentres of adjacent tetrahedra closer than this are the same
    /// hole (cospherical centres).
    pub merge_tol: f64,
}

impl Default for HoleParams {
    /// The usual bulk; a band of 1.5 diameters, twice the circumradius of the
    /// largest holes of loose random packings (about 0.75), so the retry is
    /// rare; merging to [`CIRCUMCENTRE_TOL`].
    fn default() -> Self {
        Self {
            margin: crate::BULK_MARGIN,
            image_band: 1.5,
            merge_tol: CIRCUMCENTRE_TOL,
        }
    }
}

/// Version of what this pass computes (see [`crate::pass`]). 2: only the
/// layers within the image band of the slab are triangulated (the same
/// holes; centres and radii can differ in the last bits).
pub const VERSION: u32 = 2;

/// One hole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hole {
    /// Its centre, x and y in `[0, L)`.
    pub centre: Vec3,
    /// Its radius: the circumradius of its tetrahedra minus 1/2.
    pub radius: f64,
    /// How many Delaunay tetrahedra share its sphere (1 unless cospherical).
    pub tetrahedra: u32,
    /// The cluster it belongs to, numbered from 0 within the frame in the
    /// order of the clusters' first holes.
    pub cluster: u32,
}

/// The holes of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct HoleFrame {
    /// Cycle the frame belongs to.
    pub cycle: u64,
    /// The slab the hole centres are in.
    pub slab: Slab,
    /// The bulk holes, in order of their centres' heights.
    pub holes: Vec<Hole>,
    /// Tetrahedra in the triangulation (with the image band).
    pub tetrahedra: usize,
    /// The image band that was finally used.
    pub image_band: f64,
}

impl HoleFrame {
    /// Sizes of the hole clusters: `sizes[k]` holes in cluster k.
    pub fn cluster_sizes(&self) -> Vec<usize> {
        let n = self.holes.iter().map(|h| h.cluster + 1).max().unwrap_or(0) as usize;
        let mut sizes = vec![0; n];
        for h in &self.holes {
            sizes[h.cluster as usize] += 1;
        }
        sizes
    }

    /// The smallest hole radius, if any hole.
    pub fn smallest(&self) -> Option<f64> {
        self.holes.iter().map(|h| h.radius).reduce(f64::min)
    }
}

/// Why a frame's holes cannot be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HoleError {
    /// No bulk slab.
    #[error(transparent)]
    Slab(#[from] SlabError),
    /// The centres cannot be triangulated (duplicates, NaN). The message
    /// holds the cause, so it is not also a `source` (an error chain would
    /// print it twice).
    #[error("Delaunay triangulation failed: {0}")]
    Delaunay(DelaunayError),
    /// A bulk hole stays larger than the image band after widening it.
    #[error("a bulk hole of circumradius {radius:.3} exceeds the image band {band:.3}")]
    BandTooNarrow {
        /// Circumradius of the hole.
        radius: f64,
        /// The widest band tried.
        band: f64,
    },
}

impl From<DelaunayError> for HoleError {
    fn from(e: DelaunayError) -> Self {
        HoleError::Delaunay(e)
    }
}

/// The centres and their periodic images within `band` of the box in x and
/// y, and within `band` of the slab in z. A hole centred in the box and the
/// slab with a circumradius below `band` has all the centres that could lie
/// inside its sphere in this set, so leaving out the rest (the layers near
/// the base and the open surface, a third of a deep bed) changes no bulk
/// hole and saves their triangulation.
fn with_images(p: &Packing, slab: Slab, band: f64) -> Vec<[f64; 3]> {
    let l = p.bbox.length();
    let mut pts = Vec::with_capacity(p.len() * 2);
    for r in &p.pos {
        if r.z < slab.lo - band || r.z >= slab.hi + band {
            continue;
        }
        for dx in [-1.0, 0.0, 1.0] {
            let x = r.x + dx * l;
            if x < -band || x >= l + band {
                continue;
            }
            for dy in [-1.0, 0.0, 1.0] {
                let y = r.y + dy * l;
                if y < -band || y >= l + band {
                    continue;
                }
                pts.push([x, y, r.z]);
            }
        }
    }
    pts
}

/// The holes whose centres `keep` accepts, from the Delaunay triangulation
/// of `pts`, cospherical tetrahedra merged; clusters not yet labelled.
/// Also returns the number of tetrahedra and the largest circumradius kept.
pub fn holes_of_points(
    pts: &[[f64; 3]],
    keep: impl Fn(&[f64; 3]) -> bool,
    merge_tol: f64,
) -> Result<(Vec<Hole>, usize, f64), DelaunayError> {
    let tr = delaunay::triangulate(pts)?;
    let mut index = vec![NONE; tr.tets.len()];
    let mut spheres: Vec<([f64; 3], f64)> = Vec::new();
    let mut ids: Vec<u32> = Vec::new();
    let mut widest: f64 = 0.0;
    for (t, v) in tr.tets.iter().enumerate() {
        let [a, b, c, d] = v.map(|i| pts[i as usize]);
        let (centre, r) = delaunay::circumsphere(a, b, c, d);
        if keep(&centre) {
            index[t] = spheres.len() as u32;
            spheres.push((centre, r));
            ids.push(t as u32);
            widest = widest.max(r);
        }
    }
    // Cospherical tetrahedra: one hole.
    let mut sets = UnionFind::new(spheres.len());
    for (k, &t) in ids.iter().enumerate() {
        for &n in &tr.neighbours[t as usize] {
            if n == NONE || index[n as usize] == NONE {
                continue;
            }
            let m = index[n as usize] as usize;
            let (c1, c2) = (spheres[k].0, spheres[m].0);
            let d2 = (0..3).map(|a| (c1[a] - c2[a]).powi(2)).sum::<f64>();
            if d2 <= merge_tol * merge_tol {
                sets.union(k as u32, m as u32);
            }
        }
    }
    let mut slot = vec![NONE; spheres.len()];
    let mut holes: Vec<Hole> = Vec::new();
    let mut sums: Vec<[f64; 4]> = Vec::new();
    for (k, &(c, r)) in spheres.iter().enumerate() {
        let root = sets.find(k as u32) as usize;
        if slot[root] == NONE {
            slot[root] = holes.len() as u32;
            holes.push(Hole {
                centre: Vec3::zeros(),
                radius: 0.0,
                tetrahedra: 0,
                cluster: 0,
            });
            sums.push([0.0; 4]);
        }
        let h = slot[root] as usize;
        holes[h].tetrahedra += 1;
        for a in 0..3 {
            sums[h][a] += c[a];
        }
        sums[h][3] += r;
    }
    for (h, s) in holes.iter_mut().zip(&sums) {
        let n = f64::from(h.tetrahedra);
        h.centre = Vec3::new(s[0] / n, s[1] / n, s[2] / n);
        h.radius = s[3] / n - 0.5;
    }
    holes.sort_by(|a, b| {
        (a.centre.z, a.centre.y, a.centre.x)
            .partial_cmp(&(b.centre.z, b.centre.y, b.centre.x))
            .expect("hole centres are finite")
    });
    Ok((holes, tr.tets.len(), widest))
}

/// The bulk holes of `packing` in `slab`, with their clusters; also the
/// number of tetrahedra and the image band used.
pub fn holes_in(
    packing: &Packing,
    slab: Slab,
    params: &HoleParams,
) -> Result<(Vec<Hole>, usize, f64), HoleError> {
    let l = packing.bbox.length();
    let mut band = params.image_band;
    let mut widest = 0.0;
    for _attempt in 0..4 {
        let pts = with_images(packing, slab, band);
        let in_box = |c: &[f64; 3]| {
            c[0] >= 0.0 && c[0] < l && c[1] >= 0.0 && c[1] < l && slab.contains(c[2])
        };
        let (mut holes, tetrahedra, w) = holes_of_points(&pts, in_box, params.merge_tol)?;
        widest = w;
        if widest > band {
            band = 1.25 * widest + 0.25;
            continue;
        }
        label_clusters(packing, &mut holes);
        return Ok((holes, tetrahedra, band));
    }
    Err(HoleError::BandTooNarrow {
        radius: widest,
        band,
    })
}

/// Numbers the clusters of overlapping holes (periodic in x and y), with a
/// cell grid of its own: cells at least 2 r_max wide, so overlapping holes
/// are in the same or adjacent cells.
fn label_clusters(packing: &Packing, holes: &mut [Hole]) {
    if holes.is_empty() {
        return;
    }
    let l = packing.bbox.length();
    let r_max = holes.iter().map(|h| h.radius).fold(0.0, f64::max);
    // Cells twice the radius of all but the largest 1 % of holes: pairs of
    // the others lie in neighbouring cells; each of the large ones is then
    // looked at against a wider block. (Cells sized for the single largest
    // hole would hold three times as many holes each.)
    let r_cut = {
        let mut r: Vec<f64> = holes.iter().map(|h| h.radius).collect();
        let k = (r.len() * 99 / 100).min(r.len() - 1);
        *r.select_nth_unstable_by(k, f64::total_cmp).1
    };
    let cell = (2.0 * r_cut).max(0.05);
    let n = (l / cell).floor() as usize;
    let mut sets = UnionFind::new(holes.len());
    let overlap = |a: &Hole, b: &Hole| {
        let d = packing.bbox.separation(&a.centre, &b.centre);
        d.norm() < a.radius + b.radius
    };
    if n < 3 {
        // Too few cells for distinct neighbours: all pairs.
        for i in 0..holes.len() {
            for j in i + 1..holes.len() {
                if overlap(&holes[i], &holes[j]) {
                    sets.union(i as u32, j as u32);
                }
            }
        }
    } else {
        let side = l / n as f64;
        let z_lo = holes
            .iter()
            .map(|h| h.centre.z)
            .fold(f64::INFINITY, f64::min);
        let z_hi = holes
            .iter()
            .map(|h| h.centre.z)
            .fold(f64::NEG_INFINITY, f64::max);
        let nz = ((z_hi - z_lo) / cell).floor() as usize + 1;
        let cell_of = |h: &Hole| {
            let ix = ((h.centre.x / side) as usize).min(n - 1);
            let iy = ((h.centre.y / side) as usize).min(n - 1);
            let iz = (((h.centre.z - z_lo) / cell) as usize).min(nz - 1);
            (ix, iy, iz)
        };
        let flat = |(ix, iy, iz): (usize, usize, usize)| (iz * n + iy) * n + ix;
        // The holes in cell order (a counting sort, stable), centre and
        // radius side by side, so a cell's candidates are read contiguously.
        let cells: Vec<usize> = holes.iter().map(|h| flat(cell_of(h))).collect();
        let (order, start) = packing_core::grid::counting_order(&cells, n * n * nz);
        let sorted: Vec<(u32, [f64; 4])> = order
            .iter()
            .map(|&i| {
                let h = &holes[i as usize];
                (i, [h.centre.x, h.centre.y, h.centre.z, h.radius])
            })
            .collect();
        // Each pair of neighbouring cells once: the cell itself and the 13
        // neighbours of a half shell, with the periodic shift of the
        // neighbour's holes in x and y.
        let mut half = Vec::with_capacity(13);
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    if (dz, dy, dx) > (0, 0, 0) {
                        half.push((dx, dy, dz));
                    }
                }
            }
        }
        // Cell i + d, |d| < n, wrapped once, with the shift of its holes.
        let wrap = |i: usize, d: i64| -> (usize, f64) {
            let j = i as i64 + d;
            if j < 0 {
                ((j + n as i64) as usize, -l)
            } else if j as usize >= n {
                (j as usize - n, l)
            } else {
                (j as usize, 0.0)
            }
        };
        let close = |a: &[f64; 4], b: &[f64; 4], wx: f64, wy: f64| {
            let (dx, dy, dz) = (b[0] + wx - a[0], b[1] + wy - a[1], b[2] - a[2]);
            let reach = a[3] + b[3];
            dx * dx + dy * dy + dz * dz < reach * reach
        };
        for iz in 0..nz {
            for iy in 0..n {
                for ix in 0..n {
                    let c = flat((ix, iy, iz));
                    let here = &sorted[start[c]..start[c + 1]];
                    for (k, (i, p)) in here.iter().enumerate() {
                        for (j, q) in &here[k + 1..] {
                            if close(p, q, 0.0, 0.0) {
                                sets.union(*i, *j);
                            }
                        }
                    }
                    for &(dx, dy, dz) in &half {
                        let z = iz as i64 + dz;
                        if z < 0 || z >= nz as i64 {
                            continue;
                        }
                        let ((jx, wx), (jy, wy)) = (wrap(ix, dx), wrap(iy, dy));
                        let c2 = flat((jx, jy, z as usize));
                        let there = &sorted[start[c2]..start[c2 + 1]];
                        for (i, p) in here {
                            for (j, q) in there {
                                if close(p, q, wx, wy) {
                                    sets.union(*i, *j);
                                }
                            }
                        }
                    }
                }
            }
        }
        // The holes larger than the cells: against every hole that could reach
        // them, in a block of cells wide enough for r_i + r_max.
        for (i, h) in holes.iter().enumerate() {
            if h.radius <= r_cut {
                continue;
            }
            let (ix, iy, iz) = cell_of(h);
            let k = ((h.radius + r_max) / side.min(cell)).ceil() as i64;
            if 2 * k + 1 > n as i64 {
                for (j, other) in holes.iter().enumerate() {
                    if j != i && overlap(h, other) {
                        sets.union(i as u32, j as u32);
                    }
                }
                continue;
            }
            let p = [h.centre.x, h.centre.y, h.centre.z, h.radius];
            for dz in -k..=k {
                let z = iz as i64 + dz;
                if z < 0 || z >= nz as i64 {
                    continue;
                }
                for dy in -k..=k {
                    let (jy, wy) = wrap(iy, dy);
                    for dx in -k..=k {
                        let (jx, wx) = wrap(ix, dx);
                        let c = flat((jx, jy, z as usize));
                        for (j, q) in &sorted[start[c]..start[c + 1]] {
                            if *j as usize != i && close(&p, q, wx, wy) {
                                sets.union(i as u32, *j);
                            }
                        }
                    }
                }
            }
        }
    }
    let mut label = vec![NONE; holes.len()];
    let mut next = 0;
    for (i, h) in holes.iter_mut().enumerate() {
        let root = sets.find(i as u32) as usize;
        if label[root] == NONE {
            label[root] = next;
            next += 1;
        }
        h.cluster = label[root];
    }
}

/// The holes pass.
#[derive(Debug, Clone)]
pub struct Holes {
    params: HoleParams,
    rows: Vec<HoleFrame>,
}

impl Holes {
    /// A new pass.
    pub fn new(params: HoleParams) -> Self {
        Self {
            params,
            rows: Vec::new(),
        }
    }

    /// Finds the bulk holes of one frame.
    pub fn accumulate(&mut self, cycle: u64, packing: &Packing) -> Result<(), HoleError> {
        let slab = Slab::bulk(packing, self.params.margin)?;
        let (holes, tetrahedra, image_band) = holes_in(packing, slab, &self.params)?;
        self.rows.push(HoleFrame {
            cycle,
            slab,
            holes,
            tetrahedra,
            image_band,
        });
        Ok(())
    }

    /// Appends the frames of a pass run on later frames.
    pub fn merge(&mut self, other: Holes) {
        self.rows.extend(other.rows);
    }

    /// The per-frame results, in the order accumulated.
    pub fn finish(self) -> Vec<HoleFrame> {
        self.rows
    }
}

/// A disc cut from a sphere or a hole by a vertical plane y = y0: for
/// pictures of the hole structure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliceDisc {
    /// A hole (else a sphere).
    pub hole: bool,
    /// The sphere's id, or the hole's index in its frame.
    pub id: u32,
    /// Position of the disc's centre in the plane.
    pub x: f64,
    /// Height of the disc's centre.
    pub z: f64,
    /// Radius of the disc.
    pub radius: f64,
}

/// The discs that the plane y = `y0` cuts from the spheres of `packing` and
/// from `holes` (minimum image in y).
pub fn slice(packing: &Packing, holes: &[Hole], y0: f64) -> Vec<SliceDisc> {
    let l = packing.bbox.length();
    let dy = |y: f64| {
        let d = y - y0;
        d - l * (d / l).round()
    };
    let mut out = Vec::new();
    for (i, p) in packing.pos.iter().enumerate() {
        let d = dy(p.y);
        if d.abs() < 0.5 {
            out.push(SliceDisc {
                hole: false,
                id: i as u32,
                x: p.x,
                z: p.z,
                radius: (0.25 - d * d).sqrt(),
            });
        }
    }
    for (i, h) in holes.iter().enumerate() {
        let d = dy(h.centre.y);
        if d.abs() < h.radius {
            out.push(SliceDisc {
                hole: true,
                id: i as u32,
                x: h.centre.x,
                z: h.centre.z,
                radius: (h.radius * h.radius - d * d).sqrt(),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use packing_core::{PeriodicBox, Support};

    /// A lattice of touching spheres (nearest-neighbour distance 1) filling
    /// an integer-periodic box in x and y, `layers` layers high from z = 0.5.
    fn packing_of(l: f64, pts: Vec<Vec3>) -> Packing {
        let mut p = Packing::new(PeriodicBox::new(l).unwrap());
        for r in pts {
            p.push(r, Support::None);
        }
        p
    }

    /// FCC with (001) layers: conventional cube a = sqrt 2, `k` cells
    /// across. Returns the packing and the slab of the middle cells.
    fn fcc(k: usize, layers: usize) -> Packing {
        let a = 2f64.sqrt();
        let mut pts = Vec::new();
        for iz in 0..layers {
            for ix in 0..k {
                for iy in 0..k {
                    for (bx, by, bz) in [
                        (0.0, 0.0, 0.0),
                        (0.5, 0.5, 0.0),
                        (0.5, 0.0, 0.5),
                        (0.0, 0.5, 0.5),
                    ] {
                        // Shifted off the box edges so that no hole centre
                        // falls on x = 0 or y = 0 (up to rounding).
                        pts.push(Vec3::new(
                            0.1 + (ix as f64 + bx) * a,
                            0.13 + (iy as f64 + by) * a,
                            0.5 + (iz as f64 + bz) * a,
                        ));
                    }
                }
            }
        }
        packing_of(k as f64 * a, pts)
    }

    /// HCP: triangular layers of touching spheres, ABAB stacked sqrt(2/3)
    /// apart, `n` x `n` spheres a layer.
    fn hcp_layers(n: usize, layers: usize) -> Vec<Vec3> {
        let h = (2.0f64 / 3.0).sqrt();
        let s3 = 3f64.sqrt();
        let mut pts = Vec::new();
        for iz in 0..layers {
            let shift = if iz % 2 == 0 {
                (0.0, 0.0)
            } else {
                (0.5, s3 / 6.0)
            };
            for j in 0..n {
                for i in 0..n {
                    let x = i as f64 + 0.5 * (j % 2) as f64 + shift.0;
                    let y = j as f64 * s3 / 2.0 + shift.1;
                    pts.push(Vec3::new(x, y, 0.5 + iz as f64 * h));
                }
            }
        }
        pts
    }

    fn counts(holes: &[Hole]) -> (usize, usize, usize) {
        let tet = sqrt6_4();
        let oct = (2f64.sqrt() - 1.0) / 2.0;
        let mut c = (0, 0, 0);
        for h in holes {
            if (h.radius - tet).abs() < 1e-9 {
                c.0 += 1;
            } else if (h.radius - oct).abs() < 1e-9 {
                c.1 += 1;
            } else {
                c.2 += 1;
            }
        }
        c
    }

    fn sqrt6_4() -> f64 {
        6f64.sqrt() / 4.0 - 0.5
    }

    #[test]
    fn smallest_hole_constant() {
        assert!((SMALLEST_HOLE - sqrt6_4()).abs() < 1e-16);
    }

    /// FCC has two tetrahedral holes (radius sqrt6/4 - 1/2) and one
    /// octahedral hole ((sqrt2 - 1)/2) per sphere; the octahedra are six
    /// cospherical centres, so each must come out as one hole. Counted in
    /// a slab of whole conventional cells: 4 spheres, 8 tetrahedral and 4
    /// octahedral holes per cell.
    #[test]
    fn fcc_holes_have_the_two_radii_in_the_right_numbers() {
        let (k, layers) = (3, 6);
        let p = fcc(k, layers);
        let a = 2f64.sqrt();
        // Two whole cells in z, away from the base and the top; the bounds
        // avoid hole centres (at multiples of a/4 from 0.5).
        let slab = Slab {
            lo: 0.5 + 2.0 * a + 0.1,
            hi: 0.5 + 4.0 * a + 0.1,
        };
        let (holes, _, _) = holes_in(&p, slab, &HoleParams::default()).unwrap();
        let cells = k * k * 2;
        let (t, o, other) = counts(&holes);
        assert_eq!(
            (t, o, other),
            (8 * cells, 4 * cells, 0),
            "tetrahedral, octahedral, other"
        );
        for h in &holes {
            let expect = if h.tetrahedra == 1 { 1 } else { 4 };
            assert_eq!(h.tetrahedra, expect, "{h:?}");
            assert!(h.centre.x >= 0.0 && h.centre.x < p.bbox.length());
        }
        // A tetrahedral hole (0.112) and its octahedral neighbour (0.207)
        // are a sqrt(3) / 4 = 0.612 apart: they do not overlap, so every
        // hole of FCC is a cluster of its own.
        let f = HoleFrame {
            cycle: 0,
            slab,
            holes,
            tetrahedra: 0,
            image_band: 1.5,
        };
        assert!(f.cluster_sizes().iter().all(|&s| s == 1));
        assert!((f.smallest().unwrap() - sqrt6_4()).abs() < 1e-12);
    }

    /// HCP has the same holes as FCC, two tetrahedral and one octahedral per
    /// sphere. A triangular layer is not periodic in a square box, so the
    /// lattice is finite and its holes are counted in a central region far
    /// from its hull.
    #[test]
    fn hcp_holes_have_the_two_radii_in_the_right_numbers() {
        let (n, layers) = (14, 8);
        let pts = hcp_layers(n, layers);
        let h = (2.0f64 / 3.0).sqrt();
        // Layers 3..5 (two A-B periods of holes between layer 2 and 6).
        let slab = Slab {
            lo: 0.5 + 2.0 * h + 1e-3,
            hi: 0.5 + 6.0 * h + 1e-3,
        };
        // Central region in x, y: whole periods of the lattice (1 in x,
        // sqrt 3 in y), bounds away from hole and sphere positions.
        let s3 = 3f64.sqrt();
        let (x0, y0) = (3.0 + 0.01, 2.0 * s3 + 0.01);
        let inside = |v: &Vec3| v.x >= x0 && v.x < x0 + 6.0 && v.y >= y0 && v.y < y0 + 3.0 * s3;
        let raw: Vec<[f64; 3]> = pts.iter().map(|v| [v.x, v.y, v.z]).collect();
        let keep = |c: &[f64; 3]| inside(&Vec3::new(c[0], c[1], c[2])) && slab.contains(c[2]);
        let (central, _, _) = holes_of_points(&raw, keep, CIRCUMCENTRE_TOL).unwrap();
        let spheres = pts
            .iter()
            .filter(|v| inside(v) && slab.contains(v.z))
            .count();
        let (t, o, other) = counts(&central);
        assert_eq!(other, 0, "radii other than the two lattice holes");
        assert_eq!(t, 2 * spheres, "tetrahedral holes per sphere");
        assert_eq!(o, spheres, "octahedral holes per sphere");
    }

    /// Simple cubic: each cube's eight centres are cospherical, one hole of
    /// radius sqrt3/2 - 1/2 per cube, found across the periodic boundary.
    #[test]
    fn simple_cubic_has_one_hole_per_cube() {
        let (k, layers) = (4, 7);
        let mut pts = Vec::new();
        for iz in 0..layers {
            for ix in 0..k {
                for iy in 0..k {
                    pts.push(Vec3::new(ix as f64, iy as f64, 0.5 + iz as f64));
                }
            }
        }
        let p = packing_of(k as f64, pts);
        let slab = Slab { lo: 2.5, hi: 5.5 };
        let (holes, _, _) = holes_in(&p, slab, &HoleParams::default()).unwrap();
        assert_eq!(holes.len(), k * k * 3, "one hole per cube");
        let r = 3f64.sqrt() / 2.0 - 0.5;
        for h in &holes {
            assert!((h.radius - r).abs() < 1e-12, "{h:?}");
            // Each cube is split into 5 or 6 tetrahedra.
            assert!((5..=6).contains(&h.tetrahedra), "{h:?}");
            let fx = h.centre.x - h.centre.x.floor();
            assert!((fx - 0.5).abs() < 1e-12, "{h:?}");
        }
        // Neighbouring cube holes are 1 apart with radii 0.366: they do not
        // overlap (0.732 < 1), so every hole is its own cluster.
        let f = HoleFrame {
            cycle: 0,
            slab,
            holes,
            tetrahedra: 0,
            image_band: 1.5,
        };
        assert_eq!(f.cluster_sizes(), vec![1; k * k * 3]);
    }

    /// Clusters across the periodic boundary: two chains of overlapping
    /// holes placed by hand.
    #[test]
    fn clusters_join_across_the_boundary() {
        let p = packing_of(4.0, vec![]);
        let mk = |x: f64, y: f64, r: f64| Hole {
            centre: Vec3::new(x, y, 10.0),
            radius: r,
            tetrahedra: 1,
            cluster: 0,
        };
        let mut holes = vec![
            mk(0.1, 1.0, 0.2),
            mk(3.8, 1.0, 0.2),
            mk(2.0, 2.0, 0.3),
            mk(2.0, 2.5, 0.3),
            mk(2.0, 3.5, 0.1),
        ];
        label_clusters(&p, &mut holes);
        let c: Vec<u32> = holes.iter().map(|h| h.cluster).collect();
        assert_eq!(c, vec![0, 0, 1, 1, 2]);
    }

    /// The cell-grid path against all pairs, on many random holes in a box
    /// wide enough for the grid (periodic boundary included), with a few
    /// holes larger than the cells.
    #[test]
    fn cluster_grid_matches_all_pairs() {
        let p = packing_of(6.0, vec![]);
        let mut r = packing_core::test_util::lcg(7);
        let mut holes: Vec<Hole> = (0..400)
            .map(|_| Hole {
                centre: Vec3::new(6.0 * r(), 6.0 * r(), 3.0 + 4.0 * r()),
                // Mostly small, a few large ones (which the grid handles
                // separately).
                radius: if r() < 0.01 {
                    0.4 + 0.3 * r()
                } else {
                    0.05 + 0.25 * r()
                },
                tetrahedra: 1,
                cluster: 0,
            })
            .collect();
        // Large holes at the low edges, whose partners lie across the
        // boundary several cells away.
        for (x, y, z, r) in [
            (0.05, 3.0, 5.0, 0.65),
            (3.0, 0.05, 4.0, 0.6),
            (0.1, 0.1, 6.0, 0.7),
        ] {
            holes.push(Hole {
                centre: Vec3::new(x, y, z),
                radius: r,
                tetrahedra: 1,
                cluster: 0,
            });
        }
        label_clusters(&p, &mut holes);
        // Brute force: union over all overlapping pairs, labelled the same
        // way (clusters numbered in the order of their first hole).
        let mut sets = UnionFind::new(holes.len());
        for i in 0..holes.len() {
            for j in i + 1..holes.len() {
                let d = p.bbox.separation(&holes[i].centre, &holes[j].centre).norm();
                if d < holes[i].radius + holes[j].radius {
                    sets.union(i as u32, j as u32);
                }
            }
        }
        let mut label = vec![NONE; holes.len()];
        let mut next = 0;
        let mut expect = Vec::new();
        for i in 0..holes.len() {
            let root = sets.find(i as u32) as usize;
            if label[root] == NONE {
                label[root] = next;
                next += 1;
            }
            expect.push(label[root]);
        }
        let got: Vec<u32> = holes.iter().map(|h| h.cluster).collect();
        assert_eq!(got, expect);
        assert!(
            next > 20 && next < 390,
            "a mix of joined and single holes: {next} clusters"
        );
    }

    /// A large hole joined to one only across the boundary, several cells
    /// away (the cells are sized by the many tiny holes elsewhere).
    #[test]
    fn a_large_hole_reaches_across_the_boundary() {
        let p = packing_of(6.0, vec![]);
        let mk = |x: f64, y: f64, z: f64, r: f64| Hole {
            centre: Vec3::new(x, y, z),
            radius: r,
            tetrahedra: 1,
            cluster: 0,
        };
        let mut holes: Vec<Hole> = (0..300)
            .map(|k| mk(0.2 * (k % 30) as f64, 0.2 * (k / 30) as f64, 20.0, 0.05))
            .collect();
        holes.push(mk(0.05, 3.0, 5.0, 0.65));
        // Partners as small as the cells' holes: only the large hole's own
        // search can find them.
        holes.push(mk(5.4, 3.0, 5.0, 0.05));
        holes.push(mk(5.4, 3.0, 6.0, 0.05));
        label_clusters(&p, &mut holes);
        let c: Vec<u32> = holes[300..].iter().map(|h| h.cluster).collect();
        assert_eq!(c[0], c[1], "the pair 0.65 apart across x = 0 overlaps");
        assert_ne!(c[0], c[2], "the hole above it does not");
    }

    #[test]
    fn slice_cuts_spheres_and_holes() {
        let p = packing_of(
            4.0,
            vec![Vec3::new(1.0, 3.9, 1.0), Vec3::new(2.0, 1.0, 1.0)],
        );
        let holes = [Hole {
            centre: Vec3::new(1.0, 0.1, 2.0),
            radius: 0.3,
            tetrahedra: 1,
            cluster: 0,
        }];
        let s = slice(&p, &holes, 0.0);
        assert_eq!(s.len(), 2);
        assert!(!s[0].hole && (s[0].radius - (0.25f64 - 0.01).sqrt()).abs() < 1e-12);
        assert!(s[1].hole && (s[1].radius - (0.09f64 - 0.01).sqrt()).abs() < 1e-12);
    }
}
