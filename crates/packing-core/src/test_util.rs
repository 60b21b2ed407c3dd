//! Helpers for tests and benchmarks, in this crate and in analysis: built
//! only for this crate's tests or with the `test-support` feature (which the
//! dev-dependencies of both crates turn on), so it is not part of the API of
//! a normal build.

/// Deterministic numbers uniform in `[0, 1)` from a 64-bit linear
/// congruential generator (Knuth's MMIX constants, the top 53 bits):
/// reproducible scatters without a dependency on rand. It is also a
/// [`crate::TieBreak`] source for the kernel.
pub fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}
