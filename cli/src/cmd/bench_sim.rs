//! `sous bench_sim`: not yet built.

use crate::error::{CliError, CliResult};

/// Arguments of `sous bench_sim`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the command.
pub fn run(_args: Args) -> CliResult {
    Err(CliError::BadInput("sous bench_sim is not built yet".into()))
}
