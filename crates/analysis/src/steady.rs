//! Steady-state averages with error bars that account for the correlation
//! between successive cycles (model.md section 7.8).
//!
//! The transient is cut by a fixed, stated rule ([`transient_cut`]): the
//! first third of a stage's cycles. The error of the mean comes from block
//! averaging (Flyvbjerg and Petersen, J. Chem. Phys. 91, 461, 1989):
//! neighbouring values are averaged in pairs again and again; at each level
//! the naive standard error of the block means is computed, and the
//! estimate is the largest of them over the levels that keep at least
//! [`MIN_BLOCKS`] blocks (the plateau, or its best lower bound when the
//! series is too short to reach one).

/// Fewest blocks a blocking level may have to count.
pub const MIN_BLOCKS: usize = 8;

/// The number of leading cycles of a stage of `cycles` cycles that count as
/// transient: one third, rounded down.
pub fn transient_cut(cycles: usize) -> usize {
    cycles / 3
}

/// A mean with its block-averaging error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyValue {
    /// Mean of the values.
    pub mean: f64,
    /// Standard error of the mean, from block averaging.
    pub error: f64,
    /// How many values were averaged.
    pub count: usize,
}

/// The mean of `values` and its block-averaging error (NaN error for fewer
/// than two values).
pub fn block_average(values: &[f64]) -> SteadyValue {
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n.max(1) as f64;
    let naive = |v: &[f64]| -> f64 {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64;
        (var / v.len() as f64).sqrt()
    };
    if n < 2 {
        return SteadyValue {
            mean,
            error: f64::NAN,
            count: n,
        };
    }
    let mut level: Vec<f64> = values.to_vec();
    let mut error = naive(&level);
    while level.len() / 2 >= MIN_BLOCKS {
        level = level.chunks_exact(2).map(|c| 0.5 * (c[0] + c[1])).collect();
        error = error.max(naive(&level));
    }
    SteadyValue {
        mean,
        error,
        count: n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncorrelated_values_give_the_naive_error() {
        // Alternating values: no positive correlation; mean 1, naive error.
        let v: Vec<f64> = (0..64)
            .map(|k| if k % 2 == 0 { 0.0 } else { 2.0 })
            .collect();
        let s = block_average(&v);
        assert_eq!(s.mean, 1.0);
        let naive = (64.0f64 / 63.0 / 64.0).sqrt();
        assert!((s.error - naive).abs() < 1e-12, "{s:?} vs {naive}");
    }

    #[test]
    fn correlated_values_give_a_larger_error() {
        // Runs of 8 equal values: the naive error underestimates by ~sqrt(8).
        let v: Vec<f64> = (0..256).map(|k| ((k / 8) % 2) as f64).collect();
        let s = block_average(&v);
        let naive = {
            let m = 0.5;
            let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / 255.0;
            (var / 256.0).sqrt()
        };
        assert!(s.error > 2.5 * naive, "{} vs naive {}", s.error, naive);
        assert_eq!(transient_cut(150), 50);
    }
}
