//! The figures of a bed in a container, from the walls pass's tables over
//! the steady window: phi, and apart the centres' density, against the
//! distance from the nearest wall (the layering against a flat wall).

use super::figure::{Figure, Series};
use crate::store::Tab;
use anyhow::Result;
use std::collections::BTreeMap;
use std::path::Path;

/// The figures of a run in a container (none without the `wall_profile`
/// table); `from` is the steady window's first cycle.
pub(super) fn run_figures(run: &Path, name: &str, from: f64) -> Result<Vec<Figure>> {
    let path = crate::store::RunDir(run).analysis_table("wall_profile");
    let Some(t) = Tab::load(&path)? else {
        return Ok(Vec::new());
    };
    let (cycle, lo, hi, phi, centres) = (
        t.num("cycle")?,
        t.num("s_lo")?,
        t.num("s_hi")?,
        t.num("phi")?,
        t.num("centres")?,
    );
    // Each shell's mean over the steady frames, keyed by its middle (in
    // thousandths, exact for shells of 0.05).
    let mut shells: BTreeMap<i64, (f64, f64, usize)> = BTreeMap::new();
    for k in (0..cycle.len()).filter(|&k| cycle[k] >= from) {
        let mid = (500.0 * (lo[k] + hi[k])).round() as i64;
        let e = shells.entry(mid).or_default();
        e.0 += phi[k];
        e.1 += centres[k];
        e.2 += 1;
    }
    if shells.is_empty() {
        return Ok(Vec::new());
    }
    let series = |f: fn(&(f64, f64, usize)) -> f64| -> Vec<(f64, f64)> {
        shells
            .iter()
            .map(|(&m, v)| (m as f64 / 1000.0, f(v) / v.2 as f64))
            .collect()
    };
    Ok(vec![
        Figure::chart(
            "wall_profile",
            format!("{name}: volume fraction against the distance from the wall (steady window)"),
            "distance from the nearest wall (diameters)",
            "phi in the shell",
            vec![Series::line("", series(|v| v.0))],
        ),
        // Apart: the first layer's centres, all at the contact distance,
        // make a peak some ten times the others.
        Figure::chart(
            "wall_centres",
            format!(
                "{name}: density of centres against the distance from the wall (steady window)"
            ),
            "distance of a centre from the nearest wall (diameters)",
            "centres per unit volume x pi/6",
            vec![Series::line("", series(|v| v.1))],
        ),
    ])
}
