//! Property tests of the kernel over random and adversarial deposits: after
//! every placed sphere nothing overlaps, every sphere is stable, and the
//! placed sphere ended below its starting height.

mod common;
use common::*;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// The fixed seed of the case generator, so that CI runs the same cases every
/// time. To explore, set `POWDER_PROPTEST_SEED` to another seed and
/// `PROPTEST_CASES` higher; the cases found that way are in
/// `tangent_contacts.rs`.
const SEED: u64 = 1;

fn seed() -> u64 {
    std::env::var("POWDER_PROPTEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(SEED)
}

fn deposit_checked(l: f64, drops: &[(f64, f64)], ties: &[f64]) -> Result<(), TestCaseError> {
    drop_sequence(l, drops, ties).map_err(TestCaseError::fail)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: RngSeed::Fixed(seed()),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Random drop points in boxes from the smallest allowed upward.
    #[test]
    fn random_deposits_keep_the_invariants(
        l in 3.0f64..6.5,
        drops in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0), 1..120),
        ties in prop::collection::vec(0.0f64..1.0, 1..8),
    ) {
        deposit_checked(l, &drops, &ties)?;
    }

    /// Drop points on a coarse lattice of an integer box: spheres land
    /// exactly on apexes, saddles and edges, on the base in exact rows, and
    /// across the periodic boundary at x = 0 or y = 0.
    #[test]
    fn lattice_drops_keep_the_invariants(
        l in 3u32..6,
        drops in prop::collection::vec((0u32..8, 0u32..8), 1..120),
        ties in prop::collection::vec(0.0f64..1.0, 1..8),
    ) {
        let l = l as f64;
        let drops: Vec<(f64, f64)> = drops.iter().map(|&(a, b)| (a as f64 / 8.0, b as f64 / 8.0)).collect();
        deposit_checked(l, &drops, &ties)?;
    }
}
