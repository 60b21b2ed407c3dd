//! The pair test of the neighbour lists and the arithmetic of the periodic
//! shifts their entries carry.

use packing_core::geometry::{Vec3, overlapping};

/// Whether a sphere at `r` overlaps the sphere at unwrapped `q` shifted by
/// `shift` periods in x and y: the one pair test of the phase, so that the
/// list and the grid decide a pair with the same bits.
#[inline]
pub(super) fn overlaps_at(r: &Vec3, q: &Vec3, shift: [f64; 2], l: f64, sigma: f64) -> bool {
    let (dx, dy, dz) = (
        r.x - q.x - l * shift[0],
        r.y - q.y - l * shift[1],
        r.z - q.z,
    );
    overlapping(dx * dx + dy * dy + dz * dz, sigma)
}

/// The nearest whole number to `t`, for `t` at least `0.01 / L` from a half
/// (where it is used, see [`Neighbours::narrow`]) and below 2^51 in size:
/// two additions, where `f64::round` is a library call on the baseline
/// x86-64 and a conversion to an integer and back is slower in the hot loop
/// (1.2-1.3e7 against 1.45-1.5e7 trials/s at N = 1300, this machine). (A
/// zero may come out as +0 where `round` gives -0: the pair test squares
/// what it subtracts from, so its decision is the same.)
#[inline]
pub(super) fn nearest_period(t: f64) -> f64 {
    // 1.5 * 2^52: adding it leaves no fraction bits, so the sum is rounded
    // to a whole number (to nearest), and taking it away again is exact.
    const WHOLE: f64 = 6_755_399_441_055_744.0;
    (t + WHOLE) - WHOLE
}

/// A shift of whole periods in x and y in one slot.
#[inline]
pub(super) fn pack_shift(s: [i16; 2]) -> u32 {
    (s[0] as u16 as u32) | ((s[1] as u16 as u32) << 16)
}

#[inline]
pub(super) fn unpack_shift(v: u32) -> [f64; 2] {
    [(v as u16 as i16) as f64, ((v >> 16) as u16 as i16) as f64]
}

/// The packed shift of the other sphere of a pair: the opposite periods.
#[inline]
pub(super) fn reversed_shift(v: u32) -> u32 {
    let [sx, sy] = unpack_shift(v);
    pack_shift([-(sx as i16), -(sy as i16)])
}
