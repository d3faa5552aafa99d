//! `sous collect`: the paper's data collection (§IV-A) on the simulator. Each collection tree of
//! `trees/collect/` runs over foods and seeds, in parallel; every episode is cut into windows of the
//! 832 features as the learned monitors see them, labelled, and written as one Parquet file under
//! `DIR/dataset/` (`docs/dataset.md`), with its MCAP recording under `DIR/episodes/` on request.
//! The output depends only on the arguments, not on the number of threads; `--shard K/N` runs a
//! part of the episodes, and `--merge` joins the parts' summaries.

use crate::cmd::trial::{pool, progress_bar, write_json};
use crate::error::CliError;
use crate::error::CliResult;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sous_api::{Backend, ContactState};
use sous_dataset::label::{LabelSource, label_episode};
use sous_dataset::{CycleData, EpisodeInfo, Windower, Windowing};
use sous_food::FoodFile;
use sous_framework::build::{build_tree, project_root};
use sous_framework::engine::TransitionKind;
use sous_framework::executor::{Executor, RunOptions};
use sous_framework::recorder::Recorder;
use sous_framework::{LoadOptions, load_tree};
use sous_sim::{SimBackend, SimOptions};
use sous_tune::Shard;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The collection protocols, in the order episodes are listed: the tree file of each under
/// `trees/collect/`, and whether it runs on an empty board (once per seed) or on each food.
pub const PROTOCOLS: [(&str, Board); 6] = [
    ("board_hits", Board::Empty),
    ("board_scrapes", Board::Empty),
    ("air_slicing", Board::Empty),
    ("food_hits", Board::Food),
    ("food_scrapes", Board::Food),
    ("slicing", Board::Food),
];

/// What lies on the board during a protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Board {
    /// Nothing: the board protocols.
    Empty,
    /// The food of the episode.
    Food,
}

/// Robot time an episode may take (s): the slicing protocol's six slices at a minute each, with
/// the localisation before them.
const EPISODE_MAX_S: f64 = 420.0;

/// Arguments of `sous collect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Foods: `all` (every food of `foods/`) or a comma-separated list.
    #[arg(long, value_delimiter = ',', default_value = "all")]
    foods: Vec<String>,
    /// Seeds: `A-B` (inclusive) or `N` for 1 to N.
    #[arg(long, default_value = "1", value_parser = crate::values::seed_range)]
    seeds: std::ops::RangeInclusive<u64>,
    /// Protocols: `all` or a comma-separated list of board_hits, board_scrapes, air_slicing,
    /// food_hits, food_scrapes, slicing.
    #[arg(long, value_delimiter = ',', default_value = "all")]
    protocols: Vec<String>,
    /// The folder the dataset goes to (`DIR/dataset/*.parquet`, `DIR/collect.json`).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Window length (s); the paper's 0.1.
    #[arg(long, default_value_t = 0.1, value_parser = crate::values::collect_window)]
    window: f64,
    /// Hop between windows (s): 0.01 slides them every 10 ms as a 100 Hz monitor does; 0.1 gives the
    /// paper's non-overlapping windows.
    #[arg(long, default_value_t = 0.01, value_parser = crate::values::collect_hop)]
    hop: f64,
    /// How the `label` column is filled: `paper` (the executing skill's context refined by
    /// changepoints and the force gradient, as on a robot), `truth` (the simulator's contact state).
    #[arg(long, default_value = "paper")]
    labels: LabelSource,
    /// Also write each episode's MCAP recording to `DIR/episodes/`.
    #[arg(long)]
    record: bool,
    /// The simulator's setup file.
    #[arg(long, default_value = crate::robot::DEFAULT_SETUP)]
    robot: PathBuf,
    /// Episodes run in parallel (1 to 1024); by default one per core. The data do not depend on it.
    #[arg(long, value_parser = crate::values::threads)]
    threads: Option<usize>,
    /// Run shard K of N (1 <= K <= N) of the episodes; its summary goes to
    /// `DIR/collect-shard-K-of-N.json`, and `--merge` joins the N summaries.
    #[arg(long, value_name = "K/N", value_parser = crate::values::shard, conflicts_with = "merge")]
    shard: Option<Shard>,
    /// Join the summaries of every shard (files or folders holding them) into `DIR/collect.json`;
    /// the shards' Parquet files must have been copied into `DIR/dataset/`.
    #[arg(long, value_name = "PATHS", num_args = 1..)]
    merge: Vec<PathBuf>,
}

/// One episode to run.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Job {
    protocol: &'static str,
    board: Board,
    food: String,
    seed: u64,
}

/// What an episode gave, as the summary lists it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct EpisodeSummary {
    /// `protocol/food/seed`.
    pub episode: String,
    /// The protocol.
    pub protocol: String,
    /// The food (empty on the board protocols).
    pub food: String,
    /// The seed.
    pub seed: u64,
    /// The Parquet file, relative to the collection's folder.
    pub file: String,
    /// Windows written.
    pub windows: usize,
    /// Robot time of the episode (s).
    pub robot_s: f64,
    /// Windows per truth class.
    pub truth: BTreeMap<String, usize>,
    /// Windows per label.
    pub labels: BTreeMap<String, usize>,
    /// Why the tree failed, when it did (its windows are kept: they are labelled data all the same).
    pub failure: Option<String>,
}

/// The summary of a collection (or of one shard of it).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CollectSummary {
    /// The command, without its sharding flags: every shard of one collection agrees on it.
    pub command: String,
    /// Window (s).
    pub window_s: f64,
    /// Hop (s).
    pub hop_s: f64,
    /// How the labels were made.
    pub labels: String,
    /// The shard, `K/N` (`1/1` for a whole collection).
    pub shard: String,
    /// Every episode, in job order.
    pub episodes: Vec<EpisodeSummary>,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    if !args.merge.is_empty() {
        return merge(&args);
    }
    if args.hop > args.window {
        return Err(CliError::BadInput(format!(
            "--hop {} is longer than --window {}: windows would leave gaps",
            args.hop, args.window
        )));
    }
    let root = project_root(&Arc::from(args.robot.as_path()));
    let (foods, uncuttable) = foods(&args.foods, &root)?;
    let protocols = protocols(&args.protocols)?;
    for (p, _) in &protocols {
        let tree = root.join("trees/collect").join(format!("{p}.ron"));
        if !tree.is_file() {
            return Err(CliError::BadInput(format!(
                "{}: the collection tree of protocol `{p}` is missing",
                tree.display()
            )));
        }
    }
    let shard = args.shard.unwrap_or(Shard::ALL);
    let jobs: Vec<Job> = jobs(&protocols, &foods, &uncuttable, args.seeds.clone())
        .into_iter()
        .enumerate()
        .filter(|(i, _)| shard.takes(*i))
        .map(|(_, j)| j)
        .collect();
    let dataset = args.out.join("dataset");
    std::fs::create_dir_all(&dataset)
        .map_err(|e| CliError::BadInput(format!("{}: cannot create: {e}", dataset.display())))?;
    if args.record {
        let dir = args.out.join("episodes");
        std::fs::create_dir_all(&dir)
            .map_err(|e| CliError::BadInput(format!("{}: cannot create: {e}", dir.display())))?;
    }
    let windowing = Windowing {
        window_s: args.window,
        hop_s: args.hop,
    };
    // Every tree is checked against the simulator before any episode runs.
    for (p, _) in &protocols {
        let food = foods.first().cloned().unwrap_or_else(|| "cucumber".into());
        check_tree(&args, &root, p, &food)?;
    }
    let pool = pool(args.threads)?;
    eprintln!(
        "sous collect: {} episodes ({} protocols, {} foods, seeds {}-{}){}, {} s windows every {} s, on {} threads",
        jobs.len(),
        protocols.len(),
        foods.len(),
        args.seeds.start(),
        args.seeds.end(),
        if shard == Shard::ALL {
            String::new()
        } else {
            format!(", shard {shard}")
        },
        args.window,
        args.hop,
        pool.current_num_threads()
    );
    let bar = progress_bar(jobs.len() as u64, "episodes")?;
    let started = std::time::Instant::now();
    let results: Vec<Result<EpisodeSummary, CliError>> = pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                let r = episode(&args, &root, job, windowing);
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let mut episodes = Vec::with_capacity(results.len());
    for r in results {
        episodes.push(r?);
    }
    let summary = CollectSummary {
        command: command_line(&args),
        window_s: args.window,
        hop_s: args.hop,
        labels: args.labels.name().into(),
        shard: shard.to_string(),
        episodes,
    };
    print_table(&summary);
    let robot_s: f64 = summary.episodes.iter().map(|e| e.robot_s).sum();
    // Fewer episodes than threads leave threads idle: the rate is per thread that had work.
    let threads = pool
        .current_num_threads()
        .min(summary.episodes.len())
        .max(1);
    println!(
        "{} episodes, {:.0} s of robot time, in {:.1} s on {threads} thread{}: {:.1} episodes per minute per thread",
        summary.episodes.len(),
        robot_s,
        wall,
        if threads == 1 { "" } else { "s" },
        summary.episodes.len() as f64 / (wall / 60.0) / threads as f64
    );
    let file = if shard == Shard::ALL {
        args.out.join("collect.json")
    } else {
        args.out.join(format!(
            "collect-shard-{}-of-{}.json",
            shard.index, shard.count
        ))
    };
    write_json(&file, &summary)?;
    println!("summary: {}", file.display());
    Ok(())
}

/// The episodes of a collection, in a fixed order: by seed, then protocol, then food. The slicing
/// protocol skips the foods that cannot be cut (corn, a spaghetti squash, a frozen lemon): the knife
/// only bounces on them, and their touch is in the food hits.
fn jobs(
    protocols: &[(&'static str, Board)],
    foods: &[String],
    uncuttable: &[String],
    seeds: std::ops::RangeInclusive<u64>,
) -> Vec<Job> {
    let mut out = Vec::new();
    for seed in seeds {
        for &(protocol, board) in protocols {
            let on: Vec<String> = match board {
                Board::Empty => vec![String::new()],
                Board::Food if protocol == "slicing" => foods
                    .iter()
                    .filter(|f| !uncuttable.contains(f))
                    .cloned()
                    .collect(),
                Board::Food => foods.to_vec(),
            };
            for food in on {
                out.push(Job {
                    protocol,
                    board,
                    food,
                    seed,
                });
            }
        }
    }
    out
}

/// The simulator for a job, and its tree loaded and built against it.
fn prepare(
    args: &Args,
    root: &Path,
    protocol: &str,
    food: &str,
    empty_board: bool,
    seed: u64,
    no_audio: bool,
) -> Result<(SimBackend, sous_framework::build::BuiltTree, Vec<String>), CliError> {
    let tree_path = root.join("trees/collect").join(format!("{protocol}.ron"));
    let mut registry = crate::packages::registry(&[])?;
    crate::packages::load_required(&tree_path, &mut registry)?;
    let sim = SimBackend::from_setup_file_with(
        &args.robot,
        &SimOptions {
            seed,
            food: (!empty_board).then(|| food.to_string()),
            empty_board,
            no_audio,
            ..Default::default()
        },
    )
    .map_err(|e| CliError::BadInput(format!("{}: {e}", args.robot.display())))?;
    let info = sim.info().clone();
    let mut optional_overrides = vec![("seed".to_string(), seed.to_string())];
    if !empty_board {
        optional_overrides.push(("food".into(), food.to_string()));
    }
    let options = LoadOptions {
        overrides: Vec::new(),
        optional_overrides,
        backend: Some(info.clone()),
        library: false,
    };
    let tree = load_tree(&tree_path, &registry, &options)
        .map_err(|d| CliError::BadInput(d.to_string().trim_end().to_string()))?;
    let tree_root = project_root(&Arc::clone(&tree.file));
    let built = build_tree(&tree, &registry, &info, &tree_root)
        .map_err(|d| CliError::BadInput(d.to_string().trim_end().to_string()))?;
    let paths = tree.leaves.iter().map(|l| l.path.clone()).collect();
    Ok((sim, built, paths))
}

/// Loads and builds a protocol's tree, so that a bad tree is refused before anything runs.
fn check_tree(args: &Args, root: &Path, protocol: &str, food: &str) -> Result<(), CliError> {
    let empty = PROTOCOLS
        .iter()
        .any(|(p, b)| *p == protocol && *b == Board::Empty);
    prepare(args, root, protocol, food, empty, 1, true).map(|_| ())
}

/// Runs one episode and writes its windows.
fn episode(
    args: &Args,
    root: &Path,
    job: &Job,
    windowing: Windowing,
) -> Result<EpisodeSummary, CliError> {
    let empty = job.board == Board::Empty;
    let (sim, built, paths) = prepare(args, root, job.protocol, &job.food, empty, job.seed, false)?;
    let phi_cm = if empty {
        [0.0, 0.0]
    } else {
        food_phi(root, &job.food)?
    };
    let info = sim.info().clone();
    let knife = info
        .arms
        .iter()
        .position(|a| a.name == crate::cmd::trial::KNIFE_ARM)
        .ok_or_else(|| {
            CliError::BadInput(format!(
                "{}: no arm named `{}`",
                args.robot.display(),
                crate::cmd::trial::KNIFE_ARM
            ))
        })?;
    let episode_info = EpisodeInfo {
        protocol: job.protocol.to_string(),
        food: job.food.clone(),
        seed: job.seed,
        phi_cm,
    };
    let name = episode_info.name();
    let stem = format!(
        "{}__{}__s{}",
        job.protocol,
        if job.food.is_empty() {
            "none"
        } else {
            &job.food
        },
        job.seed
    );
    let mut windower = Windower::new(episode_info, windowing, info.audio_rate, info.mics.len())
        .map_err(|e| CliError::BadInput(format!("{name}: {e}")))?;
    let safety = sim.setup().safety.clone();
    let mut executor = Executor::new(
        sim,
        built,
        paths.clone(),
        RunOptions::new(EPISODE_MAX_S, safety),
    )
    .map_err(CliError::BadInput)?;
    if args.record {
        let path = args.out.join("episodes").join(format!("{stem}.mcap"));
        let rec = Recorder::create(&path, paths.clone())
            .map_err(|e| CliError::Failed(format!("{}: {e}", path.display())))?;
        executor = executor.with_recorder(rec);
    }
    let t0 = executor.backend().now();
    let mut skill: Option<(usize, f64)> = None;
    let mut windows_error = None;
    let mut fed_t = f64::NEG_INFINITY;
    loop {
        let status = executor.step();
        // The knife's skill: the first started of those running on its arm (a watchdog started
        // beside the slicing DMP does not replace it).
        let mut ended = false;
        for tr in executor.transitions() {
            let leaf = tr.leaf as usize;
            match tr.kind {
                TransitionKind::Started
                    if skill.is_none() && executor.skill_arms(leaf).contains(&knife) =>
                {
                    skill = Some((leaf, tr.t - t0));
                }
                TransitionKind::Started => {}
                _ if skill.is_some_and(|(l, _)| l == leaf) => ended = true,
                _ => {}
            }
        }
        if ended {
            skill = (0..paths.len())
                .find(|&l| executor.is_running(l) && executor.skill_arms(l).contains(&knife))
                .map(|l| (l, executor.backend().now() - t0));
        }
        let obs = executor.observation();
        // A run that ends before observing leaves the last observation in place: its audio was fed
        // already.
        let fresh = obs.t > fed_t;
        fed_t = fed_t.max(obs.t);
        if fresh && let Some(arm) = obs.arms.get(knife) {
            let w = &arm.wrench;
            let name = skill
                .map(|(leaf, _)| leaf_name(&paths[leaf]))
                .unwrap_or_default();
            let truth = executor.backend().ground_truth().map(|g| g.contact);
            let cycle = CycleData {
                t: obs.t - t0,
                audio: &obs.audio.samples,
                wrench: [
                    w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z,
                ],
                wrench_t: arm.wrench_t - t0,
                skill: name,
                skill_since: skill.map_or(0.0, |(_, t)| t),
                truth,
            };
            if let Err(e) = windower.cycle(&cycle) {
                windows_error = Some(e);
                break;
            }
        }
        if status.is_some() {
            break;
        }
    }
    let (report, _) = executor.into_report();
    if let Some(e) = windows_error {
        return Err(CliError::Failed(format!("{name}: {e}")));
    }
    let failure = report.failure();
    let mut rows = windower.finish();
    label_episode(&mut rows, args.labels);
    let file = format!("dataset/{stem}.parquet");
    let meta = BTreeMap::from([
        ("sous.episode".to_string(), name.clone()),
        ("sous.window_s".to_string(), windowing.window_s.to_string()),
        ("sous.hop_s".to_string(), windowing.hop_s.to_string()),
        ("sous.labels".to_string(), args.labels.name().to_string()),
        ("sous.command".to_string(), command_line(args)),
    ]);
    sous_dataset::store::write_windows(&args.out.join(&file), &meta, &rows)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let count = |f: &dyn Fn(&sous_dataset::WindowRow) -> &str| {
        let mut m = BTreeMap::new();
        for r in &rows {
            *m.entry(f(r).to_string()).or_insert(0) += 1;
        }
        m
    };
    Ok(EpisodeSummary {
        episode: name,
        protocol: job.protocol.to_string(),
        food: job.food.clone(),
        seed: job.seed,
        file,
        windows: rows.len(),
        robot_s: report.t_end - t0,
        truth: count(&|r| r.truth.as_str()),
        labels: count(&|r| r.label.as_str()),
        failure,
    })
}

/// The node kind at the end of a leaf path (`root/Sequence[2]/move_until_contact`).
fn leaf_name(path: &str) -> &str {
    path.rsplit('/').next().unwrap_or(path)
}

/// The food's φ (cm) from its catalog file; (0, 0) for a food that cannot be cut, as the paper
/// labels corn and spaghetti squash.
fn food_phi(root: &Path, food: &str) -> Result<[f32; 2], CliError> {
    let path = root.join("foods").join(format!("{food}.ron"));
    let f = FoodFile::from_file(&path).map_err(|e| CliError::BadInput(e.to_string()))?;
    Ok(if f.cuttable {
        [f.dmp.phi_x as f32, f.dmp.phi_z as f32]
    } else {
        [0.0, 0.0]
    })
}

/// `--foods all|LIST`, checked against `foods/`, and the foods of the catalog that cannot be cut.
fn foods(list: &[String], root: &Path) -> Result<(Vec<String>, Vec<String>), CliError> {
    let dir = root.join("foods");
    let catalog = crate::cmd::common::food_catalog(&dir)?;
    let all: Vec<String> = catalog.iter().map(|f| f.name.clone()).collect();
    let uncuttable: Vec<String> = catalog
        .iter()
        .filter(|f| !f.cuttable)
        .map(|f| f.name.clone())
        .collect();
    if let [one] = list
        && one == "all"
    {
        return Ok((all, uncuttable));
    }
    let mut out = Vec::new();
    for f in list {
        crate::values::food(f).map_err(|e| CliError::BadInput(format!("--foods {f}: {e}")))?;
        if !all.contains(f) {
            return Err(CliError::BadInput(format!(
                "--foods {f}: no such food in {}; the foods are: {}",
                dir.display(),
                all.join(", ")
            )));
        }
        if !out.contains(f) {
            out.push(f.clone());
        }
    }
    Ok((out, uncuttable))
}

/// `--protocols all|LIST`.
fn protocols(list: &[String]) -> Result<Vec<(&'static str, Board)>, CliError> {
    if let [one] = list
        && one == "all"
    {
        return Ok(PROTOCOLS.to_vec());
    }
    let mut out = Vec::new();
    for p in list {
        let Some(found) = PROTOCOLS.iter().find(|(name, _)| name == p) else {
            let names: Vec<&str> = PROTOCOLS.iter().map(|(n, _)| *n).collect();
            return Err(CliError::BadInput(format!(
                "--protocols {p}: no such protocol; the protocols are: {}",
                names.join(", ")
            )));
        };
        if !out.contains(found) {
            out.push(*found);
        }
    }
    Ok(out)
}

/// The command that makes this collection, without its sharding, thread and output flags.
fn command_line(args: &Args) -> String {
    format!(
        "sous collect --foods {} --seeds {}-{} --protocols {} --window {} --hop {} --labels {} --robot {}",
        args.foods.join(","),
        args.seeds.start(),
        args.seeds.end(),
        args.protocols.join(","),
        args.window,
        args.hop,
        args.labels.name(),
        args.robot.display()
    )
}

/// The final table: per protocol, per class, per food.
fn print_table(s: &CollectSummary) {
    let mut by_protocol: BTreeMap<&str, (usize, usize, usize)> = BTreeMap::new();
    let mut by_food: BTreeMap<&str, usize> = BTreeMap::new();
    let mut truth: BTreeMap<&str, usize> = BTreeMap::new();
    let mut labels: BTreeMap<&str, usize> = BTreeMap::new();
    for e in &s.episodes {
        let p = by_protocol.entry(&e.protocol).or_default();
        p.0 += 1;
        p.1 += e.windows;
        p.2 += usize::from(e.failure.is_some());
        if !e.food.is_empty() {
            *by_food.entry(&e.food).or_default() += e.windows;
        }
        for (k, n) in &e.truth {
            *truth.entry(k).or_default() += n;
        }
        for (k, n) in &e.labels {
            *labels.entry(k).or_default() += n;
        }
    }
    println!(
        "{:<16} {:>8} {:>9} {:>9}",
        "protocol", "episodes", "windows", "failures"
    );
    for (p, (n, w, f)) in &by_protocol {
        println!("{p:<16} {n:>8} {w:>9} {f:>9}");
    }
    println!();
    println!("{:<16} {:>9} {:>9}", "class", "truth", "label");
    for c in ContactState::ALL {
        let name = c.name();
        println!(
            "{name:<16} {:>9} {:>9}",
            truth.get(name).copied().unwrap_or(0),
            labels.get(name).copied().unwrap_or(0)
        );
    }
    if !by_food.is_empty() {
        println!();
        println!("{:<16} {:>9}", "food", "windows");
        for (f, w) in &by_food {
            println!("{f:<16} {w:>9}");
        }
    }
    let failed: Vec<&EpisodeSummary> = s.episodes.iter().filter(|e| e.failure.is_some()).collect();
    if !failed.is_empty() {
        println!();
        println!("episodes whose tree failed (their windows are kept):");
        for e in failed {
            println!("  {}: {}", e.episode, e.failure.as_deref().unwrap_or(""));
        }
    }
    println!();
}

/// `--merge`: the shards' summaries joined into `DIR/collect.json`.
fn merge(args: &Args) -> CliResult {
    let mut files = Vec::new();
    for p in &args.merge {
        if p.is_dir() {
            let entries = std::fs::read_dir(p)
                .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", p.display())))?;
            let mut found: Vec<PathBuf> = entries
                .flatten()
                .map(|e| e.path())
                .filter(|f| {
                    f.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("collect-shard-") && n.ends_with(".json"))
                })
                .collect();
            found.sort();
            files.extend(found);
        } else {
            files.push(p.clone());
        }
    }
    if files.is_empty() {
        return Err(CliError::BadInput(
            "--merge: no shard summaries (collect-shard-K-of-N.json) found".into(),
        ));
    }
    let mut parts = Vec::new();
    for f in &files {
        // Capped: a summary is a few hundred kB; a device or a huge file is refused, not read.
        let text = sous_api::input::read_text(f)
            .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", f.display())))?;
        let s: CollectSummary = serde_json::from_str(&text).map_err(|e| {
            CliError::BadInput(format!("{}: not a collect summary: {e}", f.display()))
        })?;
        parts.push((f, s));
    }
    let first = &parts[0].1;
    let count: Option<u32> = first.shard.split('/').nth(1).and_then(|n| n.parse().ok());
    let mut seen = Vec::new();
    for (f, s) in &parts {
        if s.command != first.command {
            return Err(CliError::BadInput(format!(
                "{}: a shard of another collection (`{}`, not `{}`)",
                f.display(),
                s.command,
                first.command
            )));
        }
        if seen.contains(&s.shard) {
            return Err(CliError::BadInput(format!(
                "{}: shard {} given twice",
                f.display(),
                s.shard
            )));
        }
        seen.push(s.shard.clone());
    }
    if let Some(n) = count
        && seen.len() != n as usize
    {
        return Err(CliError::BadInput(format!(
            "--merge: {} of {n} shards given ({})",
            seen.len(),
            seen.join(", ")
        )));
    }
    let mut episodes: Vec<EpisodeSummary> =
        parts.iter().flat_map(|(_, s)| s.episodes.clone()).collect();
    episodes.sort_by(|a, b| {
        (a.seed, protocol_rank(&a.protocol), &a.food).cmp(&(
            b.seed,
            protocol_rank(&b.protocol),
            &b.food,
        ))
    });
    for e in &episodes {
        let path = args.out.join(&e.file);
        if !path.is_file() {
            return Err(CliError::BadInput(format!(
                "{}: episode {} is missing; copy every shard's dataset/ into {}",
                path.display(),
                e.episode,
                args.out.join("dataset").display()
            )));
        }
    }
    let summary = CollectSummary {
        command: first.command.clone(),
        window_s: first.window_s,
        hop_s: first.hop_s,
        labels: first.labels.clone(),
        shard: Shard::ALL.to_string(),
        episodes,
    };
    print_table(&summary);
    let file = args.out.join("collect.json");
    write_json(&file, &summary)?;
    println!("summary: {}", file.display());
    Ok(())
}

fn protocol_rank(p: &str) -> usize {
    PROTOCOLS
        .iter()
        .position(|(n, _)| *n == p)
        .unwrap_or(usize::MAX)
}
