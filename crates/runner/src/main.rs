//! `powder`: simulate vibrated powders, store configurations in Parquet and
//! measure them. Glue only: the physics is in `packing-core`, `shake-sim`
//! and `analysis`.

use clap::{Parser, Subcommand};
use runner::commands;
use std::path::PathBuf;
use std::process::ExitCode;

/// Simulate vibrated powders (Barker and Mehta's shake cycles) and measure them.
#[derive(Debug, Parser)]
#[command(name = "powder", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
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
    /// Measure a finished run from its stored frames (model.md section 7):
    /// one or more Parquet tables per pass in RUN_DIR/analysis/. Only passes
    /// whose version, parameters or input changed are recomputed.
    Analyze(commands::analyze::Args),
}

fn main() -> ExitCode {
    // A reader that closes early (`powder analyze RUN | head`) makes printing
    // fail with a broken pipe, which the print macros turn into a panic: end
    // quietly as other Unix tools do. Any other panic is a bug: one line,
    // no backtrace.
    std::panic::set_hook(Box::new(|info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.contains("Broken pipe") {
            std::process::exit(141);
        }
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!("error: internal error (please report it): {msg}{at}");
        std::process::exit(101);
    }));
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                let _ = e.print();
                return ExitCode::from(2);
            }
            // One line: clap's first line names the argument and the problem.
            let text = e.render().to_string();
            eprintln!("{}", text.lines().next().unwrap_or("error: bad arguments"));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Deposit(a) => commands::deposit::run(&a),
        Command::Verify { file } => commands::verify::run(&file),
        Command::Export(a) => commands::export::run(&a),
        Command::Run(a) => commands::run::run(&a),
        Command::Analyze(a) => commands::analyze::run(&a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            // One line, with the context chain (file, field) and no backtrace.
            let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            eprintln!("error: {}", chain.join(": "));
            ExitCode::FAILURE
        }
    }
}
