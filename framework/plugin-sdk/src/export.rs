//! The plugin side: turning an ordinary `impl Skill` / `impl Condition` / `impl Monitor` into C
//! function pointers, with every panic caught.

use crate::convert::{command_from_pod, command_to_pod, observation_from_input};
use crate::{
    ABI_MAGIC, ABI_MAJOR, ABI_MINOR, EVENT_NAME_LEN, EventPod, KIND_CONDITION, KIND_MONITOR,
    KIND_SKILL, MAX_ARMS, MAX_EVENTS, NodeTable, PluginTable, RC_ERROR, RC_OK, RC_PANIC,
    STATUS_FAILURE, STATUS_RUNNING, STATUS_SUCCESS, TickInput, TickOutput,
};
use serde::Deserialize;
use sous_api::{
    ArmCommands, ArmInfo, BackendInfo, Blackboard, BuildContext, BuildError, Capabilities,
    ClockKind, Condition, Monitor, MonitorContext, Observation, ParamSpec, Skill, Status,
    TickContext,
};
use std::ffi::{CString, c_char, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// What every plugin node kind declares besides its behaviour trait.
pub trait PluginNode: Sized + Send + 'static {
    /// The namespaced name (`example.wiggle`).
    const NAME: &'static str;
    /// One line for people.
    const SUMMARY: &'static str;
    /// The parameter schema.
    fn params() -> Vec<ParamSpec>;
    /// Builds the node from its validated parameters (RON text).
    fn build(config: &str, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError>;
}

/// A plugin-side instance: the node and the buffers its calls reuse.
#[derive(Debug)]
pub struct Instance<T> {
    node: T,
    obs: Observation,
    commands: ArmCommands,
    blackboard: Blackboard,
    events_seen: usize,
    error: String,
    poisoned: bool,
}

#[derive(Deserialize)]
struct CreateContext {
    arms: Vec<String>,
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

/// Creates an instance of `T` from C arguments; used by [`NodeTable::create`].
///
/// # Safety
/// `config` and `context` must point to `config_len` and `context_len` readable bytes, `out` to a
/// writable pointer, `err` to `err_cap` writable bytes and `err_len` to a writable `usize`.
#[expect(
    clippy::too_many_arguments,
    reason = "the C signature of NodeTable::create"
)]
pub unsafe fn create_instance<T: PluginNode>(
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
    // SAFETY: the caller guarantees both ranges are readable for the duration of the call.
    let (config, context) = unsafe {
        (
            std::slice::from_raw_parts(config, config_len),
            std::slice::from_raw_parts(context, context_len),
        )
    };
    let result = catch_unwind(AssertUnwindSafe(|| -> Result<Instance<T>, String> {
        let config =
            std::str::from_utf8(config).map_err(|e| format!("configuration is not UTF-8: {e}"))?;
        let context =
            std::str::from_utf8(context).map_err(|e| format!("context is not UTF-8: {e}"))?;
        let context: CreateContext =
            ron::from_str(context).map_err(|e| format!("bad context: {e}"))?;
        let info = BackendInfo {
            name: "host".into(),
            arms: context
                .arms
                .iter()
                .map(|n| ArmInfo {
                    name: n.clone(),
                    base: Default::default(),
                    tool: String::new(),
                })
                .collect(),
            mics: Vec::new(),
            audio_rate: 0.0,
            wrench_rate: 0.0,
            control_period: 0.001,
            clock: ClockKind::Simulated,
            capabilities: Capabilities::default(),
        };
        let mut blackboard = Blackboard::new();
        let base = std::env::current_dir().unwrap_or_default();
        let mut ctx = BuildContext {
            backend: &info,
            blackboard: &mut blackboard,
            base_dir: &base,
        };
        let node = T::build(config, &mut ctx).map_err(|e| match e.param {
            Some(p) => format!("parameter `{p}`: {}", e.message),
            None => e.message,
        })?;
        Ok(Instance {
            node,
            obs: Observation::default(),
            commands: ArmCommands::default(),
            blackboard,
            events_seen: 0,
            error: String::new(),
            poisoned: false,
        })
    }));
    match result {
        Ok(Ok(inst)) => {
            if out.is_null() {
                return fail("null output pointer".into());
            }
            // SAFETY: `out` is writable (caller contract); the box is freed by `destroy::<T>`.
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

/// Runs `f` on the instance behind `inst`, catching panics and recording errors.
fn guard<T>(inst: *mut c_void, f: impl FnOnce(&mut Instance<T>) -> Result<(), String>) -> i32 {
    if inst.is_null() {
        return RC_ERROR;
    }
    // SAFETY: `inst` was produced by `create_instance::<T>` for this node table and is only used by
    // one thread at a time (host contract).
    let inst = unsafe { &mut *inst.cast::<Instance<T>>() };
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

impl<T> Instance<T> {
    fn load(&mut self, input: &TickInput) {
        observation_from_input(input, &mut self.obs);
        let n = (input.arm_count as usize).min(MAX_ARMS);
        let cmds: Vec<_> = input.commands[..n].iter().map(command_from_pod).collect();
        if self.commands.as_slice().len() != n {
            self.commands = ArmCommands::new(cmds);
        } else {
            for (slot, c) in self.commands.as_mut_slice().iter_mut().zip(cmds) {
                *slot = c;
            }
        }
    }

    fn store(&mut self, input: &TickInput, output: &mut TickOutput) {
        output.command_mask = 0;
        for (i, c) in self.commands.as_slice().iter().enumerate().take(MAX_ARMS) {
            let pod = command_to_pod(c);
            if pod != input.commands[i] {
                output.commands[i] = pod;
                output.command_mask |= 1 << i;
            }
        }
        output.event_count = 0;
        let events = &self.blackboard.events()[self.events_seen..];
        // Events beyond what one call carries go out with the next call.
        for e in events.iter().take(MAX_EVENTS) {
            let name = self.blackboard.event_name(e.kind);
            // Cut a name too long for the ABI at a character boundary, so it stays valid UTF-8.
            let mut n = name.len().min(EVENT_NAME_LEN);
            while !name.is_char_boundary(n) {
                n -= 1;
            }
            let name = name.as_bytes();
            let mut pod = EventPod {
                t: e.t,
                name_len: n as u32,
                ..Default::default()
            };
            pod.name[..n].copy_from_slice(&name[..n]);
            output.events[output.event_count as usize] = pod;
            output.event_count += 1;
        }
        self.events_seen += output.event_count as usize;
    }
}

fn status_pod(s: Status) -> u8 {
    match s {
        Status::Running => STATUS_RUNNING,
        Status::Success => STATUS_SUCCESS,
        Status::Failure => STATUS_FAILURE,
    }
}

macro_rules! with_ctx {
    ($inst:ident, $input:ident, $output:ident, |$ctx:ident| $body:expr) => {{
        $inst.load($input);
        let result = {
            let mut $ctx = TickContext {
                t: $input.t,
                dt: $input.dt,
                scope_start: $input.scope_start,
                obs: &$inst.obs,
                blackboard: &mut $inst.blackboard,
                commands: &mut $inst.commands,
            };
            $body
        };
        $inst.store($input, $output);
        result
    }};
}

fn call_ptrs<'a>(
    input: *const TickInput,
    output: *mut TickOutput,
) -> Result<(&'a TickInput, &'a mut TickOutput), String> {
    if input.is_null() || output.is_null() {
        return Err("null tick data".into());
    }
    // SAFETY: the host passes valid, exclusive pointers to its own buffers for the call's duration.
    Ok(unsafe { (&*input, &mut *output) })
}

unsafe extern "C" fn skill_start<T: PluginNode + Skill>(
    inst: *mut c_void,
    input: *const TickInput,
    output: *mut TickOutput,
) -> i32 {
    guard::<T>(inst, |i| {
        let (input, output) = call_ptrs(input, output)?;
        with_ctx!(i, input, output, |ctx| i.node.start(&mut ctx)).map_err(|e| e.message)
    })
}

unsafe extern "C" fn skill_tick<T: PluginNode + Skill>(
    inst: *mut c_void,
    input: *const TickInput,
    output: *mut TickOutput,
) -> i32 {
    guard::<T>(inst, |i| {
        let (input, output) = call_ptrs(input, output)?;
        let s = with_ctx!(i, input, output, |ctx| i.node.tick(&mut ctx)).map_err(|e| e.message)?;
        output.status = status_pod(s);
        Ok(())
    })
}

unsafe extern "C" fn skill_halt<T: PluginNode + Skill>(
    inst: *mut c_void,
    input: *const TickInput,
    output: *mut TickOutput,
) -> i32 {
    guard::<T>(inst, |i| {
        let (input, output) = call_ptrs(input, output)?;
        with_ctx!(i, input, output, |ctx| i.node.halt(&mut ctx));
        Ok(())
    })
}

unsafe extern "C" fn skill_arms<T: PluginNode + Skill>(
    inst: *mut c_void,
    out: *mut u32,
    cap: usize,
) -> usize {
    let mut count = 0;
    let rc = guard::<T>(inst, |i| {
        let arms = i.node.arms();
        count = arms.len();
        for (k, a) in arms.iter().enumerate().take(cap) {
            if !out.is_null() {
                // SAFETY: the host passes `cap` writable slots; `k < cap`.
                unsafe { *out.add(k) = *a as u32 };
            }
        }
        Ok(())
    });
    if rc == RC_OK { count } else { 0 }
}

unsafe extern "C" fn condition_start<T: PluginNode + Condition>(
    inst: *mut c_void,
    input: *const TickInput,
    output: *mut TickOutput,
) -> i32 {
    guard::<T>(inst, |i| {
        let (input, output) = call_ptrs(input, output)?;
        with_ctx!(i, input, output, |ctx| i.node.start(&mut ctx)).map_err(|e| e.message)
    })
}

unsafe extern "C" fn condition_check<T: PluginNode + Condition>(
    inst: *mut c_void,
    input: *const TickInput,
    output: *mut TickOutput,
) -> i32 {
    guard::<T>(inst, |i| {
        let (input, output) = call_ptrs(input, output)?;
        let b = with_ctx!(i, input, output, |ctx| i.node.check(&mut ctx)).map_err(|e| e.message)?;
        output.status = if b { STATUS_SUCCESS } else { STATUS_FAILURE };
        Ok(())
    })
}

unsafe extern "C" fn monitor_observe<T: PluginNode + Monitor>(
    inst: *mut c_void,
    input: *const TickInput,
    output: *mut TickOutput,
) -> i32 {
    guard::<T>(inst, |i| {
        let (input, _) = call_ptrs(input, output)?;
        observation_from_input(input, &mut i.obs);
        i.node.observe(&i.obs).map_err(|e| e.message)
    })
}

unsafe extern "C" fn monitor_update<T: PluginNode + Monitor>(
    inst: *mut c_void,
    input: *const TickInput,
    output: *mut TickOutput,
) -> i32 {
    guard::<T>(inst, |i| {
        let (input, output) = call_ptrs(input, output)?;
        observation_from_input(input, &mut i.obs);
        let mut ctx = MonitorContext {
            t: input.t,
            obs: &i.obs,
            blackboard: &mut i.blackboard,
            source: 0,
        };
        let r = i.node.update(&mut ctx).map_err(|e| e.message);
        i.store(input, output);
        r
    })
}

unsafe extern "C" fn monitor_period<T: PluginNode + Monitor>(inst: *mut c_void) -> f64 {
    let mut p = f64::NAN;
    guard::<T>(inst, |i| {
        p = i.node.period();
        Ok(())
    });
    p
}

unsafe extern "C" fn no_call(
    _inst: *mut c_void,
    _input: *const TickInput,
    _output: *mut TickOutput,
) -> i32 {
    RC_ERROR
}

unsafe extern "C" fn no_period(_inst: *mut c_void) -> f64 {
    f64::NAN
}

unsafe extern "C" fn no_arms(_inst: *mut c_void, _out: *mut u32, _cap: usize) -> usize {
    0
}

unsafe extern "C" fn destroy<T>(inst: *mut c_void) {
    if inst.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `inst` came from `Box::into_raw` in `create_instance::<T>` and is destroyed once.
        drop(unsafe { Box::from_raw(inst.cast::<Instance<T>>()) });
    }));
}

unsafe extern "C" fn last_error<T>(inst: *mut c_void, buf: *mut u8, cap: usize) -> usize {
    if inst.is_null() {
        return 0;
    }
    // SAFETY: as in `guard`; reading the error string does not run user code.
    let inst = unsafe { &*inst.cast::<Instance<T>>() };
    copy_out(&inst.error, buf, cap)
}

unsafe extern "C" fn create<T: PluginNode>(
    config: *const u8,
    config_len: usize,
    context: *const u8,
    context_len: usize,
    out: *mut *mut c_void,
    err: *mut u8,
    err_cap: usize,
    err_len: *mut usize,
) -> i32 {
    // SAFETY: forwarded verbatim under the same contract.
    unsafe {
        create_instance::<T>(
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

/// Strings the tables point to; leaked, because the tables live as long as the process.
fn leak(s: &str) -> *const c_char {
    let c = CString::new(s.replace('\0', " ")).unwrap_or_default();
    Box::leak(c.into_boxed_c_str()).as_ptr()
}

fn base_table<T: PluginNode>(kind: u32) -> NodeTable {
    let params = ron::to_string(&T::params()).unwrap_or_else(|_| "[]".into());
    NodeTable {
        struct_size: std::mem::size_of::<NodeTable>() as u32,
        kind,
        name: leak(T::NAME),
        summary: leak(T::SUMMARY),
        params_ron: leak(&params),
        create: create::<T>,
        destroy: destroy::<T>,
        start: no_call,
        tick: no_call,
        halt: no_call,
        observe: no_call,
        update: no_call,
        period: no_period,
        arms: no_arms,
        last_error: last_error::<T>,
    }
}

/// The node table of a plugin node kind. `kind` is [`KIND_SKILL`], [`KIND_CONDITION`] or
/// [`KIND_MONITOR`]; the traits it needs are checked by [`Table`].
pub fn table_for<K: Table>() -> NodeTable {
    K::table()
}

/// Node kinds that can be exported: one impl per behaviour trait, chosen by the `export_plugin!` list
/// the type is named in.
pub trait Table {
    /// The node table.
    fn table() -> NodeTable;
}

/// Marks a type exported as a skill.
#[derive(Debug)]
pub struct AsSkill<T>(std::marker::PhantomData<T>);
/// Marks a type exported as a condition.
#[derive(Debug)]
pub struct AsCondition<T>(std::marker::PhantomData<T>);
/// Marks a type exported as a monitor.
#[derive(Debug)]
pub struct AsMonitor<T>(std::marker::PhantomData<T>);

impl<T: PluginNode + Skill> Table for AsSkill<T> {
    fn table() -> NodeTable {
        NodeTable {
            start: skill_start::<T>,
            tick: skill_tick::<T>,
            halt: skill_halt::<T>,
            arms: skill_arms::<T>,
            ..base_table::<T>(KIND_SKILL)
        }
    }
}

impl<T: PluginNode + Condition> Table for AsCondition<T> {
    fn table() -> NodeTable {
        NodeTable {
            start: condition_start::<T>,
            tick: condition_check::<T>,
            ..base_table::<T>(KIND_CONDITION)
        }
    }
}

impl<T: PluginNode + Monitor> Table for AsMonitor<T> {
    fn table() -> NodeTable {
        NodeTable {
            observe: monitor_observe::<T>,
            update: monitor_update::<T>,
            period: monitor_period::<T>,
            ..base_table::<T>(KIND_MONITOR)
        }
    }
}

/// A plugin's tables, built once and kept for the life of the process.
#[derive(Debug)]
pub struct StaticTable {
    table: PluginTable,
    _nodes: Vec<NodeTable>,
}

// SAFETY: every pointer in the tables points to leaked, immutable data (strings, the node array) or to
// functions; nothing is ever written through them, so sharing between threads is sound.
unsafe impl Sync for StaticTable {}
// SAFETY: as above.
unsafe impl Send for StaticTable {}

impl StaticTable {
    /// Builds the plugin table of package `name` at `version` with its nodes.
    pub fn new(name: &str, version: &str, nodes: Vec<NodeTable>) -> Self {
        let table = PluginTable {
            magic: ABI_MAGIC,
            abi_major: ABI_MAJOR,
            abi_minor: ABI_MINOR,
            struct_size: std::mem::size_of::<PluginTable>() as u32,
            name: leak(name),
            version: leak(version),
            rustc_hint: leak(concat!("sous-plugin-sdk ", env!("CARGO_PKG_VERSION"))),
            node_count: nodes.len() as u32,
            nodes: nodes.as_ptr(),
        };
        StaticTable {
            table,
            _nodes: nodes,
        }
    }

    /// The table the entry function returns.
    pub fn table(&self) -> *const PluginTable {
        &self.table
    }
}

/// Exports a plugin: the entry symbol and the tables of its node kinds.
///
/// ```ignore
/// sous_plugin_sdk::export_plugin!(
///     name: "sous.example",
///     version: "0.1.0",
///     skills: [Wiggle],
///     conditions: [],
///     monitors: [ForcePeak],
/// );
/// ```
#[macro_export]
macro_rules! export_plugin {
    (
        name: $name:expr,
        version: $version:expr,
        skills: [$($skill:ty),* $(,)?],
        conditions: [$($condition:ty),* $(,)?],
        monitors: [$($monitor:ty),* $(,)?] $(,)?
    ) => {
        /// The plugin's entry point (sous plugin ABI).
        #[allow(unsafe_code, reason = "the one exported symbol of the plugin ABI")]
        #[unsafe(no_mangle)]
        pub extern "C" fn sous_plugin_entry(_host_major: u16, _host_minor: u16) -> *const $crate::PluginTable {
            static TABLE: ::std::sync::OnceLock<$crate::StaticTable> = ::std::sync::OnceLock::new();
            let built = ::std::panic::catch_unwind(|| {
                TABLE
                    .get_or_init(|| {
                        let mut nodes = ::std::vec::Vec::new();
                        $( nodes.push($crate::table_for::<$crate::AsSkill<$skill>>()); )*
                        $( nodes.push($crate::table_for::<$crate::AsCondition<$condition>>()); )*
                        $( nodes.push($crate::table_for::<$crate::AsMonitor<$monitor>>()); )*
                        $crate::StaticTable::new($name, $version, nodes)
                    })
                    .table()
            });
            built.unwrap_or(::std::ptr::null())
        }
    };
}
