//! Phase 3, nonsequential stabilization.
//!
//! Spheres are taken in order of increasing height (ties by id) and each is
//! settled by the kernel against all the others where they are at that
//! moment, settled or not. A sphere may come to rest on one that has not had
//! its turn yet; when that one later moves, every sphere whose supports
//! include it has lost a support and rejoins the queue at its current
//! height. The phase ends when the queue is empty: no sphere can move. A
//! settle that moves a sphere by less than the kernel's `MOVE_TOL` counts as
//! no move, so round-off cannot keep the queue going. Every settle lowers
//! the total height, so the phase ends; a bound on settle calls turns a bug
//! into an error naming the spheres involved.

use crate::bed::Bed;
use crate::phase::{CycleError, Phase, PhaseKind, PhaseReport, StabilizationReport};
use crate::rng::{self, Stream};
use packing_core::tolerance::MOVE_TOL;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Settle calls allowed per sphere, on average, before stabilization is
/// declared stuck. Real cycles take one to a few.
const MAX_SETTLES_PER_SPHERE: u64 = 1000;

/// The stabilization phase.
#[derive(Debug, Clone, Copy, Default)]
pub struct Stabilization;

/// A queue key: height, then id, in increasing order.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Key(f64, u32);
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0).then(self.1.cmp(&o.1))
    }
}

impl Phase for Stabilization {
    fn kind(&self) -> PhaseKind {
        PhaseKind::Stabilization
    }

    fn apply(&mut self, bed: &mut Bed, rng: &mut Stream) -> Result<PhaseReport, CycleError> {
        let mut report = StabilizationReport::default();
        let n = bed.packing.len();
        // leaning[j]: spheres whose supports include j.
        let mut leaning: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (i, s) in bed.packing.support.iter().enumerate() {
            for j in s.spheres() {
                leaning[j.index()].push(i as u32);
            }
        }
        let mut queued = vec![true; n];
        let mut heap: BinaryHeap<Reverse<Key>> = (0..n)
            .map(|i| Reverse(Key(bed.packing.pos[i].z, i as u32)))
            .collect();
        let mut count = vec![0u32; n];
        let bound = MAX_SETTLES_PER_SPHERE * n as u64;
        let mut tie = || rng::uniform(rng);
        while let Some(Reverse(Key(_, i))) = heap.pop() {
            let i = i as usize;
            queued[i] = false;
            if report.settles >= bound {
                let mut worst: Vec<(u32, u32)> = count
                    .iter()
                    .enumerate()
                    .map(|(k, &c)| (k as u32, c))
                    .collect();
                worst.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
                worst.truncate(8);
                return Err(CycleError::Stuck {
                    settles: report.settles,
                    worst,
                });
            }
            let old = bed.packing.support[i];
            let out = bed
                .settler
                .settle(&mut bed.packing, &mut bed.grid, i, &mut tie)?;
            report.settles += 1;
            if count[i] > 0 {
                report.resettles += 1;
            }
            count[i] += 1;
            if old != out.support {
                for j in old.spheres() {
                    leaning[j.index()].retain(|&k| k as usize != i);
                }
                for j in out.support.spheres() {
                    leaning[j.index()].push(i as u32);
                }
            }
            if out.displacement > MOVE_TOL {
                // Spheres resting on i have lost a support.
                for &k in &leaning[i] {
                    let k = k as usize;
                    if !queued[k] {
                        queued[k] = true;
                        heap.push(Reverse(Key(bed.packing.pos[k].z, k as u32)));
                    }
                }
            }
        }
        Ok(PhaseReport::Stabilization(report))
    }
}
