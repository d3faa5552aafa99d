//! Minimum-jerk moves: `motion.move_relative`, `motion.move_to` and `motion.lift`.
//!
//! All three are one skill, [`MinJerkMove`], with a different way of choosing the goal when it starts:
//! an offset from the measured pose (world or tool frame), an absolute position or a pose stored on
//! the blackboard (plus an offset), or straight up. The target follows the minimum-jerk profile from
//! the measured start to the goal, so the commanded motion starts and ends with zero velocity and
//! acceleration, as frankapy's `MinJerkPoseTrajectoryGenerator` does. Once the profile has ended the
//! skill waits for the tool to settle within a tolerance of the goal; a tool that stays short of it
//! (something blocks the way) fails the skill with the distance it is missing.

use crate::common::{
    DEFAULT_STIFFNESS, arm_state, check_stiffness, command, finite_vector, min_jerk,
    min_jerk_duration, mm, positive, set_command, translated,
};
use nalgebra::{Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, KeyId, NodeError, Skill, Status, TickContext, Value, ValueType,
};
use sous_derive::NodeParams;

/// Shortest move (s): a tiny offset still starts and ends smoothly.
const MIN_DURATION: f64 = 0.1;

/// How a move chooses its goal when it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Goal {
    /// The measured start position plus an offset along the world axes (m).
    RelativeWorld(Vector3<f64>),
    /// The measured start position plus an offset along the tool's axes at the start (m).
    RelativeTool(Vector3<f64>),
    /// An absolute position in the world frame (m).
    Absolute(Vector3<f64>),
    /// A pose stored on the blackboard, plus a world offset (m).
    Stored(KeyId, Vector3<f64>),
}

/// Which coordinates of an absolute or stored goal a move uses; the others stay where the tool is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axes {
    /// All three.
    All,
    /// x and y: the tool keeps its height.
    Horizontal,
    /// z only: the tool moves straight up or down.
    Vertical,
}

/// Timing and tolerance of a move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveTiming {
    /// Peak speed of the profile (m/s); sets the duration unless `duration` is given.
    pub speed: f64,
    /// Duration of the profile (s), when fixed.
    pub duration: Option<f64>,
    /// Distance (m) from the goal within which the move has arrived.
    pub tolerance: f64,
    /// Longest wait (s) after the profile for the tool to arrive.
    pub settle: f64,
}

/// A minimum-jerk move of one arm's tool to a goal, orientation held.
#[derive(Debug)]
pub struct MinJerkMove {
    arms: [usize; 1],
    arm_name: String,
    goal: Goal,
    axes: Axes,
    timing: MoveTiming,
    stiffness: [f64; 3],
    spread: Option<Spread>,
    start: Isometry3<f64>,
    end: Isometry3<f64>,
    t0: f64,
    duration: f64,
}

/// A random offset added to a move's goal each time it starts: uniform in ±`half_width` per world
/// axis, from a seeded stream, so that a collection tree's hits land at random places and the
/// same seed gives the same places.
#[derive(Debug, Clone)]
pub struct Spread {
    half_width: Vector3<f64>,
    rng: Xoshiro256PlusPlus,
}

impl Spread {
    /// Offsets in ±`half_width` (m) per axis, drawn from the stream of `seed`.
    pub fn new(half_width: Vector3<f64>, seed: u64) -> Self {
        Spread {
            half_width,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        }
    }

    fn draw(&mut self) -> Vector3<f64> {
        let mut d = Vector3::zeros();
        for i in 0..3 {
            let h = self.half_width[i];
            if h > 0.0 {
                d[i] = self.rng.random_range(-h..=h);
            }
        }
        d
    }
}

impl MinJerkMove {
    /// A move of `arm` (index, name for messages) to `goal`.
    pub fn new(
        arm: usize,
        arm_name: &str,
        goal: Goal,
        timing: MoveTiming,
        stiffness: [f64; 3],
    ) -> Self {
        MinJerkMove {
            arms: [arm],
            arm_name: arm_name.to_string(),
            goal,
            axes: Axes::All,
            timing,
            stiffness,
            spread: None,
            start: Isometry3::identity(),
            end: Isometry3::identity(),
            t0: 0.0,
            duration: MIN_DURATION,
        }
    }

    /// The same move using only some coordinates of its goal.
    pub fn with_axes(mut self, axes: Axes) -> Self {
        self.axes = axes;
        self
    }

    /// The same move with a random offset added to its goal at every start.
    pub fn with_spread(mut self, spread: Spread) -> Self {
        self.spread = Some(spread);
        self
    }

    /// The goal pose of the current run (valid after start).
    pub fn end_pose(&self) -> Isometry3<f64> {
        self.end
    }

    /// The duration of the current run's profile (valid after start).
    pub fn duration(&self) -> f64 {
        self.duration
    }
}

impl Skill for MinJerkMove {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        let start = arm_state(ctx.obs, self.arms[0])?.pose;
        let p0 = start.translation.vector;
        let mut goal = match self.goal {
            Goal::RelativeWorld(d) => p0 + d,
            Goal::RelativeTool(d) => p0 + start.rotation * d,
            Goal::Absolute(p) => p,
            Goal::Stored(key, d) => match ctx.blackboard.get(key) {
                Some(Value::Pose(pose)) => pose.translation.vector + d,
                _ => {
                    return Err(NodeError::new(format!(
                        "blackboard `{}` holds no pose yet: nothing has stored one there",
                        ctx.blackboard.name(key)
                    )));
                }
            },
        };
        if let Some(spread) = &mut self.spread {
            goal += spread.draw();
        }
        match self.axes {
            Axes::All => {}
            Axes::Horizontal => goal.z = p0.z,
            Axes::Vertical => {
                goal.x = p0.x;
                goal.y = p0.y;
            }
        }
        self.start = start;
        self.end = translated(&start, goal - p0);
        self.t0 = ctx.t;
        let distance = (goal - p0).norm();
        self.duration = self
            .timing
            .duration
            .unwrap_or_else(|| min_jerk_duration(distance, self.timing.speed, MIN_DURATION));
        Ok(())
    }

    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        let arm = self.arms[0];
        let elapsed = ctx.t - self.t0;
        let s = min_jerk(elapsed / self.duration);
        let p0 = self.start.translation.vector;
        let p1 = self.end.translation.vector;
        let target = translated(&self.start, (p1 - p0) * s);
        set_command(ctx, arm, command(target, self.stiffness))?;
        if elapsed < self.duration {
            return Ok(Status::Running);
        }
        let measured = arm_state(ctx.obs, arm)?.pose.translation.vector;
        let miss = (measured - p1).norm();
        if miss <= self.timing.tolerance {
            return Ok(Status::Success);
        }
        if elapsed >= self.duration + self.timing.settle {
            return Err(NodeError::new(format!(
                "the {} arm stopped {} short of its goal {:.1} s after the move ended: something blocks it",
                self.arm_name,
                mm(miss),
                self.timing.settle
            )));
        }
        Ok(Status::Running)
    }

    fn arms(&self) -> &[usize] {
        &self.arms
    }
}

/// The timing parameters every move takes, as its build function checks them.
#[derive(Debug, Clone, Copy)]
struct TimingFields {
    speed: f64,
    duration: Option<f64>,
    tolerance: f64,
    settle: f64,
}

impl TimingFields {
    fn check(&self) -> Result<MoveTiming, BuildError> {
        let speed = positive("speed", self.speed, "m/s")?;
        let duration = match self.duration {
            Some(d) => Some(positive("duration", d, "s")?),
            None => None,
        };
        let tolerance = positive("tolerance", self.tolerance, "m")?;
        if !(self.settle.is_finite() && self.settle >= 0.0) {
            return Err(BuildError::param(
                "settle",
                "`settle` must be a number of seconds ≥ 0",
            ));
        }
        Ok(MoveTiming {
            speed,
            duration,
            tolerance,
            settle: self.settle,
        })
    }
}

/// `motion.move_relative`: the registered name.
pub const MOVE_RELATIVE: &str = "motion.move_relative";
/// `motion.move_relative`: the summary.
pub const MOVE_RELATIVE_SUMMARY: &str =
    "Move the tool by an offset from where it is, along a minimum-jerk profile.";

/// The parameters of `motion.move_relative`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct RelativeParams {
    /// The arm to move.
    #[param(arm, default = "knife")]
    pub arm: String,
    /// Offset along x (m).
    #[param(default = 0.0)]
    pub dx: f64,
    /// Offset along y (m).
    #[param(default = 0.0)]
    pub dy: f64,
    /// Offset along z (m), up in the world frame.
    #[param(default = 0.0)]
    pub dz: f64,
    /// Axes of the offset: the world's, or the tool's at the start of the move.
    #[param(choice("world", "tool"), default = "world")]
    pub frame: String,
    /// Peak speed of the minimum-jerk profile (m/s); sets its duration.
    #[param(default = 0.05, min = 1e-4, max = 1.0)]
    pub speed: f64,
    /// Duration of the profile (s), instead of deriving it from `speed`.
    #[param(min = 0.01)]
    #[serde(default)]
    pub duration: Option<f64>,
    /// Distance from the goal (m) at which the move has arrived.
    #[param(default = 0.003, min = 1e-5)]
    pub tolerance: f64,
    /// Longest wait (s) after the profile for the tool to arrive before the move fails.
    #[param(default = 1.0, min = 0.0)]
    pub settle: f64,
    /// Translational impedance stiffness along world x, y, z (N/m).
    #[param(default = [DEFAULT_STIFFNESS; 3])]
    pub stiffness: (f64, f64, f64),
}

/// Builds `motion.move_relative` from its parameters.
pub fn build_relative(
    p: RelativeParams,
    ctx: &mut BuildContext<'_>,
) -> Result<MinJerkMove, BuildError> {
    let arm = ctx.arm("arm", &p.arm)?;
    let offset = finite_vector("dx", (p.dx, p.dy, p.dz))?;
    let goal = match p.frame.as_str() {
        "tool" => Goal::RelativeTool(offset),
        _ => Goal::RelativeWorld(offset),
    };
    let timing = TimingFields {
        speed: p.speed,
        duration: p.duration,
        tolerance: p.tolerance,
        settle: p.settle,
    }
    .check()?;
    Ok(MinJerkMove::new(
        arm,
        &p.arm,
        goal,
        timing,
        check_stiffness(p.stiffness)?,
    ))
}

/// `motion.move_to`: the registered name.
pub const MOVE_TO: &str = "motion.move_to";
/// `motion.move_to`: the summary.
pub const MOVE_TO_SUMMARY: &str = "Move the tool to a position (or a stored pose plus an offset) along a minimum-jerk profile, orientation held.";

/// The parameters of `motion.move_to`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct ToParams {
    /// The arm to move.
    #[param(arm, default = "knife")]
    pub arm: String,
    /// Goal position of the tool, world frame (m).
    #[param(example = (0.5, 0.0, 0.2))]
    #[serde(default)]
    pub position: Option<(f64, f64, f64)>,
    /// Blackboard key of a stored pose (a contact `move_until_contact` stored) to move to instead of
    /// `position`.
    #[param(key)]
    #[serde(default)]
    pub from_key: Option<String>,
    /// Added to the goal along x (m).
    #[param(default = 0.0)]
    pub dx: f64,
    /// Added to the goal along y (m).
    #[param(default = 0.0)]
    pub dy: f64,
    /// Added to the goal along z (m).
    #[param(default = 0.0)]
    pub dz: f64,
    /// Coordinates of the goal that are used; the others stay where the tool is (`xy` keeps the
    /// height, `z` moves straight up or down).
    #[param(choice("xyz", "xy", "z"), default = "xyz")]
    pub axes: String,
    /// Half-widths (m) of a uniform random offset along world x, y, z added to the goal each time the
    /// move starts (a collection tree's hits at random places); 0 on an axis adds nothing there.
    #[param(default = (0.0, 0.0, 0.0))]
    pub spread: (f64, f64, f64),
    /// Seed of the `spread` offsets: the same seed gives the same places, in the same order.
    #[param(default = 0)]
    pub seed: u64,
    /// Peak speed of the minimum-jerk profile (m/s); sets its duration.
    #[param(default = 0.1, min = 1e-4, max = 1.0)]
    pub speed: f64,
    /// Duration of the profile (s), instead of deriving it from `speed`.
    #[param(min = 0.01)]
    #[serde(default)]
    pub duration: Option<f64>,
    /// Distance from the goal (m) at which the move has arrived.
    #[param(default = 0.003, min = 1e-5)]
    pub tolerance: f64,
    /// Longest wait (s) after the profile for the tool to arrive before the move fails.
    #[param(default = 1.0, min = 0.0)]
    pub settle: f64,
    /// Translational impedance stiffness along world x, y, z (N/m).
    #[param(default = [DEFAULT_STIFFNESS; 3])]
    pub stiffness: (f64, f64, f64),
}

/// Builds `motion.move_to` from its parameters.
pub fn build_to(p: ToParams, ctx: &mut BuildContext<'_>) -> Result<MinJerkMove, BuildError> {
    let arm = ctx.arm("arm", &p.arm)?;
    let offset = finite_vector("dx", (p.dx, p.dy, p.dz))?;
    let goal = match (p.position, &p.from_key) {
        (Some(pos), None) => Goal::Absolute(finite_vector("position", pos)? + offset),
        (None, Some(key)) => Goal::Stored(ctx.reads("from_key", key, ValueType::Pose)?, offset),
        (Some(_), Some(_)) => {
            return Err(BuildError::param(
                "from_key",
                "give either `position` or `from_key`, not both",
            ));
        }
        (None, None) => {
            return Err(BuildError::new(
                "move_to needs a goal: `position` or `from_key`",
            ));
        }
    };
    let axes = match p.axes.as_str() {
        "xy" => Axes::Horizontal,
        "z" => Axes::Vertical,
        _ => Axes::All,
    };
    let timing = TimingFields {
        speed: p.speed,
        duration: p.duration,
        tolerance: p.tolerance,
        settle: p.settle,
    }
    .check()?;
    let spread = finite_vector("spread", p.spread)?;
    if spread.iter().any(|h| *h < 0.0 || *h > 0.5) {
        return Err(BuildError::param(
            "spread",
            "`spread` must be three half-widths between 0 and 0.5 m",
        ));
    }
    let mut skill =
        MinJerkMove::new(arm, &p.arm, goal, timing, check_stiffness(p.stiffness)?).with_axes(axes);
    if spread != Vector3::zeros() {
        skill = skill.with_spread(Spread::new(spread, p.seed));
    }
    Ok(skill)
}

/// `motion.lift`: the registered name.
pub const LIFT: &str = "motion.lift";
/// `motion.lift`: the summary.
pub const LIFT_SUMMARY: &str =
    "Lift the tool straight up by a height, along a minimum-jerk profile.";

/// The parameters of `motion.lift`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct LiftParams {
    /// The arm to lift.
    #[param(arm, default = "knife")]
    pub arm: String,
    /// How far to lift the tool, straight up (m).
    #[param(default = 0.02, min = 0.0, max = 1.0)]
    pub height: f64,
    /// Peak speed of the minimum-jerk profile (m/s); sets its duration.
    #[param(default = 0.05, min = 1e-4, max = 1.0)]
    pub speed: f64,
    /// Duration of the profile (s), instead of deriving it from `speed`.
    #[param(min = 0.01)]
    #[serde(default)]
    pub duration: Option<f64>,
    /// Distance from the goal (m) at which the move has arrived.
    #[param(default = 0.003, min = 1e-5)]
    pub tolerance: f64,
    /// Longest wait (s) after the profile for the tool to arrive before the move fails.
    #[param(default = 1.0, min = 0.0)]
    pub settle: f64,
    /// Translational impedance stiffness along world x, y, z (N/m).
    #[param(default = [DEFAULT_STIFFNESS; 3])]
    pub stiffness: (f64, f64, f64),
}

/// Builds `motion.lift` from its parameters.
pub fn build_lift(p: LiftParams, ctx: &mut BuildContext<'_>) -> Result<MinJerkMove, BuildError> {
    let arm = ctx.arm("arm", &p.arm)?;
    if !(p.height.is_finite() && p.height >= 0.0) {
        return Err(BuildError::param(
            "height",
            "`height` must be a number of metres ≥ 0",
        ));
    }
    let timing = TimingFields {
        speed: p.speed,
        duration: p.duration,
        tolerance: p.tolerance,
        settle: p.settle,
    }
    .check()?;
    let goal = Goal::RelativeWorld(Vector3::new(0.0, 0.0, p.height));
    Ok(MinJerkMove::new(
        arm,
        &p.arm,
        goal,
        timing,
        check_stiffness(p.stiffness)?,
    ))
}
