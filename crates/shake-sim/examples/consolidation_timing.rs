//! Times the Monte Carlo consolidation on the paper's bed right after a
//! dilation at eps = 0.5: `cargo run --release -p shake-sim --example
//! consolidation_timing -- D TRIALS` (defaults 0.01 and 5e6). Prints trials
//! per second of the phase alone. The criterion bench
//! `shake-sim/benches/consolidation.rs` is the reference figure; this one
//! times whole processes against each other (A/B of two builds).
use shake_sim::consolidate::{Consolidation, Scheme};
use shake_sim::dilate::Dilation;
use shake_sim::rng::cycle_stream;
use shake_sim::{Bed, Phase};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let d: f64 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(0.01);
    let trials: u64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(5_000_000);
    let p = shake_sim::deposit(
        &shake_sim::DepositParams {
            n: 1300,
            box_length: 8.0,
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
    let t = std::time::Instant::now();
    // e above 1: one batch of `trials`, whatever the acceptance.
    let rep = Consolidation {
        d,
        e: 1.1,
        batch: Some(trials),
        scheme: Scheme::Serial,
    }
    .apply_observed(&mut bed, &mut cycle_stream(1, 2), |_| {})
    .unwrap();
    let dt = t.elapsed().as_secs_f64();
    let check = packing_core::check::check_overlaps(&bed.packing);
    println!(
        "d = {d}: {trials} trials in {dt:.3} s, {:.3e} trials/s, {} accepted, bed phi {:.4}, {} overlaps",
        trials as f64 / dt,
        rep.accepted,
        rep.phi_bed,
        check.overlaps.len()
    );
}
