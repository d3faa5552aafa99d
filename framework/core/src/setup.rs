//! Setup files: which registered backend a robot's setup file is for.
//!
//! A setup file is RON whose top-level struct names its kind (`SimSetup(…)`, `FrankaSetup(…)`). The
//! registry maps kinds to backends ([`Registry::backend`]); this module reads the kind and finds the
//! backend, so that the command line has no code of its own for any backend.

use crate::registry::{BackendEntry, Registry};
use sous_api::{Backend, BackendKind};
use sous_api::{BackendDescription, OpenOptions, SetupError};
use std::path::Path;

/// The top-level struct name of the RON setup file at `path`.
pub fn setup_kind(path: &Path) -> Result<String, SetupError> {
    let text = sous_api::input::read_text(path).map_err(|e| {
        SetupError::new(format!(
            "{}: cannot read the setup file: {e}",
            path.display()
        ))
    })?;
    let node = crate::ron_ast::parse(&text).map_err(|e| {
        SetupError::new(format!(
            "{}:{}:{}: {}",
            path.display(),
            e.pos.line,
            e.pos.col,
            e.message
        ))
    })?;
    match node.value {
        crate::ron_ast::Ron::Tuple { name: Some(n), .. } => Ok(n.text),
        _ => Err(SetupError::new(format!(
            "{}:1:1: a setup file holds one struct that names its kind, like `SimSetup(…)`",
            path.display()
        ))),
    }
}

impl Registry {
    /// The backend of the setup file at `path`, found by the name of its top-level struct; an error
    /// names the kinds this sous knows.
    pub fn backend_for(&self, path: &Path) -> Result<&BackendEntry, SetupError> {
        let kind = setup_kind(path)?;
        self.backend(&kind).ok_or_else(|| {
            let known: Vec<String> = self
                .backends()
                .iter()
                .map(|b| format!("`{}(…)` ({})", b.setup_kind, b.backend.summary()))
                .collect();
            let hint = crate::diag::did_you_mean(
                &kind,
                self.backends().iter().map(|b| b.setup_kind.as_str()),
            )
            .map(|h| format!("; {h}"))
            .unwrap_or_default();
            SetupError::new(format!(
                "{}:1:1: no backend in this build of sous opens `{kind}(…)` setup files{hint}; it knows {}",
                path.display(),
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            ))
        })
    }

    /// Describes the robot of a setup file without connecting to it or starting a simulation.
    pub fn describe_setup(&self, path: &Path) -> Result<BackendDescription, SetupError> {
        let entry = self.backend_for(path)?;
        let description = entry.backend.describe(path)?;
        description
            .safety
            .validate_for(&description.info)
            .map_err(|e| SetupError::new(format!("{}: {e}", path.display())))?;
        Ok(description)
    }

    /// Opens the robot of a setup file.
    pub fn open_setup(
        &self,
        path: &Path,
        options: &OpenOptions,
    ) -> Result<(Box<dyn Backend>, BackendDescription), SetupError> {
        let entry = self.backend_for(path)?;
        let description = self.describe_setup(path)?;
        let backend = BackendKind::open(entry.backend.as_ref(), path, options)?;
        Ok((backend, description))
    }
}
