//! How a command ends: the exit codes of sous.

use std::process::ExitCode;

/// Why a command did not succeed. Each variant maps to one of sous's exit codes.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: a file, argument or plugin was refused before anything ran (exit 2).
    #[error("{0}")]
    BadInput(String),
    /// The task ran and failed: a tree returned Failure, or a safety stop (exit 1).
    #[error("{0}")]
    Failed(String),
}

impl CliError {
    /// The process exit code of this error: 2 for bad input, 1 for a failed task.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            CliError::BadInput(_) => ExitCode::from(2),
            CliError::Failed(_) => ExitCode::from(1),
        }
    }
}

/// The result of one command.
pub type CliResult = Result<(), CliError>;
