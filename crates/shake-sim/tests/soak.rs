//! The soak of the stabilization (`just soak`, ignored by default: about
//! three minutes): both readings of the rule, eps in {0.05, 0.2, 0.5, 1, 2},
//! with and without lateral shifts and the Monte Carlo, two seeds; 5,000
//! cycles in all, every one checked for overlaps and stability. Every
//! failure it has found is a regression test in packing-core
//! (`issue_caught_between_two_faces.rs`,
//! `issue_projection_walks_into_a_neighbour.rs`).

use packing_core::check::check_packing;
use shake_sim::rng::cycle_stream;
use shake_sim::sizes::{By, Distribution, Intruder, Place, Sizes};
use shake_sim::{
    Bed, DepositParams, ShakeCycle, StabilizationRule, StageParams, deposit, deposit_sized,
};

#[test]
#[ignore = "slow: just soak"]
fn both_readings_keep_every_invariant_for_5000_cycles() {
    let mut failures = Vec::new();
    let mut cycles_run = 0;
    for rule in [StabilizationRule::Passes, StabilizationRule::Queue] {
        for eps in [0.05, 0.2, 0.5, 1.0, 2.0] {
            for (lateral, monte_carlo) in
                [(true, true), (false, true), (true, false), (false, false)]
            {
                for seed in [11, 12] {
                    let p = deposit(
                        &DepositParams {
                            n: 500,
                            box_length: 6.0,
                            seed,
                        },
                        |_| {},
                    )
                    .unwrap();
                    let mut bed = Bed::new(p);
                    let mut cycle = ShakeCycle::new(&StageParams {
                        eps,
                        lateral,
                        monte_carlo,
                        stabilization: rule,
                        ..StageParams::default()
                    });
                    for c in 1..=64 {
                        cycles_run += 1;
                        let at = format!(
                            "{rule:?} eps {eps} lateral {lateral} mc {monte_carlo} seed {seed} cycle {c}"
                        );
                        if let Err(e) = cycle.run(&mut bed, &mut cycle_stream(seed, c)) {
                            failures.push(format!("{at}: {e}"));
                            break;
                        }
                        let check = check_packing(&bed.packing);
                        if !check.is_ok() {
                            failures.push(format!(
                                "{at}: overlaps {:?}, unstable {:?}",
                                &check.overlaps[..check.overlaps.len().min(3)],
                                &check.unstable[..check.unstable.len().min(3)]
                            ));
                            break;
                        }
                    }
                }
            }
        }
    }
    println!("{cycles_run} cycles, {} failures", failures.len());
    assert!(
        failures.is_empty(),
        "{cycles_run} cycles:\n{}",
        failures.join("\n")
    );
}

/// The soak with sizes: both readings, three intensities, with and without
/// lateral shifts and Monte Carlo, for a 1 : 1.5 mixture, a 1 : 3 mixture,
/// a 1 : 5 intruder and 5 % lognormal sizes: 6,144 cycles of 500 spheres,
/// every one checked (no overlap, every sphere stable).
#[test]
#[ignore = "slow: just soak"]
fn both_readings_keep_every_invariant_with_sizes() {
    let mixture = |large: f64| Sizes {
        distribution: Distribution::Discrete {
            diameters: vec![1.0, large],
            fractions: vec![0.5, 0.5],
            by: By::Volume,
        },
        intruders: vec![],
    };
    let beds = [
        ("1:1.5", mixture(1.5), 7.0),
        ("1:3", mixture(3.0), 9.0),
        (
            "intruder 1:5",
            Sizes {
                distribution: Distribution::Single(1.0),
                intruders: vec![Intruder {
                    diameter: 5.0,
                    place: Place::Base,
                    x: None,
                    y: None,
                }],
            },
            9.0,
        ),
        (
            "lognormal 5%",
            Sizes {
                distribution: Distribution::Lognormal {
                    median: 1.0,
                    width: 0.05,
                    min: 0.85,
                    max: 1.15,
                    by: By::Number,
                },
                intruders: vec![],
            },
            6.0,
        ),
    ];
    let mut failures = Vec::new();
    let mut cycles_run = 0;
    for rule in [StabilizationRule::Passes, StabilizationRule::Queue] {
        for eps in [0.05, 0.5, 2.0] {
            for (lateral, monte_carlo) in
                [(true, true), (false, true), (true, false), (false, false)]
            {
                for (k, (name, sizes, l)) in beds.iter().enumerate() {
                    let params = DepositParams {
                        n: 500,
                        box_length: *l,
                        seed: 21 + k as u64,
                    };
                    let mut bed = Bed::new(deposit_sized(&params, sizes, |_| {}).unwrap());
                    let mut cycle = ShakeCycle::new(&StageParams {
                        eps,
                        lateral,
                        monte_carlo,
                        stabilization: rule,
                        ..StageParams::default()
                    });
                    for c in 1..=64 {
                        cycles_run += 1;
                        let at = format!(
                            "{name}: {rule:?} eps {eps} lateral {lateral} mc {monte_carlo} cycle {c}"
                        );
                        if let Err(e) = cycle.run(&mut bed, &mut cycle_stream(params.seed, c)) {
                            failures.push(format!("{at}: {e}"));
                            break;
                        }
                        let check = check_packing(&bed.packing);
                        if !check.is_ok() {
                            failures.push(format!(
                                "{at}: overlaps {:?}, unstable {:?}",
                                &check.overlaps[..check.overlaps.len().min(3)],
                                &check.unstable[..check.unstable.len().min(3)]
                            ));
                            break;
                        }
                    }
                }
            }
        }
    }
    println!(
        "{cycles_run} cycles with sizes, {} failures",
        failures.len()
    );
    assert!(
        failures.is_empty(),
        "{cycles_run} cycles:\n{}",
        failures.join("\n")
    );
}

/// The soak with walls: both readings, three intensities, with and without
/// lateral shifts and Monte Carlo, in a box, a box with walls in x only, a
/// tube and a hopper, and a 1 : 1.5 mixture in a tube: 3,840 cycles of 400
/// spheres, every one
/// checked (no overlap with a sphere or a wall, nothing outside by parry3d,
/// every sphere stable).
#[test]
#[ignore = "slow: just soak"]
fn both_readings_keep_every_invariant_in_containers() {
    use packing_core::ContainerKind;
    use shake_sim::deposit_in;
    let mixture = Sizes {
        distribution: Distribution::Discrete {
            diameters: vec![1.0, 1.5],
            fractions: vec![0.5, 0.5],
            by: By::Volume,
        },
        intruders: vec![],
    };
    let tube = ContainerKind::Tube {
        diameter: 7.0,
        sides: 48,
    };
    let beds = [
        ("box", ContainerKind::Box { width: 6.0 }, Sizes::default()),
        (
            "box with walls in x",
            ContainerKind::Slab {
                width: 5.0,
                period: 14.0,
            },
            Sizes::default(),
        ),
        ("tube", tube, Sizes::default()),
        (
            "hopper",
            ContainerKind::Hopper {
                diameter: 5.0,
                sides: 24,
                angle: 30.0,
                height: 4.0,
            },
            Sizes::default(),
        ),
        ("tube 1:1.5", tube, mixture),
    ];
    let mut failures = Vec::new();
    let mut cycles_run = 0;
    for (name, kind, sizes) in &beds {
        for rule in [StabilizationRule::Passes, StabilizationRule::Queue] {
            for eps in [0.05, 0.5, 2.0] {
                for (lateral, monte_carlo) in
                    [(true, true), (false, true), (true, false), (false, false)]
                {
                    for seed in [31, 32] {
                        let params = DepositParams {
                            n: 400,
                            box_length: 8.0,
                            seed,
                        };
                        let mut bed = Bed::new(deposit_in(&params, sizes, kind, |_| {}).unwrap());
                        let mut cycle = ShakeCycle::new(&StageParams {
                            eps,
                            lateral,
                            monte_carlo,
                            stabilization: rule,
                            ..StageParams::default()
                        });
                        for c in 1..=16 {
                            cycles_run += 1;
                            let at = format!(
                                "{name} {rule:?} eps {eps} lateral {lateral} mc {monte_carlo} seed {seed} cycle {c}"
                            );
                            if let Err(e) = cycle.run(&mut bed, &mut cycle_stream(seed, c)) {
                                failures.push(format!("{at}: {e}"));
                                break;
                            }
                            let check = check_packing(&bed.packing);
                            if !check.is_ok() {
                                failures.push(format!(
                                    "{at}: overlaps {:?}, unstable {:?}, outside {:?}",
                                    &check.overlaps[..check.overlaps.len().min(3)],
                                    &check.unstable[..check.unstable.len().min(3)],
                                    &check.outside[..check.outside.len().min(3)]
                                ));
                                break;
                            }
                        }
                    }
                }
            }
        }
    }
    println!("{cycles_run} cycles, {} failures", failures.len());
    assert!(
        failures.is_empty(),
        "{cycles_run} cycles:\n{}",
        failures.join("\n")
    );
}
