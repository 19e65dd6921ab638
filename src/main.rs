//! The `raypick` binary: parse, run, map the error to an exit code.
//!
//! Exit codes: 0 success (a closed stdout counts as success), 2 bad input or a
//! failed run, with one `raypick: error: ...` line on stderr. A panic would be a
//! bug; it is still reported in one line with exit code 2, never a backtrace.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = raypick::cli::Cli::parse();
    std::panic::set_hook(Box::new(|info| {
        if !raypick::error::panic_is_caught() {
            raypick::note!("raypick: error: internal error (please report): {info}");
        }
    }));
    match std::panic::catch_unwind(|| raypick::commands::run(cli)) {
        Ok(Ok(())) | Ok(Err(raypick::Error::BrokenPipe)) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            raypick::note!("raypick: error: {e}");
            ExitCode::from(2)
        }
        Err(_) => ExitCode::from(2),
    }
}
