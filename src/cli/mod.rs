//! The command line: [`args`] is what clap parses, [`config`] what the commands
//! run on once every flag has been checked.

pub mod args;
pub mod config;

pub use args::Cli;
pub use config::Config;
