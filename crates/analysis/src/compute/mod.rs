//! The passes computed from a run's frames, each with its [`crate::Pass`]:
//! their tables and summary lines (the steady-state summary reads the
//! others' tables instead: [`crate::steady::output`]). The runner loops over
//! [`crate::PASSES`] and writes what comes back; what a pass computes, and
//! what its tables hold, is here.
//!
//! Per-frame work runs in parallel over frames (rayon) and sums partial
//! results in frame order, so the tables have the same bits on any number
//! of threads.

mod common;
mod frames;
mod sized;
mod tracks;
mod walled;
mod windowed;

pub use common::{PassError, Progress, Silent};

pub use frames::{BRIDGES, COORDINATION, SURFACE, VOLUME};
pub use sized::{CLASS_MOTION, CLASS_PAIRS, SEGREGATION};
pub use tracks::{BRIDGE_TRACKS, BridgeMeans, OLD_AFTER, frame_bridges};
pub use walled::WALLS;
pub use windowed::{CONTACTS, DISPLACEMENT, HOLES, PAIRS};

#[cfg(test)]
mod tests {
    use super::*;
    use packing_core::geometry::Vec3;
    use packing_core::test_util::lcg;
    use packing_core::{Packing, PeriodicBox, Support};

    /// A loose jittered lattice (spacing 1.2, no contacts) in L = 6,
    /// ten layers high, shaken a little from frame to frame.
    fn frames(count: u64) -> Vec<(u64, Packing)> {
        let mut rnd = lcg(7);
        (0..count)
            .map(|c| {
                let mut p = Packing::new(PeriodicBox::new(6.0).unwrap());
                for iz in 0..10 {
                    for ix in 0..5 {
                        for iy in 0..5 {
                            let j = |r: &mut dyn FnMut() -> f64| 0.1 * (r() - 0.5);
                            let at = Vec3::new(
                                1.2 * ix as f64 + 0.3 + j(&mut rnd),
                                1.2 * iy as f64 + 0.3 + j(&mut rnd),
                                0.6 + 1.2 * iz as f64 + j(&mut rnd),
                            );
                            p.push(at, Support::None);
                        }
                    }
                }
                (c, p)
            })
            .collect()
    }

    /// Every pass makes the tables its identity names, in that order, and
    /// the runner can write them without knowing what they hold.
    #[test]
    fn every_pass_makes_the_tables_it_names() {
        let frames = frames(6);
        for pass in crate::PASSES {
            let crate::Source::Frames(compute) = pass.source else {
                continue;
            };
            let out = compute(&frames, 2, &Silent).unwrap();
            let names: Vec<&str> = out.tables.iter().map(|t| t.name).collect();
            assert_eq!(names, pass.tables, "{}", pass.name);
            assert!(
                out.tables[0].rows() > 0,
                "{} wrote an empty main table",
                pass.name
            );
        }
        let series = vec![("phi".to_string(), vec![(1, 0.5), (2, 0.7), (3, 0.6)])];
        let steady = crate::steady::output(
            crate::steady::SteadyInputs {
                per_frame: series,
                ..Default::default()
            },
            2,
        );
        assert_eq!(steady.tables[0].name, crate::steady::PASS.tables[0]);
        assert!(
            steady.summary.starts_with("phi = 0.6500"),
            "{}",
            steady.summary
        );
    }

    /// A frame a pass cannot measure is named by its cycle.
    #[test]
    fn a_frame_without_bulk_is_named_by_its_cycle() {
        let mut frames = frames(3);
        frames[2].1 = Packing::new(PeriodicBox::new(6.0).unwrap());
        let crate::Source::Frames(volume) = VOLUME.source else {
            unreachable!("volume is computed from frames")
        };
        let err = volume(&frames, 0, &Silent).unwrap_err();
        assert!(err.to_string().starts_with("cycle 2: "), "{err}");
    }
}
