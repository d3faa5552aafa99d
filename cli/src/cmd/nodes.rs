//! `sous nodes`: every registered node kind, with its origin and parameters.

use crate::error::CliResult;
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
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    let registry = crate::packages::registry(&args.plugins)?;
    if args.markdown {
        print!("{}", registry.markdown());
        return Ok(());
    }
    let width = registry.entries().iter().map(|e| e.spec.name.len()).max().unwrap_or(10);
    for e in registry.entries() {
        println!("{:<width$}  {:<9}  {}", e.spec.name, e.spec.kind.name(), e.spec.summary);
        println!("{:<width$}  {:<9}  from {}", "", "", e.origin);
        for p in &e.spec.params {
            let default = match (&p.default, p.optional) {
                (Some(d), _) => format!(" = {}", d.to_ron()),
                (None, true) => " (optional)".into(),
                (None, false) => " (required)".into(),
            };
            println!("{:<width$}    {}: {}{}  ({})", "", p.name, p.ty.describe(), default, p.doc);
        }
    }
    Ok(())
}
