//! `powder plot RUN_DIR | DATASET`: figures drawn from stored tables only,
//! as SVG (default) or PNG, into `figures/` of the run or dataset (or
//! `--out`). A run gives phi(t), c(t), P(n), z(t), h(r), g(z), H(r), G(z),
//! the hole-radius distribution, the volume profile with the bulk slab, the
//! surface width and a picture of the bed; a sweep's dataset gives phi and c
//! against the swept parameter and per-run figures with a curve per value
//! (docs/data-format.md, "Figures").

use crate::store;
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod bridge_figures;
pub mod figure;
pub mod run_figures;
mod schedule_figures;
mod size_figures;
pub mod sweep_figures;
mod ticks;
mod wall_figures;

pub use figure::{Figure, Format};

/// Arguments of `powder plot`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A run's folder (as `powder run` writes it) or a sweep's dataset root
    /// (as `powder sweep` writes it).
    pub input: PathBuf,
    /// Where the figures go (default: INPUT/figures).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The file format.
    #[arg(long, value_enum, default_value = "svg")]
    pub format: Format,
    /// A sweep's dataset over eps (e.g. data/sweeps/paper-intensity) whose
    /// steady phi(eps) is drawn beside a run's phi of each step of an eps
    /// schedule (figure phi_eps_steps).
    #[arg(long)]
    pub beside: Option<PathBuf>,
}

/// What the input folder is.
enum Input {
    Run,
    Dataset,
}

fn kind(input: &Path) -> Result<Input> {
    if crate::store::RunDir(input).is_run() {
        Ok(Input::Run)
    } else if crate::store::DatasetDir(input).is_dataset() {
        Ok(Input::Dataset)
    } else if !input.is_dir() {
        bail!("{}: no such folder", input.display())
    } else {
        bail!(
            "{}: neither a run (no manifest.json) nor a sweep's dataset (no points.parquet)",
            input.display()
        )
    }
}

/// The figures of `input` (a run or a dataset), with the ones left out and
/// why.
pub fn figures(input: &Path, beside: Option<&Path>) -> Result<run_figures::RunFigures> {
    match kind(input)? {
        Input::Run => {
            let name =
                crate::commands::run::read_manifest(input)?.map_or("run".to_string(), |m| m.run_id);
            // A sweep's phi(eps) to draw beside the run's steps, read here
            // so that the run's figures know nothing of datasets.
            let beside = beside
                .map(sweep_figures::steady_phi_against_eps)
                .transpose()?;
            run_figures::run_figures(input, &name, beside)
        }
        Input::Dataset if beside.is_some() => bail!(
            "--beside: draws a dataset's phi(eps) beside a run's steps; {} is a dataset",
            input.display()
        ),
        Input::Dataset => sweep_figures::sweep_figures(input),
    }
}

/// What `draw_all` did: the files written, and the figures left out with
/// the reason.
pub struct Drawn {
    /// The files written, in order.
    pub written: Vec<PathBuf>,
    /// (figure, why it was left out).
    pub skipped: Vec<(String, String)>,
}

/// Draws every figure of `input` into `out` in `format` (with `beside`, a
/// dataset's steady phi(eps) beside a run's steps). Each file is written
/// whole or not at all (temporary file, rename).
pub fn draw_all(input: &Path, out: &Path, format: Format, beside: Option<&Path>) -> Result<Drawn> {
    let figs = figures(input, beside)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut written = Vec::new();
    for f in &figs.figures {
        let bytes = figure::render(f, format).with_context(|| input.display().to_string())?;
        let path = out.join(format!("{}.{}", f.name, format.extension()));
        store::write_bytes(&path, &bytes, false)?;
        written.push(path);
    }
    Ok(Drawn {
        written,
        skipped: figs.skipped,
    })
}

/// Runs `powder plot`.
pub fn run(args: &Args) -> Result<ExitCode> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.input.join(crate::store::FIGURES));
    let Drawn { written, skipped } =
        draw_all(&args.input, &out, args.format, args.beside.as_deref())?;
    for (name, why) in &skipped {
        eprintln!("skipped {name}: {why}");
    }
    println!(
        "{} figures in {} ({})",
        written.len(),
        out.display(),
        written
            .iter()
            .filter_map(|p| p.file_name())
            .map(|n| n.to_string_lossy())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(ExitCode::SUCCESS)
}
