//! `sous robot …`: maintenance of a real robot, through its backend kind (no backend's code here).

use crate::error::{CliError, CliResult};
use std::path::PathBuf;

/// Arguments of `sous robot`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Clear the errors of a robot that stopped (a reflex, a collision) so that it can move again:
    /// the robot's automatic error recovery. Release the user stop first.
    Recover(RecoverArgs),
}

#[derive(Debug, clap::Args)]
struct RecoverArgs {
    /// The robot's setup file.
    #[arg(long, value_name = "SETUP.ron")]
    robot: PathBuf,
    /// Only this arm (every arm by default).
    #[arg(long)]
    arm: Option<String>,
}

/// Turns a backend's maintenance error into the command's exit: bad input or unsupported is 2,
/// a robot that refused or failed is 1.
pub fn maintenance_error(e: sous_api::MaintenanceError) -> CliError {
    match e {
        sous_api::MaintenanceError::Failed(m) => CliError::Failed(m),
        other => CliError::BadInput(other.to_string()),
    }
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    match args.command {
        Command::Recover(a) => {
            let registry = crate::packages::registry(&[])?;
            let entry = registry
                .backend_for(&a.robot)
                .map_err(|e| CliError::BadInput(e.message))?;
            let lines = entry
                .backend
                .recover(&a.robot, a.arm.as_deref())
                .map_err(maintenance_error)?;
            for line in lines {
                println!("{line}");
            }
            Ok(())
        }
    }
}
