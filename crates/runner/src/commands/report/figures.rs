//! The accuracy study's figures: phi, c and the cost against the Monte
//! Carlo's knobs, and what an error bar costs in CPU time three ways.

use super::measure::*;
use crate::commands::plot::figure::{Body, Figure, Series};
use crate::store::{self, Tab};
use anyhow::Result;
use std::collections::BTreeMap;
use std::path::Path;

/// A point of a curve: x, y and y's error.
pub(super) type Xye = (f64, f64, f64);

pub(super) fn figures(rows: &[Row]) -> Vec<Figure> {
    let mut settings: Vec<&Setting> = rows.iter().map(|r| &r.0).collect();
    settings.dedup();
    let mut eps: Vec<&String> = settings.iter().map(|s| &s.0).collect();
    eps.sort();
    eps.dedup();
    let mut out = Vec::new();
    for e in eps {
        for (name, yq, y_label, xq, x_label) in [
            (
                "phi_nmc",
                "phi",
                "steady bulk phi",
                "mc_trials_per_sphere",
                "Monte Carlo trials per sphere per cycle N_MC/N",
            ),
            (
                "c_nmc",
                "c",
                "steady bulk c",
                "mc_trials_per_sphere",
                "Monte Carlo trials per sphere per cycle N_MC/N",
            ),
            (
                "phi_seconds",
                "phi",
                "steady bulk phi",
                "seconds_per_cycle",
                "seconds per cycle (median, one core)",
            ),
            (
                "slope_nmc",
                "phi_slope",
                "bulk slope d phi / dz (per diameter)",
                "mc_trials_per_sphere",
                "Monte Carlo trials per sphere per cycle N_MC/N",
            ),
        ] {
            // A curve per (d, batch), its points over e.
            let mut curves: BTreeMap<(String, String), Vec<Xye>> = BTreeMap::new();
            for s in settings.iter().filter(|s| &s.0 == e && s.1 != "-") {
                if let (Some((x, _)), Some((y, err))) = (value(rows, s, xq), value(rows, s, yq)) {
                    curves
                        .entry((s.1.clone(), s.3.clone()))
                        .or_default()
                        .push((x, y, err));
                }
            }
            let mut series: Vec<Series> = curves
                .into_iter()
                .map(|((d, b), mut p)| {
                    p.sort_by(|a, b| a.0.total_cmp(&b.0));
                    Series::with_errors(
                        format!("d {d}, batch {b}"),
                        p.iter().map(|q| (q.0, q.1)).collect(),
                        p.iter().map(|q| q.2).collect(),
                    )
                })
                .collect();
            if let Some(s) = settings.iter().find(|s| &s.0 == e && s.1 == "-")
                && let Some((y, err)) = value(rows, s, yq)
            {
                // Without Monte Carlo: a guide at its value (no x).
                let xs: Vec<f64> = series
                    .iter()
                    .flat_map(|s| s.points.iter().map(|p| p.0))
                    .collect();
                let (lo, hi) = xs
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
                if lo <= hi {
                    series.push(Series::guide(
                        format!("no Monte Carlo: {y:.4} +/- {err:.4}"),
                        vec![(lo, y), (hi, y)],
                    ));
                }
            }
            out.push(Figure {
                name: format!("accuracy_{name}_eps{e}"),
                title: format!(
                    "accuracy study, eps = {e}: {y_label} against {}",
                    if xq == "seconds_per_cycle" {
                        "time"
                    } else {
                        "N_MC/N"
                    }
                ),
                x_label: x_label.into(),
                y_label: y_label.into(),
                body: Body::Chart {
                    series,
                    log_x: true,
                    marks: Vec::new(),
                },
            });
        }
    }
    out
}

/// A run's steady series: phi per cycle of the window, and the wall seconds
/// of every cycle before the window (the transient) and in it.
pub(super) struct RunSeries {
    phi: Vec<f64>,
    transient_seconds: f64,
    window_seconds: Vec<f64>,
}

pub(super) fn run_series(root: &Path, run_id: &str, first: f64) -> Result<Option<RunSeries>> {
    let dataset = store::DatasetDir(root);
    let cycles = Tab::load(&dataset.point_table("cycles", run_id))?;
    let timings = Tab::load(&dataset.point_table("timings", run_id))?;
    let (Some(c), Some(t)) = (cycles, timings) else {
        return Ok(None);
    };
    let (cc, phi) = (c.num("cycle")?, c.num("phi_bulk")?);
    let (tc, secs) = (t.num("cycle")?, t.num("seconds_total")?);
    let phi = (0..cc.len())
        .filter(|&r| cc[r] >= first && phi[r].is_finite())
        .map(|r| phi[r])
        .collect();
    let transient_seconds = (0..tc.len())
        .filter(|&r| tc[r] < first)
        .map(|r| secs[r])
        .sum();
    let window_seconds = (0..tc.len())
        .filter(|&r| tc[r] >= first)
        .map(|r| secs[r])
        .collect();
    Ok(Some(RunSeries {
        phi,
        transient_seconds,
        window_seconds,
    }))
}

/// The paper's setting (d = e = 0.01, a batch of N) at each eps of the
/// dataset: its runs (one per seed) and the window's first cycle.
pub(super) fn default_runs(root: &Path) -> Result<BTreeMap<String, (Vec<String>, f64)>> {
    let mut out: BTreeMap<String, (Vec<String>, f64)> = BTreeMap::new();
    let Ok(tables) = steady_tables(root) else {
        return Ok(out);
    };
    for t in tables {
        let num = |c: &str| -> Result<f64> { Ok(first(&t, c)?.parse::<f64>().unwrap_or(f64::NAN)) };
        let (d, e, batch, n) = (
            num("param_d")?,
            num("param_e")?,
            num("param_batch")?,
            num("param_n")?,
        );
        let paper = d == 0.01 && e == 0.01 && (batch == n || batch.is_nan());
        if paper && first(&t, "param_monte_carlo")? == "true" {
            let f = t.num("first_cycle")?.first().copied().unwrap_or(f64::NAN);
            let entry = out
                .entry(first(&t, "param_eps")?)
                .or_insert((Vec::new(), f));
            entry.0.push(first(&t, "run_id")?);
        }
    }
    Ok(out)
}

/// The error bar of phi against the CPU seconds spent, three ways, at the
/// paper's setting: more cycles of one run (the block error of the first k
/// cycles of its window, against the transient's seconds and those k
/// cycles'), more seeds (m runs: the runs' mean block error over the root
/// of m, against m whole runs), and a larger box at the same depth (each
/// size's run of the size dataset, whole).
pub(super) fn spending(root: &Path, size: Option<&Path>) -> Result<Vec<Figure>> {
    let mut figs = Vec::new();
    let sizes = match size {
        Some(p) => default_runs(p)?,
        None => BTreeMap::new(),
    };
    for (eps, (runs, first)) in default_runs(root)? {
        let mut series = Vec::new();
        let all: Vec<RunSeries> = runs
            .iter()
            .filter_map(|r| run_series(root, r, first).transpose())
            .collect::<Result<_>>()?;
        if let Some(one) = all.first() {
            let mut pts = Vec::new();
            // Windows of 8, 16, 32, ... cycles, and the whole window.
            let mut lengths: Vec<usize> = (3..)
                .map(|p| 1 << p)
                .take_while(|&k| k < one.phi.len())
                .collect();
            lengths.push(one.phi.len());
            for k in lengths.into_iter().filter(|&k| k >= 2) {
                let err = analysis::block_average(&one.phi[..k]).error;
                let cpu = one.transient_seconds + one.window_seconds.iter().take(k).sum::<f64>();
                pts.push((cpu, err));
            }
            series.push(Series::line("more cycles of one run", pts));
            let whole = |r: &RunSeries| r.transient_seconds + r.window_seconds.iter().sum::<f64>();
            let errs: Vec<f64> = all
                .iter()
                .map(|r| analysis::block_average(&r.phi).error)
                .collect();
            let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
            let per_run = all.iter().map(whole).sum::<f64>() / all.len() as f64;
            let pts = (1..=all.len())
                .map(|m| (m as f64 * per_run, rms / (m as f64).sqrt()))
                .collect();
            series.push(Series::line("more seeds", pts));
        }
        if let Some((runs, first)) = sizes.get(&eps) {
            let mut pts: Vec<(f64, f64)> = runs
                .iter()
                .filter_map(|r| {
                    run_series(size.expect("sizes come from it"), r, *first).transpose()
                })
                .collect::<Result<Vec<_>>>()?
                .iter()
                .map(|r| {
                    (
                        r.transient_seconds + r.window_seconds.iter().sum::<f64>(),
                        analysis::block_average(&r.phi).error,
                    )
                })
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            series.push(Series::line("a larger box at the same depth", pts));
        }
        if series.is_empty() {
            continue;
        }
        figs.push(Figure {
            name: format!("accuracy_error_cpu_eps{eps}"),
            title: format!(
                "accuracy study, eps = {eps}, d = e = 0.01: the error bar of phi against CPU time"
            ),
            x_label: "CPU seconds spent (one core)".into(),
            y_label: "error bar of the steady phi".into(),
            body: Body::Chart {
                series,
                log_x: true,
                marks: Vec::new(),
            },
        });
    }
    Ok(figs)
}
