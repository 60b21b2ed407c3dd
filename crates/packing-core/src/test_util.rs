//! Helpers for the unit tests.

/// Deterministic numbers uniform in `[0, 1)` from a 64-bit linear
/// congruential generator: reproducible scatters without a dependency.
pub(crate) fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}
