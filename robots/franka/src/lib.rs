//! The real backend of sous: two Franka Pandas (a knife arm and a tong arm) through
//! [franka-rs](https://docs.rs/franka-rs), the pure-Rust FCI client.
//!
//! Each arm has its own thread in franka-rs's 1 kHz torque control loop ([`arm`]). Its callback
//! runs the Cartesian impedance law with a nullspace posture term and the per-cycle part of the
//! safety envelope ([`law`]), reading the executor's latest setpoint from a lock-free triple
//! buffer and publishing the arm's state through another; it never allocates, locks or waits
//! (the tests hold it to that with a counting allocator). The executor ticks the tree on its own
//! thread at the control rate on wall time ([`FrankaBackend::step`]). An arm that fails — a
//! reflex, a lost connection — makes every other arm hold where it is and the run stop with the
//! robot's own reason; `sous robot recover` clears the robot's errors.
//!
//! The setup file `FrankaSetup(…)` ([`setup`]) names each arm's address, which may be a fake robot
//! on loopback (`Fake(FakeRobot(…))`, crate `sous-franka-fake`): the same backend then dry-runs a
//! tree without hardware, which is how its tests run.
//!
//! Frames: the robot's end-effector and stiffness frames are set to the tool, so `O_T_EE`, the
//! model's Jacobian and `O_F_ext_hat_K` are the tool's; the arm's base pose turns them into the
//! world frame, where the executor's commands are. The wrench the monitors see is the one the
//! environment exerts on the tool, as on the simulator ([`arm::FRANKA_WRENCH_SIGN`]).

pub mod arm;
pub mod backend;
pub mod demo;
pub mod gripper;
pub mod law;
pub mod package;
pub mod setup;
pub mod stats;

pub use backend::FrankaBackend;
pub use package::{FrankaPackage, PACKAGE_ID};
pub use setup::{CheckedSetup, FrankaSetup, FrankaSetupError};

#[cfg(test)]
mod tests;
