//! The fake against the client it exists for: franka-rs's `franka::Robot`, over loopback.
//!
//! The tests run one at a time (a process-wide lock): each runs a 1 kHz server thread and a
//! 1 kHz client loop, and on a small machine parallel ones would starve each other into missed
//! commands that have nothing to do with what is being tested.

use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration as StdDuration, Instant};

use franka::{
    CartesianPose, ControllerMode, FciVersion, Frame, FrankaError, JointPositions,
    MAX_CUTOFF_FREQUENCY, Model, MoveStatus, RealtimeConfig, Robot, RobotMode, RobotOptions,
    RobotState, Torques, VersionPolicy, motion_finished,
};
use nalgebra::{Matrix3, Rotation3, SMatrix, UnitQuaternion, Vector3, Vector6};

use crate::config::IDENTITY;
use crate::{FakeConfig, FakeFci, FakeMode, FakeRobot, Fault, HandGuide, READY_POSE, TimedFault};

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(PoisonError::into_inner)
}

/// A configuration whose watchdog tolerates a loaded test machine: tests that are not about the
/// watchdog should not trip it.
fn tolerant() -> FakeConfig {
    FakeConfig {
        max_missed_commands: 200,
        ..FakeConfig::default()
    }
}

fn connect(fake: &FakeRobot) -> Robot {
    let options = RobotOptions::new(RealtimeConfig::Ignore)
        .with_version(VersionPolicy::Exact(FciVersion::V5));
    Robot::with_options(&fake.address(), options).expect("connect to the fake")
}

/// A state that was certainly sent after everything the client did before the call.
fn fresh_state(robot: &Robot) -> RobotState {
    robot.read_once().expect("read_once");
    robot.read_once().expect("read_once")
}

/// Runs a torque loop with `torques(cycle)` for `cycles` cycles, then finishes it.
fn run_torques(
    robot: &Robot,
    cycles: usize,
    mut torques: impl FnMut(usize, &RobotState) -> [f64; 7],
) -> Result<RobotState, FrankaError> {
    let mut n = 0;
    let mut last = None;
    robot.control_torques(
        |state, _| {
            n += 1;
            last = Some(*state);
            let command = Torques::new(torques(n, state));
            if n >= cycles {
                motion_finished(command)
            } else {
                command
            }
        },
        false,
        MAX_CUTOFF_FREQUENCY,
    )?;
    Ok(last.expect("at least one cycle"))
}

fn ee_fk(q: &[f64; 7], f_t_ee: &[f64; 16]) -> [f64; 16] {
    Model::native_fer().pose_q(Frame::EndEffector, q, f_t_ee, &IDENTITY)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn connect_v5_reads_q0_and_its_forward_kinematics() {
    let _serial = serial();
    let q0 = [0.1, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6];
    let fake = FakeRobot::start(FakeConfig { q0, ..tolerant() }).unwrap();
    let robot = connect(&fake);
    assert_eq!(robot.fci_version(), FciVersion::V5);
    assert_eq!(robot.server_version(), 5);

    let first = robot.read_once().unwrap();
    let second = robot.read_once().unwrap();
    assert!(second.time > first.time, "message_id must increase");
    assert_eq!(second.q, q0);
    assert_eq!(second.dq, [0.0; 7]);
    assert_eq!(second.robot_mode, RobotMode::Idle);
    assert_eq!(second.O_T_EE, ee_fk(&q0, &IDENTITY));
    assert_eq!(second.F_T_EE, IDENTITY);
    assert_eq!(second.q_d, q0, "idle q_d is the measured q");
    assert_eq!(fake.state().q, q0);
    assert_eq!(fake.state().robot_mode, FakeMode::Idle);
}

#[test]
fn robot_new_probes_v10_and_reconnects_as_v5() {
    let _serial = serial();
    let fake = FakeRobot::start(tolerant()).unwrap();
    let robot = Robot::new(&fake.address(), RealtimeConfig::Ignore).unwrap();
    assert_eq!(robot.fci_version(), FciVersion::V5);
    assert_eq!(robot.read_once().unwrap().q, READY_POSE);
}

#[test]
fn a_v10_fake_serves_an_fr3_client() {
    let _serial = serial();
    let fake = FakeRobot::start(FakeConfig {
        version: FakeFci::V10,
        ..tolerant()
    })
    .unwrap();
    let robot = Robot::new(&fake.address(), RealtimeConfig::Ignore).unwrap();
    assert_eq!(robot.fci_version(), FciVersion::V10);
    let state = robot.read_once().unwrap();
    // v10 streams floats.
    assert!(max_abs_diff(&state.q, &READY_POSE) < 1e-6);
    run_torques(&robot, 50, |_, _| [0.0; 7]).expect("a v10 torque motion finishes");
    assert_eq!(fake.stats().moves, 1);
}

#[test]
fn zero_torques_keep_the_arm_still_and_a_joint_torque_moves_that_joint() {
    let _serial = serial();
    let fake = FakeRobot::start(tolerant()).unwrap();
    let robot = connect(&fake);
    let start = robot.read_once().unwrap().q;

    let last = run_torques(&robot, 200, |_, _| [0.0; 7]).unwrap();
    assert_eq!(last.robot_mode, RobotMode::Move);
    let after = fresh_state(&robot);
    assert_eq!(after.robot_mode, RobotMode::Idle);
    assert!(max_abs_diff(&after.q, &start) < 1e-9, "{:?}", after.q);

    let mut tau = [0.0; 7];
    tau[0] = 2.0;
    tau[3] = -2.0;
    run_torques(&robot, 300, |_, _| tau).unwrap();
    let moved = fresh_state(&robot);
    assert!(
        moved.q[0] - start[0] > 0.01,
        "joint 1 moved by {}",
        moved.q[0] - start[0]
    );
    assert!(
        moved.q[3] - start[3] < -0.01,
        "joint 4 moved by {}",
        moved.q[3] - start[3]
    );
    assert_eq!(moved.dq, [0.0; 7], "the arm holds still after the motion");
    assert_eq!(fake.stats().moves, 2);
}

#[test]
fn a_reflex_ends_the_motion_naming_its_reason_until_recovery() {
    let _serial = serial();
    let fake = FakeRobot::start(FakeConfig {
        faults: vec![TimedFault {
            at: 0.1,
            fault: Fault::Reflex {
                reason: "cartesian_reflex".into(),
            },
        }],
        ..tolerant()
    })
    .unwrap();
    let robot = connect(&fake);

    let started = Instant::now();
    let error = run_torques(&robot, 5000, |_, _| [0.0; 7]).unwrap_err();
    assert!(started.elapsed() < StdDuration::from_secs(2));
    let FrankaError::Control(exception) = error else {
        panic!("expected a ControlException, got {error:?}");
    };
    assert!(
        exception.message.contains("motion aborted by reflex")
            && exception.message.contains("cartesian_reflex"),
        "{}",
        exception.message
    );
    assert_eq!(exception.move_status, Some(MoveStatus::ReflexAborted));
    assert!(exception.last_motion_errors.get("cartesian_reflex"));

    let state = fresh_state(&robot);
    assert_eq!(state.robot_mode, RobotMode::Reflex);
    assert!(state.current_errors.get("cartesian_reflex"));
    assert_eq!(fake.state().robot_mode, FakeMode::Reflex);

    match run_torques(&robot, 10, |_, _| [0.0; 7]) {
        Err(FrankaError::Command(message)) => {
            assert!(message.contains("(\"Reflex\")"), "{message}")
        }
        other => panic!("a Move in Reflex mode must be refused, got {other:?}"),
    }

    robot.automatic_error_recovery().unwrap();
    let state = fresh_state(&robot);
    assert_eq!(state.robot_mode, RobotMode::Idle);
    assert!(!state.current_errors.any());
    run_torques(&robot, 50, |_, _| [0.0; 7]).expect("a motion runs after recovery");
    let stats = fake.stats();
    assert_eq!((stats.reflexes, stats.moves), (1, 2));
}

#[test]
fn lost_states_trip_the_robots_communication_watchdog() {
    let _serial = serial();
    // The default watchdog: 20 missed commands.
    let fake = FakeRobot::start(FakeConfig::default()).unwrap();
    let robot = connect(&fake);
    let error = run_torques(&robot, 5000, |n, _| {
        if n == 100 {
            fake.inject(Fault::LoseStates { count: 40 });
        }
        [0.0; 7]
    })
    .unwrap_err();
    let FrankaError::Control(exception) = error else {
        panic!("expected a ControlException, got {error:?}");
    };
    assert!(
        exception
            .last_motion_errors
            .get("communication_constraints_violation"),
        "{}",
        exception.message
    );
    assert!(
        exception.message.contains("packets lost in a row"),
        "{}",
        exception.message
    );
    let stats = fake.stats();
    assert!(stats.longest_miss >= 20, "{stats:?}");
    assert_eq!(stats.reflexes, 1);
}

#[test]
fn a_burst_longer_than_the_udp_timeout_is_a_network_error() {
    let _serial = serial();
    let fake = FakeRobot::start(FakeConfig::default()).unwrap();
    let robot = connect(&fake);
    let error = run_torques(&robot, 5000, |n, _| {
        if n == 20 {
            fake.inject(Fault::LoseStates { count: 1500 });
        }
        [0.0; 7]
    })
    .unwrap_err();
    match error {
        FrankaError::Network(message) => assert_eq!(message, "libfranka: UDP receive: Timeout"),
        other => panic!("expected a network error, got {other:?}"),
    }
}

#[test]
fn disconnect_ends_the_loop_with_a_network_error_and_the_next_client_finds_a_reflex() {
    let _serial = serial();
    let fake = FakeRobot::start(FakeConfig::default()).unwrap();
    let robot = connect(&fake);
    let started = Instant::now();
    let error = run_torques(&robot, 5000, |n, _| {
        if n == 50 {
            fake.inject(Fault::Disconnect);
        }
        [0.0; 7]
    })
    .unwrap_err();
    assert!(
        matches!(&error, FrankaError::Network(m) if m.contains("closed")),
        "{error:?}"
    );
    assert!(started.elapsed() < StdDuration::from_millis(900));
    drop(robot);

    std::thread::sleep(StdDuration::from_millis(50));
    let robot = connect(&fake);
    let state = fresh_state(&robot);
    assert_eq!(state.robot_mode, RobotMode::Reflex);
    assert!(
        state
            .last_motion_errors
            .get("communication_constraints_violation")
    );
    robot.automatic_error_recovery().unwrap();
    assert_eq!(fresh_state(&robot).robot_mode, RobotMode::Idle);
}

/// The orientation error (rotation vector, base frame) that turns the pose `t` into `target`.
fn orientation_error(t: &[f64; 16], target: &Matrix3<f64>) -> Vector3<f64> {
    let r = Matrix3::new(t[0], t[4], t[8], t[1], t[5], t[9], t[2], t[6], t[10]);
    let q = |m: Matrix3<f64>| {
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
        UnitQuaternion::new_normalize(q.into_inner())
    };
    (q(*target) * q(r).inverse()).scaled_axis()
}

#[test]
fn the_surface_pushes_back_on_a_cartesian_impedance_press() {
    let _serial = serial();
    let x0 = ee_fk(&READY_POSE, &IDENTITY);
    let surface_z = x0[14] - 0.01;
    let fake = FakeRobot::start(FakeConfig {
        surface: Some(crate::Surface {
            z: surface_z,
            ..crate::Surface::default()
        }),
        ..tolerant()
    })
    .unwrap();
    let robot = connect(&fake);
    robot
        .set_collision_behavior(
            [10.0; 7], [80.0; 7], [10.0; 7], [80.0; 7], [5.0; 6], [100.0; 6], [5.0; 6], [100.0; 6],
        )
        .unwrap();
    let model = robot.load_model().unwrap();
    let start = robot.read_once().unwrap();
    let target = Vector3::new(start.O_T_EE[12], start.O_T_EE[13], start.O_T_EE[14] - 0.03);
    let target_rotation = Matrix3::new(
        start.O_T_EE[0],
        start.O_T_EE[4],
        start.O_T_EE[8],
        start.O_T_EE[1],
        start.O_T_EE[5],
        start.O_T_EE[9],
        start.O_T_EE[2],
        start.O_T_EE[6],
        start.O_T_EE[10],
    );
    // A Cartesian impedance law: 1000 N/m toward a point 3 cm below the start, 2 cm under the
    // surface, so that it presses with about 20 N once it rests on it.
    let (k, d, k_rot, d_rot, d_null) = (1000.0, 60.0, 30.0, 2.0, 0.5);
    let mut last = None;
    robot
        .control_torques(
            |state, _| {
                let j = SMatrix::<f64, 6, 7>::from_column_slice(
                    &model.zero_jacobian(Frame::EndEffector, state),
                );
                let twist = j * SMatrix::<f64, 7, 1>::from_column_slice(&state.dq);
                let x = Vector3::new(state.O_T_EE[12], state.O_T_EE[13], state.O_T_EE[14]);
                let force = k * (target - x) - d * twist.fixed_rows::<3>(0);
                let torque = k_rot * orientation_error(&state.O_T_EE, &target_rotation)
                    - d_rot * twist.fixed_rows::<3>(3);
                let wrench = Vector6::new(
                    force[0], force[1], force[2], torque[0], torque[1], torque[2],
                );
                let tau = j.transpose() * wrench;
                let tau: [f64; 7] = std::array::from_fn(|i| tau[i] - d_null * state.dq[i]);
                last = Some(*state);
                if state.time.as_millis() - start.time.as_millis() >= 800 {
                    motion_finished(Torques::new(tau))
                } else {
                    Torques::new(tau)
                }
            },
            true,
            MAX_CUTOFF_FREQUENCY,
        )
        .unwrap();
    let last = last.unwrap();
    assert!(
        last.O_F_ext_hat_K[2] < -10.0 && last.O_F_ext_hat_K[2] > -30.0,
        "pressing down with about 20 N must read that push, a negative z force: {:?}",
        last.O_F_ext_hat_K
    );
    assert!(last.O_F_ext_hat_K[0].abs() < 1.0 && last.O_F_ext_hat_K[1].abs() < 1.0);
    assert_eq!(
        last.cartesian_contact[2], 1.0,
        "{:?}",
        last.cartesian_contact
    );
    assert_eq!(last.cartesian_contact[0], 0.0);
    assert_eq!(last.cartesian_collision, [0.0; 6]);
    let z = last.O_T_EE[14];
    assert!(
        z < surface_z && z > surface_z - 0.003,
        "z = {z}, surface {surface_z}"
    );
}

#[test]
fn the_stats_count_commands_and_the_commanded_torque_rate() {
    let _serial = serial();
    let fake = FakeRobot::start(tolerant()).unwrap();
    let robot = connect(&fake);
    let last = run_torques(&robot, 100, |n, _| {
        let mut tau = [0.0; 7];
        if n > 10 {
            tau[6] = 0.3;
        }
        tau
    })
    .unwrap();
    let stats = fake.stats();
    assert_eq!(stats.moves, 1);
    assert!(stats.commands >= 95 && stats.commands <= 110, "{stats:?}");
    // A 0.3 Nm step between consecutive commands 1 ms apart is 300 Nm/s; 150 if one was lost.
    let rate = stats.max_torque_rate[6];
    assert!(rate > 140.0 && rate < 300.0 + 1e-9, "{stats:?}");
    assert_eq!(stats.max_torque_rate[..6], [0.0; 6]);
    assert_eq!(stats.last_torques[6], 0.3);
    assert!(stats.cycles > 100);
    assert!(stats.longest_miss < 50, "{stats:?}");
    assert!(
        last.control_command_success_rate > 0.5,
        "{}",
        last.control_command_success_rate
    );
    assert_eq!(
        last.tau_J_d[6], 0.3,
        "the state reports the commanded torque"
    );
}

#[test]
fn set_ee_and_set_load_change_the_state_as_on_the_robot() {
    let _serial = serial();
    let mut f_t_ne = IDENTITY;
    f_t_ne[14] = 0.1034;
    let fake = FakeRobot::start(FakeConfig {
        flange_to_nominal_ee: f_t_ne,
        ..tolerant()
    })
    .unwrap();
    let robot = connect(&fake);
    let before = fresh_state(&robot);
    assert_eq!(before.F_T_NE, f_t_ne);
    assert_eq!(before.O_T_EE, ee_fk(&READY_POSE, &f_t_ne));

    let mut ne_t_ee = IDENTITY;
    ne_t_ee[14] = 0.05;
    robot.set_ee(ne_t_ee).unwrap();
    robot
        .set_load(
            0.5,
            [0.0, 0.0, 0.03],
            [1e-3, 0.0, 0.0, 0.0, 1e-3, 0.0, 0.0, 0.0, 1e-3],
        )
        .unwrap();
    let after = fresh_state(&robot);
    let mut f_t_ee = IDENTITY;
    f_t_ee[14] = 0.1034 + 0.05;
    assert_eq!(after.NE_T_EE, ne_t_ee);
    assert!(max_abs_diff(&after.F_T_EE, &f_t_ee) < 1e-15);
    assert!(max_abs_diff(&after.O_T_EE, &ee_fk(&READY_POSE, &f_t_ee)) < 1e-12);
    // The tool points down in the ready pose, so 5 cm more tool is 5 cm lower.
    assert!((before.O_T_EE[14] - after.O_T_EE[14] - 0.05).abs() < 1e-6);
    assert_eq!(after.m_load, 0.5);
    assert_eq!(after.F_x_Cload, [0.0, 0.0, 0.03]);
}

#[test]
fn a_scripted_hand_guides_the_arm_while_no_motion_runs() {
    let _serial = serial();
    let x0 = ee_fk(&READY_POSE, &IDENTITY);
    let (x, y, z) = (x0[12], x0[13], x0[14]);
    let fake = FakeRobot::start(FakeConfig {
        hand: Some(HandGuide {
            waypoints: vec![
                ([x, y, z], 0.05),
                ([x + 0.05, y, z], 0.35),
                ([x + 0.05, y, z], 0.6),
            ],
            ..HandGuide::default()
        }),
        ..tolerant()
    })
    .unwrap();
    let robot = connect(&fake);
    let start = Instant::now();
    let mut modes = Vec::new();
    let mut max_pull: f64 = 0.0;
    robot
        .read(|state| {
            modes.push(state.robot_mode);
            // The hand pulls along +x: the arm resists along -x.
            max_pull = max_pull.max(-state.O_F_ext_hat_K[0]);
            start.elapsed() < StdDuration::from_millis(300)
        })
        .unwrap();
    assert!(modes.contains(&RobotMode::Guiding), "{modes:?}");
    assert!(max_pull > 1.0, "the hand pulls along +x: {max_pull}");
    // A motion is refused while the hand guides the arm.
    assert!(matches!(
        run_torques(&robot, 10, |_, _| [0.0; 7]),
        Err(FrankaError::Command(_))
    ));
    std::thread::sleep(StdDuration::from_millis(450));
    let end = fresh_state(&robot);
    assert_eq!(end.robot_mode, RobotMode::Idle);
    assert_eq!(end.dq, [0.0; 7]);
    assert!(
        (end.O_T_EE[12] - (x + 0.05)).abs() < 0.015,
        "the end effector followed the hand: x = {} vs {}",
        end.O_T_EE[12],
        x + 0.05
    );
    assert!(
        (end.O_T_EE[14] - z).abs() < 0.015,
        "z = {} vs {z}",
        end.O_T_EE[14]
    );
    let later = fresh_state(&robot);
    assert_eq!(later.q, end.q, "after the hand lets go the arm holds still");

    // A hand started at run time, from where the arm now is, 3 cm up.
    let (x1, z1) = (later.O_T_EE[12], later.O_T_EE[14]);
    fake.guide(HandGuide {
        waypoints: vec![
            ([x1, y, z1], 0.0),
            ([x1, y, z1 + 0.03], 0.2),
            ([x1, y, z1 + 0.03], 0.45),
        ],
        ..HandGuide::default()
    })
    .unwrap();
    std::thread::sleep(StdDuration::from_millis(100));
    assert_eq!(fake.state().robot_mode, FakeMode::Guiding);
    std::thread::sleep(StdDuration::from_millis(450));
    let lifted = fresh_state(&robot);
    assert_eq!(lifted.robot_mode, RobotMode::Idle);
    let rise = lifted.O_T_EE[14] - z1;
    assert!(rise > 0.02 && rise < 0.035, "lifted by {rise}");
    assert!(
        fake.guide(HandGuide::default()).is_err(),
        "a hand needs waypoints"
    );
}

#[test]
fn a_malformed_request_closes_its_connection_and_the_fake_serves_on() {
    use std::io::{Read, Write};
    let _serial = serial();
    let fake = FakeRobot::start(tolerant()).unwrap();
    let mut raw = std::net::TcpStream::connect(fake.address()).unwrap();
    raw.set_read_timeout(Some(StdDuration::from_secs(2)))
        .unwrap();
    // A header announcing a 5-byte message, shorter than the header itself.
    let mut header = Vec::new();
    for word in [0u32, 0, 5] {
        header.extend_from_slice(&word.to_le_bytes());
    }
    raw.write_all(&header).unwrap();
    let mut buffer = [0u8; 16];
    assert_eq!(
        raw.read(&mut buffer).unwrap(),
        0,
        "the fake closes the connection"
    );

    let robot = connect(&fake);
    assert_eq!(robot.read_once().unwrap().q, READY_POSE);
}

#[test]
fn stop_and_drop_end_the_server() {
    let _serial = serial();
    let fake = FakeRobot::start(tolerant()).unwrap();
    let address = fake.address();
    fake.stop();
    fake.stop();
    std::thread::sleep(StdDuration::from_millis(20));
    assert!(std::net::TcpStream::connect(&address).is_err());
}

#[test]
fn joint_and_cartesian_motion_generators_are_tracked() {
    let _serial = serial();
    let fake = FakeRobot::start(tolerant()).unwrap();
    let robot = connect(&fake);

    let start = robot.read_once().unwrap().q_d;
    let mut time = 0.0;
    let mut cycles = 0;
    let mut slowest: f64 = f64::INFINITY;
    robot
        .control_joint_positions(
            |state, period| {
                time += period.as_secs_f64();
                cycles += 1;
                if (100..400).contains(&cycles) {
                    slowest = slowest.min(state.dq_d[3]);
                }
                // A short burst of lost states mid-move: the desired values must stay where the
                // last command put them, or franka-rs's rate limiter overshoots the target.
                if cycles == 150 || cycles == 300 {
                    fake.inject(Fault::LoseStates { count: 3 });
                }
                let mut q = start;
                q[3] += 0.1 * (1.0 - (std::f64::consts::PI * time / 0.5).cos());
                let output = JointPositions::new(q);
                if time >= 0.5 {
                    motion_finished(output)
                } else {
                    output
                }
            },
            ControllerMode::JointImpedance,
            true,
            MAX_CUTOFF_FREQUENCY,
        )
        .unwrap();
    let after = fresh_state(&robot);
    assert!(
        slowest > 0.3,
        "the desired velocity must not drop when states are lost: {slowest}"
    );
    assert!(
        (after.q[3] - start[3] - 0.2).abs() < 2e-3,
        "{}",
        after.q[3] - start[3]
    );
    assert!(max_abs_diff(&after.q[..3], &start[..3]) < 1e-9);

    let pose = after.O_T_EE;
    let mut time = 0.0;
    robot
        .control_cartesian_pose(
            |_, period| {
                time += period.as_secs_f64();
                let mut target = pose;
                target[14] -= 0.01 * (1.0 - (std::f64::consts::PI * time / 0.5).cos());
                let output = CartesianPose::new(target);
                if time >= 0.5 {
                    motion_finished(output)
                } else {
                    output
                }
            },
            ControllerMode::CartesianImpedance,
            true,
            MAX_CUTOFF_FREQUENCY,
        )
        .unwrap();
    let moved = fresh_state(&robot);
    assert!(
        (pose[14] - moved.O_T_EE[14] - 0.02).abs() < 1e-3,
        "{}",
        pose[14] - moved.O_T_EE[14]
    );
    assert!(max_abs_diff(&moved.O_T_EE[..12], &pose[..12]) < 1e-3);
    assert!((moved.O_T_EE[12] - pose[12]).abs() < 1e-3);
}

#[test]
fn stop_from_another_thread_preempts_the_motion() {
    let _serial = serial();
    let fake = FakeRobot::start(tolerant()).unwrap();
    let robot = std::sync::Arc::new(connect(&fake));
    let control = {
        let robot = std::sync::Arc::clone(&robot);
        std::thread::spawn(move || {
            robot.control_torques(|_, _| Torques::new([0.0; 7]), true, MAX_CUTOFF_FREQUENCY)
        })
    };
    std::thread::sleep(StdDuration::from_millis(200));
    robot.stop().unwrap();
    match control.join().unwrap() {
        Err(FrankaError::Control(exception)) => {
            assert_eq!(exception.message, "libfranka: Move command preempted!");
            assert_eq!(exception.move_status, Some(MoveStatus::Preempted));
        }
        other => panic!("expected a preempted motion, got {other:?}"),
    }
    assert_eq!(fresh_state(&robot).robot_mode, RobotMode::Idle);
    run_torques(&robot, 20, |_, _| [0.0; 7]).expect("a motion runs after stop");
}
