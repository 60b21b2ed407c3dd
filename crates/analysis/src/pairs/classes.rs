//! h(r) and g(z) per pair of size classes (docs/model.md section 7.9): the
//! pair loop and the slab and cylinder of [`super`], with the first sphere
//! of a pair a bulk sphere of class a and its partner any sphere of class
//! b. Each curve is normalized by what uncorrelated spheres of class b with
//! class b's height profile would give about the bulk spheres of class a,
//! so it tends to 1 at large separation; the counts of every (a, b) add up
//! to the counts of h and g over all spheres (the tests check).
//!
//! The slab (|z_ij| < 1/2) and the cylinder (horizontal separation below
//! 1/2) keep the reference diameter whatever the classes' sizes: the
//! curves of every pair of classes are then taken over the same volume
//! and compare with each other and with the bed's h and g. The contact
//! peak of classes a and b lies at (d_a + d_b) / 2.

use super::{PairBin, PairBins, PairParams, for_each_bulk_pair, ideal_totals_between};
use crate::slab::{Slab, SlabError};
use packing_core::Packing;
use std::f64::consts::PI;

/// h(r) and g(z) of one pair of classes.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassPairDistribution {
    /// The class of the bulk sphere.
    pub a: u32,
    /// The class of its partner.
    pub b: u32,
    /// h(r) at the bins of [`ClassPairs::finish`]'s `r`.
    pub h: Vec<f64>,
    /// g(z) at its `z`.
    pub g: Vec<f64>,
    /// The pairs counted in each bin of h, then of g.
    pub h_pairs: Vec<u64>,
    /// The pairs counted in each bin of g.
    pub g_pairs: Vec<u64>,
}

/// The pass of h(r) and g(z) per pair of classes, accumulated over frames
/// of one bed (the same spheres in the same classes).
#[derive(Debug, Clone)]
pub struct ClassPairs {
    params: PairParams,
    classes: usize,
    r_max: Option<f64>,
    /// Per pair of classes a * classes + b: counts and expectations.
    h_count: Vec<Vec<u64>>,
    h_ideal: Vec<Vec<f64>>,
    g_count: Vec<Vec<u64>>,
    g_ideal: Vec<Vec<f64>>,
    frames: usize,
}

impl ClassPairs {
    /// A new pass over `classes` size classes.
    pub fn new(params: PairParams, classes: usize) -> Self {
        let nz = (params.z_max / params.bin).ceil() as usize;
        let k = classes * classes;
        Self {
            params,
            classes,
            r_max: None,
            h_count: vec![Vec::new(); k],
            h_ideal: vec![Vec::new(); k],
            g_count: vec![vec![0; nz]; k],
            g_ideal: vec![vec![0.0; nz]; k],
            frames: 0,
        }
    }

    /// Adds one frame whose spheres are in the classes `class` (each below
    /// the pass's class count; all frames must share the box).
    pub fn accumulate(&mut self, p: &Packing, class: &[u32]) -> Result<(), SlabError> {
        assert_eq!(class.len(), p.len(), "one class per sphere");
        let slab = Slab::bulk(p, self.params.margin)?;
        let l = p.bbox.length();
        let bin = self.params.bin;
        let r_max = *self.r_max.get_or_insert(self.params.r_max.min(0.5 * l));
        let nr = (r_max / bin).floor() as usize;
        for (c, e) in self.h_count.iter_mut().zip(&mut self.h_ideal) {
            if c.len() < nr {
                c.resize(nr, 0);
                e.resize(nr, 0.0);
            }
        }
        let nz = self.g_count[0].len();
        // The box's area, or a container's cross-section at the slab's
        // middle (no correction for the shell the walls exclude).
        let area = p.cross_section(0.5 * (slab.lo + slab.hi));
        let cyl = PI * 0.25 / area;
        let k = self.classes;
        // Each class's heights, sorted, and its bulk spheres' heights.
        let mut heights: Vec<Vec<f64>> = vec![Vec::new(); k];
        for (q, &c) in p.pos.iter().zip(class) {
            heights[c as usize].push(q.z);
        }
        heights.iter_mut().for_each(|h| h.sort_by(f64::total_cmp));
        for a in 0..k {
            let bulk: Vec<f64> = heights[a]
                .iter()
                .copied()
                .filter(|&z| slab.contains(z))
                .collect();
            for (b, partners) in heights.iter().enumerate() {
                let (window, at_height) = ideal_totals_between(partners, &bulk, a == b, bin, nz);
                let ab = a * k + b;
                for (n, e) in self.h_ideal[ab].iter_mut().enumerate().take(nr) {
                    let (lo, hi) = (n as f64 * bin, (n + 1) as f64 * bin);
                    *e += window as f64 * PI * (hi * hi - lo * lo) / area;
                }
                for (e, n) in self.g_ideal[ab].iter_mut().zip(&at_height) {
                    *e += *n as f64 * cyl;
                }
            }
        }
        let bins = PairBins { bin, nr, nz };
        let pair = |i: usize, j: usize, at: PairBin| {
            let ab = class[i] as usize * k + class[j] as usize;
            if let Some(n) = at.slab {
                self.h_count[ab][n] += 1;
            }
            if let Some(n) = at.cylinder {
                self.g_count[ab][n] += 1;
            }
        };
        for_each_bulk_pair(p, &slab, bins, |_| {}, pair);
        self.frames += 1;
        Ok(())
    }

    /// Adds the counts of a pass run on other frames of the same bed
    /// (merge in frame order for bits that do not depend on threads).
    pub fn merge(&mut self, other: ClassPairs) {
        assert_eq!(self.classes, other.classes, "the same classes");
        self.r_max = self.r_max.or(other.r_max);
        for ab in 0..self.h_count.len() {
            let n = other.h_count[ab].len();
            if self.h_count[ab].len() < n {
                self.h_count[ab].resize(n, 0);
                self.h_ideal[ab].resize(n, 0.0);
            }
            let add = |a: &mut Vec<f64>, b: &[f64]| a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
            let count =
                |a: &mut Vec<u64>, b: &[u64]| a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
            count(&mut self.h_count[ab], &other.h_count[ab]);
            add(&mut self.h_ideal[ab], &other.h_ideal[ab]);
            count(&mut self.g_count[ab], &other.g_count[ab]);
            add(&mut self.g_ideal[ab], &other.g_ideal[ab]);
        }
        self.frames += other.frames;
    }

    /// The bin centres of r and of z, and every pair of classes (a, b) in
    /// order of a then b; a bin with no expected pairs is 0.
    pub fn finish(self) -> (Vec<f64>, Vec<f64>, Vec<ClassPairDistribution>) {
        let bin = self.params.bin;
        let ratio = |c: &[u64], e: &[f64]| -> Vec<f64> {
            c.iter()
                .zip(e)
                .map(|(c, e)| if *e > 0.0 { *c as f64 / e } else { 0.0 })
                .collect()
        };
        let nr = self.h_count.iter().map(Vec::len).max().unwrap_or(0);
        let nz = self.g_count.first().map_or(0, Vec::len);
        let centres = |n: usize| (0..n).map(|k| (k as f64 + 0.5) * bin).collect();
        let k = self.classes;
        let curves = (0..k * k)
            .map(|ab| {
                let mut hc = self.h_count[ab].clone();
                let mut he = self.h_ideal[ab].clone();
                hc.resize(nr, 0);
                he.resize(nr, 0.0);
                ClassPairDistribution {
                    a: (ab / k) as u32,
                    b: (ab % k) as u32,
                    h: ratio(&hc, &he),
                    g: ratio(&self.g_count[ab], &self.g_ideal[ab]),
                    h_pairs: hc,
                    g_pairs: self.g_count[ab].clone(),
                }
            })
            .collect();
        (centres(nr), centres(nz), curves)
    }
}

#[cfg(test)]
mod tests {
    use super::super::Pairs;
    use super::*;
    use packing_core::geometry::Vec3;
    use packing_core::test_util::lcg;
    use packing_core::{PeriodicBox, Support};

    /// Random centres of three classes in a box of `l`.
    fn three_classes(l: f64, n: usize, seed: u64) -> (Packing, Vec<u32>) {
        let mut u = lcg(seed);
        let mut pk = Packing::new(PeriodicBox::new(l).unwrap());
        let mut class = Vec::new();
        for k in 0..n {
            pk.push(Vec3::new(l * u(), l * u(), 24.0 * u()), Support::None);
            // Unequal shares, so that a wrong normalization shows.
            class.push(match k % 6 {
                0 => 2,
                1 | 2 => 1,
                _ => 0,
            });
        }
        (pk, class)
    }

    /// The counts of every pair of classes add up to the counts of h and g
    /// over all spheres, and so do the expectations: the sums over b of
    /// class a's partners and over a of the bulk spheres are those of the
    /// bed's own pass, bin by bin.
    #[test]
    fn the_pairs_of_classes_add_up_to_the_bed() {
        let (pk, class) = three_classes(8.0, 3000, 4);
        let params = PairParams {
            bin: 0.1,
            margin: 3.0,
            ..PairParams::default()
        };
        let mut bed = Pairs::new(params);
        bed.accumulate(&pk).unwrap();
        let mut by_class = ClassPairs::new(params, 3);
        by_class.accumulate(&pk, &class).unwrap();
        let sum = |v: &[Vec<u64>]| -> Vec<f64> {
            (0..v[0].len())
                .map(|n| v.iter().map(|c| c[n] as f64).sum())
                .collect()
        };
        let sum_f = |v: &[Vec<f64>]| -> Vec<f64> {
            (0..v[0].len())
                .map(|n| v.iter().map(|c| c[n]).sum())
                .collect()
        };
        assert!(bed.h_count.iter().sum::<f64>() > 1e4, "enough pairs");
        assert_eq!(sum(&by_class.h_count), bed.h_count);
        assert_eq!(sum(&by_class.g_count), bed.g_count);
        let close = |x: &[f64], y: &[f64]| {
            x.iter()
                .zip(y)
                .all(|(a, b)| (a - b).abs() <= 1e-9 * b.abs().max(1.0))
        };
        assert!(close(&sum_f(&by_class.h_ideal), &bed.h_ideal));
        assert!(close(&sum_f(&by_class.g_ideal), &bed.g_ideal));
    }

    /// Uncorrelated spheres: every pair of classes gives 1 within the
    /// noise, across the periodic boundary.
    #[test]
    fn random_points_give_one_for_every_pair_of_classes() {
        let (pk, class) = three_classes(8.0, 12000, 7);
        let mut pass = ClassPairs::new(
            PairParams {
                bin: 0.5,
                z_max: 4.0,
                margin: 4.0,
                ..PairParams::default()
            },
            3,
        );
        pass.accumulate(&pk, &class).unwrap();
        let (r, _, curves) = pass.finish();
        assert_eq!(curves.len(), 9);
        for c in &curves {
            for (x, h) in r.iter().zip(&c.h).filter(|(x, _)| **x > 0.5) {
                assert!((h - 1.0).abs() < 0.2, "h_{}{}({x}) = {h}", c.a, c.b);
            }
            let g_mean = c.g.iter().sum::<f64>() / c.g.len() as f64;
            assert!((g_mean - 1.0).abs() < 0.15, "g_{}{} = {g_mean}", c.a, c.b);
        }
    }

    /// Two interleaved simple cubic lattices, the second shifted by half a
    /// cell in x and y: in a layer, each sphere's nearest partners of its
    /// own lattice are at 1 and of the other at sqrt(1/2), and along a
    /// column only its own lattice is met (at whole separations).
    #[test]
    fn two_lattices_peak_where_each_pair_of_classes_has_neighbours() {
        let l = 6.0;
        let mut pk = Packing::new(PeriodicBox::new(l).unwrap());
        let mut class = Vec::new();
        for iz in 0..16 {
            for iy in 0..6 {
                for ix in 0..6 {
                    for (c, s) in [(0u32, 0.0), (1, 0.5)] {
                        let at =
                            Vec3::new(ix as f64 + 0.25 + s, iy as f64 + 0.25 + s, iz as f64 + 0.5);
                        pk.push(at, Support::None);
                        class.push(c);
                    }
                }
            }
        }
        let mut pass = ClassPairs::new(
            PairParams {
                bin: 0.05,
                z_max: 3.0,
                margin: 5.0,
                ..PairParams::default()
            },
            2,
        );
        pass.accumulate(&pk, &class).unwrap();
        let (r, z, curves) = pass.finish();
        let at = |xs: &[f64], ys: &[f64], x: f64| {
            ys[xs.iter().position(|&c| (c - x).abs() < 0.026).unwrap()]
        };
        let (aa, ab) = (&curves[0], &curves[1]);
        assert_eq!((ab.a, ab.b), (0, 1));
        // sqrt(1/2) = 0.707 falls in the bin [0.70, 0.75).
        assert!(at(&r, &ab.h, 0.725) > 5.0 && at(&r, &aa.h, 0.725) == 0.0);
        assert!(at(&r, &aa.h, 1.025) > 5.0 && at(&r, &ab.h, 1.025) == 0.0);
        assert!(at(&z, &aa.g, 1.025) > 1.0);
        assert!(
            ab.g.iter().all(|&g| g == 0.0),
            "no partner of the other lattice in a column"
        );
    }
}
