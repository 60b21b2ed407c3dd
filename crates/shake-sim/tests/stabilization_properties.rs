//! Property tests of the stabilization over random shaken beds: whatever
//! the bed, the intensity and the Monte Carlo before it, the phase ends with
//! nothing overlapping, every sphere stable, and no sphere's fall undone:
//! the total height never rises.

use packing_core::check::check_packing;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use shake_sim::consolidate::Consolidation;
use shake_sim::dilate::Dilation;
use shake_sim::rng::cycle_stream;
use shake_sim::stabilize::{Stabilization, StabilizationRule};
use shake_sim::{Bed, DepositParams, Phase, PhaseReport, deposit};

/// The fixed seed of the case generator, so that CI runs the same cases
/// every time; `POWDER_PROPTEST_SEED` explores others.
fn seed() -> u64 {
    std::env::var("POWDER_PROPTEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1)
}

fn total_height(bed: &Bed) -> f64 {
    bed.packing.pos.iter().map(|p| p.z).sum()
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 24,
        rng_seed: RngSeed::Fixed(seed()),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Deposit, dilate (with or without lateral shifts), maybe consolidate,
    /// then stabilize: the invariants of a settled bed hold after it.
    #[test]
    fn stabilization_leaves_every_sphere_stable_and_never_raises_the_bed(
        n in 20usize..260,
        l in 3.0f64..6.0,
        eps in 0.01f64..1.0,
        lateral in any::<bool>(),
        mc_step in prop::option::of(0.002f64..0.3),
        by_passes in any::<bool>(),
        s in 0u64..1_000_000,
    ) {
        let rule = if by_passes { StabilizationRule::Passes } else { StabilizationRule::Queue };
        let p = deposit(&DepositParams { n, box_length: l, seed: s }, |_| {}).unwrap();
        let mut bed = Bed::new(p);
        let mut rng = cycle_stream(s, 1);
        Dilation { eps, lateral }.apply(&mut bed, &mut rng).unwrap();
        if let Some(d) = mc_step {
            Consolidation { d, e: 0.05, batch: None, scheme: shake_sim::consolidate::Scheme::Serial }.apply(&mut bed, &mut rng).unwrap();
        }
        let before = total_height(&bed);
        let report = Stabilization { rule }.apply(&mut bed, &mut rng).unwrap();
        let PhaseReport::Stabilization(r) = report else {
            panic!("a stabilization reports as one: {report:?}")
        };
        prop_assert!(r.settles >= n as u64, "every sphere settled at least once: {r:?}");
        let check = check_packing(&bed.packing);
        prop_assert!(
            check.is_ok() && check.max_depth < 1e-9,
            "n {n}, L {l}, eps {eps}, {rule:?}: overlaps {:?}, unstable {:?}",
            &check.overlaps[..check.overlaps.len().min(3)],
            &check.unstable[..check.unstable.len().min(3)]
        );
        prop_assert!(
            total_height(&bed) <= before + 1e-9 * n as f64,
            "the bed rose: {before} -> {}", total_height(&bed)
        );
    }
}
