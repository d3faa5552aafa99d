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
use crate::blackboard::Blackboard;
use crate::motion::ArmCommand;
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

/// What a node factory may use while building a node.
#[derive(Debug)]
pub struct BuildContext<'a> {
    /// The backend the tree will run on.
    pub backend: &'a BackendInfo,
    /// The run's blackboard: declare the keys the node reads and writes, intern event kinds.
    pub blackboard: &'a mut Blackboard,
    /// Folder that relative paths in parameters are resolved against (the project root).
    pub base_dir: &'a Path,
}

impl BuildContext<'_> {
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

    /// Resolves a path parameter against the project root.
    pub fn path(&self, relative: &str) -> std::path::PathBuf {
        self.base_dir.join(relative)
    }
}
