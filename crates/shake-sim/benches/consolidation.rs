//! Benchmark of the Monte Carlo consolidation: shake_sim::consolidation, in
//! trials per second (every trial counted), for the paper's bed right after
//! a dilation at eps = 0.5; and of the stabilization that follows.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use shake_sim::consolidate::{Consolidation, Scheme};
use shake_sim::dilate::Dilation;
use shake_sim::rng::cycle_stream;
use shake_sim::sizes::{By, Distribution, Intruder, Place, Sizes};
use shake_sim::stabilize::{Stabilization, StabilizationRule};
use shake_sim::{Bed, Phase};
use shake_sim::{DepositParams, ShakeCycle, StageParams, deposit, deposit_sized};

fn dilated_bed() -> Bed {
    dilated_bed_of(1300)
}

/// A bed of `n` spheres at the paper's depth (N / L^2 = 1300 / 64) right
/// after a dilation at eps = 0.5.
fn dilated_bed_of(n: usize) -> Bed {
    let p = deposit(
        &DepositParams {
            n,
            box_length: (n as f64 * 64.0 / 1300.0).sqrt(),
            seed: 1,
        },
        |_| {},
    )
    .unwrap();
    let mut bed = Bed::new(p);
    Dilation {
        eps: 0.5,
        lateral: true,
    }
    .apply(&mut bed, &mut cycle_stream(1, 1))
    .unwrap();
    bed
}

fn bench(c: &mut Criterion) {
    let bed = dilated_bed();
    let trials = 1_000_000u64;
    let mut g = c.benchmark_group("shake_sim::consolidation");
    g.throughput(Throughput::Elements(trials));
    g.sample_size(20);
    // One batch of 10^6 trials: e above 1 stops after the first batch. The
    // paper's step, and two long ones (lists with a wider skin at d = 0.2,
    // the grid of references at d = 1; see `consolidate::skin_for`).
    for (name, d) in [
        ("n1300_after_dilation_eps0.5", 0.01),
        ("n1300_after_dilation_eps0.5_d0.2", 0.2),
        ("n1300_after_dilation_eps0.5_d1", 1.0),
    ] {
        g.bench_function(name, |b| {
            consolidate_each_time(
                b,
                &bed,
                Consolidation {
                    d,
                    e: 1.1,
                    batch: Some(trials),
                    scheme: Scheme::Serial,
                },
            )
        });
    }
    g.finish();

    let mut g = c.benchmark_group("shake_sim::stabilization");
    g.throughput(Throughput::Elements(1300));
    g.sample_size(20);
    for rule in [StabilizationRule::Queue, StabilizationRule::Passes] {
        g.bench_function(
            format!("n1300_after_dilation_eps0.5_{}", rule.name()),
            |b| {
                b.iter_batched(
                    || bed.clone(),
                    |mut bed| {
                        Stabilization { rule }
                            .apply(&mut bed, &mut cycle_stream(1, 3))
                            .unwrap();
                        bed
                    },
                    BatchSize::LargeInput,
                )
            },
        );
    }
    g.finish();
}

/// The consolidation against the bed's size (issue #14), serial and by the
/// checkerboard on the default thread pool (every core; `RAYON_NUM_THREADS=1`
/// for one): 20 trials per sphere in one batch at d = 0.01. (One batch of 20
/// sweeps is the checkerboard's cheapest case, its domains binned once per
/// colour for 20 sweeps; `examples/scale.rs --paper-stop` times batches of
/// one sweep.)
fn bench_scale(c: &mut Criterion) {
    let mut g = c.benchmark_group("shake_sim::consolidation_scale");
    g.sample_size(10);
    for n in [1300usize, 20_000, 100_000] {
        let bed = dilated_bed_of(n);
        let trials = 20 * n as u64;
        g.throughput(Throughput::Elements(trials));
        for scheme in [Scheme::Serial, Scheme::Checkerboard] {
            g.bench_function(format!("n{n}_{}", scheme.name()), |b| {
                consolidate_each_time(
                    b,
                    &bed,
                    Consolidation {
                        d: 0.01,
                        e: 1.1,
                        batch: Some(trials),
                        scheme,
                    },
                )
            });
        }
    }
    g.finish();
}

/// A whole consolidation to its end (d = 0.01, e = 1e-4 over batches of
/// 10 N, the shipped paper scenes' stop) on the paper's bed after a dilation
/// at eps = 0.5, by the serial scheme (floors rejecting what they can, same
/// bits) and the floored one (the same chain in law from fewer draws):
/// their tails, where floors act, are most of the time.
fn bench_to_end(c: &mut Criterion) {
    let bed = dilated_bed();
    let mut g = c.benchmark_group("shake_sim::consolidation_to_end");
    g.sample_size(10);
    for scheme in [Scheme::Serial, Scheme::Floored] {
        g.bench_function(format!("n1300_eps0.5_e1e-4_{}", scheme.name()), |b| {
            consolidate_each_time(
                b,
                &bed,
                Consolidation {
                    d: 0.01,
                    e: 1e-4,
                    batch: Some(13_000),
                    scheme,
                },
            )
        });
    }
    g.finish();
}

/// A bed of 2000 spheres of `sizes` in a box of `l`, right after a
/// dilation at eps = 0.5.
fn dilated_sized_bed(sizes: &Sizes, l: f64) -> Bed {
    let params = DepositParams {
        n: 2000,
        box_length: l,
        seed: 1,
    };
    let mut bed = Bed::new(deposit_sized(&params, sizes, |_| {}).unwrap());
    Dilation {
        eps: 0.5,
        lateral: true,
    }
    .apply(&mut bed, &mut cycle_stream(1, 1))
    .unwrap();
    bed
}

/// Beds with sizes against unit beds of the same n and box (issue #29):
/// Monte Carlo trials per second (one batch of 10^6 trials at d = 0.01),
/// and a whole shake cycle at the shipped setting (d = 0.01, e = 1e-4 over
/// batches of 10 N) per sphere. 1:3 is equal volumes of diameters 1 and 3
/// in L = 10, 1:5 equal volumes of 1 and 5 in L = 15, and the intruder one
/// sphere of diameter 5 among unit spheres in L = 10.
fn bench_sizes(c: &mut Criterion) {
    let mixture = |large: f64| Sizes {
        distribution: Distribution::Discrete {
            diameters: vec![1.0, large],
            fractions: vec![0.5, 0.5],
            by: By::Volume,
        },
        intruders: vec![],
    };
    let intruder = Sizes {
        distribution: Distribution::Single(1.0),
        intruders: vec![Intruder {
            diameter: 5.0,
            place: Place::Base,
            x: None,
            y: None,
        }],
    };
    let beds = [
        ("unit_L10", Sizes::default(), 10.0),
        ("1to3_L10", mixture(3.0), 10.0),
        ("intruder5_L10", intruder, 10.0),
        ("unit_L15", Sizes::default(), 15.0),
        ("1to5_L15", mixture(5.0), 15.0),
    ];
    let trials = 1_000_000u64;
    let mut g = c.benchmark_group("shake_sim::sizes_trials");
    g.throughput(Throughput::Elements(trials));
    g.sample_size(10);
    for (name, sizes, l) in &beds {
        let bed = dilated_sized_bed(sizes, *l);
        g.bench_function(format!("n2000_{name}"), |b| {
            consolidate_each_time(
                b,
                &bed,
                Consolidation {
                    d: 0.01,
                    e: 1.1,
                    batch: Some(trials),
                    scheme: Scheme::Serial,
                },
            )
        });
    }
    g.finish();
    let mut g = c.benchmark_group("shake_sim::sizes_cycle");
    g.throughput(Throughput::Elements(2000));
    g.sample_size(10);
    for (name, sizes, l) in &beds {
        let params = DepositParams {
            n: 2000,
            box_length: *l,
            seed: 1,
        };
        let bed = Bed::new(deposit_sized(&params, sizes, |_| {}).unwrap());
        let stage = StageParams {
            eps: 0.5,
            e: 1e-4,
            batch: Some(20_000),
            ..StageParams::default()
        };
        g.bench_function(format!("n2000_{name}"), |b| {
            b.iter_batched(
                || bed.clone(),
                |mut bed| {
                    ShakeCycle::new(&stage)
                        .run(&mut bed, &mut cycle_stream(1, 1))
                        .unwrap();
                    bed
                },
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

/// The tube of pipelines/tube.toml (2000 unit spheres, D = 9, 48 faces)
/// against the periodic bed of its cross-section (issue #31): Monte Carlo
/// trials per second after a dilation, and a whole shake cycle at the
/// shipped setting.
fn bench_tube(c: &mut Criterion) {
    let tube = packing_core::ContainerKind::Tube {
        diameter: 9.0,
        sides: 48,
    };
    let beds = [
        ("tube_D9", tube),
        ("periodic_L7.98", packing_core::ContainerKind::Periodic),
    ];
    let deposited = |kind: &packing_core::ContainerKind| {
        let params = DepositParams {
            n: 2000,
            box_length: 7.9817,
            seed: 1,
        };
        Bed::new(shake_sim::deposit_in(&params, &Sizes::default(), kind, |_| {}).unwrap())
    };
    let trials = 1_000_000u64;
    let mut g = c.benchmark_group("shake_sim::tube_trials");
    g.throughput(Throughput::Elements(trials));
    g.sample_size(10);
    for (name, kind) in &beds {
        let mut bed = deposited(kind);
        Dilation {
            eps: 0.5,
            lateral: true,
        }
        .apply(&mut bed, &mut cycle_stream(1, 1))
        .unwrap();
        g.bench_function(format!("n2000_{name}"), |b| {
            consolidate_each_time(
                b,
                &bed,
                Consolidation {
                    d: 0.01,
                    e: 1.1,
                    batch: Some(trials),
                    scheme: Scheme::Serial,
                },
            )
        });
    }
    g.finish();
    let mut g = c.benchmark_group("shake_sim::tube_cycle");
    g.throughput(Throughput::Elements(2000));
    g.sample_size(10);
    let stage = StageParams {
        eps: 0.5,
        e: 1e-4,
        batch: Some(20_000),
        ..StageParams::default()
    };
    for (name, kind) in &beds {
        let bed = deposited(kind);
        g.bench_function(format!("n2000_{name}"), |b| {
            b.iter_batched(
                || bed.clone(),
                |mut bed| {
                    ShakeCycle::new(&stage)
                        .run(&mut bed, &mut cycle_stream(1, 1))
                        .unwrap();
                    bed
                },
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

/// Times consolidation `c` of a fresh copy of `bed` each iteration.
fn consolidate_each_time(b: &mut criterion::Bencher, bed: &Bed, mut c: Consolidation) {
    b.iter_batched(
        || bed.clone(),
        |mut bed| {
            c.apply(&mut bed, &mut cycle_stream(1, 2)).unwrap();
            bed
        },
        BatchSize::LargeInput,
    )
}

criterion_group!(
    benches,
    bench,
    bench_scale,
    bench_to_end,
    bench_sizes,
    bench_tube
);
criterion_main!(benches);
