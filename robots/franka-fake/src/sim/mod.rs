//! The robot's state machine: the arm, the modes, the motion, the faults and the client's
//! connection, shared by the TCP thread (requests, in `requests`) and the cycle thread (the 1 kHz
//! step, in `cycle`).

#![allow(
    non_snake_case,
    reason = "state fields keep libfranka's names (O_T_EE, tau_J_d, ...)"
)]

mod cycle;
mod requests;

use std::io::Write;
use std::net::{Shutdown, SocketAddr, TcpStream};

use franka::wire::robot::v5;
use nalgebra::{UnitQuaternion, Vector3};

use crate::arm::{Arm, ArmKind, Frames, Noise, Payload, compose};
use crate::config::{FakeConfig, FakeFci, Fault, HandGuide, IDENTITY, TimedFault};
use crate::error::FakeError;
use crate::robot::{FakeArmState, FakeMode, FakeStats};
use crate::wire::{self, MoveModes, MoveReply, WireCommand};

/// Length of the window `control_command_success_rate` is computed over, in cycles.
const SUCCESS_WINDOW: usize = 100;

/// States still sent after a `Disconnect`, so that a client in its control loop notices the closed
/// connection on its next cycle (`libfranka: server closed connection`) rather than only after its
/// 1 s UDP receive timeout.
const DISCONNECT_GRACE_CYCLES: u32 = 5;

/// Stiffness (N/m) and damping (N·s/m) with which the robot holds a translational axis that
/// `SetGuidingMode` locked while a hand guides it.
const GUIDING_LOCK: (f64, f64) = (2000.0, 150.0);

/// libfranka's `setDefaultBehavior` collision thresholds, which the fake starts with: joint
/// torques (Nm) and Cartesian forces and torques (N, Nm).
const DEFAULT_TORQUE_THRESHOLDS: [f64; 7] = [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0];
const DEFAULT_FORCE_THRESHOLDS: [f64; 6] = [20.0, 20.0, 20.0, 25.0, 25.0, 25.0];

/// The current client's command connection.
#[derive(Debug)]
struct Connection {
    /// A handle of the stream used for writing replies.
    writer: TcpStream,
    /// Distinguishes this connection from earlier ones.
    generation: u64,
    /// Where states go, once the client's `Connect` succeeded.
    udp: Option<SocketAddr>,
}

/// A running motion.
#[derive(Debug)]
struct Motion {
    /// The `Move`'s command id, which its terminal reply carries.
    command_id: u32,
    /// The connection that started it; the terminal reply goes there only.
    generation: u64,
    modes: MoveModes,
    /// The newest command of this motion.
    command: Option<WireCommand>,
    /// Whether `command` arrived in this cycle.
    fresh: bool,
    /// Consecutive cycles without a command.
    missed_run: u64,
}

/// The collision thresholds of `SetCollisionBehavior` (the nominal ones; the fake does not model
/// the acceleration phase).
#[derive(Debug, Clone, Copy)]
struct Thresholds {
    lower_torque: [f64; 7],
    upper_torque: [f64; 7],
    lower_force: [f64; 6],
    upper_force: [f64; 6],
}

/// The load of `SetLoad`.
#[derive(Debug, Clone, Copy, Default)]
struct Load {
    mass: f64,
    com: [f64; 3],
    inertia: [f64; 9],
}

/// A hand script in progress.
#[derive(Debug)]
pub(crate) struct ActiveHand {
    guide: HandGuide,
    /// `message_id` of the script's time zero.
    start: u64,
    /// The pose the end effector had when the hand took hold: its orientation is held, and a
    /// locked axis is held at its position.
    hold: Option<(Vector3<f64>, UnitQuaternion<f64>)>,
}

impl ActiveHand {
    pub(crate) fn new(guide: HandGuide, start: u64) -> ActiveHand {
        ActiveHand {
            guide,
            start,
            hold: None,
        }
    }
}

/// The motion generator's desired values the state reports and a client rate-limits against.
#[derive(Debug, Clone, Copy)]
struct Desired {
    q_d: [f64; 7],
    dq_d: [f64; 7],
    ddq_d: [f64; 7],
    O_T_EE_c: [f64; 16],
    O_dP_EE_c: [f64; 6],
    O_ddP_EE_c: [f64; 6],
    elbow_c: [f64; 2],
    delbow_c: [f64; 2],
    ddelbow_c: [f64; 2],
}

/// Everything the two threads share.
#[derive(Debug)]
pub(crate) struct Sim {
    pub(crate) version: FakeFci,
    config: FakeConfig,
    arm: Arm,
    q: [f64; 7],
    dq: [f64; 7],
    ne_t_ee: [f64; 16],
    ee_t_k: [f64; 16],
    load: Load,
    thresholds: Thresholds,
    guiding_mode: [bool; 6],
    reflex_mode: bool,
    motion: Option<Motion>,
    errors: [bool; franka::errors::ERROR_COUNT],
    reflex_reason: [bool; franka::errors::ERROR_COUNT],
    connection: Option<Connection>,
    /// After a `Disconnect`: where states still go, and for how many more cycles.
    lingering: Option<(SocketAddr, u32)>,
    next_generation: u64,
    /// The `message_id` of the last state (sent or lost).
    pub(crate) message_id: u64,
    /// States still to be lost.
    lose: usize,
    /// Configured faults not yet fired, in time order.
    faults: Vec<TimedFault>,
    /// `message_id` at which the first `Move` was accepted: time zero of the configured faults.
    fault_clock: Option<u64>,
    pub(crate) injected: Vec<Fault>,
    pub(crate) hand: Option<ActiveHand>,
    /// The configured hand, started at the first successful `Connect`.
    config_hand: Option<HandGuide>,
    /// Whether a command arrived, for each of the last [`SUCCESS_WINDOW`] cycles.
    window: [bool; SUCCESS_WINDOW],
    window_index: usize,
    pub(crate) stats: FakeStats,
    noise: Noise,
    desired: Desired,
    /// Per-joint torque and message id of the previous command of the motion, for the rate.
    previous_command: Option<([f64; 7], u64)>,
    tau_J_previous: [f64; 7],
    guiding: bool,
    pub(crate) snapshot: FakeArmState,
    datagram: Vec<u8>,
}

/// A request the fake cannot make sense of; the connection it came on is closed.
#[derive(Debug)]
pub(crate) struct Malformed;

impl Sim {
    pub(crate) fn new(config: FakeConfig) -> Result<Sim, FakeError> {
        let arm = Arm::new(ArmKind::of(config.version))?;
        let mut faults = config.faults.clone();
        faults.sort_by(|a, b| a.at.total_cmp(&b.at));
        let q = config.q0;
        let frames = Frames {
            f_t_ee: config.flange_to_nominal_ee,
            ee_t_k: IDENTITY,
        };
        let pose = arm.ee(&q, &frames);
        let mut sim = Sim {
            version: config.version,
            arm,
            q,
            dq: [0.0; 7],
            ne_t_ee: IDENTITY,
            ee_t_k: IDENTITY,
            load: Load::default(),
            thresholds: Thresholds {
                lower_torque: DEFAULT_TORQUE_THRESHOLDS,
                upper_torque: DEFAULT_TORQUE_THRESHOLDS,
                lower_force: DEFAULT_FORCE_THRESHOLDS,
                upper_force: DEFAULT_FORCE_THRESHOLDS,
            },
            guiding_mode: [true; 6],
            reflex_mode: false,
            motion: None,
            errors: [false; franka::errors::ERROR_COUNT],
            reflex_reason: [false; franka::errors::ERROR_COUNT],
            connection: None,
            lingering: None,
            next_generation: 0,
            message_id: 0,
            lose: 0,
            faults,
            fault_clock: None,
            injected: Vec::new(),
            hand: None,
            config_hand: config.hand.clone(),
            window: [false; SUCCESS_WINDOW],
            window_index: 0,
            stats: FakeStats::default(),
            noise: Noise::new(config.seed),
            desired: Desired {
                q_d: q,
                dq_d: [0.0; 7],
                ddq_d: [0.0; 7],
                O_T_EE_c: pose.o_t_ee,
                O_dP_EE_c: [0.0; 6],
                O_ddP_EE_c: [0.0; 6],
                elbow_c: elbow_of(&q),
                delbow_c: [0.0; 2],
                ddelbow_c: [0.0; 2],
            },
            previous_command: None,
            tau_J_previous: [0.0; 7],
            guiding: false,
            snapshot: FakeArmState::default(),
            datagram: Vec::with_capacity(wire::state_len(config.version)),
            config,
        };
        sim.snapshot = FakeArmState {
            q,
            O_T_EE: pose.o_t_ee,
            ..FakeArmState::default()
        };
        Ok(sim)
    }

    fn f_t_ne(&self) -> [f64; 16] {
        self.config.flange_to_nominal_ee
    }

    fn frames(&self) -> Frames {
        Frames {
            f_t_ee: compose(&self.f_t_ne(), &self.ne_t_ee),
            ee_t_k: self.ee_t_k,
        }
    }

    fn payload(&self) -> Payload {
        // The fake's end effector has no mass of its own (Desk's end-effector data are zero), so
        // the totals are the load's.
        Payload {
            m_total: self.load.mass,
            f_x_ctotal: self.load.com,
            i_total: self.load.inertia,
        }
    }

    fn mode(&self) -> FakeMode {
        if self.reflex_mode {
            FakeMode::Reflex
        } else if self.motion.is_some() {
            FakeMode::Move
        } else if self.guiding {
            FakeMode::Guiding
        } else {
            FakeMode::Idle
        }
    }

    // ---- connections -------------------------------------------------------------------------

    /// Makes `writer` the client's connection, closing any earlier one.
    pub(crate) fn attach(&mut self, writer: TcpStream) -> u64 {
        self.detach_all();
        self.next_generation += 1;
        self.connection = Some(Connection {
            writer,
            generation: self.next_generation,
            udp: None,
        });
        self.next_generation
    }

    /// Forgets connection `generation` when it is still the current one.
    pub(crate) fn detach(&mut self, generation: u64) {
        if self
            .connection
            .as_ref()
            .is_some_and(|c| c.generation == generation)
            && let Some(connection) = self.connection.take()
        {
            let _ = connection.writer.shutdown(Shutdown::Both);
        }
    }

    pub(crate) fn detach_all(&mut self) {
        if let Some(connection) = self.connection.take() {
            let _ = connection.writer.shutdown(Shutdown::Both);
        }
        self.lingering = None;
    }

    pub(crate) fn is_current(&self, generation: u64) -> bool {
        self.connection
            .as_ref()
            .is_some_and(|c| c.generation == generation)
    }

    /// Writes a reply to connection `generation`; a connection that cannot take it is dropped.
    fn send(&mut self, generation: u64, command: u32, command_id: u32, payload: &[u8]) {
        let Some(connection) = self.connection.as_mut() else {
            return;
        };
        if connection.generation != generation {
            return;
        }
        let message = wire::reply(command, command_id, payload);
        if connection.writer.write_all(&message).is_err() {
            self.detach(generation);
        }
    }

    /// The wire id of `Move` (the same in both versions).
    fn move_command(&self) -> u32 {
        v5::Command::Move.to_u32()
    }

    fn start_motion(&mut self, generation: u64, command_id: u32, modes: MoveModes) -> MoveReply {
        if self.reflex_mode || self.motion.is_some() || self.guiding {
            return MoveReply::CommandNotPossibleRejected;
        }
        self.motion = Some(Motion {
            command_id,
            generation,
            modes,
            command: None,
            fresh: false,
            missed_run: 0,
        });
        // `last_motion_errors` are the previous motion's; a new motion starts clean.
        self.reflex_reason = [false; franka::errors::ERROR_COUNT];
        self.previous_command = None;
        self.fault_clock.get_or_insert(self.message_id);
        self.stats.moves += 1;
        MoveReply::MotionStarted
    }

    /// Ends the running motion, if any, answering its `Move` with `reply`; the arm stops.
    fn end_motion(&mut self, reply: MoveReply) {
        if let Some(motion) = self.motion.take() {
            let byte = reply.byte(self.version);
            let command = self.move_command();
            self.send(motion.generation, command, motion.command_id, &[byte]);
            self.dq = [0.0; 7];
        }
    }

    /// A reflex: the motion (if any) ends with `ReflexAborted`, the arm stops, and the robot stays
    /// in `Reflex` mode until `AutomaticErrorRecovery`.
    fn raise_reflex(&mut self, reason: Option<usize>) {
        let mut flags = [false; franka::errors::ERROR_COUNT];
        if let Some(index) = reason {
            flags[index] = true;
        }
        self.errors = flags;
        self.reflex_reason = flags;
        self.reflex_mode = true;
        self.stats.reflexes += 1;
        self.end_motion(MoveReply::ReflexAborted);
        self.dq = [0.0; 7];
    }

    fn raise_named_reflex(&mut self, name: &str) {
        self.raise_reflex(franka::Errors::index_of(name));
    }
}

fn expect_empty(payload_len: usize) -> Result<(), Malformed> {
    if payload_len == 0 {
        Ok(())
    } else {
        Err(Malformed)
    }
}

/// libfranka's elbow: joint 3's position and the sign of joint 4.
fn elbow_of(q: &[f64; 7]) -> [f64; 2] {
    [q[2], if q[3] < 0.0 { -1.0 } else { 1.0 }]
}
