//! The one error type of the crate.

use std::path::PathBuf;

/// Why a fake robot could not be configured or started.
///
/// Nothing a client sends over the wire ends up here: a malformed request closes that client's
/// connection and the fake keeps serving.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FakeError {
    /// A configuration value is out of range or inconsistent; the message names the field.
    #[error("invalid fake robot configuration: {0}")]
    Config(String),
    /// A loopback socket could not be bound.
    #[error("cannot bind the {what} socket on 127.0.0.1:{port}: {message}")]
    Bind {
        /// `TCP command` or `UDP state`.
        what: &'static str,
        /// The port asked for (0 for an ephemeral one).
        port: u16,
        /// What the operating system said.
        message: String,
    },
    /// A configuration file could not be read.
    #[error("{path}: cannot read: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        message: String,
    },
    /// A configuration file does not parse, does not match the schema, or holds a bad value.
    #[error("{path}:{line}:{col}: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What is wrong.
        message: String,
    },
    /// The arm model could not be built.
    #[error("the arm model: {0}")]
    Model(String),
    /// A server thread could not be started.
    #[error("cannot start the {what} thread: {message}")]
    Thread {
        /// Which thread.
        what: &'static str,
        /// What the operating system said.
        message: String,
    },
}
