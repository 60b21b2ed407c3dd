//! Benchmarks of the sequential deposit: shake_sim::deposit, in spheres per
//! second; and the deposit into the tube of pipelines/tube.toml beside the
//! periodic bed of its cross-section (pipelines/tube-periodic.toml).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use packing_core::ContainerKind;
use shake_sim::sizes::Sizes;
use shake_sim::{DepositParams, deposit, deposit_in};
use std::hint::black_box;

fn bench_deposit(c: &mut Criterion) {
    let mut g = c.benchmark_group("shake_sim::deposit");
    for &(n, l, samples) in &[(1300usize, 8.0, 50usize), (100_000, 70.0, 10)] {
        g.throughput(Throughput::Elements(n as u64));
        g.sample_size(samples);
        g.bench_function(format!("n{n}_L{l}"), |b| {
            b.iter(|| {
                deposit(
                    black_box(&DepositParams {
                        n,
                        box_length: l,
                        seed: 1,
                    }),
                    |_| {},
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

fn bench_tube_deposit(c: &mut Criterion) {
    let mut g = c.benchmark_group("shake_sim::deposit_in");
    g.throughput(Throughput::Elements(2000));
    g.sample_size(20);
    let tube = ContainerKind::Tube {
        diameter: 9.0,
        sides: 48,
    };
    for (name, kind, l) in [
        ("tube_D9_n2000", tube, 8.0),
        ("periodic_L7.98_n2000", ContainerKind::Periodic, 7.9817),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                deposit_in(
                    black_box(&DepositParams {
                        n: 2000,
                        box_length: l,
                        seed: 1,
                    }),
                    &Sizes::default(),
                    &kind,
                    |_| {},
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_deposit, bench_tube_deposit);
criterion_main!(benches);
