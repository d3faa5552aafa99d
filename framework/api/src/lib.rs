//! The lean API of sous.
//!
//! Every skill, monitor and backend crate depends on this crate and nothing heavier: it holds the
//! observation and command types of one control cycle, the [`Backend`] trait and the
//! [`BackendKind`] a setup file names, the node traits ([`Skill`], [`Condition`], [`Monitor`],
//! [`Sensor`]) with their lifecycle, the typed [`Blackboard`], and the parameter schemas
//! ([`NodeSpec`], [`ParamSpec`], [`NodeParams`]) that the registry uses to validate a tree before
//! anything moves. It does not know how trees are parsed, how plugins are loaded, or which backend
//! runs: a skill crate compiled against it links none of that.
//!
//! A node kind is made of a [`NodeSpec`] (name, kind, documented parameters) and a [`Factory`] that
//! builds the node from its validated parameters, given as RON text; the typed registration on
//! `dyn Registrar` (`r.skill(name, summary, build)`) makes both from a parameter struct. While it is
//! built, a node declares through its [`BuildContext`] the blackboard keys it reads and writes and
//! the sensor streams it subscribes to. Packages of node kinds (and of backends) implement
//! [`Package`] and register through a [`Registrar`]: the same package links into `sous` or, with
//! `sous-plugin-sdk`'s `export_plugin!`, becomes a plugin library.
//!
//! nalgebra is re-exported so that skills and backends agree on its version.

pub mod backend;
pub mod blackboard;
pub mod input;
pub mod motion;
pub mod node;
pub mod safety;
pub mod schema;
pub mod sensor;

pub use backend::{
    ARM_JOINTS, ArmInfo, ArmState, AudioBlock, Backend, BackendDescription, BackendError,
    BackendInfo, BackendKind, Capabilities, ClockKind, ContactState, DemoRequest, GroundTruth,
    Jacobian, JointInfo, MaintenanceError, MicInfo, Observation, OpenOptions, SetupError, Stroke,
};
pub use blackboard::{
    Blackboard, BlackboardError, ClassProbabilities, Event, EventKind, KeyId, Value, ValueType,
};
pub use motion::{ArmCommand, GripperCommand, Pose, Wrench};
pub use nalgebra;
pub use node::{
    ArmCommands, ArmWrite, BuildContext, BuildError, Condition, KeyAccess, KeyUse, Monitor,
    MonitorContext, NodeError, Skill, Status, TickContext,
};
pub use safety::{SafetyLimits, ToolCone};
pub use schema::{
    ConditionFactory, Factory, Literal, MonitorFactory, NodeKind, NodeParams, NodeSpec, Package,
    ParamSpec, ParamType, RegisterError, Registrar, SensorFactory, SkillFactory, format_float,
};
pub use sensor::{Sensor, StreamBlock, StreamId, StreamInfo};
