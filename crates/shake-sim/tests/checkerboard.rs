//! The checkerboard consolidation (shake_sim::checkerboard): exact hard
//! spheres, downhill only, the same bits on any number of threads, and the
//! trials counted as the scheme documents.

use packing_core::check::check_overlaps;
use shake_sim::consolidate::{Consolidation, Scheme};
use shake_sim::dilate::Dilation;
use shake_sim::rng::cycle_stream;
use shake_sim::{Bed, DepositParams, Phase, PhaseReport, deposit};

fn dilated_bed(n: usize, box_length: f64, eps: f64) -> Bed {
    let p = deposit(
        &DepositParams {
            n,
            box_length,
            seed: 4,
        },
        |_| {},
    )
    .unwrap();
    let mut bed = Bed::new(p);
    Dilation { eps, lateral: true }
        .apply(&mut bed, &mut cycle_stream(4, 1))
        .unwrap();
    bed
}

fn consolidate(bed: &Bed, d: f64, e: f64, batch: Option<u64>, threads: usize) -> (Bed, u64, u64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut out = bed.clone();
    let rep = pool.install(|| {
        Consolidation {
            d,
            e,
            batch,
            scheme: Scheme::Checkerboard,
        }
        .apply(&mut out, &mut cycle_stream(4, 2))
        .unwrap()
    });
    let PhaseReport::Consolidation(r) = rep else {
        panic!("not a consolidation report")
    };
    (out, r.trials, r.accepted)
}

/// Beds of one domain per colour (L = 8, the paper's) and of many (L = 20):
/// no overlap, nothing above where it was, the same bits on one thread and
/// on three, trials in whole sweeps.
#[test]
fn the_checkerboard_is_exact_downhill_and_independent_of_threads() {
    for (n, l, eps) in [(1300, 8.0, 0.5), (2000, 20.0, 0.05), (6000, 34.0, 0.5)] {
        let bed = dilated_bed(n, l, eps);
        // The paper's step to its stop; long steps in batches of 3 sweeps;
        // one batch of 40 sweeps, in which spheres cross from the middle of
        // their domains into the bands their neighbours read.
        let long = [
            (0.01, 0.01, None),
            (0.2, 0.05, Some(3 * n as u64 - 7)),
            (0.05, 1.1, Some(40 * n as u64)),
        ];
        for (d, e, batch) in long {
            let (one, trials, accepted) = consolidate(&bed, d, e, batch, 1);
            let (three, trials3, _) = consolidate(&bed, d, e, batch, 3);
            let at = format!("N {n}, L {l}, eps {eps}, d {d}");
            let check = check_overlaps(&one.packing);
            assert!(
                check.overlaps.is_empty(),
                "{at}: overlaps {:?}",
                &check.overlaps[..1]
            );
            let sweeps = batch.map_or(1, |b| b.div_ceil(n as u64));
            assert_eq!(trials % (sweeps * n as u64), 0, "{at}: {trials} trials");
            assert!(
                accepted > 0 && accepted < trials,
                "{at}: {accepted} of {trials}"
            );
            assert_eq!(trials, trials3, "{at}");
            for i in 0..n {
                let (a, b) = (one.packing.unwrapped(i), three.packing.unwrapped(i));
                assert!(
                    [a.x, a.y, a.z].map(f64::to_bits) == [b.x, b.y, b.z].map(f64::to_bits),
                    "{at}: sphere {i} at {a:?} on one thread, {b:?} on three"
                );
                assert!(a.z <= bed.packing.pos[i].z, "{at}: sphere {i} went up");
            }
        }
    }
}
