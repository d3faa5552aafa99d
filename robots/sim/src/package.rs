//! The simulator as a registered backend (package `sous.sim`): setup files `SimSetup(…)`.

use crate::backend::{SimBackend, SimOptions};
use crate::setup::{SimSetup, ToolKind};
use sous_api::{
    ArmInfo, Backend, BackendDescription, BackendInfo, BackendKind, Capabilities, ClockKind,
    JointInfo, MicInfo, OpenOptions, Package, RegisterError, Registrar, SetupError,
};
use std::path::Path;

/// The package id of the simulator.
pub const PACKAGE_ID: &str = "sous.sim";

/// The `sous.sim` package: registers the simulator for `SimSetup(…)` setup files.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimPackage;

impl Package for SimPackage {
    fn id(&self) -> &str {
        PACKAGE_ID
    }

    fn version(&self) -> &str {
        env!("CARGO_PKG_VERSION")
    }

    fn register(&self, registrar: &mut dyn Registrar) -> Result<(), RegisterError> {
        registrar.register_backend("SimSetup", Box::new(SimKind))
    }
}

/// The simulator's backend kind.
#[derive(Debug, Clone, Copy)]
struct SimKind;

impl BackendKind for SimKind {
    fn summary(&self) -> &str {
        "the simulator: two Pandas under impedance control, cutting physics, wrench, contact microphones"
    }

    fn describe(&self, setup: &Path) -> Result<BackendDescription, SetupError> {
        let s = SimSetup::from_file(setup).map_err(|e| SetupError::new(e.to_string()))?;
        // The robot description too, so that a broken URDF is bad input for `validate` as well;
        // it gives the arms' joint limits.
        let joints = s
            .check_robot(setup)
            .map_err(|e| SetupError::new(e.to_string()))?;
        let mut info = backend_info(&s, !s.mics.is_empty());
        for (arm, limits) in info.arms.iter_mut().zip(joints) {
            arm.joints = limits.iter().map(joint_info).collect();
        }
        Ok(BackendDescription {
            info,
            safety: s.safety.clone(),
        })
    }

    fn open(&self, setup: &Path, options: &OpenOptions) -> Result<Box<dyn Backend>, SetupError> {
        let options = SimOptions {
            seed: options.seed,
            food: options.food.clone(),
            ..Default::default()
        };
        SimBackend::from_setup_file_with(setup, &options)
            .map(|b| Box::new(b) as Box<dyn Backend>)
            .map_err(|e| SetupError::new(e.to_string()))
    }
}

/// A joint's URDF limits as a backend reports them.
pub(crate) fn joint_info(l: &sous_kinematics::JointLimits) -> JointInfo {
    JointInfo {
        lower: l.lower,
        upper: l.upper,
        velocity: l.velocity,
        effort: l.effort,
    }
}

/// The description of the simulator a setup builds, with or without its microphones: read from the
/// setup alone, so that a tree can be checked against it without starting the simulation.
pub fn backend_info(setup: &SimSetup, audio: bool) -> BackendInfo {
    BackendInfo {
        name: "sim".into(),
        arms: setup
            .arms
            .iter()
            .map(|a| ArmInfo {
                name: a.name.clone(),
                base: a.base.isometry(),
                tool: match a.tool {
                    ToolKind::Knife => "knife".into(),
                    ToolKind::Tongs => "tongs".into(),
                },
                // The joints come from the URDF, which the backend reads when it opens.
                joints: Vec::new(),
            })
            .collect(),
        mics: if audio {
            setup
                .mics
                .iter()
                .map(|m| MicInfo {
                    name: m.name.clone(),
                })
                .collect()
        } else {
            Vec::new()
        },
        audio_rate: if audio { setup.audio_rate } else { 0.0 },
        wrench_rate: setup.wrench.rate,
        control_period: 1.0 / setup.control_rate,
        clock: ClockKind::Simulated,
        capabilities: Capabilities {
            contact_flags: true,
            ground_truth: true,
        },
    }
}
