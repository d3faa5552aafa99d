//! The safety envelope: every command passes through it before it reaches the robot, and every
//! observation is checked for sensor failure.
//!
//! Limits come from the robot's setup file (`safety: (…)`) and its URDF (the joints), never from
//! constants in code. The envelope reshapes what can be reshaped without surprise and stops the run
//! for what cannot. Per arm and cycle, in this order:
//!
//! 1. **Effort bounds**: stiffness and damping ratio into their ranges; a stiffness may rise only at
//!    its rate limit; the feed-forward force and torque are capped and may change only at their rate
//!    limits, except toward zero.
//! 2. **The target** (unless it is a hold where the tool is, which needs none of this): into the
//!    workspace box; then along a profile whose speed, acceleration and jerk stay within their limits
//!    (translation and rotation), braking so that it reaches a standing target without overshoot;
//!    the tool's z axis into its cone; no farther ahead of the measured pose than the tracking limit;
//!    out of the other arms' tools' spheres (and back into the box).
//! 3. **Torque rate**, where the backend reports joints: the change of a joint's torque (`Jᵀ w`)
//!    that the command makes is at most the torque-rate limit per second (the command is blended
//!    from the previous one).
//! 4. **Guards**, each only bringing the target toward the tool or lessening the push, so that no
//!    earlier limit can undo them: a tool that moves toward its target much faster than the target
//!    moves (the knife through the food, onto the board) has its target brought back to it and its
//!    push dropped (**breakthrough**); the force the command asks of the arm (`K (x_d − x) + f_ff`) is
//!    capped at the force limit, and the cap falls linearly to zero as the measured force rises from
//!    `force_guard × max_force` to `max_force`, so that a stiff object stalls the tool below the limit
//!    (**force guard**); the command's joint torques within the URDF's effort limits, and no push
//!    toward a joint limit once a joint is within the margin of it (**joints**).
//!
//! A part of the target moved off its profile by a later stage restarts its profile from rest there.
//!
//! A run stops (safety stop) on a measured force above the limit, a joint beyond its position or
//! velocity limit, a non-finite command (that arm is held, the others still pass the envelope), and a
//! stalled or invalid sensor stream.

use serde::Serialize;
pub use sous_api::SafetyLimits;
use sous_api::nalgebra::{Isometry3, UnitQuaternion, Vector3, Vector6};
use sous_api::{ArmCommand, ArmCommands, ArmState, BackendInfo, JointInfo, Observation};

/// Why a run was stopped for safety.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SafetyStop {
    /// When (s).
    pub t: f64,
    /// Why, for people.
    pub reason: String,
}

/// How many commands the envelope adjusted, per kind of limit, since the run began.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Adjustments {
    /// Targets pulled back into the workspace.
    pub workspace: u32,
    /// Targets slowed to the speed, acceleration or jerk limits.
    pub motion: u32,
    /// Tool orientations turned back into their cone.
    pub cone: u32,
    /// Targets pushed away from another arm's tool.
    pub separation: u32,
    /// Targets pulled back to the tracking limit.
    pub tracking: u32,
    /// Stiffness, damping or push brought within bounds or rate limits.
    pub effort: u32,
    /// Breakthroughs: targets brought back to a tool that ran toward them.
    pub breakthrough: u32,
    /// Commanded forces reduced by the force guard.
    pub force: u32,
    /// Commands reduced for a joint's torque or position limit.
    pub joints: u32,
    /// Commands blended for the joint torque-rate limit.
    pub torque_rate: u32,
}

/// The setpoint profile of one arm and the last command sent to it.
#[derive(Debug, Clone, Default)]
struct Track {
    sent: Option<ArmCommand>,
    requested: Option<Isometry3<f64>>,
    velocity: Vector3<f64>,
    acceleration: Vector3<f64>,
    angular_velocity: Vector3<f64>,
    angular_acceleration: Vector3<f64>,
}

impl Track {
    /// The setpoint stands: the next one starts from rest, in the parts `moved` names.
    fn rest(&mut self, moved: Moved) {
        if moved.translation {
            self.velocity = Vector3::zeros();
            self.acceleration = Vector3::zeros();
        }
        if moved.rotation {
            self.angular_velocity = Vector3::zeros();
            self.angular_acceleration = Vector3::zeros();
        }
    }
}

/// Which parts of a target a stage of the envelope moved off its profile.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Moved {
    translation: bool,
    rotation: bool,
}

impl Moved {
    const NONE: Moved = Moved {
        translation: false,
        rotation: false,
    };
    const TRANSLATION: Moved = Moved {
        translation: true,
        rotation: false,
    };
    const ROTATION: Moved = Moved {
        translation: false,
        rotation: true,
    };
    const BOTH: Moved = Moved {
        translation: true,
        rotation: true,
    };

    fn any(self) -> bool {
        self.translation || self.rotation
    }
}

impl std::ops::BitOrAssign for Moved {
    fn bitor_assign(&mut self, other: Moved) {
        self.translation |= other.translation;
        self.rotation |= other.rotation;
    }
}

/// Speed, acceleration and jerk limits of one profile (translation or rotation).
#[derive(Debug, Clone, Copy)]
struct Rates {
    speed: f64,
    acceleration: f64,
    jerk: f64,
}

/// The envelope's state: the setpoint profiles and the sensor watchdogs.
#[derive(Debug, Clone)]
pub struct Envelope {
    limits: SafetyLimits,
    arm_names: Vec<String>,
    joints: Vec<Vec<JointInfo>>,
    /// Per arm, the cone's largest tilt, if its tool has one.
    cones: Vec<Option<f64>>,
    tracks: Vec<Track>,
    last_sound: Vec<Option<f64>>,
    /// Adjustments made so far.
    pub adjusted: Adjustments,
}

impl Envelope {
    /// An envelope for a backend; fails when the limits do not make sense for it.
    pub fn new(limits: SafetyLimits, info: &BackendInfo) -> Result<Self, String> {
        limits.validate_for(info)?;
        let cones = info
            .arms
            .iter()
            .map(|a| {
                limits
                    .tool_cones
                    .iter()
                    .filter(|c| c.arm == a.name)
                    .map(|c| c.max_tilt)
                    .reduce(f64::min)
            })
            .collect();
        Ok(Envelope {
            arm_names: info.arms.iter().map(|a| a.name.clone()).collect(),
            joints: info.arms.iter().map(|a| a.joints.clone()).collect(),
            cones,
            tracks: vec![Track::default(); info.arms.len()],
            last_sound: vec![None; info.mics.len()],
            adjusted: Adjustments::default(),
            limits,
        })
    }

    /// The limits in force.
    pub fn limits(&self) -> &SafetyLimits {
        &self.limits
    }

    fn arm_name(&self, i: usize) -> String {
        self.arm_names
            .get(i)
            .map_or_else(|| format!("arm {i}"), |n| format!("arm `{n}`"))
    }

    /// Checks an observation, taken at executor time `t`, for sensor failure, excessive force and
    /// joints beyond their limits.
    pub fn check_observation(&mut self, obs: &Observation, t: f64) -> Result<(), String> {
        for (i, arm) in obs.arms.iter().enumerate() {
            let finite = arm.q.iter().chain(arm.dq.iter()).all(|v| v.is_finite())
                && arm.pose.translation.vector.iter().all(|v| v.is_finite())
                && arm.pose.rotation.coords.iter().all(|v| v.is_finite())
                && arm.wrench.is_finite()
                && arm.jacobian.is_none_or(|j| j.iter().all(|v| v.is_finite()));
            if !finite {
                return Err(format!(
                    "{} reports a non-finite state or wrench: sensor failure",
                    self.arm_name(i)
                ));
            }
            // Written so that a NaN or future sample time fails too.
            let age = t - arm.wrench_t;
            if !(age <= self.limits.max_wrench_age && age >= -self.limits.max_wrench_age) {
                return Err(format!(
                    "{}'s wrench stream has not updated for {:.0} ms: sensor failure",
                    self.arm_name(i),
                    age * 1e3
                ));
            }
            let f = arm.wrench.force.norm();
            if f > self.limits.max_force {
                return Err(format!(
                    "{} measures {f:.1} N, above the {:.1} N safety limit",
                    self.arm_name(i),
                    self.limits.max_force
                ));
            }
            self.check_joints(i, arm)?;
        }
        self.check_microphones(obs, t)
    }

    fn check_joints(&self, i: usize, arm: &ArmState) -> Result<(), String> {
        let Some(joints) = self.joints.get(i) else {
            return Ok(());
        };
        for (j, ((limit, q), dq)) in joints.iter().zip(&arm.q).zip(&arm.dq).enumerate() {
            // A hair of tolerance: a backend that clamps a joint at its limit reports it there.
            let tol = 1e-6;
            if *q < limit.lower - tol || *q > limit.upper + tol {
                return Err(format!(
                    "{} joint {} is at {q:.4} rad, beyond its limits [{:.4}, {:.4}]",
                    self.arm_name(i),
                    j + 1,
                    limit.lower,
                    limit.upper
                ));
            }
            if dq.abs() > limit.velocity * (1.0 + 1e-6) + tol {
                return Err(format!(
                    "{} joint {} moves at {:.3} rad/s, above its {:.3} rad/s limit",
                    self.arm_name(i),
                    j + 1,
                    dq.abs(),
                    limit.velocity
                ));
            }
        }
        Ok(())
    }

    fn check_microphones(&mut self, obs: &Observation, t: f64) -> Result<(), String> {
        let mics = self.last_sound.len();
        if mics == 0 {
            return Ok(());
        }
        let ch = obs.audio.channels;
        if ch != mics {
            return Err(format!(
                "the microphones deliver {ch} channels where the robot has {mics}: sensor failure"
            ));
        }
        if !obs.audio.samples.iter().all(|s| s.is_finite()) {
            return Err("a microphone sample is not finite: sensor failure".into());
        }
        // Contact microphones are never silent (the motors hum): a channel with no non-zero sample,
        // or no samples at all, for longer than the limit has dropped out.
        for (c, last) in self.last_sound.iter_mut().enumerate() {
            let heard = obs
                .audio
                .samples
                .iter()
                .skip(c)
                .step_by(ch)
                .any(|s| *s != 0.0);
            match last {
                Some(t_last) if heard => *t_last = t,
                Some(t_last) if t - *t_last > self.limits.max_mic_silence => {
                    return Err(format!(
                        "microphone {c} has dropped out (no signal for {:.0} ms)",
                        (t - *t_last) * 1e3
                    ));
                }
                Some(_) => {}
                None => *last = Some(t),
            }
        }
        Ok(())
    }

    /// Brings every command within the envelope. A non-finite command is replaced by a hold of its arm
    /// where it is, every other arm's command still passes the envelope, and the error is returned.
    pub fn apply(
        &mut self,
        commands: &mut ArmCommands,
        obs: &Observation,
        dt: f64,
    ) -> Result<(), String> {
        let mut invalid = None;
        for (i, cmd) in commands.as_mut_slice().iter_mut().enumerate() {
            let Some(state) = obs.arms.get(i) else {
                // The executor checks that the robot reports every arm; a command for an arm with
                // no state is refused, never sent unlimited.
                return Err(format!("{} has no measured state", self.arm_name(i)));
            };
            if !cmd.is_valid() {
                invalid.get_or_insert(i);
                let mut hold = ArmCommand::hold(state.pose);
                hold.gripper = None;
                *cmd = hold;
            }
            self.limit_arm(i, cmd, obs, dt);
        }
        match invalid {
            Some(i) => Err(format!(
                "{} was commanded a non-finite or negative value",
                self.arm_name(i)
            )),
            None => Ok(()),
        }
    }

    fn limit_arm(&mut self, i: usize, cmd: &mut ArmCommand, obs: &Observation, dt: f64) {
        let state = &obs.arms[i];
        let previous = self.tracks[i].sent;
        self.limit_effort(cmd, previous.as_ref(), dt);
        let holding = cmd.target == state.pose;
        if !holding {
            self.clamp_to_workspace(cmd);
        }
        // The skill's target as the profile follows it: inside the workspace.
        let requested = cmd.target;
        let mut moved = Moved::NONE;
        if holding {
            self.tracks[i].rest(Moved::BOTH);
        } else {
            self.limit_motion(i, cmd, dt);
            moved |= self.limit_cone(i, cmd);
            moved |= self.limit_tracking(cmd, state);
            moved |= self.keep_apart(i, cmd, obs);
        }
        self.tracks[i].requested = Some(requested);
        let jacobian = state
            .jacobian
            .as_ref()
            .filter(|j| self.joints.get(i).is_some_and(|l| l.len() == j.ncols()));
        if let (Some(jacobian), Some(prev)) = (jacobian, previous.as_ref()) {
            moved |= self.limit_torque_rate(cmd, prev, state, jacobian, dt);
        }
        // The guards come last: each only brings the target toward the tool or lessens the push,
        // which every earlier limit allows.
        if !holding {
            moved |= self.guard_breakthrough(i, cmd, state);
        }
        moved |= self.guard_force(cmd, state);
        if let Some(jacobian) = jacobian
            && limit_joints(
                cmd,
                state,
                jacobian,
                &self.joints[i],
                self.limits.joint_position_margin,
            )
        {
            self.adjusted.joints += 1;
            moved |= Moved::BOTH;
        }
        // A part of the target moved off its profile (toward the tool) restarts from rest there.
        self.tracks[i].rest(moved);
        self.tracks[i].sent = Some(*cmd);
    }

    fn limit_effort(&mut self, cmd: &mut ArmCommand, previous: Option<&ArmCommand>, dt: f64) {
        let l = &self.limits;
        let mut changed = false;
        for (axis, k) in cmd.stiffness.iter_mut().enumerate() {
            let (lo, hi, rate) = if axis < 3 {
                (l.min_stiffness, l.max_stiffness, l.max_stiffness_rate)
            } else {
                (
                    l.min_rotational_stiffness,
                    l.max_rotational_stiffness,
                    l.max_rotational_stiffness_rate,
                )
            };
            let mut limited = k.clamp(lo, hi);
            if let Some(prev) = previous {
                limited = limited.min(prev.stiffness[axis].max(lo) + rate * dt);
            }
            if limited != *k {
                *k = limited;
                changed = true;
            }
        }
        let zeta = cmd
            .damping_ratio
            .clamp(l.min_damping_ratio, l.max_damping_ratio);
        if zeta != cmd.damping_ratio {
            cmd.damping_ratio = zeta;
            changed = true;
        }
        let (force_prev, torque_prev) = previous.map_or((None, None), |p| {
            (Some(p.feedforward.force), Some(p.feedforward.torque))
        });
        changed |= limit_push(
            &mut cmd.feedforward.force,
            force_prev,
            l.max_push,
            l.max_push_rate * dt,
        );
        changed |= limit_push(
            &mut cmd.feedforward.torque,
            torque_prev,
            l.max_push_torque,
            l.max_push_torque_rate * dt,
        );
        if changed {
            self.adjusted.effort += 1;
        }
    }

    /// Moves a target into the workspace box; returns whether it was outside.
    fn clamp_to_workspace(&mut self, cmd: &mut ArmCommand) -> bool {
        let l = &self.limits;
        let lo = Vector3::new(l.workspace_min.0, l.workspace_min.1, l.workspace_min.2);
        let hi = Vector3::new(l.workspace_max.0, l.workspace_max.1, l.workspace_max.2);
        let p = cmd.target.translation.vector;
        let inside = p.zip_zip_map(&lo, &hi, |v, l, h| v.clamp(l, h));
        if inside == p {
            return false;
        }
        self.adjusted.workspace += 1;
        cmd.target.translation.vector = inside;
        true
    }

    /// The speed, acceleration and jerk profile from the previous setpoint.
    fn limit_motion(&mut self, i: usize, cmd: &mut ArmCommand, dt: f64) {
        let l = &self.limits;
        let track = &mut self.tracks[i];
        let Some(from) = track.sent.map(|c| c.target) else {
            // The first command of a run starts from the measured pose, which the tracking limit
            // bounds; there is no profile yet.
            return;
        };
        let linear = Rates {
            speed: l.max_speed,
            acceleration: l.max_acceleration,
            jerk: l.max_jerk,
        };
        let angular = Rates {
            speed: l.max_angular_speed,
            acceleration: l.max_angular_acceleration,
            jerk: l.max_angular_jerk,
        };
        // How fast the skill's own target moves: the profile follows a moving target without lag.
        let (target_velocity, target_turn) = match track.requested {
            Some(r) => (
                (cmd.target.translation.vector - r.translation.vector) / dt,
                (cmd.target.rotation * r.rotation.inverse()).scaled_axis() / dt,
            ),
            None => (Vector3::zeros(), Vector3::zeros()),
        };
        let gap = cmd.target.translation.vector - from.translation.vector;
        let (step, v, a) = profile_step(
            gap,
            target_velocity,
            track.velocity,
            track.acceleration,
            dt,
            linear,
        );
        let turn_gap = (cmd.target.rotation * from.rotation.inverse()).scaled_axis();
        let (turn, w, alpha) = profile_step(
            turn_gap,
            target_turn,
            track.angular_velocity,
            track.angular_acceleration,
            dt,
            angular,
        );
        // The profile's step is always what is sent; a micrometre or a microradian off the request
        // is its rounding, not a reshaped command.
        if (step - gap).norm() > 1e-6 || (turn - turn_gap).norm() > 1e-6 {
            self.adjusted.motion += 1;
        }
        cmd.target.translation.vector = from.translation.vector + step;
        cmd.target.rotation = UnitQuaternion::from_scaled_axis(turn) * from.rotation;
        (
            track.velocity,
            track.acceleration,
            track.angular_velocity,
            track.angular_acceleration,
        ) = (v, a, w, alpha);
    }

    fn limit_cone(&mut self, i: usize, cmd: &mut ArmCommand) -> Moved {
        let Some(max_tilt) = self.cones.get(i).copied().flatten() else {
            return Moved::NONE;
        };
        let axis = cmd.target.rotation * Vector3::z();
        let tilt = axis.z.clamp(-1.0, 1.0).acos();
        if tilt <= max_tilt {
            return Moved::NONE;
        }
        let about = axis.cross(&Vector3::z());
        let about = if about.norm() > 1e-9 {
            about.normalize()
        } else {
            // Upside down: any horizontal axis turns it back.
            Vector3::x()
        };
        cmd.target.rotation =
            UnitQuaternion::from_scaled_axis(about * (tilt - max_tilt)) * cmd.target.rotation;
        self.adjusted.cone += 1;
        Moved::ROTATION
    }

    fn keep_apart(&mut self, i: usize, cmd: &mut ArmCommand, obs: &Observation) -> Moved {
        let min = self.limits.min_tool_separation;
        if min <= 0.0 {
            return Moved::NONE;
        }
        let mut moved = false;
        for (j, other) in obs.arms.iter().enumerate() {
            if j == i {
                continue;
            }
            let centre = other.pose.translation.vector;
            let d = cmd.target.translation.vector - centre;
            if d.norm() >= min {
                continue;
            }
            let out = if d.norm() > 1e-9 {
                d.normalize()
            } else {
                let own = obs.arms[i].pose.translation.vector - centre;
                if own.norm() > 1e-9 {
                    own.normalize()
                } else {
                    Vector3::z()
                }
            };
            cmd.target.translation.vector = centre + out * min;
            moved = true;
        }
        if !moved {
            return Moved::NONE;
        }
        self.adjusted.separation += 1;
        // Pushed out of another tool's sphere, the target must still be in the workspace.
        self.clamp_to_workspace(cmd);
        Moved::TRANSLATION
    }

    fn limit_tracking(&mut self, cmd: &mut ArmCommand, state: &ArmState) -> Moved {
        let l = &self.limits;
        let mut moved = Moved::NONE;
        let here = state.pose.translation.vector;
        let ahead = cmd.target.translation.vector - here;
        if ahead.norm() > l.max_tracking_error {
            cmd.target.translation.vector = here + ahead * (l.max_tracking_error / ahead.norm());
            moved.translation = true;
        }
        let angle = state.pose.rotation.angle_to(&cmd.target.rotation);
        if angle > l.max_tracking_angle {
            cmd.target.rotation = state
                .pose
                .rotation
                .slerp(&cmd.target.rotation, l.max_tracking_angle / angle);
            moved.rotation = true;
        }
        if moved.any() {
            self.adjusted.tracking += 1;
        }
        moved
    }

    fn guard_breakthrough(&mut self, i: usize, cmd: &mut ArmCommand, state: &ArmState) -> Moved {
        let ahead = cmd.target.translation.vector - state.pose.translation.vector;
        if ahead.norm() < 1e-6 {
            return Moved::NONE;
        }
        let towards =
            Vector3::new(state.twist[0], state.twist[1], state.twist[2]).dot(&ahead.normalize());
        let setpoint_speed = self.tracks[i].velocity.norm();
        if towards - setpoint_speed <= self.limits.max_velocity_error {
            return Moved::NONE;
        }
        cmd.target.translation = state.pose.translation;
        cmd.feedforward.force = Vector3::zeros();
        self.adjusted.breakthrough += 1;
        Moved::TRANSLATION
    }

    fn guard_force(&mut self, cmd: &mut ArmCommand, state: &ArmState) -> Moved {
        let l = &self.limits;
        let measured = state.wrench.force.norm();
        let band = l.max_force * (1.0 - l.force_guard);
        let allowed = l.max_force * ((l.max_force - measured) / band).clamp(0.0, 1.0);
        let here = state.pose.translation.vector;
        let ahead = cmd.target.translation.vector - here;
        let asked = spring(&cmd.stiffness, &ahead) + cmd.feedforward.force;
        let n = asked.norm();
        if n <= allowed {
            return Moved::NONE;
        }
        let s = allowed / n;
        cmd.target.translation.vector = here + ahead * s;
        cmd.feedforward.force *= s;
        self.adjusted.force += 1;
        Moved::TRANSLATION
    }

    fn limit_torque_rate(
        &mut self,
        cmd: &mut ArmCommand,
        previous: &ArmCommand,
        state: &ArmState,
        jacobian: &sous_api::Jacobian,
        dt: f64,
    ) -> Moved {
        // The change the command makes, at the same measured state: the arm's own motion changes the
        // torque too, but that is physics, not a command. Both ways: a torque that drops at once
        // is a jolt too. The guards come after this stage, so a reduction they demand is immediate.
        let change = jacobian.transpose() * (wrench_of(cmd, state) - wrench_of(previous, state));
        let largest = change.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let step = self.limits.max_joint_torque_rate * dt;
        if largest <= step {
            return Moved::NONE;
        }
        let s = step / largest;
        let p = &previous.target.translation.vector;
        cmd.target.translation.vector = p + (cmd.target.translation.vector - p) * s;
        cmd.target.rotation = previous.target.rotation.slerp(&cmd.target.rotation, s);
        let f = previous.feedforward;
        cmd.feedforward.force = f.force + (cmd.feedforward.force - f.force) * s;
        cmd.feedforward.torque = f.torque + (cmd.feedforward.torque - f.torque) * s;
        for (k, k0) in cmd.stiffness.iter_mut().zip(previous.stiffness) {
            *k = k0 + (*k - k0) * s;
        }
        self.adjusted.torque_rate += 1;
        Moved::BOTH
    }
}

/// Scales the command's wrench so that its joint torques (`Jᵀ w`) stay within the joints' effort
/// limits, and holds the tool where it is when the command would push a joint that is within
/// `margin` of a limit further toward it. Returns whether it changed the command.
fn limit_joints(
    cmd: &mut ArmCommand,
    state: &ArmState,
    jacobian: &sous_api::Jacobian,
    joints: &[JointInfo],
    margin: f64,
) -> bool {
    let tau = jacobian.transpose() * wrench_of(cmd, state);
    let mut scale: f64 = 1.0;
    let mut toward_limit = false;
    for ((limit, t), q) in joints.iter().zip(tau.iter()).zip(&state.q) {
        if t.abs() > limit.effort {
            scale = scale.min(limit.effort / t.abs());
        }
        toward_limit |=
            (*q > limit.upper - margin && *t > 0.0) || (*q < limit.lower + margin && *t < 0.0);
    }
    if toward_limit {
        // Pushing a joint into its limit: hold the tool where it is instead.
        scale = 0.0;
    }
    if scale >= 1.0 {
        return false;
    }
    scale_wrench(cmd, state, scale);
    true
}

/// Time constant (s) with which a setpoint closes its last millimetre to a standing target.
const CLOSING_TIME_CONSTANT: f64 = 0.005;

/// One step of a setpoint profile: the setpoint, `gap` short of the target, follows a target that moves
/// at `target_velocity` and closes its lag behind it, with its speed, acceleration and jerk within
/// `rates`. It closes the lag no faster than it could brake to a stop (at most √(a d) at distance d)
/// and exponentially at the end, which keeps it from overshooting and ringing about a standing
/// target. Returns the step and
/// the new velocity and acceleration.
fn profile_step(
    gap: Vector3<f64>,
    target_velocity: Vector3<f64>,
    velocity: Vector3<f64>,
    acceleration: Vector3<f64>,
    dt: f64,
    rates: Rates,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let target_velocity = cap(target_velocity, rates.speed);
    // The lag behind where the target was: what is left once the target's own motion is followed.
    let lag = gap - target_velocity * dt;
    let d = lag.norm();
    // Far from the target, close at the speed from which half the acceleration limit brakes to a
    // stop in the distance left (the other half absorbs the jerk limit's delay); near it, close the
    // lag exponentially. A deadbeat step instead would demand more than the limits allow, and the
    // setpoint would ring about the target.
    let time_constant = CLOSING_TIME_CONSTANT.max(2.0 * dt);
    let closing = if d > 0.0 {
        lag * ((d / time_constant).min((rates.acceleration * d).sqrt()) / d)
    } else {
        Vector3::zeros()
    };
    let wanted = cap(target_velocity + closing, rates.speed);
    // Ask for no more acceleration than the jerk limit can take back to zero by the time the
    // velocity change is made (√(j Δv), half the continuous bound, for the discrete steps), so
    // that reaching a speed never ends in a jerk.
    let change = wanted - velocity;
    let wanted_acceleration = cap(change / dt, (rates.jerk * change.norm()).sqrt());
    let jerk = cap((wanted_acceleration - acceleration) / dt, rates.jerk);
    let a = cap(acceleration + jerk * dt, rates.acceleration);
    let v = cap(velocity + a * dt, rates.speed);
    (v * dt, v, (v - velocity) / dt)
}

fn cap(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max { v * (max / n) } else { v }
}

/// Caps a push at `max` and its change at `step` per cycle, except a change toward zero along the
/// previous push (less push is always allowed). Returns whether it changed.
fn limit_push(
    push: &mut Vector3<f64>,
    previous: Option<Vector3<f64>>,
    max: f64,
    step: f64,
) -> bool {
    let original = *push;
    *push = cap(*push, max);
    if let Some(prev) = previous {
        let change = *push - prev;
        let lessening = push.norm() <= prev.norm()
            && push.cross(&prev).norm() <= 1e-9 * prev.norm().max(1.0)
            && push.dot(&prev) >= 0.0;
        if change.norm() > step && !lessening {
            *push = prev + change * (step / change.norm());
        }
    }
    *push != original
}

fn spring(stiffness: &[f64; 6], ahead: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        stiffness[0] * ahead.x,
        stiffness[1] * ahead.y,
        stiffness[2] * ahead.z,
    )
}

/// The static wrench a command asks of the arm at a measured state: `K (x_d − x) + f_ff`, linear
/// then angular, world frame.
fn wrench_of(cmd: &ArmCommand, state: &ArmState) -> Vector6<f64> {
    let f = spring(
        &cmd.stiffness,
        &(cmd.target.translation.vector - state.pose.translation.vector),
    ) + cmd.feedforward.force;
    let e = (cmd.target.rotation * state.pose.rotation.inverse()).scaled_axis();
    let m = Vector3::new(
        cmd.stiffness[3] * e.x,
        cmd.stiffness[4] * e.y,
        cmd.stiffness[5] * e.z,
    ) + cmd.feedforward.torque;
    Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
}

/// Scales the wrench a command asks for by `s`: the target toward the measured pose, the push down.
fn scale_wrench(cmd: &mut ArmCommand, state: &ArmState, s: f64) {
    let here = state.pose.translation.vector;
    cmd.target.translation.vector = here + (cmd.target.translation.vector - here) * s;
    cmd.target.rotation = state.pose.rotation.slerp(&cmd.target.rotation, s);
    cmd.feedforward.force *= s;
    cmd.feedforward.torque *= s;
}

#[cfg(test)]
mod tests;
