//! `powder report compaction RUN|DATASET [--stage NAME]`: Knight's law and
//! the stretched exponential fitted to phi(t) (analysis::compaction), for
//! one run or for each point of a sweep's dataset averaged over its seeds;
//! written to `compaction.parquet` (the fits), `compaction_series.parquet`
//! (the data, the fitted curves and their residuals) and
//! `compaction_decades.parquet` (the slope of phi against ln t decade by
//! decade), with one figure per point. A leaf of `report`.

use crate::commands::plot::figure::{self, Body, Figure, Format, Series};
use crate::store::{self, DatasetDir, RunDir, Tab, batch_of, keys};
use analysis::compaction::{self, Decade, Fit, FitError, Law};
use anyhow::{Context, Result, bail};
use arrow::array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt64Array};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

/// One point's series: a label (the run, or the point's parameters), the
/// cycles t counted from the stage's start, and each seed's phi at them.
struct Point {
    label: String,
    t: Vec<f64>,
    seeds: Vec<Vec<f64>>,
}

/// A point's fits and what goes with them.
struct Fitted {
    point: Point,
    mean: Vec<f64>,
    error: Vec<f64>,
    fits: Vec<(Fit, [f64; 4])>,
    decades: Vec<Decade>,
}

/// Runs the report on `target` (a run folder or a dataset).
pub(super) fn compaction(target: &Path, stage: Option<&str>, from: u64) -> Result<ExitCode> {
    let points = if RunDir(target).is_run() {
        vec![run_point(target, stage, from)?]
    } else if DatasetDir(target).is_dataset() {
        dataset_points(target, stage, from)?
    } else {
        bail!(
            "{}: neither a run folder (no manifest.json) nor a sweep's dataset (no points.parquet)",
            target.display()
        );
    };
    let mut done = Vec::new();
    for point in points {
        if point.t.is_empty() {
            bail!(
                "{}: {}: no cycle of the stage has a bulk phi (a bed too shallow for a bulk slab has none)",
                target.display(),
                point.label
            );
        }
        let n = point.seeds.len() as f64;
        let mean: Vec<f64> = (0..point.t.len())
            .map(|i| point.seeds.iter().map(|s| s[i]).sum::<f64>() / n)
            .collect();
        let error: Vec<f64> = (0..point.t.len())
            .map(|i| {
                if point.seeds.len() < 2 {
                    return f64::NAN;
                }
                let v = point
                    .seeds
                    .iter()
                    .map(|s| (s[i] - mean[i]).powi(2))
                    .sum::<f64>()
                    / (n - 1.0);
                (v / n).sqrt()
            })
            .collect();
        let sigma = (point.seeds.len() >= 2).then_some(error.as_slice());
        let mut fits = Vec::new();
        for law in Law::ALL {
            match compaction::fit(law, &point.t, &mean, sigma) {
                Ok(f) => {
                    let b = compaction::bootstrap(&f, &point.t, &point.seeds);
                    fits.push((f, b));
                }
                // One law that cannot be fitted leaves the other's fit.
                Err(e @ FitError::NoConvergence { .. }) => {
                    eprintln!("warning: {}: {}: {e}", target.display(), point.label);
                }
                Err(e) => bail!("{}: {}: {e}", target.display(), point.label),
            }
        }
        let decades = compaction::decade_slopes(&point.t, &mean);
        done.push(Fitted {
            point,
            mean,
            error,
            fits,
            decades,
        });
    }
    write(target, &done)?;
    let figs = figures(&done);
    let dir = target.join("figures");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for f in &figs {
        for format in [Format::Svg, Format::Png] {
            let path = dir.join(format!("{}.{}", f.name, format.extension()));
            store::write_bytes(&path, &figure::render(f, format)?, false)?;
        }
    }
    print(&done);
    println!(
        "{} point(s): fits in {}, series in {}, decades in {}; {} figure(s) in {}",
        done.len(),
        target.join("compaction.parquet").display(),
        target.join("compaction_series.parquet").display(),
        target.join("compaction_decades.parquet").display(),
        figs.len(),
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The cycles of one stage of a run's per-cycle table, as (t, phi): t the
/// cycles of the stage done (0 for the first stage's initial bed, cycle 0
/// of the run), from `from` on; cycles without a bulk phi are left out.
/// The stages are named as in the run's manifest (`run`); a run of several
/// stages needs the stage named.
fn stage_series(
    cycles: &Tab,
    path: &Path,
    run: &Path,
    stage: Option<&str>,
    from: u64,
) -> Result<BTreeMap<u64, f64>> {
    let names: Vec<String> = match crate::commands::run::read_manifest(run)? {
        Some(m) => m.scene.stages.iter().map(|s| s.name.clone()).collect(),
        None => bail!("{}: no manifest.json: not a run folder", run.display()),
    };
    let (c, s, phi) = (
        cycles.num("cycle")?,
        cycles.num("stage")?,
        cycles.num("phi_bulk")?,
    );
    let chosen = match stage {
        Some(want) => names.iter().position(|n| n == want).with_context(|| {
            format!(
                "{}: no stage `{want}` (the run's stages: {})",
                run.display(),
                join(&names)
            )
        })?,
        None if names.len() == 1 => 0,
        None => bail!(
            "{}: the run has {} stages ({}): choose the one to fit with --stage",
            run.display(),
            names.len(),
            join(&names)
        ),
    } as f64;
    let rows: Vec<usize> = (0..c.len()).filter(|&r| s[r] == chosen).collect();
    let Some(first) = rows.iter().map(|&r| c[r]).reduce(f64::min) else {
        bail!(
            "{}: no cycle of stage `{}` yet",
            path.display(),
            names[chosen as usize]
        );
    };
    // A later stage's first cycle is its t = 1; the first stage starts
    // from the initial bed, cycle 0.
    let before = if first > 0.0 { first - 1.0 } else { 0.0 };
    Ok(rows
        .into_iter()
        .map(|r| ((c[r] - before) as u64, phi[r]))
        .filter(|&(t, phi)| t >= from && phi.is_finite())
        .collect())
}

fn join(names: &[String]) -> String {
    let shown: Vec<&str> = names.iter().take(6).map(|n| n.as_str()).collect();
    let more = if names.len() > 6 { ", ..." } else { "" };
    format!("{}{more}", shown.join(", "))
}

fn run_point(run: &Path, stage: Option<&str>, from: u64) -> Result<Point> {
    let path = RunDir(run).run_table("cycles");
    let cycles = Tab::load(&path)?.with_context(|| {
        format!(
            "{}: no cycles.parquet: the run has not started",
            run.display()
        )
    })?;
    let series = stage_series(&cycles, &path, run, stage, from)?;
    Ok(Point {
        label: run
            .file_name()
            .map_or("run".into(), |n| n.to_string_lossy().into_owned()),
        t: series.keys().map(|&t| t as f64).collect(),
        seeds: vec![series.values().copied().collect()],
    })
}

/// Each point of a dataset (its parameters but the seed), with the
/// complete runs' series at the cycles all of them have.
fn dataset_points(root: &Path, stage: Option<&str>, from: u64) -> Result<Vec<Point>> {
    let points_path = DatasetDir(root).points();
    let points = Tab::load(&points_path)?
        .with_context(|| format!("{}: no points.parquet yet", root.display()))?;
    let params: Vec<String> = points
        .columns()
        .into_iter()
        .filter(|c| c.starts_with("param_") && c != "param_seed")
        .collect();
    let columns: Vec<Vec<String>> = params
        .iter()
        .map(|c| points.display(c))
        .collect::<Result<_>>()?;
    let (run_ids, status) = (points.text("run_id")?, points.text("status")?);
    // A point is named by the parameters the sweep varies (but the seed);
    // a sweep over seeds alone has one point, named after the dataset.
    let varied: Vec<usize> = (0..params.len())
        .filter(|&k| columns[k].iter().any(|v| v != &columns[k][0]))
        .collect();
    let whole = root
        .file_name()
        .map_or("dataset".into(), |n| n.to_string_lossy().into_owned());
    let mut groups: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for r in 0..run_ids.len() {
        if status[r] != "complete" {
            continue;
        }
        let label = if varied.is_empty() {
            whole.clone()
        } else {
            varied
                .iter()
                .map(|&k| format!("{}={}", &params[k]["param_".len()..], columns[k][r]))
                .collect::<Vec<_>>()
                .join(" ")
        };
        groups.entry(label).or_default().push(run_ids[r].clone());
    }
    if groups.is_empty() {
        bail!("{}: no complete run to fit", points_path.display());
    }
    let mut out = Vec::new();
    for (label, runs) in groups {
        let mut all: Vec<BTreeMap<u64, f64>> = Vec::new();
        for id in &runs {
            let path: PathBuf = DatasetDir(root).point_table("cycles", id);
            let cycles = Tab::load(&path)?
                .with_context(|| format!("{}: missing: rerun the sweep", path.display()))?;
            all.push(stage_series(
                &cycles,
                &path,
                &DatasetDir(root).run(id),
                stage,
                from,
            )?);
        }
        let t: Vec<u64> = all[0]
            .keys()
            .copied()
            .filter(|t| all.iter().all(|s| s.contains_key(t)))
            .collect();
        out.push(Point {
            label,
            t: t.iter().map(|&t| t as f64).collect(),
            seeds: all
                .iter()
                .map(|s| t.iter().map(|k| s[k]).collect())
                .collect(),
        });
    }
    Ok(out)
}

fn write(target: &Path, done: &[Fitted]) -> Result<()> {
    let md = |kind: &str| {
        vec![
            (
                keys::SCHEMA_VERSION.to_string(),
                store::SCHEMA_VERSION.to_string(),
            ),
            (keys::KIND.to_string(), format!("report:{kind}")),
            (keys::PROGRAM.to_string(), store::program()),
        ]
    };
    let text =
        |v: Vec<&str>| -> ArrayRef { Arc::new(v.into_iter().map(Some).collect::<StringArray>()) };
    let num = |v: Vec<f64>| -> ArrayRef { Arc::new(Float64Array::from(v)) };
    let count = |v: Vec<u64>| -> ArrayRef { Arc::new(UInt64Array::from(v)) };

    // The fits: one row per point, law and parameter.
    let mut rows: Vec<(&Fitted, &Fit, usize, f64, bool)> = Vec::new();
    for d in done {
        let best = d.fits.iter().map(|f| f.0.aic).fold(f64::INFINITY, f64::min);
        for (f, b) in &d.fits {
            for (k, boot) in b.iter().enumerate() {
                rows.push((d, f, k, *boot, f.aic == best));
            }
        }
    }
    let batch = batch_of(
        vec![
            (
                "point",
                text(rows.iter().map(|r| r.0.point.label.as_str()).collect()),
            ),
            ("law", text(rows.iter().map(|r| r.1.law.name()).collect())),
            (
                "parameter",
                text(rows.iter().map(|r| r.1.law.parameters()[r.2]).collect()),
            ),
            ("value", num(rows.iter().map(|r| r.1.params[r.2]).collect())),
            ("error", num(rows.iter().map(|r| r.1.errors[r.2]).collect())),
            ("bootstrap_error", num(rows.iter().map(|r| r.3).collect())),
            (
                "seeds",
                count(rows.iter().map(|r| r.0.point.seeds.len() as u64).collect()),
            ),
            (
                "points",
                count(rows.iter().map(|r| r.1.points as u64).collect()),
            ),
            (
                "t_first",
                num(rows.iter().map(|r| r.0.point.t[0]).collect()),
            ),
            (
                "t_last",
                num(rows
                    .iter()
                    .map(|r| *r.0.point.t.last().expect("fitted"))
                    .collect()),
            ),
            ("rms", num(rows.iter().map(|r| r.1.rms).collect())),
            ("r2", num(rows.iter().map(|r| r.1.r2).collect())),
            ("aic", num(rows.iter().map(|r| r.1.aic).collect())),
            (
                "chi2_reduced",
                num(rows.iter().map(|r| r.1.chi2_reduced).collect()),
            ),
            (
                "better",
                Arc::new(rows.iter().map(|r| Some(r.4)).collect::<BooleanArray>()),
            ),
        ],
        &[],
    );
    store::write_table_atomic(
        &target.join("compaction.parquet"),
        batch.schema(),
        &[batch],
        &md("compaction"),
    )?;

    // The series: one row per point and cycle.
    let (mut point, mut t_col, mut phi, mut phi_error) = (vec![], vec![], vec![], vec![]);
    let mut curve: [Vec<f64>; 2] = Default::default();
    for d in done {
        for (i, &t) in d.point.t.iter().enumerate() {
            point.push(d.point.label.as_str());
            t_col.push(t);
            phi.push(d.mean[i]);
            phi_error.push(d.error[i]);
            for (k, law) in Law::ALL.iter().enumerate() {
                let f = d.fits.iter().find(|f| f.0.law == *law);
                curve[k].push(f.map_or(f64::NAN, |f| f.0.value(t)));
            }
        }
    }
    let resid = |fit: &[f64]| {
        fit.iter()
            .zip(&phi)
            .map(|(f, y)| y - f)
            .collect::<Vec<f64>>()
    };
    let (rk, rs) = (resid(&curve[0]), resid(&curve[1]));
    let [knight, stretched] = curve;
    let batch = batch_of(
        vec![
            ("point", text(point)),
            ("t", num(t_col)),
            ("phi", num(phi)),
            ("phi_error", num(phi_error)),
            ("knight", num(knight)),
            ("stretched_exponential", num(stretched)),
            ("residual_knight", num(rk)),
            ("residual_stretched_exponential", num(rs)),
        ],
        &[],
    );
    store::write_table_atomic(
        &target.join("compaction_series.parquet"),
        batch.schema(),
        &[batch],
        &md("compaction_series"),
    )?;

    // The decades: one row per point and decade.
    let dec: Vec<(&str, &Decade)> = done
        .iter()
        .flat_map(|d| d.decades.iter().map(|x| (d.point.label.as_str(), x)))
        .collect();
    let batch = batch_of(
        vec![
            ("point", text(dec.iter().map(|d| d.0).collect())),
            ("t_first", num(dec.iter().map(|d| d.1.first).collect())),
            ("t_last", num(dec.iter().map(|d| d.1.last).collect())),
            ("slope", num(dec.iter().map(|d| d.1.slope).collect())),
            ("error", num(dec.iter().map(|d| d.1.error).collect())),
        ],
        &[],
    );
    store::write_table_atomic(
        &target.join("compaction_decades.parquet"),
        batch.schema(),
        &[batch],
        &md("compaction_decades"),
    )
}

/// Per point: the data, averaged in bins evenly spaced in ln t (the fits
/// use every cycle; single cycles of phi scatter by its fluctuation, which
/// would hide the trend), with their errors over seeds when there are
/// several, and both fitted laws, against log t.
fn figures(done: &[Fitted]) -> Vec<Figure> {
    const BINS: f64 = 60.0;
    done.iter()
        .enumerate()
        .map(|(k, d)| {
            let t = &d.point.t;
            let (lo, hi) = (t[0].max(1.0).ln(), t[t.len() - 1].ln().max(1e-9));
            let mut bins: BTreeMap<i64, (f64, f64, f64, f64)> = BTreeMap::new();
            for i in (0..t.len()).filter(|&i| t[i] >= 1.0) {
                let slot = ((t[i].ln() - lo) / (hi - lo).max(1e-9) * BINS) as i64;
                let b = bins.entry(slot).or_default();
                *b = (
                    b.0 + t[i].ln(),
                    b.1 + d.mean[i],
                    b.2 + d.error[i].powi(2),
                    b.3 + 1.0,
                );
            }
            let points: Vec<(f64, f64)> = bins
                .values()
                .map(|b| ((b.0 / b.3).exp(), b.1 / b.3))
                .collect();
            let mut data = if d.point.seeds.len() >= 2 {
                Series::with_errors(
                    format!(
                        "phi, mean of {} seeds (binned in ln t)",
                        d.point.seeds.len()
                    ),
                    points.clone(),
                    bins.values().map(|b| b.2.sqrt() / b.3).collect(),
                )
            } else {
                Series::line("phi (binned in ln t)", points.clone())
            };
            data.joined = false;
            let mut series = vec![data];
            for (f, _) in &d.fits {
                series.push(Series::guide(
                    format!("{} (rms {:.1e})", f.law.name(), f.rms),
                    points.iter().map(|&(x, _)| (x, f.value(x))).collect(),
                ));
            }
            Figure {
                name: if done.len() == 1 {
                    "compaction".into()
                } else {
                    format!("compaction_{k:02}")
                },
                title: format!(
                    "{}: bulk phi against cycles, and the fitted laws",
                    d.point.label
                ),
                x_label: "cycle t of the stage".into(),
                y_label: "bulk phi".into(),
                body: Body::Chart {
                    series,
                    log_x: true,
                    marks: Vec::new(),
                },
            }
        })
        .collect()
}

fn print(done: &[Fitted]) {
    for d in done {
        println!(
            "{}: {} seed(s), cycles {}..{}",
            d.point.label,
            d.point.seeds.len(),
            d.point.t[0],
            d.point.t[d.point.t.len() - 1]
        );
        for (f, b) in &d.fits {
            let params: Vec<String> = (0..4)
                .map(|k| {
                    let boot = if b[k].is_nan() {
                        String::new()
                    } else {
                        format!(" (bootstrap {})", sig(b[k]))
                    };
                    // An error as large as the value: the data do not
                    // determine the parameter (a law fitted where it
                    // degenerates, e.g. Knight's B and tau both running off
                    // when phi(t) is not logarithmic).
                    let loose = if f.errors[k].is_nan() || f.errors[k] >= f.params[k].abs() {
                        " [not determined]"
                    } else {
                        ""
                    };
                    format!(
                        "{} = {} +/- {}{boot}{loose}",
                        f.law.parameters()[k],
                        sig(f.params[k]),
                        sig(f.errors[k]),
                    )
                })
                .collect();
            println!(
                "  {:<22}{} rms {:.2e}  AIC {:.1}  chi2/dof {}  {}",
                f.law.name(),
                if f.converged {
                    ""
                } else {
                    " (did not converge: the lowest point reached)"
                },
                f.rms,
                f.aic,
                sig(f.chi2_reduced),
                params.join(", ")
            );
        }
        for x in &d.decades {
            println!(
                "  dphi/dln t over cycles {}-{}: {:.5} +/- {:.5}",
                x.first, x.last, x.slope, x.error
            );
        }
    }
}

/// A number with four significant digits (in exponent form when far from
/// 1), so that a phi and a tau of thousands both read well.
fn sig(x: f64) -> String {
    if !x.is_finite() {
        return "-".into();
    }
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{x:.3e}")
    } else {
        let digits = (3 - a.log10().floor().max(-4.0) as i64).clamp(0, 7) as usize;
        format!("{x:.digits$}")
    }
}
