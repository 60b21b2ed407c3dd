//! Phase 3, nonsequential stabilization (docs/model.md section 5.3), in
//! either of two readings of the paper's rule ([`StabilizationRule`]).
//!
//! Both take spheres in order of increasing height (ties by id) and settle
//! each by the kernel against all the others where they are at that moment,
//! settled or not, so a sphere may come to rest on one that has not had its
//! turn yet. They differ in what happens when that one later moves:
//!
//! - **passes**: the whole bed is taken again, in the new order of height,
//!   until a pass in which no sphere moves ("until no further rolling is
//!   possible"). A sphere whose last settle left it exactly where it was,
//!   and near which nothing has moved since, would be left where it is
//!   again, so it is not settled again: the result is bit for bit that of
//!   settling every sphere in every pass ([`plain_passes`], the tests'
//!   oracle), at a fraction of the settle calls.
//! - **queue**: a sphere rejoins a queue by height only when one of its
//!   three supports moves; the phase ends when the queue is empty.
//!
//! A settle that moves a sphere by less than the kernel's `MOVE_TOL` counts
//! as no move, so round-off cannot keep either going. Every settle lowers
//! the total height, so both end; a bound on settle calls turns a bug into
//! an error naming the spheres involved.

use crate::bed::Bed;
use crate::phase::{CycleError, Phase, PhaseKind, PhaseReport, StabilizationReport};
use crate::rng::{self, Stream};
use packing_core::tolerance::MOVE_TOL;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Settle calls allowed per sphere, on average, before stabilization is
/// declared stuck. Real cycles take one to a few.
const MAX_SETTLES_PER_SPHERE: u64 = 1000;

/// Passes allowed before stabilization is declared stuck (real cycles
/// take a few to a few tens, growing with depth).
const MAX_PASSES: u64 = 100_000;

/// Distance from a moved centre within which a sphere counts as having a
/// changed neighbourhood: the contact shell (1 + `CONTACT_TOL`) with a
/// margin far above any tolerance, so that no sphere whose contacts could
/// have changed is ever skipped.
const NEIGHBOURHOOD: f64 = 1.001;

/// Which reading of the paper's rule a stabilization follows (module doc,
/// docs/model.md section 5.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StabilizationRule {
    /// Whole passes in order of height until a pass moves nothing.
    #[default]
    Passes,
    /// A queue by height; a sphere rejoins it when a support moves.
    Queue,
}

impl StabilizationRule {
    /// The rule's name, as scenes spell it.
    pub fn name(self) -> &'static str {
        match self {
            StabilizationRule::Passes => "passes",
            StabilizationRule::Queue => "queue",
        }
    }
}

/// The stabilization phase.
#[derive(Debug, Clone, Copy, Default)]
pub struct Stabilization {
    /// The reading of the rule it follows.
    pub rule: StabilizationRule,
}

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
        let report = match self.rule {
            StabilizationRule::Passes => passes(bed, rng, true)?,
            StabilizationRule::Queue => queue(bed, rng)?,
        };
        Ok(PhaseReport::Stabilization(report))
    }
}

/// The error of a stabilization that hit its bound: the spheres settled
/// most often, with their counts.
fn stuck(settles: u64, count: &[u32]) -> CycleError {
    let mut worst: Vec<(u32, u32)> = count
        .iter()
        .enumerate()
        .map(|(k, &c)| (k as u32, c))
        .collect();
    worst.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    worst.truncate(8);
    CycleError::Stuck { settles, worst }
}

/// The passes reading, settling every sphere in every pass: what
/// [`StabilizationRule::Passes`] must equal bit for bit (the tests compare
/// the two).
pub fn plain_passes(bed: &mut Bed, rng: &mut Stream) -> Result<StabilizationReport, CycleError> {
    passes(bed, rng, false)
}

/// Whole passes in order of height until one moves no sphere by more than
/// `MOVE_TOL`. With `skip`, a sphere is not settled when its last settle
/// was an exact no-op (same centre to the bit, same supports, no random
/// number drawn) and no centre within [`NEIGHBOURHOOD`] of it has changed
/// since: the kernel is a function of the sphere's centre and of the
/// centres of its contacts, so it would be the same no-op again.
fn passes(bed: &mut Bed, rng: &mut Stream, skip: bool) -> Result<StabilizationReport, CycleError> {
    bed.settler.guard_projection(true);
    let result = passes_guarded(bed, rng, skip);
    bed.settler.guard_projection(false);
    result
}

/// [`passes`], with the kernel's projection guard on: spheres settled again
/// and again must not walk into their neighbours by round-off.
fn passes_guarded(
    bed: &mut Bed,
    rng: &mut Stream,
    skip: bool,
) -> Result<StabilizationReport, CycleError> {
    let mut report = StabilizationReport::default();
    let n = bed.packing.len();
    let bound = MAX_SETTLES_PER_SPHERE * n as u64;
    let mut count = vec![0u32; n];
    // at_rest[i]: settling i would leave it exactly where it is.
    let mut at_rest = vec![false; n];
    let mut order: Vec<u32> = (0..n as u32).collect();
    // Random numbers the kernel drew: a settle that drew one is no no-op.
    let draws = std::cell::Cell::new(0u64);
    let mut tie = || {
        draws.set(draws.get() + 1);
        rng::uniform(rng)
    };
    loop {
        if report.passes >= MAX_PASSES {
            return Err(stuck(report.settles, &count));
        }
        report.passes += 1;
        let pos = &bed.packing.pos;
        order.sort_by(|&a, &b| {
            pos[a as usize]
                .z
                .total_cmp(&pos[b as usize].z)
                .then(a.cmp(&b))
        });
        let mut moved = false;
        for &i in &order {
            let i = i as usize;
            if skip && at_rest[i] {
                continue;
            }
            if report.settles >= bound {
                return Err(stuck(report.settles, &count));
            }
            let (old_pos, old_image, old_support) = (
                bed.packing.pos[i],
                bed.packing.image[i],
                bed.packing.support[i],
            );
            let drawn = draws.get();
            let out = settle_counted(bed, i, &mut tie, &mut report, &mut count)?;
            moved |= out.displacement > MOVE_TOL;
            if !skip {
                continue;
            }
            let new_pos = bed.packing.pos[i];
            let same_centre = bits(old_pos) == bits(new_pos) && old_image == bed.packing.image[i];
            if !same_centre {
                // Every sphere near where i was or is now has another
                // neighbourhood (i itself among them).
                // Unit spheres: NEIGHBOURHOOD; with sizes, the same margin
                // past sphere i's reach to the largest.
                let reach = if bed.grid.all_unit() {
                    NEIGHBOURHOOD
                } else {
                    bed.packing.radius[i] + bed.grid.largest_radius() + (NEIGHBOURHOOD - 1.0)
                };
                for c in [old_pos, new_pos] {
                    bed.grid
                        .for_each_within(c, reach, |k, _, _| at_rest[k as usize] = false);
                }
                at_rest[i] = false;
            } else {
                at_rest[i] = old_support == out.support && draws.get() == drawn;
            }
        }
        if !moved {
            break;
        }
    }
    report.skipped = report.passes * n as u64 - report.settles;
    Ok(report)
}

/// Settles sphere `i`, counting the call (and, for a sphere settled before
/// in this phase, the repeat) in the report.
fn settle_counted(
    bed: &mut Bed,
    i: usize,
    tie: &mut impl packing_core::TieBreak,
    report: &mut StabilizationReport,
    count: &mut [u32],
) -> Result<packing_core::SettleOutcome, CycleError> {
    let out = bed
        .settler
        .settle(&mut bed.packing, &mut bed.grid, i, tie)?;
    report.settles += 1;
    if count[i] > 0 {
        report.resettles += 1;
    }
    count[i] += 1;
    Ok(out)
}

fn bits(v: packing_core::geometry::Vec3) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

/// The queue reading: a heap by height, a sphere pushed again when one of
/// its supports moves.
fn queue(bed: &mut Bed, rng: &mut Stream) -> Result<StabilizationReport, CycleError> {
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
            return Err(stuck(report.settles, &count));
        }
        let old = bed.packing.support[i];
        let out = settle_counted(bed, i, &mut tie, &mut report, &mut count)?;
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
    Ok(report)
}
