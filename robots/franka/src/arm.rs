//! One arm's connection and its 1 kHz control thread.
//!
//! The thread connects, configures the robot (collision thresholds, end-effector and stiffness
//! frames, the tool's load), reports ready, and on the backend's word runs franka-rs's torque
//! control loop. Its callback ([`Cycle::run`]) reads the executor's latest setpoint from a
//! triple buffer, computes the torques of [`ArmLaw`], publishes the state through another triple
//! buffer and counts its compute time and period in lock-free histograms. Nothing in it allocates,
//! locks or waits.

use crate::law::{ArmLaw, BaseJacobian, LawFlags, LawInput, LawLimits, Setpoint};
use crate::stats::ArmStats;
use franka::{
    FciVersion, Frame, Model, RealtimeConfig, Robot, RobotOptions, RobotState, Torques,
    VersionPolicy,
};
use nalgebra::{Isometry3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector6};
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

/// The latest state of an arm, in the world frame, as the control callback published it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmSample {
    /// Time (s) since the backend opened, on the host's monotonic clock.
    pub t: f64,
    /// Joint positions (rad).
    pub q: [f64; 7],
    /// Joint velocities (rad/s).
    pub dq: [f64; 7],
    /// Tool pose (`O_T_EE`, the end effector set to the tool).
    pub pose: Isometry3<f64>,
    /// Tool twist `J q̇`.
    pub twist: Vector6<f64>,
    /// External wrench on the tool (`O_F_ext_hat_K`, the stiffness frame at the tool).
    pub external: [f64; 6],
    /// The robot's Cartesian contact flags.
    pub contact: [bool; 6],
    /// Tool Jacobian.
    pub jacobian: BaseJacobian,
    /// The robot's `control_command_success_rate`.
    pub success_rate: f64,
    /// What the callback's envelope did this cycle.
    pub flags: LawFlags,
}

impl ArmSample {
    /// The sample of a robot state, for an arm whose base is at `base` in the world.
    pub fn from_state(state: &RobotState, model: &Model, base: &Isometry3<f64>, t: f64) -> Self {
        let (input, twist) = world_view(state, model, base);
        ArmSample::new(state, &input, twist, t, LawFlags::default())
    }

    /// The sample of a state the control law saw as `input`, at `t`, with what its envelope did.
    fn new(
        state: &RobotState,
        input: &LawInput,
        twist: Vector6<f64>,
        t: f64,
        flags: LawFlags,
    ) -> Self {
        ArmSample {
            t,
            q: state.q,
            dq: state.dq,
            pose: input.pose,
            twist,
            external: input.external,
            contact: state.cartesian_contact.map(|c| c != 0.0),
            jacobian: input.jacobian,
            success_rate: state.control_command_success_rate,
            flags,
        }
    }
}

/// The sign that turns the robot's `O_F_ext_hat_K` into the wrench the environment exerts on the
/// tool, sous's convention (the simulator's: pressing down on the board reads +z). The robot
/// reports the wrench the arm exerts on its environment: pulling the hand down along +z of a frame
/// gives a negative z (libfranka issue #26); the fake robot reports it the same way.
pub const FRANKA_WRENCH_SIGN: f64 = -1.0;

/// A robot state as the control law sees it in the world frame, and the tool's twist.
pub fn world_view(
    state: &RobotState,
    model: &Model,
    base: &Isometry3<f64>,
) -> (LawInput, Vector6<f64>) {
    let r = base.rotation.to_rotation_matrix();
    let jb = BaseJacobian::from_column_slice(&model.zero_jacobian(Frame::EndEffector, state));
    let mut jacobian = BaseJacobian::zeros();
    jacobian
        .fixed_view_mut::<3, 7>(0, 0)
        .copy_from(&(r.matrix() * jb.fixed_view::<3, 7>(0, 0)));
    jacobian
        .fixed_view_mut::<3, 7>(3, 0)
        .copy_from(&(r.matrix() * jb.fixed_view::<3, 7>(3, 0)));
    let f = &state.O_F_ext_hat_K;
    let force = r * nalgebra::Vector3::new(f[0], f[1], f[2]) * FRANKA_WRENCH_SIGN;
    let torque = r * nalgebra::Vector3::new(f[3], f[4], f[5]) * FRANKA_WRENCH_SIGN;
    let twist = jacobian * nalgebra::SVector::<f64, 7>::from(state.dq);
    (
        LawInput {
            q: state.q,
            dq: state.dq,
            pose: base * isometry(&state.O_T_EE),
            jacobian,
            coriolis: model.coriolis(state),
            external: [force.x, force.y, force.z, torque.x, torque.y, torque.z],
        },
        twist,
    )
}

/// A column-major 4×4 homogeneous transform as an isometry (its rotation re-orthonormalised).
pub fn isometry(m: &[f64; 16]) -> Isometry3<f64> {
    let m = Matrix4::from_column_slice(m);
    let r = Rotation3::from_matrix(&m.fixed_view::<3, 3>(0, 0).into_owned());
    Isometry3::from_parts(
        Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// An isometry as a column-major 4×4 transform.
pub fn column_major(iso: &Isometry3<f64>) -> [f64; 16] {
    let m = iso.to_homogeneous();
    let mut out = [0.0; 16];
    out.copy_from_slice(m.as_slice());
    out
}

/// Where an arm's thread is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Phase {
    /// Connecting and configuring.
    Connecting = 0,
    /// Configured, waiting for the backend's word to start control.
    Ready = 1,
    /// In the torque control loop.
    Controlling = 2,
    /// The control loop ended as asked.
    Finished = 3,
    /// The connection or the control loop failed; [`ArmShared::error`] says why.
    Failed = 4,
}

/// What the backend and an arm's thread share.
#[derive(Debug)]
pub struct ArmShared {
    /// The arm's name, for messages.
    pub name: String,
    /// Set by the backend: end the control loop at the next cycle.
    pub finish: AtomicBool,
    phase: AtomicU8,
    /// Why the arm failed, in the robot's own words; written once, outside the callback.
    pub error: Mutex<Option<String>>,
    /// Compute time and period histograms, filled by the callback.
    pub stats: ArmStats,
}

impl ArmShared {
    /// The shared state of a new arm thread called `name`.
    pub fn new(name: &str) -> Self {
        ArmShared {
            name: name.to_string(),
            finish: AtomicBool::new(false),
            phase: AtomicU8::new(Phase::Connecting as u8),
            error: Mutex::new(None),
            stats: ArmStats::default(),
        }
    }

    /// Where the arm's thread is.
    pub fn phase(&self) -> Phase {
        match self.phase.load(Ordering::Acquire) {
            0 => Phase::Connecting,
            1 => Phase::Ready,
            2 => Phase::Controlling,
            3 => Phase::Finished,
            _ => Phase::Failed,
        }
    }

    fn set_phase(&self, phase: Phase) {
        self.phase.store(phase as u8, Ordering::Release);
    }

    fn fail(&self, message: String) {
        if let Ok(mut e) = self.error.lock() {
            e.get_or_insert(message);
        }
        self.set_phase(Phase::Failed);
    }

    /// The failure's message, if the arm failed.
    pub fn failure(&self) -> Option<String> {
        (self.phase() == Phase::Failed).then(|| {
            self.error
                .lock()
                .ok()
                .and_then(|e| e.clone())
                .unwrap_or_else(|| "the control thread failed".to_string())
        })
    }
}

/// How to reach and configure one arm.
#[derive(Debug, Clone)]
pub struct ArmConnection {
    /// The arm's name.
    pub name: String,
    /// `host` or `host:port` of its control box.
    pub address: String,
    /// The control box's FCI version.
    pub fci: FciVersion,
    /// Real-time priority of the control thread.
    pub realtime: RealtimeConfig,
    /// The arm's base in the world frame.
    pub base: Isometry3<f64>,
    /// Flange-to-tool transform.
    pub flange_to_tool: Isometry3<f64>,
    /// Tool mass (kg), centre of mass (m, flange frame) and inertia diagonal (kg·m²).
    pub load: (f64, [f64; 3], [f64; 3]),
    /// Collision thresholds: lower and upper joint torques, lower and upper Cartesian forces.
    pub collision: ([f64; 7], [f64; 7], [f64; 6], [f64; 6]),
    /// The callback's limits.
    pub limits: LawLimits,
}

/// Connects to a robot with the options of an arm, without configuring it.
pub fn connect(address: &str, fci: FciVersion, realtime: RealtimeConfig) -> Result<Robot, String> {
    let options = RobotOptions::new(realtime).with_version(VersionPolicy::Exact(fci));
    Robot::with_options(address, options).map_err(|e| format!("cannot connect to {address}: {e}"))
}

/// The backend's handle on one arm's thread.
#[derive(Debug)]
pub struct ArmLink {
    /// What the thread and the backend share.
    pub shared: Arc<ArmShared>,
    setpoint: triple_buffer::Input<Setpoint>,
    sample: triple_buffer::Output<ArmSample>,
    start: Option<mpsc::Sender<bool>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl ArmLink {
    /// Starts the arm's thread: it connects and configures the robot, then waits for
    /// [`ArmLink::start_control`]. Returns once the robot is configured (or failed to be) or
    /// `timeout` has passed.
    pub fn open(
        connection: ArmConnection,
        epoch: Instant,
        timeout: Duration,
    ) -> Result<Self, String> {
        let shared = Arc::new(ArmShared::new(&connection.name));
        let (setpoint_in, setpoint_out) = triple_buffer::triple_buffer(&Setpoint::HoldHere);
        let placeholder = ArmSample {
            t: 0.0,
            q: [0.0; 7],
            dq: [0.0; 7],
            pose: Isometry3::identity(),
            twist: Vector6::zeros(),
            external: [0.0; 6],
            contact: [false; 6],
            jacobian: BaseJacobian::zeros(),
            success_rate: 0.0,
            flags: LawFlags::default(),
        };
        let (sample_in, sample_out) = triple_buffer::triple_buffer(&placeholder);
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
        let (start_tx, start_rx) = mpsc::channel::<bool>();
        let thread_shared = Arc::clone(&shared);
        let name = connection.name.clone();
        let thread = std::thread::Builder::new()
            .name(format!("sous-franka-{name}"))
            .spawn(move || {
                let mut sample_in = sample_in;
                let prepared = prepare(&connection, epoch, &mut sample_in);
                let (robot, model) = match prepared {
                    Ok(p) => p,
                    Err(e) => {
                        thread_shared.fail(e.clone());
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                thread_shared.set_phase(Phase::Ready);
                let _ = ready_tx.send(Ok(()));
                if !matches!(start_rx.recv(), Ok(true)) {
                    thread_shared.set_phase(Phase::Finished);
                    return;
                }
                thread_shared.set_phase(Phase::Controlling);
                let mut cycle = Cycle {
                    law: ArmLaw::new(connection.limits),
                    setpoint: setpoint_out,
                    sample: sample_in,
                    model,
                    shared: Arc::clone(&thread_shared),
                    epoch,
                    base: connection.base,
                    last_call: None,
                };
                let result = robot.control_torques(
                    |state, period| cycle.run(state, period.as_secs_f64()),
                    true,
                    franka::MAX_CUTOFF_FREQUENCY,
                );
                match result {
                    Ok(()) => thread_shared.set_phase(Phase::Finished),
                    Err(e) => thread_shared.fail(format!("the robot stopped: {e}")),
                }
            })
            .map_err(|e| format!("arm `{name}`: cannot start its control thread: {e}"))?;
        let mut link = ArmLink {
            shared,
            setpoint: setpoint_in,
            sample: sample_out,
            start: Some(start_tx),
            thread: Some(thread),
        };
        match ready_rx.recv_timeout(timeout) {
            Ok(Ok(())) => Ok(link),
            Ok(Err(e)) => {
                link.close();
                Err(format!("arm `{name}`: {e}"))
            }
            Err(_) => {
                link.close();
                Err(format!(
                    "arm `{name}`: the robot did not answer within {} s",
                    timeout.as_secs_f64()
                ))
            }
        }
    }

    /// Starts the torque control loop (the arm holds where it is until the first setpoint).
    pub fn start_control(&mut self) {
        if let Some(tx) = self.start.take() {
            let _ = tx.send(true);
        }
    }

    /// Hands the control callback its next setpoint.
    pub fn write(&mut self, setpoint: Setpoint) {
        self.setpoint.write(setpoint);
    }

    /// The latest state the callback published.
    pub fn read(&mut self) -> &ArmSample {
        self.sample.read()
    }

    /// Ends the control loop (the robot's own controller then holds the arm) and waits for the
    /// thread, at most two seconds: a thread stuck in a network call is left behind.
    pub fn close(&mut self) {
        self.shared.finish.store(true, Ordering::Release);
        if let Some(tx) = self.start.take() {
            let _ = tx.send(false);
        }
        if let Some(thread) = self.thread.take() {
            let deadline = Instant::now() + Duration::from_secs(2);
            while !thread.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(1));
            }
            if thread.is_finished() {
                let _ = thread.join();
            }
        }
    }
}

impl Drop for ArmLink {
    fn drop(&mut self) {
        self.close();
    }
}

/// Connects and configures the robot; publishes its first state.
fn prepare(
    c: &ArmConnection,
    epoch: Instant,
    sample: &mut triple_buffer::Input<ArmSample>,
) -> Result<(Robot, Model), String> {
    let robot = connect(&c.address, c.fci, c.realtime)?;
    let (lt, ut, lf, uf) = c.collision;
    fn said(what: &'static str) -> impl Fn(franka::FrankaError) -> String {
        move |e| format!("{what}: {e}")
    }
    robot
        .set_collision_behavior_simple(lt, ut, lf, uf)
        .map_err(said("set_collision_behavior"))?;
    let state = robot
        .read_once()
        .map_err(said("reading the robot's state"))?;
    // The end effector becomes the tool: F_T_EE = F_T_NE · NE_T_EE.
    let ne_t_ee = isometry(&state.F_T_NE).inverse() * c.flange_to_tool;
    robot
        .set_ee(column_major(&ne_t_ee))
        .map_err(said("set_ee"))?;
    // The stiffness frame (where the wrench estimate refers to) at the tool too.
    robot
        .set_k(franka::robot_state::IDENTITY_TRANSFORM)
        .map_err(said("set_k"))?;
    let (mass, com, inertia) = c.load;
    let inertia = [
        inertia[0], 0.0, 0.0, 0.0, inertia[1], 0.0, 0.0, 0.0, inertia[2],
    ];
    robot
        .set_load(mass, com, inertia)
        .map_err(said("set_load"))?;
    let model = robot
        .load_model()
        .map_err(said("loading the robot's model"))?;
    let state = robot
        .read_once()
        .map_err(said("reading the robot's state"))?;
    sample.write(ArmSample::from_state(
        &state,
        &model,
        &c.base,
        epoch.elapsed().as_secs_f64(),
    ));
    Ok((robot, model))
}

/// What the control callback owns.
pub struct Cycle {
    /// The control law and its envelope.
    pub law: ArmLaw,
    /// The executor's setpoints.
    pub setpoint: triple_buffer::Output<Setpoint>,
    /// Where the state goes.
    pub sample: triple_buffer::Input<ArmSample>,
    /// The robot's model: Jacobian and Coriolis.
    pub model: Model,
    /// Flags and statistics shared with the backend.
    pub shared: Arc<ArmShared>,
    /// The backend's clock.
    pub epoch: Instant,
    /// The arm's base in the world frame.
    pub base: Isometry3<f64>,
    /// When the callback was last called.
    pub last_call: Option<Instant>,
}

impl std::fmt::Debug for Cycle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cycle")
            .field("arm", &self.shared.name)
            .finish_non_exhaustive()
    }
}

impl Cycle {
    /// One control cycle: `period` (s) since the previous one, as franka-rs measures it from
    /// the robot's clock.
    pub fn run(&mut self, state: &RobotState, period: f64) -> Torques {
        let started = Instant::now();
        if let Some(last) = self.last_call {
            self.shared
                .stats
                .record_period(started.duration_since(last));
        }
        self.last_call = Some(started);
        let (input, twist) = world_view(state, &self.model, &self.base);
        let setpoint = *self.setpoint.read();
        let (tau, flags) = self.law.torques(&input, &setpoint, period.max(0.001));
        self.sample.write(ArmSample::new(
            state,
            &input,
            twist,
            started.duration_since(self.epoch).as_secs_f64(),
            flags,
        ));
        self.shared.stats.record_cycle(
            started.elapsed(),
            period,
            state.control_command_success_rate,
        );
        let torques = Torques::new(tau);
        if self.shared.finish.load(Ordering::Acquire) {
            franka::motion_finished(torques)
        } else {
            torques
        }
    }
}
