//! `raypick completions SHELL` and `raypick man`: the command line describing
//! itself, generated from the same definitions clap parses.

use crate::cli::Cli;
use clap::CommandFactory;
use raypick::Error;
use raypick::output::Destination;

/// Writes the completion script for `shell` to stdout.
pub fn completions(shell: clap_complete::Shell) -> Result<(), Error> {
    let mut bytes = Vec::new();
    clap_complete::generate(shell, &mut Cli::command(), "raypick", &mut bytes);
    let mut out = Destination::stdout();
    out.write(&bytes)?;
    out.finish()
}

/// Writes the manual page (roff) to stdout: the synopsis, every global option,
/// the subcommands, and the examples.
pub fn man() -> Result<(), Error> {
    let mut bytes = Vec::new();
    clap_mangen::Man::new(Cli::command())
        .render(&mut bytes)
        .map_err(|e| Error::usage(format!("man page: {e}")))?;
    let mut out = Destination::stdout();
    out.write(&bytes)?;
    out.finish()
}
