//! A deliberately faulty sous plugin, for reliability tests.
//!
//! `faulty.panic_after` moves its arm down and panics on its `ticks`-th tick. sous must catch the
//! panic at the ABI boundary, fail the node, hold the arm still and keep running the tree.

use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, Literal, NodeError, ParamSpec, ParamType, Skill, Status, TickContext,
};
use sous_plugin_sdk::{PluginNode, export_plugin};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Config {
    arm: String,
    ticks: u32,
}

/// Moves its arm down, then panics.
#[derive(Debug)]
pub struct PanicAfter {
    arm: [usize; 1],
    ticks: u32,
    count: u32,
}

impl PluginNode for PanicAfter {
    const NAME: &'static str = "faulty.panic_after";
    const SUMMARY: &'static str = "Moves its arm down and panics on a given tick.";

    fn params() -> Vec<ParamSpec> {
        vec![
            ParamSpec::required("arm", ParamType::Arm, "The arm to move."),
            ParamSpec::optional(
                "ticks",
                ParamType::Integer {
                    min: Some(1),
                    max: None,
                },
                Literal::Integer(10),
                "Tick that panics.",
            ),
        ]
    }

    fn build(config: &str, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> {
        let c: Config = ron::from_str(config).map_err(|e| BuildError::new(e.to_string()))?;
        Ok(PanicAfter {
            arm: [ctx.arm("arm", &c.arm)?],
            ticks: c.ticks,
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

export_plugin!(name: "sous.faulty", version: env!("CARGO_PKG_VERSION"), skills: [PanicAfter], conditions: [], monitors: []);
