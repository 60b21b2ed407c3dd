//! The run's random stream.

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The generator every phase draws from. A named algorithm, unlike `StdRng`,
/// so that a seed gives the same stream in every release.
pub type Stream = Xoshiro256PlusPlus;

/// The stream for a run seed and a purpose (0 = the deposit, 1 + c = shake
/// cycle c, see [`cycle_stream`]):
/// separate purposes get unrelated streams, so adding draws to one phase
/// never shifts another.
pub fn stream(seed: u64, purpose: u64) -> Stream {
    // SplitMix-style mixing of (seed, purpose) into one 64-bit seed.
    let mut z = seed ^ purpose.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    Xoshiro256PlusPlus::seed_from_u64(z)
}

/// A uniform number in `[0, 1)` from the stream.
#[inline]
pub fn uniform(rng: &mut Stream) -> f64 {
    rng.random::<f64>()
}

/// The stream of shake cycle `cycle` (counted from 1 over the whole run) of
/// the run with this seed. Independent of what came before, so a resumed run
/// draws exactly what an uninterrupted one would.
pub fn cycle_stream(seed: u64, cycle: u64) -> Stream {
    stream(seed, 1 + cycle)
}
