//! Benchmarks of the neighbour query: packing_core::grid, contacts of every
//! sphere of a deposited bed through the cell grid.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use packing_core::geometry::Vec3;
use packing_core::test_util::lcg;
use packing_core::{CellGrid, Packing, PeriodicBox, Settler, Support};
use std::hint::black_box;

/// A sequential deposit made with the kernel and the test generator (this
/// crate has no randomness of its own).
fn bed(n: usize, l: f64) -> Packing {
    let bbox = PeriodicBox::new(l).unwrap();
    let mut p = Packing::new(bbox);
    let mut g = CellGrid::new(bbox, 1.0);
    let mut s = Settler::new();
    let mut rnd = lcg(99);
    for _ in 0..n {
        let (x, y) = (l * rnd(), l * rnd());
        let z = g.top_near(x, y, 1.0).max(0.0) + 1.5;
        let id = p.push(Vec3::new(x, y, z), Support::None);
        s.settle(&mut p, &mut g, id.index(), &mut rnd).unwrap();
    }
    p
}

fn bench_neighbours(c: &mut Criterion) {
    let p = bed(20_000, 30.0);
    let grid = CellGrid::from_positions(p.bbox, 1.0, &p.pos);
    let mut g = c.benchmark_group("packing_core::grid");
    g.throughput(Throughput::Elements(p.len() as u64));
    g.bench_function("contacts_of_every_sphere_n20000", |b| {
        b.iter(|| {
            let mut total = 0usize;
            for (i, q) in p.pos.iter().enumerate() {
                grid.for_each_contact(*q, 0.5, i as u32, |_, _, _, _| total += 1);
            }
            black_box(total)
        })
    });
    g.bench_function("build_n20000", |b| {
        b.iter(|| CellGrid::from_positions(p.bbox, 1.0, black_box(&p.pos)))
    });
    g.finish();
}

criterion_group!(benches, bench_neighbours);
criterion_main!(benches);
