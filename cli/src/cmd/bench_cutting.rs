//! `sous bench cutting`: the mean time per slice of each food of the paper's Table II, with fixed
//! DMP parameters (the "without adaptation" column) and with each food's own parameters.

use crate::cmd::common::{TreeArgs, load_and_build};
use crate::error::{CliError, CliResult};
use sous_framework::engine::TransitionKind;
use sous_framework::executor::{Executor, Progress, RunOptions, RunStatus};
use std::cell::RefCell;
use std::path::PathBuf;
use std::rc::Rc;

/// The foods of the paper's Table II, with its "without adaptation" times (s per slice).
const TABLE_II: &[(&str, f64)] = &[
    ("banana", 3.92),
    ("broccoli", 11.47),
    ("carrot", 3.98),
    ("cucumber", 5.95),
    ("cucumber_old", 3.99),
    ("jalapeno", 2.83),
    ("kiwi", 5.61),
    ("peach", 7.90),
    ("pear", 6.37),
    ("tomato", 7.89),
];

/// Arguments of `sous bench cutting`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The cutting tree; it must have the parameters `food`, `slices` and `phi_from`.
    #[arg(long, default_value = "trees/cut.ron")]
    tree: PathBuf,
    /// The robot's setup file.
    #[arg(long, default_value = crate::robot::DEFAULT_SETUP)]
    robot: PathBuf,
    /// Trials per food (1 to 1000; seeds 1, 2, …).
    #[arg(long, default_value_t = 5, value_parser = crate::values::bench_runs)]
    trials: u64,
    /// Slices per trial (1 to 100).
    #[arg(long, default_value_t = 3, value_parser = crate::values::bench_slices)]
    slices: u32,
    /// Only these foods (comma-separated); by default every food of Table II that `foods/` has.
    #[arg(long, value_delimiter = ',', value_parser = crate::values::food)]
    foods: Vec<String>,
}

/// What the trials of one food and one DMP setting gave.
#[derive(Debug, Default)]
struct Tally {
    slice_times: Vec<f64>,
    failed_runs: u64,
}

impl Tally {
    fn mean(&self) -> Option<f64> {
        (!self.slice_times.is_empty())
            .then(|| self.slice_times.iter().sum::<f64>() / self.slice_times.len() as f64)
    }
}

/// Runs one trial; returns the slicing time of each slice (from the first DMP start after the
/// previous slice came off to this slice coming off) and whether the run succeeded.
fn trial(args: &Args, food: &str, seed: u64, fixed: bool) -> Result<(Vec<f64>, bool), CliError> {
    let mut set = Vec::new();
    if fixed {
        set.push("phi_from=".to_string());
    }
    let tree_args = TreeArgs {
        tree: args.tree.clone(),
        robot: args.robot.clone(),
        set,
        food: Some(food.to_string()),
        slices: Some(args.slices),
        thickness: None,
        seed,
        plugins: Vec::new(),
    };
    let loaded = load_and_build(&tree_args, false)?;
    let backend = loaded.open_robot(&tree_args)?;
    let paths: Vec<String> = loaded.tree.leaves.iter().map(|l| l.path.clone()).collect();
    let options = RunOptions::new(300.0, loaded.description.safety.clone());
    let dmp_starts = Rc::new(RefCell::new(Vec::new()));
    let starts = Rc::clone(&dmp_starts);
    let executor = Executor::new(backend, loaded.built, paths, options)
        .map_err(CliError::BadInput)?
        .with_observer(move |p| {
            if let Progress::Leaf {
                transition, path, ..
            } = p
                && transition.kind == TransitionKind::Started
                && path.ends_with("/slice_dmp")
            {
                starts.borrow_mut().push(transition.t);
            }
        });
    let (report, _) = executor.run();
    let starts = dmp_starts.borrow();
    let mut times = Vec::new();
    let mut previous = f64::NEG_INFINITY;
    for slice in &report.slices {
        if let Some(start) = starts
            .iter()
            .copied()
            .find(|t| *t > previous && *t <= slice.t)
        {
            times.push(slice.t - start);
        }
        previous = slice.t;
    }
    Ok((times, report.status == RunStatus::Success))
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    if args.trials == 0 || args.slices == 0 {
        return Err(CliError::BadInput(
            "--trials and --slices must be positive".into(),
        ));
    }
    let foods_dir = sous_framework::build::project_root(&std::sync::Arc::from(args.tree.as_path()))
        .join("foods");
    let foods: Vec<(&str, Option<f64>)> = if args.foods.is_empty() {
        TABLE_II
            .iter()
            .filter(|(f, _)| foods_dir.join(format!("{f}.ron")).exists())
            .map(|(f, t)| (*f, Some(*t)))
            .collect()
    } else {
        args.foods
            .iter()
            .map(|f| {
                (
                    f.as_str(),
                    TABLE_II.iter().find(|(g, _)| g == f).map(|(_, t)| *t),
                )
            })
            .collect()
    };
    let bar = indicatif::ProgressBar::new(foods.len() as u64 * args.trials * 2);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} trials  {msg}")
            .map_err(|e| CliError::Failed(e.to_string()))?,
    );
    let mut rows = Vec::new();
    for (food, paper) in &foods {
        let mut fixed = Tally::default();
        let mut adapted = Tally::default();
        for seed in 1..=args.trials {
            for (tally, is_fixed) in [(&mut fixed, true), (&mut adapted, false)] {
                bar.set_message(format!("{food}, seed {seed}"));
                let (times, ok) = trial(&args, food, seed, is_fixed)?;
                tally.slice_times.extend(times);
                tally.failed_runs += u64::from(!ok);
                bar.inc(1);
            }
        }
        rows.push((*food, *paper, fixed, adapted));
    }
    bar.finish_and_clear();
    let show = |t: &Tally| {
        t.mean()
            .map(|m| format!("{m:.2}"))
            .unwrap_or_else(|| "–".into())
    };
    println!(
        "mean slicing time per slice (s, robot time), {} trials × {} slices per food",
        args.trials, args.slices
    );
    println!(
        "{:<14} {:>22} {:>18} {:>14} {:>12}",
        "food", "without adaptation", "food's own phi", "paper (w/o)", "failed runs"
    );
    for (food, paper, fixed, adapted) in &rows {
        let paper = paper
            .map(|p| format!("{p:.2}"))
            .unwrap_or_else(|| "–".into());
        println!(
            "{food:<14} {:>22} {:>18} {paper:>14} {:>12}",
            show(fixed),
            show(adapted),
            format!(
                "{} / {}",
                fixed.failed_runs + adapted.failed_runs,
                2 * args.trials
            )
        );
    }
    println!(
        "\"food's own phi\" reads phi_x, phi_z from foods/<food>.ron, standing in for FoodNet's prediction."
    );
    Ok(())
}
