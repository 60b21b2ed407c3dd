//! Where the x axis's ticks go and how they read: whole numbers on an axis
//! whose data are all whole (cycles, contact counts), 1, 2 and 5 in every
//! decade of a logarithmic axis (so that even a range within one decade has
//! ticks to read), and a step of 1, 2 or 5 times a power of ten otherwise;
//! labels without trailing zeros ("20", not "20.0"). plotters draws
//! them; this only says where and how they read.

use plotters::coord::combinators::WithKeyPoints;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;

/// A linear axis with given ticks. plotters leaves a linear f64 axis with
/// ticks of one's own without a label format, so this one takes the
/// default (the labels come from `ticks::label` anyway).
pub struct Ticked(pub WithKeyPoints<RangedCoordf64>);

impl Ranged for Ticked {
    type ValueType = f64;
    type FormatOption = DefaultFormatting;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.0.map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        self.0.key_points(hint)
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.0.range()
    }
}

/// The ticks of an axis from `lo` to `hi` (`lo < hi`, both positive when
/// `log`), at most about `most` of them.
pub fn ticks(lo: f64, hi: f64, log: bool, integer: bool, most: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Vec::new();
    }
    if log {
        return log_ticks(lo, hi, most);
    }
    let raw = (hi - lo) / most.max(1) as f64;
    let mut step = nice_step(raw);
    if integer {
        step = step.max(1.0);
    }
    // A tick on an end counts, whatever the rounding of the division.
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// The smallest of 1, 2 and 5 times a power of ten that is at least `raw`.
fn nice_step(raw: f64) -> f64 {
    let power = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * power)
        .find(|&s| s >= raw * (1.0 - 1e-12))
        .unwrap_or(10.0 * power)
}

/// 1, 2 and 5 in every decade from `lo` to `hi`; only the powers of ten
/// when those would be more than `most`, and every whole multiple when
/// fewer than three.
fn log_ticks(lo: f64, hi: f64, most: usize) -> Vec<f64> {
    let at = |multiples: &[f64]| -> Vec<f64> {
        let (d0, d1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        (d0..=d1)
            .flat_map(|d| multiples.iter().map(move |&m| decade_value(m, d)))
            .filter(|&v| v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12))
            .collect()
    };
    let mid = at(&[1.0, 2.0, 5.0]);
    if mid.len() > most {
        at(&[1.0])
    } else if mid.len() < 3 {
        at(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    } else {
        mid
    }
}

/// m times ten to the d, as the literal would give it (3 / 10 is 0.3;
/// 3 * 0.1 would be 0.30000000000000004): ten to a whole power is exact,
/// and the division is rounded once.
fn decade_value(m: f64, d: i32) -> f64 {
    if d < 0 {
        m / 10f64.powi(-d)
    } else {
        m * 10f64.powi(d)
    }
}

/// A tick's label: as few digits as the value needs, and powers of ten
/// from 1e5 up and below 1e-3 as 1e5, 2e-4.
pub fn label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:e}");
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_axes_have_whole_ticks() {
        assert_eq!(
            ticks(-3.0, 153.0, false, true, 8),
            [0.0, 20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 140.0]
        );
        // A short range of whole numbers: every whole number, never 3.5.
        assert_eq!(
            ticks(2.9, 8.1, false, true, 10),
            [3.0, 4.0, 5.0, 6.0, 7.0, 8.0]
        );
        assert_eq!(ticks(0.0, 2.0, false, true, 10), [0.0, 1.0, 2.0]);
    }

    #[test]
    fn log_axes_have_ticks_in_every_decade() {
        let t = ticks(0.02, 3.9, true, false, 10);
        let labels: Vec<String> = t.iter().map(|&v| label(v)).collect();
        assert_eq!(labels, ["0.02", "0.05", "0.1", "0.2", "0.5", "1", "2"]);
        // Within one decade: its whole multiples.
        let t = ticks(0.07, 0.4, true, false, 10);
        let labels: Vec<String> = t.iter().map(|&v| label(v)).collect();
        assert_eq!(labels, ["0.07", "0.08", "0.09", "0.1", "0.2", "0.3", "0.4"]);
        // Many decades: the powers of ten only.
        let t = ticks(1.0, 1e8, true, false, 10);
        assert_eq!(t.len(), 9);
        assert_eq!(label(t[8]), "1e8");
    }

    #[test]
    fn labels_have_no_trailing_zeros() {
        assert_eq!(label(20.0), "20");
        assert_eq!(label(0.545), "0.545");
        assert_eq!(label(1.5), "1.5");
        assert_eq!(label(0.0), "0");
        assert_eq!(label(2e-4), "2e-4");
        assert_eq!(label(100000.0), "1e5");
        assert_eq!(ticks(0.0, 0.6, false, false, 6).len(), 7);
    }
}
