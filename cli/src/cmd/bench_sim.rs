//! `sous bench sim`: the real-time factor of full simulated cutting episodes (both arms, the cutting
//! physics, the wrench estimate and every microphone), on one thread.

use crate::error::{CliError, CliResult};
use std::path::PathBuf;

/// Arguments of `sous bench sim`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The simulator setup file.
    #[arg(long, default_value = "robots/sim.ron")]
    pub setup: PathBuf,
    /// The food to cut.
    #[arg(long, default_value = "cucumber", value_parser = crate::values::food)]
    pub food: String,
    /// Slices per episode (1 to 100).
    #[arg(long, default_value_t = 3, value_parser = crate::values::bench_slices)]
    pub slices: u32,
    /// Slice thickness (m, 0.001 to 0.5).
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true, value_parser = crate::values::thickness)]
    pub thickness: f64,
    /// Episodes to run (1 to 1000; seeds `seed`, `seed + 1`, …).
    #[arg(long, default_value_t = 3, value_parser = crate::values::bench_runs)]
    pub runs: u64,
    /// First seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    let plan = sous_sim::scripted::CutPlan {
        thickness: args.thickness,
        slices: args.slices as usize,
        ..Default::default()
    };
    println!(
        "{:>4} {:>10} {:>7} {:>9} {:>9} {:>8} {:>9}",
        "run", "food", "slices", "sim (s)", "wall (s)", "mics", "× real"
    );
    let mut factors = Vec::new();
    for i in 0..args.runs {
        let options = sous_sim::SimOptions {
            seed: args.seed.wrapping_add(i),
            food: Some(args.food.clone()),
            ..Default::default()
        };
        let r = sous_sim::bench::real_time_factor(&args.setup, &options, plan, 120.0)
            .map_err(|e| CliError::BadInput(e.to_string()))?;
        println!(
            "{:>4} {:>10} {:>7} {:>9.2} {:>9.3} {:>8} {:>9.0}",
            i + 1,
            r.food,
            r.slices,
            r.sim_seconds,
            r.wall_seconds,
            r.channels,
            r.real_time_factor
        );
        factors.push(r.real_time_factor);
    }
    factors.sort_by(f64::total_cmp);
    let median = factors[factors.len() / 2];
    println!("median real-time factor: {median:.0}× (one thread)");
    Ok(())
}
