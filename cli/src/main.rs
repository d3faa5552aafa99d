//! The sous command line.

mod cmd;
mod error;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// sous: behavior trees of robot manipulation skills, on a simulated or a real Franka Panda.
#[derive(Debug, Parser)]
#[command(name = "sous", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print librosa-compatible audio features of a WAV file.
    Features(cmd::features::Args),
    /// Forward kinematics of a URDF link.
    Fk(cmd::fk::Args),
    /// Fit and roll out dynamic movement primitives.
    Dmp(cmd::dmp::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Features(args) => cmd::features::run(args),
        Command::Fk(args) => cmd::fk::run(args),
        Command::Dmp(args) => cmd::dmp::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            err.exit_code()
        }
    }
}
