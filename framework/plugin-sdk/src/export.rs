//! The plugin side of the boundary: a node package registered into the SDK's own registrar, and the
//! C entry points that build and drive its nodes, with every panic caught.

use crate::codec::{self, Record};
use crate::convert::{command_from_pod, command_to_pod, observation_from_input};
use crate::{
    ABI_MAGIC, ABI_MAJOR, ABI_MINOR, CreateContext, InstanceInfo, KIND_CONDITION, KIND_MONITOR,
    KIND_SENSOR, KIND_SKILL, MAX_ARMS, NodeTable, OP_CHECK, OP_HALT, OP_OBSERVE, OP_SAMPLE,
    OP_START, OP_TICK, OP_UPDATE, PluginTable, RC_ERROR, RC_OK, RC_PANIC, STATUS_FAILURE,
    STATUS_RUNNING, STATUS_SUCCESS, TickInput, TickOutput,
};
use sous_api::{
    ArmCommands, Blackboard, BuildContext, Condition, Factory, KeyId, Monitor, MonitorContext,
    NodeSpec, Observation, Package, RegisterError, Registrar, Sensor, Skill, Status, StreamBlock,
    TickContext,
};
use std::ffi::{CString, c_char, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::OnceLock;

/// The registrar a plugin's package registers into: it keeps each node kind's spec and factory.
#[derive(Default)]
struct Collector {
    nodes: Vec<(NodeSpec, Factory)>,
}

impl Registrar for Collector {
    fn register(&mut self, spec: NodeSpec, factory: Factory) -> Result<(), RegisterError> {
        if let Some((first, _)) = self.nodes.iter().find(|(s, _)| s.name == spec.name) {
            return Err(RegisterError::Duplicate {
                name: first.name.clone(),
                first: "this plugin".into(),
                second: "this plugin again".into(),
            });
        }
        self.nodes.push((spec, factory));
        Ok(())
    }
}

/// A plugin's tables and factories, built once and kept for the life of the process.
pub struct Plugin {
    table: PluginTable,
    _nodes: Vec<NodeTable>,
    factories: Vec<Factory>,
}

impl std::fmt::Debug for Plugin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plugin")
            .field("nodes", &self.factories.len())
            .finish()
    }
}

// SAFETY: every pointer in the tables points to leaked, immutable strings, to the node array owned
// by the same value, or to functions; nothing is written through them. The factories are `Send +
// Sync` closures.
unsafe impl Sync for Plugin {}
// SAFETY: as above.
unsafe impl Send for Plugin {}

/// Strings the tables point to; leaked, because the tables live as long as the process.
fn leak(s: &str) -> *const c_char {
    let c = CString::new(s.replace('\0', " ")).unwrap_or_default();
    Box::leak(c.into_boxed_c_str()).as_ptr()
}

fn kind_code(kind: sous_api::NodeKind) -> u32 {
    match kind {
        sous_api::NodeKind::Skill => KIND_SKILL,
        sous_api::NodeKind::Condition => KIND_CONDITION,
        sous_api::NodeKind::Monitor => KIND_MONITOR,
        sous_api::NodeKind::Sensor => KIND_SENSOR,
    }
}

impl Plugin {
    fn build<P: Package>(package: &P, create: crate::CreateFn) -> Plugin {
        let mut collector = Collector::default();
        let load_error = match package.register(&mut collector) {
            Ok(()) => std::ptr::null(),
            Err(e) => {
                collector.nodes.clear();
                leak(&format!("package `{}` did not register: {e}", package.id()))
            }
        };
        let mut load_error = load_error;
        let mut nodes = Vec::with_capacity(collector.nodes.len());
        let mut factories = Vec::with_capacity(collector.nodes.len());
        for (spec, factory) in collector.nodes {
            let params = match ron::to_string(&spec.params) {
                Ok(p) => p,
                Err(e) => {
                    load_error = leak(&format!(
                        "the schema of `{}` cannot be written: {e}",
                        spec.name
                    ));
                    "[]".into()
                }
            };
            nodes.push(NodeTable {
                struct_size: std::mem::size_of::<NodeTable>() as u32,
                kind: kind_code(spec.kind),
                name: leak(&spec.name),
                summary: leak(&spec.summary),
                params_ron: leak(&params),
            });
            factories.push(factory);
        }
        let table = PluginTable {
            magic: ABI_MAGIC,
            abi_major: ABI_MAJOR,
            abi_minor: ABI_MINOR,
            struct_size: std::mem::size_of::<PluginTable>() as u32,
            name: leak(package.id()),
            version: leak(package.version()),
            rustc_hint: leak(concat!("sous-plugin-sdk ", env!("CARGO_PKG_VERSION"))),
            load_error,
            node_count: nodes.len() as u32,
            nodes: nodes.as_ptr(),
            create,
            destroy,
            describe,
            call,
            last_error,
        };
        Plugin {
            table,
            _nodes: nodes,
            factories,
        }
    }
}

/// The body of a plugin's entry function (see [`export_plugin!`](crate::export_plugin)): builds the
/// tables once, on the first call, and returns them; null if building them panicked.
/// Whether a host speaking minor version `host_minor` of this major version lacks what this SDK's
/// minor version added. (Always false at minor version 0; a function, so that the comparison stays
/// meaningful when the minor version grows.)
fn minor_too_old(host_minor: u16) -> bool {
    host_minor.checked_sub(ABI_MINOR).is_none()
}

/// `panic_aborts` is whether the plugin was built with `panic = "abort"`: its panics could not be
/// caught, so such a plugin refuses to load rather than take the host down with it.
pub fn plugin_entry<P: Package>(
    cell: &'static OnceLock<Plugin>,
    create: crate::CreateFn,
    host_major: u16,
    host_minor: u16,
    panic_aborts: bool,
    package: impl FnOnce() -> P,
) -> *const PluginTable {
    catch_unwind(AssertUnwindSafe(|| {
        let plugin = cell.get_or_init(|| {
            let mut plugin = Plugin::build(&package(), create);
            // The host refuses another major version by the table's header; a host of an older
            // minor version lacks what this plugin may use, so the plugin refuses it here.
            let refusal = if host_major == ABI_MAJOR && minor_too_old(host_minor) {
                Some(format!(
                    "the plugin needs sous plugin ABI {ABI_MAJOR}.{ABI_MINOR} or a later minor version; this sous speaks {host_major}.{host_minor}"
                ))
            } else if panic_aborts {
                Some(
                    "the plugin was built with `panic = \"abort\"`, so sous could not contain its panics; build it with the default `panic = \"unwind\"`".to_string(),
                )
            } else {
                None
            };
            if let Some(reason) = refusal {
                plugin.table.load_error = leak(&reason);
            }
            plugin
        });
        &plugin.table as *const PluginTable
    }))
    .unwrap_or(std::ptr::null())
}

enum NodeBox {
    Skill(Box<dyn Skill>),
    Condition(Box<dyn Condition>),
    Monitor(Box<dyn Monitor>),
    Sensor(Box<dyn Sensor>),
}

/// A plugin-side instance: the node, its own blackboard, and the buffers its calls reuse.
struct Instance {
    node: NodeBox,
    info: InstanceInfo,
    obs: Observation,
    commands: ArmCommands,
    blackboard: Blackboard,
    events_seen: usize,
    /// Calls so far: the command slots record the call that wrote them, so that only what the node
    /// wrote in this call goes back as a new command.
    calls: u64,
    records: Vec<u8>,
    frame: Vec<f64>,
    changed: Vec<KeyId>,
    error: String,
    poisoned: bool,
}

fn copy_out(msg: &str, buf: *mut u8, cap: usize) -> usize {
    let bytes = msg.as_bytes();
    let n = bytes.len().min(cap);
    if !buf.is_null() && n > 0 {
        // SAFETY: the host passes a writable buffer of `cap` bytes; we write at most `n <= cap`.
        unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), buf, n) };
    }
    bytes.len()
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".into()
    }
}

fn build_instance(factory: &Factory, config: &str, context: &str) -> Result<Instance, String> {
    let context: CreateContext = ron::from_str(context).map_err(|e| format!("bad context: {e}"))?;
    let mut blackboard = Blackboard::new();
    let mut ctx = BuildContext::new(
        &context.backend,
        &mut blackboard,
        &context.base_dir,
        &context.streams,
    );
    let located = |e: sous_api::BuildError| match e.param {
        // The parameter at fault travels in front of the message; the host splits it off.
        Some(p) => format!("\u{1}{p}\u{1}{}", e.message),
        None => e.message,
    };
    let node = match factory {
        Factory::Skill(f) => NodeBox::Skill(f(config, &mut ctx).map_err(located)?),
        Factory::Condition(f) => NodeBox::Condition(f(config, &mut ctx).map_err(located)?),
        Factory::Monitor(f) => NodeBox::Monitor(f(config, &mut ctx).map_err(located)?),
        Factory::Sensor(f) => NodeBox::Sensor(f(config, &mut ctx).map_err(located)?),
    };
    let uses = ctx.take_key_uses();
    let keys = blackboard
        .key_names()
        .enumerate()
        .filter_map(|(i, n)| {
            blackboard
                .value_type(KeyId(i as u32))
                .map(|t| (n.to_string(), t))
        })
        .collect();
    let mut info = InstanceInfo {
        keys,
        uses,
        events: blackboard.event_names().map(str::to_string).collect(),
        ..Default::default()
    };
    let mut frame = Vec::new();
    match &node {
        NodeBox::Skill(s) => info.arms = s.arms().iter().map(|&a| a as u32).collect(),
        NodeBox::Monitor(m) => info.period = Some(m.period()),
        NodeBox::Sensor(s) => {
            let stream = s.stream();
            frame = vec![0.0; stream.channels.len()];
            info.stream = Some(stream);
        }
        NodeBox::Condition(_) => {}
    }
    Ok(Instance {
        node,
        info,
        obs: Observation::default(),
        commands: ArmCommands::default(),
        blackboard,
        events_seen: 0,
        calls: 0,
        records: Vec::new(),
        frame,
        changed: Vec::new(),
        error: String::new(),
        poisoned: false,
    })
}

/// Creates an instance of node kind `node` of `plugin`; the body of a plugin's
/// [`PluginTable::create`].
///
/// # Safety
/// `config` and `context` must point to `config_len` and `context_len` readable bytes, `out` to a
/// writable pointer, `err` to `err_cap` writable bytes and `err_len` to a writable `usize`.
#[expect(
    clippy::too_many_arguments,
    reason = "the C signature of PluginTable::create"
)]
pub unsafe fn create_from(
    plugin: &OnceLock<Plugin>,
    node: u32,
    config: *const u8,
    config_len: usize,
    context: *const u8,
    context_len: usize,
    out: *mut *mut c_void,
    err: *mut u8,
    err_cap: usize,
    err_len: *mut usize,
) -> i32 {
    let fail = |msg: String| {
        let n = copy_out(&msg, err, err_cap);
        if !err_len.is_null() {
            // SAFETY: the caller passes a writable `usize`.
            unsafe { *err_len = n };
        }
        RC_ERROR
    };
    if config.is_null() || context.is_null() || out.is_null() {
        return fail("null argument".into());
    }
    let Some(factory) = plugin.get().and_then(|p| p.factories.get(node as usize)) else {
        return fail(format!("this plugin has no node kind number {node}"));
    };
    // SAFETY: the caller guarantees both ranges are readable for the duration of the call.
    let (config, context) = unsafe {
        (
            std::slice::from_raw_parts(config, config_len),
            std::slice::from_raw_parts(context, context_len),
        )
    };
    let result = catch_unwind(AssertUnwindSafe(|| -> Result<Instance, String> {
        let config =
            std::str::from_utf8(config).map_err(|e| format!("configuration is not UTF-8: {e}"))?;
        let context =
            std::str::from_utf8(context).map_err(|e| format!("context is not UTF-8: {e}"))?;
        build_instance(factory, config, context)
    }));
    match result {
        Ok(Ok(inst)) => {
            // SAFETY: `out` is writable (checked non-null, caller contract); `destroy` frees the box.
            unsafe { *out = Box::into_raw(Box::new(inst)).cast() };
            RC_OK
        }
        Ok(Err(msg)) => fail(msg),
        Err(payload) => fail(format!(
            "panicked while building: {}",
            panic_message(payload.as_ref())
        )),
    }
}

fn status_pod(s: Status) -> u8 {
    match s {
        Status::Running => STATUS_RUNNING,
        Status::Success => STATUS_SUCCESS,
        Status::Failure => STATUS_FAILURE,
    }
}

impl Instance {
    /// Takes in what the host sent: the observation, the sensor streams, the arms' commands, and the
    /// values of the node's keys that changed since its last call.
    fn load(&mut self, input: &TickInput, commands: bool) -> Result<(), String> {
        observation_from_input(input, &mut self.obs);
        let streams: &[crate::StreamPod] = if input.streams.is_null() || input.stream_count == 0 {
            &[]
        } else {
            // SAFETY: the host passes `stream_count` stream descriptions valid during the call.
            unsafe { std::slice::from_raw_parts(input.streams, input.stream_count) }
        };
        self.obs
            .streams
            .resize_with(streams.len(), StreamBlock::default);
        for (block, pod) in self.obs.streams.iter_mut().zip(streams) {
            block.first_frame = pod.first_frame;
            block.t = pod.t;
            block.channels = pod.channels as usize;
            block.samples.clear();
            if !pod.samples.is_null() && pod.len > 0 {
                // SAFETY: the host guarantees `samples` points to `len` values during the call.
                let s = unsafe { std::slice::from_raw_parts(pod.samples, pod.len) };
                block.samples.extend_from_slice(s);
            }
        }
        self.calls += 1;
        if commands {
            let n = (input.arm_count as usize).min(MAX_ARMS);
            if self.commands.len() != n {
                self.commands =
                    ArmCommands::new(input.commands[..n].iter().map(command_from_pod).collect());
            } else {
                for (slot, pod) in self.commands.as_mut_slice().iter_mut().zip(&input.commands) {
                    *slot = command_from_pod(pod);
                }
            }
            self.commands.begin_writes(0, self.calls);
        }
        if !input.values.is_null() && input.values_len > 0 {
            // SAFETY: the host guarantees `values` points to `values_len` bytes during the call.
            let bytes = unsafe { std::slice::from_raw_parts(input.values, input.values_len) };
            let mut reader = codec::Reader::new(bytes);
            while let Some(record) = reader.next_record().map_err(|e| e.to_string())? {
                match record {
                    Record::Value { key, value } => self
                        .blackboard
                        .set(KeyId(key), value)
                        .map_err(|e| format!("the host sent a bad value: {e}"))?,
                    Record::Event { name, t } => {
                        let kind = self.blackboard.event_kind(&name);
                        self.blackboard.post_event(kind, t, u32::MAX);
                    }
                    Record::Frame(_) => return Err("the host sent a frame".into()),
                }
            }
        }
        // What the host sent is not the node's own doing: do not echo it back.
        self.blackboard.take_changed(&mut self.changed);
        self.events_seen = self.blackboard.events().len();
        Ok(())
    }

    /// Hands back what the call produced: new commands, the node's blackboard writes and events, and
    /// a sensor frame.
    fn store(&mut self, output: &mut TickOutput, commands: bool, frame: bool) {
        output.command_mask = 0;
        if commands {
            for (i, c) in self.commands.as_slice().iter().enumerate().take(MAX_ARMS) {
                // What the node wrote in this call, not what differs from what the host sent: a
                // decoded pose need not round-trip to the same bits, and an arm the node did not
                // command must not look commanded by it (halting holds the arms a leaf commanded).
                if self
                    .commands
                    .last_write(i)
                    .is_some_and(|w| w.cycle == self.calls)
                {
                    output.commands[i] = command_to_pod(c);
                    output.command_mask |= 1 << i;
                }
            }
        }
        self.records.clear();
        self.blackboard.take_changed(&mut self.changed);
        self.changed.sort_unstable();
        self.changed.dedup();
        for &key in &self.changed {
            if let Some(v) = self.blackboard.get(key) {
                codec::put_value_record(&mut self.records, key.0, v);
            }
        }
        for e in &self.blackboard.events()[self.events_seen..] {
            codec::put_event_record(&mut self.records, self.blackboard.event_name(e.kind), e.t);
        }
        self.events_seen = self.blackboard.events().len();
        if frame {
            codec::put_frame_record(&mut self.records, &self.frame);
        }
        output.records = self.records.as_ptr();
        output.records_len = self.records.len();
    }

    fn run(&mut self, op: u32, input: &TickInput, output: &mut TickOutput) -> Result<(), String> {
        // Newer hosts may pass larger structs; an older host's smaller ones lack fields this SDK
        // would read or write.
        if (input.struct_size as usize) < std::mem::size_of::<TickInput>()
            || (output.struct_size as usize) < std::mem::size_of::<TickOutput>()
        {
            return Err(format!(
                "the host's tick data ({} and {} bytes) is smaller than this plugin's ({} and {})",
                input.struct_size,
                output.struct_size,
                std::mem::size_of::<TickInput>(),
                std::mem::size_of::<TickOutput>()
            ));
        }
        let commands = matches!(self.node, NodeBox::Skill(_) | NodeBox::Condition(_));
        self.load(input, commands)?;
        let mut ctx = TickContext {
            t: input.t,
            dt: input.dt,
            scope_start: input.scope_start,
            obs: &self.obs,
            blackboard: &mut self.blackboard,
            commands: &mut self.commands,
        };
        let mut frame = false;
        let result: Result<(), sous_api::NodeError> = match (&mut self.node, op) {
            (NodeBox::Skill(s), OP_START) => s.start(&mut ctx),
            (NodeBox::Skill(s), OP_TICK) => s.tick(&mut ctx).map(|st| {
                output.status = status_pod(st);
            }),
            (NodeBox::Skill(s), OP_HALT) => {
                s.halt(&mut ctx);
                Ok(())
            }
            (NodeBox::Condition(c), OP_START) => c.start(&mut ctx),
            (NodeBox::Condition(c), OP_CHECK) => c.check(&mut ctx).map(|b| {
                output.status = if b { STATUS_SUCCESS } else { STATUS_FAILURE };
            }),
            (NodeBox::Monitor(m), OP_OBSERVE) => m.observe(&self.obs),
            (NodeBox::Monitor(m), OP_UPDATE) => {
                let mut mctx = MonitorContext {
                    t: input.t,
                    obs: &self.obs,
                    blackboard: &mut self.blackboard,
                    source: 0,
                };
                m.update(&mut mctx)
            }
            (NodeBox::Sensor(s), OP_SAMPLE) => {
                frame = true;
                s.sample(&self.obs, &mut self.frame)
            }
            _ => return Err(format!("operation {op} does not apply to this node kind")),
        };
        // Stored even when the node failed: what it wrote before failing stands, as it does for a
        // built-in node.
        self.store(output, commands, frame);
        result.map_err(|e| e.message)
    }
}

/// Runs `f` on the instance behind `inst`, catching panics and recording errors.
fn guard(inst: *mut c_void, f: impl FnOnce(&mut Instance) -> Result<(), String>) -> i32 {
    if inst.is_null() {
        return RC_ERROR;
    }
    // SAFETY: `inst` was produced by `create_from` and is only used by one thread at a time (host
    // contract).
    let inst = unsafe { &mut *inst.cast::<Instance>() };
    if inst.poisoned {
        return RC_PANIC;
    }
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(Ok(())) => RC_OK,
        Ok(Err(msg)) => {
            inst.error = msg;
            RC_ERROR
        }
        Err(payload) => {
            inst.poisoned = true;
            inst.error = format!("panicked: {}", panic_message(payload.as_ref()));
            RC_PANIC
        }
    }
}

unsafe extern "C" fn call(
    inst: *mut c_void,
    op: u32,
    input: *const TickInput,
    output: *mut TickOutput,
) -> i32 {
    if input.is_null() || output.is_null() {
        return RC_ERROR;
    }
    // SAFETY: the host passes valid, exclusive pointers to its own buffers for the call's duration.
    let (input, output) = unsafe { (&*input, &mut *output) };
    guard(inst, |i| i.run(op, input, output))
}

unsafe extern "C" fn describe(inst: *mut c_void, buf: *mut u8, cap: usize) -> usize {
    let mut text = String::new();
    guard(inst, |i| {
        text = ron::to_string(&i.info).map_err(|e| e.to_string())?;
        Ok(())
    });
    copy_out(&text, buf, cap)
}

unsafe extern "C" fn destroy(inst: *mut c_void) {
    if inst.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `inst` came from `Box::into_raw` in `create_from` and is destroyed once.
        drop(unsafe { Box::from_raw(inst.cast::<Instance>()) });
    }));
}

unsafe extern "C" fn last_error(inst: *mut c_void, buf: *mut u8, cap: usize) -> usize {
    if inst.is_null() {
        return 0;
    }
    // SAFETY: as in `guard`; reading the error string does not run node code.
    let inst = unsafe { &*inst.cast::<Instance>() };
    copy_out(&inst.error, buf, cap)
}
