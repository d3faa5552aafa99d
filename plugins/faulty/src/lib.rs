//! A sous plugin for the tests of the plugin boundary (package `sous.faulty`).
//!
//! - `faulty.panic_after` moves its arm down and panics on its `ticks`-th tick. sous must catch the
//!   panic at the ABI boundary, fail the node, hold the arm still and keep running the tree.
//! - `faulty.echo` reads one blackboard key of every value type (`PREFIX.bool`, `.number`, `.text`,
//!   `.vector`, `.pose`, `.classes`) and writes each back, changed in a known way, to the same name
//!   with `.back` appended: the round trip of every type across the boundary, both directions.
//! - `faulty.saw` is true once an event of a kind was posted since its scope began: events posted by
//!   the host's nodes reach a plugin's.

use serde::Deserialize;
use sous_api::nalgebra::{Translation3, UnitQuaternion};
use sous_api::{
    BuildContext, BuildError, ClassProbabilities, KeyId, NodeError, Package, RegisterError,
    Registrar, Skill, Status, TickContext, Value, ValueType,
};
use sous_derive::NodeParams;

/// The `sous.faulty` package.
#[derive(Debug, Clone, Copy, Default)]
pub struct FaultyPackage;

impl Package for FaultyPackage {
    fn id(&self) -> &str {
        "sous.faulty"
    }

    fn version(&self) -> &str {
        env!("CARGO_PKG_VERSION")
    }

    fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
        r.skill(
            "faulty.panic_after",
            "Moves its arm down and panics on a given tick.",
            PanicAfter::new,
        )?;
        r.skill(
            "faulty.echo",
            "Reads a key of every value type and writes each back, changed, under `NAME.back`.",
            Echo::new,
        )?;
        r.condition(
            "faulty.saw",
            "True once an event of the given kind was posted since the enclosing scope began.",
            Saw::new,
        )
    }
}

/// Parameters of `faulty.saw`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct SawParams {
    /// The event kind.
    #[param(event, example = "ping")]
    event: String,
}

/// Whether an event was posted since the scope began.
#[derive(Debug)]
pub struct Saw {
    event: sous_api::EventKind,
}

impl Saw {
    fn new(p: SawParams, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> {
        Ok(Saw {
            event: ctx.event(&p.event),
        })
    }
}

impl sous_api::Condition for Saw {
    fn check(&mut self, ctx: &mut TickContext<'_>) -> Result<bool, NodeError> {
        Ok(ctx.blackboard.event_since(self.event, ctx.scope_start))
    }
}

/// Parameters of `faulty.echo`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct EchoParams {
    /// The prefix of the keys read (`PREFIX.bool`, …) and written (`PREFIX.bool.back`, …).
    #[param(default = "rt")]
    prefix: String,
}

/// Echoes a value of every type, changed: a bool negated, a number plus one, a text with `!`
/// appended, a vector reversed, a pose moved 1 cm along x and turned 0.1 rad about z, class
/// probabilities in reverse order.
#[derive(Debug)]
pub struct Echo {
    keys: Vec<(KeyId, KeyId)>,
}

const TYPES: [(&str, ValueType); 6] = [
    ("bool", ValueType::Bool),
    ("number", ValueType::Number),
    ("text", ValueType::Text),
    ("vector", ValueType::Vector),
    ("pose", ValueType::Pose),
    ("classes", ValueType::Classes),
];

impl Echo {
    fn new(p: EchoParams, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> {
        let mut keys = Vec::new();
        for (name, ty) in TYPES {
            let key = format!("{}.{name}", p.prefix);
            let input = ctx.reads("prefix", &key, ty)?;
            let output = ctx.writes("prefix", &format!("{key}.back"), ty)?;
            keys.push((input, output));
        }
        Ok(Echo { keys })
    }
}

fn changed(v: &Value) -> Value {
    match v {
        Value::Bool(b) => Value::Bool(!b),
        Value::Number(x) => Value::Number(x + 1.0),
        Value::Text(s) => Value::Text(format!("{s}!")),
        Value::Vector(v) => Value::Vector(v.iter().rev().copied().collect()),
        Value::Pose(p) => Value::Pose(
            Translation3::new(0.01, 0.0, 0.0)
                * p
                * UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1),
        ),
        Value::Classes(c) => Value::Classes(ClassProbabilities {
            labels: c.labels.iter().rev().cloned().collect(),
            p: c.p.iter().rev().copied().collect(),
        }),
    }
}

impl Skill for Echo {
    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        if self
            .keys
            .iter()
            .any(|(i, _)| ctx.blackboard.get(*i).is_none())
        {
            return Ok(Status::Running);
        }
        for (input, output) in &self.keys {
            let Some(v) = ctx.blackboard.get(*input).map(changed) else {
                continue;
            };
            ctx.blackboard
                .set(*output, v)
                .map_err(|e| NodeError::new(e.to_string()))?;
        }
        Ok(Status::Success)
    }
}

/// Parameters of `faulty.panic_after`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct PanicAfterParams {
    /// The arm to move.
    #[param(arm, example = "knife")]
    arm: String,
    /// Tick that panics.
    #[param(default = 10, min = 1)]
    ticks: u32,
}

/// Moves its arm down, then panics.
#[derive(Debug)]
pub struct PanicAfter {
    arm: [usize; 1],
    ticks: u32,
    count: u32,
}

impl PanicAfter {
    fn new(p: PanicAfterParams, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> {
        Ok(PanicAfter {
            arm: [ctx.arm("arm", &p.arm)?],
            ticks: p.ticks,
            count: 0,
        })
    }
}

impl Skill for PanicAfter {
    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        self.count += 1;
        if self.count >= self.ticks {
            panic!("deliberate panic on tick {}", self.count);
        }
        let arm = self.arm[0];
        if let Some(state) = ctx.obs.arms.get(arm) {
            let mut target = state.pose;
            target.translation.vector.z -= 0.01;
            let cmd = ctx
                .commands
                .get(arm)
                .copied()
                .unwrap_or_else(|| sous_api::ArmCommand::hold(state.pose));
            ctx.commands.set(arm, cmd.with_target(target))?;
        }
        Ok(Status::Running)
    }

    fn arms(&self) -> &[usize] {
        &self.arm
    }
}

sous_plugin_sdk::export_plugin!(FaultyPackage);
