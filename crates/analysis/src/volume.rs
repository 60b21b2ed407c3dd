//! Volume fraction of a horizontal slab (docs/model.md section 7.1), with spheres
//! cut by the slab's planes counted by their exact partial volume, and a
//! height profile.

use crate::slab::{Slab, SlabError};
use packing_core::Packing;
use std::f64::consts::PI;

/// The volume of a sphere of radius `r` centred at height `zc` that lies
/// between the planes `lo` and `hi`: the integral of the cross-section
/// `pi (r^2 - u^2)` over the part of `[lo - zc, hi - zc]` inside `[-r, r]`.
/// (For a unit sphere, r^2 = 1/4 exactly: the arithmetic of diameter 1.)
#[inline]
pub fn sphere_volume_between(zc: f64, r: f64, lo: f64, hi: f64) -> f64 {
    let a = (lo - zc).clamp(-r, r);
    let b = (hi - zc).clamp(-r, r);
    if b <= a {
        return 0.0;
    }
    let r2 = r * r;
    let f = |u: f64| PI * (r2 * u - u * u * u / 3.0);
    f(b) - f(a)
}

/// The version of what the volume pass computes (see
/// [`crate::pass::Pass::version`]). 2: the halves of the slab and the slope
/// of phi against height.
pub const VERSION: u32 = 2;

/// The layer width of the slope and of the height profile: a tenth of a
/// diameter, fine enough to resolve the layering at the base.
pub const LAYER: f64 = 0.1;

/// The volume fraction of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeFrame {
    /// Cycle the frame belongs to.
    pub cycle: u64,
    /// The slab measured.
    pub slab: Slab,
    /// Sphere volume inside the slab over the slab volume.
    pub phi: f64,
    /// How phi varies with height inside the slab.
    pub homogeneity: Homogeneity,
}

/// How the volume fraction varies with height inside a slab: whether the
/// bulk is homogeneous.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homogeneity {
    /// Phi of the lower half of the slab.
    pub phi_lower: f64,
    /// Phi of the upper half.
    pub phi_upper: f64,
    /// The least-squares slope of phi against height (per diameter) over
    /// the layers of [`LAYER`] that tile the slab from its bottom.
    pub slope: f64,
}

/// The halves and the slope of phi in `slab`, with layers of `width`.
pub fn homogeneity(packing: &Packing, slab: Slab, width: f64) -> Homogeneity {
    let mid = 0.5 * (slab.lo + slab.hi);
    let half = |lo: f64, hi: f64| volume_fraction_in(packing, Slab { lo, hi });
    let layers = ((slab.thickness() / width).floor() as usize).max(1);
    let mut v = vec![0.0; layers];
    for (p, &r) in packing.pos.iter().zip(&packing.radius) {
        let rel = |z: f64| (z - slab.lo) / width;
        let k0 = rel(p.z - r).floor().max(0.0) as usize;
        let k1 = (rel(p.z + r).floor().max(0.0) as usize).min(layers - 1);
        for (k, slot) in v.iter_mut().enumerate().take(k1 + 1).skip(k0) {
            let lo = slab.lo + k as f64 * width;
            *slot += sphere_volume_between(p.z, r, lo, lo + width);
        }
    }
    let phi: Vec<f64> = v
        .iter()
        .enumerate()
        .map(|(k, x)| x / packing.layer_volume(slab.lo + k as f64 * width, width))
        .collect();
    let zs: Vec<f64> = (0..layers)
        .map(|k| slab.lo + (k as f64 + 0.5) * width)
        .collect();
    let (zm, pm) = (
        zs.iter().sum::<f64>() / layers as f64,
        phi.iter().sum::<f64>() / layers as f64,
    );
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (z, f) in zs.iter().zip(&phi) {
        sxy += (z - zm) * (f - pm);
        sxx += (z - zm) * (z - zm);
    }
    Homogeneity {
        phi_lower: half(slab.lo, mid),
        phi_upper: half(mid, slab.hi),
        slope: if sxx > 0.0 { sxy / sxx } else { 0.0 },
    }
}

/// The bulk volume-fraction pass.
#[derive(Debug, Clone)]
pub struct VolumeFraction {
    margin: f64,
    layer: f64,
    rows: Vec<VolumeFrame>,
}

/// Volume fraction of `packing` in `slab`.
pub fn volume_fraction_in(packing: &Packing, slab: Slab) -> f64 {
    let v: f64 = packing
        .pos
        .iter()
        .zip(&packing.radius)
        .map(|(p, &r)| sphere_volume_between(p.z, r, slab.lo, slab.hi))
        .sum();
    v / packing.layer_volume(slab.lo, slab.thickness())
}

impl VolumeFraction {
    /// A pass over the bulk slab with the given margin (see
    /// [`crate::BULK_MARGIN`]).
    pub fn new(margin: f64) -> Self {
        Self {
            margin,
            layer: LAYER,
            rows: Vec::new(),
        }
    }

    /// The same pass with layers of `width` for the slope.
    pub fn with_layer(mut self, width: f64) -> Self {
        self.layer = width;
        self
    }

    /// Measures one frame.
    pub fn accumulate(&mut self, cycle: u64, packing: &Packing) -> Result<(), SlabError> {
        let slab = Slab::bulk(packing, self.margin)?;
        self.rows.push(VolumeFrame {
            cycle,
            slab,
            phi: volume_fraction_in(packing, slab),
            homogeneity: homogeneity(packing, slab, self.layer),
        });
        Ok(())
    }

    /// The per-frame results, in the order accumulated.
    pub fn finish(self) -> Vec<VolumeFrame> {
        self.rows
    }
}

/// The height profile of the volume fraction: phi in the slabs
/// `[k w, (k + 1) w)` from the base to the top of the highest sphere, each
/// with exact partial volumes. Returns (lower bound, phi) per slab.
pub fn volume_profile(packing: &Packing, width: f64) -> Vec<(f64, f64)> {
    let spheres = || packing.pos.iter().zip(&packing.radius);
    let top = spheres().map(|(p, r)| p.z + r).fold(0.0, f64::max);
    let n = (top / width).ceil() as usize;
    let mut v = vec![0.0; n];
    for (p, &r) in spheres() {
        let k0 = (((p.z - r) / width).floor().max(0.0)) as usize;
        let k1 = (((p.z + r) / width).floor() as usize).min(n.saturating_sub(1));
        for (k, slot) in v.iter_mut().enumerate().take(k1 + 1).skip(k0) {
            let lo = k as f64 * width;
            *slot += sphere_volume_between(p.z, r, lo, lo + width);
        }
    }
    v.into_iter()
        .enumerate()
        .map(|(k, vol)| {
            let lo = k as f64 * width;
            (lo, vol / packing.layer_volume(lo, width))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use packing_core::geometry::Vec3;
    use packing_core::test_util::lcg;
    use packing_core::{PeriodicBox, Support};

    /// Random non-overlapping spheres, `count(k)` of them with centres in
    /// the unit layer [k, k + 1) for k in 0..layers (random sequential
    /// addition), in a box of side `l`.
    fn layered_bed(l: f64, layers: usize, count: impl Fn(usize) -> usize, seed: u64) -> Packing {
        let mut rnd = lcg(seed);
        let mut p = Packing::new(PeriodicBox::new(l).unwrap());
        for k in 0..layers {
            let mut placed = 0;
            while placed < count(k) {
                let c = Vec3::new(rnd() * l, rnd() * l, 0.5 + k as f64 + rnd());
                let clear = p.pos.iter().all(|q| p.bbox.separation(q, &c).norm() >= 1.0);
                if clear {
                    p.push(c, Support::None);
                    placed += 1;
                }
            }
        }
        p
    }

    /// A bed of the same density at every height: the slope is zero within
    /// its spread over seeds, and the halves agree.
    #[test]
    fn a_homogeneous_bed_has_no_slope() {
        let slab = Slab { lo: 3.0, hi: 13.0 };
        let slopes: Vec<f64> = (1..=6)
            .map(|s| homogeneity(&layered_bed(8.0, 16, |_| 25, s), slab, LAYER).slope)
            .collect();
        let mean = slopes.iter().sum::<f64>() / 6.0;
        let sd = (slopes.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 5.0).sqrt();
        assert!(
            mean.abs() < 3.0 * sd / 6f64.sqrt() + 1e-12,
            "slope {mean} +/- {sd}"
        );
        assert!(mean.abs() < 1e-3, "{slopes:?}");
    }

    /// A bed whose sphere count per layer grows by 2 a layer: phi grows by
    /// 2 (pi / 6) / L^2 per diameter, and the slope gives it back (the
    /// spheres' own extent smooths the steps but not the trend).
    #[test]
    fn a_bed_with_a_known_gradient_gives_it_back() {
        let l = 8.0;
        let slab = Slab { lo: 3.0, hi: 13.0 };
        let expected = 2.0 * (PI / 6.0) / (l * l);
        let slopes: Vec<f64> = (1..=4)
            .map(|s| homogeneity(&layered_bed(l, 16, |k| 8 + 2 * k, s), slab, LAYER).slope)
            .collect();
        let mean = slopes.iter().sum::<f64>() / 4.0;
        assert!(
            (mean - expected).abs() < 0.1 * expected,
            "slope {mean}, expected {expected}: {slopes:?}"
        );
        let h = homogeneity(&layered_bed(l, 16, |k| 8 + 2 * k, 9), slab, LAYER);
        assert!(h.phi_upper > h.phi_lower + 2.0 * expected, "{h:?}");
        // The halves are the slab's phi between them.
        let phi = volume_fraction_in(&layered_bed(l, 16, |k| 8 + 2 * k, 9), slab);
        assert!((0.5 * (h.phi_lower + h.phi_upper) - phi).abs() < 1e-12);
    }

    /// A simple cubic lattice of unit spacing holds pi / 6 in any slab a
    /// whole number of periods thick, wherever it starts; a slab from a
    /// layer's centres up a quarter holds pi (1/4 - 1/48) / (1/4).
    #[test]
    fn a_simple_cubic_lattice_has_its_volume_fraction() {
        let mut p = Packing::new(PeriodicBox::new(6.0).unwrap());
        for k in 0..20 {
            for j in 0..6 {
                for i in 0..6 {
                    let r = Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5);
                    p.push(r, Support::None);
                }
            }
        }
        for (lo, hi) in [(5.0, 12.0), (5.3, 12.3), (2.71, 15.71)] {
            let phi = volume_fraction_in(&p, Slab { lo, hi });
            assert!((phi - PI / 6.0).abs() < 1e-12, "[{lo}, {hi}): {phi}");
        }
        let phi = volume_fraction_in(&p, Slab { lo: 5.5, hi: 5.75 });
        let quarter = PI * (0.25 - 1.0 / 48.0);
        assert!((phi - quarter).abs() < 1e-12, "{phi} against {quarter}");
    }

    /// The closed form against a midpoint-rule integration of the
    /// cross-section, for cuts through, beside and around the sphere.
    #[test]
    fn partial_volume_matches_numerical_integration() {
        let whole = PI / 6.0;
        assert!((sphere_volume_between(0.0, 0.5, -1.0, 1.0) - whole).abs() < 1e-15);
        assert_eq!(sphere_volume_between(0.0, 0.5, 0.6, 2.0), 0.0);
        // Another radius: the whole ball, and a cap of height h, pi h^2 (3r - h) / 3.
        let r: f64 = 1.5;
        let ball = 4.0 / 3.0 * PI * r.powi(3);
        assert!((sphere_volume_between(2.0, r, -1.0, 9.0) - ball).abs() < 1e-13);
        let h: f64 = 0.4;
        let cap = PI * h * h * (3.0 * r - h) / 3.0;
        assert!((sphere_volume_between(2.0, r, 2.0 + r - h, 9.0) - cap).abs() < 1e-13);
        for &(zc, lo, hi) in &[
            (0.3f64, 0.0f64, 0.5f64),
            (1.0, 0.8, 3.0),
            (0.0, -0.1, 0.25),
            (2.0, 1.7, 1.9),
        ] {
            let n = 200_000;
            let (a, b) = (lo.max(zc - 0.5), hi.min(zc + 0.5));
            let h = (b - a) / n as f64;
            let num: f64 = (0..n)
                .map(|k| {
                    let u = a + (k as f64 + 0.5) * h - zc;
                    PI * (0.25 - u * u) * h
                })
                .sum();
            let exact = sphere_volume_between(zc, 0.5, lo, hi);
            assert!(
                (exact - num).abs() < 1e-10,
                "zc={zc} [{lo},{hi}]: {exact} vs {num}"
            );
        }
        // The profile of one sphere adds up to its volume, across slabs.
        let mut p = Packing::new(packing_core::PeriodicBox::new(3.0).unwrap());
        p.push(
            packing_core::geometry::Vec3::new(1.0, 1.0, 0.73),
            packing_core::Support::None,
        );
        let prof = volume_profile(&p, 0.1);
        let total: f64 = prof.iter().map(|(_, phi)| phi * 9.0 * 0.1).sum();
        assert!((total - whole).abs() < 1e-14, "{total}");
        assert_eq!(prof.len(), 13);
        // Two slabs that split the sphere add up to the whole.
        let s = sphere_volume_between(0.37, 0.5, -5.0, 0.2)
            + sphere_volume_between(0.37, 0.5, 0.2, 5.0);
        assert!((s - whole).abs() < 1e-15);
    }
}
