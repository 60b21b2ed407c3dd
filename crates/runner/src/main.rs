//! `powder`: simulate vibrated powders, store configurations in Parquet and
//! measure them. Glue only: the physics is in `packing-core`, `shake-sim`
//! and `analysis`.

use clap::Parser;
use runner::cli::{Cli, Command};
use runner::commands;
use std::process::ExitCode;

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
        // A panic of the parquet crate on a corrupt file becomes an error
        // naming the file (runner::store): let it unwind quietly.
        if runner::store::decoding_parquet() {
            return;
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
            eprintln!("{}", runner::cli::error_line(&e));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Deposit(a) => commands::deposit::run(&a),
        Command::Verify { file } => commands::verify::run(&file),
        Command::Export(a) => commands::export::run(&a),
        Command::Run(a) => commands::run::run(&a),
        Command::Analyze(a) => commands::analyze::run(&a),
        Command::Sweep(a) => commands::sweep::run(&a),
        Command::Plot(a) => commands::plot::run(&a),
        Command::Report(a) => commands::report::run(&a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            // One line, with the context chain (file, field) and no backtrace.
            let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            // Text from a file can hold a line break: it stays one line.
            eprintln!("error: {}", chain.join(": ").replace(['\n', '\r'], " "));
            ExitCode::FAILURE
        }
    }
}
