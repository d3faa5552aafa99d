//! `sous nodes`: every registered node kind, with its origin and parameters.

use crate::error::{CliError, CliResult};
use sous_framework::{Origin, Registry};
use std::path::PathBuf;

/// Arguments of `sous nodes`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Load a plugin library (repeatable).
    #[arg(long = "plugin", value_name = "PATH")]
    plugins: Vec<PathBuf>,
    /// List only the built-in packages and those given with `--plugin`, not the plugins found on
    /// the plugin search path (`SOUS_PLUGIN_PATH`, `./plugins`, beside the `sous` executable).
    /// `--markdown` and `--check` never search.
    #[arg(long)]
    no_search: bool,
    /// Print the documentation of every node kind as Markdown.
    #[arg(long)]
    markdown: bool,
    /// Check every entry's schema (docs present, defaults of the right type); exit 1 on a problem.
    #[arg(long)]
    check: bool,
    /// Print every node kind, package and backend as JSON: name, kind, summary, parameters, package,
    /// origin (`builtin`, or the plugin's library file).
    #[arg(long)]
    json: bool,
}

fn origin_json(origin: &Origin) -> serde_json::Value {
    match origin {
        Origin::Builtin { package } => {
            serde_json::json!({"package": package, "origin": "builtin", "path": null})
        }
        Origin::Plugin { package, path } => serde_json::json!({
            "package": package,
            "origin": "plugin",
            "path": path.display().to_string(),
        }),
    }
}

fn registry_json(registry: &Registry) -> serde_json::Value {
    let with_origin = |mut v: serde_json::Value, origin: &Origin| {
        if let (Some(obj), serde_json::Value::Object(o)) = (v.as_object_mut(), origin_json(origin))
        {
            obj.extend(o);
        }
        v
    };
    let nodes: Vec<_> = registry
        .entries()
        .iter()
        .map(|e| {
            with_origin(
                serde_json::json!({
                    "name": e.spec.name,
                    "kind": e.spec.kind.name(),
                    "summary": e.spec.summary,
                    "params": e.spec.params,
                }),
                &e.origin,
            )
        })
        .collect();
    let packages: Vec<_> = registry
        .packages()
        .iter()
        .map(|p| {
            with_origin(
                serde_json::json!({"id": p.id, "version": p.version}),
                &p.origin,
            )
        })
        .collect();
    let backends: Vec<_> = registry
        .backends()
        .iter()
        .map(|b| {
            with_origin(
                serde_json::json!({"setup_kind": b.setup_kind, "summary": b.backend.summary()}),
                &b.origin,
            )
        })
        .collect();
    serde_json::json!({"nodes": nodes, "packages": packages, "backends": backends})
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    let mut registry = crate::packages::registry(&args.plugins)?;
    // The generated documentation and the schema check are of what is named: built-ins and
    // `--plugin` libraries, never whatever happens to be built beside the executable.
    if !(args.no_search || args.markdown || args.check) {
        for w in crate::packages::load_discovered(&mut registry) {
            eprintln!("{w}");
        }
    }
    if args.check {
        let problems = registry.check_entries();
        for p in &problems {
            println!("{p}");
        }
        if !problems.is_empty() {
            return Err(CliError::Failed(format!(
                "{} problem(s) in the registry",
                problems.len()
            )));
        }
        println!("{} node kinds checked", registry.entries().len());
        return Ok(());
    }
    if args.json {
        let text = serde_json::to_string_pretty(&registry_json(&registry))
            .map_err(|e| CliError::Failed(e.to_string()))?;
        println!("{text}");
        return Ok(());
    }
    if args.markdown {
        print!("{}", registry.markdown());
        return Ok(());
    }
    let width = registry
        .entries()
        .iter()
        .map(|e| e.spec.name.len())
        .max()
        .unwrap_or(10);
    for e in registry.entries() {
        println!(
            "{:<width$}  {:<9}  {}",
            e.spec.name,
            e.spec.kind.name(),
            e.spec.summary
        );
        println!("{:<width$}  {:<9}  from {}", "", "", e.origin);
        for p in &e.spec.params {
            let default = match (&p.default, p.optional) {
                (Some(d), _) => format!(" = {}", d.to_ron()),
                (None, true) => " (optional)".into(),
                (None, false) => " (required)".into(),
            };
            println!(
                "{:<width$}    {}: {}{}  ({})",
                "",
                p.name,
                p.ty.describe(),
                default,
                p.doc
            );
        }
    }
    Ok(())
}
