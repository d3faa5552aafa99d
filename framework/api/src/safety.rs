//! The limits of the safety envelope, as a robot's setup file states them.
//!
//! They live in the lean API so that a backend can read them from its own setup file and enforce
//! them on its side too (the real robot's collision thresholds), while the framework's envelope
//! enforces them on every command.

use serde::{Deserialize, Serialize};

/// The limits of the safety envelope.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyLimits {
    /// Largest measured force magnitude (N) on any tool before the run stops.
    pub max_force: f64,
    /// Largest speed (m/s) at which a commanded target may move.
    pub max_speed: f64,
    /// Largest translational stiffness (N/m) a skill may command.
    pub max_stiffness: f64,
    /// Largest feed-forward force magnitude (N) a skill may command.
    pub max_push: f64,
    /// Largest rotational stiffness (Nm/rad) a skill may command.
    pub max_rotational_stiffness: f64,
    /// Largest feed-forward torque magnitude (Nm) a skill may command.
    pub max_push_torque: f64,
    /// Largest angular speed (rad/s) at which a commanded target orientation may turn.
    pub max_angular_speed: f64,
    /// The workspace box (world frame, m): lower corner.
    pub workspace_min: (f64, f64, f64),
    /// The workspace box (world frame, m): upper corner.
    pub workspace_max: (f64, f64, f64),
    /// Oldest acceptable wrench sample (s) before the stream counts as stalled.
    pub max_wrench_age: f64,
    /// Longest run of exact zeros (s) on a microphone channel before it counts as dropped out.
    pub max_mic_silence: f64,
}

impl Default for SafetyLimits {
    fn default() -> Self {
        SafetyLimits {
            max_force: 60.0,
            max_speed: 0.25,
            max_stiffness: 3000.0,
            max_push: 40.0,
            max_rotational_stiffness: 300.0,
            max_push_torque: 5.0,
            max_angular_speed: 1.5,
            workspace_min: (-1.5, -1.5, -0.1),
            workspace_max: (1.5, 1.5, 1.5),
            max_wrench_age: 0.05,
            max_mic_silence: 0.05,
        }
    }
}

impl SafetyLimits {
    /// Checks that the limits make sense.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("max_force", self.max_force),
            ("max_speed", self.max_speed),
            ("max_stiffness", self.max_stiffness),
            ("max_push", self.max_push),
            ("max_rotational_stiffness", self.max_rotational_stiffness),
            ("max_push_torque", self.max_push_torque),
            ("max_angular_speed", self.max_angular_speed),
            ("max_wrench_age", self.max_wrench_age),
            ("max_mic_silence", self.max_mic_silence),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "safety limit `{name}` must be a positive number, found {v}"
                ));
            }
        }
        let (lo, hi) = (self.workspace_min, self.workspace_max);
        if !(lo.0 < hi.0 && lo.1 < hi.1 && lo.2 < hi.2) {
            return Err(
                "safety `workspace_min` must be below `workspace_max` on every axis".into(),
            );
        }
        Ok(())
    }
}
