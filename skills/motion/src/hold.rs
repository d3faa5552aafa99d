//! `motion.hold`: hold the tool still where it is, for a time or until the tree moves on.

use crate::common::{DEFAULT_STIFFNESS, arm_state, check_stiffness, command, set_command};
use nalgebra::Isometry3;
use serde::Deserialize;
use sous_api::{BuildContext, BuildError, NodeError, Skill, Status, TickContext};
use sous_derive::NodeParams;

/// The registered name.
pub const NAME: &str = "motion.hold";
/// The one-line summary.
pub const SUMMARY: &str = "Hold the tool still at the pose measured when the skill starts.";

/// The parameters of `motion.hold`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The arm to hold.
    #[param(arm, default = "knife")]
    pub arm: String,
    /// How long to hold (s); without it the skill runs until the tree stops it.
    #[param(min = 0.0)]
    #[serde(default)]
    pub duration: Option<f64>,
    /// Translational impedance stiffness along world x, y, z (N/m).
    #[param(default = [DEFAULT_STIFFNESS; 3])]
    pub stiffness: (f64, f64, f64),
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

/// Builds the skill from its parameters.
pub fn build(p: Params, ctx: &mut BuildContext<'_>) -> Result<Hold, BuildError> {
    let arm = ctx.arm("arm", &p.arm)?;
    if let Some(d) = p.duration
        && !(d.is_finite() && d >= 0.0)
    {
        return Err(BuildError::param(
            "duration",
            "`duration` must be a number of seconds ≥ 0",
        ));
    }
    Ok(Hold {
        arms: [arm],
        duration: p.duration,
        stiffness: check_stiffness(p.stiffness)?,
        pose: Isometry3::identity(),
        t0: 0.0,
    })
}
