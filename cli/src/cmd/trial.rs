//! One cutting trial on the simulator, as `sous bench cutting` and `sous tune` run it: the tree
//! loaded and built against the simulator of a setup file, one seed, φ from the tree, or given, and
//! what the run gave in the terms of the objective (slicing time per slice, thickness, peak force);
//! and what the two commands share around their trials: the thread pool, the progress bar, writing
//! their result files.

use crate::error::CliError;
use sous_api::{Backend, Literal, Value};
use sous_framework::build::{build_tree, project_root};
use sous_framework::engine::TransitionKind;
use sous_framework::executor::{Executor, Progress, RunOptions, RunStatus};
use sous_framework::{LoadOptions, LoadedTree, load_tree};
use sous_sim::{SimBackend, SimOptions};
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;

/// The arm that holds the knife in the cutting trees.
pub const KNIFE_ARM: &str = "knife";

/// Robot time a trial may take before it stops (s): the localisation (about 10 s) and a margin,
/// plus this much per slice. The tree's own stall watchdog fails a slice that does not progress,
/// so only a slow but progressing φ reaches it.
pub const TRIAL_BASE_S: f64 = 60.0;
/// Robot time allowed per slice (s).
pub const TRIAL_PER_SLICE_S: f64 = 60.0;

/// One trial.
#[derive(Debug, Clone)]
pub struct TrialSpec<'a> {
    /// The cutting tree.
    pub tree: &'a Path,
    /// The simulator's setup file.
    pub robot: &'a Path,
    /// The food.
    pub food: &'a str,
    /// Slices to cut.
    pub slices: u32,
    /// Thickness (m), or the tree's.
    pub thickness: Option<f64>,
    /// The simulator seed.
    pub seed: u64,
    /// Tree parameter overrides (`phi_from=` for the DMP's own φ).
    pub set: &'a [(String, String)],
    /// φ (cm) written on the blackboard key the slicing skill reads before the run, as FoodNet
    /// would: it overrides the φ the tree configures.
    pub phi: Option<[f64; 2]>,
}

/// What a trial gave.
#[derive(Debug, Clone)]
pub struct Trial {
    /// In the terms of the objective.
    pub episode: sous_tune::Episode,
    /// Why it failed, when it did.
    pub failure: Option<String>,
}

/// What a tree asks of a trial, read from its parameters after overrides.
#[derive(Debug, Clone)]
pub struct TreeFacts {
    /// The project root (the folder above `robots/`).
    pub root: PathBuf,
    /// The thickness asked (m).
    pub thickness: f64,
    /// The food file the slicing DMP takes φ from (`phi_from`), relative to the root; `None` when
    /// the tree has none or it is empty.
    pub phi_from: Option<String>,
}

impl TreeFacts {
    fn of(tree: &LoadedTree) -> Result<TreeFacts, CliError> {
        let param = |name: &str| tree.params.iter().find(|(n, _)| n == name).map(|(_, v)| v);
        let thickness = match param("thickness") {
            Some(Literal::Number(t)) => *t,
            Some(Literal::Integer(t)) => *t as f64,
            _ => {
                return Err(CliError::BadInput(format!(
                    "{}: the cutting tree must have a number parameter `thickness`",
                    tree.file.display()
                )));
            }
        };
        let phi_from = match param("phi_from") {
            Some(Literal::Text(s)) if !s.is_empty() => Some(s.clone()),
            _ => None,
        };
        Ok(TreeFacts {
            root: project_root(&tree.file),
            thickness,
            phi_from,
        })
    }
}

/// Loads the tree as `spec` asks, against the simulator it opens, and reads what it asks.
fn build(
    spec: &TrialSpec<'_>,
) -> Result<(SimBackend, sous_framework::build::BuiltTree, LoadedTree), CliError> {
    let mut registry = crate::packages::registry(&[])?;
    crate::packages::load_required(spec.tree, &mut registry)?;
    // The cutting trees listen to forces only, and the simulator draws its audio from a stream of
    // its own, so leaving the microphones out changes nothing but the time a trial takes.
    let sim = SimBackend::from_setup_file_with(
        spec.robot,
        &SimOptions {
            seed: spec.seed,
            food: Some(spec.food.to_string()),
            no_audio: true,
            ..Default::default()
        },
    )
    .map_err(|e| CliError::BadInput(format!("{}: {e}", spec.robot.display())))?;
    let info = sim.info().clone();
    let mut overrides = spec.set.to_vec();
    overrides.push(("slices".into(), spec.slices.to_string()));
    if let Some(t) = spec.thickness {
        overrides.push(("thickness".into(), sous_api::format_float(t)));
    }
    let options = LoadOptions {
        overrides,
        optional_overrides: vec![("food".into(), spec.food.to_string())],
        backend: Some(info.clone()),
        library: false,
    };
    let tree = load_tree(spec.tree, &registry, &options)
        .map_err(|d| CliError::BadInput(d.to_string().trim_end().to_string()))?;
    let root = project_root(&Arc::clone(&tree.file));
    let built = build_tree(&tree, &registry, &info, &root)
        .map_err(|d| CliError::BadInput(d.to_string().trim_end().to_string()))?;
    Ok((sim, built, tree))
}

/// What the tree asks (thickness, food file), without running it.
pub fn facts(spec: &TrialSpec<'_>) -> Result<TreeFacts, CliError> {
    let (_, _, tree) = build(spec)?;
    TreeFacts::of(&tree)
}

/// Runs one trial. The slicing time of a slice runs from the first start of the slicing DMP after
/// the previous slice came off to this slice coming off (the approach and the travel between slices
/// are not slicing).
pub fn run(spec: &TrialSpec<'_>) -> Result<Trial, CliError> {
    let (sim, mut built, tree) = build(spec)?;
    if let Some([x, z]) = spec.phi {
        let key = built
            .blackboard
            .key(sous_slice_dmp::skill::DEFAULT_PHI_KEY)
            .ok_or_else(|| {
                CliError::BadInput(format!(
                    "{}: no slicing skill reads φ from the blackboard key `{}`",
                    spec.tree.display(),
                    sous_slice_dmp::skill::DEFAULT_PHI_KEY
                ))
            })?;
        built
            .blackboard
            .set(key, Value::Vector(vec![x, z]))
            .map_err(|e| CliError::BadInput(e.to_string()))?;
    }
    let knife = sim
        .info()
        .arms
        .iter()
        .position(|a| a.name == KNIFE_ARM)
        .ok_or_else(|| {
            CliError::BadInput(format!(
                "{}: no arm named `{KNIFE_ARM}`",
                spec.robot.display()
            ))
        })?;
    let safety = sim.setup().safety.clone();
    let paths: Vec<String> = tree.leaves.iter().map(|l| l.path.clone()).collect();
    let max_time = TRIAL_BASE_S + TRIAL_PER_SLICE_S * f64::from(spec.slices);
    let options = RunOptions::new(max_time, safety);
    let dmp_starts = Rc::new(RefCell::new(Vec::new()));
    let starts = Rc::clone(&dmp_starts);
    let executor = Executor::new(sim, built, paths, options)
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
    let succeeded = report.status == RunStatus::Success;
    let failure = report.failure();
    Ok(Trial {
        episode: sous_tune::Episode {
            succeeded,
            slice_times: times,
            thicknesses_m: report.slices.iter().map(|s| s.thickness_m).collect(),
            peak_force_n: report.peak_force.get(knife).copied().unwrap_or(0.0),
        },
        failure,
    })
}

/// The φ (cm) of the slicing DMP itself (its fitted values, the "without adaptation" φ), from the
/// DMP file the slicing skill uses by default.
pub fn dmp_phi(root: &Path) -> Result<[f64; 2], CliError> {
    let path = root.join(sous_slice_dmp::skill::DEFAULT_DMP);
    let dmp = sous_slice_dmp::SliceDmp::load(&path)
        .map_err(|e| CliError::BadInput(format!("{}: {e}", path.display())))?;
    Ok([dmp.phi.x, dmp.phi.z])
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

/// Writes a result file, or fails naming it.
pub fn write_file(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), CliError> {
    std::fs::write(path, contents)
        .map_err(|e| CliError::Failed(format!("{}: cannot write: {e}", path.display())))
}

/// Writes `value` as pretty JSON with a final newline.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| CliError::Failed(format!("{}: cannot write JSON: {e}", path.display())))?;
    write_file(path, text + "\n")
}
