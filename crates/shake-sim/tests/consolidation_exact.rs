//! The Monte Carlo consolidation decides every trial exactly as a check
//! against every sphere would, for every step d a scene accepts.
//!
//! The phase's neighbour lists vouch only for trials within half a skin of
//! a sphere's reference; before the fix, a trial further out was still
//! decided by the list alone, so at d = 0.2 a sphere could move into one
//! that was not listed (the paper's bed broke its invariants at cycle 28 of
//! 40). Here the phase runs beside an independent brute-force reference on
//! the same stream, and every decision, the accepted sequence and the final
//! positions must agree bit for bit.

use packing_core::check::check_packing;
use packing_core::geometry::Vec3;
use rand::RngExt;
use shake_sim::consolidate::Scheme;
use shake_sim::consolidate::{Consolidation, Trial};
use shake_sim::dilate::Dilation;
use shake_sim::rng::{Stream, cycle_stream};
use shake_sim::sizes::{By, Distribution, Intruder, Place, Sizes};
use shake_sim::{Bed, Phase, ShakeCycle};
use shake_sim::{DepositParams, StageParams, deposit, deposit_sized};

/// A deposited bed right after one dilation at `eps`.
fn dilated_bed(n: usize, box_length: f64, eps: f64, seed: u64) -> Bed {
    let p = deposit(
        &DepositParams {
            n,
            box_length,
            seed,
        },
        |_| {},
    )
    .unwrap();
    let mut bed = Bed::new(p);
    Dilation { eps, lateral: true }
        .apply(&mut bed, &mut cycle_stream(seed, 1))
        .unwrap();
    bed
}

/// The rule of docs/model.md section 5, phase 2, with a check of every trial
/// against every other sphere (nearest periodic image: L >= 3 sums of radii,
/// so no other image can be within contact) and the base, each pair at the
/// sum of its radii. Draws from the stream in the order
/// the phase documents: the sphere, a_z, then a_x and a_y if a_z < 0.
/// Returns the trials that reached a check, the final unwrapped positions
/// and N_MC.
fn brute_force(bed: &Bed, c: &Consolidation, rng: &mut Stream) -> (Vec<Trial>, Vec<Vec3>, u64) {
    let n = bed.packing.len();
    let l = bed.packing.bbox.length();
    let batch = c.batch.unwrap_or(n as u64).max(1);
    let mut upos: Vec<Vec3> = (0..n).map(|i| bed.packing.unwrapped(i)).collect();
    let mut log = Vec::new();
    let mut trials = 0u64;
    loop {
        let mut accepted = 0u64;
        for t in 0..batch {
            let i = rng.random_range(0..n);
            let az = 2.0 * rng.random::<f64>() - 1.0;
            if az >= 0.0 {
                continue;
            }
            let (ax, ay) = (
                2.0 * rng.random::<f64>() - 1.0,
                2.0 * rng.random::<f64>() - 1.0,
            );
            let r = upos[i] + Vec3::new(ax * c.d, ay * c.d, az * c.d);
            let radius = &bed.packing.radius;
            let hits_sphere = (0..n).any(|j| {
                if j == i {
                    return false;
                }
                let q = upos[j];
                let (kx, ky) = (((r.x - q.x) / l).round(), ((r.y - q.y) / l).round());
                // The distance written as the phase writes it, so that a pair
                // at distance 1 to the last bit is decided the same way.
                let (dx, dy, dz) = (r.x - q.x - l * kx, r.y - q.y - l * ky, r.z - q.z);
                let sigma = radius[i] + radius[j];
                dx * dx + dy * dy + dz * dz < sigma * sigma
            });
            let ok = r.z >= radius[i] && !hits_sphere;
            log.push(Trial {
                index: trials + t,
                sphere: i as u32,
                to: r,
                accepted: ok,
                by_floor: false,
            });
            if ok {
                upos[i] = r;
                accepted += 1;
            }
        }
        trials += batch;
        if (accepted as f64 / batch as f64) < c.e {
            break;
        }
    }
    (log, upos, trials)
}

/// Runs the phase and the reference from the same bed and stream, and
/// requires the same decisions, positions and trial count, bit for bit.
/// Returns (trials checked, accepted) for the caller's own assertions.
fn compare(bed: &Bed, c: Consolidation, stream_id: u64) -> (usize, usize) {
    compare_counting_floors(bed, c, stream_id).0
}

/// [`compare`], also returning how many trials the floors rejected.
fn compare_counting_floors(bed: &Bed, c: Consolidation, stream_id: u64) -> ((usize, usize), usize) {
    let (want, want_pos, want_trials) = brute_force(bed, &c, &mut cycle_stream(7, stream_id));
    let mut got = Vec::with_capacity(want.len());
    let mut fast = bed.clone();
    let rep = c
        .apply_observed(&mut fast, &mut cycle_stream(7, stream_id), |t| got.push(t))
        .unwrap();
    assert_eq!(rep.trials, want_trials, "N_MC at d = {}", c.d);
    assert_eq!(got.len(), want.len(), "trials checked at d = {}", c.d);
    for (g, w) in got.iter().zip(&want) {
        let same = g.index == w.index
            && g.sphere == w.sphere
            && g.accepted == w.accepted
            && [g.to.x, g.to.y, g.to.z].map(f64::to_bits)
                == [w.to.x, w.to.y, w.to.z].map(f64::to_bits);
        assert!(same, "d = {}: phase decided {g:?}, reference {w:?}", c.d);
    }
    for (i, u) in want_pos.iter().enumerate() {
        let (x, ix) = fast.packing.bbox.wrap_coord(u.x);
        let (y, iy) = fast.packing.bbox.wrap_coord(u.y);
        let p = fast.packing.pos[i];
        assert!(
            [p.x, p.y, p.z].map(f64::to_bits) == [x, y, u.z].map(f64::to_bits)
                && fast.packing.image[i] == [ix, iy],
            "d = {}: sphere {i} ended at {p:?} {:?}, reference {:?} {:?}",
            c.d,
            fast.packing.image[i],
            Vec3::new(x, y, u.z),
            [ix, iy]
        );
    }
    let accepted = want.iter().filter(|t| t.accepted).count();
    assert_eq!(rep.accepted as usize, accepted);
    let by_floor = got.iter().filter(|t| t.by_floor).count();
    ((want.len(), accepted), by_floor)
}

/// A consolidation run to its end (e = 1e-4 over batches of 10 N, where
/// the floors of docs/model.md section 5.2 reject most trials): every
/// decision, the floors' included, is the check against every sphere's, on
/// a bed of lists without shifts and on one in the narrowest box.
#[test]
fn a_consolidation_to_its_end_with_floors_is_decided_the_same() {
    for (bed, stream) in [
        (dilated_bed(300, 5.0, 0.5, 5), 300),
        (dilated_bed(150, 3.0, 0.05, 6), 301),
    ] {
        let n = bed.packing.len() as u64;
        let ((checked, accepted), by_floor) = compare_counting_floors(
            &bed,
            Consolidation {
                d: 0.01,
                e: 1e-4,
                batch: Some(10 * n),
                scheme: shake_sim::consolidate::Scheme::Serial,
            },
            stream,
        );
        eprintln!("N {n}: {accepted} accepted, {by_floor} of {checked} rejected by floors");
        assert!(
            by_floor > checked / 4 && accepted > 1000,
            "N {n}: floors rejected {by_floor} of {checked} trials ({accepted} accepted)"
        );
    }
}

/// The floored scheme decides every trial that lands exactly as a check
/// against every sphere would, at the positions of the moment.
#[test]
fn the_floored_scheme_decides_every_trial_that_lands_exactly() {
    // A bed of lists without shifts, and one in the narrowest box, whose
    // entries carry them.
    for (bed, stream) in [
        (dilated_bed(300, 5.0, 0.5, 7), 400),
        (dilated_bed(150, 3.0, 0.5, 9), 401),
    ] {
        floored_landings_match(&bed, stream);
    }
}

fn floored_landings_match(bed: &Bed, stream: u64) {
    let n = bed.packing.len();
    let l = bed.packing.bbox.length();
    let mut upos: Vec<Vec3> = (0..n).map(|i| bed.packing.unwrapped(i)).collect();
    let (mut checked, mut accepted) = (0, 0);
    let mut fast = bed.clone();
    Consolidation {
        d: 0.01,
        e: 1e-4,
        batch: Some(10 * n as u64),
        scheme: shake_sim::consolidate::Scheme::Floored,
    }
    .apply_observed(&mut fast, &mut cycle_stream(7, stream), |t| {
        let (i, r) = (t.sphere as usize, t.to);
        let hits = (0..n).any(|j| {
            let q = upos[j];
            let (kx, ky) = (((r.x - q.x) / l).round(), ((r.y - q.y) / l).round());
            let (dx, dy, dz) = (r.x - q.x - l * kx, r.y - q.y - l * ky, r.z - q.z);
            j != i && dx * dx + dy * dy + dz * dz < 1.0
        });
        let ok = r.z >= 0.5 && !hits && r.z < upos[i].z;
        assert_eq!(t.accepted, ok, "trial {t:?}");
        assert!(!t.by_floor);
        checked += 1;
        if ok {
            upos[i] = r;
            accepted += 1;
        }
    })
    .unwrap();
    assert!(check_packing(&fast.packing).overlaps.is_empty());
    assert!(
        accepted > 1000 && checked > 2 * accepted,
        "{accepted} of {checked}"
    );
}

/// The floored scheme is the serial scheme's chain in law: over seeds, a
/// consolidation to its end takes as many trials, accepts as many moves
/// and ends as dense, within the seeds' spread (a floor that shut out
/// moves, or a landing drawn in the wrong depth, moves these by far more).
#[test]
fn the_floored_scheme_is_the_serial_chain_in_law() {
    let bed = dilated_bed(300, 5.0, 0.5, 8);
    let n = bed.packing.len() as u64;
    let stats = |scheme| {
        let runs: Vec<[f64; 3]> = (0..12)
            .map(|k| {
                let mut b = bed.clone();
                let rep = Consolidation {
                    d: 0.01,
                    e: 1e-3,
                    batch: Some(n),
                    scheme,
                }
                .apply(&mut b, &mut cycle_stream(11, 500 + k))
                .unwrap();
                let shake_sim::PhaseReport::Consolidation(r) = rep else {
                    unreachable!()
                };
                [r.trials as f64, r.accepted as f64, r.phi_bed]
            })
            .collect();
        let m = runs.len() as f64;
        let mean: Vec<f64> = (0..3)
            .map(|q| runs.iter().map(|r| r[q]).sum::<f64>() / m)
            .collect();
        let err: Vec<f64> = (0..3)
            .map(|q| {
                let v = runs.iter().map(|r| (r[q] - mean[q]).powi(2)).sum::<f64>() / (m - 1.0);
                (v / m).sqrt()
            })
            .collect();
        (mean, err)
    };
    let (serial, se) = stats(shake_sim::consolidate::Scheme::Serial);
    let (floored, fe) = stats(shake_sim::consolidate::Scheme::Floored);
    for (q, name) in ["trials", "accepted", "phi of the bed"].iter().enumerate() {
        let apart = (serial[q] - floored[q]).abs() / (se[q].hypot(fe[q]));
        eprintln!(
            "{name}: serial {} +/- {}, floored {} +/- {}",
            serial[q], se[q], floored[q], fe[q]
        );
        assert!(
            apart < 4.0,
            "{name}: serial {} +/- {}, floored {} +/- {}",
            serial[q],
            se[q],
            floored[q],
            fe[q]
        );
    }
}

/// Every step the scene accepts, from the paper's smallest up to the
/// largest allowed (d = 1), on the paper's bed dilated at eps = 0.5, on a
/// small bed dilated at eps = 0.05 (narrow gaps, crowded lists) and on a bed
/// in the narrowest box (lists with shifts, neighbours at two images): one long
/// batch each, and for the larger steps the phase run to its own stop.
#[test]
fn every_decision_matches_a_check_against_every_sphere() {
    let beds = [
        ("N 1300, L 8, eps 0.5", dilated_bed(1300, 8.0, 0.5, 1)),
        ("N 300, L 5, eps 0.05", dilated_bed(300, 5.0, 0.05, 2)),
        // The narrowest box a scene takes: the lists there carry shifts, and
        // at d = 0.2 and above a neighbour is listed at two images.
        ("N 150, L 3, eps 0.5", dilated_bed(150, 3.0, 0.5, 4)),
    ];
    let steps = [0.001, 0.01, 0.05, 0.2, 0.5, 1.0];
    // (checked, accepted) per step, over the beds.
    let mut made = [(0usize, 0usize); 6];
    for (b, (name, bed)) in beds.iter().enumerate() {
        let n = bed.packing.len() as u64;
        for (k, &d) in steps.iter().enumerate() {
            // One batch of 20 sweeps (e above 1 stops after the first batch).
            let (checked, accepted) = compare(
                bed,
                Consolidation {
                    d,
                    e: 1.1,
                    batch: Some(20 * n),
                    scheme: shake_sim::consolidate::Scheme::Serial,
                },
                10 * b as u64 + k as u64,
            );
            eprintln!("{name}, d = {d}: {accepted} of {checked} checked trials accepted");
            made[k].0 += checked;
            made[k].1 += accepted;
            if d >= 0.05 {
                // The phase to its own stop, as a run uses it.
                compare(
                    bed,
                    Consolidation {
                        d,
                        e: 0.05,
                        batch: None,
                        scheme: shake_sim::consolidate::Scheme::Serial,
                    },
                    100 + 10 * b as u64 + k as u64,
                );
            }
        }
    }
    // The comparison means something only if both kinds of decision were
    // made many times at every step (a tight bed accepts few large steps).
    for (k, &(checked, accepted)) in made.iter().enumerate() {
        assert!(
            accepted > 50 && checked - accepted > 200,
            "d = {}: {accepted} of {checked} accepted",
            steps[k]
        );
    }
}

/// A bed above the size from which the phase touches the memory of its
/// next trials ahead of deciding them (6,000 spheres, the paper's depth):
/// the decisions are still those of the check against every sphere.
#[test]
fn a_bed_whose_trials_are_touched_ahead_is_decided_the_same() {
    let bed = dilated_bed(6000, 17.2, 0.5, 3);
    for (k, d) in [0.01, 0.2].into_iter().enumerate() {
        let (checked, accepted) = compare(
            &bed,
            Consolidation {
                d,
                e: 1.1,
                batch: Some(5 * 6000),
                scheme: shake_sim::consolidate::Scheme::Serial,
            },
            200 + k as u64,
        );
        assert!(
            accepted > 500 && checked - accepted > 500,
            "d = {d}: {accepted} of {checked} accepted"
        );
    }
}

/// The scene that broke: the paper's bed at eps = 0.5 with d = 0.2 broke its
/// invariants at cycle 28 (two spheres 0.106 deep) before the fix. Forty
/// cycles must now complete with no overlap and every sphere stable.
#[test]
fn issue_mc_large_step_paper_bed_completes_40_cycles() {
    let mut bed = Bed::new(
        deposit(
            &DepositParams {
                n: 1300,
                box_length: 8.0,
                seed: 1,
            },
            |_| {},
        )
        .unwrap(),
    );
    let mut cycle = ShakeCycle::new(&StageParams {
        eps: 0.5,
        d: 0.2,
        e: 0.01,
        batch: Some(1300),
        lateral: true,
        monte_carlo: true,
        scheme: shake_sim::consolidate::Scheme::Serial,
        // The reading the failing runs were made with.
        stabilization: shake_sim::StabilizationRule::Queue,
    });
    for c in 1..=40 {
        cycle.run(&mut bed, &mut cycle_stream(1, c)).unwrap();
        let check = check_packing(&bed.packing);
        assert!(
            check.is_ok(),
            "cycle {c}: overlaps {:?}, unstable {:?}",
            &check.overlaps[..check.overlaps.len().min(5)],
            &check.unstable[..check.unstable.len().min(5)]
        );
    }
}

/// A bed of the given sizes, deposited and dilated once at `eps`.
fn dilated_sized_bed(n: usize, box_length: f64, sizes: &Sizes, eps: f64, seed: u64) -> Bed {
    let params = DepositParams {
        n,
        box_length,
        seed,
    };
    let mut bed = Bed::new(deposit_sized(&params, sizes, |_| {}).unwrap());
    assert!(check_packing(&bed.packing).is_ok());
    Dilation { eps, lateral: true }
        .apply(&mut bed, &mut cycle_stream(seed, 1))
        .unwrap();
    bed
}

/// With unequal spheres (a spread of 1 : 1.5, two sizes 1 : 3, a 1 : 5
/// intruder) every decision, down to the phase's end, is the brute-force
/// check's at each pair's contact distance, for steps on the lists and
/// beyond them (the grid of references).
#[test]
fn with_sizes_every_decision_matches_a_check_against_every_sphere() {
    let spread = Sizes {
        distribution: Distribution::Uniform {
            min: 1.0,
            max: 1.5,
            by: By::Number,
        },
        intruders: vec![],
    };
    let two = Sizes {
        distribution: Distribution::Discrete {
            diameters: vec![1.0, 3.0],
            fractions: vec![0.5, 0.5],
            by: By::Volume,
        },
        intruders: vec![],
    };
    let intruder = Sizes {
        distribution: Distribution::Single(1.0),
        intruders: vec![Intruder {
            diameter: 5.0,
            place: Place::Base,
            x: None,
            y: None,
        }],
    };
    for (k, (sizes, l)) in [(spread, 6.0), (two, 9.5), (intruder, 9.0)]
        .iter()
        .enumerate()
    {
        let bed = dilated_sized_bed(300, *l, sizes, 0.5, 3 + k as u64);
        assert!(!bed.packing.all_unit());
        let n = bed.packing.len() as u64;
        for (s, d) in [0.01, 0.1, 0.5, 1.0].into_iter().enumerate() {
            // One batch of 10 sweeps (e above 1 stops after it), then the
            // phase to its own stop.
            for (batch, e) in [(Some(10 * n), 2.0), (None, 0.001)] {
                let ((checked, accepted), floors) = compare_counting_floors(
                    &bed,
                    Consolidation {
                        d,
                        e,
                        batch,
                        scheme: Scheme::Serial,
                    },
                    100 + 10 * k as u64 + s as u64,
                );
                if batch.is_some() {
                    assert!(
                        checked > 1000 && accepted > 10,
                        "bed {k}, d = {d}: {checked} checked, {accepted} accepted"
                    );
                } else if d == 0.01 {
                    // The floors of unequal pairs reject trials there.
                    assert!(
                        floors > 100,
                        "bed {k}, d = {d}: {floors} rejected by floors"
                    );
                }
            }
        }
    }
}
