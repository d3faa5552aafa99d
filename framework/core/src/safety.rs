//! The safety envelope: every command passes through it before it reaches the robot, and every
//! observation is checked for sensor failure.
//!
//! Limits come from the robot's setup file (`safety: (…)`), never from constants in code. The envelope
//! clamps what can be clamped without surprise (a target outside the workspace, a target that moves
//! faster than the speed limit, an excessive stiffness or push) and stops the run for what cannot:
//! a measured force above the limit, a non-finite command, a stalled or invalid sensor stream.

use serde::Serialize;
pub use sous_api::SafetyLimits;
use sous_api::nalgebra::Vector3;
use sous_api::{ArmCommand, ArmCommands, BackendInfo, Observation};

/// Why a run was stopped for safety.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SafetyStop {
    /// When (s).
    pub t: f64,
    /// Why, for people.
    pub reason: String,
}

/// What the envelope adjusted in one cycle.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Adjustments {
    /// Targets pulled back into the workspace.
    pub workspace: u32,
    /// Targets slowed to the speed limit.
    pub speed: u32,
    /// Stiffness or push reduced.
    pub effort: u32,
}

/// The envelope's state: the previous targets (for the speed limit) and the sensor watchdogs.
#[derive(Debug, Clone)]
pub struct Envelope {
    limits: SafetyLimits,
    previous: Vec<Option<Vector3<f64>>>,
    mic_zero_run: Vec<usize>,
    audio_rate: f64,
    /// Adjustments made so far.
    pub adjusted: Adjustments,
}

impl Envelope {
    /// An envelope for a backend.
    pub fn new(limits: SafetyLimits, info: &BackendInfo) -> Self {
        Envelope {
            limits,
            previous: vec![None; info.arms.len()],
            mic_zero_run: vec![0; info.mics.len()],
            audio_rate: info.audio_rate,
            adjusted: Adjustments::default(),
        }
    }

    /// The limits in force.
    pub fn limits(&self) -> &SafetyLimits {
        &self.limits
    }

    /// Checks an observation for sensor failure and excessive force.
    pub fn check_observation(&mut self, obs: &Observation) -> Result<(), String> {
        for (i, arm) in obs.arms.iter().enumerate() {
            let finite = arm.q.iter().chain(arm.dq.iter()).all(|v| v.is_finite())
                && arm.pose.translation.vector.iter().all(|v| v.is_finite())
                && arm.wrench.is_finite();
            if !finite {
                return Err(format!(
                    "arm {i} reports a non-finite state or wrench: sensor failure"
                ));
            }
            if obs.t - arm.wrench_t > self.limits.max_wrench_age {
                return Err(format!(
                    "arm {i}'s wrench stream has not updated for {:.0} ms: sensor failure",
                    (obs.t - arm.wrench_t) * 1e3
                ));
            }
            let f = arm.wrench.force.norm();
            if f > self.limits.max_force {
                return Err(format!(
                    "arm {i} measures {f:.1} N, above the {:.1} N safety limit",
                    self.limits.max_force
                ));
            }
        }
        let ch = obs.audio.channels;
        if ch > 0 {
            if !obs.audio.samples.iter().all(|s| s.is_finite()) {
                return Err("a microphone sample is not finite: sensor failure".into());
            }
            let frames = obs.audio.frames();
            for (c, run) in self.mic_zero_run.iter_mut().enumerate().take(ch) {
                let silent = (0..frames).all(|k| obs.audio.samples[k * ch + c] == 0.0);
                *run = if silent { *run + frames } else { 0 };
                if (*run as f64) > self.limits.max_mic_silence * self.audio_rate {
                    return Err(format!(
                        "microphone {c} has dropped out (no signal for {} samples)",
                        *run
                    ));
                }
            }
        }
        Ok(())
    }

    /// Brings every command within the envelope.
    pub fn apply(
        &mut self,
        commands: &mut ArmCommands,
        obs: &Observation,
        dt: f64,
    ) -> Result<(), String> {
        let lo = Vector3::new(
            self.limits.workspace_min.0,
            self.limits.workspace_min.1,
            self.limits.workspace_min.2,
        );
        let hi = Vector3::new(
            self.limits.workspace_max.0,
            self.limits.workspace_max.1,
            self.limits.workspace_max.2,
        );
        let max_step = self.limits.max_speed * dt;
        for (i, cmd) in commands.as_mut_slice().iter_mut().enumerate() {
            if !cmd.is_valid() {
                return Err(format!(
                    "arm {i} was commanded a non-finite or negative value"
                ));
            }
            let mut p = cmd.target.translation.vector;
            let measured = obs.arms.get(i).map(|a| a.pose.translation.vector);
            // Holding still where the arm is is always allowed, wherever it is: it needs no speed
            // limit and no workspace clamp, and the next target is measured from there (as is the
            // first target of a run).
            let holding = measured == Some(p);
            let clamped = p.zip_zip_map(&lo, &hi, |v, l, h| v.clamp(l, h));
            if clamped != p && !holding {
                self.adjusted.workspace += 1;
                p = clamped;
            }
            let from = if holding {
                None
            } else {
                self.previous.get(i).copied().flatten().or(measured)
            };
            if let Some(from) = from {
                let step = p - from;
                let n = step.norm();
                if n > max_step {
                    p = from + step * (max_step / n);
                    self.adjusted.speed += 1;
                }
            }
            cmd.target.translation.vector = p;
            if let Some(prev) = self.previous.get_mut(i) {
                *prev = Some(p);
            }
            limit_effort(cmd, &self.limits, &mut self.adjusted);
        }
        Ok(())
    }
}

fn limit_effort(cmd: &mut ArmCommand, limits: &SafetyLimits, adjusted: &mut Adjustments) {
    let mut changed = false;
    for k in cmd.stiffness.iter_mut().take(3) {
        if *k > limits.max_stiffness {
            *k = limits.max_stiffness;
            changed = true;
        }
    }
    let f = cmd.feedforward.force.norm();
    if f > limits.max_push {
        cmd.feedforward.force *= limits.max_push / f;
        changed = true;
    }
    if changed {
        adjusted.effort += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scripted::ScriptedBackend;
    use sous_api::Backend;
    use sous_api::nalgebra::{Isometry3, Translation3};

    #[test]
    fn targets_are_kept_in_the_workspace_and_below_the_speed_limit() {
        let mut b = ScriptedBackend::bimanual();
        let mut obs = Observation::default();
        b.observe(&mut obs).expect("observe");
        let limits = SafetyLimits {
            max_speed: 0.1,
            ..Default::default()
        };
        let mut env = Envelope::new(limits, b.info());
        let start = obs.arms[0].pose.translation.vector;
        let far = Isometry3::from_parts(Translation3::new(9.0, 0.0, 0.3), Default::default());
        let mut cmds = ArmCommands::new(vec![
            ArmCommand::hold(far),
            ArmCommand::hold(obs.arms[1].pose),
        ]);
        env.apply(&mut cmds, &obs, 0.001).expect("valid");
        let moved = (cmds.as_slice()[0].target.translation.vector - start).norm();
        assert!((moved - 0.1 * 0.001).abs() < 1e-12, "moved {moved}");
        assert_eq!(env.adjusted.speed, 1);
        assert_eq!(env.adjusted.workspace, 1);
    }

    #[test]
    fn excessive_force_and_stalled_wrench_stop_the_run() {
        let mut env = Envelope::new(SafetyLimits::default(), ScriptedBackend::bimanual().info());
        let mut obs = Observation {
            t: 1.0,
            arms: vec![Default::default()],
            ..Default::default()
        };
        obs.arms[0].wrench_t = 1.0;
        assert!(env.check_observation(&obs).is_ok());
        obs.arms[0].wrench.force.z = 100.0;
        assert!(
            env.check_observation(&obs)
                .unwrap_err()
                .contains("safety limit")
        );
        obs.arms[0].wrench.force.z = 0.0;
        obs.arms[0].wrench_t = 0.9;
        assert!(
            env.check_observation(&obs)
                .unwrap_err()
                .contains("not updated")
        );
    }
}
