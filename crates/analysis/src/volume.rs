//! Volume fraction of a horizontal slab (docs/model.md section 7.1), with spheres
//! cut by the slab's planes counted by their exact partial volume, and a
//! height profile.

use crate::slab::{Slab, SlabError};
use packing_core::Packing;
use std::f64::consts::PI;

/// The volume of a sphere of diameter 1 centred at height `zc` that lies
/// between the planes `lo` and `hi`: the integral of the cross-section
/// `pi (1/4 - u^2)` over the part of `[lo - zc, hi - zc]` inside `[-1/2, 1/2]`.
#[inline]
pub fn sphere_volume_between(zc: f64, lo: f64, hi: f64) -> f64 {
    let a = (lo - zc).clamp(-0.5, 0.5);
    let b = (hi - zc).clamp(-0.5, 0.5);
    if b <= a {
        return 0.0;
    }
    let f = |u: f64| PI * (0.25 * u - u * u * u / 3.0);
    f(b) - f(a)
}

/// The volume fraction of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeFrame {
    /// Cycle the frame belongs to.
    pub cycle: u64,
    /// The slab measured.
    pub slab: Slab,
    /// Sphere volume inside the slab over the slab volume.
    pub phi: f64,
}

/// The bulk volume-fraction pass.
#[derive(Debug, Clone)]
pub struct VolumeFraction {
    margin: f64,
    rows: Vec<VolumeFrame>,
}

/// Volume fraction of `packing` in `slab`.
pub fn volume_fraction_in(packing: &Packing, slab: Slab) -> f64 {
    let l = packing.bbox.length();
    let v: f64 = packing
        .pos
        .iter()
        .map(|p| sphere_volume_between(p.z, slab.lo, slab.hi))
        .sum();
    v / (l * l * slab.thickness())
}

impl VolumeFraction {
    /// A pass over the bulk slab with the given margin (see
    /// [`crate::BULK_MARGIN`]).
    pub fn new(margin: f64) -> Self {
        Self {
            margin,
            rows: Vec::new(),
        }
    }

    /// Measures one frame.
    pub fn accumulate(&mut self, cycle: u64, packing: &Packing) -> Result<(), SlabError> {
        let slab = Slab::bulk(packing, self.margin)?;
        self.rows.push(VolumeFrame {
            cycle,
            slab,
            phi: volume_fraction_in(packing, slab),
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
    let l = packing.bbox.length();
    let top = packing.pos.iter().map(|p| p.z + 0.5).fold(0.0, f64::max);
    let n = (top / width).ceil() as usize;
    let mut v = vec![0.0; n];
    for p in &packing.pos {
        let k0 = (((p.z - 0.5) / width).floor().max(0.0)) as usize;
        let k1 = (((p.z + 0.5) / width).floor() as usize).min(n.saturating_sub(1));
        for (k, slot) in v.iter_mut().enumerate().take(k1 + 1).skip(k0) {
            let lo = k as f64 * width;
            *slot += sphere_volume_between(p.z, lo, lo + width);
        }
    }
    v.into_iter()
        .enumerate()
        .map(|(k, vol)| (k as f64 * width, vol / (l * l * width)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form against a midpoint-rule integration of the
    /// cross-section, for cuts through, beside and around the sphere.
    #[test]
    fn partial_volume_matches_numerical_integration() {
        let whole = PI / 6.0;
        assert!((sphere_volume_between(0.0, -1.0, 1.0) - whole).abs() < 1e-15);
        assert_eq!(sphere_volume_between(0.0, 0.6, 2.0), 0.0);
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
            let exact = sphere_volume_between(zc, lo, hi);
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
        let s = sphere_volume_between(0.37, -5.0, 0.2) + sphere_volume_between(0.37, 0.2, 5.0);
        assert!((s - whole).abs() < 1e-15);
    }
}
