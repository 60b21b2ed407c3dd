//! One Monte Carlo trial's draws, shared by both schemes (the serial one in
//! [`crate::consolidate`], the domains of [`crate::checkerboard`]), so that
//! a trial means the same draws whichever scheme makes it.

use crate::rng::Stream;
use packing_core::geometry::Vec3;
use rand::RngExt;

/// What a scheme needs of a consolidation to make its trials and stop:
/// the step d, the threshold e and the batch (`None`: one sweep).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Trials {
    pub d: f64,
    pub e: f64,
    pub batch: Option<u64>,
}

/// One trial's draws (docs/model.md section 5, phase 2): a sphere among
/// `n`, then a_z, and a_x and a_y only if a_z < 0; `None` for a trial that
/// cannot go down (rejected before the other two are drawn), else the sphere
/// and its step `d a`. Both schemes draw their trials with it.
#[inline(always)]
pub(crate) fn draw_trial(rng: &mut Stream, n: usize, d: f64) -> Option<(usize, Vec3)> {
    let i = crate::rng::index(rng, n);
    let az = 2.0 * rng.random::<f64>() - 1.0;
    if az >= 0.0 {
        return None;
    }
    let (ax, ay) = (
        2.0 * rng.random::<f64>() - 1.0,
        2.0 * rng.random::<f64>() - 1.0,
    );
    Some((i, Vec3::new(ax * d, ay * d, az * d)))
}
