//! The 1 kHz control law of one arm: Cartesian impedance, nullspace posture, then the part of the
//! safety envelope that must act every millisecond (torque and torque-rate limits, a bounded
//! spring, a stalled executor, an excessive external force).
//!
//! Everything here runs inside franka-rs's control callback, so nothing allocates, locks or
//! blocks: fixed-size nalgebra matrices, plain numbers. The test module's counting allocator
//! holds the callback to that.

use nalgebra::{Isometry3, Matrix6, SMatrix, SVector, Vector3, Vector6};
use sous_api::ARM_JOINTS;

/// A tool Jacobian (linear rows, then angular) of one arm.
pub type BaseJacobian = SMatrix<f64, 6, ARM_JOINTS>;
/// A vector of joint values.
pub type Joints = SVector<f64, ARM_JOINTS>;

/// What the executor asks of an arm, in the world frame; written by the executor's thread,
/// read by the control callback through a lock-free slot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setpoint {
    /// Hold the tool where it was when this arrived (the start of a run, a stop, a failure of the
    /// other arm).
    HoldHere,
    /// Track an impedance target.
    Track(Target),
}

/// An impedance target in the world frame, as the executor's command states it (a diagonal
/// stiffness along the world's axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// Target tool pose.
    pub pose: Isometry3<f64>,
    /// Stiffness per axis: x, y, z (N/m), rx, ry, rz (Nm/rad).
    pub stiffness: [f64; 6],
    /// Damping ratio ζ: D = 2ζ√K.
    pub damping_ratio: f64,
    /// Feed-forward wrench (N, Nm), world frame.
    pub feedforward: [f64; 6],
    /// Incremented by the executor each cycle, so the callback sees a stalled executor.
    pub sequence: u64,
}

/// The measured state of an arm as the control law needs it, in the world frame (the robot's
/// base-frame values turned by the arm's base pose).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawInput {
    /// Joint positions (rad).
    pub q: [f64; ARM_JOINTS],
    /// Joint velocities (rad/s).
    pub dq: [f64; ARM_JOINTS],
    /// Tool pose.
    pub pose: Isometry3<f64>,
    /// Tool Jacobian (the robot model's zero Jacobian at the end-effector frame).
    pub jacobian: BaseJacobian,
    /// Coriolis torques (Nm) from the robot's model.
    pub coriolis: [f64; ARM_JOINTS],
    /// The external wrench on the tool (N, Nm): what the environment exerts on it.
    pub external: [f64; 6],
}

/// The limits the callback enforces, from the URDF and the setup file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawLimits {
    /// Largest joint torque (Nm) per joint: the URDF's effort limit.
    pub effort: [f64; ARM_JOINTS],
    /// Largest change of a joint torque (Nm/s): the setup's `max_joint_torque_rate`.
    pub max_torque_rate: f64,
    /// Largest spring stretch (m): the setup's `max_tracking_error`.
    pub max_tracking_error: f64,
    /// Largest rotational spring stretch (rad): the setup's `max_tracking_angle`.
    pub max_tracking_angle: f64,
    /// Largest stiffness (N/m) and rotational stiffness (Nm/rad).
    pub max_stiffness: [f64; 2],
    /// Largest feed-forward force (N) and torque (Nm).
    pub max_push: [f64; 2],
    /// A measured force above it (N) makes the arm hold where it is.
    pub max_force: f64,
    /// Nullspace posture stiffness (Nm/rad).
    pub nullspace_stiffness: f64,
    /// Nullspace rest posture (rad).
    pub rest: [f64; ARM_JOINTS],
    /// Cycles without a new setpoint after which the arm holds where it is.
    pub max_setpoint_age_cycles: u32,
}

/// Why the callback made the arm hold, or reshaped a command; counted, and latched where it holds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LawFlags {
    /// Joint torques clamped to the URDF's effort limit this cycle.
    pub effort_clamped: bool,
    /// Joint torques clamped to the torque-rate limit this cycle.
    pub rate_clamped: bool,
    /// The spring stretch was bounded this cycle.
    pub stretch_bounded: bool,
    /// The executor's setpoints stopped arriving: holding.
    pub stalled: bool,
    /// The measured force passed the limit: holding.
    pub overforce: bool,
}

/// The torques of the Cartesian impedance law, before any limit:
///
/// ```text
/// τ = Jᵀ (K e − D ẋ + f_ff) + N (k_n (q_rest − q) − 2√k_n q̇) + coriolis,   D = 2ζ√K,  ẋ = J q̇
/// N = I − Jᵀ (J⁺)ᵀ,   J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹
/// ```
///
/// with `e` the pose error `target ⊖ pose` (translation, then the rotation vector of
/// `R_target R_poseᵀ`). Gravity is compensated by the robot itself.
pub fn impedance_torques(
    input: &LawInput,
    target: &Target,
    nullspace_stiffness: f64,
    rest: &[f64; ARM_JOINTS],
) -> Joints {
    let e = sous_kinematics::pose_error(&input.pose, &target.pose);
    impedance_torques_for_error(input, target, &e, nullspace_stiffness, rest)
}

/// [`impedance_torques`] for a given pose error (the envelope bounds it first).
fn impedance_torques_for_error(
    input: &LawInput,
    target: &Target,
    e: &Vector6<f64>,
    nullspace_stiffness: f64,
    rest: &[f64; ARM_JOINTS],
) -> Joints {
    let j = &input.jacobian;
    let dq = Joints::from(input.dq);
    let xdot = j * dq;
    let mut wrench = Vector6::zeros();
    for i in 0..6 {
        let k = target.stiffness[i];
        let d = 2.0 * target.damping_ratio * k.sqrt();
        wrench[i] = k * e[i] - d * xdot[i] + target.feedforward[i];
    }
    let mut tau = j.transpose() * wrench + Joints::from(input.coriolis);
    if nullspace_stiffness > 0.0 {
        let q = Joints::from(input.q);
        let posture = (Joints::from(*rest) - q) * nullspace_stiffness
            - dq * (2.0 * nullspace_stiffness.sqrt());
        tau += nullspace_projector(j) * posture;
    }
    tau
}

/// `N = I − Jᵀ (J⁺)ᵀ` with the damped pseudoinverse; the identity's complement of the task space.
fn nullspace_projector(j: &BaseJacobian) -> SMatrix<f64, ARM_JOINTS, ARM_JOINTS> {
    const DAMPING: f64 = 0.001;
    let jjt = j * j.transpose() + Matrix6::identity() * (DAMPING * DAMPING);
    let identity = SMatrix::<f64, ARM_JOINTS, ARM_JOINTS>::identity();
    match jjt.cholesky() {
        // (J⁺)ᵀ = (J Jᵀ + λ²I)⁻¹ J, so N = I − Jᵀ (J Jᵀ + λ²I)⁻¹ J.
        Some(c) => identity - j.transpose() * c.solve(j),
        // Only non-finite input fails: project nothing rather than something wrong.
        None => SMatrix::zeros(),
    }
}

/// The control law of one arm with its per-cycle envelope and the state it keeps between cycles.
#[derive(Debug, Clone)]
pub struct ArmLaw {
    limits: LawLimits,
    /// The torques sent last cycle, for the rate limit; `None` before the first.
    previous: Option<Joints>,
    /// The pose held while holding, latched when holding began.
    hold: Option<Isometry3<f64>>,
    last_sequence: u64,
    cycles_since_new: u32,
    latched: LawFlags,
}

impl ArmLaw {
    /// A law with its limits, holding until its first target.
    pub fn new(limits: LawLimits) -> Self {
        ArmLaw {
            limits,
            previous: None,
            hold: None,
            last_sequence: u64::MAX,
            cycles_since_new: 0,
            latched: LawFlags::default(),
        }
    }

    /// The flags that make the arm hold until the run ends (a stall, an excessive force).
    pub fn latched(&self) -> LawFlags {
        self.latched
    }

    /// The torques (Nm) to send this cycle, `dt` seconds after the previous one (franka-rs's
    /// period: 1 ms, more when packets were lost), and what the envelope did.
    pub fn torques(
        &mut self,
        input: &LawInput,
        setpoint: &Setpoint,
        dt: f64,
    ) -> ([f64; ARM_JOINTS], LawFlags) {
        let mut flags = LawFlags::default();
        let force = Vector3::new(input.external[0], input.external[1], input.external[2]);
        if force.norm() > self.limits.max_force {
            self.latched.overforce = true;
        }
        let target = match setpoint {
            Setpoint::Track(t) => {
                if t.sequence != self.last_sequence {
                    self.last_sequence = t.sequence;
                    self.cycles_since_new = 0;
                } else {
                    self.cycles_since_new = self.cycles_since_new.saturating_add(1);
                    if self.cycles_since_new > self.limits.max_setpoint_age_cycles {
                        self.latched.stalled = true;
                    }
                }
                Some(t)
            }
            Setpoint::HoldHere => None,
        };
        let holding = target.is_none() || self.latched.stalled || self.latched.overforce;
        let target = match (holding, target) {
            (false, Some(t)) => {
                self.hold = None;
                self.bounded(t)
            }
            _ => {
                let pose = *self.hold.get_or_insert(input.pose);
                hold_target(pose)
            }
        };
        let mut e = sous_kinematics::pose_error(&input.pose, &target.pose);
        flags.stretch_bounded = bound_error(
            &mut e,
            self.limits.max_tracking_error,
            self.limits.max_tracking_angle,
        );
        let mut tau = impedance_torques_for_error(
            input,
            &target,
            &e,
            self.limits.nullspace_stiffness,
            &self.limits.rest,
        );
        for (i, t) in tau.iter_mut().enumerate() {
            let limit = self.limits.effort[i];
            if !t.is_finite() {
                *t = 0.0;
            }
            if t.abs() > limit {
                *t = t.clamp(-limit, limit);
                flags.effort_clamped = true;
            }
        }
        // The first cycle is rate limited against zero: the robot's own torque before a torque
        // motion starts is its gravity compensation, which is not part of the command.
        let previous = self.previous.unwrap_or_else(Joints::zeros);
        let step = self.limits.max_torque_rate * dt.clamp(0.0, 0.1);
        for (t, p) in tau.iter_mut().zip(previous.iter()) {
            let lo = p - step;
            let hi = p + step;
            if *t < lo || *t > hi {
                *t = t.clamp(lo, hi);
                flags.rate_clamped = true;
            }
        }
        self.previous = Some(tau);
        flags.stalled = self.latched.stalled;
        flags.overforce = self.latched.overforce;
        (tau.into(), flags)
    }

    /// The target with its stiffness and feed-forward bounded by the setup's limits (the
    /// executor's envelope has already shaped it; this guards the callback on its own).
    fn bounded(&self, t: &Target) -> Target {
        let mut t = *t;
        let [kt, kr] = self.limits.max_stiffness;
        for (i, k) in t.stiffness.iter_mut().enumerate() {
            let max = if i < 3 { kt } else { kr };
            *k = if k.is_finite() {
                k.clamp(0.0, max)
            } else {
                0.0
            };
        }
        if !t.damping_ratio.is_finite() {
            t.damping_ratio = 1.0;
        }
        t.damping_ratio = t.damping_ratio.clamp(0.0, 4.0);
        let [fmax, tmax] = self.limits.max_push;
        for (i, f) in t.feedforward.iter_mut().enumerate() {
            let max = if i < 3 { fmax } else { tmax };
            *f = if f.is_finite() {
                f.clamp(-max, max)
            } else {
                0.0
            };
        }
        t
    }
}

/// A hold at `pose`: the default stiffness, no feed-forward.
fn hold_target(pose: Isometry3<f64>) -> Target {
    let t = sous_api::motion::DEFAULT_TRANSLATIONAL_STIFFNESS;
    let r = sous_api::motion::DEFAULT_ROTATIONAL_STIFFNESS;
    Target {
        pose,
        stiffness: [t, t, t, r, r, r],
        damping_ratio: 1.0,
        feedforward: [0.0; 6],
        sequence: 0,
    }
}

/// Scales the translational and rotational parts of a pose error down to their bounds; whether it
/// had to.
fn bound_error(e: &mut Vector6<f64>, max_translation: f64, max_rotation: f64) -> bool {
    let mut bounded = false;
    for (range, max) in [(0..3, max_translation), (3..6, max_rotation)] {
        let n = e.rows(range.start, 3).norm();
        if n > max {
            let s = max / n;
            for i in range {
                e[i] *= s;
            }
            bounded = true;
        }
        if !n.is_finite() {
            e.fill(0.0);
            bounded = true;
        }
    }
    bounded
}

#[cfg(test)]
mod tests;
