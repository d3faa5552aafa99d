//! The sous command line.

mod cmd;
mod error;
mod packages;
mod robot;
mod values;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// sous: behavior trees of robot manipulation skills, on a simulated or a real Franka Panda.
///
/// Exit codes: 0 success, 1 the task ran and failed (the tree failed, a safety stop), 2 bad input
/// (nothing ran).
#[derive(Debug, Parser)]
#[command(name = "sous", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a tree on a robot (the simulator by default).
    Run(cmd::run::Args),
    /// Check a tree, its includes, plugins and parameters without moving anything.
    Validate(cmd::validate::Args),
    /// List the registered node kinds.
    Nodes(cmd::nodes::Args),
    /// Print librosa-compatible audio features of a WAV file.
    Features(cmd::features::Args),
    /// Forward kinematics of a URDF link.
    Fk(cmd::fk::Args),
    /// Fit and roll out dynamic movement primitives.
    Dmp(cmd::dmp::Args),
    /// Measure the speed of sous's parts.
    Bench(cmd::bench::Args),
    /// Search each food's slicing DMP parameters for the fastest reliable cut on the simulator.
    Tune(cmd::tune::Args),
    /// Maintain a real robot: error recovery.
    Robot(cmd::robot::Args),
    /// Record demonstrations by guiding a real arm by hand.
    Demo(cmd::demo::Args),
    /// Inspect and run ONNX models as the learned monitors load them.
    Model(cmd::model::Args),
    /// Collect the learned monitors' training data on the simulator: the paper's protocols over
    /// foods and seeds, as a windowed Parquet dataset.
    Collect(cmd::collect::Args),
    /// Label a collected dataset (the paper's procedure or the simulator's truth) and report the
    /// labels' agreement with the truth.
    Label(cmd::label::Args),
    /// Train one of the paper's networks on a collected dataset and write it as ONNX.
    Train(cmd::train::Args),
}

fn main() -> ExitCode {
    // Diagnostics of the framework itself (not a run's progress, which `run` prints) go to stderr,
    // filtered by SOUS_LOG (for example `SOUS_LOG=sous_framework=debug`).
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("SOUS_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout with 0; bad arguments are bad input (2).
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    let result = match cli.command {
        Command::Run(args) => cmd::run::run(args),
        Command::Validate(args) => cmd::validate::run(args),
        Command::Nodes(args) => cmd::nodes::run(args),
        Command::Features(args) => cmd::features::run(args),
        Command::Fk(args) => cmd::fk::run(args),
        Command::Dmp(args) => cmd::dmp::run(args),
        Command::Bench(args) => cmd::bench::run(args),
        Command::Tune(args) => cmd::tune::run(args),
        Command::Robot(args) => cmd::robot::run(args),
        Command::Demo(args) => cmd::demo::run(args),
        Command::Model(args) => cmd::model::run(args),
        Command::Collect(args) => cmd::collect::run(args),
        Command::Label(args) => cmd::label::run(args),
        Command::Train(args) => cmd::train::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("{err}");
            err.exit_code()
        }
    }
}
