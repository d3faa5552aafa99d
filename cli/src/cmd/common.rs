//! What `run` and `validate` share: reading a tree for a robot, with every check before motion.

use crate::error::CliError;
use crate::robot::DEFAULT_SETUP;
use sous_api::{Backend, BackendDescription, OpenOptions};
use sous_framework::build::{BuiltTree, build_tree, project_root};
use sous_framework::{LoadOptions, LoadedTree, Registry, load_tree};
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
    #[arg(long, value_parser = crate::values::food)]
    pub food: Option<String>,
    /// Shorthand for `--set slices=N` (1 to 500).
    #[arg(long, value_parser = crate::values::slices)]
    pub slices: Option<u32>,
    /// Shorthand for `--set thickness=M` (metres, 0.001 to 0.5, and at most the food's length).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::values::thickness)]
    pub thickness: Option<f64>,
    /// Random seed of the simulator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Load a plugin library (repeatable).
    #[arg(long = "plugin", value_name = "PATH")]
    pub plugins: Vec<PathBuf>,
}

/// A tree checked and built against a robot's description; nothing is connected or started yet.
pub struct Loaded {
    /// The registry the tree was checked against, with its backends.
    pub registry: Registry,
    /// What the setup file says about the robot.
    pub description: BackendDescription,
    /// The loaded tree.
    pub tree: LoadedTree,
    /// The built tree.
    pub built: BuiltTree,
    /// The setup file.
    pub setup: PathBuf,
}

impl Loaded {
    /// Opens the robot the tree was checked against (`run`); `validate` never does.
    pub fn open_robot(&self, args: &TreeArgs) -> Result<Box<dyn Backend>, CliError> {
        let options = OpenOptions {
            seed: args.seed,
            food: args.food.clone(),
        };
        let (backend, _) = self
            .registry
            .open_setup(&self.setup, &options)
            .map_err(|e| CliError::BadInput(e.message))?;
        if backend.info() != &self.description.info {
            return Err(CliError::BadInput(format!(
                "{}: the robot that opened differs from its description (arms, microphones or rates); the tree was checked against the description",
                self.setup.display()
            )));
        }
        Ok(backend)
    }
}

/// Loads the registry (built-ins, `--plugin` libraries and the plugins the tree requires), reads the
/// setup file's description of the robot, loads the tree and builds every node: all of it before
/// anything moves, and without connecting to a robot or starting a simulation. With `library`, a
/// file of subtrees only is accepted and each subtree checked with its defaults (`validate`);
/// without, a tree must have a root (`run`).
pub fn load_and_build(args: &TreeArgs, library: bool) -> Result<Loaded, CliError> {
    let mut registry = crate::packages::registry(&args.plugins)?;
    crate::packages::load_required(&args.tree, &mut registry)?;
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
    let description = registry
        .describe_setup(&args.robot)
        .map_err(|e| CliError::BadInput(e.message))?;
    let info = description.info.clone();
    // A tree that declares `food` or `seed` gets the run's (the collection trees draw their random
    // places from `seed`); other trees are not told.
    let mut optional_overrides: Vec<(String, String)> = args
        .food
        .iter()
        .map(|f| ("food".to_string(), f.clone()))
        .collect();
    optional_overrides.push(("seed".into(), args.seed.to_string()));
    let options = LoadOptions {
        overrides,
        optional_overrides,
        backend: Some(info.clone()),
        library,
    };
    let tree = load_tree(&args.tree, &registry, &options)
        .map_err(|d| CliError::BadInput(d.to_string().trim_end().to_string()))?;
    let root = project_root(&Arc::clone(&tree.file));
    if let Some(t) = args.thickness {
        check_thickness(t, &tree, &root)?;
    }
    let built = build_tree(&tree, &registry, &info, &root)
        .map_err(|d| CliError::BadInput(d.to_string().trim_end().to_string()))?;
    Ok(Loaded {
        registry,
        description,
        tree,
        built,
        setup: args.robot.clone(),
    })
}

/// `--thickness` against the food the tree cuts: at most the food's shortest length. The food file
/// is the tree's `phi_from` parameter when it has one, else `foods/<food>.ron` of the project; when
/// neither names a readable food file, the static range of `--thickness` is all that is checked
/// here (building the tree reports a food file it cannot read).
fn check_thickness(t: f64, tree: &LoadedTree, root: &std::path::Path) -> Result<(), CliError> {
    let text = |name: &str| {
        tree.params.iter().find_map(|(n, v)| match v {
            sous_api::Literal::Text(s) if n == name && !s.is_empty() => Some(s.clone()),
            _ => None,
        })
    };
    let file = text("phi_from").or_else(|| text("food").map(|f| format!("foods/{f}.ron")));
    let Some(file) = file else {
        return Ok(());
    };
    let path = root.join(file);
    let Ok(food) = sous_sim::FoodSpec::from_file(&path) else {
        return Ok(());
    };
    let length = match &food.shape {
        sous_sim::food::Shape::Cylinder { length, .. }
        | sous_sim::food::Shape::Cone { length, .. }
        | sous_sim::food::Shape::Ellipsoid { length, .. }
        | sous_sim::food::Shape::Block { length, .. } => length.1 / 1000.0,
    };
    if t > length {
        return Err(CliError::BadInput(format!(
            "--thickness {t}: longer than the shortest {} ({length} m, {})",
            food.name,
            path.display()
        )));
    }
    Ok(())
}

/// Every food file of a catalog folder (`foods/`), sorted by name; a file that does not read is
/// refused, naming it.
pub fn food_catalog(dir: &std::path::Path) -> Result<Vec<sous_food::FoodFile>, CliError> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| CliError::BadInput(format!("{}: cannot read: {e}", dir.display())))?;
    let mut out = Vec::new();
    for e in entries.flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "ron") {
            out.push(
                sous_food::FoodFile::from_file(&p)
                    .map_err(|e| CliError::BadInput(e.to_string()))?,
            );
        }
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}
