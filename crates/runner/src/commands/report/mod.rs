//! `powder report compaction RUN|DATASET`: the compaction laws' fits
//! (`compaction.rs`).
//!
//! `powder report accuracy DATASET [--no-mc DATASET]`: the accuracy study
//! (issue "what accuracy costs in time") as a pass over a sweep's dataset:
//! per setting of the Monte Carlo (eps, d, e, batch), the steady phi, c,
//! P(n), mutual-support pairs and bulk slope over the seeds, what the
//! consolidation cost (N_MC/N) and the seconds per cycle by phase, and a
//! check that the transient is over; written to `accuracy.parquet` with
//! its figures. It reads only stored tables.

mod compaction;
mod figures;
mod measure;

use crate::commands::plot::figure::{self, Format};
use crate::store::{self, batch_of, keys};
use anyhow::Result;
use arrow::array::{ArrayRef, Float64Array, StringArray, UInt64Array};
use figures::{figures, spending};
use measure::*;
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
    /// Knight's law and the stretched exponential fitted to phi(t)
    /// (docs/model.md section 7.12), for a run or for each point of a
    /// dataset averaged over its seeds (pipelines/compaction.toml):
    /// compaction.parquet, compaction_series.parquet,
    /// compaction_decades.parquet and a figure per point.
    Compaction {
        /// A run folder or a sweep's dataset.
        target: PathBuf,
        /// The stage to fit, for runs of several stages (t counts from its
        /// first cycle).
        #[arg(long)]
        stage: Option<String>,
        /// The first cycle t of the stage to fit (0 is the initial bed of
        /// the first stage, the deposit, which no shaking made).
        #[arg(long, default_value_t = 1)]
        from: u64,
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
        Report::Compaction {
            target,
            stage,
            from,
        } => compaction::compaction(target, stage.as_deref(), *from),
    }
}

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
