//! What `run` and `validate` share: reading a tree for a robot, with every check before motion.

use crate::error::CliError;
use crate::robot::{DEFAULT_SETUP, Robot, RobotRequest};
use sous_framework::build::{BuiltTree, build_tree, project_root};
use sous_framework::{LoadOptions, LoadedTree, load_tree};
use std::path::PathBuf;
use std::sync::Arc;

/// The tree, the robot and the overrides.
#[derive(Debug, clap::Args)]
pub struct TreeArgs {
    /// The tree file.
    pub tree: PathBuf,
    /// The robot's setup file.
    #[arg(long, default_value = DEFAULT_SETUP)]
    pub robot: PathBuf,
    /// Override a tree parameter: `--set name=value` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// The food on the board; also sets the tree's `food` parameter when it has one.
    #[arg(long)]
    pub food: Option<String>,
    /// Shorthand for `--set slices=N`.
    #[arg(long)]
    pub slices: Option<u32>,
    /// Shorthand for `--set thickness=M` (metres).
    #[arg(long)]
    pub thickness: Option<f64>,
    /// Random seed of the simulator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Load a plugin library (repeatable).
    #[arg(long = "plugin", value_name = "PATH")]
    pub plugins: Vec<PathBuf>,
}

/// A tree checked and built for a robot.
pub struct Loaded {
    /// The robot.
    pub robot: Robot,
    /// The loaded tree.
    pub tree: LoadedTree,
    /// The built tree.
    pub built: BuiltTree,
    /// The setup file.
    pub setup: PathBuf,
}

/// Loads the registry, the robot and the tree, and builds every node: all of it before anything moves.
/// With `library`, a file of subtrees only is accepted and each subtree checked with its defaults
/// (`validate`); without, a tree must have a root (`run`).
pub fn load_and_build(args: &TreeArgs, library: bool) -> Result<Loaded, CliError> {
    let registry = crate::packages::registry(&args.plugins)?;
    let mut overrides = Vec::new();
    for s in &args.set {
        let Some((name, value)) = s.split_once('=') else {
            return Err(CliError::BadInput(format!(
                "--set {s}: expected NAME=VALUE"
            )));
        };
        overrides.push((name.trim().to_string(), value.trim().to_string()));
    }
    if let Some(n) = args.slices {
        overrides.push(("slices".into(), n.to_string()));
    }
    if let Some(t) = args.thickness {
        overrides.push(("thickness".into(), sous_api::format_float(t)));
    }
    let robot = crate::robot::open(&RobotRequest {
        setup: args.robot.clone(),
        seed: args.seed,
        food: args.food.clone(),
    })?;
    let info = robot.backend.info().clone();
    let optional_overrides = args
        .food
        .iter()
        .map(|f| ("food".to_string(), f.clone()))
        .collect();
    let options = LoadOptions {
        overrides,
        optional_overrides,
        backend: Some(info.clone()),
        library,
    };
    let tree = load_tree(&args.tree, &registry, &options)
        .map_err(|d| CliError::BadInput(d.to_string().trim_end().to_string()))?;
    let root = project_root(&Arc::clone(&tree.file));
    let built = build_tree(&tree, &registry, &info, &root)
        .map_err(|d| CliError::BadInput(d.to_string().trim_end().to_string()))?;
    Ok(Loaded {
        robot,
        tree,
        built,
        setup: args.robot.clone(),
    })
}
