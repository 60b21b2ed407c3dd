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

/// A uniform index in `0..n`, the same draws and the same value as
/// `rng.random_range(0..n)` of rand 0.10, and its panic for `n = 0`
/// (Canon's method on a 32-bit draw, with a second draw in the rare biased
/// case; `n` beyond `u32::MAX` falls back to it). Written out here because rand's
/// `random_range` is not marked `#[inline]` and the compiler kept it a
/// call, 6 % of a profile of either Monte Carlo scheme; the test below
/// compares the two draw by draw.
#[inline(always)]
pub fn index(rng: &mut Stream, n: usize) -> usize {
    assert!(n > 0, "cannot sample empty range");
    let Ok(range) = u32::try_from(n) else {
        return rng.random_range(0..n);
    };
    let wide = u64::from(rng.random::<u32>()) * u64::from(range);
    let (mut result, lo) = ((wide >> 32) as u32, wide as u32);
    if lo > range.wrapping_neg() {
        let extra = ((u64::from(rng.random::<u32>()) * u64::from(range)) >> 32) as u32;
        result += u32::from(lo.checked_add(extra).is_none());
    }
    result as usize
}

/// A uniform index in `0..n` from the high half of a 64-bit `draw`
/// already taken from the stream, by [`index`]'s method (a second draw from
/// the stream in the rare biased case), leaving the low half free for
/// another use: the floored scheme's one draw a trial.
#[inline(always)]
pub fn index_of_draw(rng: &mut Stream, draw: u64, n: usize) -> usize {
    assert!(n > 0, "cannot sample empty range");
    let Ok(range) = u32::try_from(n) else {
        return rng.random_range(0..n);
    };
    let wide = (draw >> 32) * u64::from(range);
    let (mut result, lo) = ((wide >> 32) as u32, wide as u32);
    if lo > range.wrapping_neg() {
        let extra = ((u64::from(rng.random::<u32>()) * u64::from(range)) >> 32) as u32;
        result += u32::from(lo.checked_add(extra).is_none());
    }
    result as usize
}

/// The stream of shake cycle `cycle` (counted from 1 over the whole run) of
/// the run with this seed. Independent of what came before, so a resumed run
/// draws exactly what an uninterrupted one would.
pub fn cycle_stream(seed: u64, cycle: u64) -> Stream {
    stream(seed, 1 + cycle)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same values and the same draws as rand's `random_range`,
    /// including ranges where the second draw is common (just above a power
    /// of two, and near `u32::MAX`) and the first beyond a 32-bit draw.
    #[test]
    fn index_draws_what_random_range_draws() {
        for n in [
            1,
            2,
            3,
            7,
            1300,
            100_000,
            (1 << 31) + 1,
            u32::MAX as usize - 5,
            u32::MAX as usize,
            u32::MAX as usize + 1,
        ] {
            let (mut a, mut b) = (stream(11, n as u64), stream(11, n as u64));
            for _ in 0..20_000 {
                assert_eq!(index(&mut a, n), b.random_range(0..n), "n = {n}");
            }
            assert_eq!(
                a.random::<u64>(),
                b.random::<u64>(),
                "n = {n}: the streams part"
            );
        }
    }

    /// On a draw already taken, the same values as [`index`] from the
    /// draw's high half, and the same second draws.
    #[test]
    fn index_of_draw_is_index_on_a_draw_taken() {
        use rand::Rng;
        for n in [1, 3, 1300, (1 << 31) + 1, u32::MAX as usize] {
            let (mut a, mut b) = (stream(12, n as u64), stream(12, n as u64));
            for _ in 0..20_000 {
                let draw = a.next_u64();
                assert_eq!(index_of_draw(&mut a, draw, n), index(&mut b, n), "n = {n}");
            }
            assert_eq!(a.next_u64(), b.next_u64(), "n = {n}: the streams part");
        }
    }
}
