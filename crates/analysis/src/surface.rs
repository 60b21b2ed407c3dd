//! Surface width and bed height (docs/model.md section 7.7).
//!
//! The base is split into `k x k` squares with `k = floor(L)` (unit squares
//! when L is an integer, as in the paper; squares of side `L / k` otherwise).
//! In each square the highest centre above it is taken; z0 is their mean and
//! sigma^2 the mean squared deviation from it. Squares with no centre above
//! them (only in very sparse beds) are left out and counted.

use packing_core::Packing;

/// The surface of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceFrame {
    /// Cycle the frame belongs to.
    pub cycle: u64,
    /// Bed height: mean of the highest centre of each square.
    pub z0: f64,
    /// Mean squared deviation of those heights from z0.
    pub sigma2: f64,
    /// Squares used.
    pub squares: usize,
    /// Squares with no sphere above them.
    pub empty_squares: usize,
}

/// The surface of a packing (cycle 0).
pub fn surface_of(packing: &Packing) -> SurfaceFrame {
    let l = packing.bbox.length();
    let k = (l.floor() as usize).max(1);
    let side = l / k as f64;
    let mut top = vec![f64::NEG_INFINITY; k * k];
    for p in &packing.pos {
        let ix = ((p.x / side) as usize).min(k - 1);
        let iy = ((p.y / side) as usize).min(k - 1);
        let t = &mut top[iy * k + ix];
        if p.z > *t {
            *t = p.z;
        }
    }
    let used: Vec<f64> = top.iter().copied().filter(|t| t.is_finite()).collect();
    let n = used.len();
    let z0 = if n > 0 {
        used.iter().sum::<f64>() / n as f64
    } else {
        f64::NAN
    };
    let sigma2 = if n > 0 {
        used.iter().map(|t| (t - z0) * (t - z0)).sum::<f64>() / n as f64
    } else {
        f64::NAN
    };
    SurfaceFrame {
        cycle: 0,
        z0,
        sigma2,
        squares: n,
        empty_squares: k * k - n,
    }
}

/// The surface-width pass: one [`SurfaceFrame`] per frame accumulated.
#[derive(Debug, Default, Clone)]
pub struct SurfaceWidth {
    rows: Vec<SurfaceFrame>,
}

impl SurfaceWidth {
    /// A new pass (it has no parameters).
    pub fn new() -> Self {
        Self::default()
    }

    /// Measures one frame.
    pub fn accumulate(&mut self, cycle: u64, packing: &Packing) {
        self.rows.push(SurfaceFrame {
            cycle,
            ..surface_of(packing)
        });
    }

    /// The per-frame results, in the order accumulated.
    pub fn finish(self) -> Vec<SurfaceFrame> {
        self.rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use packing_core::geometry::Vec3;
    use packing_core::{PeriodicBox, Support};

    /// A constructed surface: one column per unit square, heights known.
    #[test]
    fn width_of_a_constructed_surface() {
        let bbox = PeriodicBox::new(4.0).unwrap();
        let mut p = Packing::new(bbox);
        let mut hs = Vec::new();
        for iy in 0..4 {
            for ix in 0..4 {
                let h = 0.5 + ((ix + 2 * iy) % 3) as f64;
                hs.push(h);
                // A lower sphere in the same square must not count.
                p.push(
                    Vec3::new(ix as f64 + 0.5, iy as f64 + 0.5, h),
                    Support::None,
                );
                p.push(
                    Vec3::new(ix as f64 + 0.2, iy as f64 + 0.7, h - 0.3),
                    Support::None,
                );
            }
        }
        let s = surface_of(&p);
        let mean = hs.iter().sum::<f64>() / 16.0;
        let var = hs.iter().map(|h| (h - mean).powi(2)).sum::<f64>() / 16.0;
        assert!(
            (s.z0 - mean).abs() < 1e-14 && (s.sigma2 - var).abs() < 1e-14,
            "{s:?} vs {mean} {var}"
        );
        assert_eq!((s.squares, s.empty_squares), (16, 0));
    }
}
