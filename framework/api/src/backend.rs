//! What a robot backend is: observations in, arm commands out, one control period at a time.
//!
//! The simulator and the real Franka backend implement [`Backend`]; the executor is the only caller.
//! Monitors and skills never see a backend, only the [`Observation`] it filled, so ground truth that a
//! simulator knows cannot leak into a run.

use crate::motion::{ArmCommand, Wrench};
use crate::safety::SafetyLimits;
use crate::sensor::{StreamBlock, StreamId};
use nalgebra::{Isometry3, SMatrix, Vector6};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Number of joints of one arm (the Panda has seven).
pub const ARM_JOINTS: usize = 7;

/// Which clock drives a backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ClockKind {
    /// Simulated time: `step` advances it by exactly one control period, as fast as the host computes.
    Simulated,
    /// Wall time: `step` returns at the next control period of the robot.
    Wall,
}

/// One arm as its backend describes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmInfo {
    /// The arm's name in the setup file (`knife`, `tong`); trees refer to arms by it.
    pub name: String,
    /// The arm's base in the world frame.
    pub base: Isometry3<f64>,
    /// The tool mounted on the arm (`knife`, `tongs`), informational.
    pub tool: String,
    /// The arm's joints, base to flange, with the limits its URDF states; empty for a backend that
    /// does not report joints (the envelope then checks no joint limits).
    #[serde(default)]
    pub joints: Vec<JointInfo>,
}

/// One joint of an arm and its limits, from the robot's URDF.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointInfo {
    /// Lowest position (rad).
    pub lower: f64,
    /// Highest position (rad).
    pub upper: f64,
    /// Largest speed (rad/s).
    pub velocity: f64,
    /// Largest torque (Nm).
    pub effort: f64,
}

/// One microphone channel as its backend describes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MicInfo {
    /// The microphone's name in the setup file (`knife_handle`, `board_a`, …).
    pub name: String,
}

/// What a backend can do beyond the minimum.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Capabilities {
    /// The backend reports the robot's own Cartesian contact flags ([`ArmState::contact`]).
    pub contact_flags: bool,
    /// The backend knows the true contact state and food ([`Backend::ground_truth`]).
    pub ground_truth: bool,
}

/// The static description of a backend, fixed once it is built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BackendInfo {
    /// A short name (`sim`, `franka`, `scripted`).
    pub name: String,
    /// The arms, in the order of [`Observation::arms`] and of the commands passed to [`Backend::step`].
    pub arms: Vec<ArmInfo>,
    /// The microphone channels, in the order of the interleaved samples of [`AudioBlock`].
    pub mics: Vec<MicInfo>,
    /// Audio sample rate in Hz (0 when there are no microphones).
    pub audio_rate: f64,
    /// Rate of the wrench estimate in Hz.
    pub wrench_rate: f64,
    /// Control period in seconds (0.001 for 1 kHz).
    pub control_period: f64,
    /// Which clock drives the backend.
    pub clock: ClockKind,
    /// Optional capabilities.
    pub capabilities: Capabilities,
}

impl BackendInfo {
    /// Index of the arm called `name`, if there is one.
    pub fn arm_index(&self, name: &str) -> Option<usize> {
        self.arms.iter().position(|a| a.name == name)
    }
}

/// The measured state of one arm at one control cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmState {
    /// Joint positions (rad).
    pub q: [f64; ARM_JOINTS],
    /// Joint velocities (rad/s).
    pub dq: [f64; ARM_JOINTS],
    /// Tool frame (knife tip, tong tip) in the world frame, from forward kinematics of `q`.
    pub pose: Isometry3<f64>,
    /// Tool twist in the world frame: linear (m/s) then angular (rad/s).
    pub twist: Vector6<f64>,
    /// The latest external wrench estimate on the tool, world frame, as the robot reports it.
    pub wrench: Wrench,
    /// Time (s, backend clock) at which `wrench` was sampled; it updates at [`BackendInfo::wrench_rate`].
    pub wrench_t: f64,
    /// Cartesian contact flags per axis (x, y, z, rx, ry, rz) when the backend has them.
    pub contact: [bool; 6],
    /// Gripper or tong opening (m).
    pub gripper_width: f64,
    /// The tool's Jacobian in the world frame (linear rows, then angular) at `q`, when the backend
    /// reports joints: the envelope maps a command's wrench to joint torques with it.
    pub jacobian: Option<Jacobian>,
}

/// A tool Jacobian: 6 rows (linear, angular; world frame) by one column per joint.
pub type Jacobian = SMatrix<f64, 6, ARM_JOINTS>;

impl Default for ArmState {
    fn default() -> Self {
        ArmState {
            q: [0.0; ARM_JOINTS],
            dq: [0.0; ARM_JOINTS],
            pose: Isometry3::identity(),
            twist: Vector6::zeros(),
            wrench: Wrench::zeros(),
            wrench_t: f64::NEG_INFINITY,
            contact: [false; 6],
            gripper_width: 0.0,
            jacobian: None,
        }
    }
}

/// The audio samples that arrived since the previous cycle, interleaved by channel.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AudioBlock {
    /// Index (per channel) of the first frame in `samples` since the start of the run.
    pub first_frame: u64,
    /// Number of channels interleaved in `samples`.
    pub channels: usize,
    /// Interleaved samples: frame 0 of every channel, then frame 1, … Values in [-1, 1].
    pub samples: Vec<f32>,
}

impl AudioBlock {
    /// Number of frames (samples per channel) in this block.
    pub fn frames(&self) -> usize {
        self.samples.len().checked_div(self.channels).unwrap_or(0)
    }
}

/// Everything the robot reports at one control cycle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Observation {
    /// Backend time (s) of this observation.
    pub t: f64,
    /// One state per arm, in the order of [`BackendInfo::arms`].
    pub arms: Vec<ArmState>,
    /// New audio since the last cycle.
    pub audio: AudioBlock,
    /// The frames of the tree's sensor streams this cycle, indexed by [`StreamId`]. The executor fills
    /// them after [`Backend::observe`]; a backend leaves them as they are.
    pub streams: Vec<StreamBlock>,
}

impl Observation {
    /// This cycle's block of a subscribed sensor stream.
    pub fn stream(&self, id: StreamId) -> Option<&StreamBlock> {
        self.streams.get(id.0 as usize)
    }
}

/// The true contact state of the knife, known only to a simulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactState {
    /// The knife touches nothing.
    InAir,
    /// The knife strikes the board.
    HittingBoard,
    /// The knife strikes the food.
    HittingObject,
    /// The knife slides on the food's surface without cutting.
    ScrapingObject,
    /// The knife cuts through the food.
    SlicingObject,
    /// The knife slides on the board.
    ScrapingBoard,
}

impl ContactState {
    /// Every state, in a stable order (the class order of sous's contact datasets).
    pub const ALL: [ContactState; 6] = [
        ContactState::InAir,
        ContactState::HittingBoard,
        ContactState::HittingObject,
        ContactState::ScrapingObject,
        ContactState::SlicingObject,
        ContactState::ScrapingBoard,
    ];

    /// The state's snake_case name, as used in datasets and event names.
    pub fn name(self) -> &'static str {
        match self {
            ContactState::InAir => "in_air",
            ContactState::HittingBoard => "hitting_board",
            ContactState::HittingObject => "hitting_object",
            ContactState::ScrapingObject => "scraping_object",
            ContactState::SlicingObject => "slicing_object",
            ContactState::ScrapingBoard => "scraping_board",
        }
    }
}

/// What a simulator knows that no sensor does, for labelling and evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Backend time (s).
    pub t: f64,
    /// The knife's true contact state.
    pub contact: ContactState,
    /// The food on the board, by its class name.
    pub food: Option<String>,
    /// Thickness (m) of every slice cut off so far, in order.
    pub slices: Vec<f64>,
    /// Largest force magnitude (N) between knife and food or board since the start.
    pub peak_force: f64,
}

/// Why a backend could not observe or step.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BackendError {
    /// A command was refused (wrong number of arms, non-finite target).
    #[error("command refused: {0}")]
    BadCommand(String),
    /// The robot or its connection failed; motion has stopped.
    #[error("robot failure: {0}")]
    Robot(String),
    /// A sensor stream failed (dropped out, stalled, produced invalid data).
    #[error("sensor failure: {0}")]
    Sensor(String),
}

/// A robot backend: the simulator, the real Franka pair, or a scripted double for tests.
///
/// Contract: [`observe`](Backend::observe) fills the observation of the current time without
/// advancing it; [`step`](Backend::step) applies one command per arm and advances exactly one control
/// period. A backend that returns an error has stopped its arms; the executor does not call it again
/// except to observe.
pub trait Backend: Send {
    /// The backend's fixed description.
    fn info(&self) -> &BackendInfo;
    /// Current backend time (s).
    fn now(&self) -> f64;
    /// Fills `out` with the state at the current time. `out` is reused cycle after cycle, so a backend
    /// overwrites every field (and may keep the allocations of `out.arms` and `out.audio.samples`).
    fn observe(&mut self, out: &mut Observation) -> Result<(), BackendError>;
    /// Applies one command per arm (in the order of [`BackendInfo::arms`]) and advances one period.
    fn step(&mut self, commands: &[ArmCommand]) -> Result<(), BackendError>;
    /// The simulator's ground truth at the current time; `None` on hardware.
    fn ground_truth(&self) -> Option<GroundTruth> {
        None
    }
    /// Figures of the run so far for its summary, by name (a real robot's control-loop timing and
    /// `control_command_success_rate`); none by default.
    fn figures(&self) -> Vec<(String, f64)> {
        Vec::new()
    }
}

impl<B: Backend + ?Sized> Backend for Box<B> {
    fn info(&self) -> &BackendInfo {
        (**self).info()
    }

    fn now(&self) -> f64 {
        (**self).now()
    }

    fn observe(&mut self, out: &mut Observation) -> Result<(), BackendError> {
        (**self).observe(out)
    }

    fn step(&mut self, commands: &[ArmCommand]) -> Result<(), BackendError> {
        (**self).step(commands)
    }

    fn ground_truth(&self) -> Option<GroundTruth> {
        (**self).ground_truth()
    }

    fn figures(&self) -> Vec<(String, f64)> {
        (**self).figures()
    }
}

/// What a setup file says about its robot, read without connecting to it or starting a simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct BackendDescription {
    /// The backend's description: arms, microphones, rates, control period.
    pub info: BackendInfo,
    /// The limits of the safety envelope the setup file states.
    pub safety: SafetyLimits,
}

/// What a run asks of a backend when it opens one.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OpenOptions {
    /// The random seed of backends that draw (a simulator's instances, noise and faults).
    pub seed: u64,
    /// The object on the board, for backends that simulate one; others ignore it.
    pub food: Option<String>,
}

/// Why a setup file could not be used. The message names the file, and the line and column where it
/// can (`robots/sim.ron:12:5: …`); a command exits 2 on it, before anything moves.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct SetupError {
    /// What is wrong, located.
    pub message: String,
}

impl SetupError {
    /// An error with a located message.
    pub fn new(message: impl Into<String>) -> Self {
        SetupError {
            message: message.into(),
        }
    }
}

/// A kind of backend, as a setup file names it by its top-level struct (`SimSetup(…)`).
///
/// A backend crate registers one through [`crate::Registrar::register_backend`]; the command line
/// picks the kind a setup file names and has no code of its own for any backend.
pub trait BackendKind: Send + Sync {
    /// One line for people (`the simulator: two Pandas, cutting physics, contact microphones`).
    fn summary(&self) -> &str;

    /// Reads and checks the setup file and describes the robot, without connecting to anything or
    /// starting a simulation: `sous validate` checks trees against this.
    fn describe(&self, setup: &Path) -> Result<BackendDescription, SetupError>;

    /// Opens the robot of the setup file, ready to observe and step.
    fn open(&self, setup: &Path, options: &OpenOptions) -> Result<Box<dyn Backend>, SetupError>;

    /// Clears the errors of a robot that stopped (a reflex, a collision) so that it can move
    /// again (`sous robot recover`): every arm, or the one named. Returns one line per arm.
    fn recover(&self, setup: &Path, arm: Option<&str>) -> Result<Vec<String>, MaintenanceError> {
        let _ = (setup, arm);
        Err(MaintenanceError::Unsupported(format!(
            "{}: this kind of robot has no error recovery",
            setup.display()
        )))
    }

    /// Records strokes that a person guides the arm through by hand (`sous demo record`).
    fn record_demonstrations(
        &self,
        setup: &Path,
        request: &DemoRequest,
    ) -> Result<Vec<Stroke>, MaintenanceError> {
        let _ = request;
        Err(MaintenanceError::Unsupported(format!(
            "{}: this kind of robot cannot be guided by hand",
            setup.display()
        )))
    }
}

/// What `sous demo record` asks of a backend.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoRequest {
    /// The arm to guide.
    pub arm: String,
    /// Stop after this many strokes.
    pub strokes: usize,
    /// Stop after this many seconds, strokes or not.
    pub max_time: f64,
    /// Samples per second written for a stroke.
    pub rate: f64,
    /// A stroke starts when the tool moves faster than this (m/s) ...
    pub start_speed: f64,
    /// ... and ends when it has moved slower than `start_speed / 4` for this long (s).
    pub still_time: f64,
}

/// One hand-guided stroke: the tool's position relative to where the stroke started, in the tool's
/// frame at that moment (x along the blade, z up it), as `sous dmp fit` reads demonstrations.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Stroke {
    /// Seconds since the stroke started.
    pub t: Vec<f64>,
    /// Positions (m).
    pub xyz: Vec<[f64; 3]>,
}

/// Why a maintenance command (`sous robot recover`, `sous demo record`) failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MaintenanceError {
    /// The setup file or a request is wrong; nothing moved (exit 2).
    #[error("{0}")]
    BadInput(String),
    /// The backend does not offer it (exit 2).
    #[error("{0}")]
    Unsupported(String),
    /// The robot refused or failed (exit 1).
    #[error("{0}")]
    Failed(String),
}
