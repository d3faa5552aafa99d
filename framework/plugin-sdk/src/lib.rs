//! The plugin ABI of sous, and the SDK that lets a plugin author write ordinary Rust.
//!
//! Rust has no stable ABI: trait objects, `String` and `Vec` layouts may differ between two builds, so
//! a plugin built by another compiler version must never exchange them with the host (bevy removed
//! its Rust-ABI dynamic plugins for this reason). A sous plugin is a `cdylib` that exports one
//! `extern "C"` function, [`ENTRY_SYMBOL`], returning a `#[repr(C)]` [`PluginTable`]: a magic number,
//! the ABI version (major, minor), the table's own size, the plugin's name and version, and one
//! [`NodeTable`] of plain function pointers per node kind. Configuration crosses as RON text, tick data
//! as the plain structs [`TickInput`] and [`TickOutput`]; every entry point catches panics; the host
//! never unloads a library.
//!
//! # Writing a plugin
//!
//! ```ignore
//! use sous_plugin_sdk::{export_plugin, PluginNode};
//! use sous_api::{Skill, Status, TickContext, NodeError, BuildContext, BuildError, ParamSpec, ParamType, Literal};
//!
//! struct Pause { left: u32 }
//! impl Skill for Pause {
//!     fn tick(&mut self, _ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
//!         self.left = self.left.saturating_sub(1);
//!         Ok(if self.left == 0 { Status::Success } else { Status::Running })
//!     }
//! }
//! impl PluginNode for Pause {
//!     const NAME: &'static str = "mine.pause";
//!     const SUMMARY: &'static str = "Waits a number of cycles.";
//!     fn params() -> Vec<ParamSpec> { vec![ParamSpec::required("cycles", ParamType::Integer { min: Some(1), max: None }, "Cycles to wait.")] }
//!     fn build(config: &str, _ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> { /* parse config with ron */ }
//! }
//! export_plugin!(name: "mine", version: "0.1.0", skills: [Pause], conditions: [], monitors: []);
//! ```
//!
//! # Limitations
//!
//! A plugin node sees its own blackboard, not the host's: events it posts reach the host's event log
//! (by name), but it cannot read host keys. At most [`MAX_ARMS`] arms and [`MAX_EVENTS`] events per
//! call cross the boundary.

#![allow(
    unsafe_code,
    reason = "this crate is the C ABI; every unsafe block states its invariant"
)]

use std::ffi::{c_char, c_void};

pub use sous_api;

/// The symbol every plugin exports.
pub const ENTRY_SYMBOL: &str = "sous_plugin_entry";
/// `b"SOUSPLG\0"` as a little-endian `u64`.
pub const ABI_MAGIC: u64 = u64::from_le_bytes(*b"SOUSPLG\0");
/// Bumped on any layout change of existing fields.
pub const ABI_MAJOR: u16 = 1;
/// Bumped on append-only additions.
pub const ABI_MINOR: u16 = 0;

/// Most arms one call carries.
pub const MAX_ARMS: usize = 4;
/// Most events one call returns.
pub const MAX_EVENTS: usize = 8;
/// Longest event name, in bytes.
pub const EVENT_NAME_LEN: usize = 48;

/// [`NodeTable::kind`] of a skill.
pub const KIND_SKILL: u32 = 1;
/// [`NodeTable::kind`] of a condition.
pub const KIND_CONDITION: u32 = 2;
/// [`NodeTable::kind`] of a monitor.
pub const KIND_MONITOR: u32 = 3;

/// [`TickOutput::status`]: Running.
pub const STATUS_RUNNING: u8 = 0;
/// [`TickOutput::status`]: Success.
pub const STATUS_SUCCESS: u8 = 1;
/// [`TickOutput::status`]: Failure.
pub const STATUS_FAILURE: u8 = 2;

/// Return code: done.
pub const RC_OK: i32 = 0;
/// Return code: the node returned an error; `last_error` has it.
pub const RC_ERROR: i32 = -1;
/// Return code: the node panicked; `last_error` has the message; the instance is poisoned.
pub const RC_PANIC: i32 = -2;

/// The type of the entry function.
pub type EntryFn = unsafe extern "C" fn(host_major: u16, host_minor: u16) -> *const PluginTable;

/// What a plugin library describes about itself.
#[repr(C)]
#[derive(Debug)]
pub struct PluginTable {
    /// [`ABI_MAGIC`].
    pub magic: u64,
    /// [`ABI_MAJOR`] of the SDK the plugin was built with.
    pub abi_major: u16,
    /// [`ABI_MINOR`] of the SDK the plugin was built with.
    pub abi_minor: u16,
    /// `size_of::<PluginTable>()` as built.
    pub struct_size: u32,
    /// The package id (`sous.example`), NUL-terminated.
    pub name: *const c_char,
    /// The package version, NUL-terminated.
    pub version: *const c_char,
    /// The compiler that built it, informational.
    pub rustc_hint: *const c_char,
    /// Number of node tables.
    pub node_count: u32,
    /// The node tables.
    pub nodes: *const NodeTable,
}

/// Creates an instance. `config` is the node's validated parameters as RON text, `context` a RON
/// `(arms: ["knife", …])`. On success writes the instance to `out` and returns [`RC_OK`]; on failure
/// writes up to `err_cap` bytes of message to `err`, its length to `err_len`, and returns an error code.
pub type CreateFn = unsafe extern "C" fn(
    config: *const u8,
    config_len: usize,
    context: *const u8,
    context_len: usize,
    out: *mut *mut c_void,
    err: *mut u8,
    err_cap: usize,
    err_len: *mut usize,
) -> i32;
/// Frees an instance.
pub type DestroyFn = unsafe extern "C" fn(inst: *mut c_void);
/// Starts, ticks or halts a skill or condition; observes or updates a monitor.
pub type CallFn = unsafe extern "C" fn(
    inst: *mut c_void,
    input: *const TickInput,
    output: *mut TickOutput,
) -> i32;
/// A monitor's period (s).
pub type PeriodFn = unsafe extern "C" fn(inst: *mut c_void) -> f64;
/// The arms a skill moves: writes up to `cap` indices, returns how many there are.
pub type ArmsFn = unsafe extern "C" fn(inst: *mut c_void, out: *mut u32, cap: usize) -> usize;
/// Copies the last error message into `buf`, returns its full length.
pub type LastErrorFn = unsafe extern "C" fn(inst: *mut c_void, buf: *mut u8, cap: usize) -> usize;

/// One node kind of a plugin.
#[repr(C)]
#[derive(Debug)]
pub struct NodeTable {
    /// `size_of::<NodeTable>()` as built.
    pub struct_size: u32,
    /// [`KIND_SKILL`], [`KIND_CONDITION`] or [`KIND_MONITOR`].
    pub kind: u32,
    /// The node's namespaced name, NUL-terminated.
    pub name: *const c_char,
    /// One line for people, NUL-terminated.
    pub summary: *const c_char,
    /// The parameter schema, a RON list of `sous_api::ParamSpec`, NUL-terminated.
    pub params_ron: *const c_char,
    /// Creates an instance.
    pub create: CreateFn,
    /// Frees an instance.
    pub destroy: DestroyFn,
    /// Skills and conditions: first tick.
    pub start: CallFn,
    /// Skills: a tick; conditions: a check (status Success or Failure).
    pub tick: CallFn,
    /// Skills: halt.
    pub halt: CallFn,
    /// Monitors: every cycle.
    pub observe: CallFn,
    /// Monitors: once per period.
    pub update: CallFn,
    /// Monitors: the period.
    pub period: PeriodFn,
    /// Skills: the arms they move.
    pub arms: ArmsFn,
    /// The last error of an instance.
    pub last_error: LastErrorFn,
}

/// One arm's state, as plain data.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ArmPod {
    /// Joint positions.
    pub q: [f64; 7],
    /// Joint velocities.
    pub dq: [f64; 7],
    /// Tool position (m).
    pub position: [f64; 3],
    /// Tool orientation quaternion (x, y, z, w).
    pub orientation: [f64; 4],
    /// Tool twist.
    pub twist: [f64; 6],
    /// Wrench estimate (fx, fy, fz, tx, ty, tz).
    pub wrench: [f64; 6],
    /// Wrench sample time.
    pub wrench_t: f64,
    /// Gripper opening (m).
    pub gripper_width: f64,
    /// Contact flags, 0 or 1.
    pub contact: [u8; 6],
}

/// One arm's command, as plain data.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CommandPod {
    /// Target position (m).
    pub position: [f64; 3],
    /// Target orientation (x, y, z, w).
    pub orientation: [f64; 4],
    /// Stiffness per axis.
    pub stiffness: [f64; 6],
    /// Damping ratio.
    pub damping_ratio: f64,
    /// Feed-forward wrench.
    pub feedforward: [f64; 6],
    /// Gripper target width (m), used when `has_gripper` is 1.
    pub gripper_width: f64,
    /// Gripper force (N).
    pub gripper_force: f64,
    /// Whether the gripper fields hold a command.
    pub has_gripper: u8,
}

/// An event posted by a plugin node.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventPod {
    /// UTF-8 name bytes.
    pub name: [u8; EVENT_NAME_LEN],
    /// Used length of `name`.
    pub name_len: u32,
    /// When (s).
    pub t: f64,
}

impl Default for EventPod {
    fn default() -> Self {
        EventPod {
            name: [0; EVENT_NAME_LEN],
            name_len: 0,
            t: 0.0,
        }
    }
}

/// What the host passes to every call.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct TickInput {
    /// Backend time (s).
    pub t: f64,
    /// Control period (s).
    pub dt: f64,
    /// Start of the enclosing scope (s), see `sous_api::TickContext::scope_start`.
    pub scope_start: f64,
    /// Arms in use.
    pub arm_count: u32,
    /// Audio channels interleaved in `audio`.
    pub audio_channels: u32,
    /// Per-arm state.
    pub arms: [ArmPod; MAX_ARMS],
    /// The arms' current commands.
    pub commands: [CommandPod; MAX_ARMS],
    /// New audio samples, valid during the call only.
    pub audio: *const f32,
    /// Number of samples at `audio`.
    pub audio_len: usize,
    /// Frame index of the first sample.
    pub audio_first_frame: u64,
}

impl Default for TickInput {
    fn default() -> Self {
        TickInput {
            t: 0.0,
            dt: 0.0,
            scope_start: 0.0,
            arm_count: 0,
            audio_channels: 0,
            arms: [ArmPod::default(); MAX_ARMS],
            commands: [CommandPod::default(); MAX_ARMS],
            audio: std::ptr::null(),
            audio_len: 0,
            audio_first_frame: 0,
        }
    }
}

/// What a call returns.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct TickOutput {
    /// [`STATUS_RUNNING`], [`STATUS_SUCCESS`] or [`STATUS_FAILURE`].
    pub status: u8,
    /// Bit `i` set: `commands[i]` is a new command for arm `i`.
    pub command_mask: u32,
    /// New commands, by arm.
    pub commands: [CommandPod; MAX_ARMS],
    /// Events posted.
    pub event_count: u32,
    /// The events.
    pub events: [EventPod; MAX_EVENTS],
}

impl Default for TickOutput {
    fn default() -> Self {
        TickOutput {
            status: STATUS_FAILURE,
            command_mask: 0,
            commands: [CommandPod::default(); MAX_ARMS],
            event_count: 0,
            events: [EventPod::default(); MAX_EVENTS],
        }
    }
}

mod convert;
mod export;

pub use convert::{command_from_pod, command_to_pod, fill_arm_pod, observation_from_input};
pub use export::{
    AsCondition, AsMonitor, AsSkill, Instance, PluginNode, StaticTable, Table, create_instance,
    table_for,
};
