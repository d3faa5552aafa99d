//! The node packages built into `sous`, and plugins named on the command line.

use crate::error::CliError;
use sous_api::Package;
use sous_framework::plugin::load_plugin;
use sous_framework::{Origin, Registry};
use std::path::PathBuf;

/// The registry of every built-in package plus the given plugins.
pub fn registry(plugins: &[PathBuf]) -> Result<Registry, CliError> {
    let mut registry = Registry::with_core();
    let builtin = |id: &str| Origin::Builtin {
        package: id.to_string(),
    };
    let packages: [&dyn Package; 3] = [
        &sous_slice_dmp::skill::DmpPackage,
        &sous_skills_motion::MotionPackage,
        &sous_monitors_force::ForcePackage,
    ];
    for p in packages {
        registry
            .add_package(p, builtin(p.id()))
            .map_err(|e| CliError::Failed(format!("built-in package: {e}")))?;
    }
    for path in plugins {
        load_plugin(path, &mut registry).map_err(|e| CliError::BadInput(e.to_string()))?;
    }
    Ok(registry)
}
