//! `sous bench`: measured speed of sous's parts, printed as tables.

use crate::error::{CliError, CliResult};
use sous_framework::bench::{Shape, measure};

/// Arguments of `sous bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Debug, clap::Subcommand)]
enum What {
    /// Tick overhead of the tree engine (ns per node per tick).
    Tree(TreeArgs),
    /// Real-time factor of the simulator over a full cutting episode.
    Sim(crate::cmd::bench_sim::Args),
    /// Mean time per slice of the foods of the paper's Table II, with fixed DMP parameters.
    Cutting(crate::cmd::bench_cutting::Args),
}

#[derive(Debug, clap::Args)]
struct TreeArgs {
    /// Leaves per tree (1 to 10000).
    #[arg(long, default_value_t = 100, value_parser = crate::values::bench_nodes)]
    nodes: usize,
    /// Ticks per repeat (1 to 10000000).
    #[arg(long, default_value_t = 100_000, value_parser = crate::values::bench_ticks)]
    ticks: usize,
    /// Repeats (1 to 100); the median is printed.
    #[arg(long, default_value_t = 5, value_parser = crate::values::bench_repeats)]
    repeats: usize,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    match args.what {
        What::Tree(t) => {
            println!(
                "{:<34} {:>12}",
                format!("shape (N = {})", t.nodes),
                "ns per node"
            );
            for (name, shape) in [
                ("A: sequence, completes each tick", Shape::Sequence),
                ("B: reactive, one Running leaf", Shape::Reactive),
            ] {
                let ns = measure(shape, t.nodes, t.ticks, t.repeats).map_err(CliError::Failed)?;
                println!("{name:<34} {ns:>12.2}");
            }
            println!(
                "median of {} repeats of {} ticks, wall time on one thread",
                t.repeats, t.ticks
            );
            Ok(())
        }
        What::Sim(s) => crate::cmd::bench_sim::run(s),
        What::Cutting(c) => crate::cmd::bench_cutting::run(c),
    }
}
