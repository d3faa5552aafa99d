//! The errors of this crate. Where a file is at fault the message starts with `path:line:` so that
//! editors and terminals can jump to it.

/// Why a DMP could not be read, fitted, written or rolled out.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A CSV file is malformed at a line (1-based).
    #[error("{path}:{line}: {message}")]
    Csv {
        /// The file, as given.
        path: String,
        /// The 1-based line at fault.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// A DMP file is not valid RON for the format, at a line and column (1-based).
    #[error("{path}:{line}:{col}: {message}")]
    Ron {
        /// The file, as given.
        path: String,
        /// The 1-based line at fault.
        line: usize,
        /// The 1-based column at fault.
        col: usize,
        /// What the parser refused.
        message: String,
    },
    /// A DMP file parsed but its content is unusable (lengths, signs, finiteness).
    #[error("{path}: {message}")]
    InvalidFile {
        /// The file, as given.
        path: String,
        /// What is wrong with it.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file, as given.
        path: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A DMP value or an argument is unusable (a DMP built in code, a non-positive dt, a NaN feature).
    #[error("{0}")]
    Invalid(String),
    /// Fitting failed: no demonstrations, a singular system, inconsistent inputs.
    #[error("fit: {0}")]
    Fit(String),
}

impl Error {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.display().to_string(),
            source,
        }
    }
}
