//! `motion.move_until_contact`: move along a direction at constant speed until the tool feels contact.
//!
//! The termination follows frankapy's contact skills: per-axis thresholds on the measured force, taken
//! relative to the wrench measured when the skill starts (so the estimate's bias and the payload error
//! cancel), and, where the backend reports them ([`sous_api::Capabilities::contact_flags`]), the robot's
//! own Cartesian contact flags on the watched axes. The target speeds up over a short ramp (no velocity
//! step) and then moves at constant speed; once the target has travelled `max_travel` without contact
//! the skill fails. On contact it succeeds and holds the tool where it was measured, so it does not
//! keep pushing while the next skill starts.
//!
//! The baseline is taken again once the target moves at constant speed (before any contact), so the
//! joint-friction residual that a moving arm adds to its wrench estimate cancels too, and from then on
//! it follows the estimate's slow drift for as long as nothing touches the tool. What `store`
//! keeps (with `store_at: "onset"`, the default) is the pose where the force began to rise, not where
//! it crossed the threshold: against a soft food the tool sinks in millimetres before the threshold is
//! reached, and the onset is where the food's surface is. The onset is found by fitting a line to the
//! opposing force against the travel since the force left its noise band (a tenth of the threshold,
//! at least 0.3 N) and taking where that line is zero; with too few samples on the ramp (a stiff
//! surface) it is the last pose inside the noise band.
//!
//! A `floor_key` names a stored pose (the board, found by an earlier contact): the skill fails as soon
//! as the tool comes within `floor_margin` of that height, a virtual wall in the manner of
//! franka-interface's termination handlers. A descent onto the food that reaches the board instead
//! fails there, and the tree takes its recovery branch.

use crate::common::{
    DEFAULT_STIFFNESS, arm_state, check_stiffness, command, mm, positive, set_command, translated,
};
use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, KeyId, NodeError, Skill, Status, TickContext, Value, ValueType,
};
use sous_derive::NodeParams;

/// The registered name.
pub const NAME: &str = "motion.move_until_contact";
/// The one-line summary.
pub const SUMMARY: &str = "Move along a direction at constant speed until a force threshold (or the robot's contact flag) says contact; fail after a maximum travel.";

/// Largest acceleration of the target while it speeds up (m/s²).
const RAMP_ACCEL: f64 = 0.5;
/// Time at constant speed (s) after which the baseline is taken again.
const REBASE_AFTER: f64 = 0.1;
/// Time constant (s) with which the baseline follows the slow drift of the estimate while nothing
/// touches the tool.
const BASELINE_TAU: f64 = 0.5;
/// Smallest force change (N) that counts as the onset of a contact.
const MIN_ONSET: f64 = 0.3;

/// The parameters of `motion.move_until_contact`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The arm to move.
    #[param(arm, default = "knife")]
    pub arm: String,
    /// Direction of motion, world frame (normalised; (0, 0, -1) is down).
    #[param(example = (0.0, 0.0, -1.0))]
    pub direction: (f64, f64, f64),
    /// Speed of the target (m/s).
    #[param(default = 0.02, min = 1e-4, max = 0.25)]
    pub speed: f64,
    /// Contact thresholds on the change of the measured force along world x, y, z since the start
    /// (N); 0 leaves an axis unwatched.
    #[param(default = (5.0, 5.0, 5.0))]
    pub thresholds: (f64, f64, f64),
    /// Travel of the target (m) after which the skill fails without contact.
    #[param(default = 0.1, min = 1e-4, max = 2.0)]
    pub max_travel: f64,
    /// Also stop on the robot's own contact flags of the watched axes, on backends that report them.
    #[param(default = true)]
    pub contact_flags: bool,
    /// Blackboard key where the pose at contact is stored (for `move_to`'s `from_key` and
    /// `floor_key`).
    #[param(key)]
    #[serde(default)]
    pub store: Option<String>,
    /// Which pose `store` keeps: where the force began to rise (a soft surface's true place) or where
    /// the contact was detected (a hard one's).
    #[param(choice("onset", "contact"), default = "onset")]
    pub store_at: String,
    /// Blackboard key of a stored pose whose height the tool must not reach (the board): the skill
    /// fails there.
    #[param(key)]
    #[serde(default)]
    pub floor_key: Option<String>,
    /// Distance (m) above the `floor_key` height at which the skill fails.
    #[param(default = 0.003, min = 0.0)]
    pub floor_margin: f64,
    /// Translational impedance stiffness along world x, y, z (N/m).
    #[param(default = [DEFAULT_STIFFNESS; 3])]
    pub stiffness: (f64, f64, f64),
}

/// The skill.
#[derive(Debug)]
pub struct MoveUntilContact {
    arms: [usize; 1],
    arm_name: String,
    direction: Vector3<f64>,
    speed: f64,
    thresholds: [f64; 3],
    max_travel: f64,
    use_flags: bool,
    store: Option<KeyId>,
    store_onset: bool,
    floor: Option<(KeyId, f64)>,
    stiffness: [f64; 3],
    start: Isometry3<f64>,
    baseline: Vector3<f64>,
    rebased: bool,
    last_sample_t: f64,
    onset: Isometry3<f64>,
    ramp: RampFit,
    t0: f64,
    floor_z: Option<f64>,
}

/// Least-squares line of the opposing force against the travel, over the rise of a contact.
#[derive(Debug, Clone, Copy, Default)]
struct RampFit {
    n: f64,
    s: f64,
    f: f64,
    ss: f64,
    sf: f64,
}

impl RampFit {
    fn add(&mut self, s: f64, f: f64) {
        self.n += 1.0;
        self.s += s;
        self.f += f;
        self.ss += s * s;
        self.sf += s * f;
    }

    /// Travel at which the fitted force is zero, when the ramp has enough samples and rises.
    fn zero_crossing(&self) -> Option<f64> {
        if self.n < 5.0 {
            return None;
        }
        let den = self.n * self.ss - self.s * self.s;
        if den <= 1e-18 {
            return None;
        }
        let slope = (self.n * self.sf - self.s * self.f) / den;
        if !(slope.is_finite() && slope > 0.0) {
            return None;
        }
        let mean_s = self.s / self.n;
        let mean_f = self.f / self.n;
        Some(mean_s - mean_f / slope)
    }
}

impl MoveUntilContact {
    /// Whether a force change is inside the noise band on every watched axis.
    fn quiet(&self, delta: &Vector3<f64>) -> bool {
        (0..3).all(|a| {
            self.thresholds[a] <= 0.0 || delta[a].abs() < (0.1 * self.thresholds[a]).max(MIN_ONSET)
        })
    }

    /// The axis (0, 1, 2) of a contact in this observation, if there is one; keeps the onset pose.
    fn contact(&mut self, ctx: &TickContext<'_>) -> Result<Option<usize>, NodeError> {
        let state = arm_state(ctx.obs, self.arms[0])?;
        let delta = state.wrench.force - self.baseline;
        let quiet = self.quiet(&delta);
        let interval = state.wrench_t - self.last_sample_t;
        let new_sample = interval > 0.0;
        self.last_sample_t = state.wrench_t;
        if quiet {
            self.onset = state.pose;
            self.ramp = RampFit::default();
            if self.rebased && new_sample {
                // Follow the estimate's drift, so that the force of a soft contact is measured from
                // the zero just before it, not from the start of a long move.
                let alpha = (interval / BASELINE_TAU).min(1.0);
                self.baseline += (state.wrench.force - self.baseline) * alpha;
            }
        } else {
            // The force sample is older than the pose: pair it with where the tool was when it was taken.
            let age = (ctx.obs.t - state.wrench_t).max(0.0);
            let speed =
                Vector3::new(state.twist[0], state.twist[1], state.twist[2]).dot(&self.direction);
            let travel = (state.pose.translation.vector - self.start.translation.vector)
                .dot(&self.direction)
                - speed * age;
            self.ramp.add(travel, -self.direction.dot(&delta));
        }
        for axis in 0..3 {
            let thr = self.thresholds[axis];
            if thr <= 0.0 {
                continue;
            }
            if delta[axis].abs() > thr || (self.use_flags && state.contact[axis]) {
                return Ok(Some(axis));
            }
        }
        Ok(None)
    }
}

impl MoveUntilContact {
    /// Where the contact began: the fitted ramp's zero, which lies between the start and the contact
    /// pose (before the last quiet pose, since the force rises from zero inside the noise band); the
    /// last quiet pose when there is no usable fit.
    fn onset_pose(&self, contact: &Isometry3<f64>) -> Isometry3<f64> {
        let along = |p: &Isometry3<f64>| {
            (p.translation.vector - self.start.translation.vector).dot(&self.direction)
        };
        let (quiet, hit) = (along(&self.onset), along(contact));
        match self.ramp.zero_crossing() {
            Some(s0) if s0 >= 0.0 && s0 <= hit + 1e-9 => {
                translated(&self.onset, self.direction * (s0 - quiet))
            }
            _ => self.onset,
        }
    }
}

impl Skill for MoveUntilContact {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        let state = arm_state(ctx.obs, self.arms[0])?;
        self.start = state.pose;
        self.baseline = state.wrench.force;
        self.rebased = false;
        self.last_sample_t = state.wrench_t;
        self.onset = state.pose;
        self.ramp = RampFit::default();
        self.t0 = ctx.t;
        self.floor_z = match self.floor {
            Some((key, margin)) => match ctx.blackboard.get(key) {
                Some(Value::Pose(p)) => Some(p.translation.vector.z + margin),
                _ => {
                    return Err(NodeError::new(format!(
                        "blackboard `{}` holds no pose yet: the floor has not been found",
                        ctx.blackboard.name(key)
                    )));
                }
            },
            None => None,
        };
        Ok(())
    }

    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        let arm = self.arms[0];
        let measured = arm_state(ctx.obs, arm)?.pose;
        if let Some(z) = self.floor_z
            && measured.translation.vector.z <= z
        {
            let key = self
                .floor
                .map(|(k, _)| ctx.blackboard.name(k).to_string())
                .unwrap_or_default();
            return Err(NodeError::new(format!(
                "the {} came down to the height of `{key}` without touching anything before it",
                self.arm_name
            )));
        }
        if self.contact(ctx)?.is_some() {
            if let Some(key) = self.store {
                ctx.blackboard
                    .set(
                        key,
                        Value::Pose(if self.store_onset {
                            self.onset_pose(&measured)
                        } else {
                            measured
                        }),
                    )
                    .map_err(|e| NodeError::new(e.to_string()))?;
            }
            set_command(ctx, arm, command(measured, self.stiffness))?;
            return Ok(Status::Success);
        }
        // Travel of a target that speeds up at RAMP_ACCEL and then moves at constant speed.
        let t = ctx.t - self.t0;
        let ramp = self.speed / RAMP_ACCEL;
        let travel = if t < ramp {
            0.5 * RAMP_ACCEL * t * t
        } else {
            self.speed * (t - 0.5 * ramp)
        };
        if travel >= self.max_travel {
            return Err(NodeError::new(format!(
                "the {} arm found no contact within {} of travel",
                self.arm_name,
                mm(self.max_travel)
            )));
        }
        if !self.rebased && t >= ramp + REBASE_AFTER {
            // The change since the start is the moving joints' friction residual (about 0.5 N), not
            // a contact: a contact this early would already have crossed its threshold or its onset.
            self.rebased = true;
            self.baseline = arm_state(ctx.obs, arm)?.wrench.force;
        }
        let target = translated(&self.start, self.direction * travel);
        set_command(ctx, arm, command(target, self.stiffness))?;
        Ok(Status::Running)
    }

    fn arms(&self) -> &[usize] {
        &self.arms
    }
}

/// Builds the skill from its parameters.
pub fn build(p: Params, ctx: &mut BuildContext<'_>) -> Result<MoveUntilContact, BuildError> {
    let arm = ctx.arm("arm", &p.arm)?;
    let d = Vector3::new(p.direction.0, p.direction.1, p.direction.2);
    let n = d.norm();
    if !(n.is_finite() && n > 1e-9) {
        return Err(BuildError::param(
            "direction",
            "`direction` must be a non-zero vector of finite numbers",
        ));
    }
    let thresholds = [p.thresholds.0, p.thresholds.1, p.thresholds.2];
    if !thresholds.iter().all(|t| t.is_finite() && *t >= 0.0) {
        return Err(BuildError::param(
            "thresholds",
            "every threshold must be a number of newtons ≥ 0",
        ));
    }
    if thresholds.iter().all(|t| *t == 0.0) {
        return Err(BuildError::param(
            "thresholds",
            "at least one axis needs a threshold above 0, or nothing can stop the move",
        ));
    }
    let store = match &p.store {
        Some(k) => Some(ctx.writes("store", k, ValueType::Pose)?),
        None => None,
    };
    let floor = match &p.floor_key {
        Some(k) => Some((ctx.reads("floor_key", k, ValueType::Pose)?, p.floor_margin)),
        None => None,
    };
    Ok(MoveUntilContact {
        arms: [arm],
        arm_name: p.arm.clone(),
        direction: d / n,
        speed: positive("speed", p.speed, "m/s")?,
        thresholds,
        max_travel: positive("max_travel", p.max_travel, "m")?,
        use_flags: p.contact_flags && ctx.backend().capabilities.contact_flags,
        store,
        store_onset: p.store_at != "contact",
        floor,
        stiffness: check_stiffness(p.stiffness)?,
        start: Isometry3::identity(),
        baseline: Vector3::zeros(),
        rebased: false,
        last_sample_t: f64::NEG_INFINITY,
        onset: Isometry3::identity(),
        ramp: RampFit::default(),
        t0: 0.0,
        floor_z: None,
    })
}
