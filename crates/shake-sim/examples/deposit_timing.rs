//! Times one sequential deposit: `cargo run --release -p shake-sim --example
//! deposit_timing -- N L SEED` (defaults 100000 70 1). The criterion bench
//! `shake-sim/benches/deposit.rs` is the reference figure; this is for
//! profiling a single run.
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let l: f64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(70.0);
    let seed: u64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let t = std::time::Instant::now();
    let p = shake_sim::deposit(
        &shake_sim::DepositParams {
            n,
            box_length: l,
            seed,
        },
        |_| {},
    )
    .unwrap();
    let dt = t.elapsed().as_secs_f64();
    let rep = packing_core::check::check_packing(&p);
    println!(
        "n = {n}, L = {l}: {dt:.3} s, {:.0} spheres/s; {} overlaps, {} unstable, deepest {:.1e}",
        n as f64 / dt,
        rep.overlaps.len(),
        rep.unstable.len(),
        rep.max_depth
    );
}
