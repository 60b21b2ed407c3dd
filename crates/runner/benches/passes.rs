//! Benchmarks of the analysis passes, one per pass, on sequential deposits
//! (shake-sim is a dev-dependency for this only: the passes never depend on
//! how a packing was made). `analysis::holes` and
//! `analysis::delaunay::triangulate` are also measured at N = 100,000 in
//! tetrahedra per second, against the target of at least 500,000 per second
//! on one core.

use analysis::contacts::{ContactAutocorrelation, ContactFrame, ContactParams};
use analysis::displacement::{DisplacementParams, Displacements};
use analysis::holes::{HoleParams, holes_in};
use analysis::pairs::{PairParams, Pairs};
use analysis::{BULK_MARGIN, Coordination, Slab, bridges_of, delaunay, surface, volume};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use packing_core::Packing;
use shake_sim::{DepositParams, deposit};
use std::hint::black_box;

fn bed(n: usize, l: f64, seed: u64) -> Packing {
    deposit(
        &DepositParams {
            n,
            box_length: l,
            seed,
        },
        |_| {},
    )
    .expect("a deposit")
}

fn bench_small(c: &mut Criterion) {
    let p = bed(1300, 8.0, 1);
    let q = bed(1300, 8.0, 2);
    let mut g = c.benchmark_group("analysis::n1300_L8");
    g.throughput(Throughput::Elements(1));
    g.bench_function("volume", |b| {
        b.iter(|| {
            let slab = Slab::bulk(&p, BULK_MARGIN).unwrap();
            (
                volume::volume_fraction_in(black_box(&p), slab),
                volume::volume_profile(&p, 0.1),
            )
        })
    });
    g.bench_function("coordination", |b| {
        b.iter(|| {
            let mut pass = Coordination::new(BULK_MARGIN);
            pass.accumulate(0, black_box(&p)).unwrap();
            pass.finish()
        })
    });
    g.bench_function("contacts_frame", |b| {
        b.iter(|| ContactFrame::of(0, black_box(&p), BULK_MARGIN).unwrap())
    });
    let frames: Vec<ContactFrame> = (0..41)
        .map(|k| ContactFrame::of(k, if k % 2 == 0 { &p } else { &q }, BULK_MARGIN).unwrap())
        .collect();
    g.bench_function("contacts_z_of_t_41_frames", |b| {
        b.iter(|| {
            let mut z = ContactAutocorrelation::new(ContactParams::default());
            for f in frames.iter().cloned() {
                z.accumulate(f).unwrap();
            }
            z.finish()
        })
    });
    g.bench_function("pairs", |b| {
        b.iter(|| {
            let mut pass = Pairs::new(PairParams::default());
            pass.accumulate(black_box(&p)).unwrap();
            pass.finish()
        })
    });
    g.bench_function("displacement", |b| {
        b.iter(|| {
            let mut pass = Displacements::new(DisplacementParams::default());
            pass.accumulate(black_box(&p), &q).unwrap();
            pass.finish()
        })
    });
    g.bench_function("holes", |b| {
        let slab = Slab::bulk(&p, BULK_MARGIN).unwrap();
        b.iter(|| holes_in(black_box(&p), slab, &HoleParams::default()).unwrap())
    });
    g.bench_function("surface", |b| b.iter(|| surface::surface_of(black_box(&p))));
    g.bench_function("bridges", |b| b.iter(|| bridges_of(0, black_box(&p))));
    g.finish();
}

fn bench_holes_large(c: &mut Criterion) {
    let p = bed(100_000, 70.0, 1);
    let slab = Slab::bulk(&p, BULK_MARGIN).unwrap();
    let pts: Vec<[f64; 3]> = p.pos.iter().map(|r| [r.x, r.y, r.z]).collect();
    let tets = delaunay::triangulate(&pts).unwrap().tets.len() as u64;
    let (_, band_tets, band) = holes_in(&p, slab, &HoleParams::default()).unwrap();
    eprintln!("{tets} tetrahedra without images, {band_tets} with a band of {band}");
    let mut g = c.benchmark_group("analysis::n100000_L70");
    g.sample_size(10);
    g.throughput(Throughput::Elements(tets));
    g.bench_function("delaunay_tetrahedra", |b| {
        b.iter(|| delaunay::triangulate(black_box(&pts)).unwrap())
    });
    g.throughput(Throughput::Elements(band_tets as u64));
    g.bench_function("holes_tetrahedra", |b| {
        b.iter(|| holes_in(black_box(&p), slab, &HoleParams::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench_small, bench_holes_large);
criterion_main!(benches);
