//! The packages built into `sous`, plugins named on the command line, and plugins a tree requires,
//! found on the plugin search path.

use crate::error::CliError;
use sous_api::Package;
use sous_framework::plugin::{library_file_name, load_plugin, load_plugin_as};
use sous_framework::{Origin, Registry};
use std::path::{Path, PathBuf};

/// The environment variable that lists extra plugin folders, separated like `PATH`.
pub const PLUGIN_PATH_VAR: &str = "SOUS_PLUGIN_PATH";

/// The registry of every built-in package plus the given plugins.
pub fn registry(plugins: &[PathBuf]) -> Result<Registry, CliError> {
    let mut registry = Registry::with_core();
    let packages: [&dyn Package; 5] = [
        &sous_slice_dmp::skill::DmpPackage,
        &sous_skills_motion::MotionPackage,
        &sous_monitors_force::ForcePackage,
        &sous_sim::SimPackage,
        &sous_franka::FrankaPackage,
    ];
    for p in packages {
        let origin = Origin::Builtin {
            package: p.id().to_string(),
        };
        registry
            .add_package(p, origin)
            .map_err(|e| CliError::Failed(format!("built-in package: {e}")))?;
    }
    for path in plugins {
        load_plugin(path, &mut registry).map_err(|e| CliError::BadInput(e.to_string()))?;
    }
    Ok(registry)
}

/// The folders searched for a plugin library, in order: those of `SOUS_PLUGIN_PATH`, a `plugins`
/// folder beside the tree, and the folder of the `sous` executable with its sibling build profiles
/// (`cargo build -p my-plugin` puts the library beside `target/debug/sous`, and `target/release/sous`
/// should find it too).
pub fn search_path(tree: &Path) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::env::var_os(PLUGIN_PATH_VAR)
        .map(|v| {
            std::env::split_paths(&v)
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        })
        .unwrap_or_default();
    let tree_dir = tree.parent().unwrap_or(Path::new(""));
    dirs.push(if tree_dir.as_os_str().is_empty() {
        PathBuf::from("plugins")
    } else {
        tree_dir.join("plugins")
    });
    if let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        // A test binary or an example runs from `target/<profile>/deps` or `…/examples`.
        let profile_dir = match exe_dir.file_name().and_then(|n| n.to_str()) {
            Some("deps" | "examples") => exe_dir.parent().map(Path::to_path_buf),
            _ => Some(exe_dir.clone()),
        };
        dirs.push(exe_dir);
        if let Some(profile_dir) = profile_dir {
            if !dirs.contains(&profile_dir) {
                dirs.push(profile_dir.clone());
            }
            // Only inside a cargo target folder (cargo marks it with CACHEDIR.TAG): an installed
            // `sous` must not search folders beside its installation.
            if let Some(target) = profile_dir
                .parent()
                .filter(|t| t.join("CACHEDIR.TAG").is_file())
            {
                for profile in ["debug", "release"] {
                    let d = target.join(profile);
                    if d != profile_dir && d.is_dir() && !dirs.contains(&d) {
                        dirs.push(d);
                    }
                }
            }
        }
    }
    dirs
}

/// Loads, from the plugin search path, every package the tree (and the files it includes) requires
/// that is neither built in nor loaded with `--plugin`.
pub fn load_required(tree: &Path, registry: &mut Registry) -> Result<(), CliError> {
    let required = sous_framework::tree::read_requires(tree)
        .map_err(|d| CliError::BadInput(d.to_string().trim_end().to_string()))?;
    let mut dirs: Option<Vec<PathBuf>> = None;
    for r in required {
        if registry.package(&r.id).is_some() {
            continue;
        }
        let location = format!(
            "{}:{}:{}",
            r.file.display(),
            r.span.start.line,
            r.span.start.col
        );
        // A package id becomes a file name: only the characters of ids, never a path.
        let id_ok = r.id.split('.').all(|part| {
            !part.is_empty()
                && part
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '-')
        });
        if !id_ok {
            return Err(CliError::BadInput(format!(
                "{location}: `{}` is not a package id: ids are dot-separated lower-case words (`acme.peeler`)",
                r.id
            )));
        }
        let file = library_file_name(&r.id);
        let dirs = dirs.get_or_insert_with(|| search_path(tree));
        let location = format!(
            "{}:{}:{}",
            r.file.display(),
            r.span.start.line,
            r.span.start.col
        );
        let Some(path) = dirs.iter().map(|d| d.join(&file)).find(|p| p.is_file()) else {
            let looked: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
            return Err(CliError::BadInput(format!(
                "{location}: package `{}` is not built into sous and no plugin library `{file}` was found; looked in: {} (add folders with {PLUGIN_PATH_VAR}, or load a library with --plugin)",
                r.id,
                looked.join(", ")
            )));
        };
        load_plugin_as(&path, Some(&r.id), registry)
            .map_err(|e| CliError::BadInput(format!("{location}: {e}")))?;
        tracing::info!("package `{}` loaded from {}", r.id, path.display());
    }
    Ok(())
}

/// Loads every plugin library found on the search path (as `search_path` of no tree gives it:
/// `SOUS_PLUGIN_PATH`, `./plugins`, beside the executable) whose package is not registered yet, for
/// `sous nodes`. A library that is not a sous plugin, or is refused, is skipped with a warning: the
/// listing shows what can be used.
pub fn load_discovered(registry: &mut Registry) -> Vec<String> {
    let mut warnings = Vec::new();
    // The libraries of packages already registered (built in, or given with --plugin) are not
    // loaded again.
    let mut seen: std::collections::BTreeSet<std::ffi::OsString> = registry
        .packages()
        .iter()
        .map(|p| library_file_name(&p.id).into())
        .collect();
    let (prefix, suffix) = (std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX);
    for dir in search_path(Path::new("")) {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.is_file()
                    && p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with(prefix) && n.ends_with(suffix))
            })
            .collect();
        files.sort();
        for path in files {
            // The same library in two build profiles: the first folder searched wins.
            let Some(name) = path.file_name().map(|n| n.to_os_string()) else {
                continue;
            };
            if !seen.insert(name) {
                continue;
            }
            if let Err(e) = load_plugin(&path, registry) {
                warnings.push(format!("skipped: {e}"));
            }
        }
    }
    warnings
}
