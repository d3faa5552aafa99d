//! The errors of the search, of shards and of writing a result into a food file.

use std::path::PathBuf;

/// A search could not finish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TuneError {
    /// A trial could not run (not: it ran and failed, which the score counts).
    #[error("{food}, seed {seed}, parameters {x:?}: {message}")]
    Trial {
        /// The food.
        food: String,
        /// The seed.
        seed: u64,
        /// The parameters tried.
        x: Vec<f64>,
        /// Why it could not run.
        message: String,
    },
    /// A unit that is not one of the search's (`SearchSpec::units` gives them).
    #[error("unit {index} ({food}) is not a unit of this search")]
    Unit {
        /// The food the unit names.
        food: String,
        /// Its index.
        index: usize,
    },
}

/// A `--shard K/N` that does not name one of N shards.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ShardError {
    /// Not of the form `K/N`.
    #[error("`{0}` is not K/N (shard K of N, 1 <= K <= N)")]
    Syntax(String),
    /// K or N out of range.
    #[error("`{given}`: {why}")]
    Range {
        /// What was given.
        given: String,
        /// What is wrong.
        why: String,
    },
}

/// Shard files that do not combine into one search's answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MergeError {
    /// Nothing to merge.
    #[error("no shard files to merge")]
    NoFiles,
    /// A file could not be read.
    #[error("{path}: cannot read: {message}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What the system said.
        message: String,
    },
    /// A file is not a shard file of this format.
    #[error("{path}: not a sous tune shard file: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// A file comes from another search.
    #[error(
        "{path}: from another search than {first}: its `{field}` differs (every shard must run the same command on the same inputs)"
    )]
    Foreign {
        /// The file.
        path: PathBuf,
        /// The first file, whose search the others must match.
        first: PathBuf,
        /// The first field of the search that differs.
        field: String,
    },
    /// A file splits the search into another number of shards.
    #[error("{path}: shard {index}/{count}, the others are of {expected}")]
    Count {
        /// The file.
        path: PathBuf,
        /// Its shard index.
        index: u32,
        /// Its shard count.
        count: u32,
        /// The count of the first file.
        expected: u32,
    },
    /// Two files hold the same shard.
    #[error("{first} and {second} both hold shard {index}")]
    Duplicate {
        /// The shard.
        index: u32,
        /// One file.
        first: PathBuf,
        /// The other.
        second: PathBuf,
    },
    /// Shards are missing.
    #[error("missing shard{} {} of {count}", if .missing.len() == 1 { "" } else { "s" }, list(.missing))]
    Missing {
        /// The missing indices.
        missing: Vec<u32>,
        /// The shard count.
        count: u32,
    },
    /// A file's points do not have one finite value per searched parameter.
    #[error("{path}: not a result of this search's parameters: {why}")]
    Shape {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A file's results are not those of its shard.
    #[error("{path}: its results are not those of shard {index}/{count} ({why})")]
    Units {
        /// The file.
        path: PathBuf,
        /// Its shard index.
        index: u32,
        /// Its shard count.
        count: u32,
        /// What does not match.
        why: String,
    },
}

fn list(v: &[u32]) -> String {
    v.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
}

/// The `dmp` entry of a food file could not be replaced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EditError {
    /// No `DmpParams(…)` entry, or more than one.
    #[error("{path}: expected one `DmpParams(…)` entry, found {found}")]
    Entry {
        /// The file.
        path: PathBuf,
        /// How many were found.
        found: usize,
    },
    /// The entry is not closed.
    #[error("{path}: the `DmpParams(` entry is not closed")]
    Unclosed {
        /// The file.
        path: PathBuf,
    },
    /// The new entry could not be written as RON.
    #[error("{path}: cannot write the new entry: {message}")]
    Serialize {
        /// The file.
        path: PathBuf,
        /// What the writer said.
        message: String,
    },
    /// The edited file does not read back as the intended food.
    #[error("{path}: the edited file does not read back as written: {message}")]
    Check {
        /// The file.
        path: PathBuf,
        /// What differs, or the reader's error.
        message: String,
    },
}
