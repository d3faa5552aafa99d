//! The plugin ABI of sous, and the SDK that turns any node package into a plugin.
//!
//! Rust has no stable ABI: trait objects, `String` and `Vec` layouts may differ between two builds, so
//! a plugin built by another compiler version must never exchange them with the host (bevy removed
//! its Rust-ABI dynamic plugins for this reason). A sous plugin is a `cdylib` that exports one
//! `extern "C"` function, [`ENTRY_SYMBOL`], returning a `#[repr(C)]` [`PluginTable`]: a magic number,
//! the ABI version (major, minor), the table's own size, the package's name and version, one
//! [`NodeTable`] per node kind (name, kind, summary, parameter schema), and the plugin's function
//! pointers. Configuration and descriptions cross as RON text, tick data as the plain structs
//! [`TickInput`] and [`TickOutput`], blackboard values, events and sensor frames as records in a
//! byte buffer ([`codec`]); every entry point catches panics; the host never unloads a library.
//!
//! # One authoring model
//!
//! A plugin is written exactly like a built-in package: node types implementing `sous_api::Skill`,
//! `Condition`, `Monitor` or `Sensor`, a parameter struct per node (`#[derive(NodeParams)]`), and a
//! `sous_api::Package` whose `register` lists them. Linked into `sous`, the registry calls `register`;
//! built as a `cdylib`, one line exports the same package:
//!
//! ```ignore
//! sous_plugin_sdk::export_plugin!(my_crate::MyPackage);
//! ```
//!
//! Inside the plugin the SDK registers the package into its own registrar, keeps the factories, and
//! serves the host's calls by building and driving the very same boxed nodes. A plugin node sees what
//! a built-in one sees: the real backend description, paths resolved against the same folder, the
//! blackboard keys it declared (values of every type cross in both directions), the sensor streams it
//! subscribed to, events, and its arms' commands.
//!
//! # Limitations
//!
//! At most [`MAX_ARMS`] arms cross the boundary. Backends are linked into sous, not loaded as plugins.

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
/// Bumped on any layout change of existing fields. Version 2 carries typed blackboard values, the
/// real backend description, sensor streams, and one function table per plugin.
pub const ABI_MAJOR: u16 = 2;
/// Bumped on append-only additions.
pub const ABI_MINOR: u16 = 0;

/// Most arms one call carries.
pub const MAX_ARMS: usize = 4;

/// [`NodeTable::kind`] of a skill.
pub const KIND_SKILL: u32 = 1;
/// [`NodeTable::kind`] of a condition.
pub const KIND_CONDITION: u32 = 2;
/// [`NodeTable::kind`] of a monitor.
pub const KIND_MONITOR: u32 = 3;
/// [`NodeTable::kind`] of a sensor.
pub const KIND_SENSOR: u32 = 4;

/// [`PluginTable::call`] operation: a skill's or condition's first tick.
pub const OP_START: u32 = 1;
/// [`PluginTable::call`] operation: a skill's tick (status in [`TickOutput::status`]).
pub const OP_TICK: u32 = 2;
/// [`PluginTable::call`] operation: a skill is halted.
pub const OP_HALT: u32 = 3;
/// [`PluginTable::call`] operation: a condition's check (Success or Failure).
pub const OP_CHECK: u32 = 4;
/// [`PluginTable::call`] operation: a monitor's every-cycle observation.
pub const OP_OBSERVE: u32 = 5;
/// [`PluginTable::call`] operation: a monitor's periodic update.
pub const OP_UPDATE: u32 = 6;
/// [`PluginTable::call`] operation: a sensor's frame (returned as a frame record).
pub const OP_SAMPLE: u32 = 7;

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
    /// The SDK and compiler that built it, informational.
    pub rustc_hint: *const c_char,
    /// Null, or why the plugin could not set itself up (its package refused to register): the host
    /// refuses the plugin with this message.
    pub load_error: *const c_char,
    /// Number of node tables.
    pub node_count: u32,
    /// The node tables; their stride is the `struct_size` of the first.
    pub nodes: *const NodeTable,
    /// Creates an instance of a node kind.
    pub create: CreateFn,
    /// Frees an instance.
    pub destroy: DestroyFn,
    /// Describes an instance (RON [`InstanceInfo`]).
    pub describe: DescribeFn,
    /// Runs one operation (`OP_*`) on an instance.
    pub call: CallFn,
    /// Copies an instance's last error.
    pub last_error: LastErrorFn,
}

/// Creates an instance of node kind number `node` (an index into [`PluginTable::nodes`]). `config` is
/// the node's validated parameters as RON text, `context` a RON [`CreateContext`]. On success writes
/// the instance to `out` and returns [`RC_OK`]; on failure writes up to `err_cap` bytes of message to
/// `err`, its full length to `err_len`, and returns an error code.
pub type CreateFn = unsafe extern "C" fn(
    node: u32,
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
/// Writes up to `cap` bytes of the instance's RON [`InstanceInfo`] to `buf`; returns its full length.
pub type DescribeFn = unsafe extern "C" fn(inst: *mut c_void, buf: *mut u8, cap: usize) -> usize;
/// Runs operation `op` on an instance.
pub type CallFn = unsafe extern "C" fn(
    inst: *mut c_void,
    op: u32,
    input: *const TickInput,
    output: *mut TickOutput,
) -> i32;
/// Copies the last error message into `buf`, returns its full length.
pub type LastErrorFn = unsafe extern "C" fn(inst: *mut c_void, buf: *mut u8, cap: usize) -> usize;

/// One node kind of a plugin.
#[repr(C)]
#[derive(Debug)]
pub struct NodeTable {
    /// `size_of::<NodeTable>()` as built.
    pub struct_size: u32,
    /// [`KIND_SKILL`], [`KIND_CONDITION`], [`KIND_MONITOR`] or [`KIND_SENSOR`].
    pub kind: u32,
    /// The node's namespaced name, NUL-terminated.
    pub name: *const c_char,
    /// One line for people, NUL-terminated.
    pub summary: *const c_char,
    /// The parameter schema, a RON list of `sous_api::ParamSpec`, NUL-terminated.
    pub params_ron: *const c_char,
}

/// What the host tells a node it creates (RON text across the boundary).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CreateContext {
    /// The backend the tree runs on.
    pub backend: sous_api::BackendInfo,
    /// The folder relative paths resolve against.
    pub base_dir: std::path::PathBuf,
    /// The tree's sensor streams, in `StreamId` order.
    pub streams: Vec<sous_api::StreamInfo>,
}

/// What an instance tells the host about itself once it is built (RON text across the boundary).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InstanceInfo {
    /// Every blackboard key of the node's own blackboard, in key-id order: records name keys by
    /// these indices.
    pub keys: Vec<(String, sous_api::ValueType)>,
    /// How the node uses them, as it declared.
    pub uses: Vec<sous_api::KeyUse>,
    /// Skills: the arms it moves.
    pub arms: Vec<u32>,
    /// Monitors: seconds between updates.
    pub period: Option<f64>,
    /// Sensors: the stream it publishes.
    pub stream: Option<sous_api::StreamInfo>,
    /// The event kinds it interned while it was built (posts or waits for).
    pub events: Vec<String>,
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

/// A sensor stream's frames of this cycle, as plain data.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct StreamPod {
    /// Index of the first frame since the start of the run.
    pub first_frame: u64,
    /// Time of the latest frame (s).
    pub t: f64,
    /// Channels interleaved in `samples`.
    pub channels: u32,
    /// The samples, valid during the call only.
    pub samples: *const f64,
    /// Number of values at `samples`.
    pub len: usize,
}

/// What the host passes to every call.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct TickInput {
    /// `size_of::<TickInput>()` as the host built it: a plugin reads only the fields it covers.
    pub struct_size: u32,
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
    /// The tree's sensor streams, in `StreamId` order, valid during the call only.
    pub streams: *const StreamPod,
    /// Number of streams at `streams`.
    pub stream_count: usize,
    /// What changed on the host since the node's last call: value records of the keys it declared
    /// (by its own key ids) and event records of the events posted ([`codec`]). Valid during the
    /// call only.
    pub values: *const u8,
    /// Bytes at `values`.
    pub values_len: usize,
}

impl Default for TickInput {
    fn default() -> Self {
        TickInput {
            struct_size: std::mem::size_of::<TickInput>() as u32,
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
            streams: std::ptr::null(),
            stream_count: 0,
            values: std::ptr::null(),
            values_len: 0,
        }
    }
}

/// What a call returns.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct TickOutput {
    /// `size_of::<TickOutput>()` as the host built it: a plugin writes only the fields it covers.
    pub struct_size: u32,
    /// [`STATUS_RUNNING`], [`STATUS_SUCCESS`] or [`STATUS_FAILURE`].
    pub status: u8,
    /// Bit `i` set: `commands[i]` is a new command for arm `i`.
    pub command_mask: u32,
    /// New commands, by arm.
    pub commands: [CommandPod; MAX_ARMS],
    /// Records the node produced in this call (blackboard writes, events, a sensor frame; see
    /// [`codec`]), in plugin memory that stays valid until the next call on the same instance.
    pub records: *const u8,
    /// Bytes at `records`.
    pub records_len: usize,
}

impl Default for TickOutput {
    fn default() -> Self {
        TickOutput {
            struct_size: std::mem::size_of::<TickOutput>() as u32,
            status: STATUS_FAILURE,
            command_mask: 0,
            commands: [CommandPod::default(); MAX_ARMS],
            records: std::ptr::null(),
            records_len: 0,
        }
    }
}

pub mod codec;
mod convert;
mod export;

pub use convert::{command_from_pod, command_to_pod, fill_arm_pod, observation_from_input};
pub use export::{Plugin, create_from, plugin_entry};

/// Exports a node package as a plugin: the entry symbol and the tables of its node kinds.
///
/// ```ignore
/// sous_plugin_sdk::export_plugin!(my_crate::MyPackage);
/// ```
///
/// The argument is any expression of a type that implements `sous_api::Package`; it is evaluated
/// once, when the host first loads the library.
#[macro_export]
macro_rules! export_plugin {
    ($package:expr $(,)?) => {
        const _: () = {
            static PLUGIN: ::std::sync::OnceLock<$crate::Plugin> = ::std::sync::OnceLock::new();

            #[allow(unsafe_code, reason = "the C signature of PluginTable::create")]
            unsafe extern "C" fn create(
                node: u32,
                config: *const u8,
                config_len: usize,
                context: *const u8,
                context_len: usize,
                out: *mut *mut ::std::ffi::c_void,
                err: *mut u8,
                err_cap: usize,
                err_len: *mut usize,
            ) -> i32 {
                // SAFETY: forwarded verbatim under the same contract.
                unsafe {
                    $crate::create_from(
                        &PLUGIN,
                        node,
                        config,
                        config_len,
                        context,
                        context_len,
                        out,
                        err,
                        err_cap,
                        err_len,
                    )
                }
            }

            /// The plugin's entry point (sous plugin ABI).
            #[allow(unsafe_code, reason = "the one exported symbol of the plugin ABI")]
            #[unsafe(no_mangle)]
            pub extern "C" fn sous_plugin_entry(
                host_major: u16,
                host_minor: u16,
            ) -> *const $crate::PluginTable {
                $crate::plugin_entry(
                    &PLUGIN,
                    create,
                    host_major,
                    host_minor,
                    cfg!(panic = "abort"),
                    || $package,
                )
            }
        };
    };
}
