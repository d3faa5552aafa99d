//! Opening the robot a setup file describes.

use crate::error::CliError;
use sous_api::{Backend, SafetyLimits};
use sous_sim::{SimBackend, SimOptions};
use std::path::{Path, PathBuf};

/// The default setup file: the simulator.
pub const DEFAULT_SETUP: &str = "robots/sim.ron";

/// A robot ready to run a tree.
pub struct Robot {
    /// The backend.
    pub backend: Box<dyn Backend>,
    /// The safety limits of the setup file.
    pub safety: SafetyLimits,
}

/// What a run asks of the robot.
#[derive(Debug, Clone, Default)]
pub struct RobotRequest {
    /// The setup file.
    pub setup: PathBuf,
    /// The random seed (simulator).
    pub seed: u64,
    /// The food on the board (simulator).
    pub food: Option<String>,
}

/// The top-level struct name of a RON setup file (`SimSetup`, `FrankaSetup`).
fn setup_kind(path: &Path) -> Result<String, CliError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        CliError::BadInput(format!(
            "{}: cannot read the setup file: {e}",
            path.display()
        ))
    })?;
    let node = sous_framework::ron_ast::parse(&text).map_err(|e| {
        CliError::BadInput(format!(
            "{}:{}:{}: {}",
            path.display(),
            e.pos.line,
            e.pos.col,
            e.message
        ))
    })?;
    match node.value {
        sous_framework::ron_ast::Ron::Tuple { name: Some(n), .. } => Ok(n.text),
        _ => Err(CliError::BadInput(format!(
            "{}:1:1: a setup file holds `SimSetup(…)` (the simulator) or `FrankaSetup(…)` (the real robot)",
            path.display()
        ))),
    }
}

/// Opens the robot of a setup file.
pub fn open(request: &RobotRequest) -> Result<Robot, CliError> {
    let path = &request.setup;
    match setup_kind(path)?.as_str() {
        "SimSetup" => {
            let options = SimOptions {
                seed: request.seed,
                food: request.food.clone(),
                ..Default::default()
            };
            let sim = SimBackend::from_setup_file_with(path, &options)
                .map_err(|e| CliError::BadInput(e.to_string()))?;
            let safety = sim.setup().safety.clone();
            safety
                .validate()
                .map_err(|e| CliError::BadInput(format!("{}: {e}", path.display())))?;
            Ok(Robot {
                backend: Box::new(sim),
                safety,
            })
        }
        "FrankaSetup" => Err(CliError::BadInput(format!(
            "{}: the real Franka backend is not part of this build of sous; run on the simulator (robots/sim.ron)",
            path.display()
        ))),
        other => Err(CliError::BadInput(format!(
            "{}:1:1: unknown setup `{other}`: expected `SimSetup(…)` or `FrankaSetup(…)`",
            path.display()
        ))),
    }
}
