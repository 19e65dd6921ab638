//! The `raypick` binary: parse, run, map the error to an exit code.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = raypick::cli::Cli::parse();
    match raypick::commands::run(cli) {
        Ok(()) | Err(raypick::Error::BrokenPipe) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("raypick: error: {e}");
            ExitCode::from(2)
        }
    }
}
