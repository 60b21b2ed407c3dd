//! The command line: clap's definitions of `powder` and its subcommands.
//! In the library (not the binary) so that tests can parse argument vectors
//! with [`Cli::try_parse_from`](clap::Parser::try_parse_from) exactly as the
//! binary does.

use crate::commands;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// Simulate vibrated powders (Barker and Mehta's shake cycles) and measure them.
#[derive(Debug, Parser)]
#[command(name = "powder", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Deposit spheres one by one (a sequential random packing), write it as
    /// Parquet, verify it and report its bulk volume fraction, coordination
    /// and surface width.
    Deposit(commands::deposit::Args),
    /// Re-check a stored configuration from its positions alone: no overlap,
    /// every sphere stable. Exits non-zero on any violation.
    Verify {
        /// A frame file written by powder.
        file: PathBuf,
    },
    /// Export a stored configuration for viewers.
    Export(commands::export::Args),
    /// Run a scene: deposit (or load) a bed and shake it cycle after cycle,
    /// storing every configuration; resumes a run that was interrupted.
    Run(commands::run::Args),
    /// Measure a finished run from its stored frames (docs/model.md section 7):
    /// one or more Parquet tables per pass in RUN_DIR/analysis/. Only passes
    /// whose version, parameters or input changed are recomputed.
    Analyze(commands::analyze::Args),
    /// Run every point of a sweep (a base scene and axes of values), analyze
    /// them and gather one Parquet dataset under data/sweeps/<name>/. Only
    /// what is missing or stale is done again.
    Sweep(commands::sweep::Args),
    /// Draw the figures of a run or of a sweep's dataset from its stored
    /// tables (SVG, or PNG on request) into its figures/ folder.
    Plot(commands::plot::Args),
    /// Reports over stored tables: `powder report accuracy DATASET` (the
    /// accuracy study: accuracy.parquet and its figures), `powder report
    /// compaction RUN|DATASET` (compaction laws fitted to phi(t)).
    Report(commands::report::Args),
}

/// The one line `powder` prints for a bad command line: clap's first line,
/// which names the argument and the problem.
pub fn error_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    text.lines()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("error: bad arguments")
        .to_string()
}
