//! The shake cycle against the bed's size (issue #14): `cargo run --release
//! -p shake-sim --example scale -- [N ...] [--trials-per-sphere K]
//! [--threads T] [--only serial|checkerboard]` (default N = 1300 20000
//! 100000, K = 200; `--only` runs one scheme, for a profile).
//!
//! For each N, a bed at the paper's depth (N / L^2 = 1300 / 64, so L = 8,
//! 31.4, 70.2 for the defaults) is deposited, dilated at eps = 0.5, then
//! consolidated for K trials per sphere (d = 0.01, one batch, whatever the
//! acceptance; or with `--paper-stop` to the paper's stop, e = 0.01 with
//! batches of N) serially and with the checkerboard scheme, then
//! stabilized.
//! Prints the seconds of each phase, the consolidation's trials per second,
//! and the seconds a cycle of the paper's setting would take at that rate
//! (4,348 trials per sphere: d = e = 0.01, batch N at eps = 0.5,
//! docs/accuracy.md), and the process's peak resident memory so far.
use shake_sim::consolidate::{Consolidation, Scheme};
use shake_sim::dilate::Dilation;
use shake_sim::rng::cycle_stream;
use shake_sim::stabilize::{Stabilization, StabilizationRule};
use shake_sim::{Bed, Phase, PhaseReport};
use std::time::Instant;

/// Trials per sphere of one cycle at the paper's setting at eps = 0.5
/// (measured: docs/accuracy.md, d = e = 0.01, batch N).
const PAPER_TRIALS_PER_SPHERE: f64 = 4348.0;

/// Peak resident memory of this process in MiB (Linux; 0 elsewhere).
fn peak_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kib| kib / 1024.0)
}

fn main() {
    let mut sizes = Vec::new();
    let mut per_sphere = 200u64;
    let mut threads = 0usize;
    let mut paper_stop = false;
    let mut only: Option<Scheme> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--trials-per-sphere" => {
                per_sphere = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .expect("--trials-per-sphere K")
            }
            "--paper-stop" => paper_stop = true,
            "--only" => {
                only = match args.next().as_deref() {
                    Some("serial") => Some(Scheme::Serial),
                    Some("checkerboard") => Some(Scheme::Checkerboard),
                    _ => panic!("--only serial|checkerboard"),
                }
            }
            "--threads" => {
                threads = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .expect("--threads T")
            }
            s => sizes.push(
                s.parse::<usize>()
                    .unwrap_or_else(|_| panic!("not a size: {s}")),
            ),
        }
    }
    if sizes.is_empty() {
        sizes = vec![1300, 20_000, 100_000];
    }
    if threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()
            .expect("thread pool");
    }
    println!(
        "{:>8} {:>6} {:>9} {:>9} {:>12} {:>12} {:>8} {:>9} {:>11} {:>9}",
        "N",
        "L",
        "deposit s",
        "dilate s",
        "serial tr/s",
        "checker tr/s",
        "speedup",
        "stable s",
        "cycle s*",
        "peak MiB"
    );
    for n in sizes {
        let l = (n as f64 * 64.0 / 1300.0).sqrt();
        let t = Instant::now();
        let p = shake_sim::deposit(
            &shake_sim::DepositParams {
                n,
                box_length: l,
                seed: 1,
            },
            |_| {},
        )
        .expect("deposit");
        let t_dep = t.elapsed().as_secs_f64();
        let mut bed = Bed::new(p);
        let t = Instant::now();
        Dilation {
            eps: 0.5,
            lateral: true,
        }
        .apply(&mut bed, &mut cycle_stream(1, 1))
        .expect("dilation");
        let t_dil = t.elapsed().as_secs_f64();
        let trials = per_sphere * n as u64;
        let rate = |scheme: Scheme| {
            let mut b = bed.clone();
            let t = Instant::now();
            // A fixed budget of trials in one batch (e above 1), or the
            // paper's stop: d = e = 0.01, batches of N.
            let (e, batch) = if paper_stop {
                (0.01, None)
            } else {
                (1.1, Some(trials))
            };
            let r = Consolidation {
                d: 0.01,
                e,
                batch,
                scheme,
            }
            .apply(&mut b, &mut cycle_stream(1, 2))
            .expect("consolidation");
            let PhaseReport::Consolidation(r) = r else {
                unreachable!()
            };
            let rate = r.trials as f64 / t.elapsed().as_secs_f64();
            let overlaps = packing_core::check::check_overlaps(&b.packing)
                .overlaps
                .len();
            assert_eq!(
                overlaps,
                0,
                "{} overlaps after the {} consolidation",
                overlaps,
                scheme.name()
            );
            (rate, b)
        };
        // A scheme left out by `--only` shows as NaN.
        let run = |scheme: Scheme| {
            if only.is_none_or(|o| o == scheme) {
                rate(scheme)
            } else {
                (f64::NAN, bed.clone())
            }
        };
        let (serial, after) = run(Scheme::Serial);
        let (checker, after_checker) = run(Scheme::Checkerboard);
        bed = if only == Some(Scheme::Checkerboard) {
            after_checker
        } else {
            after
        };
        let t = Instant::now();
        Stabilization {
            rule: StabilizationRule::Passes,
        }
        .apply(&mut bed, &mut cycle_stream(1, 3))
        .expect("stabilization");
        let t_stab = t.elapsed().as_secs_f64();
        let cycle = t_dil + t_stab + PAPER_TRIALS_PER_SPHERE * n as f64 / serial;
        println!(
            "{n:>8} {l:>6.1} {t_dep:>9.3} {t_dil:>9.3} {serial:>12.3e} {checker:>12.3e} {:>8.2} {t_stab:>9.3} {cycle:>11.1} {:>9.0}",
            checker / serial,
            peak_mib()
        );
    }
    println!(
        "* a cycle of the paper's setting (4,348 trials per sphere) at the serial rate, with this dilation and stabilization"
    );
}
