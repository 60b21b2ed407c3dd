//! The passes that correlate frames or pairs over the steady window: the
//! contact autocorrelation, h(r) and g(z), H(r) and G(z); and the holes,
//! whose tables hold every frame but whose summary reads the window.

use super::common::*;
use crate::contacts::{ContactAutocorrelation, ContactFrame};
use crate::displacement::Displacements;
use crate::holes::slice;
use crate::pairs::Pairs;
use crate::pass::{Beds, FrameNeed, Frames, Pass, Source, key};
use crate::table::{Column, PassOutput, Table};
use crate::{ContactParams, DisplacementParams, HoleParams, Holes, PairParams, SMALLEST_HOLE};

/// The contact autocorrelation z(t).
pub const CONTACTS: Pass = Pass {
    name: "contacts",
    about: "Contact autocorrelation z(t)",
    version: 1,
    tables: &["contacts"],
    params: |from| key(&ContactParams::default(), window_key(from)),
    frames: FrameNeed::PairsWithin(|| ContactParams::default().max_lag as u64),
    source: Source::Frames(|f, from, progress| {
        contacts(f, ContactParams::default(), from, progress)
    }),
    beds: Beds::Any,
};

/// h(r) and g(z).
pub const PAIRS: Pass = Pass {
    name: "pairs",
    about: "Pair distributions h(r) and g(z)",
    version: crate::pairs::VERSION,
    tables: &["pairs"],
    params: |from| key(&PairParams::default(), window_key(from)),
    frames: FrameNeed::Any,
    source: Source::Frames(|f, from, progress| pairs(f, PairParams::default(), from, progress)),
    beds: Beds::Any,
};

/// H(r) and G(z).
pub const DISPLACEMENT: Pass = Pass {
    name: "displacement",
    about: "Displacement correlations H(r) and G(z) over one cycle",
    version: 1,
    tables: &["displacement"],
    params: |from| key(&DisplacementParams::default(), window_key(from)),
    frames: FrameNeed::PairsWithin(|| 1),
    source: Source::Frames(|f, from, _| displacement(f, DisplacementParams::default(), from)),
    beds: Beds::Any,
};

/// Delaunay holes, their clusters and a slice.
pub const HOLES: Pass = Pass {
    name: "holes",
    about: "Delaunay holes, their clusters, and a slice for pictures",
    version: crate::holes::VERSION,
    tables: &["holes", "hole_clusters", "hole_slice"],
    params: |_| {
        key(
            &HoleParams::default(),
            serde_json::json!({ "slice_y": "L/2 of the last frame" }),
        )
    },
    frames: FrameNeed::Any,
    source: Source::Frames(|f, from, progress| holes(f, HoleParams::default(), from, progress)),
    beds: Beds::UnitPeriodic {
        unit: crate::holes::UNIT_ONLY,
        walls: crate::holes::PERIODIC_ONLY,
    },
};
use rayon::prelude::*;

/// `contacts`: z(t) over the window.
pub(super) fn contacts(
    frames: Frames,
    params: ContactParams,
    from_cycle: u64,
    progress: &dyn Progress,
) -> Result<PassOutput, PassError> {
    let cf = per_frame("contacts", window(frames, from_cycle), progress, |c, p| {
        ContactFrame::of(c, p, params.margin)
    })?;
    let mut z = ContactAutocorrelation::new(params);
    for f in cf {
        z.accumulate(f)
            .map_err(|e| PassError::Sequence(e.to_string()))?;
    }
    let z = z.finish();
    let at = |k: usize| z.z.get(k).copied().unwrap_or(f64::NAN);
    let summary = format!(
        "z(1) = {:.4}, z(10) = {:.4}, z(20) = {:.4}",
        at(1),
        at(10),
        at(20)
    );
    let table = Table::new(
        "contacts",
        vec![
            ("lag", Column::U64((0..z.z.len() as u64).collect())),
            ("z", Column::F64(z.z)),
            ("terms", Column::U64(z.terms)),
        ],
    );
    Ok(PassOutput {
        tables: vec![table],
        summary,
    })
}

/// `pairs`: h(r) and g(z) over the window.
pub(super) fn pairs(
    frames: Frames,
    params: PairParams,
    from_cycle: u64,
    progress: &dyn Progress,
) -> Result<PassOutput, PassError> {
    let parts = per_frame("pairs", window(frames, from_cycle), progress, |_, p| {
        let mut pass = Pairs::new(params);
        pass.accumulate(p)?;
        Ok::<_, crate::SlabError>(pass)
    })?;
    let mut it = parts.into_iter();
    let mut total = it.next().ok_or(PassError::NoFrame(from_cycle))?;
    it.for_each(|p| total.merge(p));
    let d = total.finish();
    let (h1, g1) = d.contact_peaks();
    // The contact bin [1 - bin, 1), where contact_peaks reads h(1), g(1).
    let contact = ((1.0 / params.bin).round() as usize).saturating_sub(1);
    let peak: Vec<bool> = (0..d.h.len())
        .chain(0..d.g.len())
        .map(|k| k == contact)
        .collect();
    let mut columns = binned(
        "distribution",
        [("h", &d.r, &d.h), ("g", &d.z, &d.g)],
        params.bin,
    );
    columns.push(("contact_bin", Column::Bool(peak)));
    Ok(PassOutput {
        tables: vec![Table::new("pairs", columns)],
        summary: format!("bin {}: h(1) = {h1:.3}, g(1) = {g1:.3}", params.bin),
    })
}

/// `displacement`: H(r) and G(z) over the cycles of the window whose
/// frames are both stored.
pub(super) fn displacement(
    frames: Frames,
    params: DisplacementParams,
    from_cycle: u64,
) -> Result<PassOutput, PassError> {
    let windows: Vec<usize> = (0..frames.len().saturating_sub(1))
        .filter(|&k| frames[k].0 >= from_cycle && frames[k + 1].0 == frames[k].0 + 1)
        .collect();
    let parts = windows
        .par_iter()
        .map(|&k| {
            let mut pass = Displacements::new(params);
            pass.accumulate(&frames[k].1, &frames[k + 1].1)
                .map_err(|e| PassError::Frame {
                    cycle: frames[k + 1].0,
                    message: e.to_string(),
                })?;
            Ok(pass)
        })
        .collect::<Result<Vec<_>, PassError>>()?;
    let mut it = parts.into_iter();
    let mut total = it.next().ok_or(PassError::NoCycle(from_cycle))?;
    it.for_each(|p| total.merge(p));
    let d = total.finish();
    let summary = match d.first_minimum_of_g() {
        Some((z, g)) => format!(
            "{} cycles; first minimum of G at z = {z:.3}: {g:.4}",
            d.cycles
        ),
        None => format!("{} cycles; G has no minimum", d.cycles),
    };
    let mut columns = binned(
        "correlation",
        [("H", &d.r, &d.h), ("G", &d.z, &d.g)],
        params.bin,
    );
    let pairs: Vec<u64> = d.h_pairs.iter().chain(&d.g_pairs).copied().collect();
    columns.push(("pairs", Column::U64(pairs)));
    Ok(PassOutput {
        tables: vec![Table::new("displacement", columns)],
        summary,
    })
}

/// `holes` (every hole of every frame), `hole_clusters` (their cluster
/// sizes) and `hole_slice` (the plane y = L/2 of the last frame).
pub(super) fn holes(
    frames: Frames,
    params: HoleParams,
    from_cycle: u64,
    progress: &dyn Progress,
) -> Result<PassOutput, PassError> {
    let rows = per_frame("holes", frames, progress, |c, p| {
        let mut pass = Holes::new(params);
        pass.accumulate(c, p)?;
        Ok::<_, crate::holes::HoleError>(pass.finish().remove(0))
    })?;
    let mut t = (
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
    );
    for f in &rows {
        for (k, h) in f.holes.iter().enumerate() {
            t.0.push(f.cycle);
            t.1.push(k as u32);
            t.2.push(h.centre.x);
            t.3.push(h.centre.y);
            t.4.push(h.centre.z);
            t.5.push(h.radius);
            t.6.push(h.tetrahedra);
            t.7.push(h.cluster);
        }
    }
    let smallest = t.5.iter().copied().fold(f64::INFINITY, f64::min);
    let sel: Vec<f64> = rows
        .iter()
        .filter(|f| f.cycle >= from_cycle)
        .flat_map(|f| f.holes.iter().map(|h| h.radius))
        .collect();
    let mean = sel.iter().sum::<f64>() / sel.len().max(1) as f64;
    let tets: usize = rows.iter().map(|f| f.tetrahedra).sum();
    let summary = format!(
        "{tets} tetrahedra; smallest hole radius {smallest:.7} ({:+.1e} from sqrt(6)/4 - 1/2); mean radius {mean:.4} from cycle {from_cycle}",
        smallest - SMALLEST_HOLE,
    );
    let holes = Table::new(
        "holes",
        vec![
            ("cycle", Column::U64(t.0)),
            ("hole", Column::U32(t.1)),
            ("x", Column::F64(t.2)),
            ("y", Column::F64(t.3)),
            ("z", Column::F64(t.4)),
            ("radius", Column::F64(t.5)),
            ("tetrahedra", Column::U32(t.6)),
            ("cluster", Column::U32(t.7)),
        ],
    );
    let clusters = Table::new(
        "hole_clusters",
        size_histograms(
            rows.iter().map(|f| (f.cycle, f.cluster_sizes())),
            "clusters",
        ),
    );
    let (last_cycle, last) = frames.last().ok_or(PassError::NoFrame(0))?;
    let holes_last = &rows.last().ok_or(PassError::NoFrame(0))?.holes;
    let discs = slice(last, holes_last, 0.5 * last.bbox.length());
    let slice = Table::new(
        "hole_slice",
        vec![
            ("cycle", Column::U64(vec![*last_cycle; discs.len()])),
            (
                "kind",
                Column::Str(
                    discs
                        .iter()
                        .map(|d| if d.hole { "hole" } else { "sphere" }.to_string())
                        .collect(),
                ),
            ),
            ("id", Column::U32(discs.iter().map(|d| d.id).collect())),
            ("x", Column::F64(discs.iter().map(|d| d.x).collect())),
            ("z", Column::F64(discs.iter().map(|d| d.z).collect())),
            (
                "radius",
                Column::F64(discs.iter().map(|d| d.radius).collect()),
            ),
        ],
    );
    Ok(PassOutput {
        tables: vec![holes, clusters, slice],
        summary,
    })
}
