//! Phase 2, Monte Carlo consolidation: downhill-only hard-sphere moves.
//!
//! A trial picks a sphere uniformly at random and proposes `r + d a`, each
//! component of `a` uniform in [-1, 1]; it is accepted if it lowers the
//! sphere and overlaps nothing (spheres or base). A trial with `a_z >= 0`
//! cannot lower the sphere and is rejected without an overlap check (the same
//! algorithm, cheaper). Trials are counted in batches; after the first batch
//! whose acceptance falls below e the phase stops. N_MC counts every trial.
//!
//! Overlaps are checked against Verlet neighbour lists ([`SKIN`]) over
//! unwrapped positions, refreshed sphere by sphere: the same accept/reject
//! decisions as a check against all spheres, without a grid lookup per
//! trial.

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

/// Skin of the neighbour lists (see [`Neighbours`]). 0.3 keeps about ten
/// neighbours per sphere in a dilated bed and lets a sphere take some 30
/// accepted steps of size 0.01 before its list is refreshed.
pub const SKIN: f64 = 0.3;

/// Verlet neighbour lists with a reference position per sphere: spheres i
/// and j are listed as neighbours exactly when their reference positions are
/// closer than `1 + SKIN`. Every sphere stays within `SKIN / 2` of its
/// reference (when it would leave, its reference moves to where it is and its
/// list is recomputed, in both directions), so two spheres that are not
/// listed are at least `1 + SKIN - SKIN` apart: the lists never miss an
/// overlap. Each entry carries the periodic shift (a multiple of L in x and
/// y) that brings the neighbour's unwrapped position next to the sphere's.
struct Neighbours {
    bbox: packing_core::PeriodicBox,
    /// Per sphere: (neighbour, periods to add to its unwrapped x and y).
    lists: Vec<Vec<(u32, [i16; 2])>>,
    refs: Vec<Vec3>,
    grid: packing_core::CellGrid,
}

impl Neighbours {
    fn wrapped(&self, u: &Vec3) -> Vec3 {
        Vec3::new(
            self.bbox.wrap_coord(u.x).0,
            self.bbox.wrap_coord(u.y).0,
            u.z,
        )
    }

    fn build(bbox: packing_core::PeriodicBox, upos: &[Vec3]) -> Self {
        let wrapped: Vec<Vec3> = upos
            .iter()
            .map(|u| Vec3::new(bbox.wrap_coord(u.x).0, bbox.wrap_coord(u.y).0, u.z))
            .collect();
        let grid = packing_core::CellGrid::from_positions(bbox, 1.0, &wrapped);
        let mut nb = Self {
            bbox,
            lists: vec![Vec::new(); upos.len()],
            refs: upos.to_vec(),
            grid,
        };
        for i in 0..upos.len() {
            let found = nb.query(i);
            nb.lists[i] = found;
        }
        nb
    }

    /// The spheres whose references are within `1 + SKIN` of `refs[i]`, with shifts.
    fn query(&self, i: usize) -> Vec<(u32, [i16; 2])> {
        let l = self.bbox.length();
        let ri = self.refs[i];
        let wi = self.wrapped(&ri);
        let mut out = Vec::with_capacity(16);
        self.grid.for_each_within(wi, 1.0 + SKIN, |j, q, _| {
            if j as usize != i {
                let s = (q - wi) + ri - self.refs[j as usize];
                out.push((j, [(s.x / l).round() as i16, (s.y / l).round() as i16]));
            }
        });
        out
    }

    /// Moves sphere i's reference to `u` and recomputes its neighbours.
    fn refresh(&mut self, i: usize, u: Vec3) {
        for (j, _) in std::mem::take(&mut self.lists[i]) {
            self.lists[j as usize].retain(|e| e.0 as usize != i);
        }
        self.refs[i] = u;
        let w = self.wrapped(&u);
        self.grid.update(i as u32, &w);
        let found = self.query(i);
        for &(j, s) in &found {
            self.lists[j as usize].push((i as u32, [-s[0], -s[1]]));
        }
        self.lists[i] = found;
    }

    #[inline]
    fn overlaps(&self, i: usize, r: &Vec3, upos: &[Vec3]) -> bool {
        let l = self.bbox.length();
        self.lists[i].iter().any(|&(j, s)| {
            let q = upos[j as usize];
            let (dx, dy, dz) = (
                r.x - q.x - l * s[0] as f64,
                r.y - q.y - l * s[1] as f64,
                r.z - q.z,
            );
            dx * dx + dy * dy + dz * dz < 1.0
        })
    }
}

impl Phase for Consolidation {
    fn name(&self) -> &'static str {
        "consolidation"
    }

    fn apply(
        &mut self,
        bed: &mut Bed,
        rng: &mut Stream,
        report: &mut CycleReport,
    ) -> Result<(), CycleError> {
        let n = bed.packing.len();
        let batch = self.batch.unwrap_or(n as u64).max(1);
        // Moves are made on unwrapped positions, checked against neighbour
        // lists; the packing and its grid are brought up to date at the end.
        let mut upos: Vec<Vec3> = (0..n).map(|i| bed.packing.unwrapped(i)).collect();
        let mut nb = Neighbours::build(bed.packing.bbox, &upos);
        let half_skin2 = 0.25 * SKIN * SKIN;
        let (mut trials, mut accepted_total) = (0u64, 0u64);
        loop {
            let mut accepted = 0u64;
            for _ in 0..batch {
                let i = rng.random_range(0..n);
                // The vertical component first: a trial that cannot go down
                // is rejected before the other two are drawn.
                let az = 2.0 * rng.random::<f64>() - 1.0;
                if az >= 0.0 {
                    continue;
                }
                let (ax, ay) = (
                    2.0 * rng.random::<f64>() - 1.0,
                    2.0 * rng.random::<f64>() - 1.0,
                );
                let r = upos[i] + Vec3::new(ax * self.d, ay * self.d, az * self.d);
                if r.z < 0.5 || nb.overlaps(i, &r, &upos) {
                    continue;
                }
                upos[i] = r;
                accepted += 1;
                if (r - nb.refs[i]).norm_squared() > half_skin2 {
                    nb.refresh(i, r);
                }
            }
            trials += batch;
            accepted_total += accepted;
            let acceptance = accepted as f64 / batch as f64;
            if acceptance < self.e {
                report.mc_last_acceptance = acceptance;
                break;
            }
        }
        write_back(bed, &upos);
        bed.rebuild_grid();
        report.mc_trials = trials;
        report.mc_accepted = accepted_total;
        report.phi_bed_consolidated = bed.bed_volume_fraction();
        Ok(())
    }
}

/// Puts unwrapped positions back into the packing (wrapped, with images).
fn write_back(bed: &mut Bed, upos: &[Vec3]) {
    for (i, u) in upos.iter().enumerate() {
        let (x, ix) = bed.packing.bbox.wrap_coord(u.x);
        let (y, iy) = bed.packing.bbox.wrap_coord(u.y);
        bed.packing.pos[i] = Vec3::new(x, y, u.z);
        bed.packing.image[i] = [ix, iy];
    }
}
