//! An example sous plugin, built as a `cdylib`.
//!
//! It shows what a plugin author writes: ordinary `impl Skill` and `impl Monitor` code, a
//! [`PluginNode`] impl per node kind declaring its name, summary and parameters, and one
//! `export_plugin!` line. Load it with `sous run TREE --plugin target/debug/libsous_plugin_example.so`.
//!
//! - `example.wiggle` (skill): moves an arm's tool side to side along y, `cycles` times with the given
//!   amplitude and period, then returns to where it started and succeeds.
//! - `example.force_peak` (monitor): posts an event when the force on an arm's tool rises above a
//!   threshold (once per crossing).

use serde::Deserialize;
use sous_api::nalgebra::Vector3;
use sous_api::{
    ArmCommand, BuildContext, BuildError, Literal, Monitor, MonitorContext, NodeError, ParamSpec,
    ParamType, Skill, Status, TickContext,
};
use sous_plugin_sdk::{PluginNode, export_plugin};

fn parse<T: for<'de> Deserialize<'de>>(config: &str) -> Result<T, BuildError> {
    ron::from_str(config).map_err(|e| BuildError::new(format!("bad parameters: {e}")))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WiggleConfig {
    arm: String,
    amplitude: f64,
    period: f64,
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

impl PluginNode for Wiggle {
    const NAME: &'static str = "example.wiggle";
    const SUMMARY: &'static str =
        "Moves an arm's tool side to side along y, then back to its start.";

    fn params() -> Vec<ParamSpec> {
        vec![
            ParamSpec::required("arm", ParamType::Arm, "The arm to move."),
            ParamSpec::optional(
                "amplitude",
                ParamType::range(0.0, 0.05),
                Literal::Number(0.01),
                "Half the stroke (m).",
            ),
            ParamSpec::optional(
                "period",
                ParamType::range(0.05, 10.0),
                Literal::Number(0.5),
                "Seconds per stroke.",
            ),
            ParamSpec::optional(
                "cycles",
                ParamType::Integer {
                    min: Some(1),
                    max: Some(100),
                },
                Literal::Integer(2),
                "Strokes.",
            ),
        ]
    }

    fn build(config: &str, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> {
        let c: WiggleConfig = parse(config)?;
        let arm = ctx.arm("arm", &c.arm)?;
        Ok(Wiggle {
            arm: [arm],
            amplitude: c.amplitude,
            period: c.period,
            cycles: c.cycles,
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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ForcePeakConfig {
    arm: String,
    above: f64,
    event: String,
}

/// Posts an event each time an arm's tool force rises above a threshold.
#[derive(Debug)]
pub struct ForcePeak {
    arm: usize,
    above: f64,
    event: String,
    was_above: bool,
    kind: Option<sous_api::EventKind>,
}

impl PluginNode for ForcePeak {
    const NAME: &'static str = "example.force_peak";
    const SUMMARY: &'static str =
        "Posts an event each time the force on an arm's tool rises above a threshold.";

    fn params() -> Vec<ParamSpec> {
        vec![
            ParamSpec::required("arm", ParamType::Arm, "The arm to watch."),
            ParamSpec::required("above", ParamType::non_negative(), "Force threshold (N)."),
            ParamSpec::optional(
                "event",
                ParamType::Event,
                Literal::Text("force_peak".into()),
                "The event posted.",
            ),
        ]
    }

    fn build(config: &str, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> {
        let c: ForcePeakConfig = parse(config)?;
        let arm = ctx.arm("arm", &c.arm)?;
        Ok(ForcePeak {
            arm,
            above: c.above,
            event: c.event,
            was_above: false,
            kind: None,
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
        let above = arm.wrench.force.norm() > self.above;
        if above && !self.was_above {
            let kind = *self
                .kind
                .get_or_insert_with(|| ctx.blackboard.event_kind(&self.event));
            ctx.blackboard.post_event(kind, ctx.t, ctx.source);
        }
        self.was_above = above;
        Ok(())
    }
}

export_plugin!(
    name: "sous.example",
    version: env!("CARGO_PKG_VERSION"),
    skills: [Wiggle],
    conditions: [],
    monitors: [ForcePeak],
);
