//! The safety envelope: every command passes through it before it reaches the robot, and every
//! observation is checked for sensor failure.
//!
//! Limits come from the robot's setup file (`safety: (…)`), never from constants in code. The envelope
//! clamps what can be clamped without surprise (a target outside the workspace, a target that moves
//! faster than the speed limit, an excessive stiffness or push) and stops the run for what cannot:
//! a measured force above the limit, a non-finite command, a stalled or invalid sensor stream.

use serde::Serialize;
pub use sous_api::SafetyLimits;
use sous_api::nalgebra::{Isometry3, Vector3};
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
    previous: Vec<Option<Isometry3<f64>>>,
    last_sound: Vec<Option<f64>>,
    /// Adjustments made so far.
    pub adjusted: Adjustments,
}

impl Envelope {
    /// An envelope for a backend.
    pub fn new(limits: SafetyLimits, info: &BackendInfo) -> Self {
        Envelope {
            limits,
            previous: vec![None; info.arms.len()],
            last_sound: vec![None; info.mics.len()],
            adjusted: Adjustments::default(),
        }
    }

    /// The limits in force.
    pub fn limits(&self) -> &SafetyLimits {
        &self.limits
    }

    /// Checks an observation, taken at executor time `t`, for sensor failure and excessive force.
    pub fn check_observation(&mut self, obs: &Observation, t: f64) -> Result<(), String> {
        for (i, arm) in obs.arms.iter().enumerate() {
            let finite = arm.q.iter().chain(arm.dq.iter()).all(|v| v.is_finite())
                && arm.pose.translation.vector.iter().all(|v| v.is_finite())
                && arm.pose.rotation.coords.iter().all(|v| v.is_finite())
                && arm.wrench.is_finite();
            if !finite {
                return Err(format!(
                    "arm {i} reports a non-finite state or wrench: sensor failure"
                ));
            }
            // Written so that a NaN or future sample time fails too.
            let age = t - arm.wrench_t;
            if !(age <= self.limits.max_wrench_age && age >= -self.limits.max_wrench_age) {
                return Err(format!(
                    "arm {i}'s wrench stream has not updated for {:.0} ms: sensor failure",
                    age * 1e3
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
        let max_turn = self.limits.max_angular_speed * dt;
        for (i, cmd) in commands.as_mut_slice().iter_mut().enumerate() {
            if !cmd.is_valid() {
                return Err(format!(
                    "arm {i} was commanded a non-finite or negative value"
                ));
            }
            let measured = obs.arms.get(i).map(|a| a.pose);
            // Holding still where the arm is is always allowed, wherever it is: it needs no speed
            // limit and no workspace clamp, and the next target is measured from there (as is the
            // first target of a run).
            let holding = measured == Some(cmd.target);
            let from = if holding {
                None
            } else {
                self.previous.get(i).copied().flatten().or(measured)
            };
            let mut p = cmd.target.translation.vector;
            let clamped = p.zip_zip_map(&lo, &hi, |v, l, h| v.clamp(l, h));
            if clamped != p && !holding {
                self.adjusted.workspace += 1;
                p = clamped;
            }
            let mut r = cmd.target.rotation;
            if let Some(from) = from {
                let step = p - from.translation.vector;
                let n = step.norm();
                if n > max_step {
                    p = from.translation.vector + step * (max_step / n);
                    self.adjusted.speed += 1;
                }
                let turn = from.rotation.angle_to(&r);
                if turn > max_turn {
                    // Turn toward the target at the angular speed limit.
                    r = from.rotation.slerp(&r, max_turn / turn);
                    self.adjusted.speed += 1;
                }
            }
            cmd.target.translation.vector = p;
            cmd.target.rotation = r;
            if let Some(prev) = self.previous.get_mut(i) {
                *prev = Some(cmd.target);
            }
            limit_effort(cmd, &self.limits, &mut self.adjusted);
        }
        Ok(())
    }
}

fn limit_effort(cmd: &mut ArmCommand, limits: &SafetyLimits, adjusted: &mut Adjustments) {
    let mut changed = false;
    for (axis, k) in cmd.stiffness.iter_mut().enumerate() {
        let max = if axis < 3 {
            limits.max_stiffness
        } else {
            limits.max_rotational_stiffness
        };
        if *k > max {
            *k = max;
            changed = true;
        }
    }
    let f = cmd.feedforward.force.norm();
    if f > limits.max_push {
        cmd.feedforward.force *= limits.max_push / f;
        changed = true;
    }
    let m = cmd.feedforward.torque.norm();
    if m > limits.max_push_torque {
        cmd.feedforward.torque *= limits.max_push_torque / m;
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
        assert!(env.check_observation(&obs, 1.0).is_ok());
        obs.arms[0].wrench.force.z = 100.0;
        assert!(
            env.check_observation(&obs, 1.0)
                .unwrap_err()
                .contains("safety limit")
        );
        obs.arms[0].wrench.force.z = 0.0;
        obs.arms[0].wrench_t = 0.9;
        assert!(
            env.check_observation(&obs, 1.0)
                .unwrap_err()
                .contains("not updated")
        );
        obs.arms[0].wrench_t = f64::NAN;
        assert!(
            env.check_observation(&obs, 1.0)
                .unwrap_err()
                .contains("not updated")
        );
        // A frozen observation whose own clock stopped with the wrench is caught by the executor's.
        obs.t = 0.9;
        obs.arms[0].wrench_t = 0.9;
        assert!(
            env.check_observation(&obs, 1.0)
                .unwrap_err()
                .contains("not updated")
        );
    }

    #[test]
    fn a_microphone_that_stops_delivering_samples_is_a_dropout() {
        let mut info = ScriptedBackend::bimanual().info().clone();
        info.mics = vec![
            sous_api::MicInfo { name: "a".into() },
            sous_api::MicInfo { name: "b".into() },
        ];
        let mut env = Envelope::new(SafetyLimits::default(), &info);
        let mut obs = Observation::default();
        obs.audio.channels = 2;
        obs.audio.samples = vec![0.01, 0.02, -0.01, 0.03];
        assert!(env.check_observation(&obs, 0.0).is_ok());
        // Channel 1 goes flat, then nothing arrives at all.
        obs.audio.samples = vec![0.01, 0.0, -0.02, 0.0];
        assert!(env.check_observation(&obs, 0.03).is_ok());
        obs.audio.samples.clear();
        assert!(env.check_observation(&obs, 0.04).is_ok());
        let err = env.check_observation(&obs, 0.06).unwrap_err();
        assert!(err.contains("microphone 1 has dropped out"), "{err}");
        obs.audio.channels = 1;
        assert!(
            env.check_observation(&obs, 0.06)
                .unwrap_err()
                .contains("1 channels where the robot has 2")
        );
    }

    #[test]
    fn orientation_turns_and_rotational_effort_are_limited() {
        let mut b = ScriptedBackend::bimanual();
        let mut obs = Observation::default();
        b.observe(&mut obs).expect("observe");
        let limits = SafetyLimits {
            max_angular_speed: 1.0,
            ..Default::default()
        };
        let mut env = Envelope::new(limits, b.info());
        let mut turned = obs.arms[0].pose;
        turned.rotation =
            sous_api::nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, 1.5) * turned.rotation;
        let mut cmd = ArmCommand::hold(turned);
        cmd.stiffness = [600.0, 600.0, 600.0, 1e6, 1e6, 1e6];
        cmd.feedforward.torque.z = 50.0;
        let mut cmds = ArmCommands::new(vec![cmd, ArmCommand::hold(obs.arms[1].pose)]);
        env.apply(&mut cmds, &obs, 0.001).expect("valid");
        let sent = cmds.as_slice()[0];
        let turn = obs.arms[0].pose.rotation.angle_to(&sent.target.rotation);
        assert!(
            (turn - 0.001).abs() < 1e-9,
            "turned {turn} rad in one cycle"
        );
        assert_eq!(sent.stiffness[3], 300.0);
        assert!((sent.feedforward.torque.norm() - 5.0).abs() < 1e-9);
    }
}
