//! The `raypick` binary: parse the flags, check them, run the command, map the
//! error to an exit code.
//!
//! Exit codes: 0 success (a closed stdout counts as success), 2 bad input or a
//! failed run, with one `raypick: error: ...` line on stderr. A panic would be a
//! bug; it is still reported in one line with exit code 2, never a backtrace.

#[macro_use]
mod note;
mod cli;
mod commands;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    std::panic::set_hook(Box::new(|info| {
        if !raypick::error::panic_is_caught() {
            note!("raypick: error: internal error (please report): {info}");
        }
    }));
    let run = || cli::Config::from_cli(cli).and_then(commands::run);
    match std::panic::catch_unwind(run) {
        Ok(Ok(())) | Ok(Err(raypick::Error::BrokenPipe)) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            note!("raypick: error: {e}");
            ExitCode::from(2)
        }
        Err(_) => ExitCode::from(2),
    }
}
