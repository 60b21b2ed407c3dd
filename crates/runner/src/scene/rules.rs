//! The range of every scene value, once. The parser refuses a scene file's
//! value with these rules, and [`super::Scene::check`] a manifest's; each
//! returns the value it admits, or why not, in words a user reads after
//! `key = value: `.

use shake_sim::consolidate::Scheme;

/// The shortest Monte Carlo step a stage takes: a millionth of a diameter.
/// Far shorter steps are lost in the rounding of the coordinates (1e-13 at
/// a coordinate of 1000), so every downward trial would be accepted and
/// the acceptance never fall below e.
pub const MIN_STEP: f64 = 1e-6;

/// The longest batch, in sweeps (N trials): a whole consolidation of the
/// paper's takes some 4,000 sweeps (docs/accuracy.md), so a batch longer
/// than this is a typing error, and one near `i64::MAX` would never end.
pub const MAX_BATCH_SWEEPS: i64 = 10_000;

/// Why a value is refused.
pub(super) type Refusal = String;

/// The number of spheres.
pub(super) fn n(n: i128) -> Result<usize, Refusal> {
    if (1..=u32::MAX as i128).contains(&n) {
        Ok(n as usize)
    } else {
        Err(format!("must be a whole number from 1 to {}", u32::MAX))
    }
}

/// The box's repeat length L.
pub(super) fn box_length(l: f64) -> Result<f64, Refusal> {
    if l.is_finite() && l >= 3.0 {
        Ok(l)
    } else {
        Err("must be a number >= 3 (below 3 a sphere can touch two images of another)".into())
    }
}

/// The seed.
pub(super) fn seed(seed: i128) -> Result<u64, Refusal> {
    u64::try_from(seed).map_err(|_| format!("must be a whole number from 0 to {}", u64::MAX))
}

/// A stage's intensity eps.
pub(super) fn eps(eps: f64) -> Result<f64, Refusal> {
    if eps.is_finite() && eps > 0.0 && eps <= 100.0 {
        Ok(eps)
    } else {
        Err("must be a number in (0, 100]".into())
    }
}

/// A stage's number of cycles.
pub(super) fn cycles(cycles: i128) -> Result<u64, Refusal> {
    u64::try_from(cycles)
        .ok()
        .filter(|&c| c >= 1)
        .ok_or_else(|| "must be a whole number >= 1".into())
}

/// The Monte Carlo step d.
pub(super) fn d(d: f64) -> Result<f64, Refusal> {
    if d.is_finite() && (MIN_STEP..=1.0).contains(&d) {
        Ok(d)
    } else {
        Err(format!(
            "must be a number in [{MIN_STEP:e}, 1] (shorter steps vanish in the coordinates' rounding, and the consolidation would never stop)"
        ))
    }
}

/// The Monte Carlo threshold e.
pub(super) fn e(e: f64) -> Result<f64, Refusal> {
    if e.is_finite() && e > 0.0 && e < 1.0 {
        Ok(e)
    } else {
        Err("must be a number in (0, 1)".into())
    }
}

/// The trials per batch, in a bed of `n` spheres.
pub(super) fn batch(batch: i128, n: usize) -> Result<u64, Refusal> {
    let most = (n as u64).saturating_mul(MAX_BATCH_SWEEPS as u64);
    u64::try_from(batch)
        .ok()
        .filter(|b| (1..=most).contains(b))
        .ok_or_else(|| {
            format!(
                "must be a whole number from 1 to {MAX_BATCH_SWEEPS} n = {most} (a batch is the trials between two looks at the acceptance)"
            )
        })
}

/// The consolidation scheme in a box of `box_length`.
pub(super) fn scheme(mc: Scheme, box_length: f64) -> Result<Scheme, Refusal> {
    let least = shake_sim::checkerboard::MIN_BOX;
    if mc == Scheme::Checkerboard && box_length < least {
        Err(format!(
            "needs system.box >= {least} (two domains of width 2 a side), not {box_length}"
        ))
    } else {
        Ok(mc)
    }
}

/// The consolidation scheme of a bed of `sizes`: only the serial scheme
/// decides pairs of unequal spheres.
pub(super) fn scheme_for_sizes(mc: Scheme, sizes: &super::SizeSpec) -> Result<Scheme, Refusal> {
    if mc != Scheme::Serial && !sizes.is_unit() {
        Err("takes unit spheres only: a bed with sizes needs mc = \"serial\"".into())
    } else {
        Ok(mc)
    }
}

/// The consolidation scheme in a container: the checkerboard's domains
/// tile a periodic box and know no walls.
pub(super) fn scheme_for_container(
    mc: Scheme,
    container: &super::ContainerSpec,
) -> Result<Scheme, Refusal> {
    if mc == Scheme::Checkerboard && !container.is_periodic() {
        Err(
            "tiles a periodic box and knows no walls: a container needs mc = \"serial\" or \"floored\""
                .into(),
        )
    } else {
        Ok(mc)
    }
}

/// The stages' cycles together.
pub(super) fn total_cycles(cycles: impl IntoIterator<Item = u64>) -> Result<u64, Refusal> {
    cycles
        .into_iter()
        .try_fold(0u64, u64::checked_add)
        .ok_or_else(|| "the stages' cycles add up past 2^64".into())
}

/// Store every k-th cycle.
pub(super) fn store_every(k: i128) -> Result<u64, Refusal> {
    u64::try_from(k)
        .ok()
        .filter(|&k| k >= 1)
        .ok_or_else(|| "must be a whole number >= 1".into())
}
