//! The passes reading of the stabilization skips the spheres that could not
//! move; it must leave the bed exactly as settling every sphere in every
//! pass does (`stabilize::plain_passes`, the oracle): the same centres,
//! images and supports to the bit, and the same random numbers drawn.

use packing_core::check::check_packing;
use shake_sim::consolidate::Consolidation;
use shake_sim::dilate::Dilation;
use shake_sim::rng::{cycle_stream, uniform};
use shake_sim::stabilize::{Stabilization, StabilizationRule, plain_passes};
use shake_sim::{Bed, DepositParams, Phase, PhaseReport, deposit};

/// Shakes a deposit `cycles` times, stabilizing each cycle both ways from
/// the same state, and requires the same bed after each.
fn same_as_the_plain_loop(n: usize, l: f64, eps: f64, lateral: bool, seed: u64, cycles: u64) {
    let p = deposit(
        &DepositParams {
            n,
            box_length: l,
            seed,
        },
        |_| {},
    )
    .unwrap();
    let mut bed = Bed::new(p);
    let (mut settles, mut plain_settles) = (0, 0);
    for cycle in 1..=cycles {
        let mut rng = cycle_stream(seed, cycle);
        Dilation { eps, lateral }.apply(&mut bed, &mut rng).unwrap();
        Consolidation {
            d: 0.01,
            e: 0.01,
            batch: None,
            scheme: shake_sim::consolidate::Scheme::Serial,
        }
        .apply(&mut bed, &mut rng)
        .unwrap();
        let (mut oracle, mut oracle_rng) = (bed.clone(), rng.clone());
        let plain = plain_passes(&mut oracle, &mut oracle_rng).unwrap();
        let PhaseReport::Stabilization(fast) = Stabilization {
            rule: StabilizationRule::Passes,
        }
        .apply(&mut bed, &mut rng)
        .unwrap() else {
            unreachable!()
        };
        let at = format!("n {n}, L {l}, eps {eps}, lateral {lateral}, seed {seed}, cycle {cycle}");
        for i in 0..n {
            let (a, b) = (bed.packing.pos[i], oracle.packing.pos[i]);
            assert!(
                a.x.to_bits() == b.x.to_bits()
                    && a.y.to_bits() == b.y.to_bits()
                    && a.z.to_bits() == b.z.to_bits(),
                "{at}: sphere {i} at {a:?}, the plain loop's at {b:?}"
            );
        }
        assert_eq!(bed.packing.image, oracle.packing.image, "{at}: images");
        assert_eq!(
            bed.packing.support, oracle.packing.support,
            "{at}: supports"
        );
        assert_eq!(
            uniform(&mut rng).to_bits(),
            uniform(&mut oracle_rng).to_bits(),
            "{at}: random numbers drawn"
        );
        assert_eq!(fast.passes, plain.passes, "{at}: passes");
        assert_eq!(
            fast.settles + fast.skipped,
            plain.settles,
            "{at}: {fast:?} {plain:?}"
        );
        let check = check_packing(&bed.packing);
        assert!(check.is_ok(), "{at}: {check:?}");
        settles += fast.settles;
        plain_settles += plain.settles;
    }
    // The point of the skipping: fewer settle calls (a third fewer on these
    // shallow beds, where a cycle takes about five passes, and more on
    // deep ones, which take more; at least a quarter here).
    assert!(
        4 * settles < 3 * plain_settles,
        "{settles} settles against the plain loop's {plain_settles}"
    );
}

#[test]
fn large_intensity_with_lateral_shifts() {
    same_as_the_plain_loop(400, 5.0, 0.5, true, 1, 8);
}

#[test]
fn small_intensity_with_lateral_shifts() {
    same_as_the_plain_loop(400, 5.0, 0.05, true, 2, 8);
}

#[test]
fn vertical_dilation_only() {
    same_as_the_plain_loop(300, 4.0, 0.2, false, 3, 8);
}

#[test]
fn strong_shaking() {
    same_as_the_plain_loop(300, 4.0, 2.0, true, 4, 6);
}
