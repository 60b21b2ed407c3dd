//! `powder report accuracy DATASET [--no-mc DATASET]`: the accuracy study
//! (issue "what accuracy costs in time") as a pass over a sweep's dataset:
//! per setting of the Monte Carlo (eps, d, e, batch), the steady phi, c,
//! P(n), mutual-support pairs and bulk slope over the seeds, what the
//! consolidation cost (N_MC/N) and the seconds per cycle by phase, and a
//! check that the transient is over; written to `accuracy.parquet` with
//! its figures. It reads only stored tables.

use crate::commands::plot::figure::{self, Body, Figure, Format, Series};
use crate::store::Tab;
use crate::store::{self, batch_of, keys};
use anyhow::{Result, bail};
use arrow::array::{ArrayRef, Float64Array, StringArray, UInt64Array};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

/// Arguments of `powder report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The report.
    #[command(subcommand)]
    pub report: Report,
}

/// The reports.
#[derive(Debug, clap::Subcommand)]
pub enum Report {
    /// The accuracy study over a sweep of the Monte Carlo's knobs
    /// (pipelines/sweeps/accuracy.toml): accuracy.parquet and its figures in
    /// the dataset's root.
    Accuracy {
        /// The sweep's dataset (e.g. data/sweeps/accuracy).
        dataset: PathBuf,
        /// The dataset of the same scenes without Monte Carlo
        /// (pipelines/sweeps/accuracy-nomc.toml), for the reference row.
        #[arg(long)]
        no_mc: Option<PathBuf>,
        /// The dataset of larger boxes at the same depth
        /// (pipelines/sweeps/accuracy-size.toml), for the error bar of phi
        /// against CPU time spent on a larger L.
        #[arg(long)]
        size: Option<PathBuf>,
        /// More datasets of the same study whose settings join the table
        /// (e.g. pipelines/sweeps/accuracy-extend.toml's); repeatable.
        #[arg(long)]
        also: Vec<PathBuf>,
    },
}

/// Runs `powder report`.
pub fn run(args: &Args) -> Result<ExitCode> {
    match &args.report {
        Report::Accuracy {
            dataset,
            no_mc,
            size,
            also,
        } => {
            let extra: Vec<&Path> = no_mc.iter().chain(also).map(PathBuf::as_path).collect();
            accuracy(dataset, &extra, size.as_deref())
        }
    }
}

/// The quantities of the steady summary the study keeps.
const STEADY: [&str; 12] = [
    "phi",
    "c",
    "bridge_pairs",
    "phi_slope",
    "phi_lower",
    "phi_upper",
    "P(3)",
    "P(4)",
    "P(5)",
    "P(6)",
    "P(7)",
    "P(8)",
];

/// One run's measurements: quantity -> (value, error).
type Measures = BTreeMap<String, (f64, f64)>;

/// A setting of the study: eps, d, e, batch, as the dataset's parameter
/// columns print them (`-` for the point without Monte Carlo).
type Setting = (String, String, String, String);

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// The per-run steady tables of a dataset (`tables/steady/<run>.parquet`,
/// each with its point's `param_` columns): one per complete, analyzed
/// run. Read instead of `summary.parquet` so that a sweep still running (or
/// killed) can be reported on as far as it has come.
fn steady_tables(root: &Path) -> Result<Vec<Tab>> {
    let dir = root.join("tables/steady");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        bail!(
            "{}: no tables/steady: not a sweep's dataset, or no point has finished",
            root.display()
        );
    };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    paths.sort();
    let mut out = Vec::new();
    for p in paths {
        if let Some(t) = Tab::load(&p)? {
            out.push(t);
        }
    }
    Ok(out)
}

/// The first value of a column of a one-run table, as text.
fn first(t: &Tab, col: &str) -> Result<String> {
    Ok(t.display(col)?.into_iter().next().unwrap_or_default())
}

/// The measurements of every complete run of a dataset, by setting.
fn measure(root: &Path) -> Result<BTreeMap<Setting, Vec<Measures>>> {
    let mut out: BTreeMap<Setting, Vec<Measures>> = BTreeMap::new();
    for steady in steady_tables(root)? {
        let run_id = first(&steady, "run_id")?;
        let (sq, sm, se) = (
            steady.text("quantity")?,
            steady.num("mean")?,
            steady.num("error")?,
        );
        let (sf, sl) = (steady.num("first_cycle")?, steady.num("last_cycle")?);
        let mut m = Measures::new();
        let mut window = (f64::NAN, f64::NAN);
        for r in 0..sq.len() {
            if STEADY.contains(&sq[r].as_str()) {
                m.insert(sq[r].clone(), (sm[r], se[r]));
                window = (sf[r], sl[r]);
            }
        }
        let in_window = |c: f64| c >= window.0 && c <= window.1;
        // The consolidation's length and the transient check, from the
        // run's per-cycle table.
        let cycles_path = store::DatasetDir(root).point_table("cycles", &run_id);
        if let Some(t) = Tab::load(&cycles_path)? {
            let (c, phi, nmc) = (
                t.num("cycle")?,
                t.num("phi_bulk")?,
                t.num("mc_trials_per_sphere")?,
            );
            let sel: Vec<usize> = (0..c.len()).filter(|&r| in_window(c[r])).collect();
            let vals: Vec<f64> = sel
                .iter()
                .map(|&r| nmc[r])
                .filter(|x| x.is_finite())
                .collect();
            if !vals.is_empty() {
                let b = analysis::block_average(&vals);
                m.insert("mc_trials_per_sphere".into(), (b.mean, b.error));
            }
            // The transient is over if phi's mean over the window's second
            // half is its mean over the first half, within their errors.
            let phis: Vec<f64> = sel
                .iter()
                .map(|&r| phi[r])
                .filter(|x| x.is_finite())
                .collect();
            let (a, b) = phis.split_at(phis.len() / 2);
            if a.len() >= 2 && b.len() >= 2 {
                let (a, b) = (analysis::block_average(a), analysis::block_average(b));
                m.insert(
                    "phi_drift".into(),
                    (b.mean - a.mean, a.error.hypot(b.error)),
                );
            }
        }
        let timings_path = store::DatasetDir(root).point_table("timings", &run_id);
        if let Some(t) = Tab::load(&timings_path)? {
            let c = t.num("cycle")?;
            for (col, name) in [
                ("seconds_total", "seconds_per_cycle"),
                ("seconds_dilation", "seconds_per_cycle_dilation"),
                ("seconds_consolidation", "seconds_per_cycle_consolidation"),
                ("seconds_stabilization", "seconds_per_cycle_stabilization"),
            ] {
                let v = t.num(col)?;
                let mut sel: Vec<f64> = (0..c.len())
                    .filter(|&r| in_window(c[r]) && v[r].is_finite())
                    .map(|r| v[r])
                    .collect();
                m.insert(name.into(), (median(&mut sel), 0.0));
            }
        }
        // Without Monte Carlo, d, e and batch mean nothing.
        let eps = first(&steady, "param_eps")?;
        let key = if first(&steady, "param_monte_carlo")? == "false" {
            (eps, "-".into(), "-".into(), "-".into())
        } else {
            (
                eps,
                first(&steady, "param_d")?,
                first(&steady, "param_e")?,
                first(&steady, "param_batch")?,
            )
        };
        out.entry(key).or_default().push(m);
    }
    Ok(out)
}

/// The mean over seeds of a quantity, its error
/// ([`analysis::mean_over_seeds`]) and the number of seeds.
fn over_seeds(runs: &[Measures], q: &str) -> Option<(f64, f64, usize)> {
    let v: Vec<(f64, f64)> = runs.iter().filter_map(|m| m.get(q).copied()).collect();
    analysis::mean_over_seeds(&v).map(|m| (m.mean, m.error, m.count))
}

/// The study's rows: (setting, quantity, mean, error, seeds).
type Row = (Setting, String, f64, f64, usize);

fn accuracy(root: &Path, extra: &[&Path], size: Option<&Path>) -> Result<ExitCode> {
    let mut settings = measure(root)?;
    for p in extra {
        // Runs of a setting found in two datasets are pooled.
        for (k, runs) in measure(p)? {
            settings.entry(k).or_default().extend(runs);
        }
    }
    let mut rows: Vec<Row> = Vec::new();
    for (s, runs) in &settings {
        let mut names: Vec<&String> = runs.iter().flat_map(|m| m.keys()).collect();
        names.sort();
        names.dedup();
        for q in names {
            if let Some((m, e, k)) = over_seeds(runs, q) {
                rows.push((s.clone(), q.clone(), m, e, k));
            }
        }
    }
    write_table(root, &rows)?;
    let mut figs = figures(&rows);
    figs.extend(spending(root, size)?);
    for f in &figs {
        for format in [Format::Svg, Format::Png] {
            let bytes = figure::render(f, format)?;
            let dir = store::DatasetDir(root).figures();
            let path = dir.join(format!("{}.{}", f.name, format.extension()));
            std::fs::create_dir_all(&dir)?;
            store::write_bytes(&path, &bytes, false)?;
        }
    }
    print_table(&rows);
    println!(
        "{} settings, {} rows in {}; {} figures (SVG and PNG) in {}",
        settings.len(),
        rows.len(),
        store::DatasetDir(root).report("accuracy").display(),
        figs.len(),
        store::DatasetDir(root).figures().display()
    );
    Ok(ExitCode::SUCCESS)
}

fn write_table(root: &Path, rows: &[Row]) -> Result<()> {
    let num = |s: &str| s.parse::<f64>().ok();
    let f = |g: &dyn Fn(&Row) -> Option<f64>| -> ArrayRef {
        Arc::new(rows.iter().map(g).collect::<Float64Array>())
    };
    let batch = batch_of(
        vec![
            ("eps", f(&|r| num(&r.0.0))),
            ("d", f(&|r| num(&r.0.1))),
            ("e", f(&|r| num(&r.0.2))),
            ("batch", f(&|r| num(&r.0.3))),
            (
                "quantity",
                Arc::new(
                    rows.iter()
                        .map(|r| Some(r.1.as_str()))
                        .collect::<StringArray>(),
                ),
            ),
            ("mean", f(&|r| Some(r.2))),
            ("error", f(&|r| Some(r.3))),
            (
                "seeds",
                Arc::new(
                    rows.iter()
                        .map(|r| Some(r.4 as u64))
                        .collect::<UInt64Array>(),
                ),
            ),
        ],
        &["d", "e", "batch"],
    );
    let md = vec![
        (
            keys::SCHEMA_VERSION.to_string(),
            store::SCHEMA_VERSION.to_string(),
        ),
        (keys::KIND.to_string(), "report:accuracy".to_string()),
        (keys::PROGRAM.to_string(), store::program()),
    ];
    store::write_table_atomic(
        &store::DatasetDir(root).report("accuracy"),
        batch.schema(),
        &[batch],
        &md,
    )
}

/// The value of a quantity at a setting.
fn value(rows: &[Row], s: &Setting, q: &str) -> Option<(f64, f64)> {
    rows.iter()
        .find(|r| &r.0 == s && r.1 == q)
        .map(|r| (r.2, r.3))
}

/// A point of a curve: x, y and y's error.
type Xye = (f64, f64, f64);

fn figures(rows: &[Row]) -> Vec<Figure> {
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

fn print_table(rows: &[Row]) {
    let mut settings: Vec<&Setting> = rows.iter().map(|r| &r.0).collect();
    settings.dedup();
    println!(
        "{:>5} {:>6} {:>6} {:>6} {:>16} {:>14} {:>10} {:>16} {:>9} {:>18}",
        "eps", "d", "e", "batch", "phi", "c", "N_MC/N", "s/cycle (MC)", "seeds", "drift of phi"
    );
    for s in settings {
        let v = |q: &str| value(rows, s, q);
        let pm = |x: Option<(f64, f64)>, p: usize| {
            x.map_or("-".into(), |(m, e)| format!("{m:.p$} +/- {e:.p$}"))
        };
        let seeds = rows.iter().find(|r| &r.0 == s).map_or(0, |r| r.4);
        println!(
            "{:>5} {:>6} {:>6} {:>6} {:>16} {:>14} {:>10} {:>16} {:>9} {:>18}",
            s.0,
            s.1,
            s.2,
            s.3,
            pm(v("phi"), 4),
            pm(v("c"), 3),
            v("mc_trials_per_sphere").map_or("-".into(), |x| format!("{:.0}", x.0)),
            format!(
                "{} ({})",
                v("seconds_per_cycle").map_or("-".into(), |x| format!("{:.3}", x.0)),
                v("seconds_per_cycle_consolidation")
                    .filter(|x| x.0.is_finite())
                    .map_or("-".into(), |x| format!("{:.3}", x.0))
            ),
            seeds,
            pm(v("phi_drift"), 4)
        );
    }
}

/// A run's steady series: phi per cycle of the window, and the wall seconds
/// of every cycle before the window (the transient) and in it.
struct RunSeries {
    phi: Vec<f64>,
    transient_seconds: f64,
    window_seconds: Vec<f64>,
}

fn run_series(root: &Path, run_id: &str, first: f64) -> Result<Option<RunSeries>> {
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
fn default_runs(root: &Path) -> Result<BTreeMap<String, (Vec<String>, f64)>> {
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
fn spending(root: &Path, size: Option<&Path>) -> Result<Vec<Figure>> {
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
