//! `sous validate`: loads a tree, its includes, its plugins and every node's parameters, and reports
//! every problem at once. It checks the tree against the setup file's description of the robot and
//! connects to nothing: no robot is reached and no simulation starts.

use crate::cmd::common::{TreeArgs, load_and_build};
use crate::error::CliResult;

/// Arguments of `sous validate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    tree: TreeArgs,
    /// Print the tree as Graphviz DOT instead of a verdict.
    #[arg(long)]
    dot: bool,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    let loaded = load_and_build(&args.tree, true)?;
    if args.dot {
        print!("{}", sous_framework::dot::to_dot(&loaded.tree));
        return Ok(());
    }
    let t = &loaded.tree;
    println!(
        "{}: valid ({} nodes, {} leaves, {} monitors, {} sensors, on {})",
        t.file.display(),
        loaded.built.engine.node_count(),
        t.leaves.len(),
        t.monitors.len(),
        t.sensors.len(),
        loaded.setup.display()
    );
    Ok(())
}
