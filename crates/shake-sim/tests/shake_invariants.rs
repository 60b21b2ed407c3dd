//! Invariants after every phase of real shake cycles: nothing overlaps after
//! any phase; after stabilization every sphere is stable; stabilization never
//! raises the total height; bridges (mutual supports) appear.

use packing_core::check::{check_overlaps, check_packing};
use shake_sim::consolidate::Consolidation;
use shake_sim::dilate::Dilation;
use shake_sim::rng::{Stream, cycle_stream};
use shake_sim::stabilize::Stabilization;
use shake_sim::{Bed, CycleError, CycleReport, Phase, PhaseKind, PhaseReport, ShakeCycle};
use shake_sim::{DepositParams, StageParams, deposit};

/// Runs an inner phase, then checks the invariants it must leave.
struct Checked<P: Phase> {
    inner: P,
    stable_after: bool,
}

impl<P: Phase> Phase for Checked<P> {
    fn kind(&self) -> PhaseKind {
        self.inner.kind()
    }
    fn apply(&mut self, bed: &mut Bed, rng: &mut Stream) -> Result<PhaseReport, CycleError> {
        let height_before: f64 = bed.packing.pos.iter().map(|p| p.z).sum();
        let report = self.inner.apply(bed, rng)?;
        let rep = if self.stable_after {
            check_packing(&bed.packing)
        } else {
            check_overlaps(&bed.packing)
        };
        assert!(
            rep.is_ok() && rep.max_depth < 1e-9,
            "after {}: {:?}",
            self.kind().name(),
            rep
        );
        let height_after: f64 = bed.packing.pos.iter().map(|p| p.z).sum();
        if self.stable_after {
            assert!(
                height_after <= height_before + 1e-9 * bed.packing.len() as f64,
                "stabilization raised the bed"
            );
        }
        // The grid follows every move.
        let fresh = packing_core::CellGrid::from_positions(bed.packing.bbox, 1.0, &bed.packing.pos);
        for (i, p) in bed.packing.pos.iter().enumerate().step_by(97) {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            bed.grid
                .for_each_within(*p, 1.5, |j, q, _| a.push((j, q.x.to_bits(), q.z.to_bits())));
            fresh.for_each_within(*p, 1.5, |j, q, _| b.push((j, q.x.to_bits(), q.z.to_bits())));
            a.sort();
            b.sort();
            assert_eq!(
                a,
                b,
                "grid out of step around sphere {i} after {}",
                self.kind().name()
            );
        }
        Ok(report)
    }
}

fn checked_cycle(p: &StageParams) -> ShakeCycle {
    let mut phases: Vec<Box<dyn Phase>> = vec![Box::new(Checked {
        inner: Dilation {
            eps: p.eps,
            lateral: p.lateral,
        },
        stable_after: false,
    })];
    if p.monte_carlo {
        phases.push(Box::new(Checked {
            inner: Consolidation {
                d: p.d,
                e: p.e,
                batch: p.batch,
                scheme: p.scheme,
            },
            stable_after: false,
        }));
    }
    phases.push(Box::new(Checked {
        inner: Stabilization {
            rule: p.stabilization,
        },
        stable_after: true,
    }));
    ShakeCycle::from_phases(phases)
}

fn shake(eps: f64, monte_carlo: bool, cycles: u64) -> (Bed, Vec<CycleReport>) {
    let p0 = deposit(
        &DepositParams {
            n: 600,
            box_length: 6.0,
            seed: 3,
        },
        |_| {},
    )
    .unwrap();
    let mut bed = Bed::new(p0);
    let params = StageParams {
        eps,
        monte_carlo,
        ..StageParams::default()
    };
    let mut cycle = checked_cycle(&params);
    let reports = (1..=cycles)
        .map(|c| cycle.run(&mut bed, &mut cycle_stream(3, c)).unwrap())
        .collect();
    (bed, reports)
}

#[test]
fn every_phase_keeps_the_invariants_at_large_eps() {
    let (_, r) = shake(0.5, true, 3);
    for c in &r {
        let (dil, mc, st) = (
            c.dilation.unwrap(),
            c.consolidation.unwrap(),
            c.stabilization.unwrap(),
        );
        assert!(mc.trials > 0 && mc.last_acceptance < 0.01);
        assert!(dil.phi_bed < mc.phi_bed, "consolidation compacts: {c:?}");
        assert!(st.settles >= 600);
        // Every phase's time is filed under its own kind.
        assert!(c.seconds_of(PhaseKind::Consolidation).is_some());
    }
    assert!(
        r.last().unwrap().mutual_supports > 0,
        "shaking makes bridges: {:?}",
        r.last()
    );
}

#[test]
fn every_phase_keeps_the_invariants_at_small_eps_and_without_monte_carlo() {
    shake(0.05, true, 3);
    let (_, r) = shake(0.5, false, 2);
    assert!(r.iter().all(|c| c.consolidation.is_none()
        && c.seconds_of(PhaseKind::Consolidation).is_none()
        && c.dilation.is_some()
        && c.stabilization.is_some()));
}

#[test]
fn the_cycle_has_only_the_phases_asked_for() {
    let all = ShakeCycle::new(&StageParams::default());
    assert_eq!(
        all.phase_kinds(),
        vec![
            PhaseKind::Dilation,
            PhaseKind::Consolidation,
            PhaseKind::Stabilization
        ]
    );
    let no_mc = ShakeCycle::new(&StageParams {
        monte_carlo: false,
        scheme: shake_sim::consolidate::Scheme::Serial,
        ..StageParams::default()
    });
    assert_eq!(
        no_mc.phase_kinds(),
        vec![PhaseKind::Dilation, PhaseKind::Stabilization]
    );
}

#[test]
fn a_cycle_is_a_pure_function_of_its_stream() {
    let p0 = deposit(
        &DepositParams {
            n: 400,
            box_length: 5.0,
            seed: 8,
        },
        |_| {},
    )
    .unwrap();
    let params = StageParams {
        eps: 0.3,
        ..StageParams::default()
    };
    let run = || {
        let mut bed = Bed::new(p0.clone());
        let mut c = ShakeCycle::new(&params);
        for k in 1..=2 {
            c.run(&mut bed, &mut cycle_stream(8, k)).unwrap();
        }
        bed.packing
    };
    assert_eq!(run(), run());
}

/// Beds of unequal spheres (equal volumes of diameters 1 and 1.5; a 1 : 3
/// intruder on the base) keep every invariant through whole cycles, under
/// both readings of the stabilization, at both intensities.
#[test]
fn every_phase_keeps_the_invariants_with_sizes() {
    use shake_sim::sizes::{By, Distribution, Intruder, Place, Sizes};
    use shake_sim::{StabilizationRule, deposit_sized};
    let mixtures = [
        Sizes {
            distribution: Distribution::Discrete {
                diameters: vec![1.0, 1.5],
                fractions: vec![0.5, 0.5],
                by: By::Volume,
            },
            intruders: vec![],
        },
        Sizes {
            distribution: Distribution::Single(1.0),
            intruders: vec![Intruder {
                diameter: 3.0,
                place: Place::Base,
                x: None,
                y: None,
            }],
        },
    ];
    for (k, sizes) in mixtures.iter().enumerate() {
        let params = DepositParams {
            n: 400,
            box_length: 7.0,
            seed: 11 + k as u64,
        };
        for rule in [StabilizationRule::Passes, StabilizationRule::Queue] {
            for eps in [0.5, 0.05] {
                let mut bed = Bed::new(deposit_sized(&params, sizes, |_| {}).unwrap());
                assert!(check_packing(&bed.packing).is_ok());
                let p = StageParams {
                    eps,
                    stabilization: rule,
                    ..StageParams::default()
                };
                let mut cycle = checked_cycle(&p);
                for c in 1..=4 {
                    cycle.run(&mut bed, &mut cycle_stream(5, c)).unwrap();
                }
                assert!(!bed.packing.all_unit());
            }
        }
    }
}

/// Beds in containers (a box, a tube, a hopper; unit spheres and a
/// bidisperse mixture in the tube) keep every invariant through whole
/// cycles, phase by phase, under both readings of the stabilization: no
/// overlap with a sphere or a wall, no sphere outside by parry3d, every
/// sphere stable after the stabilization; nothing wraps.
#[test]
fn every_phase_keeps_the_invariants_in_containers() {
    use packing_core::ContainerKind;
    use shake_sim::sizes::{By, Distribution, Sizes};
    use shake_sim::{StabilizationRule, deposit_in};
    let unit = Sizes::default();
    let mixture = Sizes {
        distribution: Distribution::Discrete {
            diameters: vec![1.0, 1.5],
            fractions: vec![0.5, 0.5],
            by: By::Number,
        },
        intruders: vec![],
    };
    let cases = [
        (ContainerKind::Box { width: 5.0 }, &unit),
        (
            ContainerKind::Slab {
                width: 4.0,
                period: 12.0,
            },
            &unit,
        ),
        (
            ContainerKind::Tube {
                diameter: 6.0,
                sides: 48,
            },
            &unit,
        ),
        (
            ContainerKind::Tube {
                diameter: 6.0,
                sides: 12,
            },
            &mixture,
        ),
        (
            ContainerKind::Hopper {
                diameter: 4.0,
                sides: 16,
                angle: 25.0,
                height: 4.0,
            },
            &unit,
        ),
    ];
    for (k, (kind, sizes)) in cases.iter().enumerate() {
        let params = DepositParams {
            n: 300,
            box_length: 8.0,
            seed: 21 + k as u64,
        };
        let p0 = deposit_in(&params, sizes, kind, |_| {}).unwrap();
        let rep = check_packing(&p0);
        assert!(rep.is_ok() && rep.wall_contacts > 0, "{kind:?}: {rep:?}");
        for rule in [StabilizationRule::Passes, StabilizationRule::Queue] {
            let mut bed = Bed::new(p0.clone());
            let p = StageParams {
                eps: 0.5,
                stabilization: rule,
                ..StageParams::default()
            };
            let mut cycle = checked_cycle(&p);
            for c in 1..=3 {
                cycle
                    .run(&mut bed, &mut cycle_stream(7, c))
                    .unwrap_or_else(|e| panic!("{kind:?} {rule:?} cycle {c}: {e}"));
            }
            // Nothing wraps across a wall (a slab wraps in y only).
            assert!(bed.packing.image.iter().all(|i| i[0] == 0), "{kind:?}");
            if !matches!(kind, ContainerKind::Slab { .. }) {
                assert!(bed.packing.image.iter().all(|i| i[1] == 0), "{kind:?}");
            }
        }
    }
}
