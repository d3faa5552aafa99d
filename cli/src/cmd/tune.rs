//! `sous tune`: the search of each food's slicing parameters φ₁ˣ, φ₁ᶻ for the fastest reliable cut
//! on the simulator, on one machine or sharded across many, written back into the food files with
//! its provenance. The search itself is `sous-tune`'s; this is its command line, its trials and its
//! files. `docs/tuning.md` describes the method and its choices.

use crate::cmd::trial::{self, TrialSpec};
use crate::error::{CliError, CliResult};
use sous_food::{DmpParams, FoodFile, Tuning};
use sous_tune::{
    Dim, FoodAnswer, FoodStart, Input, Limits, Origin, SearchSpec, Shard, ShardFile, Unit,
    UnitResult,
};
use std::path::{Path, PathBuf};

/// The most trials one command may ask for, all foods together: beyond it a typo is likelier than a
/// plan (a million 1 s trials are eleven days of one core).
pub const MAX_EPISODES: u64 = 1_000_000;

/// φ₁ˣ, the lateral amplitude (cm): from straight down to 6 cm either way, where the 20 cm edge still
/// spans a food 8 cm across (the Table II foods are narrower).
pub const PHI_X: (f64, f64) = (0.0, 6.0);
/// φ₁ᶻ, the height displacement per stroke (cm): from 2 mm, below which a stroke barely sinks and
/// the tree's stall watchdog (2 mm in 6 s) fails it, to the most a DMP file accepts (10 cm). A
/// stroke's duration is fixed, so a deeper one is a faster descent: with 6 cm as the top the
/// search ended there for carrot, and the force limit, not a bound, should say how fast.
pub const PHI_Z: (f64, f64) = (0.2, sous_slice_dmp::dmp::limits::PHI_CM);
/// Decimal places of φ (cm): 0.1 mm, below what a stroke can resolve.
pub const PHI_DECIMALS: u32 = 2;
/// Initial CMA-ES step, as a fraction of each parameter's range.
pub const SIGMA: f64 = 0.25;
/// The peak force a tuned φ may reach on the search's seeds, as a fraction of the setup's safety
/// limit: the food instances of other seeds push harder now and then (a φ tuned to stay below
/// 50 N on three seeds reached 55 N on one of five others), and a φ must not bring a run to a
/// safety stop.
pub const FORCE_MARGIN: f64 = 0.8;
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
    #[arg(long, default_value_t = 3, value_parser = crate::values::tune_seeds)]
    seeds: u64,
    /// Independent CMA-ES runs per food (1 to 64): the first starts at the food's φ, the second at
    /// the DMP's own, the others spread over the bounds.
    #[arg(long, default_value_t = 2, value_parser = crate::values::restarts)]
    restarts: u32,
    /// Generations per run (1 to 500).
    #[arg(long, default_value_t = 8, value_parser = crate::values::generations)]
    generations: u32,
    /// Candidates per generation (2 to 256); 6 is CMA-ES's default for two parameters.
    #[arg(long, default_value_t = 6, value_parser = crate::values::population)]
    population: u32,
    /// Trials run in parallel (1 to 1024); by default one per core. The answer does not depend on it.
    #[arg(long, value_parser = crate::values::threads)]
    threads: Option<usize>,
    /// Run shard K of N (1 <= K <= N) of the search, and write its results to `--out` or
    /// `--shard-out`; `--merge` combines the N files.
    #[arg(long, value_name = "K/N", value_parser = crate::values::shard, conflicts_with = "merge")]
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

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    if !args.merge.is_empty() {
        return merge(&args);
    }
    let spec = spec(&args)?;
    let shard = args.shard.unwrap_or(Shard::ALL);
    let file = results_file(&args, shard)?;
    let units = shard.units(&spec);
    let pool = trial::pool(args.threads)?;
    let most = print_plan(&args, &spec, shard, &units, pool.current_num_threads());
    let bar = trial::progress_bar(most, "trials")?;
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
    if let Some(path) = &file {
        let text = ShardFile::new(spec.clone(), shard, results.clone()).to_json();
        trial::write_file(path, text + "\n")?;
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

/// Where the results go (`--out DIR` or `--shard-out FILE`), with the folder made; a shard must
/// name one, because its results are for `--merge`.
fn results_file(args: &Args, shard: Shard) -> Result<Option<PathBuf>, CliError> {
    match (&args.out, &args.shard_out) {
        (_, Some(f)) => Ok(Some(f.clone())),
        (Some(dir), None) => {
            std::fs::create_dir_all(dir)
                .map_err(|e| CliError::Failed(format!("{}: cannot create: {e}", dir.display())))?;
            Ok(Some(dir.join(format!(
                "tune-shard-{}-of-{}.json",
                shard.index, shard.count
            ))))
        }
        (None, None) if args.shard.is_some() => Err(CliError::BadInput(
            "--shard: a shard's results must go to a file (--out DIR or --shard-out FILE) for --merge"
                .into(),
        )),
        (None, None) => Ok(None),
    }
}

/// Prints the budget before anything runs, and returns the most trials this run (or shard) takes.
fn print_plan(args: &Args, spec: &SearchSpec, shard: Shard, units: &[Unit], threads: usize) -> u64 {
    let seeds = spec.seeds.len() as u64;
    let most: u64 = units
        .iter()
        .map(|u| {
            seeds * u64::from(spec.generations) * u64::from(spec.population)
                + if u.restart == 0 { seeds } else { 0 }
        })
        .sum();
    let sharded = if args.shard.is_some() {
        format!(
            "; shard {shard} runs {} of {} units (food × restart), at most {most} trials",
            units.len(),
            spec.units().len()
        )
    } else {
        String::new()
    };
    println!(
        "{}: {} food{}, {} restart{} × {} generations × {} candidates × {seeds} seed{} + {seeds} for the current φ: at most {} trials per food{sharded}, on {threads} thread{}",
        spec.command,
        spec.foods.len(),
        plural(spec.foods.len()),
        spec.restarts,
        plural(spec.restarts as usize),
        spec.generations,
        spec.population,
        plural(seeds as usize),
        spec.max_episodes_per_food(),
        plural(threads),
    );
    most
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
    let first = args.merge.first().map_or(Path::new(""), |p| p.as_path());
    let dims: Vec<&str> = spec.dims.iter().map(|d| d.name.as_str()).collect();
    if dims != ["phi_x", "phi_z"] {
        return Err(CliError::BadInput(format!(
            "{}: searches {dims:?}, where this sous writes [\"phi_x\", \"phi_z\"]",
            first.display()
        )));
    }
    if let Some(f) = spec
        .foods
        .iter()
        .find(|f| !spec.inputs.iter().any(|i| i.path == f.file))
    {
        return Err(CliError::BadInput(format!(
            "{}: the food file of {} ({}) is not among the files the search read",
            first.display(),
            f.name,
            f.file
        )));
    }
    // The food files are about to be written: they must be those the shards started from.
    for input in &spec.inputs {
        let path = root.join(&input.path);
        let bytes = read_bytes(&path)?;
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
        trial::write_json(
            path,
            &serde_json::json!({ "spec": spec, "answers": answers }),
        )?;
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
    let rel = Relative::new(&root);
    let (mut inputs, starts, thickness) = food_starts(args, &root, &foods)?;
    inputs.extend(setup_inputs(args, &root, &rel)?);
    let sim = sous_sim::SimSetup::from_file(&args.robot)
        .map_err(|e| CliError::BadInput(format!("{}: {e}", args.robot.display())))?;
    let dmp = trial::dmp_phi(&root)?;
    let dim = |name: &str, (lo, hi): (f64, f64)| Dim {
        name: name.into(),
        lo,
        hi,
        decimals: PHI_DECIMALS,
    };
    Ok(SearchSpec {
        command: command_line(args, &foods, &rel),
        version: env!("CARGO_PKG_VERSION").to_string(),
        inputs,
        foods: starts,
        dims: vec![dim("phi_x", PHI_X), dim("phi_z", PHI_Z)],
        starts: vec![dmp.to_vec()],
        restarts: args.restarts,
        generations: args.generations,
        population: args.population,
        sigma: SIGMA,
        seeds: (1..=args.seeds).collect(),
        limits: Limits {
            slices: args.slices,
            thickness_m: thickness,
            tolerance_m: TOLERANCE_M,
            max_force_n: FORCE_MARGIN * sim.safety.max_force,
            penalty_s: trial::TRIAL_PER_SLICE_S,
        },
    })
}

/// Paths as the project names them: relative to its root where they lie inside it, so that a
/// command and its hashes read the same on every machine that has the checkout elsewhere.
struct Relative {
    root: PathBuf,
}

impl Relative {
    fn new(root: &Path) -> Relative {
        Relative {
            root: root.canonicalize().unwrap_or_else(|_| root.to_path_buf()),
        }
    }

    fn of(&self, p: &Path) -> String {
        let abs = p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
        abs.strip_prefix(&self.root)
            .map(|r| r.display().to_string())
            .unwrap_or_else(|_| p.display().to_string())
    }
}

/// Each food's file (hashed) and current φ, and the thickness the tree asks for.
fn food_starts(
    args: &Args,
    root: &Path,
    foods: &[String],
) -> Result<(Vec<Input>, Vec<FoodStart>, f64), CliError> {
    let mut inputs = Vec::new();
    let mut starts = Vec::new();
    let mut thickness = None;
    for food in foods {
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
        let text = read_text(&path)?;
        let parsed =
            FoodFile::from_str(&text, &path).map_err(|e| CliError::BadInput(e.to_string()))?;
        inputs.push(Input::new(&file, text.as_bytes()));
        starts.push(FoodStart {
            name: food.clone(),
            file,
            start: vec![parsed.dmp.phi_x, parsed.dmp.phi_z],
        });
        thickness = Some(facts.thickness);
    }
    let thickness = thickness.ok_or_else(|| CliError::BadInput("no food to tune".into()))?;
    Ok((inputs, starts, thickness))
}

/// What a trial reads besides the food, hashed: the tree with the files beside it (its includes),
/// the setup with its URDF, and the DMP.
fn setup_inputs(args: &Args, root: &Path, rel: &Relative) -> Result<Vec<Input>, CliError> {
    let mut files = Vec::new();
    for (file, exts) in [
        (&args.tree, &["ron"][..]),
        (&args.robot, &["ron", "urdf"][..]),
    ] {
        let dir = file
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let entries = std::fs::read_dir(dir)
            .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", dir.display())))?;
        for e in entries.flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| exts.iter().any(|e| x == *e)) {
                files.push(p);
            }
        }
        if !files.iter().any(|p| p.file_name() == file.file_name()) {
            files.push(file.clone());
        }
    }
    files.push(root.join(sous_slice_dmp::skill::DEFAULT_DMP));
    let mut named: Vec<(String, PathBuf)> = files.into_iter().map(|p| (rel.of(&p), p)).collect();
    named.sort();
    named.dedup_by(|a, b| a.0 == b.0);
    named
        .into_iter()
        .map(|(name, path)| {
            let bytes = read_bytes(&path)?;
            Ok(Input::new(&name, &bytes))
        })
        .collect()
}

/// The command that runs this search again, without its sharding and output flags: the provenance
/// written into the food files, and what every shard of one search must agree on.
fn command_line(args: &Args, foods: &[String], rel: &Relative) -> String {
    let mut command = match foods {
        [one] => format!("sous tune --food {one}"),
        many => format!("sous tune --foods {}", many.join(",")),
    };
    command += &format!(
        " --tree {} --robot {} --slices {}",
        rel.of(&args.tree),
        rel.of(&args.robot),
        args.slices
    );
    if let Some(t) = args.thickness {
        command += &format!(" --thickness {}", sous_api::format_float(t));
    }
    command += &format!(
        " --seeds {} --restarts {} --generations {} --population {}",
        args.seeds, args.restarts, args.generations, args.population
    );
    command
}

/// A text file, or bad input naming it; capped like every input sous reads, so that `/dev/zero`
/// or a huge file is refused instead of read until memory runs out.
fn read_text(path: &Path) -> Result<String, CliError> {
    sous_api::input::read_text(path)
        .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", path.display())))
}

/// A file's bytes (to hash it), capped like [`read_text`].
fn read_bytes(path: &Path) -> Result<Vec<u8>, CliError> {
    sous_api::input::read_bytes_capped(path, sous_api::input::MAX_TEXT_BYTES)
        .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", path.display())))
}

/// `--food`, or `--foods all|LIST`: names checked, files present, `all` the cuttable ones.
fn foods(args: &Args, root: &Path) -> Result<Vec<String>, CliError> {
    let dir = root.join("foods");
    let named: Vec<String> = match (&args.food, &args.foods[..]) {
        (Some(f), _) => vec![f.clone()],
        (None, [all]) if all == "all" => crate::cmd::common::food_catalog(&dir)?
            .into_iter()
            .filter(|f| f.cuttable)
            .map(|f| f.name)
            .collect(),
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
    let text = read_text(path)?;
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
