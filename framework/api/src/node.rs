//! The node traits: what a skill, a condition and a monitor implement, and the context each gets.
//!
//! Lifecycle (the framework guarantees it, whatever the tree's shape):
//! - a leaf is built once, when the tree is loaded, from its validated parameters;
//! - [`Skill::start`] is called on a leaf's first tick after it was idle, then [`Skill::tick`] in the
//!   same cycle;
//! - [`Skill::halt`] is called exactly once when a leaf that was Running is pre-empted (a race another
//!   child won, a timeout, a reactive re-check); the arms it moves are then held still at their
//!   measured pose;
//! - a leaf that returns Success or Failure is idle again and will be started anew if ticked later.

use crate::backend::{BackendInfo, Observation};
use crate::blackboard::{Blackboard, EventKind, KeyId, ValueType};
use crate::motion::ArmCommand;
use crate::sensor::{StreamId, StreamInfo};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The result of ticking a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// Still working: tick again next cycle.
    Running,
    /// Done, and it worked.
    Success,
    /// Done, and it did not work.
    Failure,
}

impl Status {
    /// The status's lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Success => "success",
            Status::Failure => "failure",
        }
    }
}

/// The command slot of every arm for the cycle being ticked.
///
/// Every arm keeps its previous command unless a node writes a new one; the executor fills the slots
/// with holding commands when a run starts. Each slot remembers which leaf wrote it last and in which
/// cycle, so that halting a leaf holds every arm it moved, and never an arm another leaf has just
/// commanded.
#[derive(Debug, Clone, Default)]
pub struct ArmCommands {
    commands: Vec<ArmCommand>,
    last_write: Vec<Option<ArmWrite>>,
    writer: u32,
    cycle: u64,
}

/// Who wrote an arm's command, and when.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArmWrite {
    /// The writing leaf's id.
    pub leaf: u32,
    /// The executor's cycle count at the write.
    pub cycle: u64,
}

impl ArmCommands {
    /// Slots initialised with the given commands, one per arm.
    pub fn new(commands: Vec<ArmCommand>) -> Self {
        let n = commands.len();
        ArmCommands {
            commands,
            last_write: vec![None; n],
            writer: u32::MAX,
            cycle: 0,
        }
    }

    /// Number of arms.
    pub fn len(&self) -> usize {
        self.commands.len()
    }

    /// Whether there are no arms.
    pub fn is_empty(&self) -> bool {
        self.commands.is_empty()
    }

    /// Framework use: the leaf whose writes follow, in the given cycle.
    pub fn begin_writes(&mut self, leaf: u32, cycle: u64) {
        self.writer = leaf;
        self.cycle = cycle;
    }

    /// Who last wrote the command of `arm`, if a leaf did.
    pub fn last_write(&self, arm: usize) -> Option<ArmWrite> {
        self.last_write.get(arm).copied().flatten()
    }

    /// The current command of `arm`.
    pub fn get(&self, arm: usize) -> Option<&ArmCommand> {
        self.commands.get(arm)
    }

    /// Replaces the command of `arm`; an arm index the backend does not have is ignored and reported.
    pub fn set(&mut self, arm: usize, command: ArmCommand) -> Result<(), NodeError> {
        match self.commands.get_mut(arm) {
            Some(slot) => {
                *slot = command;
                if let Some(w) = self.last_write.get_mut(arm) {
                    *w = Some(ArmWrite {
                        leaf: self.writer,
                        cycle: self.cycle,
                    });
                }
                Ok(())
            }
            None => Err(NodeError::new(format!("no arm with index {arm}"))),
        }
    }

    /// Every slot, in arm order.
    pub fn as_slice(&self) -> &[ArmCommand] {
        &self.commands
    }

    /// Every slot, mutable, in arm order.
    pub fn as_mut_slice(&mut self) -> &mut [ArmCommand] {
        &mut self.commands
    }
}

/// What a skill or condition sees during one tick.
#[derive(Debug)]
pub struct TickContext<'a> {
    /// Backend time (s).
    pub t: f64,
    /// Control period (s).
    pub dt: f64,
    /// Start time (s) of the innermost enclosing `Until`, `Repeat` or `Retry` iteration, or of the run:
    /// event conditions look for events at or after it.
    pub scope_start: f64,
    /// This cycle's observation.
    pub obs: &'a Observation,
    /// The run's blackboard.
    pub blackboard: &'a mut Blackboard,
    /// The command slot of every arm.
    pub commands: &'a mut ArmCommands,
}

/// What a monitor sees when it updates.
#[derive(Debug)]
pub struct MonitorContext<'a> {
    /// Backend time (s).
    pub t: f64,
    /// This cycle's observation.
    pub obs: &'a Observation,
    /// The run's blackboard, where the monitor posts its outputs and events.
    pub blackboard: &'a mut Blackboard,
    /// This monitor's index as an event source.
    pub source: u32,
}

/// A failure inside a node: the node fails (and its arms hold still), the run goes on with the tree's
/// failure handling.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct NodeError {
    /// What went wrong, for people.
    pub message: String,
}

impl NodeError {
    /// An error with a message.
    pub fn new(message: impl Into<String>) -> Self {
        NodeError {
            message: message.into(),
        }
    }
}

/// A motion skill or any other long-running action.
pub trait Skill: Send {
    /// Called on the first tick after the node was idle, before [`tick`](Skill::tick) in the same
    /// cycle: capture the start pose, reset phase and baselines.
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        let _ = ctx;
        Ok(())
    }

    /// One control cycle of work. Return `Running` to be ticked again.
    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError>;

    /// The node was Running and has been pre-empted. The executor holds [`arms`](Skill::arms) still
    /// afterwards; use this to release resources or reset state.
    fn halt(&mut self, ctx: &mut TickContext<'_>) {
        let _ = ctx;
    }

    /// The arms this skill commands (indices into [`BackendInfo::arms`]); they are held still at their
    /// measured pose when the skill is halted or fails with an error.
    fn arms(&self) -> &[usize] {
        &[]
    }
}

/// A check that answers at once: Success when true, Failure when false.
pub trait Condition: Send {
    /// Called on the first check after the node was idle.
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        let _ = ctx;
        Ok(())
    }

    /// Evaluates the condition.
    fn check(&mut self, ctx: &mut TickContext<'_>) -> Result<bool, NodeError>;
}

/// A monitor: watches the sensor streams at its own rate and posts events and values.
pub trait Monitor: Send {
    /// Seconds between two updates (0.01 for 100 Hz). Must be positive.
    fn period(&self) -> f64;

    /// Called every control cycle with the new observation: buffer the samples the next update needs.
    /// Must be cheap and must not allocate. An error is a monitor failure, and stops motion at once.
    fn observe(&mut self, obs: &Observation) -> Result<(), NodeError> {
        let _ = obs;
        Ok(())
    }

    /// Called once per period: compute, then post events and values to the blackboard. An error is a
    /// monitor failure, and a monitor failure stops motion.
    fn update(&mut self, ctx: &mut MonitorContext<'_>) -> Result<(), NodeError>;
}

/// Why a node could not be built from its parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct BuildError {
    /// What is wrong, for people.
    pub message: String,
    /// The parameter at fault, when one is.
    pub param: Option<String>,
}

impl BuildError {
    /// An error about the node as a whole.
    pub fn new(message: impl Into<String>) -> Self {
        BuildError {
            message: message.into(),
            param: None,
        }
    }

    /// An error about one parameter; the framework points at that parameter in the tree file.
    pub fn param(param: impl Into<String>, message: impl Into<String>) -> Self {
        BuildError {
            message: message.into(),
            param: Some(param.into()),
        }
    }
}

/// How a node uses a blackboard key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KeyAccess {
    /// The node only reads the key: someone else must write it, or the tree must set it.
    Read,
    /// The node reads the key when something has written it, and does without it otherwise (an
    /// override): nothing needs to write it.
    ReadIfSet,
    /// The node writes the key (and may read it back).
    Write,
}

/// One blackboard key a node declared while it was built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyUse {
    /// The key.
    pub name: String,
    /// Its type.
    pub ty: ValueType,
    /// Whether the node reads or writes it.
    pub access: KeyAccess,
    /// The parameter that named the key, so that a problem is located at it.
    pub param: Option<String>,
}

/// What a node factory may use while building a node.
///
/// A node declares here every blackboard key it reads or writes and every sensor stream it
/// subscribes to, so that a tree whose condition reads a key that nothing writes is refused before
/// anything moves, and so that a plugin node's keys can be carried across the plugin boundary.
#[derive(Debug)]
pub struct BuildContext<'a> {
    backend: &'a BackendInfo,
    blackboard: &'a mut Blackboard,
    base_dir: &'a Path,
    streams: &'a [StreamInfo],
    keys: Vec<KeyUse>,
}

impl<'a> BuildContext<'a> {
    /// A context for building nodes against `backend`, declaring keys on `blackboard`, resolving
    /// relative paths against `base_dir` and subscribing to `streams`.
    pub fn new(
        backend: &'a BackendInfo,
        blackboard: &'a mut Blackboard,
        base_dir: &'a Path,
        streams: &'a [StreamInfo],
    ) -> Self {
        BuildContext {
            backend,
            blackboard,
            base_dir,
            streams,
            keys: Vec::new(),
        }
    }

    /// The backend the tree will run on: its arms with their bases, microphones, rates and control
    /// period.
    pub fn backend(&self) -> &BackendInfo {
        self.backend
    }

    /// The folder relative paths in parameters resolve against.
    pub fn base_dir(&self) -> &Path {
        self.base_dir
    }

    /// The sensor streams of the tree, in [`StreamId`] order.
    pub fn streams(&self) -> &[StreamInfo] {
        self.streams
    }

    /// The keys declared so far through [`reads`](Self::reads) and [`writes`](Self::writes).
    pub fn key_uses(&self) -> &[KeyUse] {
        &self.keys
    }

    /// Takes the keys declared so far, leaving none.
    pub fn take_key_uses(&mut self) -> Vec<KeyUse> {
        std::mem::take(&mut self.keys)
    }

    fn declare(
        &mut self,
        param: Option<&str>,
        name: &str,
        ty: ValueType,
        access: KeyAccess,
    ) -> Result<KeyId, BuildError> {
        let id = self.blackboard.declare(name, ty).map_err(|e| BuildError {
            message: e.to_string(),
            param: param.map(str::to_string),
        })?;
        self.keys.push(KeyUse {
            name: name.to_string(),
            ty,
            access,
            param: param.map(str::to_string),
        });
        Ok(id)
    }

    /// Declares that the node reads key `name` of type `ty`, named by parameter `param`. Something
    /// else in the tree must write it.
    pub fn reads(&mut self, param: &str, name: &str, ty: ValueType) -> Result<KeyId, BuildError> {
        self.declare(Some(param), name, ty, KeyAccess::Read)
    }

    /// Declares that the node reads key `name` of type `ty` when something has written it, and does
    /// without it otherwise: unlike [`reads`](Self::reads), no writer is required.
    pub fn reads_if_set(
        &mut self,
        param: &str,
        name: &str,
        ty: ValueType,
    ) -> Result<KeyId, BuildError> {
        self.declare(Some(param), name, ty, KeyAccess::ReadIfSet)
    }

    /// Declares that the node writes key `name` of type `ty`, named by parameter `param`.
    pub fn writes(&mut self, param: &str, name: &str, ty: ValueType) -> Result<KeyId, BuildError> {
        self.declare(Some(param), name, ty, KeyAccess::Write)
    }

    /// Declares a key use that no parameter names (a fixed key of the node).
    pub fn uses(
        &mut self,
        name: &str,
        ty: ValueType,
        access: KeyAccess,
    ) -> Result<KeyId, BuildError> {
        self.declare(None, name, ty, access)
    }

    /// Interns an event kind the node posts or waits for.
    pub fn event(&mut self, name: &str) -> EventKind {
        self.blackboard.event_kind(name)
    }

    /// Subscribes to the sensor stream called `name`, named by parameter `param`; an error names the
    /// streams the tree has.
    pub fn stream(&self, param: &str, name: &str) -> Result<StreamId, BuildError> {
        match self.streams.iter().position(|s| s.name == name) {
            Some(i) => Ok(StreamId(i as u32)),
            None => {
                let names: Vec<&str> = self.streams.iter().map(|s| s.name.as_str()).collect();
                let have = if names.is_empty() {
                    "the tree has no sensor streams (add one under `sensors:`)".to_string()
                } else {
                    format!("its streams are: {}", names.join(", "))
                };
                Err(BuildError::param(
                    param,
                    format!("no sensor stream named `{name}`; {have}"),
                ))
            }
        }
    }

    /// The index of the arm called `name`, or an error about parameter `param` naming the arms there
    /// are.
    pub fn arm(&self, param: &str, name: &str) -> Result<usize, BuildError> {
        self.backend.arm_index(name).ok_or_else(|| {
            let names: Vec<&str> = self.backend.arms.iter().map(|a| a.name.as_str()).collect();
            BuildError::param(
                param,
                format!(
                    "no arm named `{name}` on this robot; its arms are: {}",
                    names.join(", ")
                ),
            )
        })
    }

    /// Resolves a path parameter against [`base_dir`](Self::base_dir); an absolute path stays as it
    /// is.
    pub fn path(&self, relative: &str) -> std::path::PathBuf {
        self.base_dir.join(relative)
    }
}
