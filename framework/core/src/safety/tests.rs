//! Each limit of the envelope, driven past by a command.

use super::*;
use sous_api::nalgebra::{Translation3, UnitQuaternion};
use sous_api::{ArmInfo, Capabilities, ClockKind, Jacobian, MicInfo, ToolCone};

const DT: f64 = 0.001;

fn info(arms: &[&str], joints: Vec<JointInfo>) -> BackendInfo {
    BackendInfo {
        name: "test".into(),
        arms: arms
            .iter()
            .map(|n| ArmInfo {
                name: (*n).into(),
                base: Isometry3::identity(),
                tool: String::new(),
                joints: joints.clone(),
            })
            .collect(),
        mics: Vec::new(),
        audio_rate: 0.0,
        wrench_rate: 1000.0,
        control_period: DT,
        clock: ClockKind::Simulated,
        capabilities: Capabilities::default(),
    }
}

/// Two arms at rest, 0.5 m apart, their tools upright.
fn observation() -> Observation {
    let at = |x: f64| ArmState {
        pose: Isometry3::from_parts(Translation3::new(x, 0.0, 0.3), UnitQuaternion::identity()),
        wrench_t: 0.0,
        ..Default::default()
    };
    Observation {
        arms: vec![at(0.25), at(0.75)],
        ..Default::default()
    }
}

fn envelope(limits: SafetyLimits) -> Envelope {
    Envelope::new(limits, &info(&["knife", "tong"], Vec::new())).expect("valid limits")
}

fn holds(obs: &Observation) -> ArmCommands {
    ArmCommands::new(obs.arms.iter().map(|a| ArmCommand::hold(a.pose)).collect())
}

/// Sends `cmd` to arm 0 (arm 1 holds) and returns what the envelope let through.
fn send(env: &mut Envelope, obs: &Observation, cmd: ArmCommand) -> ArmCommand {
    let mut cmds = holds(obs);
    cmds.as_mut_slice()[0] = cmd;
    env.apply(&mut cmds, obs, DT).expect("valid");
    cmds.as_slice()[0]
}

fn moved_to(obs: &Observation, dx: Vector3<f64>) -> ArmCommand {
    let mut target = obs.arms[0].pose;
    target.translation.vector += dx;
    ArmCommand::hold(target)
}

#[test]
fn targets_are_kept_in_the_workspace_and_below_the_speed_limit() {
    let obs = observation();
    let mut env = envelope(SafetyLimits::reference());
    // A first command starts the profile where the arm is.
    send(&mut env, &obs, ArmCommand::hold(obs.arms[0].pose));
    let far = moved_to(&obs, Vector3::new(0.0, -9.0, 0.0));
    let mut sent = obs.arms[0].pose.translation.vector;
    let mut observed = obs.clone();
    // 1 m at 0.25 m/s: the target reaches the workspace's edge at y = −1 and stays there.
    for _ in 0..5000 {
        let before = sent;
        sent = send(&mut env, &observed, far).target.translation.vector;
        assert!((sent - before).norm() <= 0.25 * DT + 1e-12, "speed limit");
        // The tool follows its setpoint exactly, so only the profile limits the target.
        observed.arms[0].pose.translation.vector = sent;
    }
    assert!(env.adjusted.workspace > 0 && env.adjusted.motion > 0);
    assert!(
        (sent.y + 1.0).abs() < 1e-9,
        "at the workspace's edge: {sent}"
    );
}

#[test]
fn a_target_step_is_followed_within_the_acceleration_and_jerk_limits_without_overshoot() {
    let limits = SafetyLimits::reference();
    let (a_max, j_max) = (limits.max_acceleration, limits.max_jerk);
    let obs = observation();
    let mut env = envelope(limits);
    send(&mut env, &obs, ArmCommand::hold(obs.arms[0].pose));
    let goal = moved_to(&obs, Vector3::new(0.05, 0.0, 0.0));
    let start = obs.arms[0].pose.translation.x;
    let mut observed = obs.clone();
    let (mut x, mut v, mut a) = (start, 0.0, 0.0);
    let mut farthest: f64 = 0.0;
    for _ in 0..2000 {
        let next = send(&mut env, &observed, goal).target.translation.x;
        observed.arms[0].pose.translation.x = next;
        let v_next = (next - x) / DT;
        let a_next = (v_next - v) / DT;
        assert!(a_next.abs() <= a_max * 1.000001, "acceleration {a_next}");
        assert!(((a_next - a) / DT).abs() <= j_max * 1.000001 + 1e-6, "jerk");
        (x, v, a) = (next, v_next, a_next);
        farthest = farthest.max(x - start);
    }
    assert!(
        (x - start - 0.05).abs() < 1e-9,
        "reached the target: {}",
        x - start
    );
    assert!(farthest - 0.05 < 1e-9, "overshoot {} m", farthest - 0.05);
}

#[test]
fn a_cruising_setpoint_given_a_new_target_stays_within_the_acceleration_and_jerk_limits() {
    let limits = SafetyLimits::reference();
    let (v_max, a_max, j_max) = (limits.max_speed, limits.max_acceleration, limits.max_jerk);
    let obs = observation();
    let mut env = envelope(limits);
    send(&mut env, &obs, ArmCommand::hold(obs.arms[0].pose));
    let mut observed = obs.clone();
    let start = obs.arms[0].pose.translation.vector;
    let (mut x, mut v, mut a) = (start, Vector3::zeros(), Vector3::zeros());
    let mut request = obs.arms[0].pose;
    for k in 0..3000 {
        // The skill's target cruises at 3 mm/s along x, then jumps 5 cm along y and later 2 cm back.
        request.translation.x = start.x + 0.003 * (k as f64 * DT).min(0.5);
        if k == 500 {
            request.translation.y += 0.05;
        }
        if k == 1500 {
            request.translation.y -= 0.02;
        }
        let next = send(&mut env, &observed, ArmCommand::hold(request))
            .target
            .translation
            .vector;
        observed.arms[0].pose.translation.vector = next;
        let v_next = (next - x) / DT;
        let a_next = (v_next - v) / DT;
        assert!(
            v_next.norm() <= v_max * (1.0 + 1e-9),
            "speed {} at {k}",
            v_next.norm()
        );
        assert!(
            a_next.norm() <= a_max * (1.0 + 1e-6),
            "acceleration {} at {k}",
            a_next.norm()
        );
        let jerk = ((a_next - a) / DT).norm();
        assert!(jerk <= j_max * (1.0 + 1e-6), "jerk {jerk} at {k}");
        (x, v, a) = (next, v_next, a_next);
    }
    assert!(
        (x - request.translation.vector).norm() < 1e-6,
        "reached the target"
    );
}

#[test]
fn orientation_turns_are_limited_in_speed_acceleration_and_jerk() {
    let limits = SafetyLimits::reference();
    let (w_max, alpha_max, jerk_max) = (
        limits.max_angular_speed,
        limits.max_angular_acceleration,
        limits.max_angular_jerk,
    );
    let obs = observation();
    let mut env = envelope(limits);
    send(&mut env, &obs, ArmCommand::hold(obs.arms[0].pose));
    let mut turned = obs.arms[0].pose;
    turned.rotation = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.2) * turned.rotation;
    let mut observed = obs.clone();
    let mut previous = obs.arms[0].pose.rotation;
    let (mut w, mut alpha) = (0.0, 0.0);
    for _ in 0..1000 {
        let sent = send(&mut env, &observed, ArmCommand::hold(turned))
            .target
            .rotation;
        let w_next = previous.angle_to(&sent) / DT;
        let alpha_next = (w_next - w) / DT;
        assert!(w_next <= w_max + 1e-6, "turned at {w_next} rad/s");
        assert!(
            alpha_next.abs() <= alpha_max * 1.000001,
            "{alpha_next} rad/s²"
        );
        assert!(
            ((alpha_next - alpha) / DT).abs() <= jerk_max * 1.000001 + 1e-3,
            "jerk"
        );
        (w, alpha, previous) = (w_next, alpha_next, sent);
        observed.arms[0].pose.rotation = sent;
    }
    assert!(
        previous.angle_to(&turned.rotation) < 1e-6,
        "reached the turn"
    );
}

#[test]
fn stiffness_and_damping_are_bounded_and_stiffness_rises_at_its_rate() {
    let obs = observation();
    let mut env = envelope(SafetyLimits::reference());
    let mut soft = ArmCommand::hold(obs.arms[0].pose);
    soft.stiffness = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    soft.damping_ratio = 0.0;
    let sent = send(&mut env, &obs, soft);
    assert_eq!(sent.stiffness, [50.0, 50.0, 50.0, 5.0, 5.0, 5.0]);
    assert_eq!(sent.damping_ratio, 0.5);
    let mut stiff = soft;
    stiff.stiffness = [1e6; 6];
    stiff.damping_ratio = 10.0;
    let sent = send(&mut env, &obs, stiff);
    assert!(
        (sent.stiffness[0] - (50.0 + 20000.0 * DT)).abs() < 1e-9,
        "{:?}",
        sent.stiffness
    );
    assert!((sent.stiffness[3] - (5.0 + 2000.0 * DT)).abs() < 1e-9);
    assert_eq!(sent.damping_ratio, 2.0);
    for _ in 0..1000 {
        send(&mut env, &obs, stiff);
    }
    let sent = send(&mut env, &obs, stiff);
    assert_eq!(
        sent.stiffness,
        [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0]
    );
    // Softening is immediate.
    let sent = send(&mut env, &obs, ArmCommand::hold(obs.arms[0].pose));
    assert_eq!(sent.stiffness[0], 600.0);
}

#[test]
fn the_push_is_capped_rises_at_its_rate_and_drops_at_once() {
    let obs = observation();
    let mut env = envelope(SafetyLimits::reference());
    send(&mut env, &obs, ArmCommand::hold(obs.arms[0].pose));
    let mut push = ArmCommand::hold(obs.arms[0].pose);
    push.feedforward.force = Vector3::new(0.0, 0.0, -500.0);
    push.feedforward.torque = Vector3::new(0.0, 0.0, 100.0);
    let sent = send(&mut env, &obs, push);
    assert!((sent.feedforward.force.norm() - 200.0 * DT).abs() < 1e-9);
    assert!((sent.feedforward.torque.norm() - 50.0 * DT).abs() < 1e-9);
    let mut last = sent;
    for _ in 0..1000 {
        last = send(&mut env, &obs, push);
    }
    // Below the force guard (no force measured) the push is capped by max_push.
    assert!(
        (last.feedforward.force.norm() - 30.0).abs() < 1e-9,
        "{}",
        last.feedforward.force
    );
    assert!((last.feedforward.torque.norm() - 5.0).abs() < 1e-9);
    let released = send(&mut env, &obs, ArmCommand::hold(obs.arms[0].pose));
    assert_eq!(released.feedforward.force, Vector3::zeros());
}

#[test]
fn a_target_may_not_run_ahead_of_a_blocked_tool() {
    let obs = observation();
    let mut env = envelope(SafetyLimits::reference());
    send(&mut env, &obs, ArmCommand::hold(obs.arms[0].pose));
    let mut requested = obs.arms[0].pose;
    let mut sent = requested;
    // The skill's target walks on at 0.1 m/s for 3 s while the tool stays blocked.
    for _ in 0..3000 {
        requested.translation.vector.x += 0.1 * DT;
        sent = send(&mut env, &obs, ArmCommand::hold(requested)).target;
    }
    let ahead = (sent.translation.vector - obs.arms[0].pose.translation.vector).norm();
    assert!(ahead <= 0.06 + 1e-12, "{ahead} m ahead");
    // And the orientation: the skill turns on by 1 rad, the tool does not.
    requested.rotation = UnitQuaternion::from_euler_angles(1.0, 0.0, 0.0);
    for _ in 0..3000 {
        sent = send(&mut env, &obs, ArmCommand::hold(requested)).target;
    }
    let angle = obs.arms[0].pose.rotation.angle_to(&sent.rotation);
    assert!(angle <= 0.3 + 1e-9, "{angle} rad ahead");
    assert!(env.adjusted.tracking > 0);
}

#[test]
fn the_knife_is_kept_in_its_cone() {
    let limits = SafetyLimits {
        tool_cones: vec![ToolCone {
            arm: "knife".into(),
            max_tilt: 0.2,
        }],
        max_tracking_angle: 1.0,
        ..SafetyLimits::reference()
    };
    let obs = observation();
    let mut env = envelope(limits);
    let mut tilted = obs.arms[0].pose;
    tilted.rotation = UnitQuaternion::from_euler_angles(0.9, 0.0, 0.0);
    let mut observed = obs.clone();
    for _ in 0..2000 {
        let sent = send(&mut env, &observed, ArmCommand::hold(tilted)).target;
        let tilt = (sent.rotation * Vector3::z()).z.acos();
        assert!(tilt <= 0.2 + 1e-9, "tilt {tilt}");
        observed.arms[0].pose.rotation = sent.rotation;
    }
    assert!(env.adjusted.cone > 0);
    let unknown = SafetyLimits {
        tool_cones: vec![ToolCone {
            arm: "spoon".into(),
            max_tilt: 0.2,
        }],
        ..SafetyLimits::reference()
    };
    let err = Envelope::new(unknown, &info(&["knife", "tong"], Vec::new())).unwrap_err();
    assert!(err.contains("`spoon`"), "{err}");
}

#[test]
fn a_tool_is_kept_away_from_the_other_arms_tool() {
    let mut obs = observation();
    // The tongs 5 cm from the knife, which is sent straight at them.
    obs.arms[1].pose.translation.vector =
        obs.arms[0].pose.translation.vector + Vector3::new(0.05, 0.0, 0.0);
    let mut env = envelope(SafetyLimits::reference());
    let mut observed = obs.clone();
    for _ in 0..1000 {
        let sent = send(
            &mut env,
            &observed,
            moved_to(&obs, Vector3::new(0.05, 0.0, 0.0)),
        );
        let gap = (sent.target.translation.vector - obs.arms[1].pose.translation.vector).norm();
        assert!(gap >= 0.01 - 1e-9, "{gap} m from the tongs");
        observed.arms[0].pose.translation = sent.target.translation;
    }
    assert!(env.adjusted.separation > 0);
}

#[test]
fn a_tool_that_runs_toward_its_target_drops_it() {
    let mut obs = observation();
    let mut env = envelope(SafetyLimits::reference());
    let mut push = moved_to(&obs, Vector3::new(0.0, 0.0, -0.04));
    push.feedforward.force = Vector3::new(0.0, 0.0, -10.0);
    send(&mut env, &obs, push);
    // The food gives: the knife drops at 0.2 m/s toward its target, which does not move.
    obs.arms[0].twist[2] = -0.2;
    let sent = send(&mut env, &obs, push);
    assert_eq!(sent.target.translation, obs.arms[0].pose.translation);
    assert_eq!(sent.feedforward.force, Vector3::zeros());
    assert_eq!(env.adjusted.breakthrough, 1);
}

#[test]
fn the_force_guard_reduces_the_asked_force_as_the_measured_force_nears_the_limit() {
    let mut obs = observation();
    let mut env = envelope(SafetyLimits::reference());
    // 600 N/m × 5 cm: 30 N asked into a stiff food.
    let press = moved_to(&obs, Vector3::new(0.0, 0.0, -0.05));
    let asked = |c: &ArmCommand, o: &Observation| {
        spring(
            &c.stiffness,
            &(c.target.translation.vector - o.arms[0].pose.translation.vector),
        )
        .norm()
    };
    let sent = send(&mut env, &obs, press);
    assert!((asked(&sent, &obs) - 30.0).abs() < 1e-9, "free: as asked");
    // Guard from 40 N (0.8 × 50) to zero at 50 N.
    obs.arms[0].wrench.force.z = 45.0;
    let sent = send(&mut env, &obs, press);
    assert!(
        (asked(&sent, &obs) - 25.0).abs() < 1e-9,
        "{}",
        asked(&sent, &obs)
    );
    obs.arms[0].wrench.force.z = 50.0;
    let sent = send(&mut env, &obs, press);
    assert!(asked(&sent, &obs) < 1e-9);
    assert!(env.adjusted.force >= 2);
}

fn panda_like_joints(effort: f64) -> Vec<JointInfo> {
    vec![
        JointInfo {
            lower: -2.0,
            upper: 2.0,
            velocity: 2.0,
            effort,
        };
        7
    ]
}

/// An arm whose Jacobian maps joint 1 to x and joint 3 to z, one metre of lever each.
fn jointed(effort: f64, limits: SafetyLimits) -> (Envelope, Observation) {
    let env =
        Envelope::new(limits, &info(&["knife", "tong"], panda_like_joints(effort))).expect("valid");
    let mut obs = observation();
    let mut j = Jacobian::zeros();
    j[(0, 0)] = 1.0;
    j[(2, 2)] = 1.0;
    for a in &mut obs.arms {
        a.jacobian = Some(j);
    }
    (env, obs)
}

#[test]
fn joint_torques_stay_within_the_urdf_effort_limits() {
    let (mut env, obs) = jointed(12.0, SafetyLimits::reference());
    // 600 N/m × 5 cm = 30 N on a 1 m lever: 30 Nm asked of joint 3.
    let mut last = ArmCommand::hold(obs.arms[0].pose);
    for _ in 0..200 {
        last = send(
            &mut env,
            &obs,
            moved_to(&obs, Vector3::new(0.0, 0.0, -0.05)),
        );
    }
    let tau = wrench_of(&last, &obs.arms[0]).z;
    assert!((tau.abs() - 12.0).abs() < 1e-6, "joint 3 asked {tau} Nm");
    assert!(env.adjusted.joints > 0);
}

#[test]
fn no_command_pushes_a_joint_that_is_near_its_limit_further() {
    let (mut env, mut obs) = jointed(87.0, SafetyLimits::reference());
    obs.arms[0].q[2] = 1.98;
    // Up pushes joint 3 toward its upper limit (2.0, margin 0.05): held.
    let up = send(&mut env, &obs, moved_to(&obs, Vector3::new(0.0, 0.0, 0.01)));
    assert_eq!(up.target.translation, obs.arms[0].pose.translation);
    // Down moves it away: allowed.
    let down = send(
        &mut env,
        &obs,
        moved_to(&obs, Vector3::new(0.0, 0.0, -0.0001)),
    );
    assert!(down.target.translation.z < obs.arms[0].pose.translation.z);
}

#[test]
fn the_commanded_torque_changes_no_faster_than_the_torque_rate_limit() {
    let limits = SafetyLimits {
        max_joint_torque_rate: 10.0,
        ..SafetyLimits::reference()
    };
    let (mut env, obs) = jointed(87.0, limits);
    let hold = ArmCommand::hold(obs.arms[0].pose);
    send(&mut env, &obs, hold);
    // The push may rise 0.2 N per cycle (200 N/s); on a 1 m lever that is 0.2 Nm, above 10 Nm/s × 1 ms.
    let mut push = hold;
    push.feedforward.force.x = 20.0;
    let mut previous = 0.0;
    for _ in 0..100 {
        let sent = send(&mut env, &obs, push);
        let tau = wrench_of(&sent, &obs.arms[0]).x;
        assert!(
            (tau - previous).abs() <= 0.01 + 1e-9,
            "changed {} Nm",
            tau - previous
        );
        assert!(tau > previous, "the push still rises");
        previous = tau;
    }
    assert!(env.adjusted.torque_rate > 0);
}

#[test]
fn the_torque_rate_limit_never_delays_the_force_guard() {
    let (mut env, mut obs) = jointed(87.0, SafetyLimits::reference());
    // 600 N/m × 5 cm down: 30 N asked, reached in steps (torque rate, profile).
    let press = moved_to(&obs, Vector3::new(0.0, 0.0, -0.05));
    for _ in 0..2000 {
        send(&mut env, &obs, press);
    }
    let asked = |c: &ArmCommand, o: &Observation| wrench_of(c, &o.arms[0]).z.abs();
    assert!((asked(&send(&mut env, &obs, press), &obs) - 30.0).abs() < 1e-6);
    // The knife meets the board: at 48 N measured the guard allows 10 N, at once.
    obs.arms[0].wrench.force.z = 48.0;
    let sent = send(&mut env, &obs, press);
    assert!(
        asked(&sent, &obs) <= 10.0 + 1e-9,
        "{} N asked",
        asked(&sent, &obs)
    );
}

#[test]
fn a_joint_beyond_its_limits_stops_the_run() {
    let (mut env, mut obs) = jointed(87.0, SafetyLimits::reference());
    assert!(env.check_observation(&obs, 0.0).is_ok());
    obs.arms[1].q[4] = 2.1;
    let err = env.check_observation(&obs, 0.0).unwrap_err();
    assert!(err.contains("`tong` joint 5"), "{err}");
    obs.arms[1].q[4] = 0.0;
    obs.arms[1].dq[6] = -2.5;
    let err = env.check_observation(&obs, 0.0).unwrap_err();
    assert!(err.contains("joint 7 moves at 2.500 rad/s"), "{err}");
}

#[test]
fn a_non_finite_command_holds_its_arm_and_the_others_still_pass_the_envelope() {
    let obs = observation();
    let mut env = envelope(SafetyLimits::reference());
    let mut cmds = holds(&obs);
    cmds.as_mut_slice()[0].target.translation.x = f64::NAN;
    cmds.as_mut_slice()[1].feedforward.force.z = -1000.0;
    let err = env.apply(&mut cmds, &obs, DT).unwrap_err();
    assert!(err.contains("`knife`"), "{err}");
    assert_eq!(cmds.as_slice()[0].target, obs.arms[0].pose);
    assert!(cmds.as_slice()[1].feedforward.force.norm() <= 30.0);
}

#[test]
fn excessive_force_and_stalled_wrench_stop_the_run() {
    let mut env = envelope(SafetyLimits::reference());
    let mut obs = Observation {
        t: 1.0,
        arms: vec![Default::default()],
        ..Default::default()
    };
    obs.arms[0].wrench_t = 1.0;
    assert!(env.check_observation(&obs, 1.0).is_ok());
    obs.arms[0].wrench.force.z = 100.0;
    let err = env.check_observation(&obs, 1.0).unwrap_err();
    assert!(err.contains("above the 50.0 N safety limit"), "{err}");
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
    let mut info = info(&["knife", "tong"], Vec::new());
    info.mics = vec![MicInfo { name: "a".into() }, MicInfo { name: "b".into() }];
    let mut env = Envelope::new(SafetyLimits::reference(), &info).expect("valid");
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
