//! Benchmarks of the sequential deposit: shake_sim::deposit, in spheres per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use shake_sim::{DepositParams, deposit};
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

criterion_group!(benches, bench_deposit);
criterion_main!(benches);
