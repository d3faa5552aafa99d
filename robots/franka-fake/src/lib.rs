//! A fake Franka robot: the FCI wire protocol on loopback, a rigid-body arm behind it, and faults
//! on demand, so that sous's real-robot backend can be tested and dry-run without hardware.
//!
//! The fake speaks the protocol a `franka::Robot` (franka-rs) speaks to a control box, with
//! franka-rs's own wire structs: FCI v5 (the Panda / FER, the default) or FCI v10 (the FR3). It
//! listens on `127.0.0.1` only, on ephemeral ports, and serves one client at a time:
//!
//! ```no_run
//! use franka::{FciVersion, RealtimeConfig, Robot, RobotOptions, VersionPolicy};
//! use sous_franka_fake::{FakeConfig, FakeRobot};
//!
//! let fake = FakeRobot::start(FakeConfig::default())?;
//! let options = RobotOptions::new(RealtimeConfig::Ignore)
//!     .with_version(VersionPolicy::Exact(FciVersion::V5));
//! let robot = Robot::with_options(&fake.address(), options)?;
//! let state = robot.read_once()?;
//! assert_eq!(state.q, FakeConfig::default().q0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! `Robot::new`, which probes FCI v10 first and reconnects as v5, works too.
//!
//! # What the robot does
//!
//! * **Commands.** `Connect` (the client's UDP port is where states go), `Move` (answered
//!   `MotionStarted`, later `Success`, `Preempted`, or `ReflexAborted`), `StopMove`,
//!   `AutomaticErrorRecovery`, every setter (stored; refused during a motion, as the robot does),
//!   `GetCartesianLimit` (an inactive wall), `SetFilters`, and on v10 `GetRobotModel` (franka-rs's
//!   FR3 URDF). `LoadModelLibrary` is answered with an error status: there is no model library to
//!   hand out, and `Robot::load_model` on an FER needs none. A request that does not parse closes
//!   its connection; the next client is served as usual.
//! * **States.** One UDP state per millisecond on a fixed schedule, `message_id` counting
//!   milliseconds. The arm is franka-rs's model of it (`franka::Model::native_fer`, or the FR3's):
//!   under an external controller `M(q) q̈ = τ_cmd − c(q, q̇) − d q̇ + Jᵀ F_env` with gravity
//!   compensated, integrated at 4 substeps per millisecond; under the robot's own controllers the
//!   arm tracks the motion generator's command exactly; with no motion it holds still. Joints stop
//!   at their URDF limits. `SetLoad` enters the mass matrix; `SetEE` and `SetK` move `O_T_EE` and
//!   the stiffness frame as on the robot (`F_T_EE = F_T_NE · NE_T_EE`, `F_T_NE` from
//!   [`FakeConfig::flange_to_nominal_ee`]). The desired values (`q_d`, `dq_d`, `O_T_EE_c`, ...)
//!   follow the commands, so franka-rs's rate limiters work against them.
//! * **Environment.** An optional horizontal [`Surface`] pushes up on the end-effector point below
//!   its height, and a scripted [`HandGuide`] ([`FakeConfig::hand`], or [`FakeRobot::guide`] at
//!   run time) can drag the arm while no motion runs; the robot then reports `Guiding` mode and
//!   refuses a `Move`, as it does while its guiding button is held.
//! * **Contact and collision.** `joint_contact` / `cartesian_contact` are 1 where the external
//!   torque / wrench (stiffness frame) exceeds the lower `SetCollisionBehavior` thresholds,
//!   `joint_collision` / `cartesian_collision` above the upper ones; a collision during a motion
//!   is a `joint_reflex` / `cartesian_reflex`. The fake starts with libfranka's
//!   `setDefaultBehavior` thresholds (20 N, 20 Nm and so on), so pressing harder than 20 N during a
//!   motion without raising them is a reflex, as on the robot. A joint faster than its velocity
//!   limit during a motion is a `joint_velocity_violation`.
//! * **Watchdog.** A motion that receives no command for [`FakeConfig::max_missed_commands`]
//!   consecutive cycles is aborted with `communication_constraints_violation`, as the control box
//!   does. `control_command_success_rate` is the fraction of the last 100 cycles in which a
//!   command arrived.
//!
//! # Wrench sign convention
//!
//! `O_F_ext_hat_K` (and `K_F_ext_hat_K`, `tau_ext_hat_filtered`, [`FakeArmState::O_F_ext_hat_K`])
//! is, as on the real robot, the wrench the arm exerts **on its environment**, the opposite of the
//! one the environment exerts on it (libfranka issue #26: pulling the hand down along a frame's +z
//! reads a negative z): force in N in the base frame, torque in Nm about the stiffness frame's
//! origin. Pressing the end effector down onto the surface reads a **negative z force**; a hand
//! pulling the end effector along +x reads a negative x force. `tau_ext_hat_filtered =
//! Jᵀ O_F_ext_hat_K`, `tau_J = tau_J_d − tau_ext_hat_filtered` (no gravity term: the fake's arm is
//! gravity compensated and its torque sensors read only commanded and external torques). Each of
//! the six
//! components carries independent Gaussian noise of standard deviation
//! [`FakeConfig::wrench_noise`] (default 0.05), from a seeded xorshift generator.
//!
//! # Faults, and what a franka-rs client sees
//!
//! Faults come from [`FakeConfig::faults`] (at seconds after the first `Move`) or from
//! [`FakeRobot::inject`] (at the next cycle):
//!
//! * [`Fault::Reflex`]: the motion ends with `ReflexAborted` and the state reports `Reflex` mode
//!   with the reason in `current_errors` and `last_motion_errors`. The control loop returns
//!   `FrankaError::Control` whose message is
//!   `libfranka: Move command aborted: motion aborted by reflex! ["<reason>"]` plus the success
//!   rate line, with `move_status == Some(ReflexAborted)`. A `Move` is then refused
//!   (`FrankaError::Command`, `... command not possible in the current mode ("Reflex")!`) until
//!   `automatic_error_recovery`, which succeeds and returns the robot to `Idle`.
//! * [`Fault::LoseStates`]: the next `count` states are not sent. franka-rs has no lost-packet
//!   error of its own: it blocks for the next state, so it sends no commands meanwhile and the
//!   watchdog above aborts the motion after `max_missed_commands` (default 20) cycles. When the
//!   states resume the client gets the reflex's `FrankaError::Control` naming
//!   `communication_constraints_violation` and `packets lost in a row in the last sample: N`. A
//!   burst longer than franka-rs's 1 s UDP timeout ends the loop first with
//!   `FrankaError::Network("libfranka: UDP receive: Timeout")`.
//! * [`Fault::Disconnect`]: the command connection is closed and, 5 cycles later, the state
//!   stream stops; the client's loop ends with `FrankaError::Network("libfranka: server closed
//!   connection")` (its per-cycle connection check). The running motion is then aborted by the
//!   watchdog, so a client that reconnects finds the robot in `Reflex` mode.
//!
//! [`FakeRobot::stats`] counts cycles, commands, missed commands, the commanded torque rate and
//! reflexes; [`FakeRobot::state`] is the last state as the server sent it.
//!
//! # The gripper
//!
//! [`FakeGripper`] is a separate fake Franka Hand for `franka::Gripper` (its own TCP/UDP
//! session, as on the robot): `Homing`, `Move`, `Grasp` on an optional object of configured
//! width, `Stop`, and a width state every 10 ms. See the [`gripper`] module.
//!
//! # The binary
//!
//! `sous-franka-fake [--config FILE.ron] [--port P]` starts one fake, prints its address
//! (`127.0.0.1:PORT`) as one line on stdout and runs until killed. A bad configuration file exits
//! with status 2 and `file:line:col: message`.
//!
//! # Limitations
//!
//! * The robot's own controllers are ideal: joint and Cartesian motion generators are tracked
//!   exactly (Cartesian ones by damped least squares), the elbow command is only echoed, and the
//!   joint / Cartesian impedances set are stored but not simulated.
//! * The robot's motion-generator checks (discontinuities, jerk limits, torque rate) are not
//!   enforced; [`FakeStats::max_torque_rate`] reports the torque rate so that a test can.
//! * The surface has no friction: it pushes along +z only.
//! * The gripper's fingers move at constant speed and its grasp force is not simulated.

mod arm;
pub mod config;
mod error;
pub mod gripper;
mod robot;
mod sim;
mod wire;

pub use config::{FakeConfig, FakeFci, Fault, HandGuide, READY_POSE, Surface, TimedFault};
pub use error::FakeError;
pub use gripper::{FakeGripper, FakeGripperState, GripperConfig};
pub use robot::{FakeArmState, FakeMode, FakeRobot, FakeStats};

#[cfg(test)]
mod tests;
