//! `motion.progress`: a watchdog next to a skill that moves an arm, such as the slicing DMP.
//!
//! It commands nothing. It runs, and fails with a message for people, when the tool has not advanced
//! `distance` along `direction` within a `window` of seconds ("it is not cutting"), or when the force on
//! the tool has risen more than `max_force` above its level at the start ("it would have to push harder
//! than allowed"). Run next to the skill in a race, `Parallel(Race, [Skill("slice_dmp", …),
//! Skill("progress", …)])`, it turns a stall or an overload into a failure the tree can recover from,
//! and whose reason the run reports.

use crate::common::{arm_state, finite_vector, mm, positive};
use nalgebra::Vector3;
use serde::Deserialize;
use sous_api::{BuildContext, BuildError, NodeError, Skill, Status, TickContext};
use sous_derive::NodeParams;

/// The registered name.
pub const NAME: &str = "motion.progress";
/// The one-line summary.
pub const SUMMARY: &str = "Watch an arm that another skill moves: fail when its tool stops advancing along a direction, or when its force rises past a limit.";

/// The parameters of `motion.progress`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The arm watched.
    #[param(arm, default = "knife")]
    pub arm: String,
    /// Direction the tool should advance along, world frame (normalised).
    #[param(default = (0.0, 0.0, -1.0))]
    pub direction: (f64, f64, f64),
    /// Least advance (m) in every window.
    #[param(default = 0.002, min = 1e-5)]
    pub distance: f64,
    /// Length of a window (s).
    #[param(default = 6.0, min = 0.01)]
    pub window: f64,
    /// Largest rise of the force's magnitude above its level at the start (N).
    #[param(default = 35.0, min = 0.1)]
    pub max_force: f64,
    /// What the watched skill does, for the messages (`cutting`, `chopping`).
    #[param(default = "cutting")]
    pub doing: String,
}

/// The watchdog.
#[derive(Debug)]
pub struct Progress {
    arm: usize,
    arm_name: String,
    direction: Vector3<f64>,
    distance: f64,
    window: f64,
    max_force: f64,
    doing: String,
    baseline: Vector3<f64>,
    window_start: (f64, f64),
}

impl Skill for Progress {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        let state = arm_state(ctx.obs, self.arm)?;
        self.baseline = state.wrench.force;
        self.window_start = (ctx.t, state.pose.translation.vector.dot(&self.direction));
        Ok(())
    }

    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        let state = arm_state(ctx.obs, self.arm)?;
        let rise = (state.wrench.force - self.baseline).norm();
        if rise > self.max_force {
            return Err(NodeError::new(format!(
                "the {} arm's force rose {rise:.1} N while {}, past the {:.0} N allowed: the food resists more than this knife can safely push",
                self.arm_name, self.doing, self.max_force
            )));
        }
        let (t0, s0) = self.window_start;
        if ctx.t - t0 >= self.window - 1e-9 {
            let s = state.pose.translation.vector.dot(&self.direction);
            let advance = s - s0;
            if advance < self.distance {
                return Err(NodeError::new(format!(
                    "the {} arm advanced only {} in {:.1} s of {}: the food does not give",
                    self.arm_name,
                    mm(advance.max(0.0)),
                    self.window,
                    self.doing
                )));
            }
            self.window_start = (ctx.t, s);
        }
        Ok(Status::Running)
    }
}

/// Builds the watchdog from its parameters.
pub fn build(p: Params, ctx: &mut BuildContext<'_>) -> Result<Progress, BuildError> {
    let arm = ctx.arm("arm", &p.arm)?;
    let d = finite_vector("direction", p.direction)?;
    let n = d.norm();
    if n <= 1e-9 {
        return Err(BuildError::param(
            "direction",
            "`direction` must be a non-zero vector",
        ));
    }
    Ok(Progress {
        arm,
        arm_name: p.arm.clone(),
        direction: d / n,
        distance: positive("distance", p.distance, "m")?,
        window: positive("window", p.window, "s")?,
        max_force: positive("max_force", p.max_force, "N")?,
        doing: p.doing,
        baseline: Vector3::zeros(),
        window_start: (0.0, 0.0),
    })
}
