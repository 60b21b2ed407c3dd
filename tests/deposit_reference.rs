//! The sequential deposit against published values (docs/model.md section 4):
//! bulk volume fraction about 0.58 (0.581 +/- 0.001, Barker and Mehta 1992;
//! 0.582, Visscher and Bolsterli 1972) and mean coordination 6.00, each
//! sphere bringing three contacts. The acceptance band holds per seed.

use analysis::{BULK_MARGIN, Coordination, VolumeFraction};
use packing_core::check::check_packing;
use shake_sim::{DepositParams, deposit};

#[test]
fn ten_paper_beds_match_the_published_bulk_values() {
    let mut phis = Vec::new();
    for seed in 1..=10 {
        let p = deposit(
            &DepositParams {
                n: 1300,
                box_length: 8.0,
                seed,
            },
            |_| {},
        )
        .unwrap();
        let rep = check_packing(&p);
        assert!(rep.is_ok() && rep.max_depth < 1e-9, "seed {seed}: {rep:?}");
        assert_eq!(
            p.mutual_support_pairs(),
            0,
            "a sequential deposit has no mutual supports"
        );
        let mut v = VolumeFraction::new(BULK_MARGIN);
        let mut c = Coordination::new(BULK_MARGIN);
        v.accumulate(0, &p).unwrap();
        c.accumulate(0, &p).unwrap();
        let (phi, cn) = (v.finish()[0].phi, c.finish()[0].mean);
        assert!(
            (0.575..=0.590).contains(&phi),
            "seed {seed}: bulk phi = {phi}"
        );
        assert!((cn - 6.0).abs() <= 0.05, "seed {seed}: bulk c = {cn}");
        phis.push(phi);
    }
    let mean = phis.iter().sum::<f64>() / phis.len() as f64;
    assert!(
        (mean - 0.581).abs() < 0.005,
        "mean phi over 10 seeds = {mean}"
    );
}

#[test]
fn same_seed_same_bits() {
    let a = deposit(
        &DepositParams {
            n: 800,
            box_length: 6.0,
            seed: 5,
        },
        |_| {},
    )
    .unwrap();
    let b = deposit(
        &DepositParams {
            n: 800,
            box_length: 6.0,
            seed: 5,
        },
        |_| {},
    )
    .unwrap();
    assert_eq!(a, b);
}

#[test]
fn bad_parameters_are_errors() {
    assert!(
        deposit(
            &DepositParams {
                n: 0,
                box_length: 8.0,
                seed: 1
            },
            |_| {}
        )
        .is_err()
    );
    assert!(
        deposit(
            &DepositParams {
                n: 10,
                box_length: 2.0,
                seed: 1
            },
            |_| {}
        )
        .is_err()
    );
}
