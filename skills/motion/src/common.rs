//! What the motion skills share: parameter checks, the minimum-jerk profile, commands built from a
//! translational stiffness, and reading an arm's state from an observation.
//!
//! Each skill declares its parameters as one `#[derive(NodeParams)]` struct; the `arm` and
//! `stiffness` parameters most of them take are ordinary fields there, with this module's
//! [`DEFAULT_STIFFNESS`] as the stiffness default.

use nalgebra::{Isometry3, Vector3};
use sous_api::motion::DEFAULT_ROTATIONAL_STIFFNESS;
use sous_api::{ArmCommand, ArmState, BuildError, NodeError, Observation, TickContext, Wrench};

/// frankapy's default translational stiffness (N/m), the default of every motion skill.
pub const DEFAULT_STIFFNESS: f64 = sous_api::motion::DEFAULT_TRANSLATIONAL_STIFFNESS;

/// Checks a stiffness parameter: finite and positive on every axis.
pub fn check_stiffness(k: (f64, f64, f64)) -> Result<[f64; 3], BuildError> {
    let k = [k.0, k.1, k.2];
    if k.iter().all(|v| v.is_finite() && *v > 0.0) {
        Ok(k)
    } else {
        Err(BuildError::param(
            "stiffness",
            "every stiffness must be a positive number of N/m",
        ))
    }
}

/// Checks that a number parameter is finite and positive.
pub fn positive(name: &str, v: f64, unit: &str) -> Result<f64, BuildError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(BuildError::param(
            name,
            format!("`{name}` must be a positive number of {unit}, found {v}"),
        ))
    }
}

/// Checks a vector parameter: finite components.
pub fn finite_vector(name: &str, v: (f64, f64, f64)) -> Result<Vector3<f64>, BuildError> {
    let v = Vector3::new(v.0, v.1, v.2);
    if v.iter().all(|c| c.is_finite()) {
        Ok(v)
    } else {
        Err(BuildError::param(
            name,
            format!("`{name}` must hold three finite numbers"),
        ))
    }
}

/// The state of `arm` in this cycle's observation.
pub fn arm_state(obs: &Observation, arm: usize) -> Result<&ArmState, NodeError> {
    obs.arms
        .get(arm)
        .ok_or_else(|| NodeError::new(format!("the robot reports no arm with index {arm}")))
}

/// An impedance command to `target` with translational stiffness `k`, the default rotational stiffness
/// and critical damping.
pub fn command(target: Isometry3<f64>, k: [f64; 3]) -> ArmCommand {
    let r = DEFAULT_ROTATIONAL_STIFFNESS;
    ArmCommand {
        target,
        stiffness: [k[0], k[1], k[2], r, r, r],
        damping_ratio: 1.0,
        feedforward: Wrench::zeros(),
        gripper: None,
    }
}

/// Writes `cmd` as the command of `arm`, keeping the gripper command already in the slot (a tong that
/// squeezes keeps squeezing while its arm moves).
pub fn set_command(
    ctx: &mut TickContext<'_>,
    arm: usize,
    mut cmd: ArmCommand,
) -> Result<(), NodeError> {
    if cmd.gripper.is_none() {
        cmd.gripper = ctx.commands.get(arm).and_then(|c| c.gripper);
    }
    ctx.commands.set(arm, cmd)
}

/// `pose` moved by `offset` (world frame), orientation kept.
pub fn translated(pose: &Isometry3<f64>, offset: Vector3<f64>) -> Isometry3<f64> {
    let mut p = *pose;
    p.translation.vector += offset;
    p
}

/// The minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on τ ∈ [0, 1]: zero velocity and acceleration at
/// both ends.
pub fn min_jerk(tau: f64) -> f64 {
    let s = tau.clamp(0.0, 1.0);
    s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
}

/// The peak speed of a minimum-jerk move is 1.875 times its mean speed.
pub const MIN_JERK_PEAK: f64 = 1.875;

/// The duration of a minimum-jerk move over `distance` whose peak speed is `speed`, at least `min`.
pub fn min_jerk_duration(distance: f64, speed: f64, min: f64) -> f64 {
    (MIN_JERK_PEAK * distance / speed).max(min)
}

/// Millimetres, for messages.
pub fn mm(m: f64) -> String {
    format!("{:.1} mm", m * 1e3)
}
