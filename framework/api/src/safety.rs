//! The limits of the safety envelope, as a robot's setup file states them.
//!
//! They live in the lean API so that a backend can read them from its own setup file and enforce
//! them on its side too (the real robot's collision thresholds), while the framework's envelope
//! enforces them on every command.
//!
//! Every limit must be stated in the setup file: there are no defaults in code, and a missing one is
//! an error that names it. [`SafetyLimits::validate`] also refuses limits looser than the Panda's own
//! (libfranka's Cartesian and joint limits, `reference/panda.md` §2–3) or outside a physical range.

use crate::backend::BackendInfo;
use serde::{Deserialize, Serialize};

/// A cone the tool's z axis must stay in: the knife's blade kept upright.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolCone {
    /// The arm whose tool is kept in the cone (its name in the setup file).
    pub arm: String,
    /// Largest angle (rad) between the tool's z axis and the world's z axis.
    pub max_tilt: f64,
}

/// The limits of the safety envelope, every one stated by the robot's setup file.
///
/// Limits on a *setpoint* (speed, acceleration, jerk) shape the impedance target a skill commands;
/// limits on *effort* (stiffness, push, force, torque) bound what the arm may do with it. Units: m, s,
/// rad, N, Nm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyLimits {
    /// Largest measured force magnitude (N) on any tool before the run stops.
    pub max_force: f64,
    /// Fraction of `max_force` above which the envelope reduces the commanded force, linearly to zero
    /// at `max_force`, so that a stiff object stalls the tool below the limit.
    pub force_guard: f64,
    /// Largest speed (m/s) of a commanded target.
    pub max_speed: f64,
    /// Largest acceleration (m/s²) of a commanded target.
    pub max_acceleration: f64,
    /// Largest jerk (m/s³) of a commanded target.
    pub max_jerk: f64,
    /// Largest angular speed (rad/s) of a commanded target orientation.
    pub max_angular_speed: f64,
    /// Largest angular acceleration (rad/s²) of a commanded target orientation.
    pub max_angular_acceleration: f64,
    /// Largest angular jerk (rad/s³) of a commanded target orientation.
    pub max_angular_jerk: f64,
    /// Farthest (m) a target may run ahead of the measured tool position.
    pub max_tracking_error: f64,
    /// Largest angle (rad) between a target orientation and the measured one.
    pub max_tracking_angle: f64,
    /// Largest excess (m/s) of the tool's measured speed toward its target over the target's own speed
    /// before the motion counts as a breakthrough (the knife through the food) and the target is
    /// brought back to the tool.
    pub max_velocity_error: f64,
    /// Smallest translational stiffness (N/m) on any axis.
    pub min_stiffness: f64,
    /// Largest translational stiffness (N/m) on any axis.
    pub max_stiffness: f64,
    /// Fastest rise (N/m per s) of a translational stiffness.
    pub max_stiffness_rate: f64,
    /// Smallest rotational stiffness (Nm/rad) on any axis.
    pub min_rotational_stiffness: f64,
    /// Largest rotational stiffness (Nm/rad) on any axis.
    pub max_rotational_stiffness: f64,
    /// Fastest rise (Nm/rad per s) of a rotational stiffness.
    pub max_rotational_stiffness_rate: f64,
    /// Smallest damping ratio ζ.
    pub min_damping_ratio: f64,
    /// Largest damping ratio ζ.
    pub max_damping_ratio: f64,
    /// Largest feed-forward force magnitude (N).
    pub max_push: f64,
    /// Fastest change (N/s) of the feed-forward force, except toward zero.
    pub max_push_rate: f64,
    /// Largest feed-forward torque magnitude (Nm).
    pub max_push_torque: f64,
    /// Fastest change (Nm/s) of the feed-forward torque, except toward zero.
    pub max_push_torque_rate: f64,
    /// The workspace box (world frame, m): lower corner.
    pub workspace_min: (f64, f64, f64),
    /// The workspace box (world frame, m): upper corner.
    pub workspace_max: (f64, f64, f64),
    /// Smallest distance (m) between the tool frames of two arms.
    pub min_tool_separation: f64,
    /// Tools kept within a cone about the world's z axis.
    pub tool_cones: Vec<ToolCone>,
    /// Distance (rad or m) from a joint's limit within which the envelope lets no command push the
    /// joint further toward it.
    pub joint_position_margin: f64,
    /// Fastest change (Nm/s) of the joint torque a command asks for (the Panda's `dtau_max`).
    pub max_joint_torque_rate: f64,
    /// Oldest acceptable wrench sample (s) before the stream counts as stalled.
    pub max_wrench_age: f64,
    /// Longest run of exact zeros (s) on a microphone channel before it counts as dropped out.
    pub max_mic_silence: f64,
}

/// One limit's accepted range: `(name, value, lowest, highest, unit, why the highest)`.
type Range = (&'static str, f64, f64, f64, &'static str, &'static str);

impl SafetyLimits {
    /// Limits for tests and examples: those of `robots/sim.ron` but for its workspace (here a 2 m box
    /// about the origin) and its knife cone (none). A setup file never falls back on them.
    pub fn reference() -> SafetyLimits {
        SafetyLimits {
            max_force: 50.0,
            force_guard: 0.8,
            max_speed: 0.25,
            max_acceleration: 5.0,
            max_jerk: 2500.0,
            max_angular_speed: 1.0,
            max_angular_acceleration: 10.0,
            max_angular_jerk: 5000.0,
            max_tracking_error: 0.06,
            max_tracking_angle: 0.3,
            max_velocity_error: 0.05,
            min_stiffness: 50.0,
            max_stiffness: 3000.0,
            max_stiffness_rate: 20000.0,
            min_rotational_stiffness: 5.0,
            max_rotational_stiffness: 300.0,
            max_rotational_stiffness_rate: 2000.0,
            min_damping_ratio: 0.5,
            max_damping_ratio: 2.0,
            max_push: 30.0,
            max_push_rate: 200.0,
            max_push_torque: 5.0,
            max_push_torque_rate: 50.0,
            workspace_min: (-1.0, -1.0, -0.05),
            workspace_max: (1.0, 1.0, 1.0),
            min_tool_separation: 0.01,
            tool_cones: Vec::new(),
            joint_position_margin: 0.05,
            max_joint_torque_rate: 1000.0,
            max_wrench_age: 0.05,
            max_mic_silence: 0.05,
        }
    }

    /// Every scalar limit with its accepted range. The highest values are the Panda's own limits
    /// (libfranka) where it has one: the envelope is never looser than the robot's controller.
    #[rustfmt::skip]
    fn ranges(&self) -> [Range; 29] {
        [
            ("max_force", self.max_force, 1.0, 150.0, "N", "beyond the Panda's sensing range"),
            ("force_guard", self.force_guard, 0.3, 0.95, "", "a fraction of max_force"),
            ("max_speed", self.max_speed, 0.001, 1.7, "m/s", "libfranka's translational velocity"),
            ("max_acceleration", self.max_acceleration, 0.01, 13.0, "m/s²", "libfranka's"),
            ("max_jerk", self.max_jerk, 1.0, 6500.0, "m/s³", "libfranka's"),
            ("max_angular_speed", self.max_angular_speed, 0.001, 2.5, "rad/s", "libfranka's"),
            ("max_angular_acceleration", self.max_angular_acceleration, 0.01, 25.0, "rad/s²", "libfranka's"),
            ("max_angular_jerk", self.max_angular_jerk, 1.0, 12500.0, "rad/s³", "libfranka's"),
            ("max_tracking_error", self.max_tracking_error, 0.001, 0.2, "m", "a target out of the tool's reach"),
            ("max_tracking_angle", self.max_tracking_angle, 0.001, 1.0, "rad", "a target out of the tool's reach"),
            ("max_velocity_error", self.max_velocity_error, 0.001, 1.0, "m/s", "no longer a guard"),
            ("min_stiffness", self.min_stiffness, 1.0, 5000.0, "N/m", "the largest stiffness"),
            ("max_stiffness", self.max_stiffness, 1.0, 5000.0, "N/m", "the Panda's Cartesian impedance range"),
            ("max_stiffness_rate", self.max_stiffness_rate, 1.0, 1.0e6, "N/m/s", "no longer a rate limit"),
            ("min_rotational_stiffness", self.min_rotational_stiffness, 0.1, 500.0, "Nm/rad", "the largest"),
            ("max_rotational_stiffness", self.max_rotational_stiffness, 0.1, 500.0, "Nm/rad", "the Panda's range"),
            ("max_rotational_stiffness_rate", self.max_rotational_stiffness_rate, 0.1, 1.0e5, "Nm/rad/s", "no longer a rate limit"),
            ("min_damping_ratio", self.min_damping_ratio, 0.1, 4.0, "", "an overdamped arm"),
            ("max_damping_ratio", self.max_damping_ratio, 0.1, 4.0, "", "an overdamped arm"),
            ("max_push", self.max_push, 0.0, 150.0, "N", "the force limit's range"),
            ("max_push_rate", self.max_push_rate, 0.1, 1.0e4, "N/s", "no longer a rate limit"),
            ("max_push_torque", self.max_push_torque, 0.0, 12.0, "Nm", "the Panda's wrist joint torque"),
            ("max_push_torque_rate", self.max_push_torque_rate, 0.1, 1.0e3, "Nm/s", "the Panda's dtau_max"),
            ("min_tool_separation", self.min_tool_separation, 0.0, 1.0, "m", "arms that could never work together"),
            ("joint_position_margin", self.joint_position_margin, 0.0, 0.5, "rad", "a joint range the Panda could not use"),
            ("max_joint_torque_rate", self.max_joint_torque_rate, 1.0, 1000.0, "Nm/s", "the Panda's dtau_max"),
            ("max_wrench_age", self.max_wrench_age, 0.0005, 0.5, "s", "a stale wrench that hides a collision"),
            ("max_mic_silence", self.max_mic_silence, 0.001, 1.0, "s", "a dropout that hides a contact"),
            ("workspace extent", self.workspace_extent(), 0.0, 3.0, "m", "larger than two Pandas can reach"),
        ]
    }

    fn workspace_extent(&self) -> f64 {
        let (lo, hi) = (self.workspace_min, self.workspace_max);
        [hi.0 - lo.0, hi.1 - lo.1, hi.2 - lo.2]
            .into_iter()
            .fold(0.0, f64::max)
    }

    /// Checks that every limit is a finite number in its range and no looser than the Panda's own.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v, lo, hi, unit, why) in self.ranges() {
            if !(v.is_finite() && v >= lo && v <= hi) {
                let unit = if unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                };
                return Err(format!(
                    "safety limit `{name}` must be between {lo} and {hi}{unit} (above {hi}: {why}), found {}",
                    crate::schema::format_float(v)
                ));
            }
        }
        if self.min_stiffness > self.max_stiffness {
            return Err("safety `min_stiffness` is above `max_stiffness`".into());
        }
        if self.min_rotational_stiffness > self.max_rotational_stiffness {
            return Err(
                "safety `min_rotational_stiffness` is above `max_rotational_stiffness`".into(),
            );
        }
        if self.min_damping_ratio > self.max_damping_ratio {
            return Err("safety `min_damping_ratio` is above `max_damping_ratio`".into());
        }
        let (lo, hi) = (self.workspace_min, self.workspace_max);
        let corners = [lo.0, lo.1, lo.2, hi.0, hi.1, hi.2];
        if !corners.iter().all(|v| v.is_finite() && v.abs() <= 3.0) {
            return Err("safety `workspace_min` and `workspace_max` must be finite, within 3 m of the world origin".into());
        }
        if !(lo.0 < hi.0 && lo.1 < hi.1 && lo.2 < hi.2) {
            return Err(
                "safety `workspace_min` must be below `workspace_max` on every axis".into(),
            );
        }
        for cone in &self.tool_cones {
            if !(cone.max_tilt.is_finite() && cone.max_tilt > 0.0 && cone.max_tilt <= 1.5) {
                return Err(format!(
                    "safety `tool_cones`: the cone of arm `{}` must have a `max_tilt` between 0 and 1.5 rad, found {}",
                    cone.arm,
                    crate::schema::format_float(cone.max_tilt)
                ));
            }
        }
        Ok(())
    }

    /// Checks the limits against the robot they are for: every cone names one of its arms, and the
    /// wrench stream may age by at least one of its periods.
    pub fn validate_for(&self, info: &BackendInfo) -> Result<(), String> {
        self.validate()?;
        if info.wrench_rate > 0.0 && self.max_wrench_age < 1.0 / info.wrench_rate {
            return Err(format!(
                "safety `max_wrench_age` ({} s) is shorter than one period of the robot's {} Hz wrench stream: every run would stop",
                crate::schema::format_float(self.max_wrench_age),
                crate::schema::format_float(info.wrench_rate)
            ));
        }
        for cone in &self.tool_cones {
            if info.arm_index(&cone.arm).is_none() {
                let arms: Vec<&str> = info.arms.iter().map(|a| a.name.as_str()).collect();
                return Err(format!(
                    "safety `tool_cones` names arm `{}`, which the robot does not have (it has {})",
                    cone.arm,
                    arms.join(", ")
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_limits_are_valid_and_looser_ones_are_refused() {
        SafetyLimits::reference().validate().expect("valid");
        let mut l = SafetyLimits::reference();
        l.max_speed = 2.0;
        assert!(l.validate().unwrap_err().contains("`max_speed`"));
        let mut l = SafetyLimits::reference();
        l.max_force = f64::NAN;
        assert!(l.validate().unwrap_err().contains("`max_force`"));
        let mut l = SafetyLimits::reference();
        l.max_force = 1e300;
        assert!(l.validate().unwrap_err().contains("`max_force`"));
        let mut l = SafetyLimits::reference();
        l.min_stiffness = 4000.0;
        assert!(l.validate().unwrap_err().contains("min_stiffness"));
    }

    #[test]
    fn a_missing_limit_is_an_error_that_names_it() {
        let text = ron::to_string(&SafetyLimits::reference()).expect("serialize");
        let without = text.replace("max_jerk:2500.0,", "");
        assert_ne!(text, without);
        let err = ron::from_str::<SafetyLimits>(&without).unwrap_err();
        assert!(err.to_string().contains("max_jerk"), "{err}");
    }
}
