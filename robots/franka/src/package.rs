//! The real robot as a registered backend (package `sous.franka`): setup files `FrankaSetup(…)`,
//! with error recovery and hand-guided demonstrations.

use crate::arm::{connect, isometry};
use crate::backend::{FrankaBackend, backend_info};
use crate::demo::Segmenter;
use crate::setup::{ArmSetup, CheckedSetup, FrankaSetup};
use sous_api::{
    Backend, BackendDescription, BackendKind, DemoRequest, MaintenanceError, OpenOptions, Package,
    RegisterError, Registrar, SetupError, Stroke,
};
use std::path::Path;

/// The package id of the real backend.
pub const PACKAGE_ID: &str = "sous.franka";

/// The `sous.franka` package: registers the Franka backend for `FrankaSetup(…)` setup files.
#[derive(Debug, Clone, Copy, Default)]
pub struct FrankaPackage;

impl Package for FrankaPackage {
    fn id(&self) -> &str {
        PACKAGE_ID
    }

    fn version(&self) -> &str {
        env!("CARGO_PKG_VERSION")
    }

    fn register(&self, registrar: &mut dyn Registrar) -> Result<(), RegisterError> {
        registrar.register_backend("FrankaSetup", Box::new(FrankaKind))
    }
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct FrankaKind;

fn load(setup: &Path) -> Result<CheckedSetup, MaintenanceError> {
    FrankaSetup::load(setup).map_err(|e| MaintenanceError::BadInput(e.0))
}

/// A connection to an arm for maintenance, with the fake robot behind it when the setup names one
/// (kept alive as long as the connection).
fn maintenance_connection(
    checked: &CheckedSetup,
    arm: &ArmSetup,
) -> Result<(franka::Robot, Option<sous_franka_fake::FakeRobot>), MaintenanceError> {
    let reached = arm
        .reach(checked.setup.realtime)
        .map_err(MaintenanceError::Failed)?;
    let robot = connect(&reached.address, reached.fci, reached.realtime)
        .map_err(|e| MaintenanceError::Failed(format!("arm `{}`: {e}", arm.name)))?;
    Ok((robot, reached.fake))
}

fn find_arm<'a>(checked: &'a CheckedSetup, name: &str) -> Result<&'a ArmSetup, MaintenanceError> {
    checked
        .setup
        .arms
        .iter()
        .find(|a| a.name == name)
        .ok_or_else(|| {
            let names: Vec<&str> = checked.setup.arms.iter().map(|a| a.name.as_str()).collect();
            MaintenanceError::BadInput(format!(
                "{}: no arm named `{name}` (the setup has {})",
                checked.path.display(),
                names.join(", ")
            ))
        })
}

impl BackendKind for FrankaKind {
    fn summary(&self) -> &str {
        "two Franka Pandas through franka-rs: Cartesian impedance at 1 kHz per arm, the robot's wrench and contact flags"
    }

    fn describe(&self, setup: &Path) -> Result<BackendDescription, SetupError> {
        let checked = FrankaSetup::load(setup).map_err(|e| SetupError::new(e.0))?;
        Ok(BackendDescription {
            info: backend_info(&checked),
            safety: checked.setup.safety.clone(),
        })
    }

    fn open(&self, setup: &Path, _options: &OpenOptions) -> Result<Box<dyn Backend>, SetupError> {
        let checked = FrankaSetup::load(setup).map_err(|e| SetupError::new(e.0))?;
        FrankaBackend::open(&checked).map(|b| Box::new(b) as Box<dyn Backend>)
    }

    fn recover(&self, setup: &Path, arm: Option<&str>) -> Result<Vec<String>, MaintenanceError> {
        let checked = load(setup)?;
        let arms: Vec<&ArmSetup> = match arm {
            Some(name) => vec![find_arm(&checked, name)?],
            None => checked.setup.arms.iter().collect(),
        };
        let mut lines = Vec::new();
        for a in arms {
            let (robot, _fake) = maintenance_connection(&checked, a)?;
            let before = robot
                .read_once()
                .map_err(|e| MaintenanceError::Failed(format!("arm `{}`: {e}", a.name)))?;
            robot.automatic_error_recovery().map_err(|e| {
                MaintenanceError::Failed(format!(
                    "arm `{}`: automatic error recovery was refused: {e} (the robot may need its user stop released, or recovery in Desk)",
                    a.name
                ))
            })?;
            let after = robot
                .read_once()
                .map_err(|e| MaintenanceError::Failed(format!("arm `{}`: {e}", a.name)))?;
            lines.push(format!(
                "arm `{}`: {:?} → {:?}",
                a.name, before.robot_mode, after.robot_mode
            ));
        }
        Ok(lines)
    }

    fn record_demonstrations(
        &self,
        setup: &Path,
        request: &DemoRequest,
    ) -> Result<Vec<Stroke>, MaintenanceError> {
        let checked = load(setup)?;
        let arm = find_arm(&checked, &request.arm)?;
        let (robot, _fake) = maintenance_connection(&checked, arm)?;
        let failed =
            |e: franka::FrankaError| MaintenanceError::Failed(format!("arm `{}`: {e}", arm.name));
        let state = robot.read_once().map_err(failed)?;
        // Strokes are recorded in the tool's frame, as the skills use them.
        let ne_t_ee = isometry(&state.F_T_NE).inverse() * arm.tool.flange_to_tool.isometry();
        robot
            .set_ee(crate::arm::column_major(&ne_t_ee))
            .map_err(failed)?;
        robot.set_guiding_mode([true; 6], false).map_err(failed)?;
        let base = arm.base.isometry();
        let mut segmenter = Segmenter::new(request.clone());
        // The robot's clock, not the host's: states arrive in bursts, and a speed from host times
        // would jump.
        let mut first = None;
        robot
            .read(|state| {
                let now = state.time.as_secs_f64();
                let t = now - *first.get_or_insert(now);
                let done = segmenter.push(t, &(base * isometry(&state.O_T_EE)));
                !done && t < request.max_time
            })
            .map_err(failed)?;
        Ok(segmenter.into_strokes())
    }
}
