//! The example sous plugin (package `sous.example`): a skill, two monitors and a condition, written
//! exactly as a built-in package is written, and exported as a plugin by one line at the bottom.
//!
//! The walk-through is `plugins/example/README.md`; `plugins/example/demo.ron` runs the nodes.
//!
//! - `example.wiggle` (skill): moves an arm's tool side to side along y, `cycles` times, then back to
//!   where it started.
//! - `example.force_peak` (monitor): writes the force on an arm's tool to a blackboard key at 100 Hz,
//!   and posts an event each time it rises above a threshold.
//! - `example.above` (condition): whether a number on the blackboard is above a value.
//! - `example.stream_peak` (monitor): subscribes to a sensor stream by name (the `sous.edge` plugin
//!   publishes one) and writes the largest magnitude of one of its channels over each period.
//!
//! The crate is both a `cdylib` (the plugin, `libsous_example.so`, which `sous` finds on its plugin
//! search path when a tree requires `sous.example`) and an `rlib`, so that the very same package can
//! be linked into a program and registered as a built-in.

use serde::Deserialize;
use sous_api::nalgebra::Vector3;
use sous_api::{
    ArmCommand, BuildContext, BuildError, Condition, KeyId, Monitor, MonitorContext, NodeError,
    Package, RegisterError, Registrar, Skill, Status, StreamId, TickContext, Value, ValueType,
};
use sous_derive::NodeParams;

/// The package id trees name in `requires`.
pub const PACKAGE_ID: &str = "sous.example";

/// The `sous.example` package.
#[derive(Debug, Clone, Copy, Default)]
pub struct ExamplePackage;

impl Package for ExamplePackage {
    fn id(&self) -> &str {
        PACKAGE_ID
    }

    fn version(&self) -> &str {
        env!("CARGO_PKG_VERSION")
    }

    fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
        r.skill(
            "example.wiggle",
            "Moves an arm's tool side to side along y, then back to its start.",
            Wiggle::new,
        )?;
        r.monitor(
            "example.force_peak",
            "Writes the force on an arm's tool to a blackboard key, and posts an event each time it rises above a threshold.",
            ForcePeak::new,
        )?;
        r.condition(
            "example.above",
            "True while a number on the blackboard is above a value.",
            Above::new,
        )?;
        r.monitor(
            "example.stream_peak",
            "Writes the largest magnitude of one channel of a sensor stream over each period to a blackboard key.",
            StreamPeak::new,
        )
    }
}

/// Parameters of `example.wiggle`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct WiggleParams {
    /// The arm to move.
    #[param(arm, default = "knife")]
    arm: String,
    /// Half the stroke (m).
    #[param(default = 0.01, min = 0.0, max = 0.05)]
    amplitude: f64,
    /// Seconds per stroke.
    #[param(default = 0.5, min = 0.05, max = 10.0)]
    period: f64,
    /// Strokes.
    #[param(default = 2, min = 1, max = 100)]
    cycles: u32,
}

/// Moves an arm's tool side to side, then back to its start.
#[derive(Debug)]
pub struct Wiggle {
    arm: [usize; 1],
    amplitude: f64,
    period: f64,
    cycles: u32,
    start: Option<(f64, ArmCommand)>,
}

impl Wiggle {
    fn new(p: WiggleParams, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> {
        Ok(Wiggle {
            arm: [ctx.arm("arm", &p.arm)?],
            amplitude: p.amplitude,
            period: p.period,
            cycles: p.cycles,
            start: None,
        })
    }
}

impl Skill for Wiggle {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        let arm = ctx
            .obs
            .arms
            .get(self.arm[0])
            .ok_or_else(|| NodeError::new("the arm is not observed"))?;
        let base = ctx
            .commands
            .get(self.arm[0])
            .copied()
            .unwrap_or_else(|| ArmCommand::hold(arm.pose));
        self.start = Some((ctx.t, base.with_target(arm.pose)));
        Ok(())
    }

    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        let Some((t0, base)) = self.start else {
            return Err(NodeError::new("ticked before start"));
        };
        let elapsed = ctx.t - t0;
        let total = self.period * f64::from(self.cycles);
        let phase = (elapsed / self.period).min(f64::from(self.cycles)) * std::f64::consts::TAU;
        let mut target = base.target;
        target.translation.vector += Vector3::new(0.0, self.amplitude * phase.sin(), 0.0);
        ctx.commands.set(self.arm[0], base.with_target(target))?;
        Ok(if elapsed >= total {
            Status::Success
        } else {
            Status::Running
        })
    }

    fn arms(&self) -> &[usize] {
        &self.arm
    }
}

/// Parameters of `example.force_peak`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct ForcePeakParams {
    /// The arm to watch.
    #[param(arm, default = "knife")]
    arm: String,
    /// Force threshold (N).
    #[param(default = 5.0, min = 0.0)]
    above: f64,
    /// Blackboard key (number) the force magnitude is written to, in N.
    #[param(key, default = "tool_force")]
    key: String,
    /// The event posted when the force rises above the threshold.
    #[param(event, default = "force_peak")]
    event: String,
}

/// Writes an arm's tool force to the blackboard and posts an event at each crossing of a threshold.
#[derive(Debug)]
pub struct ForcePeak {
    arm: usize,
    above: f64,
    key: KeyId,
    event: sous_api::EventKind,
    was_above: bool,
}

impl ForcePeak {
    fn new(p: ForcePeakParams, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> {
        Ok(ForcePeak {
            arm: ctx.arm("arm", &p.arm)?,
            above: p.above,
            key: ctx.writes("key", &p.key, ValueType::Number)?,
            event: ctx.event(&p.event),
            was_above: false,
        })
    }
}

impl Monitor for ForcePeak {
    fn period(&self) -> f64 {
        0.01
    }

    fn update(&mut self, ctx: &mut MonitorContext<'_>) -> Result<(), NodeError> {
        let arm = ctx
            .obs
            .arms
            .get(self.arm)
            .ok_or_else(|| NodeError::new("the arm is not observed"))?;
        let force = arm.wrench.force.norm();
        ctx.blackboard
            .set(self.key, Value::Number(force))
            .map_err(|e| NodeError::new(e.to_string()))?;
        let above = force > self.above;
        if above && !self.was_above {
            ctx.blackboard.post_event(self.event, ctx.t, ctx.source);
        }
        self.was_above = above;
        Ok(())
    }
}

/// Parameters of `example.above`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct AboveParams {
    /// Blackboard key (number) to read.
    #[param(key, example = "tool_force")]
    key: String,
    /// The value it must exceed.
    #[param(default = 0.0)]
    value: f64,
}

/// Whether a number on the blackboard is above a value; false while nothing has written it.
#[derive(Debug)]
pub struct Above {
    key: KeyId,
    value: f64,
}

impl Above {
    fn new(p: AboveParams, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> {
        Ok(Above {
            key: ctx.reads("key", &p.key, ValueType::Number)?,
            value: p.value,
        })
    }
}

impl Condition for Above {
    fn check(&mut self, ctx: &mut TickContext<'_>) -> Result<bool, NodeError> {
        Ok(ctx
            .blackboard
            .number(self.key)
            .is_some_and(|v| v > self.value))
    }
}

/// Parameters of `example.stream_peak`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct StreamPeakParams {
    /// The sensor stream to subscribe to, by name.
    #[param(example = "knife_edge_speed")]
    stream: String,
    /// The channel to watch, by name; the stream's first channel when left out.
    #[serde(default)]
    channel: Option<String>,
    /// Blackboard key (number) the peak is written to.
    #[param(key, default = "stream_peak")]
    key: String,
    /// Seconds between updates: the peak is taken over this window.
    #[param(default = 0.05, min = 0.001, max = 10.0)]
    period: f64,
}

/// The largest magnitude of one channel of a sensor stream over each period.
#[derive(Debug)]
pub struct StreamPeak {
    stream: StreamId,
    channel: usize,
    key: KeyId,
    period: f64,
    peak: f64,
}

impl StreamPeak {
    fn new(p: StreamPeakParams, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> {
        let stream = ctx.stream("stream", &p.stream)?;
        let info = &ctx.streams()[stream.0 as usize];
        let channel = match &p.channel {
            None => 0,
            Some(name) => info
                .channels
                .iter()
                .position(|c| c == name)
                .ok_or_else(|| {
                    BuildError::param(
                        "channel",
                        format!(
                            "stream `{}` has no channel `{name}`; its channels are: {}",
                            info.name,
                            info.channels.join(", ")
                        ),
                    )
                })?,
        };
        Ok(StreamPeak {
            stream,
            channel,
            key: ctx.writes("key", &p.key, ValueType::Number)?,
            period: p.period,
            peak: 0.0,
        })
    }
}

impl Monitor for StreamPeak {
    fn period(&self) -> f64 {
        self.period
    }

    fn observe(&mut self, obs: &sous_api::Observation) -> Result<(), NodeError> {
        let block = obs
            .stream(self.stream)
            .ok_or_else(|| NodeError::new("the subscribed stream is missing"))?;
        if block.channels > 0 {
            for frame in block.samples.chunks_exact(block.channels) {
                if let Some(v) = frame.get(self.channel) {
                    self.peak = self.peak.max(v.abs());
                }
            }
        }
        Ok(())
    }

    fn update(&mut self, ctx: &mut MonitorContext<'_>) -> Result<(), NodeError> {
        ctx.blackboard
            .set(self.key, Value::Number(self.peak))
            .map_err(|e| NodeError::new(e.to_string()))?;
        self.peak = 0.0;
        Ok(())
    }
}

sous_plugin_sdk::export_plugin!(ExamplePackage);
