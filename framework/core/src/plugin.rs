//! Loading plugin libraries over sous's C ABI, and the host-side adapters that make their nodes
//! ordinary [`Skill`]s, [`Condition`]s and [`Monitor`]s.
//!
//! The loader checks, before calling anything else in the library: that it is a loadable library,
//! that it exports [`ENTRY_SYMBOL`], and that the table it returns has sous's magic, the host's ABI
//! major version and tables at least as large as the host's (a plugin of a later minor version has
//! larger ones; the host reads what it knows). A plugin built for a later minor version than the
//! host's refuses to load itself (it would use what the host lacks), and so does one whose panics
//! could not be caught. Libraries are never unloaded: the function pointers the registry keeps stay
//! valid for the life of the process.

#![allow(
    unsafe_code,
    reason = "loading a library and calling its C ABI; every unsafe block states its invariant"
)]

use crate::registry::{Origin, Registry};
use sous_api::{
    ArmCommands, Blackboard, BuildContext, BuildError, Condition, EventKind, Factory, KeyAccess,
    KeyId, Monitor, MonitorContext, NodeError, NodeKind, NodeSpec, Observation, Package, ParamSpec,
    RegisterError, Registrar, Sensor, Skill, Status, StreamInfo, TickContext,
};
use sous_plugin_sdk::codec::{self, Record};
use sous_plugin_sdk::{
    ABI_MAGIC, ABI_MAJOR, ABI_MINOR, CreateContext, ENTRY_SYMBOL, EntryFn, InstanceInfo,
    KIND_CONDITION, KIND_MONITOR, KIND_SENSOR, KIND_SKILL, MAX_ARMS, NodeTable, OP_CHECK, OP_HALT,
    OP_OBSERVE, OP_SAMPLE, OP_START, OP_TICK, OP_UPDATE, PluginTable, RC_OK, RC_PANIC,
    STATUS_RUNNING, STATUS_SUCCESS, StreamPod, TickInput, TickOutput, command_from_pod,
    command_to_pod, fill_arm_pod,
};
use std::ffi::{CStr, c_char, c_void};
use std::path::{Path, PathBuf};

/// Why a plugin was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PluginError {
    /// The file does not exist or cannot be read.
    #[error("{}: cannot open the plugin: {reason}", path.display())]
    Missing {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The file is not a loadable library.
    #[error("{}: not a loadable library: {reason}", path.display())]
    NotALibrary {
        /// The file.
        path: PathBuf,
        /// The loader's reason.
        reason: String,
    },
    /// The library does not export the entry symbol.
    #[error(
        "{}: this library is not a sous plugin: it does not export `{ENTRY_SYMBOL}` (build it with `sous_plugin_sdk::export_plugin!`)",
        path.display()
    )]
    MissingEntry {
        /// The file.
        path: PathBuf,
    },
    /// The library's ABI does not match the host's.
    #[error("{}: incompatible plugin ABI: {reason}", path.display())]
    AbiMismatch {
        /// The file.
        path: PathBuf,
        /// What differs.
        reason: String,
    },
    /// A table is malformed.
    #[error("{}: malformed plugin table: {reason}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The plugin's package is not the one a tree asked for.
    #[error("{}: this library holds package `{found}`, not `{expected}`", path.display())]
    WrongPackage {
        /// The file.
        path: PathBuf,
        /// The package asked for.
        expected: String,
        /// The package the library declares.
        found: String,
    },
    /// A node kind could not be registered (a duplicate name).
    #[error("{}: {source}", path.display())]
    Register {
        /// The file.
        path: PathBuf,
        /// The registry's refusal.
        source: RegisterError,
    },
}

/// What a loaded plugin declared.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoadedPlugin {
    /// Package id.
    pub name: String,
    /// Version.
    pub version: String,
    /// Node kinds registered.
    pub nodes: Vec<String>,
}

fn cstr(p: *const c_char) -> Option<String> {
    if p.is_null() {
        return None;
    }
    // SAFETY: the plugin contract makes every string pointer in its tables a NUL-terminated static.
    Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

/// Loads a plugin library and registers its package, all of its node kinds or none.
pub fn load_plugin(path: &Path, registry: &mut Registry) -> Result<LoadedPlugin, PluginError> {
    load_plugin_as(path, None, registry)
}

/// Loads a plugin library that must hold package `expected` (when given) and registers it.
pub fn load_plugin_as(
    path: &Path,
    expected: Option<&str>,
    registry: &mut Registry,
) -> Result<LoadedPlugin, PluginError> {
    let package = open_plugin(path)?;
    if let Some(expected) = expected
        && package.id != expected
    {
        return Err(PluginError::WrongPackage {
            path: path.to_path_buf(),
            expected: expected.to_string(),
            found: package.id,
        });
    }
    let origin = Origin::Plugin {
        package: package.id.clone(),
        path: path.to_path_buf(),
    };
    registry
        .add_package(&package, origin)
        .map_err(|source| PluginError::Register {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(LoadedPlugin {
        name: package.id.clone(),
        version: package.version.clone(),
        nodes: package.nodes.iter().map(|(s, _)| s.name.clone()).collect(),
    })
}

/// A plugin's package as the host sees it: its node kinds, each created through the library.
struct PluginPackage {
    id: String,
    version: String,
    table: TableRef,
    nodes: Vec<(NodeSpec, u32)>,
}

impl Package for PluginPackage {
    fn id(&self) -> &str {
        &self.id
    }

    fn version(&self) -> &str {
        &self.version
    }

    fn register(&self, registrar: &mut dyn Registrar) -> Result<(), RegisterError> {
        for (spec, index) in &self.nodes {
            registrar.register(spec.clone(), factory_for(spec, self.table, *index))?;
        }
        Ok(())
    }
}

/// Opens a library and reads its tables, refusing it before any other call when its ABI differs.
fn open_plugin(path: &Path) -> Result<PluginPackage, PluginError> {
    let path_buf = path.to_path_buf();
    if let Err(e) = std::fs::metadata(path) {
        return Err(PluginError::Missing {
            path: path_buf,
            reason: e.to_string(),
        });
    }
    // A bare file name would make the dynamic loader search the system's library path instead of the
    // file just checked.
    let path: PathBuf = if path.parent().is_none_or(|p| p.as_os_str().is_empty()) {
        Path::new(".").join(path)
    } else {
        path.to_path_buf()
    };
    // SAFETY: loading a library runs its initialisers; a sous plugin is trusted code the user named on
    // the command line or in a tree's `requires`, as with any native plugin system. The library is
    // never unloaded (leaked below), so no pointer into it can dangle.
    let lib = unsafe { libloading::Library::new(&path) }.map_err(|e| PluginError::NotALibrary {
        path: path_buf.clone(),
        reason: e.to_string(),
    })?;
    let lib: &'static libloading::Library = Box::leak(Box::new(lib));
    // SAFETY: the symbol's type is the plugin ABI's entry type; a library that exports the name with
    // another type breaks the plugin contract.
    let entry: libloading::Symbol<'static, EntryFn> = unsafe { lib.get(ENTRY_SYMBOL.as_bytes()) }
        .map_err(|_| PluginError::MissingEntry {
        path: path_buf.clone(),
    })?;
    // SAFETY: calling the entry function is the first call into the plugin; it takes two integers.
    let table_ptr = unsafe { entry(ABI_MAJOR, ABI_MINOR) };
    if table_ptr.is_null() {
        return Err(PluginError::Malformed {
            path: path_buf,
            reason: "the entry function returned no table (it panicked while building it)".into(),
        });
    }
    // Read the fixed header first: magic and versions decide whether the rest may be read at all.
    // SAFETY: every version of the table starts with magic (u64), major (u16), minor (u16), size (u32).
    let (magic, major, minor, size) = unsafe {
        let p = table_ptr.cast::<u8>();
        (
            std::ptr::read_unaligned(p.cast::<u64>()),
            std::ptr::read_unaligned(p.add(8).cast::<u16>()),
            std::ptr::read_unaligned(p.add(10).cast::<u16>()),
            std::ptr::read_unaligned(p.add(12).cast::<u32>()),
        )
    };
    if magic != ABI_MAGIC {
        return Err(PluginError::AbiMismatch {
            path: path_buf,
            reason: format!("bad magic {magic:#018x}"),
        });
    }
    if major != ABI_MAJOR {
        return Err(PluginError::AbiMismatch {
            path: path_buf,
            reason: format!(
                "the plugin was built for sous plugin ABI {major}.{minor}, this sous speaks {ABI_MAJOR}.{ABI_MINOR}; rebuild the plugin against this sous"
            ),
        });
    }
    if (size as usize) < std::mem::size_of::<PluginTable>() {
        return Err(PluginError::AbiMismatch {
            path: path_buf,
            reason: format!(
                "its table is {size} bytes, smaller than the {} this sous needs",
                std::mem::size_of::<PluginTable>()
            ),
        });
    }
    if !table_ptr.is_aligned() {
        return Err(PluginError::Malformed {
            path: path_buf,
            reason: "its table is not aligned".into(),
        });
    }
    // SAFETY: magic, major version and size match and the pointer is aligned, so the table has this
    // layout and lives forever.
    let table: &'static PluginTable = unsafe { &*table_ptr };
    if let Some(reason) = cstr(table.load_error) {
        return Err(PluginError::Malformed {
            path: path_buf,
            reason,
        });
    }
    let id = cstr(table.name).unwrap_or_default();
    let version = cstr(table.version).unwrap_or_default();
    if id.is_empty() {
        return Err(PluginError::Malformed {
            path: path_buf,
            reason: "the plugin has no name".into(),
        });
    }
    let node_tables: Vec<&'static NodeTable> = if table.node_count == 0 || table.nodes.is_null() {
        Vec::new()
    } else {
        // A plugin of a later minor version has larger node tables: the array's stride is the size
        // each table states, which must be at least the host's and keep the tables aligned.
        // SAFETY: the plugin contract: `nodes` points to `node_count` tables that live forever, each
        // starting with its size as a u32.
        let stride = unsafe { std::ptr::read_unaligned(table.nodes.cast::<u32>()) } as usize;
        if stride < std::mem::size_of::<NodeTable>()
            || !stride.is_multiple_of(std::mem::align_of::<NodeTable>())
            || !table.nodes.is_aligned()
            || stride.checked_mul(table.node_count as usize).is_none()
        {
            return Err(PluginError::AbiMismatch {
                path: path_buf,
                reason: format!(
                    "its node tables are {stride} bytes, this sous needs {} at least",
                    std::mem::size_of::<NodeTable>()
                ),
            });
        }
        let base = table.nodes.cast::<u8>();
        (0..table.node_count as usize)
            // SAFETY: `k * stride` stays inside the array of `node_count` tables of `stride` bytes,
            // and `stride` keeps each table aligned.
            .map(|k| unsafe { &*base.add(k * stride).cast::<NodeTable>() })
            .collect()
    };
    let mut nodes = Vec::with_capacity(node_tables.len());
    for (index, node) in node_tables.into_iter().enumerate() {
        if (node.struct_size as usize) < std::mem::size_of::<NodeTable>() {
            return Err(PluginError::AbiMismatch {
                path: path_buf,
                reason: format!("a node table is {} bytes", node.struct_size),
            });
        }
        let node_name = cstr(node.name).unwrap_or_default();
        let kind = match node.kind {
            KIND_SKILL => NodeKind::Skill,
            KIND_CONDITION => NodeKind::Condition,
            KIND_MONITOR => NodeKind::Monitor,
            KIND_SENSOR => NodeKind::Sensor,
            k => {
                return Err(PluginError::Malformed {
                    path: path_buf,
                    reason: format!("node `{node_name}` has unknown kind {k}"),
                });
            }
        };
        let params_text = cstr(node.params_ron).unwrap_or_else(|| "[]".into());
        let params: Vec<ParamSpec> =
            ron::from_str(&params_text).map_err(|e| PluginError::Malformed {
                path: path_buf.clone(),
                reason: format!("node `{node_name}` has an unreadable parameter schema: {e}"),
            })?;
        let spec = NodeSpec {
            name: node_name,
            kind,
            summary: cstr(node.summary).unwrap_or_default(),
            params,
        };
        nodes.push((spec, index as u32));
    }
    Ok(PluginPackage {
        id,
        version,
        table: TableRef(table),
        nodes,
    })
}

/// The function table of a loaded library.
#[derive(Clone, Copy)]
struct TableRef(&'static PluginTable);

// SAFETY: the table is immutable static data of a library that is never unloaded: its string pointers
// and function pointers may be read from any thread.
unsafe impl Send for TableRef {}
// SAFETY: as above.
unsafe impl Sync for TableRef {}

impl TableRef {
    /// The table. A method, so that closures capture the whole `Send` wrapper, not its field.
    fn get(self) -> &'static PluginTable {
        self.0
    }
}

fn factory_for(spec: &NodeSpec, table: TableRef, index: u32) -> Factory {
    let name = spec.name.clone();
    match spec.kind {
        NodeKind::Skill => Factory::Skill(Box::new(move |config, ctx| {
            let (h, info) = Handle::create(table.get(), index, &name, config, ctx)?;
            let arms = info.arms.iter().map(|&a| a as usize).collect();
            Ok(Box::new(PluginSkill { h, arms }))
        })),
        NodeKind::Condition => Factory::Condition(Box::new(move |config, ctx| {
            let (h, _) = Handle::create(table.get(), index, &name, config, ctx)?;
            Ok(Box::new(PluginCondition { h }))
        })),
        NodeKind::Monitor => Factory::Monitor(Box::new(move |config, ctx| {
            let (h, info) = Handle::create(table.get(), index, &name, config, ctx)?;
            let period = info.period.unwrap_or(f64::NAN);
            Ok(Box::new(PluginMonitor { h, period }))
        })),
        NodeKind::Sensor => Factory::Sensor(Box::new(move |config, ctx| {
            let (h, info) = Handle::create(table.get(), index, &name, config, ctx)?;
            let stream = info.stream.ok_or_else(|| {
                BuildError::new(format!("plugin sensor `{name}` describes no stream"))
            })?;
            Ok(Box::new(PluginSensor { h, stream }))
        })),
    }
}

/// One plugin instance, with the buffers its calls reuse.
struct Handle {
    table: &'static PluginTable,
    inst: *mut c_void,
    name: String,
    input: Box<TickInput>,
    output: Box<TickOutput>,
    /// The host's key for each of the node's own key ids.
    keys: Vec<KeyId>,
    /// For each of the node's keys, the host blackboard's version of it the node last saw.
    seen: Vec<u64>,
    values: Vec<u8>,
    streams: Vec<StreamPod>,
    events: Vec<(String, EventKind)>,
    /// How many of the host's events the node has been sent (or posted itself).
    events_sent: usize,
    frame: Vec<f64>,
    poisoned: bool,
}

// SAFETY: the plugin contract requires instances to be usable from any one thread at a time; the
// executor owns each instance and calls it from one thread.
unsafe impl Send for Handle {}

/// Reads a string the plugin copies into a host buffer, growing the buffer when it was too small.
/// Longest error message read from a plugin (bytes); longer ones are cut.
const MAX_ERROR_LEN: usize = 64 * 1024;
/// Longest instance description read from a plugin (bytes).
const MAX_DESCRIBE_LEN: usize = 1 << 20;
/// Most record bytes one call may return.
const MAX_RECORDS_LEN: usize = 64 << 20;

/// Reads a string the plugin copies into a host buffer, growing the buffer (up to `limit` bytes)
/// when it was too small: a plugin's claimed length is never trusted with an allocation.
fn read_string(limit: usize, mut f: impl FnMut(*mut u8, usize) -> usize) -> String {
    let mut buf = vec![0u8; 1024.min(limit)];
    let n = f(buf.as_mut_ptr(), buf.len());
    if n > buf.len() {
        buf = vec![0u8; n.min(limit)];
        let m = f(buf.as_mut_ptr(), buf.len());
        buf.truncate(m.min(n));
    } else {
        buf.truncate(n);
    }
    String::from_utf8_lossy(&buf).into_owned()
}

impl Handle {
    fn create(
        table: &'static PluginTable,
        index: u32,
        name: &str,
        config: &str,
        ctx: &mut BuildContext<'_>,
    ) -> Result<(Handle, InstanceInfo), BuildError> {
        let context = CreateContext {
            backend: ctx.backend().clone(),
            base_dir: ctx.base_dir().to_path_buf(),
            streams: ctx.streams().to_vec(),
        };
        let context = ron::to_string(&context).map_err(|e| {
            BuildError::new(format!("cannot describe the backend to a plugin: {e}"))
        })?;
        let mut inst: *mut c_void = std::ptr::null_mut();
        let mut err = vec![0u8; 4096];
        let mut err_len = 0usize;
        // SAFETY: all pointers are to live local buffers of the stated lengths.
        let rc = unsafe {
            (table.create)(
                index,
                config.as_ptr(),
                config.len(),
                context.as_ptr(),
                context.len(),
                &mut inst,
                err.as_mut_ptr(),
                err.len(),
                &mut err_len,
            )
        };
        if rc != RC_OK || inst.is_null() {
            err.truncate(err_len.min(err.len()));
            let text = String::from_utf8_lossy(&err).into_owned();
            // The SDK sends the parameter at fault in front of the message, between two U+0001.
            let (param, message) = match text
                .strip_prefix('\u{1}')
                .and_then(|t| t.split_once('\u{1}'))
            {
                Some((p, m)) => (Some(p.to_string()), m.to_string()),
                None => (None, text),
            };
            return Err(BuildError {
                message: format!("plugin node `{name}`: {message}"),
                param,
            });
        }
        let mut h = Handle {
            table,
            inst,
            name: name.to_string(),
            input: Box::default(),
            output: Box::default(),
            keys: Vec::new(),
            seen: Vec::new(),
            values: Vec::new(),
            streams: Vec::new(),
            events: Vec::new(),
            events_sent: 0,
            frame: Vec::new(),
            poisoned: false,
        };
        // SAFETY: `inst` is a live instance of this table; the closure passes a writable buffer.
        let text = read_string(MAX_DESCRIBE_LEN, |buf, cap| unsafe {
            (table.describe)(inst, buf, cap)
        });
        let info: InstanceInfo = ron::from_str(&text).map_err(|e| {
            BuildError::new(format!("plugin node `{name}` describes itself badly: {e}"))
        })?;
        if ctx.backend().arms.len() > MAX_ARMS {
            return Err(BuildError::new(format!(
                "plugin node `{name}`: this robot has {} arms; at most {MAX_ARMS} cross the plugin boundary",
                ctx.backend().arms.len()
            )));
        }
        // Event kinds are interned while the tree is built, not in the middle of a run.
        for event in &info.events {
            let kind = ctx.event(event);
            h.events.push((event.clone(), kind));
        }
        // The node's keys become keys of the host's blackboard, declared as the node uses them, so
        // that the tree's checks see a plugin's reads and writes like a built-in node's.
        for (key_name, ty) in &info.keys {
            let uses: Vec<_> = info.uses.iter().filter(|u| &u.name == key_name).collect();
            let mut id = None;
            for u in &uses {
                let declared = match (&u.param, u.access) {
                    (Some(p), KeyAccess::Read) => ctx.reads(p, key_name, *ty),
                    (Some(p), KeyAccess::ReadIfSet) => ctx.reads_if_set(p, key_name, *ty),
                    (Some(p), KeyAccess::Write) => ctx.writes(p, key_name, *ty),
                    (None, access) => ctx.uses(key_name, *ty, access),
                }?;
                id = Some(declared);
            }
            // A key the node holds without having declared a use neither needs a writer nor counts
            // as one.
            let id = match id {
                Some(id) => id,
                None => ctx.uses(key_name, *ty, KeyAccess::ReadIfSet)?,
            };
            h.keys.push(id);
            h.seen.push(0);
        }
        Ok((h, info))
    }

    fn load(
        &mut self,
        t: f64,
        dt: f64,
        scope: f64,
        obs: &Observation,
        commands: Option<&ArmCommands>,
        blackboard: Option<&Blackboard>,
    ) {
        let i = &mut self.input;
        i.t = t;
        i.dt = dt;
        i.scope_start = scope;
        i.arm_count = obs.arms.len().min(MAX_ARMS) as u32;
        for (pod, arm) in i.arms.iter_mut().zip(obs.arms.iter()) {
            *pod = fill_arm_pod(arm);
        }
        if let Some(cmds) = commands {
            for (pod, c) in i.commands.iter_mut().zip(cmds.as_slice().iter()) {
                *pod = command_to_pod(c);
            }
        }
        i.audio_channels = obs.audio.channels as u32;
        i.audio = obs.audio.samples.as_ptr();
        i.audio_len = obs.audio.samples.len();
        i.audio_first_frame = obs.audio.first_frame;
        self.streams.clear();
        self.streams.extend(obs.streams.iter().map(|b| StreamPod {
            first_frame: b.first_frame,
            t: b.t,
            channels: b.channels as u32,
            samples: b.samples.as_ptr(),
            len: b.samples.len(),
        }));
        i.streams = self.streams.as_ptr();
        i.stream_count = self.streams.len();
        self.values.clear();
        if let Some(bb) = blackboard {
            for (local, (&key, seen)) in self.keys.iter().zip(self.seen.iter_mut()).enumerate() {
                let version = bb.version(key);
                if version != *seen
                    && let Some(v) = bb.get(key)
                {
                    codec::put_value_record(&mut self.values, local as u32, v);
                    *seen = version;
                }
            }
            // The events posted since the node last looked, so that a plugin condition waiting on
            // an event sees it as a built-in one does.
            if let Some(new) = bb.events().get(self.events_sent..) {
                for e in new {
                    codec::put_event_record(&mut self.values, bb.event_name(e.kind), e.t);
                }
            }
            self.events_sent = bb.events().len();
        }
        i.values = self.values.as_ptr();
        i.values_len = self.values.len();
        *self.output = TickOutput::default();
    }

    /// Calls one operation; a panic poisons the instance and becomes an error. After an error the
    /// records the node produced before failing are still in the output: callers apply them.
    fn call(&mut self, op: u32) -> Result<(), NodeError> {
        if self.poisoned {
            return Err(NodeError::new(format!(
                "plugin node `{}` is disabled after a panic",
                self.name
            )));
        }
        // SAFETY: `inst` is live; input and output are this handle's own boxed buffers; the audio,
        // stream and value pointers in `input` point into buffers that outlive the call.
        let rc = unsafe { (self.table.call)(self.inst, op, &*self.input, &mut *self.output) };
        self.input.audio = std::ptr::null();
        self.input.audio_len = 0;
        self.input.streams = std::ptr::null();
        self.input.stream_count = 0;
        if rc == RC_OK {
            return Ok(());
        }
        let (table, inst) = (self.table, self.inst);
        // SAFETY: `inst` is live; the closure passes a writable buffer.
        let msg = read_string(MAX_ERROR_LEN, |buf, cap| unsafe {
            (table.last_error)(inst, buf, cap)
        });
        if rc == RC_PANIC {
            self.poisoned = true;
            return Err(NodeError::new(format!("plugin node `{}` {msg}", self.name)));
        }
        Err(NodeError::new(format!(
            "plugin node `{}`: {msg}",
            self.name
        )))
    }

    /// Calls one operation and applies what it returned: its blackboard writes and events even when
    /// the node failed (as a built-in node's writes stand when it fails), its commands only when it
    /// did not.
    fn run_op(
        &mut self,
        op: u32,
        blackboard: Option<&mut Blackboard>,
        commands: Option<&mut ArmCommands>,
        source: u32,
    ) -> Result<(), NodeError> {
        let called = self.call(op);
        let commands = if called.is_ok() { commands } else { None };
        let applied = self.apply(blackboard, commands, source);
        called.and(applied)
    }

    /// Applies the commands, blackboard writes, events and frame a call returned.
    fn apply(
        &mut self,
        mut blackboard: Option<&mut Blackboard>,
        commands: Option<&mut ArmCommands>,
        source: u32,
    ) -> Result<(), NodeError> {
        if let Some(cmds) = commands {
            for arm in 0..MAX_ARMS {
                if self.output.command_mask & (1 << arm) != 0 {
                    // An index the backend lacks is ignored: the arm list came from the backend.
                    let _ = cmds.set(arm, command_from_pod(&self.output.commands[arm]));
                }
            }
        }
        if self.output.records.is_null() || self.output.records_len == 0 {
            return Ok(());
        }
        let bad = |e: String| NodeError::new(format!("plugin node `{}`: {e}", self.name));
        if self.output.records_len > MAX_RECORDS_LEN {
            return Err(bad(format!(
                "returned {} bytes of records, more than the {MAX_RECORDS_LEN} allowed",
                self.output.records_len
            )));
        }
        // SAFETY: the plugin keeps `records_len` bytes at `records` valid until the next call on this
        // instance; they are decoded before anything else calls it, and the length is bounded.
        let bytes =
            unsafe { std::slice::from_raw_parts(self.output.records, self.output.records_len) };
        // Decode everything before applying anything: a bad buffer changes nothing.
        let mut records = Vec::new();
        let mut reader = codec::Reader::new(bytes);
        while let Some(record) = reader.next_record().map_err(|e| bad(e.to_string()))? {
            records.push(record);
        }
        for record in records {
            match record {
                Record::Value { key, value } => {
                    let Some(bb) = blackboard.as_deref_mut() else {
                        return Err(bad("wrote the blackboard where it cannot".into()));
                    };
                    let Some(&host) = self.keys.get(key as usize) else {
                        return Err(bad(format!(
                            "wrote key number {key}, which it did not declare while it was built"
                        )));
                    };
                    bb.set(host, value).map_err(|e| bad(e.to_string()))?;
                    // The node knows what it wrote: do not send it back.
                    self.seen[key as usize] = bb.version(host);
                }
                Record::Event { name, t } => {
                    let Some(bb) = blackboard.as_deref_mut() else {
                        return Err(bad("posted an event where it cannot".into()));
                    };
                    let kind = match self.events.iter().find(|(n, _)| *n == name) {
                        Some((_, k)) => *k,
                        None => {
                            let k = bb.event_kind(&name);
                            self.events.push((name, k));
                            k
                        }
                    };
                    bb.post_event(kind, t, source);
                }
                Record::Frame(frame) => self.frame = frame,
            }
        }
        // The node's own events are on the host's log now; it knows them.
        if let Some(bb) = blackboard {
            self.events_sent = bb.events().len();
        }
        Ok(())
    }
}

impl Drop for Handle {
    fn drop(&mut self) {
        // SAFETY: `inst` came from this table's `create` and is destroyed exactly once.
        unsafe { (self.table.destroy)(self.inst) };
    }
}

fn status_of(s: u8) -> Status {
    match s {
        STATUS_RUNNING => Status::Running,
        STATUS_SUCCESS => Status::Success,
        _ => Status::Failure,
    }
}

struct PluginSkill {
    h: Handle,
    arms: Vec<usize>,
}

impl PluginSkill {
    fn run(&mut self, op: u32, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        self.h.load(
            ctx.t,
            ctx.dt,
            ctx.scope_start,
            ctx.obs,
            Some(ctx.commands),
            Some(ctx.blackboard),
        );
        self.h
            .run_op(op, Some(ctx.blackboard), Some(ctx.commands), u32::MAX)?;
        Ok(status_of(self.h.output.status))
    }
}

impl Skill for PluginSkill {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        self.run(OP_START, ctx).map(|_| ())
    }

    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        self.run(OP_TICK, ctx)
    }

    fn halt(&mut self, ctx: &mut TickContext<'_>) {
        // The executor holds the arms still whatever the plugin does in halt.
        let _ = self.run(OP_HALT, ctx);
    }

    fn arms(&self) -> &[usize] {
        &self.arms
    }
}

struct PluginCondition {
    h: Handle,
}

impl PluginCondition {
    fn run(&mut self, op: u32, ctx: &mut TickContext<'_>) -> Result<bool, NodeError> {
        self.h.load(
            ctx.t,
            ctx.dt,
            ctx.scope_start,
            ctx.obs,
            Some(ctx.commands),
            Some(ctx.blackboard),
        );
        self.h.run_op(op, Some(ctx.blackboard), None, u32::MAX)?;
        Ok(self.h.output.status == STATUS_SUCCESS)
    }
}

impl Condition for PluginCondition {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        self.run(OP_START, ctx).map(|_| ())
    }

    fn check(&mut self, ctx: &mut TickContext<'_>) -> Result<bool, NodeError> {
        self.run(OP_CHECK, ctx)
    }
}

struct PluginMonitor {
    h: Handle,
    period: f64,
}

impl Monitor for PluginMonitor {
    fn period(&self) -> f64 {
        self.period
    }

    fn observe(&mut self, obs: &Observation) -> Result<(), NodeError> {
        self.h.load(obs.t, 0.0, obs.t, obs, None, None);
        self.h.run_op(OP_OBSERVE, None, None, u32::MAX)
    }

    fn update(&mut self, ctx: &mut MonitorContext<'_>) -> Result<(), NodeError> {
        self.h
            .load(ctx.t, 0.0, ctx.t, ctx.obs, None, Some(ctx.blackboard));
        self.h
            .run_op(OP_UPDATE, Some(ctx.blackboard), None, ctx.source)
    }
}

struct PluginSensor {
    h: Handle,
    stream: StreamInfo,
}

impl Sensor for PluginSensor {
    fn stream(&self) -> StreamInfo {
        self.stream.clone()
    }

    fn sample(&mut self, obs: &Observation, frame: &mut [f64]) -> Result<(), NodeError> {
        self.h.load(obs.t, 0.0, obs.t, obs, None, None);
        // A call that returns no frame must not publish the previous one again.
        self.h.frame.clear();
        self.h.run_op(OP_SAMPLE, None, None, u32::MAX)?;
        if self.h.frame.len() != frame.len() {
            return Err(NodeError::new(format!(
                "plugin sensor `{}` sent a frame of {} values for {} channels",
                self.h.name,
                self.h.frame.len(),
                frame.len()
            )));
        }
        frame.copy_from_slice(&self.h.frame);
        Ok(())
    }
}

/// The file name of the plugin library that holds package `id` on this platform: the id with dots
/// and dashes as underscores, with the platform's prefix and suffix (`sous.example` →
/// `libsous_example.so` on Linux, `sous_example.dll` on Windows). A plugin crate names its library
/// so with `[lib] name = "sous_example"`.
pub fn library_file_name(id: &str) -> String {
    format!(
        "{}{}{}",
        std::env::consts::DLL_PREFIX,
        id.replace(['.', '-'], "_"),
        std::env::consts::DLL_SUFFIX
    )
}
