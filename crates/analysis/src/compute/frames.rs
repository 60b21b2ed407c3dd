//! The passes that measure each frame by itself: volume fraction and its
//! profile, coordination and P(n), surface width, bridges. Every frame is
//! a row; the summary averages the steady window.

use super::common::*;
use crate::pass::{Beds, BulkParams, FrameNeed, Frames, Pass, Source, key, nothing};
use crate::table::{Column, PassOutput, Table};
use crate::{Coordination, SurfaceWidth, VolumeFraction, VolumeParams, bridges_of, volume_profile};

/// Bulk volume fraction and its height profile.
pub const VOLUME: Pass = Pass {
    name: "volume",
    about: "Bulk volume fraction per frame, and its height profile",
    version: crate::volume::VERSION,
    tables: &["volume", "volume_profile"],
    params: |_| key(&VolumeParams::default(), nothing()),
    frames: FrameNeed::Any,
    source: Source::Frames(|f, from, progress| volume(f, &VolumeParams::default(), from, progress)),
    beds: Beds::Any,
};

/// Bulk coordination and P(n).
pub const COORDINATION: Pass = Pass {
    name: "coordination",
    about: "Bulk coordination: mean c and P(n) per frame",
    version: 1,
    tables: &["coordination", "coordination_pn"],
    params: |_| key(&BulkParams::default(), nothing()),
    frames: FrameNeed::Any,
    source: Source::Frames(|f, from, progress| {
        coordination(f, BulkParams::default().margin, from, progress)
    }),
    beds: Beds::Any,
};

/// Surface width and bed height.
pub const SURFACE: Pass = Pass {
    name: "surface",
    about: "Surface width sigma^2 and bed height z0 per frame",
    version: 1,
    tables: &["surface"],
    params: |_| key(&BulkParams::default(), nothing()),
    frames: FrameNeed::Any,
    source: Source::Frames(surface),
    // In a container the squares outside the walls hold no sphere and are
    // left out, as empty squares are in the periodic box.
    beds: Beds::Any,
};

/// Bridges (mutual supports).
pub const BRIDGES: Pass = Pass {
    name: "bridges",
    about: "Bridges (spheres that support each other) per frame",
    version: 1,
    tables: &["bridges", "bridge_sizes"],
    params: |_| key(&BulkParams::default(), nothing()),
    frames: FrameNeed::Any,
    source: Source::Frames(bridges),
    beds: Beds::Any,
};

/// `volume` (bulk phi per frame) and `volume_profile` (phi per layer).
pub(super) fn volume(
    frames: Frames,
    params: &VolumeParams,
    from_cycle: u64,
    progress: &dyn Progress,
) -> Result<PassOutput, PassError> {
    let rows = per_frame("volume", frames, progress, |c, p| {
        let mut pass = VolumeFraction::new(params.margin).with_layer(params.profile_width);
        pass.accumulate(c, p)?;
        Ok::<_, crate::SlabError>((pass.finish()[0], volume_profile(p, params.profile_width)))
    })?;
    let main = Table::new(
        "volume",
        vec![
            (
                "cycle",
                Column::U64(rows.iter().map(|r| r.0.cycle).collect()),
            ),
            (
                "slab_lo",
                Column::F64(rows.iter().map(|r| r.0.slab.lo).collect()),
            ),
            (
                "slab_hi",
                Column::F64(rows.iter().map(|r| r.0.slab.hi).collect()),
            ),
            ("phi", Column::F64(rows.iter().map(|r| r.0.phi).collect())),
            (
                "phi_lower",
                Column::F64(rows.iter().map(|r| r.0.homogeneity.phi_lower).collect()),
            ),
            (
                "phi_upper",
                Column::F64(rows.iter().map(|r| r.0.homogeneity.phi_upper).collect()),
            ),
            (
                "phi_slope",
                Column::F64(rows.iter().map(|r| r.0.homogeneity.slope).collect()),
            ),
        ],
    );
    let (mut cyc, mut lo, mut hi, mut phi) = (vec![], vec![], vec![], vec![]);
    for (v, profile) in &rows {
        for &(z, x) in profile {
            cyc.push(v.cycle);
            lo.push(z);
            hi.push(z + params.profile_width);
            phi.push(x);
        }
    }
    let profile = Table::new(
        "volume_profile",
        vec![
            ("cycle", Column::U64(cyc)),
            ("z_lo", Column::F64(lo)),
            ("z_hi", Column::F64(hi)),
            ("phi", Column::F64(phi)),
        ],
    );
    Ok(PassOutput {
        summary: mean_line("phi", rows.iter().map(|r| (r.0.cycle, r.0.phi)), from_cycle),
        tables: vec![main, profile],
    })
}

/// `coordination` (bulk mean per frame) and `coordination_pn` (P(n)).
pub(super) fn coordination(
    frames: Frames,
    margin: f64,
    from_cycle: u64,
    progress: &dyn Progress,
) -> Result<PassOutput, PassError> {
    let rows = per_frame("coordination", frames, progress, |c, p| {
        let mut pass = Coordination::new(margin);
        pass.accumulate(c, p)?;
        Ok::<_, crate::SlabError>(pass.finish().remove(0))
    })?;
    let main = Table::new(
        "coordination",
        vec![
            ("cycle", Column::U64(rows.iter().map(|r| r.cycle).collect())),
            (
                "slab_lo",
                Column::F64(rows.iter().map(|r| r.slab.lo).collect()),
            ),
            (
                "slab_hi",
                Column::F64(rows.iter().map(|r| r.slab.hi).collect()),
            ),
            (
                "spheres",
                Column::U64(rows.iter().map(|r| r.spheres as u64).collect()),
            ),
            ("mean", Column::F64(rows.iter().map(|r| r.mean).collect())),
        ],
    );
    let (mut cyc, mut n, mut count, mut frac) = (vec![], vec![], vec![], vec![]);
    for r in &rows {
        for (k, &h) in r.histogram.iter().enumerate() {
            if h > 0 {
                cyc.push(r.cycle);
                n.push(k as u32);
                count.push(h as u64);
                frac.push(r.p(k));
            }
        }
    }
    let pn = Table::new(
        "coordination_pn",
        vec![
            ("cycle", Column::U64(cyc)),
            ("n", Column::U32(n)),
            ("count", Column::U64(count)),
            ("fraction", Column::F64(frac)),
        ],
    );
    Ok(PassOutput {
        summary: mean_line("c", rows.iter().map(|r| (r.cycle, r.mean)), from_cycle),
        tables: vec![main, pn],
    })
}

/// `surface`: bed height and surface width per frame.
pub(super) fn surface(
    frames: Frames,
    from_cycle: u64,
    progress: &dyn Progress,
) -> Result<PassOutput, PassError> {
    let rows = per_frame("surface", frames, progress, |c, p| {
        let mut pass = SurfaceWidth::new();
        pass.accumulate(c, p);
        Ok::<_, std::convert::Infallible>(pass.finish().remove(0))
    })?;
    let table = Table::new(
        "surface",
        vec![
            ("cycle", Column::U64(rows.iter().map(|r| r.cycle).collect())),
            ("z0", Column::F64(rows.iter().map(|r| r.z0).collect())),
            (
                "sigma2",
                Column::F64(rows.iter().map(|r| r.sigma2).collect()),
            ),
            (
                "squares",
                Column::U64(rows.iter().map(|r| r.squares as u64).collect()),
            ),
            (
                "empty_squares",
                Column::U64(rows.iter().map(|r| r.empty_squares as u64).collect()),
            ),
        ],
    );
    Ok(PassOutput {
        summary: mean_line(
            "sigma2",
            rows.iter().map(|r| (r.cycle, r.sigma2)),
            from_cycle,
        ),
        tables: vec![table],
    })
}

/// `bridges` (counts per frame) and `bridge_sizes` (their histogram).
pub(super) fn bridges(
    frames: Frames,
    from_cycle: u64,
    progress: &dyn Progress,
) -> Result<PassOutput, PassError> {
    let rows = per_frame("bridges", frames, progress, |c, p| {
        Ok::<_, std::convert::Infallible>(bridges_of(c, p))
    })?;
    let main = Table::new(
        "bridges",
        vec![
            ("cycle", Column::U64(rows.iter().map(|r| r.cycle).collect())),
            (
                "pairs",
                Column::U64(rows.iter().map(|r| r.pairs.len() as u64).collect()),
            ),
            (
                "bridges",
                Column::U64(rows.iter().map(|r| r.sizes.len() as u64).collect()),
            ),
            (
                "spheres",
                Column::U64(
                    rows.iter()
                        .map(|r| r.sizes.iter().sum::<usize>() as u64)
                        .collect(),
                ),
            ),
            (
                "largest",
                Column::U64(
                    rows.iter()
                        .map(|r| r.sizes.first().copied().unwrap_or(0) as u64)
                        .collect(),
                ),
            ),
        ],
    );
    let sizes = Table::new(
        "bridge_sizes",
        size_histograms(rows.iter().map(|r| (r.cycle, r.sizes.clone())), "bridges"),
    );
    Ok(PassOutput {
        summary: mean_line(
            "bridge pairs",
            rows.iter().map(|r| (r.cycle, r.pairs.len() as f64)),
            from_cycle,
        ),
        tables: vec![main, sizes],
    })
}
