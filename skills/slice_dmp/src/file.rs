//! The `*.dmp.ron` file format: a [`SliceDmp`] written as RON.

use std::path::Path;

use crate::dmp::SliceDmp;
use crate::error::Error;

/// The first line of every file this crate writes.
const HEADER: &str = "// sous slicing DMP (format 1): the paper's per-axis DMP for X and Z, Y held. See the sous-slice-dmp README.\n";

impl SliceDmp {
    /// Parses and validates RON text; `path` only names the source in errors.
    pub fn from_ron_str(text: &str, path: &str) -> Result<Self, Error> {
        let dmp: SliceDmp = ron::from_str(text).map_err(|e| Error::Ron {
            path: path.to_string(),
            line: e.span.start.line,
            col: e.span.start.col,
            message: e.code.to_string(),
        })?;
        dmp.validate().map_err(|e| Error::InvalidFile {
            path: path.to_string(),
            message: e.to_string(),
        })?;
        Ok(dmp)
    }

    /// Reads and validates a DMP file.
    pub fn load(path: &Path) -> Result<Self, Error> {
        let text = sous_api::input::read_text(path).map_err(|e| Error::io(path, e))?;
        Self::from_ron_str(&text, &path.display().to_string())
    }

    /// The RON text of this DMP, with a comment line naming the format.
    pub fn to_ron_string(&self) -> Result<String, Error> {
        let config = ron::ser::PrettyConfig::new()
            .struct_names(true)
            .compact_arrays(true)
            .indentor("    ");
        let body = ron::ser::to_string_pretty(self, config)
            .map_err(|e| Error::Invalid(format!("cannot write the DMP as RON: {e}")))?;
        Ok(format!("{HEADER}{body}\n"))
    }

    /// Writes this DMP to a file.
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        self.validate()?;
        let text = self.to_ron_string()?;
        std::fs::write(path, text).map_err(|e| Error::io(path, e))
    }
}
