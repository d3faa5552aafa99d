//! Located error messages, collected rather than thrown, with "did you mean" hints.

use crate::ron_ast::{Pos, Span};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One problem found in an input file (or in the command line, when `file` is `None`).
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    /// The file at fault.
    pub file: Option<Arc<Path>>,
    /// Where in it.
    pub pos: Pos,
    /// What is wrong.
    pub message: String,
    /// A suggestion, printed after the message.
    pub help: Option<String>,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.file {
            Some(file) => write!(
                f,
                "{}:{}:{}: {}",
                file.display(),
                self.pos.line,
                self.pos.col,
                self.message
            )?,
            None => write!(f, "{}", self.message)?,
        }
        if let Some(help) = &self.help {
            write!(f, "; {help}")?;
        }
        Ok(())
    }
}

/// The most problems recorded one by one; later ones are only counted, so that a hostile file of a
/// million faults costs neither quadratic time nor memory.
pub const MAX_DIAGNOSTICS: usize = 200;

/// Every problem found so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Diagnostics {
    items: Vec<Diagnostic>,
    /// Problems found after [`MAX_DIAGNOSTICS`] were recorded.
    dropped: usize,
}

impl Diagnostics {
    /// No problems.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records a problem at `span` of `file`.
    pub fn error(&mut self, file: &Arc<Path>, span: Span, message: impl Into<String>) {
        self.push(Diagnostic {
            file: Some(file.clone()),
            pos: span.start,
            message: message.into(),
            help: None,
        });
    }

    /// Records a problem with a hint.
    pub fn error_help(
        &mut self,
        file: &Arc<Path>,
        span: Span,
        message: impl Into<String>,
        help: Option<String>,
    ) {
        self.push(Diagnostic {
            file: Some(file.clone()),
            pos: span.start,
            message: message.into(),
            help,
        });
    }

    /// Records a problem that no file position belongs to (a command-line argument).
    pub fn general(&mut self, message: impl Into<String>, help: Option<String>) {
        self.push(Diagnostic {
            file: None,
            pos: Pos::default(),
            message: message.into(),
            help,
        });
    }

    /// Records a problem.
    pub fn push(&mut self, d: Diagnostic) {
        if self.items.len() >= MAX_DIAGNOSTICS {
            self.dropped = self.dropped.saturating_add(1);
        } else if !self.items.contains(&d) {
            self.items.push(d);
        }
    }

    /// Whether [`MAX_DIAGNOSTICS`] problems are recorded, so that later ones are only counted: a
    /// caller can then skip working out a hint.
    pub fn is_full(&self) -> bool {
        self.items.len() >= MAX_DIAGNOSTICS
    }

    /// Whether nothing is wrong.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty() && self.dropped == 0
    }

    /// Number of problems (those past [`MAX_DIAGNOSTICS`] counted, not kept).
    pub fn len(&self) -> usize {
        self.items.len() + self.dropped
    }

    /// The problems, in the order of the files and positions they are at.
    pub fn sorted(&self) -> Vec<Diagnostic> {
        let mut v = self.items.clone();
        v.sort_by(|a, b| {
            let fa: Option<PathBuf> = a.file.as_deref().map(Path::to_path_buf);
            let fb: Option<PathBuf> = b.file.as_deref().map(Path::to_path_buf);
            fa.cmp(&fb)
                .then(a.pos.line.cmp(&b.pos.line))
                .then(a.pos.col.cmp(&b.pos.col))
        });
        v
    }

    /// The problems, in the order they were found.
    pub fn iter(&self) -> impl Iterator<Item = &Diagnostic> {
        self.items.iter()
    }

    /// Moves every problem of `other` into `self`.
    pub fn extend(&mut self, other: Diagnostics) {
        for d in other.items {
            self.push(d);
        }
        self.dropped = self.dropped.saturating_add(other.dropped);
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for d in self.sorted() {
            writeln!(f, "{d}")?;
        }
        if self.dropped > 0 {
            writeln!(
                f,
                "… and {} more problems (the first {MAX_DIAGNOSTICS} are shown)",
                self.dropped
            )?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostics {}

/// The candidates closest to `word` (by Damerau–Levenshtein distance, then Jaro–Winkler), as a hint.
pub fn did_you_mean<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    let mut best: Vec<(usize, &str)> = candidates
        .into_iter()
        .filter(|c| *c != word)
        .filter_map(|c| {
            let d = strsim::damerau_levenshtein(&word.to_lowercase(), &c.to_lowercase());
            let close = d <= (word.chars().count().max(3) / 3).max(1) + 1
                || strsim::jaro_winkler(word, c) > 0.88
                || (c.len() > 3 && word.len() >= 3 && (c.ends_with(word) || word.ends_with(c)));
            close.then_some((d, c))
        })
        .collect();
    best.sort();
    best.dedup_by(|a, b| a.1 == b.1);
    match best.as_slice() {
        [] => None,
        [(_, one)] => Some(format!("did you mean `{one}`?")),
        [(_, a), (_, b), ..] => Some(format!("did you mean `{a}` or `{b}`?")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggests_close_names_only() {
        let names = ["Sequence", "Fallback", "ReactiveSequence", "Timeout"];
        assert_eq!(
            did_you_mean("Sequnce", names),
            Some("did you mean `Sequence`?".into())
        );
        assert_eq!(
            did_you_mean("Timout", names),
            Some("did you mean `Timeout`?".into())
        );
        assert_eq!(did_you_mean("Banana", names), None);
    }
}
