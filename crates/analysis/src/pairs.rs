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
//! image in x and y; r goes up to L / 2.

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

/// The pair loop of h(r), g(z) (this pass) and H(r), G(z)
/// ([`crate::displacement`]): for every bulk sphere i of `p`, in index order,
/// `first(i)`, then `pair(i, j, bins)` for every other sphere j, in index
/// order, with the bins of `r_ij` under the minimum image.
pub(crate) fn for_each_bulk_pair(
    p: &Packing,
    slab: &Slab,
    bins: PairBins,
    mut first: impl FnMut(usize),
    mut pair_of: impl FnMut(usize, usize, PairBin),
) {
    let none = PairBin {
        slab: None,
        cylinder: None,
    };
    for (i, ri) in p.pos.iter().enumerate() {
        if !slab.contains(ri.z) {
            continue;
        }
        first(i);
        for (j, rj) in p.pos.iter().enumerate() {
            if i == j {
                continue;
            }
            let d = p.bbox.separation(ri, rj);
            let t = (d.x * d.x + d.y * d.y).sqrt();
            let mut pair = none;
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
            pair_of(i, j, pair);
        }
    }
}

/// Parameters of the pair-distribution pass.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PairParams {
    /// Bin width in r and z. The height of the contact peak depends on it.
    pub bin: f64,
    /// Largest vertical separation for g(z).
    pub z_max: f64,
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
            margin: crate::BULK_MARGIN,
        }
    }
}

/// Version of what this pass computes (see [`crate::pass`]). 2: the
/// `contact_bin` column marks the bin of h(1) and g(1).
pub const VERSION: u32 = 2;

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
        let r_max = *self.r_max.get_or_insert(0.5 * l);
        let nr = (r_max / bin).floor() as usize;
        if self.h_count.len() < nr {
            self.h_count.resize(nr, 0.0);
            self.h_ideal.resize(nr, 0.0);
        }
        let nz = self.g_count.len();
        let area = l * l;
        let cyl = PI * 0.25 / area; // cross-section of the cylinder over the box area
        // Spheres sorted by height, for the windows of the expectations.
        let mut zs: Vec<f64> = p.pos.iter().map(|q| q.z).collect();
        zs.sort_by(f64::total_cmp);
        // Heights in [lo, hi), and in (lo, hi] for the mirror side, so that
        // both match how |z_j - z_i| falls into [a, b).
        let count_between = |lo: f64, hi: f64| -> f64 {
            (zs.partition_point(|&z| z < hi) - zs.partition_point(|&z| z < lo)) as f64
        };
        let count_between_upper = |lo: f64, hi: f64| -> f64 {
            (zs.partition_point(|&z| z <= hi) - zs.partition_point(|&z| z <= lo)) as f64
        };
        let bins = PairBins { bin, nr, nz };
        // The expectations of sphere i before its pair counts (the two are
        // separate sums, so the order does not change a bit).
        let first = |i: usize| {
            let ri = &p.pos[i];
            // Partners in i's height window, spread over the box's area.
            let window = count_between(ri.z - 0.5, ri.z + 0.5) - 1.0;
            for k in 0..nr {
                let (a, b) = (k as f64 * bin, (k + 1) as f64 * bin);
                self.h_ideal[k] += window * PI * (b * b - a * a) / area;
            }
            // Spheres at heights z_i +/- [a, b), over the box's area.
            for k in 0..nz {
                let (a, b) = (k as f64 * bin, (k + 1) as f64 * bin);
                let n = count_between(ri.z + a, ri.z + b) + count_between_upper(ri.z - b, ri.z - a);
                // Sphere i itself sits in the first bin of both sides.
                let self_in = if k == 0 { 2.0 } else { 0.0 };
                self.g_ideal[k] += (n - self_in) * cyl;
            }
        };
        let pair = |_, _, bin: PairBin| {
            if let Some(k) = bin.slab {
                self.h_count[k] += 1.0;
            }
            if let Some(k) = bin.cylinder {
                self.g_count[k] += 1.0;
            }
        };
        for_each_bulk_pair(p, &slab, bins, first, pair);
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

#[cfg(test)]
mod tests {
    use super::*;
    use packing_core::geometry::Vec3;
    use packing_core::{PeriodicBox, Support};

    use packing_core::test_util::lcg;

    /// Uncorrelated points: h and g are 1 within the noise, at every
    /// separation, across the periodic boundary.
    #[test]
    fn random_points_give_one() {
        let l = 8.0;
        let mut u = lcg(3);
        let mut pk = Packing::new(PeriodicBox::new(l).unwrap());
        for _ in 0..6000 {
            pk.push(Vec3::new(l * u(), l * u(), 30.0 * u()), Support::None);
        }
        let mut pass = Pairs::new(PairParams {
            bin: 0.25,
            z_max: 4.0,
            margin: 5.0,
        });
        pass.accumulate(&pk).unwrap();
        let d = pass.finish();
        for (r, h) in d.r.iter().zip(&d.h).filter(|(r, _)| **r > 0.5) {
            assert!((h - 1.0).abs() < 0.08, "h({r}) = {h}");
        }
        for (z, g) in d.z.iter().zip(&d.g) {
            assert!((g - 1.0).abs() < 0.12, "g({z}) = {g}");
        }
    }

    /// A simple cubic lattice: in-plane neighbours only at 1, sqrt 2, 2, ...;
    /// along a column only at whole separations.
    #[test]
    fn simple_cubic_peaks_where_the_lattice_has_neighbours() {
        let l = 6.0;
        let mut pk = Packing::new(PeriodicBox::new(l).unwrap());
        for iz in 0..16 {
            for iy in 0..6 {
                for ix in 0..6 {
                    pk.push(
                        Vec3::new(ix as f64 + 0.5, iy as f64 + 0.5, iz as f64 + 0.5),
                        Support::None,
                    );
                }
            }
        }
        let mut pass = Pairs::new(PairParams {
            bin: 0.05,
            z_max: 3.0,
            margin: 5.0,
        });
        pass.accumulate(&pk).unwrap();
        let d = pass.finish();
        let at = |xs: &[f64], ys: &[f64], x: f64| {
            ys[xs.iter().position(|&c| (c - x).abs() < 0.026).unwrap()]
        };
        assert!(
            at(&d.r, &d.h, 1.025) > 10.0 && at(&d.r, &d.h, 1.425) > 5.0,
            "peaks at 1 and sqrt 2"
        );
        assert_eq!(at(&d.r, &d.h, 0.725), 0.0);
        assert_eq!(at(&d.r, &d.h, 1.225), 0.0);
        // Along z every layer holds 36 spheres but the column only 2 at +/- 1:
        // g = 2 / (72 pi / 4 / 36) = 1.27 in the contact bin.
        let g1 = at(&d.z, &d.g, 1.025);
        assert!((g1 - 8.0 / (2.0 * PI)).abs() < 1e-9, "g(1) = {g1}");
        assert!((at(&d.z, &d.g, 2.025) - g1).abs() < 1e-9);
        assert_eq!(at(&d.z, &d.g, 0.525), 0.0);
        assert_eq!(at(&d.z, &d.g, 1.525), 0.0);
    }

    /// Merging per-frame passes gives what one pass over both frames gives,
    /// up to the order of the floating-point sums (the runner always merges
    /// per-frame passes in frame order, so its bits do not depend on the
    /// thread count).
    #[test]
    fn merge_equals_one_pass_over_both_frames() {
        let l = 6.0;
        let mut u = lcg(9);
        let frame = |u: &mut dyn FnMut() -> f64| {
            let mut pk = Packing::new(PeriodicBox::new(l).unwrap());
            for _ in 0..800 {
                pk.push(Vec3::new(l * u(), l * u(), 20.0 * u()), Support::None);
            }
            pk
        };
        let (a, b) = (frame(&mut u), frame(&mut u));
        let params = PairParams::default();
        let mut one = Pairs::new(params);
        one.accumulate(&a).unwrap();
        one.accumulate(&b).unwrap();
        let mut first = Pairs::new(params);
        first.accumulate(&a).unwrap();
        let mut second = Pairs::new(params);
        second.accumulate(&b).unwrap();
        first.merge(second);
        let (m, o) = (first.finish(), one.finish());
        assert_eq!((m.r.len(), m.z.len(), m.frames), (o.r.len(), o.z.len(), 2));
        for (x, y) in m.h.iter().chain(&m.g).zip(o.h.iter().chain(&o.g)) {
            assert!((x - y).abs() <= 1e-12 * y.abs().max(1.0), "{x} vs {y}");
        }
    }
}
