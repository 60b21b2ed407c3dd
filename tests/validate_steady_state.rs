//! Slow statistical validations of the shake cycle against the qualitative
//! expectations of docs/model.md section 5. Ignored in the default run; `just
//! validate` (cargo test --release -- --ignored) runs them.

use analysis::{BULK_MARGIN, Coordination, VolumeFraction, block_average};
use shake_sim::rng::cycle_stream;
use shake_sim::{Bed, DepositParams, ShakeCycle, StageParams, deposit};

/// Bulk phi and c after each of `cycles` cycles of the paper's bed.
fn series(seed: u64, eps: f64, cycles: u64) -> (f64, Vec<f64>, Vec<f64>) {
    let p = deposit(
        &DepositParams {
            n: 1300,
            box_length: 8.0,
            seed,
        },
        |_| {},
    )
    .unwrap();
    let phi0 = {
        let mut v = VolumeFraction::new(BULK_MARGIN);
        v.accumulate(0, &p).unwrap();
        v.finish()[0].phi
    };
    let mut bed = Bed::new(p);
    let mut cycle = ShakeCycle::new(&StageParams {
        eps,
        ..StageParams::default()
    });
    let (mut phi, mut c) = (Vec::new(), Vec::new());
    for k in 1..=cycles {
        cycle.run(&mut bed, &mut cycle_stream(seed, k)).unwrap();
        let mut v = VolumeFraction::new(BULK_MARGIN);
        let mut co = Coordination::new(BULK_MARGIN);
        v.accumulate(k, &bed.packing).unwrap();
        co.accumulate(k, &bed.packing).unwrap();
        phi.push(v.finish()[0].phi);
        c.push(co.finish()[0].mean);
    }
    (phi0, phi, c)
}

#[test]
#[ignore = "slow: about a minute in release"]
fn steady_state_depends_on_eps_not_on_the_seed() {
    let cut = 20;
    let (d1, a, ca) = series(1, 0.5, 60);
    let (_, b, _) = series(2, 0.5, 60);
    let (sa, sb) = (block_average(&a[cut..]), block_average(&b[cut..]));
    let z = (sa.mean - sb.mean).abs() / (sa.error.powi(2) + sb.error.powi(2)).sqrt();
    assert!(z < 4.0, "seeds 1 and 2 at eps = 0.5: {sa:?} vs {sb:?}");
    // Large eps loosens the bed below the sequential deposit's bulk volume
    // fraction (0.581, Barker and Mehta 1992; our ten-seed mean is 0.5813)
    // and small eps compacts it beyond, by more than three error bars. One
    // deposit's thin bulk slab is too noisy a reference.
    const SEQUENTIAL: f64 = 0.581;
    assert!(
        sa.mean + 3.0 * sa.error < SEQUENTIAL,
        "eps = 0.5: {sa:?} (deposit of seed 1: {d1})"
    );
    let (_, s, cs) = series(1, 0.05, 60);
    let ss = block_average(&s[cut..]);
    assert!(ss.mean - 3.0 * ss.error > SEQUENTIAL, "eps = 0.05: {ss:?}");
    // Bridges carry fewer contacts: coordination well below 6.
    for (eps, c) in [(0.5, &ca), (0.05, &cs)] {
        let m = block_average(&c[cut..]).mean;
        assert!(m < 5.5, "eps = {eps}: c = {m}");
    }
}
