//! `motion.hold`: hold the tool still where it is, for a time or until the tree moves on.

use crate::common::{
    arm_param, arm_state, check_stiffness, command, parse, set_command, stiffness_param,
};
use nalgebra::Isometry3;
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, Factory, NodeError, NodeKind, NodeSpec, ParamSpec, ParamType, Skill,
    Status, TickContext,
};

/// The spec.
pub fn spec() -> NodeSpec {
    NodeSpec {
        name: "motion.hold".into(),
        kind: NodeKind::Skill,
        summary: "Hold the tool still at the pose measured when the skill starts.".into(),
        params: vec![
            arm_param("knife", "The arm to hold."),
            ParamSpec::omittable(
                "duration",
                ParamType::non_negative(),
                "How long to hold (s); without it the skill runs until the tree stops it.",
            ),
            stiffness_param(),
        ],
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    arm: String,
    #[serde(default)]
    duration: Option<f64>,
    stiffness: (f64, f64, f64),
}

/// The skill.
#[derive(Debug)]
pub struct Hold {
    arms: [usize; 1],
    duration: Option<f64>,
    stiffness: [f64; 3],
    pose: Isometry3<f64>,
    t0: f64,
}

impl Skill for Hold {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        self.pose = arm_state(ctx.obs, self.arms[0])?.pose;
        self.t0 = ctx.t;
        Ok(())
    }

    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        set_command(ctx, self.arms[0], command(self.pose, self.stiffness))?;
        match self.duration {
            Some(d) if ctx.t - self.t0 >= d - 1e-9 => Ok(Status::Success),
            _ => Ok(Status::Running),
        }
    }

    fn arms(&self) -> &[usize] {
        &self.arms
    }
}

fn build(config: &str, ctx: &mut BuildContext<'_>) -> Result<Box<dyn Skill>, BuildError> {
    let p: Params = parse("hold", config)?;
    let arm = ctx.arm("arm", &p.arm)?;
    if let Some(d) = p.duration
        && !(d.is_finite() && d >= 0.0)
    {
        return Err(BuildError::param(
            "duration",
            "`duration` must be a number of seconds ≥ 0",
        ));
    }
    Ok(Box::new(Hold {
        arms: [arm],
        duration: p.duration,
        stiffness: check_stiffness(p.stiffness)?,
        pose: Isometry3::identity(),
        t0: 0.0,
    }))
}

/// The factory.
pub fn factory() -> (NodeSpec, Factory) {
    (spec(), Factory::Skill(Box::new(build)))
}
