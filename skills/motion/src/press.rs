//! `motion.press`: press the tool into what it touches with a growing force until it gives way.
//!
//! The skill re-embeds a knife that slipped or stalled on a food's skin: the force along `direction`
//! grows at `rate` up to `force`, as the lead of the impedance target ahead of the tool (so the force
//! is bounded by construction, well under the safety limit). It succeeds once the tool has advanced
//! `advance` along the direction (the skin broke and the blade sank in) and fails, with the force it
//! reached, when the full force has been held for `dwell` seconds without that: the food cannot be cut
//! with this knife, and the tree should stop rather than push harder.

use crate::common::{
    arm_state, check_stiffness, command, finite_vector, mm, positive, set_command, translated,
};
use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;
use sous_api::{BuildContext, BuildError, NodeError, Skill, Status, TickContext};
use sous_derive::NodeParams;

/// The registered name.
pub const NAME: &str = "motion.press";
/// The one-line summary.
pub const SUMMARY: &str = "Press along a direction with a force that grows to a limit; succeed when the tool sinks in, fail when it does not give.";

/// The parameters of `motion.press`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The arm that presses.
    #[param(arm, default = "knife")]
    pub arm: String,
    /// Direction of the push, world frame (normalised).
    #[param(default = (0.0, 0.0, -1.0))]
    pub direction: (f64, f64, f64),
    /// Largest pushing force (N); keep it below the robot's safety limit.
    #[param(default = 30.0, min = 0.1)]
    pub force: f64,
    /// How fast the force grows (N/s).
    #[param(default = 20.0, min = 0.1)]
    pub rate: f64,
    /// Travel along the direction (m) at which the tool has sunk in.
    #[param(default = 0.005, min = 1e-4)]
    pub advance: f64,
    /// How long the full force is held (s) before the skill gives up.
    #[param(default = 1.0, min = 0.0)]
    pub dwell: f64,
    /// Translational stiffness along world x, y, z (N/m); stiff across the push keeps the tool in
    /// place.
    #[param(default = (2000.0, 2000.0, 600.0))]
    pub stiffness: (f64, f64, f64),
}

/// The skill.
#[derive(Debug)]
pub struct Press {
    arms: [usize; 1],
    arm_name: String,
    direction: Vector3<f64>,
    force: f64,
    rate: f64,
    advance: f64,
    dwell: f64,
    stiffness: [f64; 3],
    start: Isometry3<f64>,
    t0: f64,
}

impl Press {
    /// Stiffness along the push direction (N/m).
    fn k_along(&self) -> f64 {
        let d = self.direction;
        d.x * d.x * self.stiffness[0]
            + d.y * d.y * self.stiffness[1]
            + d.z * d.z * self.stiffness[2]
    }
}

impl Skill for Press {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        self.start = arm_state(ctx.obs, self.arms[0])?.pose;
        self.t0 = ctx.t;
        Ok(())
    }

    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        let arm = self.arms[0];
        let measured = arm_state(ctx.obs, arm)?.pose.translation.vector;
        let travel = (measured - self.start.translation.vector).dot(&self.direction);
        let t = ctx.t - self.t0;
        if travel >= self.advance {
            // Sunk in: hold there, without the extra push, for the next skill.
            let here = translated(&self.start, measured - self.start.translation.vector);
            set_command(ctx, arm, command(here, self.stiffness))?;
            return Ok(Status::Success);
        }
        let ramp = self.force / self.rate;
        if t >= ramp + self.dwell {
            return Err(NodeError::new(format!(
                "the {} pressed with {:.0} N for {:.1} s and sank only {}: the food does not give, it cannot be cut with this knife",
                self.arm_name,
                self.force,
                self.dwell,
                mm(travel.max(0.0))
            )));
        }
        let f = (self.rate * t).min(self.force);
        // The push is the lead of the target ahead of the tool's start, so it cannot exceed `force`.
        let lead = f / self.k_along();
        let target = translated(&self.start, self.direction * lead);
        set_command(ctx, arm, command(target, self.stiffness))?;
        Ok(Status::Running)
    }

    fn arms(&self) -> &[usize] {
        &self.arms
    }
}

/// Builds the skill from its parameters.
pub fn build(p: Params, ctx: &mut BuildContext<'_>) -> Result<Press, BuildError> {
    let arm = ctx.arm("arm", &p.arm)?;
    let d = finite_vector("direction", p.direction)?;
    let n = d.norm();
    if n <= 1e-9 {
        return Err(BuildError::param(
            "direction",
            "`direction` must be a non-zero vector",
        ));
    }
    if !(p.dwell.is_finite() && p.dwell >= 0.0) {
        return Err(BuildError::param(
            "dwell",
            "`dwell` must be a number of seconds ≥ 0",
        ));
    }
    Ok(Press {
        arms: [arm],
        arm_name: p.arm.clone(),
        direction: d / n,
        force: positive("force", p.force, "N")?,
        rate: positive("rate", p.rate, "N/s")?,
        advance: positive("advance", p.advance, "m")?,
        dwell: p.dwell,
        stiffness: check_stiffness(p.stiffness)?,
        start: Isometry3::identity(),
        t0: 0.0,
    })
}
