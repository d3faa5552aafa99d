//! The plugin side of the boundary, called in-process through the exported table as the host calls
//! it: a node's commands go back only for the arms it wrote in that call.

#![allow(
    unsafe_code,
    reason = "calling the plugin table's C functions, as the host does"
)]
#![allow(
    clippy::unwrap_used,
    reason = "a test fails loudly, with its location, on an unexpected error"
)]

use serde::Deserialize;
use sous_api::nalgebra::{Isometry3, Translation3, UnitQuaternion};
use sous_api::{
    ArmCommand, ArmInfo, BackendInfo, BuildContext, BuildError, Capabilities, ClockKind, NodeError,
    NodeParams, Package, ParamSpec, RegisterError, Registrar, Skill, Status, TickContext,
};
use sous_plugin_sdk::{
    CreateContext, OP_START, OP_TICK, PluginTable, RC_OK, TickInput, TickOutput, command_to_pod,
};
use std::ffi::c_void;

#[derive(Debug, Deserialize)]
struct NoParams {}

impl NodeParams for NoParams {
    fn schema() -> Vec<ParamSpec> {
        Vec::new()
    }
}

/// Commands arm 1 only.
struct MovesArmOne;

impl Skill for MovesArmOne {
    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        let pose = ctx.obs.arms[1].pose;
        ctx.commands.set(1, ArmCommand::hold(pose))?;
        Ok(Status::Running)
    }
}

struct TestPackage;

impl Package for TestPackage {
    fn id(&self) -> &str {
        "test.boundary"
    }
    fn version(&self) -> &str {
        "0.0.0"
    }
    fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
        r.skill(
            "boundary.arm_one",
            "Commands arm 1.",
            |_: NoParams, _: &mut BuildContext<'_>| -> Result<MovesArmOne, BuildError> {
                Ok(MovesArmOne)
            },
        )
    }
}

sous_plugin_sdk::export_plugin!(TestPackage);

unsafe extern "C" {
    /// The entry `export_plugin!` defined above, looked up by its symbol as the host does.
    fn sous_plugin_entry(host_major: u16, host_minor: u16) -> *const PluginTable;
}

fn table() -> &'static PluginTable {
    // SAFETY: the symbol is the entry defined in this crate, with this signature.
    let p = unsafe { sous_plugin_entry(sous_plugin_sdk::ABI_MAJOR, sous_plugin_sdk::ABI_MINOR) };
    assert!(!p.is_null());
    // SAFETY: the entry returns a table that lives for the process.
    unsafe { &*p }
}

#[test]
fn a_node_returns_commands_only_for_the_arms_it_wrote() {
    let table = table();
    assert!(table.load_error.is_null());
    let arm = |name: &str| ArmInfo {
        name: name.into(),
        base: Isometry3::identity(),
        tool: String::new(),
        joints: Vec::new(),
    };
    let context = CreateContext {
        backend: BackendInfo {
            name: "test".into(),
            arms: vec![arm("knife"), arm("tong")],
            mics: vec![],
            audio_rate: 0.0,
            wrench_rate: 100.0,
            control_period: 0.001,
            clock: ClockKind::Simulated,
            capabilities: Capabilities::default(),
        },
        base_dir: ".".into(),
        streams: vec![],
    };
    let context = ron::to_string(&context).unwrap();
    let config = "()";
    let mut inst: *mut c_void = std::ptr::null_mut();
    let mut err = [0u8; 256];
    let mut err_len = 0usize;
    // SAFETY: every pointer is to a live local buffer of the stated length.
    let rc = unsafe {
        (table.create)(
            0,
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
    assert_eq!(rc, RC_OK, "{}", String::from_utf8_lossy(&err[..err_len]));
    let mut input = TickInput {
        arm_count: 2,
        ..Default::default()
    };
    // Poses whose quaternions do not survive a decode and re-encode bit for bit: arm 0's command
    // must still not come back, since the node did not write it.
    for k in 0..50 {
        let pose = Isometry3::from_parts(
            Translation3::new(0.5, -0.1, 0.2),
            UnitQuaternion::from_euler_angles(0.1 * k as f64, 0.37, -1.3 + 0.05 * k as f64),
        );
        input.commands[0] = command_to_pod(&ArmCommand::hold(pose));
        input.commands[1] = command_to_pod(&ArmCommand::hold(pose));
        let mut output = TickOutput::default();
        let op = if k == 0 { OP_START } else { OP_TICK };
        // SAFETY: `inst` is live; input and output are valid for the call.
        let rc = unsafe { (table.call)(inst, op, &input, &mut output) };
        assert_eq!(rc, RC_OK);
        let expected = if op == OP_TICK { 0b10 } else { 0 };
        assert_eq!(
            output.command_mask, expected,
            "call {k}: only arm 1 was written"
        );
    }
    // SAFETY: `inst` came from `create` and is destroyed once.
    unsafe { (table.destroy)(inst) };
}
