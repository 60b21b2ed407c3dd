//! Pair distributions (docs/model.md section 7.4): h(r) over pairs in a
//! horizontal slab one diameter thick (|z_ij| < 1/2), as a function of the
//! horizontal separation r; g(z) over pairs in a vertical cylinder of one
//! sphere's cross-section (horizontal separation below 1/2), as a function
//! of the vertical separation |z|.
//!
//! The first sphere of a pair is a bulk sphere; its partner is any sphere.
//! Both are normalized by what uncorrelated spheres with the same height
//! profile would give, so they tend to 1 at large separation: for h, sphere
//! i's partners in the height window spread uniformly over the box's area;
//! for g, the spheres at height z_i +/- z spread uniformly over it. Minimum
//! image in x and y; r goes up to `r_max` ([`R_MAX`] = 10 by default) or
//! L / 2, whichever is smaller.

use crate::slab::{Slab, SlabError};
use packing_core::Packing;
use std::f64::consts::PI;

/// The bins of the pair loop: width `bin`, `nr` bins of horizontal
/// separation (the slab) and `nz` of vertical separation (the cylinder).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PairBins {
    pub(crate) bin: f64,
    pub(crate) nr: usize,
    pub(crate) nz: usize,
}

/// Where a pair falls: its bin of horizontal separation if it is in the
/// horizontal slab (|z_ij| < 1/2), its bin of |z_ij| if it is in the
/// vertical cylinder (horizontal separation below 1/2); `None` outside, or
/// beyond the last bin.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PairBin {
    pub(crate) slab: Option<usize>,
    pub(crate) cylinder: Option<usize>,
}

/// The spheres of a packing binned into columns of the x-y cross-section
/// (m x m columns of width L / m >= 1), each column's spheres in order of
/// height: the partners a pair loop needs, in a slab one diameter thick out
/// to some radius or in a cylinder of radius 1/2, are height ranges of a
/// few columns, found by binary search.
struct Columns {
    m: usize,
    width: f64,
    /// `ids[start[c]..start[c + 1]]`: column c's spheres, by height.
    start: Vec<usize>,
    ids: Vec<u32>,
    z: Vec<f64>,
}

impl Columns {
    fn of(p: &Packing) -> Self {
        let l = p.bbox.length();
        let m = (l.floor() as usize).max(1);
        let width = l / m as f64;
        let cell = |v: f64| ((v / width) as usize).min(m - 1);
        let column: Vec<usize> = p.pos.iter().map(|r| cell(r.x) * m + cell(r.y)).collect();
        let (mut ids, start) = packing_core::grid::counting_order(&column, m * m);
        for c in 0..m * m {
            ids[start[c]..start[c + 1]]
                .sort_unstable_by(|&a, &b| p.pos[a as usize].z.total_cmp(&p.pos[b as usize].z));
        }
        let z = ids.iter().map(|&i| p.pos[i as usize].z).collect();
        Self {
            m,
            width,
            start,
            ids,
            z,
        }
    }

    /// Pushes onto `out` every sphere of every column that may hold a
    /// centre within horizontal distance `reach` of `r` (minimum image;
    /// each column once), whose height is within `dz` of `r.z`. A superset:
    /// a cell of slack on each side and 1e-9 in height, so that round-off in
    /// the binning never loses a partner; the caller decides each pair.
    fn gather(&self, r: &packing_core::geometry::Vec3, reach: f64, dz: f64, out: &mut Vec<u32>) {
        let m = self.m as isize;
        let cells = (reach / self.width).ceil() as isize + 1;
        // The columns along one axis: all of them when the reach wraps
        // round the box, else those within `cells` of the point's.
        let span = |v: f64| {
            let c = ((v / self.width) as isize).min(m - 1);
            let (first, count) = if 2 * cells + 1 >= m {
                (0, m)
            } else {
                (c - cells, 2 * cells + 1)
            };
            (0..count).map(move |k| (first + k).rem_euclid(m) as usize)
        };
        let (lo, hi) = (r.z - dz - 1e-9, r.z + dz + 1e-9);
        let ys = span(r.y);
        for cx in span(r.x) {
            for cy in ys.clone() {
                let c = cx * self.m + cy;
                let z = &self.z[self.start[c]..self.start[c + 1]];
                let (a, b) = (
                    z.partition_point(|&v| v < lo),
                    z.partition_point(|&v| v <= hi),
                );
                out.extend_from_slice(&self.ids[self.start[c] + a..self.start[c] + b]);
            }
        }
    }
}

/// The pair loop of h(r), g(z) (this pass) and H(r), G(z)
/// ([`crate::displacement`]): for every bulk sphere i of `p`, in index order,
/// `first(i)`, then `pair(i, j, bins)` for every other sphere j that falls
/// in a bin of the slab or of the cylinder, in index order, with the bins
/// of `r_ij` under the minimum image. The partners come from [`Columns`]
/// and are sorted by index, so the calls (and any sum over them) are those
/// of a loop over every j, which the tests check.
pub(crate) fn for_each_bulk_pair(
    p: &Packing,
    slab: &Slab,
    bins: PairBins,
    mut first: impl FnMut(usize),
    mut pair_of: impl FnMut(usize, usize, PairBin),
) {
    let columns = Columns::of(p);
    let mut partners: Vec<u32> = Vec::new();
    for (i, ri) in p.pos.iter().enumerate() {
        if !slab.contains(ri.z) {
            continue;
        }
        first(i);
        partners.clear();
        columns.gather(ri, bins.nr as f64 * bins.bin, 0.5, &mut partners);
        columns.gather(ri, 0.5, bins.nz as f64 * bins.bin, &mut partners);
        partners.sort_unstable();
        partners.dedup();
        for &j in &partners {
            let j = j as usize;
            if i == j {
                continue;
            }
            if let Some(pair) = bin_of(p, ri, &p.pos[j], bins) {
                pair_of(i, j, pair);
            }
        }
    }
}

/// The bins of the pair of centres `ri`, `rj`, or None when it is in none.
fn bin_of(
    p: &Packing,
    ri: &packing_core::geometry::Vec3,
    rj: &packing_core::geometry::Vec3,
    bins: PairBins,
) -> Option<PairBin> {
    let d = p.bbox.separation(ri, rj);
    let t = (d.x * d.x + d.y * d.y).sqrt();
    let mut pair = PairBin {
        slab: None,
        cylinder: None,
    };
    if d.z.abs() < 0.5 {
        let k = (t / bins.bin) as usize;
        if k < bins.nr {
            pair.slab = Some(k);
        }
    }
    if t < 0.5 {
        let k = (d.z.abs() / bins.bin) as usize;
        if k < bins.nz {
            pair.cylinder = Some(k);
        }
    }
    (pair.slab.is_some() || pair.cylinder.is_some()).then_some(pair)
}

/// The loop [`for_each_bulk_pair`] must equal: every bulk i against every
/// other sphere, in index order.
#[cfg(test)]
pub(crate) fn every_bulk_pair(
    p: &Packing,
    slab: &Slab,
    bins: PairBins,
    mut first: impl FnMut(usize),
    mut pair_of: impl FnMut(usize, usize, PairBin),
) {
    for (i, ri) in p.pos.iter().enumerate() {
        if !slab.contains(ri.z) {
            continue;
        }
        first(i);
        for (j, rj) in p.pos.iter().enumerate() {
            if i != j
                && let Some(pair) = bin_of(p, ri, rj, bins)
            {
                pair_of(i, j, pair);
            }
        }
    }
}

/// The totals over the bulk spheres i of `p` behind the ideal-gas
/// expectations: the spheres j != i with z_j in [z_i - 1/2, z_i + 1/2),
/// and, for each of `nz` bins [a, b) = [k bin, (k + 1) bin), the spheres
/// j != i with z_j in [z_i + a, z_i + b) plus those in (z_i - b, z_i - a]
/// (how |z_j - z_i| falls into [a, b) on either side; a j at exactly z_i
/// counts on both sides, as it always has). Each is a sum over i of a
/// count below a threshold z_i + delta, and the thresholds grow with
/// z_i: one merge of the sorted heights a threshold, O(N) each, in place
/// of a binary search per sphere and bin (2e10 steps a frame at 1e6
/// spheres). The thresholds are the sums a per-sphere count would form,
/// so the totals are its counts added up (the tests check).
fn ideal_totals(p: &Packing, slab: &Slab, bin: f64, nz: usize) -> (u64, Vec<u64>) {
    let mut all: Vec<f64> = p.pos.iter().map(|q| q.z).collect();
    all.sort_by(f64::total_cmp);
    let bulk: Vec<f64> = all.iter().copied().filter(|&z| slab.contains(z)).collect();
    ideal_totals_between(&all, &bulk, true, bin, nz)
}

/// The totals of [`ideal_totals`] for the bulk spheres at the sorted
/// heights `bulk` against the partners at the sorted heights `all`;
/// `same` when the bulk spheres are among the partners (each sphere is
/// then taken out of its own counts).
pub(crate) fn ideal_totals_between(
    all: &[f64],
    bulk: &[f64],
    same: bool,
    bin: f64,
    nz: usize,
) -> (u64, Vec<u64>) {
    // Sum over bulk z of #{w < z + delta}, or with `upper` #{w <= z - delta}.
    let below = |delta: f64, upper: bool| -> u64 {
        let (mut at, mut sum) = (0usize, 0u64);
        for &z in bulk {
            if upper {
                let t = z - delta;
                while at < all.len() && all[at] <= t {
                    at += 1;
                }
            } else {
                let t = z + delta;
                while at < all.len() && all[at] < t {
                    at += 1;
                }
            }
            sum += at as u64;
        }
        sum
    };
    let n_self = if same { bulk.len() as u64 } else { 0 };
    let window = below(0.5, false) - below(-0.5, false) - n_self;
    let lower: Vec<u64> = (0..=nz).map(|k| below(k as f64 * bin, false)).collect();
    let upper: Vec<u64> = (0..=nz).map(|k| below(k as f64 * bin, true)).collect();
    let at_height = (0..nz)
        .map(|k| {
            // Sphere i itself sits in the first bin of both sides.
            let self_in = if k == 0 { 2 * n_self } else { 0 };
            lower[k + 1] - lower[k] + upper[k] - upper[k + 1] - self_in
        })
        .collect();
    (window, at_height)
}

/// Parameters of the pair-distribution pass.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PairParams {
    /// Bin width in r and z. The height of the contact peak depends on it.
    pub bin: f64,
    /// Largest vertical separation for g(z).
    pub z_max: f64,
    /// Largest horizontal separation for h(r), at most L / 2.
    pub r_max: f64,
    /// Margin of the bulk slab (see [`crate::BULK_MARGIN`]).
    pub margin: f64,
}

impl Default for PairParams {
    /// Bins of 0.02 diameters (fine enough to resolve the contact peak, coarse
    /// enough for a 1300-sphere bed), g(z) out to 5 diameters, the usual bulk.
    fn default() -> Self {
        Self {
            bin: 0.02,
            z_max: 5.0,
            r_max: R_MAX,
            margin: crate::BULK_MARGIN,
        }
    }
}

/// The default largest horizontal separation of h(r) and H(r): L / 2 in
/// the paper's box (L = 8), 10 diameters in larger ones. Order in a random
/// packing is gone within a few diameters (h is 1 to the noise from about
/// 4 on in the paper's bed), and out to L / 2 a sphere's partners in the
/// slab grow as L^2: 4e4 a sphere at L = 222 (1e6 spheres), 4e10 pairs a
/// frame.
pub const R_MAX: f64 = 10.0;

/// Version of what this pass computes (see [`crate::pass`]). 2: the
/// `contact_bin` column marks the bin of h(1) and g(1). 3: the expectations
/// are exact integer totals times one factor a bin, no longer a sum of
/// each sphere's rounded terms (the last bits of h and g change).
pub const VERSION: u32 = 3;

/// h(r) and g(z) accumulated over frames.
#[derive(Debug, Clone, PartialEq)]
pub struct PairDistributions {
    /// The parameters used.
    pub params: PairParams,
    /// Bin centres of r (h) and of z (g).
    pub r: Vec<f64>,
    /// h(r).
    pub h: Vec<f64>,
    /// Bin centres of |z|.
    pub z: Vec<f64>,
    /// g(z).
    pub g: Vec<f64>,
    /// Frames accumulated.
    pub frames: usize,
}

/// The pair-distribution pass: counts and their ideal-gas expectations.
#[derive(Debug, Clone)]
pub struct Pairs {
    params: PairParams,
    r_max: Option<f64>,
    h_count: Vec<f64>,
    h_ideal: Vec<f64>,
    g_count: Vec<f64>,
    g_ideal: Vec<f64>,
    frames: usize,
}

impl Pairs {
    /// A new pass.
    pub fn new(params: PairParams) -> Self {
        let nz = (params.z_max / params.bin).ceil() as usize;
        Self {
            params,
            r_max: None,
            h_count: Vec::new(),
            h_ideal: Vec::new(),
            g_count: vec![0.0; nz],
            g_ideal: vec![0.0; nz],
            frames: 0,
        }
    }

    /// Adds one frame (all frames must share the box).
    pub fn accumulate(&mut self, p: &Packing) -> Result<(), SlabError> {
        let slab = Slab::bulk(p, self.params.margin)?;
        let l = p.bbox.length();
        let bin = self.params.bin;
        let r_max = *self.r_max.get_or_insert(self.params.r_max.min(0.5 * l));
        let nr = (r_max / bin).floor() as usize;
        if self.h_count.len() < nr {
            self.h_count.resize(nr, 0.0);
            self.h_ideal.resize(nr, 0.0);
        }
        let nz = self.g_count.len();
        // The box's area, or a container's cross-section at the slab's
        // middle (no correction for the shell the walls exclude).
        let area = p.cross_section(0.5 * (slab.lo + slab.hi));
        let cyl = PI * 0.25 / area; // cross-section of the cylinder over the box area
        let bins = PairBins { bin, nr, nz };
        // The expectations, as exact integer totals over the bulk spheres
        // times one factor a bin (so the order of the spheres does not
        // change a bit): for h, each sphere's partners in its height
        // window spread over the box's area; for g, the spheres at heights
        // z_i +/- [a, b) over the box's area.
        let (window, at_height) = ideal_totals(p, &slab, bin, nz);
        for k in 0..nr {
            let (a, b) = (k as f64 * bin, (k + 1) as f64 * bin);
            self.h_ideal[k] += window as f64 * PI * (b * b - a * a) / area;
        }
        for (k, n) in at_height.iter().enumerate() {
            self.g_ideal[k] += *n as f64 * cyl;
        }
        let pair = |_, _, bin: PairBin| {
            if let Some(k) = bin.slab {
                self.h_count[k] += 1.0;
            }
            if let Some(k) = bin.cylinder {
                self.g_count[k] += 1.0;
            }
        };
        for_each_bulk_pair(p, &slab, bins, |_| {}, pair);
        self.frames += 1;
        Ok(())
    }

    /// Adds the counts of a pass run on other frames of the same box (merge
    /// in frame order for results that do not depend on the thread count).
    pub fn merge(&mut self, other: Pairs) {
        if self.h_count.len() < other.h_count.len() {
            self.h_count.resize(other.h_count.len(), 0.0);
            self.h_ideal.resize(other.h_ideal.len(), 0.0);
        }
        self.r_max = self.r_max.or(other.r_max);
        let add = |a: &mut Vec<f64>, b: &[f64]| a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        add(&mut self.h_count, &other.h_count);
        add(&mut self.h_ideal, &other.h_ideal);
        add(&mut self.g_count, &other.g_count);
        add(&mut self.g_ideal, &other.g_ideal);
        self.frames += other.frames;
    }

    /// The distributions (bins with no expected pairs are 0).
    pub fn finish(self) -> PairDistributions {
        let bin = self.params.bin;
        let ratio = |c: &[f64], e: &[f64]| -> Vec<f64> {
            c.iter()
                .zip(e)
                .map(|(c, e)| if *e > 0.0 { c / e } else { 0.0 })
                .collect()
        };
        PairDistributions {
            params: self.params,
            r: (0..self.h_count.len())
                .map(|k| (k as f64 + 0.5) * bin)
                .collect(),
            h: ratio(&self.h_count, &self.h_ideal),
            z: (0..self.g_count.len())
                .map(|k| (k as f64 + 0.5) * bin)
                .collect(),
            g: ratio(&self.g_count, &self.g_ideal),
            frames: self.frames,
        }
    }
}

impl PairDistributions {
    /// The contact peaks: h and g in the bin that ends at separation 1,
    /// [1 - bin, 1), where touching pairs of the slab (or the cylinder) lie.
    pub fn contact_peaks(&self) -> (f64, f64) {
        let k = ((1.0 / self.params.bin).round() as usize).saturating_sub(1);
        (
            self.h.get(k).copied().unwrap_or(f64::NAN),
            self.g.get(k).copied().unwrap_or(f64::NAN),
        )
    }
}

mod classes;
pub use classes::{ClassPairDistribution, ClassPairs};

#[cfg(test)]
mod tests;
