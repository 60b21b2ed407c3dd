//! Replays one shake cycle of a run from its stored bed, phase by phase,
//! checking for overlaps after each phase: the way to find where a run's
//! invariant failure comes from (`cycle N broke the invariants`).
//!
//!     cargo run --release -p runner --example replay_cycle -- \
//!         FRAMES.parquet CYCLE SEED EPS D E [passes|queue] [trace]
//!
//! FRAMES holds the bed after cycle CYCLE - 1 as its last frame: the run's
//! `checkpoint.parquet`, left behind by the failed run, is that bed. The
//! cycle draws from the stream `powder run` gives cycle CYCLE of a run with
//! this SEED, so the replay is the run's cycle to the bit (lateral shifts on,
//! a batch of N). With `trace`, the passes reading is replayed settle by
//! settle (the plain loop, which the phase equals bit for bit) and stops at
//! the first settle that leaves the settled sphere overlapping a neighbour;
//! the bed before that settle goes to `replay-bed.txt`, in the format of
//! packing-core's stored test beds (tests/common.rs, `stored_bed`).

use packing_core::check::check_overlaps;
use packing_core::tolerance::{MOVE_TOL, OVERLAP_TOL};
use shake_sim::consolidate::Consolidation;
use shake_sim::dilate::Dilation;
use shake_sim::rng::{Stream, cycle_stream, uniform};
use shake_sim::stabilize::{Stabilization, StabilizationRule};
use shake_sim::{Bed, Phase};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 7 {
        eprintln!("usage: replay_cycle FRAMES.parquet CYCLE SEED EPS D E [passes|queue] [trace]");
        std::process::exit(2);
    }
    let num = |k: usize| -> f64 {
        a[k].parse().unwrap_or_else(|_| {
            eprintln!("argument {k} ({:?}) is not a number", a[k]);
            std::process::exit(2)
        })
    };
    let (cycle, seed) = (num(2) as u64, num(3) as u64);
    let (eps, d, e) = (num(4), num(5), num(6));
    let rule = match a.get(7).map(String::as_str) {
        Some("queue") => StabilizationRule::Queue,
        _ => StabilizationRule::Passes,
    };
    let stored = runner::store::read_frames(std::path::Path::new(&a[1])).unwrap_or_else(|e| {
        eprintln!("{e:#}");
        std::process::exit(1)
    });
    let (_, c, packing) = stored
        .frames
        .last()
        .expect("a frame file holds a frame")
        .clone();
    println!("the bed after cycle {c}: {} spheres", packing.len());
    let mut bed = Bed::new(packing);
    let mut rng = cycle_stream(seed, cycle);
    let report = |what: &str, bed: &Bed| {
        let r = check_overlaps(&bed.packing);
        let shown = &r.overlaps[..r.overlaps.len().min(4)];
        println!(
            "after the {what}: {} overlaps, deepest {:.3e} {shown:?}",
            r.overlaps.len(),
            r.max_depth
        );
    };
    let run = |p: &mut dyn Phase, bed: &mut Bed, rng: &mut Stream| {
        p.apply(bed, rng).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        });
    };
    run(&mut Dilation { eps, lateral: true }, &mut bed, &mut rng);
    report("dilation", &bed);
    run(
        &mut Consolidation {
            d,
            e,
            batch: None,
            scheme: shake_sim::consolidate::Scheme::Serial,
        },
        &mut bed,
        &mut rng,
    );
    report("consolidation", &bed);
    if a.get(8).map(String::as_str) == Some("trace") {
        trace_passes(&mut bed, &mut rng);
    } else {
        run(&mut Stabilization { rule }, &mut bed, &mut rng);
        report("stabilization", &bed);
    }
}

/// The passes reading settle by settle, up to the first settle after which
/// the settled sphere overlaps a neighbour (see the module doc).
fn trace_passes(bed: &mut Bed, rng: &mut Stream) {
    bed.settler.guard_projection(true);
    let n = bed.packing.len();
    let mut tie = || uniform(rng);
    for pass in 1.. {
        let pos = &bed.packing.pos;
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_by(|&a, &b| {
            pos[a as usize]
                .z
                .total_cmp(&pos[b as usize].z)
                .then(a.cmp(&b))
        });
        let mut moved = false;
        for &i in &order {
            let i = i as usize;
            let old = bed.packing.pos[i];
            let out = bed
                .settler
                .settle(&mut bed.packing, &mut bed.grid, i, &mut tie)
                .unwrap_or_else(|e| {
                    eprintln!("pass {pass}: {e}");
                    std::process::exit(1)
                });
            moved |= out.displacement > MOVE_TOL;
            let c = bed.packing.pos[i];
            let mut worst = (0.0, 0u32);
            bed.grid.for_each_within(c, 1.0, |k, _, dist| {
                if k as usize != i && 1.0 - dist > worst.0 {
                    worst = (1.0 - dist, k);
                }
            });
            if worst.0 > OVERLAP_TOL {
                println!(
                    "pass {pass}: the settle of {i} ({old:?} -> {c:?}, {out:?}) left it {:.3e} inside {}",
                    worst.0, worst.1
                );
                let l = bed.packing.bbox.length().to_bits();
                let mut text = format!(
                    "# replay_cycle: the bed before the settle of {i} in pass {pass}\n{l} {n}\n"
                );
                for (k, q) in bed.packing.pos.iter().enumerate() {
                    let q = if k == i { old } else { *q };
                    let (x, y, z) = (q.x.to_bits(), q.y.to_bits(), q.z.to_bits());
                    text += &format!("{k} {x:x} {y:x} {z:x}\n");
                }
                std::fs::write("replay-bed.txt", text).expect("replay-bed.txt is writable");
                println!("the bed before that settle is in replay-bed.txt");
                return;
            }
        }
        if !moved {
            println!("no settle left an overlap; {pass} passes");
            return;
        }
    }
}
