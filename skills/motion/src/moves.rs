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
    arm_param, arm_state, check_stiffness, command, finite_vector, min_jerk, min_jerk_duration, mm,
    parse, positive, set_command, stiffness_param, translated,
};
use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, Factory, KeyId, Literal, NodeError, NodeKind, NodeSpec, ParamSpec,
    ParamType, Skill, Status, TickContext, Value, ValueType,
};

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
    start: Isometry3<f64>,
    end: Isometry3<f64>,
    t0: f64,
    duration: f64,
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

fn timing_params(speed: f64) -> Vec<ParamSpec> {
    vec![
        ParamSpec::optional(
            "speed",
            ParamType::Number {
                min: Some(1e-4),
                max: Some(1.0),
            },
            Literal::Number(speed),
            "Peak speed of the minimum-jerk profile (m/s); sets its duration.",
        ),
        ParamSpec::omittable(
            "duration",
            ParamType::Number {
                min: Some(0.01),
                max: None,
            },
            "Duration of the profile (s), instead of deriving it from `speed`.",
        ),
        ParamSpec::optional(
            "tolerance",
            ParamType::Number {
                min: Some(1e-5),
                max: None,
            },
            Literal::Number(0.003),
            "Distance from the goal (m) at which the move has arrived.",
        ),
        ParamSpec::optional(
            "settle",
            ParamType::non_negative(),
            Literal::Number(1.0),
            "Longest wait (s) after the profile for the tool to arrive before the move fails.",
        ),
    ]
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimingFields {
    speed: f64,
    #[serde(default)]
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

/// `motion.move_relative`: the spec.
pub fn move_relative_spec() -> NodeSpec {
    let mut params = vec![
        arm_param("knife", "The arm to move."),
        ParamSpec::optional(
            "dx",
            ParamType::NUMBER,
            Literal::Number(0.0),
            "Offset along x (m).",
        ),
        ParamSpec::optional(
            "dy",
            ParamType::NUMBER,
            Literal::Number(0.0),
            "Offset along y (m).",
        ),
        ParamSpec::optional(
            "dz",
            ParamType::NUMBER,
            Literal::Number(0.0),
            "Offset along z (m), up in the world frame.",
        ),
        ParamSpec::optional(
            "frame",
            ParamType::Choice(vec!["world".into(), "tool".into()]),
            Literal::Text("world".into()),
            "Axes of the offset: the world's, or the tool's at the start of the move.",
        ),
    ];
    params.extend(timing_params(0.05));
    params.push(stiffness_param());
    NodeSpec {
        name: "motion.move_relative".into(),
        kind: NodeKind::Skill,
        summary: "Move the tool by an offset from where it is, along a minimum-jerk profile."
            .into(),
        params,
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RelativeParams {
    arm: String,
    dx: f64,
    dy: f64,
    dz: f64,
    frame: String,
    speed: f64,
    #[serde(default)]
    duration: Option<f64>,
    tolerance: f64,
    settle: f64,
    stiffness: (f64, f64, f64),
}

fn build_relative(config: &str, ctx: &mut BuildContext<'_>) -> Result<Box<dyn Skill>, BuildError> {
    let p: RelativeParams = parse("move_relative", config)?;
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
    Ok(Box::new(MinJerkMove::new(
        arm,
        &p.arm,
        goal,
        timing,
        check_stiffness(p.stiffness)?,
    )))
}

/// `motion.move_to`: the spec.
pub fn move_to_spec() -> NodeSpec {
    let mut params = vec![
        arm_param("knife", "The arm to move."),
        ParamSpec::omittable(
            "position",
            ParamType::Vector(3),
            "Goal position of the tool, world frame (m).",
        ),
        ParamSpec::omittable(
            "from_key",
            ParamType::Key,
            "Blackboard key of a stored pose (a contact `move_until_contact` stored) to move to instead of `position`.",
        ),
        ParamSpec::optional(
            "dx",
            ParamType::NUMBER,
            Literal::Number(0.0),
            "Added to the goal along x (m).",
        ),
        ParamSpec::optional(
            "dy",
            ParamType::NUMBER,
            Literal::Number(0.0),
            "Added to the goal along y (m).",
        ),
        ParamSpec::optional(
            "dz",
            ParamType::NUMBER,
            Literal::Number(0.0),
            "Added to the goal along z (m).",
        ),
        ParamSpec::optional(
            "axes",
            ParamType::Choice(vec!["xyz".into(), "xy".into(), "z".into()]),
            Literal::Text("xyz".into()),
            "Coordinates of the goal that are used; the others stay where the tool is (`xy` keeps the height, `z` moves straight up or down).",
        ),
    ];
    params.extend(timing_params(0.1));
    params.push(stiffness_param());
    NodeSpec {
        name: "motion.move_to".into(),
        kind: NodeKind::Skill,
        summary: "Move the tool to a position (or a stored pose plus an offset) along a minimum-jerk profile, orientation held.".into(),
        params,
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ToParams {
    arm: String,
    #[serde(default)]
    position: Option<(f64, f64, f64)>,
    #[serde(default)]
    from_key: Option<String>,
    dx: f64,
    dy: f64,
    dz: f64,
    axes: String,
    speed: f64,
    #[serde(default)]
    duration: Option<f64>,
    tolerance: f64,
    settle: f64,
    stiffness: (f64, f64, f64),
}

fn build_to(config: &str, ctx: &mut BuildContext<'_>) -> Result<Box<dyn Skill>, BuildError> {
    let p: ToParams = parse("move_to", config)?;
    let arm = ctx.arm("arm", &p.arm)?;
    let offset = finite_vector("dx", (p.dx, p.dy, p.dz))?;
    let goal = match (p.position, &p.from_key) {
        (Some(pos), None) => Goal::Absolute(finite_vector("position", pos)? + offset),
        (None, Some(key)) => {
            let id = ctx
                .blackboard
                .declare(key, ValueType::Pose)
                .map_err(|e| BuildError::param("from_key", e.to_string()))?;
            Goal::Stored(id, offset)
        }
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
    Ok(Box::new(
        MinJerkMove::new(arm, &p.arm, goal, timing, check_stiffness(p.stiffness)?).with_axes(axes),
    ))
}

/// `motion.lift`: the spec.
pub fn lift_spec() -> NodeSpec {
    let mut params = vec![
        arm_param("knife", "The arm to lift."),
        ParamSpec::optional(
            "height",
            ParamType::Number {
                min: Some(0.0),
                max: Some(1.0),
            },
            Literal::Number(0.02),
            "How far to lift the tool, straight up (m).",
        ),
    ];
    params.extend(timing_params(0.05));
    params.push(stiffness_param());
    NodeSpec {
        name: "motion.lift".into(),
        kind: NodeKind::Skill,
        summary: "Lift the tool straight up by a height, along a minimum-jerk profile.".into(),
        params,
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LiftParams {
    arm: String,
    height: f64,
    speed: f64,
    #[serde(default)]
    duration: Option<f64>,
    tolerance: f64,
    settle: f64,
    stiffness: (f64, f64, f64),
}

fn build_lift(config: &str, ctx: &mut BuildContext<'_>) -> Result<Box<dyn Skill>, BuildError> {
    let p: LiftParams = parse("lift", config)?;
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
    Ok(Box::new(MinJerkMove::new(
        arm,
        &p.arm,
        goal,
        timing,
        check_stiffness(p.stiffness)?,
    )))
}

/// The factories of the three moves.
pub fn factories() -> Vec<(NodeSpec, Factory)> {
    vec![
        (
            move_relative_spec(),
            Factory::Skill(Box::new(build_relative)),
        ),
        (move_to_spec(), Factory::Skill(Box::new(build_to))),
        (lift_spec(), Factory::Skill(Box::new(build_lift))),
    ]
}
