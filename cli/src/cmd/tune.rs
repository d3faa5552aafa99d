//! `sous tune`: the search of each food's slicing parameters φ₁ˣ, φ₁ᶻ for the fastest reliable cut
//! on the simulator, on one machine or sharded across many, written back into the food files with
//! its provenance. The search itself is `sous-tune`'s; this is its command line, its trials and its
//! files. `docs/tuning.md` describes the method and its choices.

use crate::cmd::trial::{self, TrialSpec};
use crate::error::{CliError, CliResult};
use sous_food::{DmpParams, FoodFile, Tuning};
use sous_tune::{
    Dim, FoodAnswer, FoodStart, Input, Limits, Origin, SearchSpec, Shard, ShardFile, UnitResult,
};
use std::fmt::Display;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Seeds per candidate (`--seeds`), each an instance of the food drawn from its ranges: seeds 1 to
/// N, below the benchmark's first seed.
pub const SEEDS: (u64, u64) = (1, 100);
/// CMA-ES runs per food (`--restarts`).
pub const RESTARTS: (u32, u32) = (1, 64);
/// Generations per run (`--generations`).
pub const GENERATIONS: (u32, u32) = (1, 500);
/// Candidates per generation (`--population`): CMA-ES needs two to rank.
pub const POPULATION: (u32, u32) = (2, 256);
/// Threads (`--threads`).
pub const THREADS: (usize, usize) = (1, 1024);
/// The most trials one command may ask for, all foods together: beyond it a typo is likelier than a
/// plan (a million 1 s trials are eleven days of one core).
pub const MAX_EPISODES: u64 = 1_000_000;

/// φ₁ˣ, the lateral amplitude (cm): from straight down to 6 cm either way, where the 20 cm edge still
/// spans a food 8 cm across (the Table II foods are narrower).
pub const PHI_X: (f64, f64) = (0.0, 6.0);
/// φ₁ᶻ, the height displacement per stroke (cm): from 2 mm, below which a stroke barely sinks and
/// the tree's stall watchdog (2 mm in 6 s) fails it, to 6 cm, more than the height of the Table II
/// foods, so that one stroke can go through.
pub const PHI_Z: (f64, f64) = (0.2, 6.0);
/// Decimal places of φ (cm): 0.1 mm, below what a stroke can resolve.
pub const PHI_DECIMALS: u32 = 2;
/// Initial CMA-ES step, as a fraction of each parameter's range.
pub const SIGMA: f64 = 0.25;
/// Largest error of a slice's thickness (m).
pub const TOLERANCE_M: f64 = 0.001;

/// Arguments of `sous tune`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The food to tune.
    #[arg(long, value_parser = crate::values::food, conflicts_with_all = ["foods", "merge"])]
    food: Option<String>,
    /// Foods to tune: `all` (every cuttable food of `foods/`) or a comma-separated list.
    #[arg(long, value_delimiter = ',', conflicts_with = "merge")]
    foods: Vec<String>,
    /// The cutting tree; it must have the parameters `food`, `slices`, `thickness` and `phi_from`.
    #[arg(long, default_value = "trees/cut.ron")]
    tree: PathBuf,
    /// The simulator's setup file.
    #[arg(long, default_value = crate::robot::DEFAULT_SETUP)]
    robot: PathBuf,
    /// Slices per trial (1 to 100).
    #[arg(long, default_value_t = 2, value_parser = crate::values::bench_slices)]
    slices: u32,
    /// Slice thickness (m, 0.001 to 0.5); by default the tree's.
    #[arg(long, allow_negative_numbers = true, value_parser = crate::values::thickness)]
    thickness: Option<f64>,
    /// Seeds each candidate is tried on (1 to 100): seeds 1..=N.
    #[arg(long, default_value_t = 3, value_parser = seeds)]
    seeds: u64,
    /// Independent CMA-ES runs per food (1 to 64): the first starts at the food's φ, the second at
    /// the DMP's own, the others spread over the bounds.
    #[arg(long, default_value_t = 2, value_parser = restarts)]
    restarts: u32,
    /// Generations per run (1 to 500).
    #[arg(long, default_value_t = 8, value_parser = generations)]
    generations: u32,
    /// Candidates per generation (2 to 256); 6 is CMA-ES's default for two parameters.
    #[arg(long, default_value_t = 6, value_parser = population)]
    population: u32,
    /// Trials run in parallel (1 to 1024); by default one per core. The answer does not depend on it.
    #[arg(long, value_parser = threads)]
    threads: Option<usize>,
    /// Run shard K of N (1 <= K <= N) of the search, and write its results to `--out` or
    /// `--shard-out`; `--merge` combines the N files.
    #[arg(long, value_name = "K/N", value_parser = shard, conflicts_with = "merge")]
    shard: Option<Shard>,
    /// Write the results (of the shard, or of the whole search) to DIR/tune-shard-K-of-N.json.
    #[arg(long, value_name = "DIR", conflicts_with = "merge")]
    out: Option<PathBuf>,
    /// Write the results (of the shard, or of the whole search) to FILE.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["out", "merge"])]
    shard_out: Option<PathBuf>,
    /// Combine the result files of every shard of one search into its answer, as if one machine had
    /// run it; the search's flags come from the files.
    #[arg(long, value_name = "FILES", num_args = 1.., conflicts_with_all = ["slices", "thickness", "seeds", "restarts", "generations", "population", "threads"])]
    merge: Vec<PathBuf>,
    /// Print the answer only; leave the food files as they are.
    #[arg(long, alias = "no-write")]
    dry_run: bool,
    /// Write the answer as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

/// A whole number within `[min, max]` (the style of `crate::values`).
fn whole<T: FromStr + PartialOrd + Display + Copy>(
    s: &str,
    (min, max): (T, T),
) -> Result<T, String> {
    match s.trim().parse::<T>() {
        Ok(v) if v >= min && v <= max => Ok(v),
        Ok(_) => Err(format!(
            "must be a whole number within {min}..={max}, got {s}"
        )),
        Err(_) => Err(format!("`{s}` is not a whole number within {min}..={max}")),
    }
}

fn seeds(s: &str) -> Result<u64, String> {
    whole(s, SEEDS)
}

fn restarts(s: &str) -> Result<u32, String> {
    whole(s, RESTARTS)
}

fn generations(s: &str) -> Result<u32, String> {
    whole(s, GENERATIONS)
}

fn population(s: &str) -> Result<u32, String> {
    whole(s, POPULATION)
}

/// `--threads` of `tune` and `bench cutting`.
pub fn threads(s: &str) -> Result<usize, String> {
    whole(s, THREADS)
}

fn shard(s: &str) -> Result<Shard, String> {
    s.parse().map_err(|e: sous_tune::ShardError| e.to_string())
}

/// A rayon pool of `threads` threads, one per core by default.
pub fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, CliError> {
    let n = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| CliError::Failed(format!("cannot start {n} threads: {e}")))
}

/// A progress bar on stderr.
pub fn progress_bar(len: u64, what: &str) -> Result<indicatif::ProgressBar, CliError> {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what}  {{elapsed}} (eta {{eta}})"
        ))
        .map_err(|e| CliError::Failed(e.to_string()))?,
    );
    Ok(bar)
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    if !args.merge.is_empty() {
        return merge(&args);
    }
    let spec = spec(&args)?;
    let shard = args.shard.unwrap_or(Shard::ALL);
    if args.shard.is_some() && args.out.is_none() && args.shard_out.is_none() {
        return Err(CliError::BadInput(
            "--shard: a shard's results must go to a file (--out DIR or --shard-out FILE) for --merge"
                .into(),
        ));
    }
    let units = shard.units(&spec);
    let per_food = spec.max_episodes_per_food();
    let most: u64 = units
        .iter()
        .map(|u| {
            let seeds = spec.seeds.len() as u64;
            seeds * u64::from(spec.generations) * u64::from(spec.population)
                + if u.restart == 0 { seeds } else { 0 }
        })
        .sum();
    let pool = pool(args.threads)?;
    println!(
        "{}: {} food{}, {} restart{} × {} generations × {} candidates × {} seed{} + {} for the current φ: at most {per_food} trials per food{}, on {} thread{}",
        spec.command,
        spec.foods.len(),
        plural(spec.foods.len()),
        spec.restarts,
        plural(spec.restarts as usize),
        spec.generations,
        spec.population,
        spec.seeds.len(),
        plural(spec.seeds.len()),
        spec.seeds.len(),
        if args.shard.is_some() {
            format!(
                "; shard {shard} runs {} of {} units (food × restart), at most {most} trials",
                units.len(),
                spec.units().len()
            )
        } else {
            String::new()
        },
        pool.current_num_threads(),
        plural(pool.current_num_threads()),
    );
    let bar = progress_bar(most, "trials")?;
    let wall = std::time::Instant::now();
    let evaluate = |food: &str, x: &[f64], seed: u64| evaluate(&args, &spec, food, x, seed);
    let results = pool
        .install(|| sous_tune::run_units(&spec, &units, &evaluate, &|| bar.inc(1)))
        .map_err(|e| CliError::BadInput(e.to_string()))?;
    bar.finish_and_clear();
    let episodes: u64 = results.iter().map(|r| r.episodes).sum();
    println!(
        "{episodes} trials in {:.1} s wall time",
        wall.elapsed().as_secs_f64()
    );
    let file = match (&args.out, &args.shard_out) {
        (_, Some(f)) => Some(f.clone()),
        (Some(dir), None) => {
            std::fs::create_dir_all(dir)
                .map_err(|e| CliError::Failed(format!("{}: cannot create: {e}", dir.display())))?;
            Some(dir.join(format!(
                "tune-shard-{}-of-{}.json",
                shard.index, shard.count
            )))
        }
        (None, None) => None,
    };
    if let Some(path) = &file {
        let text = ShardFile::new(spec.clone(), shard, results.clone()).to_json();
        std::fs::write(path, text + "\n")
            .map_err(|e| CliError::Failed(format!("{}: cannot write: {e}", path.display())))?;
        println!("results written to {}", path.display());
    }
    if args.shard.is_some() {
        for r in &results {
            println!(
                "{} restart {}: {} trials, best {}",
                r.food,
                r.restart,
                r.episodes,
                r.best
                    .as_ref()
                    .map(|b| format!("φ {} at {:.3} s/slice", phi(&b.x), b.score.value))
                    .unwrap_or_else(|| "none feasible".into())
            );
        }
        return Ok(());
    }
    finish(&args, &spec, &results, &project_root(&args.tree))
}

/// `--merge`: the answer from the shards' files.
fn merge(args: &Args) -> CliResult {
    let mut files = Vec::new();
    for path in &args.merge {
        let f = ShardFile::read(path).map_err(|e| CliError::BadInput(e.to_string()))?;
        files.push((path.clone(), f));
    }
    let (spec, results) =
        sous_tune::merge(&files).map_err(|e| CliError::BadInput(e.to_string()))?;
    let root = project_root(&args.tree);
    // The food files are about to be written: they must be those the shards started from.
    for input in &spec.inputs {
        let path = root.join(&input.path);
        let bytes = std::fs::read(&path)
            .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", path.display())))?;
        if Input::new(&input.path, &bytes) != *input {
            return Err(CliError::BadInput(format!(
                "{}: changed since the shards ran (its hash differs from the one they recorded)",
                path.display()
            )));
        }
    }
    println!(
        "{}: {} shard files, {} units",
        spec.command,
        files.len(),
        results.len()
    );
    finish(args, &spec, &results, &root)
}

/// The answer: printed, as JSON when asked, written into the food files unless `--dry-run`.
fn finish(args: &Args, spec: &SearchSpec, results: &[UnitResult], root: &Path) -> CliResult {
    let answers = sous_tune::answer(spec, results);
    print_table(&answers);
    if let Some(path) = &args.json {
        let json = serde_json::json!({ "spec": spec, "answers": answers });
        let text = serde_json::to_string_pretty(&json)
            .map_err(|e| CliError::Failed(format!("cannot write JSON: {e}")))?;
        std::fs::write(path, text + "\n")
            .map_err(|e| CliError::Failed(format!("{}: cannot write: {e}", path.display())))?;
    }
    let infeasible: Vec<&str> = answers
        .iter()
        .filter(|a| a.after.is_none())
        .map(|a| a.food.as_str())
        .collect();
    if !args.dry_run {
        let date = today_utc();
        for (a, f) in answers.iter().zip(&spec.foods) {
            if a.after.is_some() {
                let path = root.join(&f.file);
                write_back(&path, spec, a, &date)?;
                println!("{}: φ written", path.display());
            }
        }
    }
    if infeasible.is_empty() {
        Ok(())
    } else {
        Err(CliError::Failed(format!(
            "no φ cut every trial within the constraints for: {} (their files are unchanged)",
            infeasible.join(", ")
        )))
    }
}

/// One trial of candidate `x` on `seed`.
fn evaluate(
    args: &Args,
    spec: &SearchSpec,
    food: &str,
    x: &[f64],
    seed: u64,
) -> Result<sous_tune::Episode, String> {
    let t = TrialSpec {
        tree: &args.tree,
        robot: &args.robot,
        food,
        slices: spec.limits.slices,
        thickness: args.thickness,
        seed,
        set: &[],
        phi: Some([x[0], x[1]]),
    };
    trial::run(&t).map(|t| t.episode).map_err(|e| e.to_string())
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

fn phi(x: &[f64]) -> String {
    format!("({:.2}, {:.2})", x[0], x[1])
}

/// The folder above `robots/` of a tree file.
fn project_root(tree: &Path) -> PathBuf {
    sous_framework::build::project_root(&std::sync::Arc::from(tree))
}

/// The search a command asks for, with every input read and hashed.
fn spec(args: &Args) -> Result<SearchSpec, CliError> {
    let root = project_root(&args.tree);
    let foods = foods(args, &root)?;
    let most = foods.len() as u64
        * args.seeds
        * (1 + u64::from(args.restarts) * u64::from(args.generations) * u64::from(args.population));
    if most > MAX_EPISODES {
        return Err(CliError::BadInput(format!(
            "the search would run up to {most} trials (at most {MAX_EPISODES}): fewer foods, seeds, restarts, generations or candidates"
        )));
    }
    let rel = |p: &Path| -> String {
        let abs = p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
        let root = root.canonicalize().unwrap_or_else(|_| root.clone());
        abs.strip_prefix(&root)
            .map(|r| r.display().to_string())
            .unwrap_or_else(|_| p.display().to_string())
    };
    let mut inputs = Vec::new();
    let mut starts = Vec::new();
    let mut thickness = None;
    let mut max_force = None;
    for food in &foods {
        let probe = TrialSpec {
            tree: &args.tree,
            robot: &args.robot,
            food,
            slices: args.slices,
            thickness: args.thickness,
            seed: 1,
            set: &[],
            phi: None,
        };
        let facts = trial::facts(&probe)?;
        let Some(file) = facts.phi_from.clone() else {
            return Err(CliError::BadInput(format!(
                "{}: the tree's `phi_from` names no food file for {food}: tune writes φ into it",
                args.tree.display()
            )));
        };
        let path = root.join(&file);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", path.display())))?;
        let parsed =
            FoodFile::from_str(&text, &path).map_err(|e| CliError::BadInput(e.to_string()))?;
        inputs.push(Input::new(&file, text.as_bytes()));
        starts.push(FoodStart {
            name: food.clone(),
            file,
            start: vec![parsed.dmp.phi_x, parsed.dmp.phi_z],
        });
        thickness = Some(facts.thickness);
        if max_force.is_none() {
            let sim = sous_sim::SimSetup::from_file(&args.robot)
                .map_err(|e| CliError::BadInput(format!("{}: {e}", args.robot.display())))?;
            max_force = Some(sim.safety.max_force);
        }
    }
    // The tree with the files beside it (its includes), the setup with its URDF, and the DMP: what
    // a trial reads besides the food.
    let mut others = Vec::new();
    for (file, exts) in [(&args.tree, &["ron"][..]), (&args.robot, &["ron", "urdf"][..])] {
        let dir = file.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let entries = std::fs::read_dir(dir)
            .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", dir.display())))?;
        for e in entries.flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| exts.iter().any(|e| x == *e)) {
                others.push(p);
            }
        }
        if !others.iter().any(|p| p.file_name() == file.file_name()) {
            others.push(file.clone());
        }
    }
    others.push(root.join(sous_slice_dmp::skill::DEFAULT_DMP));
    let mut others: Vec<(String, PathBuf)> = others.into_iter().map(|p| (rel(&p), p)).collect();
    others.sort();
    others.dedup_by(|a, b| a.0 == b.0);
    for (name, path) in others {
        let bytes = std::fs::read(&path)
            .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", path.display())))?;
        inputs.push(Input::new(&name, &bytes));
    }
    let dmp = trial::dmp_phi(&root)?;
    let mut command = format!(
        "sous tune {}",
        match &foods[..] {
            [one] => format!("--food {one}"),
            many => format!("--foods {}", many.join(",")),
        }
    );
    command += &format!(" --tree {} --robot {}", rel(&args.tree), rel(&args.robot));
    command += &format!(" --slices {}", args.slices);
    if let Some(t) = args.thickness {
        command += &format!(" --thickness {}", sous_api::format_float(t));
    }
    command += &format!(
        " --seeds {} --restarts {} --generations {} --population {}",
        args.seeds, args.restarts, args.generations, args.population
    );
    Ok(SearchSpec {
        command,
        version: env!("CARGO_PKG_VERSION").to_string(),
        inputs,
        foods: starts,
        dims: vec![
            Dim {
                name: "phi_x".into(),
                lo: PHI_X.0,
                hi: PHI_X.1,
                decimals: PHI_DECIMALS,
            },
            Dim {
                name: "phi_z".into(),
                lo: PHI_Z.0,
                hi: PHI_Z.1,
                decimals: PHI_DECIMALS,
            },
        ],
        starts: vec![dmp.to_vec()],
        restarts: args.restarts,
        generations: args.generations,
        population: args.population,
        sigma: SIGMA,
        seeds: (1..=args.seeds).collect(),
        limits: Limits {
            slices: args.slices,
            thickness_m: thickness.unwrap_or(0.01),
            tolerance_m: TOLERANCE_M,
            max_force_n: max_force.unwrap_or(f64::INFINITY),
            penalty_s: trial::TRIAL_PER_SLICE_S,
        },
    })
}

/// `--food`, or `--foods all|LIST`: names checked, files present, `all` the cuttable ones.
fn foods(args: &Args, root: &Path) -> Result<Vec<String>, CliError> {
    let dir = root.join("foods");
    let named: Vec<String> = match (&args.food, &args.foods[..]) {
        (Some(f), _) => vec![f.clone()],
        (None, [all]) if all == "all" => {
            let mut all = Vec::new();
            let entries = std::fs::read_dir(&dir)
                .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", dir.display())))?;
            for e in entries.flatten() {
                let p = e.path();
                if p.extension().is_some_and(|x| x == "ron") {
                    let f =
                        FoodFile::from_file(&p).map_err(|e| CliError::BadInput(e.to_string()))?;
                    if f.cuttable {
                        all.push(f.name);
                    }
                }
            }
            all.sort();
            all
        }
        (None, []) => {
            return Err(CliError::BadInput(
                "which food? --food F, or --foods all|A,B,…".into(),
            ));
        }
        (None, list) => list.to_vec(),
    };
    let mut out: Vec<String> = Vec::new();
    for f in named {
        crate::values::food(&f).map_err(|e| CliError::BadInput(format!("--foods {f}: {e}")))?;
        let path = dir.join(format!("{f}.ron"));
        let file = FoodFile::from_file(&path)
            .map_err(|e| CliError::BadInput(format!("unknown food `{f}`: {e}")))?;
        if !file.cuttable {
            return Err(CliError::BadInput(format!(
                "{f}: its food file marks it uncuttable (`cuttable: false`): no φ cuts it"
            )));
        }
        if out.contains(&f) {
            return Err(CliError::BadInput(format!("--foods: {f} is named twice")));
        }
        out.push(f);
    }
    Ok(out)
}

fn print_table(answers: &[FoodAnswer]) {
    println!(
        "{:<14} {:>14} {:>14} {:>22} {:>8} {:>9}  from",
        "food", "φ before (cm)", "φ after (cm)", "s/slice before → after", "trials", "failures"
    );
    for a in answers {
        let before = a
            .before_score
            .as_ref()
            .map(|s| {
                if s.feasible {
                    format!("{:.3}", s.value)
                } else {
                    format!("({} fail)", s.failures)
                }
            })
            .unwrap_or_else(|| "–".into());
        let after = a
            .after
            .as_ref()
            .map(|e| format!("{:.3}", e.score.value))
            .unwrap_or_else(|| "none".into());
        println!(
            "{:<14} {:>14} {:>14} {:>22} {:>8} {:>9}  {}",
            a.food,
            phi(&a.before),
            a.after
                .as_ref()
                .map(|e| phi(&e.x))
                .unwrap_or_else(|| "–".into()),
            format!("{before} → {after}"),
            a.episodes,
            a.failed_episodes,
            match a.origin {
                Some(Origin::Before) => "kept (nothing beat it)".to_string(),
                Some(Origin::Restart(r)) => format!("restart {r}"),
                None => "no feasible φ".to_string(),
            }
        );
    }
}

/// Writes the answer for one food into its file: the `DmpParams(…)` entry replaced, the rest kept.
fn write_back(path: &Path, spec: &SearchSpec, a: &FoodAnswer, date: &str) -> CliResult {
    let Some(after) = &a.after else {
        return Ok(());
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", path.display())))?;
    let old = FoodFile::from_str(&text, path).map_err(|e| CliError::BadInput(e.to_string()))?;
    let dmp = DmpParams {
        phi_x: after.x[0],
        phi_z: after.x[1],
        source: "sous tune: the fastest φ found that cut every trial within the constraints (see `tuned`)".into(),
        tuned: Some(Tuning {
            command: spec.command.clone(),
            seeds: spec.seeds.clone(),
            slices: spec.limits.slices,
            restarts: spec.restarts,
            generations: spec.generations,
            population: spec.population,
            episodes: a.episodes,
            objective: after.score.value,
            before: (a.before[0], a.before[1]),
            before_objective: a
                .before_score
                .as_ref()
                .filter(|s| s.feasible)
                .map(|s| s.value),
            previous_source: old
                .dmp
                .tuned
                .as_ref()
                .map_or(old.dmp.source.clone(), |t| t.previous_source.clone()),
            date: date.to_string(),
            sous: spec.version.clone(),
        }),
    };
    let edited = sous_tune::food_file::replace_dmp(&text, &dmp, path)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    // Written beside and renamed over, so that an interrupted write leaves the old file.
    let tmp = path.with_extension("ron.tune-tmp");
    std::fs::write(&tmp, edited)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| CliError::Failed(format!("{}: cannot write: {e}", path.display())))
}

/// Today's date in UTC, `YYYY-MM-DD` (the civil-from-days algorithm of H. Hinnant's date library).
fn today_utc() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}
