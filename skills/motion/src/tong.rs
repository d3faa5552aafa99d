//! `motion.tong_hold`: the tong arm holds the food down on the board for as long as the tree runs it.
//!
//! Phases: a minimum-jerk move to a point above the food; a constant-speed descent until the tongs feel
//! the food (a rise of the vertical force over the one measured before the descent) or fail after
//! `max_travel`; then the tongs close (when `squeeze` is positive) and press down with a feed-forward
//! force that ramps up to `force`, and keep pressing. Once pressing at full force the skill writes
//! `true` to the blackboard key `held_key`, so the knife's sequence can wait for it. The skill never
//! succeeds by itself: it runs next to the cutting sequence (`Parallel(Race, …)`) and is halted when
//! the cutting ends; halted, the tong arm holds still where it is.

use crate::common::{
    arm_state, command, finite_vector, min_jerk, min_jerk_duration, mm, positive, translated,
};
use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, GripperCommand, KeyId, NodeError, Skill, Status, TickContext, Value,
    ValueType,
};
use sous_derive::NodeParams;

/// How long the pressing force takes to build up (s).
const PRESS_RAMP: f64 = 0.3;
/// Contact threshold on the rise of the vertical force during the descent (N).
const CONTACT_FORCE: f64 = 2.0;
/// Longest wait (s) after the approach profile for the tongs to arrive above the food.
const APPROACH_SETTLE: f64 = 2.0;

/// The registered name.
pub const NAME: &str = "motion.tong_hold";
/// The one-line summary.
pub const SUMMARY: &str = "Move the tongs above the food, down until they touch it, then close and press it onto the board until halted.";

/// The parameters of `motion.tong_hold`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The arm holding the tongs.
    #[param(arm, default = "tong")]
    pub arm: String,
    /// Point above the food where the descent starts, world frame (m).
    #[param(example = (0.5, 0.3, 0.2))]
    pub above: (f64, f64, f64),
    /// Downward pressing force once on the food (N).
    #[param(default = 8.0, min = 0.0, max = 40.0)]
    pub force: f64,
    /// Gripping force of the tongs' jaws (N); 0 presses without closing them.
    #[param(default = 10.0, min = 0.0)]
    pub squeeze: f64,
    /// Peak speed of the move above the food (m/s).
    #[param(default = 0.1, min = 1e-3, max = 0.25)]
    pub speed: f64,
    /// Speed of the descent onto the food (m/s).
    #[param(default = 0.02, min = 1e-3, max = 0.1)]
    pub descent_speed: f64,
    /// Descent (m) after which the skill fails without touching the food.
    #[param(default = 0.12, min = 1e-3, max = 1.0)]
    pub max_travel: f64,
    /// Blackboard key set to true once the tongs press the food at full force.
    #[param(key, default = "food_held")]
    pub held_key: String,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Approach {
        from: Isometry3<f64>,
        t0: f64,
        duration: f64,
    },
    Descend {
        from: Isometry3<f64>,
        t0: f64,
        baseline: f64,
    },
    Press {
        at: Isometry3<f64>,
        t0: f64,
    },
}

/// The skill.
#[derive(Debug)]
pub struct TongHold {
    arms: [usize; 1],
    above: Vector3<f64>,
    force: f64,
    squeeze: f64,
    speed: f64,
    descent_speed: f64,
    max_travel: f64,
    held: KeyId,
    phase: Phase,
}

impl TongHold {
    fn gripper(&self, closed: bool) -> Option<GripperCommand> {
        (self.squeeze > 0.0 && closed).then_some(GripperCommand {
            width: 0.0,
            force: self.squeeze,
        })
    }
}

impl Skill for TongHold {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        let pose = arm_state(ctx.obs, self.arms[0])?.pose;
        let distance = (self.above - pose.translation.vector).norm();
        self.phase = Phase::Approach {
            from: pose,
            t0: ctx.t,
            duration: min_jerk_duration(distance, self.speed, 0.2),
        };
        ctx.blackboard
            .set(self.held, Value::Bool(false))
            .map_err(|e| NodeError::new(e.to_string()))?;
        Ok(())
    }

    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        let arm = self.arms[0];
        let state = arm_state(ctx.obs, arm)?;
        let (pose, fz) = (state.pose, state.wrench.force.z);
        let t = ctx.t;
        let mut cmd = match self.phase {
            Phase::Approach { from, t0, duration } => {
                let s = min_jerk((t - t0) / duration);
                let target = translated(&from, (self.above - from.translation.vector) * s);
                let miss = (pose.translation.vector - self.above).norm();
                if t - t0 >= duration && miss < 0.003 {
                    self.phase = Phase::Descend {
                        from: target,
                        t0: t,
                        baseline: fz,
                    };
                } else if t - t0 >= duration + APPROACH_SETTLE {
                    return Err(NodeError::new(format!(
                        "the tongs stopped {} short of ({:.3}, {:.3}, {:.3}) above the food: something is in the way (is the food taller than that?)",
                        mm(miss),
                        self.above.x,
                        self.above.y,
                        self.above.z
                    )));
                }
                command(
                    target,
                    [sous_api::motion::DEFAULT_TRANSLATIONAL_STIFFNESS; 3],
                )
            }
            Phase::Descend { from, t0, baseline } => {
                let travel = self.descent_speed * (t - t0);
                if fz - baseline > CONTACT_FORCE {
                    self.phase = Phase::Press { at: pose, t0: t };
                    command(pose, [sous_api::motion::DEFAULT_TRANSLATIONAL_STIFFNESS; 3])
                } else if travel >= self.max_travel {
                    return Err(NodeError::new(format!(
                        "the tongs found no food within {} below ({:.3}, {:.3}, {:.3})",
                        mm(self.max_travel),
                        self.above.x,
                        self.above.y,
                        self.above.z
                    )));
                } else {
                    let target = translated(&from, Vector3::new(0.0, 0.0, -travel));
                    command(
                        target,
                        [sous_api::motion::DEFAULT_TRANSLATIONAL_STIFFNESS; 3],
                    )
                }
            }
            Phase::Press { at, t0 } => {
                let ramp = ((t - t0) / PRESS_RAMP).min(1.0);
                let mut c = command(at, [sous_api::motion::DEFAULT_TRANSLATIONAL_STIFFNESS; 3]);
                c.feedforward.force = Vector3::new(0.0, 0.0, -self.force * min_jerk(ramp));
                c.gripper = self.gripper(true);
                if ramp >= 1.0 && ctx.blackboard.get(self.held) != Some(&Value::Bool(true)) {
                    ctx.blackboard
                        .set(self.held, Value::Bool(true))
                        .map_err(|e| NodeError::new(e.to_string()))?;
                }
                c
            }
        };
        if cmd.gripper.is_none() && !matches!(self.phase, Phase::Press { .. }) {
            // Open while moving above and onto the food.
            cmd.gripper = (self.squeeze > 0.0).then_some(GripperCommand {
                width: 0.08,
                force: 0.0,
            });
        }
        ctx.commands.set(arm, cmd)?;
        Ok(Status::Running)
    }

    fn halt(&mut self, ctx: &mut TickContext<'_>) {
        // Released, nothing holds the food any more; the key says so.
        let _ = ctx.blackboard.set(self.held, Value::Bool(false));
    }

    fn arms(&self) -> &[usize] {
        &self.arms
    }
}

/// Builds the skill from its parameters.
pub fn build(p: Params, ctx: &mut BuildContext<'_>) -> Result<TongHold, BuildError> {
    let arm = ctx.arm("arm", &p.arm)?;
    let held = ctx.writes("held_key", &p.held_key, ValueType::Bool)?;
    if !(p.force.is_finite() && p.force >= 0.0) {
        return Err(BuildError::param(
            "force",
            "`force` must be a number of newtons ≥ 0",
        ));
    }
    if !(p.squeeze.is_finite() && p.squeeze >= 0.0) {
        return Err(BuildError::param(
            "squeeze",
            "`squeeze` must be a number of newtons ≥ 0",
        ));
    }
    Ok(TongHold {
        arms: [arm],
        above: finite_vector("above", p.above)?,
        force: p.force,
        squeeze: p.squeeze,
        speed: positive("speed", p.speed, "m/s")?,
        descent_speed: positive("descent_speed", p.descent_speed, "m/s")?,
        max_travel: positive("max_travel", p.max_travel, "m")?,
        held,
        phase: Phase::Approach {
            from: Isometry3::identity(),
            t0: 0.0,
            duration: 1.0,
        },
    })
}
