//! `sous nodes`: every registered node kind, with its origin and parameters.

use crate::error::{CliError, CliResult};
use std::path::PathBuf;

/// Arguments of `sous nodes`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Load a plugin library (repeatable).
    #[arg(long = "plugin", value_name = "PATH")]
    plugins: Vec<PathBuf>,
    /// Print the documentation of every node kind as Markdown.
    #[arg(long)]
    markdown: bool,
    /// Check every entry's schema (docs present, defaults of the right type); exit 1 on a problem.
    #[arg(long)]
    check: bool,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    let registry = crate::packages::registry(&args.plugins)?;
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
