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
//! reached, and the onset is where the food's surface is. The onset is the knee of a hinge (flat,
//! then rising linearly) fitted to the opposing force against the travel over the last seconds of the
//! move; without a usable fit it is the last pose inside the noise band (a tenth of the threshold, at
//! least 0.3 N). Fitting where the force left that band instead put a soft food's surface a
//! millimetre or two inside it: the baseline follows the first tenths of a newton of a slow rise.
//!
//! A `floor_key` names a stored pose (the board, found by an earlier contact): the skill fails as soon
//! as the tool comes within `floor_margin` of that height, a virtual wall in the manner of
//! franka-interface's termination handlers. A descent onto the food that reaches the board instead
//! fails there, and the tree takes its recovery branch.
//!
//! Some foods are too soft for any threshold above the estimate's noise: a knife's edge enters tofu
//! at a few tenths of a newton and goes on cutting at that force. With `soft_rise` above 0, a move
//! that reaches its floor (or its travel limit) looks back over its force trace: a level shift of
//! the opposing force of at least `soft_rise` newtons, sustained from where it began to the end of
//! the move and far outside the noise (its mean over many samples, against the few hundred
//! millinewtons of a single sample's noise), says that the tool entered something on the way. The
//! skill then succeeds with the shift's start as the onset instead of failing. The shift is measured
//! against the force just before it, not the start of the move, so the slow pose-dependent drift of
//! a long descent does not count.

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
/// Force samples before a level shift that give the level it is measured from: 0.3 s at 100 Hz,
/// long against the noise, short against the drift of a descent.
const SHIFT_BEFORE: usize = 30;
/// Fewest force samples after a level shift's start (0.2 s at 100 Hz).
const SHIFT_AFTER: usize = 20;
/// Samples at the end of the move over which a level shift must still hold.
const SHIFT_TAIL: usize = 20;
/// How many standard errors a level shift must lie above the level before it: far beyond what the
/// few hundred comparisons of a trace find in noise alone.
const SHIFT_Z: f64 = 8.0;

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
    /// A sustained rise of the opposing force (N) that, found in the force trace when the move
    /// reaches its floor or travel limit, counts as contact after all: the tool entered a food too
    /// soft to reach the thresholds. 0 turns it off.
    #[param(default = 0.0, min = 0.0, max = 10.0)]
    pub soft_rise: f64,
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
    soft_rise: f64,
    start: Isometry3<f64>,
    baseline: Vector3<f64>,
    rebased: bool,
    last_sample_t: f64,
    onset: Isometry3<f64>,
    trace: ForceTrace,
    t0: f64,
    floor_z: Option<f64>,
}

/// Force samples the trace keeps: 4 s at the Panda's 100 Hz wrench estimate, more than a soft
/// food's force takes to climb to a contact threshold at the slow speeds of a search.
const TRACE: usize = 400;
/// Fewest samples on each side of an onset for the fit to place it.
const MIN_SIDE: usize = 3;

/// The opposing force against the travel, one entry per force sample since the move reached constant
/// speed (the newest [`TRACE`]), for finding where a contact began.
#[derive(Debug, Clone)]
struct ForceTrace {
    travel: [f64; TRACE],
    force: [f64; TRACE],
    len: usize,
    head: usize,
}

impl ForceTrace {
    fn new() -> Self {
        ForceTrace {
            travel: [0.0; TRACE],
            force: [0.0; TRACE],
            len: 0,
            head: 0,
        }
    }

    fn clear(&mut self) {
        self.len = 0;
        self.head = 0;
    }

    fn push(&mut self, travel: f64, force: f64) {
        self.travel[self.head] = travel;
        self.force[self.head] = force;
        self.head = (self.head + 1) % TRACE;
        self.len = (self.len + 1).min(TRACE);
    }

    /// The `k`-th oldest entry.
    fn at(&self, k: usize) -> (f64, f64) {
        let i = (self.head + TRACE - self.len + k) % TRACE;
        (self.travel[i], self.force[i])
    }

    /// The travel where the contact began: the knee of the hinge `f = b + k·max(0, s − s₀)` fitted
    /// to the whole trace by least squares, `s₀` tried at every sample. Flat before, rising after:
    /// the baseline comes from all the samples before the knee and the slope from all those after,
    /// so neither the noise nor where the force happened to leave the noise band biases it.
    fn onset(&self) -> Option<f64> {
        let n = self.len;
        if n < 2 * MIN_SIDE {
            return None;
        }
        let (mut sum_y, mut sum_yy) = (0.0, 0.0);
        for k in 0..n {
            let (_, y) = self.at(k);
            sum_y += y;
            sum_yy += y * y;
        }
        let nf = n as f64;
        let mut best: Option<(f64, f64)> = None;
        for j in MIN_SIDE..n - MIN_SIDE {
            let (s0, _) = self.at(j);
            let (mut sh, mut shh, mut syh) = (0.0, 0.0, 0.0);
            for k in j + 1..n {
                let (s, y) = self.at(k);
                let h = (s - s0).max(0.0);
                sh += h;
                shh += h * h;
                syh += y * h;
            }
            let den = nf * shh - sh * sh;
            if den <= 1e-18 {
                continue;
            }
            let slope = (nf * syh - sh * sum_y) / den;
            if !(slope.is_finite() && slope > 0.0) {
                continue;
            }
            let base = (sum_y - slope * sh) / nf;
            let sse = sum_yy - base * sum_y - slope * syh;
            if best.is_none_or(|(e, _)| sse < e) {
                best = Some((sse, s0));
            }
        }
        best.map(|(_, s0)| s0)
    }

    /// The largest sustained level shift in the trace: the travel where it starts and its size (N),
    /// if one lies at least [`SHIFT_Z`] standard errors above the level of the [`SHIFT_BEFORE`]
    /// samples before it and still holds, by at least `min`, over the last [`SHIFT_TAIL`] samples.
    fn level_shift(&self, min: f64) -> Option<(f64, f64)> {
        let n = self.len;
        if n < SHIFT_BEFORE + SHIFT_AFTER {
            return None;
        }
        // Prefix sums of the force and its square: every window's mean and variance in O(1).
        let mut sum = vec![0.0; n + 1];
        let mut sq = vec![0.0; n + 1];
        for k in 0..n {
            let (_, y) = self.at(k);
            sum[k + 1] = sum[k] + y;
            sq[k + 1] = sq[k] + y * y;
        }
        let stats = |a: usize, b: usize| {
            let m = (b - a) as f64;
            let mean = (sum[b] - sum[a]) / m;
            let var = ((sq[b] - sq[a]) / m - mean * mean).max(0.0);
            (mean, var, m)
        };
        let tail = stats(n - SHIFT_TAIL.min(n), n).0;
        let mut best: Option<(f64, f64, f64)> = None;
        for j in SHIFT_BEFORE..=n - SHIFT_AFTER {
            let (before, var_b, nb) = stats(j - SHIFT_BEFORE, j);
            let (after, var_a, na) = stats(j, n);
            let shift = after - before;
            // A floor on the spread: a noiseless trace (a scripted test, a quantised sensor) must
            // not turn a rounding step into an infinitely certain one.
            let se = (var_b / nb + var_a / na).sqrt().max(1e-3);
            let z = shift / se;
            if shift >= min && tail - before >= min && z >= SHIFT_Z && best.is_none_or(|b| z > b.2)
            {
                best = Some((self.at(j).0, shift, z));
            }
        }
        best.map(|(s0, shift, _)| (s0, shift))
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
            if self.rebased && new_sample {
                // Follow the estimate's drift, so that the force of a soft contact is measured from
                // the zero just before it, not from the start of a long move.
                let alpha = (interval / BASELINE_TAU).min(1.0);
                self.baseline += (state.wrench.force - self.baseline) * alpha;
            }
        }
        if self.rebased && new_sample {
            // The force sample is older than the pose: pair it with where the tool was when it was taken.
            let age = (ctx.obs.t - state.wrench_t).max(0.0);
            let speed =
                Vector3::new(state.twist[0], state.twist[1], state.twist[2]).dot(&self.direction);
            let travel = (state.pose.translation.vector - self.start.translation.vector)
                .dot(&self.direction)
                - speed * age;
            self.trace
                .push(travel, -self.direction.dot(&state.wrench.force));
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
    /// Where the contact began: the knee of the force trace, which lies between the start and the
    /// contact pose; the last pose inside the noise band when there is no usable fit.
    fn onset_pose(&self, contact: &Isometry3<f64>) -> Isometry3<f64> {
        let hit = self.travel_of(contact);
        match self.trace.onset() {
            Some(s0) if s0 >= 0.0 && s0 <= hit + 1e-9 => self.at_travel(contact, s0),
            _ => self.onset,
        }
    }
}

impl MoveUntilContact {
    /// At the end of the move without a contact: whether the trace shows that the tool entered
    /// something soft (`soft_rise`); if so, stores the shift's start and holds the tool there.
    fn entered_soft(
        &self,
        ctx: &mut TickContext<'_>,
        measured: &Isometry3<f64>,
    ) -> Result<bool, NodeError> {
        if self.soft_rise <= 0.0 {
            return Ok(false);
        }
        let Some((s0, _)) = self.trace.level_shift(self.soft_rise) else {
            return Ok(false);
        };
        let onset = self.at_travel(measured, s0.min(self.travel_of(measured)));
        self.end_in_contact(ctx, onset, measured)?;
        Ok(true)
    }

    /// How far along its direction the tool at `pose` is from where the move started.
    fn travel_of(&self, pose: &Isometry3<f64>) -> f64 {
        (pose.translation.vector - self.start.translation.vector).dot(&self.direction)
    }

    /// The pose at travel `s` on the line through `pose` (`pose` moved back or on along the
    /// direction).
    fn at_travel(&self, pose: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
        translated(pose, self.direction * (s - self.travel_of(pose)))
    }

    /// Ends the move in contact: `stored` goes to `store`, and the tool holds where it is measured.
    fn end_in_contact(
        &self,
        ctx: &mut TickContext<'_>,
        stored: Isometry3<f64>,
        measured: &Isometry3<f64>,
    ) -> Result<(), NodeError> {
        if let Some(key) = self.store {
            ctx.blackboard
                .set(key, Value::Pose(stored))
                .map_err(|e| NodeError::new(e.to_string()))?;
        }
        set_command(ctx, self.arms[0], command(*measured, self.stiffness))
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
        self.trace.clear();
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
            if self.entered_soft(ctx, &measured)? {
                return Ok(Status::Success);
            }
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
            let stored = if self.store_onset {
                self.onset_pose(&measured)
            } else {
                measured
            };
            self.end_in_contact(ctx, stored, &measured)?;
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
            if self.entered_soft(ctx, &measured)? {
                return Ok(Status::Success);
            }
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
        soft_rise: p.soft_rise,
        start: Isometry3::identity(),
        baseline: Vector3::zeros(),
        rebased: false,
        last_sample_t: f64::NEG_INFINITY,
        onset: Isometry3::identity(),
        trace: ForceTrace::new(),
        t0: 0.0,
        floor_z: None,
    })
}
