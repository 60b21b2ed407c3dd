use super::*;
use rand_distr::{Distribution, Normal};

const KNIGHT: [f64; 4] = [0.62, 0.05, 0.5, 5.0];
const STRETCHED: [f64; 4] = [0.61, 0.58, 200.0, 0.6];

fn cycles(n: usize) -> Vec<f64> {
    (1..=n).map(|t| t as f64).collect()
}

/// `law` at cycles `t` with white noise of `sigma` (a fixed stream per
/// `seed`).
fn noisy(law: Law, p: &[f64; 4], t: &[f64], sigma: f64, seed: u64) -> Vec<f64> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let noise = Normal::new(0.0, sigma).unwrap();
    t.iter()
        .map(|&t| law.value(p, t) + noise.sample(&mut rng))
        .collect()
}

#[test]
fn the_gradients_are_those_of_the_laws() {
    for (law, p) in [
        (Law::Knight, KNIGHT),
        (Law::StretchedExponential, STRETCHED),
    ] {
        let q = law.to_internal(&p);
        for t in [1.0, 7.0, 150.0, 2900.0] {
            let (f, g) = law.value_and_gradient(&q, t);
            assert!((f - law.value(&p, t)).abs() < 1e-14, "{law:?} at {t}");
            for k in 0..4 {
                let h = 1e-6;
                let (mut up, mut down) = (q, q);
                up[k] += h;
                down[k] -= h;
                let numeric = (law.value_and_gradient(&up, t).0
                    - law.value_and_gradient(&down, t).0)
                    / (2.0 * h);
                assert!(
                    (numeric - g[k]).abs() <= 1e-7 * (1.0 + g[k].abs()),
                    "{law:?} parameter {k} at t = {t}: {} against {numeric}",
                    g[k]
                );
            }
        }
    }
}

#[test]
fn known_parameters_come_back_within_their_errors() {
    let t = cycles(3000);
    for (law, p) in [
        (Law::Knight, KNIGHT),
        (Law::StretchedExponential, STRETCHED),
    ] {
        let phi = noisy(law, &p, &t, 5e-4, 7);
        let f = fit(law, &t, &phi, None).unwrap();
        for (k, want) in p.iter().enumerate() {
            let pull = (f.params[k] - want) / f.errors[k];
            assert!(
                pull.abs() < 4.0,
                "{law:?} {}: {} +/- {} against {want} (pull {pull})",
                law.parameters()[k],
                f.params[k],
                f.errors[k],
            );
        }
        // White noise of 5e-4: the residuals are the noise.
        assert!((f.rms / 5e-4 - 1.0).abs() < 0.05, "{law:?}: rms {}", f.rms);
    }
}

#[test]
fn each_law_fits_its_own_data_better() {
    let t = cycles(3000);
    for (law, p, other) in [
        (Law::Knight, KNIGHT, Law::StretchedExponential),
        (Law::StretchedExponential, STRETCHED, Law::Knight),
    ] {
        let phi = noisy(law, &p, &t, 2e-4, 11);
        let own = fit(law, &t, &phi, None).unwrap();
        let rival = fit(other, &t, &phi, None).unwrap();
        assert!(
            own.aic < rival.aic - 10.0,
            "{law:?} data: own AIC {} against {}",
            own.aic,
            rival.aic
        );
    }
}

#[test]
fn the_reduced_chi_square_of_the_right_errors_is_one() {
    let t = cycles(2000);
    let phi = noisy(Law::Knight, &KNIGHT, &t, 1e-3, 3);
    let sigma = vec![1e-3; t.len()];
    let f = fit(Law::Knight, &t, &phi, Some(&sigma)).unwrap();
    assert!((f.chi2_reduced - 1.0).abs() < 0.1, "{}", f.chi2_reduced);
}

#[test]
fn the_bootstrap_over_seeds_agrees_with_the_covariance_on_white_noise() {
    let t = cycles(1000);
    let seeds: Vec<Vec<f64>> = (0..8)
        .map(|s| noisy(Law::StretchedExponential, &STRETCHED, &t, 2e-3, 100 + s))
        .collect();
    let mean: Vec<f64> = (0..t.len())
        .map(|i| seeds.iter().map(|s| s[i]).sum::<f64>() / seeds.len() as f64)
        .collect();
    let f = fit(Law::StretchedExponential, &t, &mean, None).unwrap();
    let b = bootstrap(&f, &t, &seeds);
    for (k, boot) in b.iter().enumerate() {
        let ratio = boot / f.errors[k];
        assert!(
            (0.4..2.5).contains(&ratio),
            "{}: bootstrap {boot} against covariance {}",
            Law::StretchedExponential.parameters()[k],
            f.errors[k]
        );
    }
    assert!(bootstrap(&f, &t, &seeds[..1]).iter().all(|x| x.is_nan()));
}

#[test]
fn a_short_or_malformed_series_is_refused() {
    let t = cycles(MIN_POINTS - 1);
    let phi = vec![0.6; t.len()];
    let err = fit(Law::Knight, &t, &phi, None).unwrap_err();
    assert_eq!(
        err,
        FitError::TooShort {
            points: MIN_POINTS - 1
        }
    );
    assert!(err.to_string().contains("too short"));
    let t = cycles(50);
    assert_eq!(
        fit(Law::Knight, &t, &[0.6; 49], None).unwrap_err(),
        FitError::Malformed
    );
    let mut back = t.clone();
    back.swap(3, 4);
    assert_eq!(
        fit(Law::Knight, &back, &[0.6; 50], None).unwrap_err(),
        FitError::Malformed
    );
}

#[test]
fn a_logarithmic_series_has_one_slope_in_every_decade() {
    let t = cycles(3000);
    let phi: Vec<f64> = t.iter().map(|t| 0.58 + 0.004 * t.ln()).collect();
    let d = decade_slopes(&t, &phi);
    assert_eq!(d.len(), 4, "{d:?}");
    assert_eq!((d[0].first, d[0].last), (1.0, 9.0));
    assert_eq!((d[3].first, d[3].last), (1000.0, 3000.0));
    for x in d {
        assert!((x.slope - 0.004).abs() < 1e-12, "{x:?}");
    }
    // Knight's law flattens: its slopes fall decade by decade once t >> tau.
    let phi: Vec<f64> = t.iter().map(|&t| Law::Knight.value(&KNIGHT, t)).collect();
    let d = decade_slopes(&t, &phi);
    assert!(
        d.windows(2).skip(1).all(|w| w[1].slope < w[0].slope),
        "{d:?}"
    );
}

#[test]
fn a_law_that_degenerates_on_the_data_says_so() {
    let t = cycles(3000);
    // A sigmoid in ln t (beta > 1): Knight's law can only follow it with B
    // and tau running off together.
    let sharp = [0.605, 0.587, 1200.0, 1.35];
    let phi = noisy(Law::StretchedExponential, &sharp, &t, 5e-4, 5);
    let knight = fit(Law::Knight, &t, &phi, None).unwrap();
    assert!(knight.degenerate, "{knight:?}");
    assert!(knight.errors[2].is_nan() || knight.errors[2] >= knight.params[2]);
    let own = fit(Law::StretchedExponential, &t, &phi, None).unwrap();
    assert!(!own.degenerate && own.converged, "{own:?}");
    let phi = noisy(Law::Knight, &KNIGHT, &t, 5e-4, 5);
    assert!(!fit(Law::Knight, &t, &phi, None).unwrap().degenerate);
}
