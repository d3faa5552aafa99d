//! The backend against fake robots on loopback: holding, moving, touching, and each fault stopping
//! both arms with the robot's own reason.

use crate::{FrankaBackend, FrankaSetup};
use sous_api::{ArmCommand, Backend, BackendError, Observation};
use std::path::Path;
use std::sync::Mutex;
use std::time::Duration;

/// The backend tests run one at a time: each drives two 1 kHz control loops and two fake robots
/// on wall time, and two of them at once on a two-core machine would miss cycles.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

const ARM: &str = r#"
            fci: V5,
            flange_link: "panda_link8",
            tool: Tool(mass: 0.2, center_of_mass: (0.0, 0.0, 0.1), inertia: (0.001, 0.001, 0.0005),
                       flange_to_tool: Pose(xyz: (0.0, 0.0, 0.2), rpy: (3.141592653589793, 0.0, -0.7853981633974483))),
            collision: Collision(
                lower_torque: (20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0),
                upper_torque: (40.0, 40.0, 36.0, 36.0, 32.0, 28.0, 24.0),
                lower_force: (5.0, 5.0, 5.0, 10.0, 10.0, 10.0),
                upper_force: (80.0, 80.0, 80.0, 25.0, 25.0, 25.0),
            ),
            impedance: Impedance(nullspace_stiffness: 10.0,
                rest: (0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398), max_setpoint_age: 0.02),
"#;

/// A setup of two fake arms; `knife_faults` is the knife's fake's `faults` list.
fn setup_text(knife_faults: &str) -> String {
    let safety = include_str!("../../sim.ron");
    let safety = &safety[safety.find("    safety: SafetyLimits(").unwrap_or(0)..];
    format!(
        r#"FrankaSetup(
    urdf: "panda.urdf",
    realtime: Ignore,
    arms: [
        Arm(name: "knife", role: Knife,
            address: Fake(FakeRobot(surface: Some(Surface(z: 0.02, stiffness: 3.0e4, damping: 100.0)), faults: [{knife_faults}])),
            base: Pose(xyz: (0.55, -0.55, 0.0), rpy: (0.0, 0.0, 1.5707963267948966)), {ARM}),
        Arm(name: "tong", role: Tongs, address: Fake(FakeRobot()),
            base: Pose(xyz: (0.45, 0.55, 0.0), rpy: (0.0, 0.0, -1.5707963267948966)), {ARM}),
    ],
{safety}"#
    )
}

fn open(knife_faults: &str) -> FrankaBackend {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../franka-test.ron");
    let checked = match FrankaSetup::parse(&setup_text(knife_faults), &path) {
        Ok(c) => c,
        Err(e) => panic!("the test setup: {e}"),
    };
    match FrankaBackend::open(&checked) {
        Ok(b) => b,
        Err(e) => panic!("opening the fake robots: {e}"),
    }
}

/// Holds both arms where they started for `cycles` ms, or moves the knife by `knife_offset` (m,
/// world frame) from its start over a 0.5 s ramp; returns the last observation and the first error.
fn drive(
    backend: &mut FrankaBackend,
    cycles: usize,
    knife_offset: [f64; 3],
) -> (Observation, Option<BackendError>) {
    drive_with_ramp(backend, cycles, knife_offset, 500)
}

/// [`drive`] with a ramp of `ramp` cycles.
fn drive_with_ramp(
    backend: &mut FrankaBackend,
    cycles: usize,
    knife_offset: [f64; 3],
    ramp: usize,
) -> (Observation, Option<BackendError>) {
    let mut obs = Observation::default();
    if let Err(e) = backend.observe(&mut obs) {
        return (obs, Some(e));
    }
    let start: Vec<_> = obs.arms.iter().map(|a| a.pose).collect();
    let mut commands: Vec<ArmCommand> = start.iter().map(|p| ArmCommand::hold(*p)).collect();
    let mut target = start[0];
    target.translation.vector += nalgebra::Vector3::from(knife_offset);
    for k in 0..cycles {
        // A ramp to the offset target, as a skill's profiled motion would give.
        let s = (k as f64 / ramp as f64).min(1.0);
        let mut t = start[0];
        t.translation.vector =
            start[0].translation.vector * (1.0 - s) + target.translation.vector * s;
        commands[0] = ArmCommand::hold(t);
        if let Err(e) = backend.step(&commands) {
            return (obs, Some(e));
        }
        if let Err(e) = backend.observe(&mut obs) {
            return (obs, Some(e));
        }
    }
    (obs, None)
}

fn distance(a: &nalgebra::Isometry3<f64>, b: &nalgebra::Isometry3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
}

#[test]
fn both_arms_hold_still_and_the_knife_tracks_a_target() {
    let _one = ONE_AT_A_TIME.lock();
    let mut backend = open("");
    let mut first = Observation::default();
    backend.observe(&mut first).expect("observe");
    let (held, error) = drive(&mut backend, 300, [0.0; 3]);
    assert!(error.is_none(), "{error:?}");
    for (a, b) in first.arms.iter().zip(&held.arms) {
        assert!(
            distance(&a.pose, &b.pose) < 0.002,
            "an arm drifted while holding"
        );
    }
    let (moved, error) = drive(&mut backend, 1500, [0.0, 0.05, -0.04]);
    assert!(error.is_none(), "{error:?}");
    let want = first.arms[0].pose.translation.vector + nalgebra::Vector3::new(0.0, 0.05, -0.04);
    let off = (moved.arms[0].pose.translation.vector - want).norm();
    assert!(off < 0.01, "the knife is {off} m from its target");
    assert!(distance(&first.arms[1].pose, &moved.arms[1].pose) < 0.002);
    let figures: std::collections::BTreeMap<String, f64> = backend.figures().into_iter().collect();
    assert!(figures["knife.cycles"] > 1000.0, "{figures:?}");
    assert!(figures["knife.callback_us_p99_9"] > 0.0);
    let fake = backend.fake("knife").expect("a fake knife arm");
    let stats = fake.stats();
    // 1000 Nm/s is the setup's max_joint_torque_rate: one Nm per 1 ms command.
    for (j, rate) in stats.max_torque_rate.iter().enumerate() {
        assert!(
            *rate <= 1000.0 * 1.001,
            "joint {j} changed its torque at {rate} Nm/s"
        );
    }
}

#[test]
fn pressing_on_the_board_reads_an_upward_force_and_a_contact() {
    let _one = ONE_AT_A_TIME.lock();
    let mut backend = open("");
    let mut first = Observation::default();
    backend.observe(&mut first).expect("observe");
    // The board's top is at z = 0.02: 1 cm into it, arriving at about 0.1 m/s (a skill's
    // approach is slower still; the robot's reflex is at 80 N here).
    let down = 0.01 - first.arms[0].pose.translation.z;
    let (pressed, error) = drive_with_ramp(&mut backend, 4500, [0.0, 0.0, down], 3500);
    assert!(error.is_none(), "{error:?}");
    let knife = &pressed.arms[0];
    // The hold's 600 N/m spring 1 cm deep: about 6 N, pushing the knife up.
    assert!(
        knife.wrench.force.z > 3.0,
        "the board pushes the knife with {} N",
        knife.wrench.force.z
    );
    assert!(knife.contact[2], "no contact flag on z");
}

/// A fault on the knife arm's robot ends the step with its reason; the tong arm holds.
fn fault_stops_both_arms(faults: &str, reason: &[&str]) {
    let _one = ONE_AT_A_TIME.lock();
    let mut backend = open(faults);
    let mut first = Observation::default();
    backend.observe(&mut first).expect("observe");
    let (_, error) = drive(&mut backend, 3000, [0.0; 3]);
    let Some(BackendError::Robot(message)) = error else {
        panic!("the fault did not stop the run: {error:?}");
    };
    assert!(message.contains("arm `knife`"), "{message}");
    assert!(
        reason.iter().any(|r| message.contains(r)),
        "`{message}` does not say why"
    );
    assert!(message.contains("holding tong"), "{message}");
    // Every later step fails the same way, and the tong arm stays where it was.
    let tong = backend.fake("tong").expect("a fake tong arm");
    let before = crate::arm::isometry(&tong.state().O_T_EE);
    std::thread::sleep(Duration::from_millis(200));
    let after = crate::arm::isometry(&tong.state().O_T_EE);
    assert!(
        distance(&before, &after) < 0.001,
        "the tong arm moved after the stop"
    );
    let mut obs = Observation::default();
    assert!(backend.observe(&mut obs).is_err());
}

#[test]
fn a_reflex_stops_both_arms_with_the_robots_reason() {
    fault_stops_both_arms(
        r#"Reflex(at: 0.3, reason: "cartesian_reflex")"#,
        &["cartesian_reflex"],
    );
}

#[test]
fn a_burst_of_lost_packets_stops_both_arms() {
    fault_stops_both_arms(
        "LoseStates(at: 0.3, count: 40)",
        &["communication", "packet", "timeout", "Timeout"],
    );
}

#[test]
fn a_disconnect_stops_both_arms() {
    fault_stops_both_arms(
        "Disconnect(at: 0.3)",
        &["connection", "Connection", "closed", "Network", "network"],
    );
}

#[test]
fn strokes_guided_by_hand_are_recorded_one_by_one() {
    use sous_api::BackendKind as _;
    let _one = ONE_AT_A_TIME.lock();
    // The knife's tool point at the ready pose is at (0.307, 0, 0.390) in its base frame: two
    // strokes of 5 cm along the base's x, each followed by a rest.
    let (x0, z0) = (0.3069, 0.3903);
    let hand = format!(
        "hand: Some(HandGuide(waypoints: [(({x0}, 0.0, {z0}), 0.3), (({x1}, 0.0, {z0}), 0.8), (({x1}, 0.0, {z0}), 2.3), (({x0}, 0.0, {z0}), 2.8), (({x0}, 0.0, {z0}), 4.5)], stiffness: 400.0, damping: 40.0))",
        x1 = x0 + 0.05
    );
    let text = setup_text("")
        .replace(
            "address: Fake(FakeRobot(surface:",
            &format!("address: Fake(FakeRobot({hand}, surface:"),
        )
        .replace(
            "urdf: \"panda.urdf\"",
            &format!(
                "urdf: \"{}\"",
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../panda.urdf")
                    .display()
            ),
        );
    let path = std::env::temp_dir().join(format!("sous-demo-{}.ron", std::process::id()));
    std::fs::write(&path, text).expect("a temporary setup file");
    let request = sous_api::DemoRequest {
        arm: "knife".into(),
        strokes: 2,
        max_time: 7.0,
        rate: 100.0,
        start_speed: 0.02,
        still_time: 0.3,
    };
    let strokes = crate::package::FrankaKind.record_demonstrations(&path, &request);
    let _ = std::fs::remove_file(&path);
    let strokes = strokes.expect("recording");
    assert_eq!(strokes.len(), 2, "{strokes:?}");
    for (i, s) in strokes.iter().enumerate() {
        let end = s.xyz.last().copied().unwrap_or_default();
        let reach = s
            .xyz
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
            .fold(0.0, f64::max);
        assert!(
            (0.035..0.065).contains(&reach),
            "stroke {i} reached {reach} m: {end:?}"
        );
        let duration = s.t.last().copied().unwrap_or_default();
        assert!(
            (0.3..1.5).contains(&duration),
            "stroke {i} lasted {duration} s"
        );
        assert!(s.t.len() >= 30, "stroke {i} has {} samples", s.t.len());
        // Resampled at 100 Hz.
        assert!(s.t.windows(2).all(|w| w[1] - w[0] >= 0.0099), "{:?}", s.t);
    }
}

#[test]
fn recovery_clears_a_reflex_on_the_robot_at_the_setups_address() {
    use sous_api::BackendKind as _;
    let _one = ONE_AT_A_TIME.lock();
    // A robot already stopped by a reflex, at an address the setup names as a real one.
    let robot = sous_franka_fake::FakeRobot::start(sous_franka_fake::FakeConfig::default())
        .expect("a fake robot");
    robot.inject(sous_franka_fake::Fault::Reflex {
        reason: "cartesian_reflex".into(),
    });
    let deadline = std::time::Instant::now() + Duration::from_secs(2);
    while robot.state().robot_mode != sous_franka_fake::FakeMode::Reflex
        && std::time::Instant::now() < deadline
    {
        std::thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(robot.state().robot_mode, sous_franka_fake::FakeMode::Reflex);
    let text = setup_text("")
        .replace(
            "address: Fake(FakeRobot(surface: Some(Surface(z: 0.02, stiffness: 3.0e4, damping: 100.0)), faults: [])),",
            &format!("address: Robot(\"{}\"),", robot.address()),
        )
        .replace(
            "urdf: \"panda.urdf\"",
            &format!(
                "urdf: \"{}\"",
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../panda.urdf")
                    .display()
            ),
        );
    assert!(
        text.contains("address: Robot("),
        "the knife's address was not replaced"
    );
    let path = std::env::temp_dir().join(format!("sous-recover-{}.ron", std::process::id()));
    std::fs::write(&path, text).expect("a temporary setup file");
    let lines = crate::package::FrankaKind.recover(&path, Some("knife"));
    let _ = std::fs::remove_file(&path);
    let lines = lines.expect("recovery");
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(
        lines[0].contains("Reflex") && lines[0].contains("Idle"),
        "{lines:?}"
    );
    assert_eq!(robot.state().robot_mode, sous_franka_fake::FakeMode::Idle);
}
