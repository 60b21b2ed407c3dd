//! Phase 1, dilation: every height scaled by (1 + eps), then each sphere in
//! turn (in id order) given a lateral Gaussian shift of standard deviation
//! eps in x and in y, kept only if it overlaps nothing (no sphere, no wall
//! of a container) as the packing is at that moment. Heights only are
//! scaled, so in a container the dilation moves no sphere through a wall
//! (side walls are vertical, or lean outward going up).

use crate::bed::Bed;
use crate::phase::{CycleError, DilationReport, Phase, PhaseKind, PhaseReport};
use crate::rng::Stream;
use packing_core::Support;
use packing_core::geometry::Vec3;
use rand::RngExt;
use rand_distr::StandardNormal;

/// The dilation phase.
#[derive(Debug, Clone, Copy)]
pub struct Dilation {
    /// Intensity eps.
    pub eps: f64,
    /// Whether lateral shifts are applied.
    pub lateral: bool,
}

impl Phase for Dilation {
    fn kind(&self) -> PhaseKind {
        PhaseKind::Dilation
    }

    fn apply(&mut self, bed: &mut Bed, rng: &mut Stream) -> Result<PhaseReport, CycleError> {
        let mut lateral_kept = 0;
        let s = 1.0 + self.eps;
        for (p, sup) in bed
            .packing
            .pos
            .iter_mut()
            .zip(bed.packing.support.iter_mut())
        {
            p.z *= s;
            // Every contact is broken: nothing rests on anything now.
            *sup = Support::None;
        }
        bed.rebuild_grid();
        if self.lateral {
            for i in 0..bed.packing.len() {
                let dx: f64 = rng.sample::<f64, _>(StandardNormal) * self.eps;
                let dy: f64 = rng.sample::<f64, _>(StandardNormal) * self.eps;
                let r = bed.packing.pos[i] + Vec3::new(dx, dy, 0.0);
                let radius = bed.packing.radius[i];
                // A shift through a wall is rejected, as one into a sphere.
                if bed.packing.container.admits(&r, radius)
                    && !bed.grid.overlaps_any(r, radius, i as u32)
                {
                    bed.packing.set_position(i, r);
                    bed.grid.update(i as u32, &bed.packing.pos[i]);
                    lateral_kept += 1;
                }
            }
        }
        Ok(PhaseReport::Dilation(DilationReport {
            phi_bed: bed.bed_volume_fraction(),
            lateral_kept,
        }))
    }
}
