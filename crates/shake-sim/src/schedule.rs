//! A run's stages in order: which stage each cycle belongs to, and the loop
//! that shakes a bed from any cycle to the end, one cycle stream per cycle
//! ([`crate::rng::cycle_stream`]), so that a run resumed at cycle k goes on
//! bit for bit as if it had never stopped.

use crate::bed::Bed;
use crate::cycle::{CycleReport, ShakeCycle, StageParams};
use crate::phase::CycleError;
use crate::rng::cycle_stream;

/// One stage: its parameters and how many cycles it lasts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stage {
    /// What each cycle of the stage does.
    pub params: StageParams,
    /// Number of cycles.
    pub cycles: u64,
}

/// The stages of a run and the seed its cycle streams derive from. Cycles
/// are counted from 1 over the whole run.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    /// The run's seed.
    pub seed: u64,
    /// The stages, in order.
    pub stages: Vec<Stage>,
}

/// A cycle that failed, with its number.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cycle {cycle}: {error}")]
pub struct CycleFailed {
    /// The cycle, from 1.
    pub cycle: u64,
    /// What went wrong.
    pub error: CycleError,
}

/// What the schedule hands over after each cycle.
#[derive(Debug)]
pub struct CycleDone<'a> {
    /// The cycle just run, from 1.
    pub cycle: u64,
    /// Its stage's index.
    pub stage: usize,
    /// The bed after the cycle.
    pub bed: &'a Bed,
    /// What the cycle did.
    pub report: &'a CycleReport,
}

impl Schedule {
    /// Cycles over all stages.
    pub fn total_cycles(&self) -> u64 {
        self.stages.iter().map(|s| s.cycles).sum()
    }

    /// The index of the stage that cycle `c` (from 1) belongs to; cycles past
    /// the end belong to the last stage.
    pub fn stage_of(&self, c: u64) -> usize {
        let mut end = 0;
        for (k, s) in self.stages.iter().enumerate() {
            end += s.cycles;
            if c <= end {
                return k;
            }
        }
        self.stages.len().saturating_sub(1)
    }

    /// Shakes `bed` through cycles `after + 1` to the end, calling `done`
    /// after each. A cycle that fails stops the loop with a [`CycleFailed`]
    /// (converted into the caller's error); so does an error from `done`.
    pub fn run<E: From<CycleFailed>>(
        &self,
        bed: &mut Bed,
        after: u64,
        mut done: impl FnMut(CycleDone<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        let mut current: Option<(usize, ShakeCycle)> = None;
        for cycle in after + 1..=self.total_cycles() {
            let stage = self.stage_of(cycle);
            if current.as_ref().is_none_or(|(s, _)| *s != stage) {
                current = Some((stage, ShakeCycle::new(&self.stages[stage].params)));
            }
            let shake = &mut current.as_mut().expect("set above").1;
            let report = shake
                .run(bed, &mut cycle_stream(self.seed, cycle))
                .map_err(|error| CycleFailed { cycle, error })?;
            done(CycleDone {
                cycle,
                stage,
                bed,
                report: &report,
            })?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schedule() -> Schedule {
        let p = StageParams::default();
        Schedule {
            seed: 3,
            stages: vec![
                Stage {
                    params: p,
                    cycles: 2,
                },
                Stage {
                    params: StageParams {
                        monte_carlo: false,
                        ..p
                    },
                    cycles: 3,
                },
            ],
        }
    }

    #[test]
    fn cycles_belong_to_their_stages() {
        let s = schedule();
        assert_eq!(s.total_cycles(), 5);
        let stages: Vec<usize> = (1..=6).map(|c| s.stage_of(c)).collect();
        assert_eq!(stages, [0, 0, 1, 1, 1, 1]);
    }

    /// A run resumed after cycle 3 ends with the same bits as one run
    /// straight through, and each stage runs only its own phases.
    #[test]
    fn a_resumed_schedule_ends_where_an_uninterrupted_one_does() {
        let s = schedule();
        let p = crate::deposit(
            &crate::DepositParams {
                n: 120,
                box_length: 4.0,
                seed: 3,
            },
            |_| {},
        )
        .unwrap();
        let mut whole = Bed::new(p.clone());
        let mut seen = Vec::new();
        s.run::<CycleFailed>(&mut whole, 0, |d| {
            seen.push((d.cycle, d.stage, d.report.consolidation.is_some()));
            Ok(())
        })
        .unwrap();
        assert_eq!(
            seen,
            [
                (1, 0, true),
                (2, 0, true),
                (3, 1, false),
                (4, 1, false),
                (5, 1, false)
            ]
        );
        let mut first = Bed::new(p);
        let mut at3 = None;
        s.run::<CycleFailed>(&mut first, 0, |d| {
            if d.cycle == 3 {
                at3 = Some(d.bed.packing.clone());
            }
            Ok(())
        })
        .unwrap();
        let mut resumed = Bed::new(at3.unwrap());
        s.run::<CycleFailed>(&mut resumed, 3, |_| Ok(())).unwrap();
        assert_eq!(resumed.packing.pos, whole.packing.pos);
        assert_eq!(resumed.packing.image, whole.packing.image);
    }
}
