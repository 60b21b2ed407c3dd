//! Displacement correlations (docs/model.md section 7.5). dz_i is sphere i's
//! change of height over one cycle. H(r) is the mean of dz_i dz_j over pairs
//! in a horizontal slab (|z_ij| < 1/2) at horizontal separation r; G(z) the
//! same over pairs in a vertical cylinder (horizontal separation below 1/2)
//! at vertical separation |z|; both divided by the mean of dz_i^2.
//!
//! Pairs are taken in the configuration at the start of the cycle, with the
//! minimum image in x and y; the first sphere of a pair is a bulk sphere at
//! that time, its partner any sphere, as for h(r) and g(z). Heights are not
//! periodic, so dz needs no unwrapping; the unwrapped horizontal positions
//! only matter for the horizontal displacements, which this pass does not
//! use. The raw products are averaged, without subtracting the mean dz: in
//! the steady state the bed neither rises nor sinks on average, and the
//! first cycles (where it does) belong to the transient.

use crate::pairs::{PairBin, PairBins, for_each_bulk_pair};
use crate::slab::{Slab, SlabError};
use packing_core::Packing;

/// Parameters of the displacement correlations.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DisplacementParams {
    /// Bin width in r and z.
    pub bin: f64,
    /// Largest vertical separation for G(z).
    pub z_max: f64,
    /// Largest horizontal separation for H(r), at most L / 2
    /// ([`crate::pairs::R_MAX`] by default, as h(r)).
    pub r_max: f64,
    /// Margin of the bulk slab.
    pub margin: f64,
}

impl Default for DisplacementParams {
    /// Bins of 0.1 diameters: the correlations vary on the scale of a layer
    /// spacing (about 0.9), and products of displacements are far noisier
    /// than pair counts (a 1300-sphere bed has a few hundred pairs per cycle
    /// in the cylinder of G), so the bins are five times h(r)'s; G out to 5
    /// diameters.
    fn default() -> Self {
        Self {
            bin: 0.1,
            z_max: 5.0,
            r_max: crate::pairs::R_MAX,
            margin: crate::BULK_MARGIN,
        }
    }
}

/// H(r) and G(z).
#[derive(Debug, Clone, PartialEq)]
pub struct DisplacementCorrelations {
    /// The parameters used.
    pub params: DisplacementParams,
    /// Bin centres of r.
    pub r: Vec<f64>,
    /// H(r) (NaN in bins without pairs).
    pub h: Vec<f64>,
    /// Pairs behind each bin of H.
    pub h_pairs: Vec<u64>,
    /// Bin centres of |z|.
    pub z: Vec<f64>,
    /// G(z) (NaN in bins without pairs).
    pub g: Vec<f64>,
    /// Pairs behind each bin of G.
    pub g_pairs: Vec<u64>,
    /// The mean of dz_i^2 over bulk spheres, the normalization.
    pub mean_square: f64,
    /// Cycles (frame pairs) accumulated.
    pub cycles: usize,
}

/// The pass: sums of products, counts, and the sum of squares.
#[derive(Debug, Clone)]
pub struct Displacements {
    params: DisplacementParams,
    h_sum: Vec<f64>,
    h_pairs: Vec<u64>,
    g_sum: Vec<f64>,
    g_pairs: Vec<u64>,
    square_sum: f64,
    squares: u64,
    cycles: usize,
}

/// Two frames that are not the same spheres in the same box.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DisplacementError {
    /// No bulk slab.
    #[error(transparent)]
    Slab(#[from] SlabError),
    /// Different sphere counts or boxes.
    #[error("the two frames hold different packings ({before} and {after} spheres)")]
    Mismatch {
        /// Spheres before.
        before: usize,
        /// Spheres after.
        after: usize,
    },
}

impl Displacements {
    /// A new pass.
    pub fn new(params: DisplacementParams) -> Self {
        let nz = (params.z_max / params.bin).ceil() as usize;
        Self {
            params,
            h_sum: Vec::new(),
            h_pairs: Vec::new(),
            g_sum: vec![0.0; nz],
            g_pairs: vec![0; nz],
            square_sum: 0.0,
            squares: 0,
            cycles: 0,
        }
    }

    /// Adds one cycle: the configuration before it and the one after.
    pub fn accumulate(
        &mut self,
        before: &Packing,
        after: &Packing,
    ) -> Result<(), DisplacementError> {
        if before.len() != after.len() || before.bbox != after.bbox {
            return Err(DisplacementError::Mismatch {
                before: before.len(),
                after: after.len(),
            });
        }
        let slab = Slab::bulk(before, self.params.margin)?;
        let l = before.bbox.length();
        let bin = self.params.bin;
        let nr = (self.params.r_max.min(0.5 * l) / bin).floor() as usize;
        if self.h_sum.len() < nr {
            self.h_sum.resize(nr, 0.0);
            self.h_pairs.resize(nr, 0);
        }
        let nz = self.g_sum.len();
        let dz: Vec<f64> = before
            .pos
            .iter()
            .zip(&after.pos)
            .map(|(a, b)| b.z - a.z)
            .collect();
        let bins = PairBins { bin, nr, nz };
        let first = |i: usize| {
            self.square_sum += dz[i] * dz[i];
            self.squares += 1;
        };
        let pair = |i: usize, j: usize, bin: PairBin| {
            let prod = dz[i] * dz[j];
            if let Some(k) = bin.slab {
                self.h_sum[k] += prod;
                self.h_pairs[k] += 1;
            }
            if let Some(k) = bin.cylinder {
                self.g_sum[k] += prod;
                self.g_pairs[k] += 1;
            }
        };
        for_each_bulk_pair(before, &slab, bins, first, pair);
        self.cycles += 1;
        Ok(())
    }

    /// Adds the sums of a pass run on other cycles (merge in cycle order for
    /// results that do not depend on the number of threads).
    pub fn merge(&mut self, other: Displacements) {
        if self.h_sum.len() < other.h_sum.len() {
            self.h_sum.resize(other.h_sum.len(), 0.0);
            self.h_pairs.resize(other.h_pairs.len(), 0);
        }
        for (k, (s, n)) in other.h_sum.iter().zip(&other.h_pairs).enumerate() {
            self.h_sum[k] += s;
            self.h_pairs[k] += n;
        }
        for (k, (s, n)) in other.g_sum.iter().zip(&other.g_pairs).enumerate() {
            self.g_sum[k] += s;
            self.g_pairs[k] += n;
        }
        self.square_sum += other.square_sum;
        self.squares += other.squares;
        self.cycles += other.cycles;
    }

    /// H(r) and G(z).
    pub fn finish(self) -> DisplacementCorrelations {
        let bin = self.params.bin;
        let mean_square = self.square_sum / self.squares.max(1) as f64;
        let norm = |s: &[f64], n: &[u64]| -> Vec<f64> {
            s.iter()
                .zip(n)
                .map(|(s, &n)| {
                    if n > 0 {
                        s / n as f64 / mean_square
                    } else {
                        f64::NAN
                    }
                })
                .collect()
        };
        let centres = |n: usize| (0..n).map(|k| (k as f64 + 0.5) * bin).collect();
        DisplacementCorrelations {
            params: self.params,
            r: centres(self.h_sum.len()),
            h: norm(&self.h_sum, &self.h_pairs),
            h_pairs: self.h_pairs,
            z: centres(self.g_sum.len()),
            g: norm(&self.g_sum, &self.g_pairs),
            g_pairs: self.g_pairs,
            mean_square,
            cycles: self.cycles,
        }
    }
}

impl DisplacementCorrelations {
    /// The first minimum of G(z): the lowest bin between the contact shell
    /// and the second shell, |z| in [1, 2) (bin centres); its position and
    /// value. A window rather than the first local minimum, which noise in
    /// a single bin can fake.
    pub fn first_minimum_of_g(&self) -> Option<(f64, f64)> {
        self.z
            .iter()
            .zip(&self.g)
            .filter(|(z, g)| **z >= 1.0 && **z < 2.0 && g.is_finite())
            .map(|(z, g)| (*z, *g))
            .reduce(|a, b| if b.1 < a.1 { b } else { a })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use packing_core::geometry::Vec3;
    use packing_core::{PeriodicBox, Support};

    /// Columns of a simple cubic lattice; each column moves rigidly by its
    /// own dz, alternating +d / -d like a checkerboard in x. Then in-plane
    /// neighbours at r = 1 (across the boundary too) move oppositely,
    /// H(1) = -1, H(sqrt 2) = +1, and every pair in a column moves together:
    /// G(z) = 1 at every separation.
    #[test]
    fn checkerboard_columns_give_exact_correlations() {
        let l = 4.0;
        let bbox = PeriodicBox::new(l).unwrap();
        let (mut a, mut b) = (Packing::new(bbox), Packing::new(bbox));
        for iz in 0..14 {
            for ix in 0..4 {
                for iy in 0..4 {
                    let z = 0.5 + iz as f64;
                    let d = if (ix + iy) % 2 == 0 { 0.01 } else { -0.01 };
                    a.push(Vec3::new(ix as f64, iy as f64, z), Support::None);
                    b.push(Vec3::new(ix as f64, iy as f64, z + d), Support::None);
                }
            }
        }
        let mut p = Displacements::new(DisplacementParams::default());
        p.accumulate(&a, &b).unwrap();
        let c = p.finish();
        // The one bin that holds the pairs at separation x.
        let at = |pairs: &[u64], ys: &[f64], x: f64| {
            let k = (0..pairs.len())
                .find(|&k| pairs[k] > 0 && ((k as f64 + 0.5) * 0.1 - x).abs() <= 0.1)
                .unwrap();
            ys[k]
        };
        assert!((at(&c.h_pairs, &c.h, 1.0) + 1.0).abs() < 1e-12, "{:?}", c.h);
        assert!((at(&c.h_pairs, &c.h, 2f64.sqrt()) - 1.0).abs() < 1e-12);
        assert!(c.g.iter().filter(|g| g.is_finite()).count() >= 4);
        for (z, g) in c.z.iter().zip(&c.g) {
            if g.is_finite() {
                assert!((g - 1.0).abs() < 1e-12, "G({z}) = {g}");
            }
        }
        assert!((c.mean_square - 1e-4).abs() < 1e-16);
    }

    #[test]
    fn first_minimum_is_the_lowest_bin_between_the_shells() {
        let d = DisplacementCorrelations {
            params: DisplacementParams::default(),
            r: vec![],
            h: vec![],
            h_pairs: vec![],
            z: (0..30).map(|k| (k as f64 + 0.5) * 0.1).collect(),
            g: (0..30)
                .map(|k| {
                    let z = (k as f64 + 0.5) * 0.1;
                    if z < 0.85 {
                        f64::NAN
                    } else {
                        (z - 1.42).powi(2) + 0.01 * z
                    }
                })
                .collect(),
            g_pairs: vec![],
            mean_square: 1.0,
            cycles: 1,
        };
        let (z, g) = d.first_minimum_of_g().unwrap();
        assert!((z - 1.35).abs() < 1e-12 || (z - 1.45).abs() < 1e-12, "{z}");
        assert!(g < 0.02);
    }

    #[test]
    fn mismatched_frames_are_an_error() {
        let bbox = PeriodicBox::new(4.0).unwrap();
        let mut a = Packing::new(bbox);
        a.push(Vec3::new(1.0, 1.0, 0.5), Support::Base);
        let b = Packing::new(bbox);
        assert!(matches!(
            Displacements::new(DisplacementParams::default()).accumulate(&a, &b),
            Err(DisplacementError::Mismatch { .. })
        ));
    }
}
