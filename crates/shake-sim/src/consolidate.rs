//! Phase 2, Monte Carlo consolidation: downhill-only hard-sphere moves.
//!
//! A trial picks a sphere uniformly at random and proposes `r + d a`, each
//! component of `a` uniform in [-1, 1]; it is accepted if it lowers the
//! sphere and overlaps nothing (spheres or base). A trial with `a_z >= 0`
//! cannot lower the sphere and is rejected without an overlap check (the same
//! algorithm, cheaper). Trials are counted in batches; after the first batch
//! whose acceptance falls below e the phase stops. N_MC counts every trial.

use crate::cycle::{Bed, CycleError, CycleReport, Phase};
use crate::rng::Stream;
use packing_core::geometry::Vec3;
use rand::RngExt;

/// The Monte Carlo consolidation phase.
#[derive(Debug, Clone, Copy)]
pub struct Consolidation {
    /// Step size d.
    pub d: f64,
    /// Efficiency threshold e.
    pub e: f64,
    /// Trials per batch; `None` is one sweep (N trials), the default: the
    /// natural unit in which every sphere gets one trial on average.
    pub batch: Option<u64>,
}

impl Phase for Consolidation {
    fn name(&self) -> &'static str {
        "consolidation"
    }

    fn apply(&mut self, bed: &mut Bed, rng: &mut Stream, report: &mut CycleReport) -> Result<(), CycleError> {
        let n = bed.packing.len();
        let batch = self.batch.unwrap_or(n as u64).max(1);
        let (mut trials, mut accepted_total) = (0u64, 0u64);
        loop {
            let mut accepted = 0u64;
            for _ in 0..batch {
                let i = rng.random_range(0..n);
                let a: [f64; 3] = [rng.random(), rng.random(), rng.random()];
                let az = 2.0 * a[2] - 1.0;
                if az >= 0.0 {
                    continue;
                }
                let p = bed.packing.pos[i];
                let r = p + Vec3::new((2.0 * a[0] - 1.0) * self.d, (2.0 * a[1] - 1.0) * self.d, az * self.d);
                if r.z < 0.5 || bed.grid.any_closer_than(r, 1.0, i as u32) {
                    continue;
                }
                bed.packing.set_position(i, r);
                bed.grid.update(i as u32, &bed.packing.pos[i]);
                accepted += 1;
            }
            trials += batch;
            accepted_total += accepted;
            let acceptance = accepted as f64 / batch as f64;
            if acceptance < self.e {
                report.mc_last_acceptance = acceptance;
                break;
            }
        }
        report.mc_trials = trials;
        report.mc_accepted = accepted_total;
        report.phi_bed_consolidated = bed.bed_volume_fraction();
        Ok(())
    }
}
