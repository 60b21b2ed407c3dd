//! Helpers shared by the unit tests.

/// A deterministic uniform stream on [0, 1) (a 64-bit LCG, top 53 bits):
/// reproducible test inputs without a dependency on rand.
pub fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}
