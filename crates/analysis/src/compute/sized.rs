//! The pass of beds with sizes: size segregation and each size class's
//! bulk measures, frame by frame (docs/model.md section 7.9).

use super::common::*;
use crate::pass::{Beds, FrameNeed, Frames, Pass, Source};
use crate::table::{Column, PassOutput, Table};

/// Size segregation: class heights, the index, the intruders' heights.
pub const SEGREGATION: Pass = Pass {
    name: "segregation",
    about: "Size segregation: each size class's mean height, the index, intruder heights",
    version: 1,
    tables: &[
        "segregation",
        "class_heights",
        "intruder_heights",
        "class_bulk",
        "class_pn",
        "class_profile",
    ],
    params: |_| {
        serde_json::json!({
            "classes": format!("distinct diameters, or two at the median beyond {}", crate::segregation::MAX_CLASSES),
            "margin": crate::BULK_MARGIN,
            "layer": crate::volume::LAYER,
        })
    },
    frames: FrameNeed::Any,
    source: Source::Frames(|f, from, progress| segregation(f, from, progress)),
    beds: Beds::WithSizes("a bed of unit spheres has one size class: nothing segregates"),
};

/// `segregation` (the index per frame, with the heights of the smallest and
/// the largest class), `class_heights` (every class's mean height per
/// frame) and `intruder_heights` (the height of each sphere alone in its
/// class).
pub(super) fn segregation(
    frames: Frames,
    from_cycle: u64,
    progress: &dyn Progress,
) -> Result<PassOutput, PassError> {
    let measured = per_frame("segregation", frames, progress, |c, p| {
        // A bed too shallow for a bulk slab still has its classes'
        // heights; it has no class_bulk, class_pn or class_profile rows.
        let classes = crate::segregation::classes_of(p);
        let bulk =
            crate::segregation::class_bulk(p, &classes, crate::BULK_MARGIN, crate::volume::LAYER)
                .unwrap_or_default();
        let heights = crate::segregation::segregation_of(c, p, &classes);
        Ok::<_, std::convert::Infallible>((heights, bulk))
    })?;
    let rows: Vec<&crate::segregation::SegregationFrame> = measured.iter().map(|m| &m.0).collect();
    let first = |r: &&crate::segregation::SegregationFrame| r.classes[0];
    let last = |r: &&crate::segregation::SegregationFrame| r.classes[r.classes.len() - 1];
    let main = Table::new(
        "segregation",
        vec![
            ("cycle", Column::U64(rows.iter().map(|r| r.cycle).collect())),
            ("index", Column::F64(rows.iter().map(|r| r.index).collect())),
            (
                "height_small",
                Column::F64(rows.iter().map(|r| first(r).mean_height).collect()),
            ),
            (
                "height_large",
                Column::F64(rows.iter().map(|r| last(r).mean_height).collect()),
            ),
        ],
    );
    let classes: Vec<(u64, crate::segregation::ClassHeight)> = rows
        .iter()
        .flat_map(|r| r.classes.iter().map(|c| (r.cycle, *c)))
        .collect();
    let class_heights = Table::new(
        "class_heights",
        vec![
            ("cycle", Column::U64(classes.iter().map(|c| c.0).collect())),
            (
                "class",
                Column::U32(classes.iter().map(|c| c.1.class).collect()),
            ),
            (
                "diameter_min",
                Column::F64(classes.iter().map(|c| c.1.diameter_min).collect()),
            ),
            (
                "diameter_max",
                Column::F64(classes.iter().map(|c| c.1.diameter_max).collect()),
            ),
            (
                "count",
                Column::U64(classes.iter().map(|c| c.1.count as u64).collect()),
            ),
            (
                "mean_height",
                Column::F64(classes.iter().map(|c| c.1.mean_height).collect()),
            ),
        ],
    );
    let alone: Vec<(u64, (u32, f64, f64))> = rows
        .iter()
        .flat_map(|r| r.alone.iter().map(|a| (r.cycle, *a)))
        .collect();
    let intruders = Table::new(
        "intruder_heights",
        vec![
            ("cycle", Column::U64(alone.iter().map(|a| a.0).collect())),
            ("id", Column::U32(alone.iter().map(|a| a.1.0).collect())),
            (
                "diameter",
                Column::F64(alone.iter().map(|a| a.1.1).collect()),
            ),
            ("z", Column::F64(alone.iter().map(|a| a.1.2).collect())),
        ],
    );
    Ok(PassOutput {
        summary: mean_line(
            "segregation index",
            rows.iter().map(|r| (r.cycle, r.index)),
            from_cycle,
        ),
        tables: vec![main, class_heights, intruders]
            .into_iter()
            .chain(class_tables(&measured))
            .collect(),
    })
}

/// `class_bulk` (each class's share of the bulk phi and its coordination
/// per frame), `class_pn` (its P(n)) and `class_profile` (its phi per
/// layer).
fn class_tables(
    measured: &[(
        crate::segregation::SegregationFrame,
        Vec<crate::segregation::ClassBulk>,
    )],
) -> Vec<Table> {
    let rows: Vec<(u64, &crate::segregation::ClassBulk)> = measured
        .iter()
        .flat_map(|(f, b)| b.iter().map(move |c| (f.cycle, c)))
        .collect();
    let bulk = Table::new(
        "class_bulk",
        vec![
            ("cycle", Column::U64(rows.iter().map(|r| r.0).collect())),
            (
                "class",
                Column::U32(rows.iter().map(|r| r.1.class).collect()),
            ),
            ("phi", Column::F64(rows.iter().map(|r| r.1.phi).collect())),
            (
                "spheres",
                Column::U64(rows.iter().map(|r| r.1.spheres as u64).collect()),
            ),
            (
                "coordination",
                Column::F64(rows.iter().map(|r| r.1.coordination).collect()),
            ),
        ],
    );
    let pn: Vec<(u64, u32, u32, f64)> = rows
        .iter()
        .flat_map(|(c, b)| {
            b.histogram
                .iter()
                .enumerate()
                .filter(|h| *h.1 > 0)
                .map(move |(n, &k)| (*c, b.class, n as u32, k as f64 / b.spheres.max(1) as f64))
        })
        .collect();
    let pn = Table::new(
        "class_pn",
        vec![
            ("cycle", Column::U64(pn.iter().map(|r| r.0).collect())),
            ("class", Column::U32(pn.iter().map(|r| r.1).collect())),
            ("n", Column::U32(pn.iter().map(|r| r.2).collect())),
            ("fraction", Column::F64(pn.iter().map(|r| r.3).collect())),
        ],
    );
    let w = crate::volume::LAYER;
    let prof: Vec<(u64, u32, f64, f64)> = rows
        .iter()
        .flat_map(|(c, b)| {
            b.profile
                .iter()
                .enumerate()
                .map(move |(k, &phi)| (*c, b.class, k as f64 * w, phi))
        })
        .collect();
    let profile = Table::new(
        "class_profile",
        vec![
            ("cycle", Column::U64(prof.iter().map(|r| r.0).collect())),
            ("class", Column::U32(prof.iter().map(|r| r.1).collect())),
            ("z_lo", Column::F64(prof.iter().map(|r| r.2).collect())),
            ("z_hi", Column::F64(prof.iter().map(|r| r.2 + w).collect())),
            ("phi", Column::F64(prof.iter().map(|r| r.3).collect())),
        ],
    );
    vec![bulk, pn, profile]
}

/// Each size class's motion over one cycle.
pub const CLASS_MOTION: Pass = Pass {
    name: "class_motion",
    about: "Each size class's drift and mean squared displacement over one cycle",
    version: 1,
    tables: &["class_motion"],
    params: |_| serde_json::json!({ "over": "one cycle" }),
    frames: FrameNeed::PairsWithin(|| 1),
    source: Source::Frames(|f, from, _| class_motion(f, from)),
    beds: Beds::WithSizes("a bed of unit spheres has one size class"),
};

/// `class_motion`: per pair of consecutive stored frames, each class's mean
/// vertical displacement and mean squared displacement.
pub(super) fn class_motion(frames: Frames, from_cycle: u64) -> Result<PassOutput, PassError> {
    let mut rows: Vec<(u64, crate::segregation::ClassMotion)> = Vec::new();
    for k in 0..frames.len().saturating_sub(1) {
        if frames[k + 1].0 == frames[k].0 + 1 {
            let cycle = frames[k + 1].0;
            rows.extend(
                crate::segregation::class_motion(&frames[k].1, &frames[k + 1].1)
                    .into_iter()
                    .map(|m| (cycle, m)),
            );
        }
    }
    if rows.is_empty() {
        return Err(PassError::NoCycle(0));
    }
    let largest = rows.iter().map(|r| r.1.class).max().unwrap_or(0);
    let table = Table::new(
        "class_motion",
        vec![
            ("cycle", Column::U64(rows.iter().map(|r| r.0).collect())),
            (
                "class",
                Column::U32(rows.iter().map(|r| r.1.class).collect()),
            ),
            (
                "spheres",
                Column::U64(rows.iter().map(|r| r.1.spheres as u64).collect()),
            ),
            (
                "mean_dz",
                Column::F64(rows.iter().map(|r| r.1.mean_dz).collect()),
            ),
            (
                "mean_dr2",
                Column::F64(rows.iter().map(|r| r.1.mean_dr2).collect()),
            ),
        ],
    );
    Ok(PassOutput {
        summary: mean_line(
            "drift of the largest class (per cycle)",
            rows.iter()
                .filter(|r| r.1.class == largest)
                .map(|r| (r.0, r.1.mean_dz)),
            from_cycle,
        ),
        tables: vec![table],
    })
}
