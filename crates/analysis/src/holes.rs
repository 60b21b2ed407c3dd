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

mod clusters;
use clusters::label_clusters;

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
    /// Spheres other than unit ones: between four of unequal sizes the hole
    /// is the sphere tangent to all four, which the Delaunay triangulation
    /// of the centres (exact for equal spheres) does not give.
    #[error("{UNIT_ONLY}")]
    Sizes,
}

/// Why a bed in a container has no holes table.
pub const PERIODIC_ONLY: &str = "holes are computed in the periodic box: the Delaunay triangulation of a container's centres would hold cells against the walls, whose empty space is no hole of the packing";

/// Why a bed with sizes has no holes table.
pub const UNIT_ONLY: &str = "holes are computed between spheres of the unit diameter only: between four spheres of unequal sizes the hole is the sphere tangent to all four, which needs the additively weighted Delaunay triangulation (the Delaunay triangulation of the centres this pass builds is exact only for equal spheres)";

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
        if !packing.all_unit() {
            return Err(HoleError::Sizes);
        }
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
mod tests;
