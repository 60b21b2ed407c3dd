//! The figure of a run whose stages step through intensities (an eps
//! schedule, docs/scenes.md): each step's steady bulk phi against its eps,
//! the steps of a ramp's way up and of its way down apart, and, with
//! `powder plot --beside DATASET`, a sweep's steady phi(eps) beside them
//! (the curve `sweep_figures::steady_phi_against_eps` reads).

use super::figure::{Body, Figure, Series};
use crate::store::Tab;
use anyhow::Result;
use std::path::Path;

/// The figure of a run of several stages at more than one intensity (none
/// otherwise): per stage, the mean of phi over its steady window (the
/// cycles after its transient, `analysis::steady::stage_windows`).
pub(super) fn run_figures(
    run: &Path,
    name: &str,
    cycles: &Tab,
    beside: Option<Series>,
) -> Result<Vec<Figure>> {
    let Some(m) = crate::commands::run::read_manifest(run)? else {
        return Ok(Vec::new());
    };
    let stages = &m.scene.stages;
    let distinct = stages.iter().any(|s| s.eps != stages[0].eps);
    if stages.len() < 2 || !distinct {
        return Ok(Vec::new());
    }
    let (cycle, phi) = (cycles.num("cycle")?, cycles.num("phi_bulk")?);
    let lengths: Vec<u64> = stages.iter().map(|s| s.cycles).collect();
    let windows = analysis::steady::stage_windows(&lengths);
    let (mut up, mut down, mut other) = (Vec::new(), Vec::new(), Vec::new());
    for (stage, window) in stages.iter().zip(&windows) {
        let values: Vec<f64> = cycle
            .iter()
            .zip(&phi)
            .filter(|(c, p)| window.contains(&(**c as u64)) && p.is_finite())
            .map(|(_, p)| *p)
            .collect();
        if values.is_empty() {
            continue;
        }
        let point = (stage.eps, values.iter().sum::<f64>() / values.len() as f64);
        if stage.name.contains(".up") {
            up.push(point);
        } else if stage.name.contains(".down") {
            down.push(point);
        } else {
            other.push(point);
        }
    }
    let mut series = Vec::new();
    for (label, points) in [("way up", up), ("way down", down), ("steps", other)] {
        if !points.is_empty() {
            series.push(Series::line(label, points));
        }
    }
    series.extend(beside);
    // Steps over a decade or more (a log-spaced ramp) read best on a log
    // axis.
    let (lo, hi) = stages.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), s| {
        (lo.min(s.eps), hi.max(s.eps))
    });
    let mut fig = Figure::chart(
        "phi_eps_steps",
        format!("{name}: steady bulk phi of each step against its eps"),
        "intensity of vibration eps (diameters)",
        "phi (mean over the step's steady window)",
        series,
    );
    if let Body::Chart { log_x, .. } = &mut fig.body {
        *log_x = hi >= 10.0 * lo;
    }
    Ok(vec![fig])
}
