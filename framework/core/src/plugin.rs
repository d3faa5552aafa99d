//! Loading plugin libraries over sous's C ABI, and the host-side adapters that make their nodes
//! ordinary [`Skill`]s, [`Condition`]s and [`Monitor`]s.
//!
//! The loader checks, before calling anything else in the library: that it is a loadable library,
//! that it exports [`ENTRY_SYMBOL`], and that the table it returns has sous's magic, the host's ABI
//! major version, a minor version and sizes at least the host's. Libraries are never unloaded: the
//! function pointers the registry keeps stay valid for the life of the process.

#![allow(
    unsafe_code,
    reason = "loading a library and calling its C ABI; every unsafe block states its invariant"
)]

use crate::registry::{Origin, PackageInfo, Registry};
use sous_api::{
    BuildContext, BuildError, Condition, EventKind, Factory, Monitor, MonitorContext, NodeError,
    NodeKind, NodeSpec, Observation, ParamSpec, RegisterError, Skill, Status, TickContext,
};
use sous_plugin_sdk::{
    ABI_MAGIC, ABI_MAJOR, ABI_MINOR, ArmsFn, CallFn, ENTRY_SYMBOL, EntryFn, KIND_CONDITION,
    KIND_MONITOR, KIND_SKILL, MAX_ARMS, NodeTable, PluginTable, RC_OK, RC_PANIC, STATUS_RUNNING,
    STATUS_SUCCESS, TickInput, TickOutput, command_from_pod, command_to_pod, fill_arm_pod,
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

/// Loads a plugin library and registers its node kinds.
pub fn load_plugin(path: &Path, registry: &mut Registry) -> Result<LoadedPlugin, PluginError> {
    let path_buf = path.to_path_buf();
    if let Err(e) = std::fs::metadata(path) {
        return Err(PluginError::Missing {
            path: path_buf,
            reason: e.to_string(),
        });
    }
    // SAFETY: loading a library runs its initialisers; a sous plugin is trusted code the user named on
    // the command line, as with any native plugin system. The library is never unloaded (leaked below),
    // so no pointer into it can dangle.
    let lib = unsafe { libloading::Library::new(path) }.map_err(|e| PluginError::NotALibrary {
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
            reason: "the entry function returned no table".into(),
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
    // SAFETY: magic, major version and size match, so the table has this layout and lives forever.
    let table: &'static PluginTable = unsafe { &*table_ptr };
    let name = cstr(table.name).unwrap_or_default();
    let version = cstr(table.version).unwrap_or_default();
    if name.is_empty() {
        return Err(PluginError::Malformed {
            path: path_buf,
            reason: "the plugin has no name".into(),
        });
    }
    let nodes: Vec<&'static NodeTable> = if table.node_count == 0 || table.nodes.is_null() {
        Vec::new()
    } else {
        // A plugin of a later minor version has larger node tables: the array's stride is the size
        // each table states, which must be at least the host's and keep the tables aligned.
        // SAFETY: the plugin contract: `nodes` points to `node_count` tables that live forever, each
        // starting with its size as a u32.
        let stride = unsafe { std::ptr::read_unaligned(table.nodes.cast::<u32>()) } as usize;
        if stride < std::mem::size_of::<NodeTable>()
            || !stride.is_multiple_of(std::mem::align_of::<NodeTable>())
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
    let origin = Origin::Plugin {
        package: name.clone(),
        path: path_buf.clone(),
    };
    let mut specs = Vec::new();
    for node in nodes {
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
            name: node_name.clone(),
            kind,
            summary: cstr(node.summary).unwrap_or_default(),
            params,
        };
        specs.push((spec, node));
    }
    let mut registered = Vec::new();
    registry
        .add_package_info(PackageInfo {
            id: name.clone(),
            version: version.clone(),
            origin: origin.clone(),
        })
        .map_err(|source| PluginError::Register {
            path: path_buf.clone(),
            source,
        })?;
    for (spec, node) in specs {
        let factory = factory_for(spec.kind, node, spec.name.clone());
        registered.push(spec.name.clone());
        registry
            .insert(spec, factory, origin.clone())
            .map_err(|source| PluginError::Register {
                path: path_buf.clone(),
                source,
            })?;
    }
    Ok(LoadedPlugin {
        name,
        version,
        nodes: registered,
    })
}

/// A node table of a loaded library.
#[derive(Clone, Copy)]
struct TableRef(&'static NodeTable);

// SAFETY: the table is immutable static data of a library that is never unloaded: its string pointers
// and function pointers may be read from any thread.
unsafe impl Send for TableRef {}
// SAFETY: as above.
unsafe impl Sync for TableRef {}

impl TableRef {
    /// The table. A method, so that closures capture the whole `Send` wrapper, not its field.
    fn get(self) -> &'static NodeTable {
        self.0
    }
}

fn factory_for(kind: NodeKind, table: &'static NodeTable, name: String) -> Factory {
    let table = TableRef(table);
    match kind {
        NodeKind::Skill => Factory::Skill(Box::new(move |config, ctx| {
            let h = Handle::create(table.get(), &name, config, ctx)?;
            let arms = h.arms();
            Ok(Box::new(PluginSkill { h, arms }))
        })),
        NodeKind::Condition => Factory::Condition(Box::new(move |config, ctx| {
            Ok(Box::new(PluginCondition {
                h: Handle::create(table.get(), &name, config, ctx)?,
            }))
        })),
        NodeKind::Monitor => Factory::Monitor(Box::new(move |config, ctx| {
            let h = Handle::create(table.get(), &name, config, ctx)?;
            // SAFETY: `inst` is a live instance of this table; `period` takes only it.
            let period = unsafe { (table.get().period)(h.inst) };
            Ok(Box::new(PluginMonitor { h, period }))
        })),
    }
}

/// One plugin instance, with the buffers its calls reuse.
struct Handle {
    table: &'static NodeTable,
    inst: *mut c_void,
    name: String,
    input: Box<TickInput>,
    output: Box<TickOutput>,
    events: Vec<(Vec<u8>, EventKind)>,
    poisoned: bool,
}

// SAFETY: the plugin contract requires instances to be usable from any one thread at a time; the
// executor owns each instance and calls it from one thread.
unsafe impl Send for Handle {}

impl Handle {
    fn create(
        table: &'static NodeTable,
        name: &str,
        config: &str,
        ctx: &mut BuildContext<'_>,
    ) -> Result<Handle, BuildError> {
        let arms: Vec<String> = ctx
            .backend
            .arms
            .iter()
            .map(|a| format!("{:?}", a.name))
            .collect();
        let context = format!("(arms: [{}])", arms.join(", "));
        let mut inst: *mut c_void = std::ptr::null_mut();
        let mut err = vec![0u8; 1024];
        let mut err_len = 0usize;
        // SAFETY: all pointers are to live local buffers of the stated lengths.
        let rc = unsafe {
            (table.create)(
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
            return Err(BuildError::new(format!(
                "plugin node `{name}` refused its parameters: {}",
                String::from_utf8_lossy(&err)
            )));
        }
        Ok(Handle {
            table,
            inst,
            name: name.to_string(),
            input: Box::default(),
            output: Box::default(),
            events: Vec::new(),
            poisoned: false,
        })
    }

    fn arms(&self) -> Vec<usize> {
        let mut buf = [0u32; MAX_ARMS];
        let f: ArmsFn = self.table.arms;
        // SAFETY: `inst` is live; `buf` has MAX_ARMS writable slots.
        let n = unsafe { f(self.inst, buf.as_mut_ptr(), buf.len()) };
        buf[..n.min(MAX_ARMS)].iter().map(|a| *a as usize).collect()
    }

    fn load(
        &mut self,
        t: f64,
        dt: f64,
        scope: f64,
        obs: &Observation,
        commands: Option<&sous_api::ArmCommands>,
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
        *self.output = TickOutput::default();
    }

    /// Calls one entry point; a panic poisons the instance and becomes an error.
    fn call(&mut self, f: CallFn) -> Result<(), NodeError> {
        if self.poisoned {
            return Err(NodeError::new(format!(
                "plugin node `{}` is disabled after a panic",
                self.name
            )));
        }
        // SAFETY: `inst` is live; input and output are this handle's own boxed buffers; the audio
        // pointer in `input` points into the observation, which outlives the call.
        let rc = unsafe { f(self.inst, &*self.input, &mut *self.output) };
        self.input.audio = std::ptr::null();
        self.input.audio_len = 0;
        if rc == RC_OK {
            return Ok(());
        }
        let mut buf = vec![0u8; 1024];
        // SAFETY: `inst` is live; `buf` is writable for its length.
        let n = unsafe { (self.table.last_error)(self.inst, buf.as_mut_ptr(), buf.len()) };
        buf.truncate(n.min(buf.len()));
        let msg = String::from_utf8_lossy(&buf).into_owned();
        if rc == RC_PANIC {
            self.poisoned = true;
            return Err(NodeError::new(format!("plugin node `{}` {msg}", self.name)));
        }
        Err(NodeError::new(format!(
            "plugin node `{}`: {msg}",
            self.name
        )))
    }

    /// Applies the commands and events a call returned.
    fn apply(
        &mut self,
        blackboard: &mut sous_api::Blackboard,
        commands: Option<&mut sous_api::ArmCommands>,
        source: u32,
    ) {
        if let Some(cmds) = commands {
            for arm in 0..MAX_ARMS {
                if self.output.command_mask & (1 << arm) != 0 {
                    // An index the backend lacks is ignored: the arm list came from the backend.
                    let _ = cmds.set(arm, command_from_pod(&self.output.commands[arm]));
                }
            }
        }
        let count = (self.output.event_count as usize).min(self.output.events.len());
        for e in &self.output.events[..count] {
            let name = &e.name[..(e.name_len as usize).min(e.name.len())];
            let kind = match self.events.iter().find(|(n, _)| n == name) {
                Some((_, k)) => *k,
                None => {
                    let k = blackboard.event_kind(&String::from_utf8_lossy(name));
                    self.events.push((name.to_vec(), k));
                    k
                }
            };
            blackboard.post_event(kind, e.t, source);
        }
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
    fn run(&mut self, f: CallFn, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        self.h
            .load(ctx.t, ctx.dt, ctx.scope_start, ctx.obs, Some(ctx.commands));
        self.h.call(f)?;
        self.h.apply(ctx.blackboard, Some(ctx.commands), u32::MAX);
        Ok(status_of(self.h.output.status))
    }
}

impl Skill for PluginSkill {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        let f = self.h.table.start;
        self.run(f, ctx).map(|_| ())
    }

    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        let f = self.h.table.tick;
        self.run(f, ctx)
    }

    fn halt(&mut self, ctx: &mut TickContext<'_>) {
        // The executor holds the arms still whatever the plugin does in halt.
        let f = self.h.table.halt;
        let _ = self.run(f, ctx);
    }

    fn arms(&self) -> &[usize] {
        &self.arms
    }
}

struct PluginCondition {
    h: Handle,
}

impl Condition for PluginCondition {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        self.h
            .load(ctx.t, ctx.dt, ctx.scope_start, ctx.obs, Some(ctx.commands));
        let f = self.h.table.start;
        self.h.call(f)?;
        self.h.apply(ctx.blackboard, None, u32::MAX);
        Ok(())
    }

    fn check(&mut self, ctx: &mut TickContext<'_>) -> Result<bool, NodeError> {
        self.h
            .load(ctx.t, ctx.dt, ctx.scope_start, ctx.obs, Some(ctx.commands));
        let f = self.h.table.tick;
        self.h.call(f)?;
        self.h.apply(ctx.blackboard, None, u32::MAX);
        Ok(self.h.output.status == STATUS_SUCCESS)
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
        self.h.load(obs.t, 0.0, obs.t, obs, None);
        let f = self.h.table.observe;
        self.h.call(f)
    }

    fn update(&mut self, ctx: &mut MonitorContext<'_>) -> Result<(), NodeError> {
        self.h.load(ctx.t, 0.0, ctx.t, ctx.obs, None);
        let f = self.h.table.update;
        self.h.call(f)?;
        self.h.apply(ctx.blackboard, None, ctx.source);
        Ok(())
    }
}
