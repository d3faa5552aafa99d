//! One millisecond of the robot: faults, commands, the watchdog, the arm, the checks and the
//! state that goes out.

use std::net::{Shutdown, SocketAddr, UdpSocket};

use nalgebra::{UnitQuaternion, Vector3, Vector6};

use super::{
    Connection, DISCONNECT_GRACE_CYCLES, Desired, GUIDING_LOCK, SUCCESS_WINDOW, Sim, elbow_of,
};
use crate::arm::{
    CYCLE, EePose, Environment, Frames, Payload, orientation_of, rotation_error, rotation_of,
};
use crate::config::{Fault, HandGuide, Surface, TimedFault};
use crate::robot::FakeArmState;
use crate::wire::{Controller, Generator, MoveReply, WireCommand, WireState};

impl Sim {
    // ---- the cycle ---------------------------------------------------------------------------

    fn fire(&mut self, fault: Fault) {
        match fault {
            Fault::LoseStates { count } => self.lose = self.lose.saturating_add(count),
            Fault::Reflex { reason } => self.raise_named_reflex(&reason),
            Fault::Disconnect => {
                if let Some(connection) = self.connection.take() {
                    let _ = connection.writer.shutdown(Shutdown::Both);
                    self.lingering = connection.udp.map(|udp| (udp, DISCONNECT_GRACE_CYCLES));
                }
            }
        }
    }

    fn fire_due_faults(&mut self) {
        for fault in std::mem::take(&mut self.injected) {
            self.fire(fault);
        }
        let Some(clock) = self.fault_clock else {
            return;
        };
        let elapsed = (self.message_id - clock) as f64 * CYCLE;
        // Faults are sorted by time; fire the due prefix.
        let due = self.faults.partition_point(|f| f.at <= elapsed + 1e-9);
        let fired: Vec<TimedFault> = self.faults.drain(..due).collect();
        for timed in fired {
            self.fire(timed.fault);
        }
    }

    /// Takes this cycle's commands; returns whether one arrived for the running motion.
    fn take_commands(&mut self, commands: &[(SocketAddr, WireCommand)]) -> bool {
        let client = self.connection.as_ref().and_then(|c| c.udp);
        let mut arrived = false;
        for (from, command) in commands {
            if Some(*from) != client {
                continue;
            }
            self.stats.commands += 1;
            self.stats.last_torques = command.tau_J_d;
            // A command with a non-finite number is discarded as if it had been lost.
            if self.motion.is_none() || !command.is_finite() {
                continue;
            }
            arrived = true;
            self.record_torque_rate(command);
            let finished = self.motion.as_mut().is_some_and(|motion| {
                let newer = motion
                    .command
                    .is_none_or(|c| command.message_id > c.message_id);
                if newer {
                    motion.command = Some(*command);
                    motion.fresh = true;
                }
                if motion.modes.generator == Generator::None {
                    command.torque_command_finished
                } else {
                    command.motion_generation_finished
                }
            });
            if finished {
                self.end_motion(MoveReply::Success);
                self.desired_from_measurement();
            }
        }
        arrived
    }

    fn record_torque_rate(&mut self, command: &WireCommand) {
        let (previous, dt_ms) = match self.previous_command {
            Some((_, id)) if command.message_id <= id => return,
            Some((tau, id)) => (tau, command.message_id - id),
            None => ([0.0; 7], 1),
        };
        let dt = dt_ms as f64 * CYCLE;
        for ((max, tau), before) in self
            .stats
            .max_torque_rate
            .iter_mut()
            .zip(command.tau_J_d)
            .zip(previous)
        {
            *max = max.max((tau - before).abs() / dt);
        }
        self.previous_command = Some((command.tau_J_d, command.message_id));
    }

    /// The control box's watchdog: a motion that misses too many commands in a row is aborted.
    fn watch_commands(&mut self, arrived: bool) {
        let limit = self.config.max_missed_commands as u64;
        let Some(motion) = self.motion.as_mut() else {
            return;
        };
        if arrived {
            motion.missed_run = 0;
            return;
        }
        motion.missed_run += 1;
        self.stats.missed_commands += 1;
        self.stats.longest_miss = self.stats.longest_miss.max(motion.missed_run);
        if motion.missed_run >= limit {
            self.raise_named_reflex("communication_constraints_violation");
        }
    }

    fn push_window(&mut self, arrived: bool) {
        self.window[self.window_index] = arrived;
        self.window_index = (self.window_index + 1) % SUCCESS_WINDOW;
    }

    fn success_rate(&self) -> f64 {
        self.window.iter().filter(|&&a| a).count() as f64 / SUCCESS_WINDOW as f64
    }

    /// One millisecond of the robot.
    pub(crate) fn cycle(&mut self, udp: &UdpSocket, commands: &[(SocketAddr, WireCommand)]) {
        self.message_id += 1;
        self.fire_due_faults();
        let arrived = self.take_commands(commands);
        self.watch_commands(arrived);
        self.push_window(arrived);
        self.advance_arm();
        self.check_velocity();
        let mut state = self.build_state();
        if self.check_collisions(&state) {
            // The reflex shows in this very state, as it would on the robot.
            self.write_modes(&mut state);
        }
        self.stream(udp, &state);
    }

    /// Moves the arm one cycle in whatever way the current mode moves it.
    fn advance_arm(&mut self) {
        let frames = self.frames();
        let payload = self.payload();
        let friction = self.config.joint_friction;
        let surface = self.config.surface;
        self.guiding = false;
        if let Some(motion) = self.motion.as_mut() {
            let (command, modes) = (motion.command, motion.modes);
            let fresh = std::mem::take(&mut motion.fresh);
            match command {
                Some(command) if fresh => {
                    self.desired_from_command(modes.generator, &command, &frames)
                }
                // A cycle without a new command: the robot extrapolates the motion generator's
                // last acceleration (what franka-rs's TOL_NUMBER_PACKETS_LOST margin assumes).
                Some(_) => self.extrapolate_desired(modes.generator),
                None => {}
            }
            if modes.controller == Controller::External {
                let tau = command.map_or([0.0; 7], |c| c.tau_J_d);
                let mut env = Env::new(surface, None);
                let (mut q, mut dq) = (self.q, self.dq);
                self.arm
                    .step_dynamics(&mut q, &mut dq, &tau, friction, &payload, &frames, &mut env);
                (self.q, self.dq) = (q, dq);
            } else if command.is_some() {
                self.track(modes.generator, &frames);
            }
            return;
        }
        if !self.reflex_mode && self.advance_hand(&frames, &payload, friction, surface) {
            return;
        }
        // Idle or in a reflex: the brakes and the joint impedance hold the arm.
        self.dq = [0.0; 7];
        self.desired_from_measurement();
    }

    /// Lets the scripted hand drag the arm, if it is touching it now; returns whether it was.
    fn advance_hand(
        &mut self,
        frames: &Frames,
        payload: &Payload,
        friction: f64,
        surface: Option<Surface>,
    ) -> bool {
        let Some(hand) = self.hand.as_mut() else {
            return false;
        };
        let t = self.message_id.saturating_sub(hand.start) as f64 * CYCLE;
        let Some(target) = hand.guide.target(t) else {
            let last = hand.guide.waypoints.last().map_or(0.0, |w| w.1);
            if t > last {
                self.hand = None;
            }
            return false;
        };
        let pose = self.arm.ee(&self.q, frames);
        let (anchor, orientation) = *hand.hold.get_or_insert((pose.position(), pose.rotation()));
        let pull = HandPull {
            target: Vector3::from(target),
            anchor,
            orientation,
            gains: HandGains::of(&hand.guide),
            unlocked: self.guiding_mode,
        };
        let mut env = Env::new(surface, Some(pull));
        let (mut q, mut dq) = (self.q, self.dq);
        self.arm.step_dynamics(
            &mut q, &mut dq, &[0.0; 7], friction, payload, frames, &mut env,
        );
        (self.q, self.dq) = (q, dq);
        self.guiding = true;
        self.desired_from_measurement();
        true
    }

    /// The robot's own controllers track the motion generator's desired values (idealised as
    /// exact).
    fn track(&mut self, generator: Generator, frames: &Frames) {
        let before = self.q;
        let d = self.desired;
        match generator {
            Generator::JointPosition => self.q = d.q_d,
            Generator::JointVelocity => {
                for i in 0..7 {
                    self.q[i] += d.dq_d[i] * CYCLE;
                }
            }
            Generator::CartesianPosition => {
                let target_rotation = orientation_of(&d.O_T_EE_c);
                let target = Vector3::new(d.O_T_EE_c[12], d.O_T_EE_c[13], d.O_T_EE_c[14]);
                // Two damped least-squares iterations land within micrometres of a pose one
                // rate-limited cycle away.
                for _ in 0..2 {
                    let pose = self.arm.ee(&self.q, frames);
                    let error = rotation_error(&pose.rotation(), &target_rotation);
                    let step = Vector6::from_iterator(
                        (target - pose.position())
                            .iter()
                            .chain(error.iter())
                            .copied(),
                    );
                    let dq = self.arm.resolve(&pose, &step);
                    self.q.iter_mut().zip(dq).for_each(|(q, dq)| *q += dq);
                }
            }
            Generator::CartesianVelocity => {
                let pose = self.arm.ee(&self.q, frames);
                let step = Vector6::from_column_slice(&d.O_dP_EE_c) * CYCLE;
                let dq = self.arm.resolve(&pose, &step);
                self.q.iter_mut().zip(dq).for_each(|(q, dq)| *q += dq);
            }
            Generator::Idle | Generator::None => {}
        }
        let mut dq: [f64; 7] = std::array::from_fn(|i| (self.q[i] - before[i]) / CYCLE);
        let mut q = self.q;
        self.arm.clamp_to_limits(&mut q, &mut dq);
        if q != self.q {
            dq = std::array::from_fn(|i| (q[i] - before[i]) / CYCLE);
        }
        (self.q, self.dq) = (q, dq);
    }

    /// The desired values follow the newest command, differentiated over one cycle.
    fn desired_from_command(
        &mut self,
        generator: Generator,
        command: &WireCommand,
        frames: &Frames,
    ) {
        let d = &mut self.desired;
        match generator {
            Generator::JointPosition => {
                for i in 0..7 {
                    let dq_d = (command.q_c[i] - d.q_d[i]) / CYCLE;
                    d.ddq_d[i] = (dq_d - d.dq_d[i]) / CYCLE;
                    d.dq_d[i] = dq_d;
                    d.q_d[i] = command.q_c[i];
                }
            }
            Generator::JointVelocity => {
                for i in 0..7 {
                    d.ddq_d[i] = (command.dq_c[i] - d.dq_d[i]) / CYCLE;
                    d.dq_d[i] = command.dq_c[i];
                }
                d.q_d = self.q;
            }
            Generator::CartesianPosition => {
                let old = orientation_of(&d.O_T_EE_c);
                let new = orientation_of(&command.O_T_EE_c);
                let w = rotation_error(&old, &new) / CYCLE;
                let twist: [f64; 6] = std::array::from_fn(|k| {
                    if k < 3 {
                        (command.O_T_EE_c[12 + k] - d.O_T_EE_c[12 + k]) / CYCLE
                    } else {
                        w[k - 3]
                    }
                });
                d.O_ddP_EE_c = std::array::from_fn(|k| (twist[k] - d.O_dP_EE_c[k]) / CYCLE);
                d.O_dP_EE_c = twist;
                d.O_T_EE_c = command.O_T_EE_c;
            }
            Generator::CartesianVelocity => {
                for k in 0..6 {
                    d.O_ddP_EE_c[k] = (command.O_dP_EE_c[k] - d.O_dP_EE_c[k]) / CYCLE;
                }
                d.O_dP_EE_c = command.O_dP_EE_c;
                d.O_T_EE_c = self.arm.ee(&self.q, frames).o_t_ee;
            }
            Generator::Idle | Generator::None => {
                d.q_d = self.q;
            }
        }
        let elbow = if command.valid_elbow {
            command.elbow_c
        } else {
            elbow_of(&self.q)
        };
        let d = &mut self.desired;
        let delbow = (elbow[0] - d.elbow_c[0]) / CYCLE;
        d.ddelbow_c = [(delbow - d.delbow_c[0]) / CYCLE, 0.0];
        d.delbow_c = [delbow, 0.0];
        d.elbow_c = elbow;
    }

    /// One cycle of the desired values without a command: constant acceleration.
    fn extrapolate_desired(&mut self, generator: Generator) {
        let d = &mut self.desired;
        match generator {
            Generator::JointPosition | Generator::JointVelocity => {
                for i in 0..7 {
                    d.dq_d[i] += d.ddq_d[i] * CYCLE;
                    d.q_d[i] += d.dq_d[i] * CYCLE;
                }
            }
            Generator::CartesianPosition | Generator::CartesianVelocity => {
                for k in 0..6 {
                    d.O_dP_EE_c[k] += d.O_ddP_EE_c[k] * CYCLE;
                }
                let w = Vector3::new(d.O_dP_EE_c[3], d.O_dP_EE_c[4], d.O_dP_EE_c[5]) * CYCLE;
                let turned = UnitQuaternion::from_scaled_axis(w) * orientation_of(&d.O_T_EE_c);
                let r = turned.to_rotation_matrix();
                for col in 0..3 {
                    for row in 0..3 {
                        d.O_T_EE_c[4 * col + row] = r[(row, col)];
                    }
                    d.O_T_EE_c[12 + col] += d.O_dP_EE_c[col] * CYCLE;
                }
            }
            Generator::Idle | Generator::None => {}
        }
        let delbow = d.delbow_c[0] + d.ddelbow_c[0] * CYCLE;
        d.delbow_c[0] = delbow;
        d.elbow_c[0] += delbow * CYCLE;
    }

    /// Outside a motion the desired values are the measured ones, as a real robot reports them.
    fn desired_from_measurement(&mut self) {
        let pose = self.arm.ee(&self.q, &self.frames());
        self.desired = Desired {
            q_d: self.q,
            dq_d: [0.0; 7],
            ddq_d: [0.0; 7],
            O_T_EE_c: pose.o_t_ee,
            O_dP_EE_c: [0.0; 6],
            O_ddP_EE_c: [0.0; 6],
            elbow_c: elbow_of(&self.q),
            delbow_c: [0.0; 2],
            ddelbow_c: [0.0; 2],
        };
    }

    /// A joint faster than its limit during a motion is the robot's `joint_velocity_violation`.
    fn check_velocity(&mut self) {
        if self.motion.is_none() {
            return;
        }
        let limits = self.arm.limits.velocity;
        let finite = self.q.iter().chain(&self.dq).all(|v| v.is_finite());
        if !finite {
            // Cannot happen with finite commands and a positive-definite mass matrix; should it,
            // the arm is put back at rest where it was last known.
            self.q = self.snapshot.q;
            self.raise_named_reflex("instability_detected");
        } else if self.dq.iter().zip(limits).any(|(v, l)| v.abs() > l) {
            self.raise_named_reflex("joint_velocity_violation");
        }
    }

    /// Contact above the upper collision thresholds during a motion is a reflex; returns whether
    /// one was raised.
    fn check_collisions(&mut self, state: &WireState) -> bool {
        if self.motion.is_none() {
            return false;
        }
        if state.cartesian_collision.iter().any(|&c| c > 0.5) {
            self.raise_named_reflex("cartesian_reflex");
        } else if state.joint_collision.iter().any(|&c| c > 0.5) {
            self.raise_named_reflex("joint_reflex");
        } else {
            return false;
        }
        true
    }

    /// The state of this cycle, from the arm and the environment.
    fn build_state(&mut self) -> WireState {
        let frames = self.frames();
        let pose = self.arm.ee(&self.q, &frames);
        let sensed = self.sense_wrench(&pose, &frames);
        let tau_J_d = match &self.motion {
            Some(m) if m.modes.controller == Controller::External => {
                m.command.map_or([0.0; 7], |c| c.tau_J_d)
            }
            _ => [0.0; 7],
        };
        // The joints' torque sensors read the command and what the environment does to the arm.
        let tau_J: [f64; 7] = std::array::from_fn(|i| tau_J_d[i] - sensed.tau_ext[i]);
        let dtau_J: [f64; 7] = std::array::from_fn(|i| (tau_J[i] - self.tau_J_previous[i]) / CYCLE);
        self.tau_J_previous = tau_J;
        let t = self.thresholds;
        let d = self.desired;
        let mut state = WireState {
            message_id: self.message_id,
            O_T_EE: pose.o_t_ee,
            O_T_EE_d: d.O_T_EE_c,
            F_T_EE: frames.f_t_ee,
            EE_T_K: frames.ee_t_k,
            F_T_NE: self.f_t_ne(),
            NE_T_EE: self.ne_t_ee,
            m_load: self.load.mass,
            I_load: self.load.inertia,
            F_x_Cload: self.load.com,
            elbow: elbow_of(&self.q),
            elbow_d: d.elbow_c,
            tau_J,
            tau_J_d,
            dtau_J,
            q: self.q,
            q_d: d.q_d,
            dq: self.dq,
            dq_d: d.dq_d,
            ddq_d: d.ddq_d,
            joint_contact: above(&sensed.tau_ext, &t.lower_torque),
            cartesian_contact: above(&sensed.k_f, &t.lower_force),
            joint_collision: above(&sensed.tau_ext, &t.upper_torque),
            cartesian_collision: above(&sensed.k_f, &t.upper_force),
            tau_ext_hat_filtered: sensed.tau_ext,
            O_F_ext_hat_K: sensed.o_f,
            K_F_ext_hat_K: sensed.k_f,
            O_dP_EE_d: d.O_dP_EE_c,
            O_ddP_O: franka::model::DEFAULT_GRAVITY_EARTH,
            elbow_c: d.elbow_c,
            delbow_c: d.delbow_c,
            ddelbow_c: d.ddelbow_c,
            O_T_EE_c: d.O_T_EE_c,
            O_dP_EE_c: d.O_dP_EE_c,
            O_ddP_EE_c: d.O_ddP_EE_c,
            theta: self.q,
            dtheta: self.dq,
            control_command_success_rate: self.success_rate(),
            ..WireState::default()
        };
        self.write_modes(&mut state);
        state
    }

    /// The mode fields of a state: modes, errors and the robot mode.
    fn write_modes(&self, state: &mut WireState) {
        let (generator, controller) = match &self.motion {
            Some(m) => (m.modes.generator, m.modes.controller),
            None => (Generator::Idle, Controller::JointImpedance),
        };
        state.motion_generator_mode = generator as u8;
        state.controller_mode = controller as u8;
        state.errors = self.errors;
        state.reflex_reason = self.reflex_reason;
        state.robot_mode = self.mode().wire();
    }

    /// The external wrench as the robot's estimate reports it: the environment's true wrench plus
    /// noise, in the base and the stiffness frame, and the joint torques it causes.
    fn sense_wrench(&mut self, pose: &EePose, frames: &Frames) -> SensedWrench {
        let twist = pose.twist(&self.dq);
        let pull = self.hand_pull_for_report(pose);
        let true_wrench = Env::new(self.config.surface, pull).external(pose, &twist);
        let sigma = self.config.wrench_noise;
        let wrench_ee = Vector6::from_fn(|k, _| true_wrench[k] + sigma * self.noise.normal());
        let o_t_k = self.arm.stiffness_pose(&self.q, frames);
        let r_k = rotation_of(&o_t_k);
        // The force acts at the end-effector point; its torque is taken about the stiffness frame.
        let lever = pose.position() - Vector3::new(o_t_k[12], o_t_k[13], o_t_k[14]);
        let force = wrench_ee.fixed_rows::<3>(0).into_owned();
        let torque = wrench_ee.fixed_rows::<3>(3).into_owned() + lever.cross(&force);
        let (force_k, torque_k) = (r_k.transpose() * force, r_k.transpose() * torque);
        // The robot reports the wrench it exerts on its environment: the opposite of the one the
        // environment exerts on it (crate docs, "Wrench sign convention").
        let tau_on_robot = pose.joint_torques(&wrench_ee);
        SensedWrench {
            o_f: std::array::from_fn(|k| -if k < 3 { force[k] } else { torque[k - 3] }),
            k_f: std::array::from_fn(|k| -if k < 3 { force_k[k] } else { torque_k[k - 3] }),
            tau_ext: std::array::from_fn(|k| -tau_on_robot[k]),
        }
    }

    /// The hand's pull at the current pose, for the reported wrench, when it is guiding.
    fn hand_pull_for_report(&self, pose: &EePose) -> Option<HandPull> {
        if !self.guiding {
            return None;
        }
        let hand = self.hand.as_ref()?;
        let t = self.message_id.saturating_sub(hand.start) as f64 * CYCLE;
        let target = hand.guide.target(t)?;
        let (anchor, orientation) = hand.hold.unwrap_or((pose.position(), pose.rotation()));
        Some(HandPull {
            target: Vector3::from(target),
            anchor,
            orientation,
            gains: HandGains::of(&hand.guide),
            unlocked: self.guiding_mode,
        })
    }

    /// Sends (or loses) the state, and records what it said.
    fn stream(&mut self, udp: &UdpSocket, state: &WireState) {
        self.stats.success_rate = state.control_command_success_rate;
        self.snapshot = FakeArmState {
            time_ms: state.message_id,
            q: state.q,
            dq: state.dq,
            O_T_EE: state.O_T_EE,
            O_F_ext_hat_K: state.O_F_ext_hat_K,
            tau_J_d: state.tau_J_d,
            robot_mode: self.mode(),
        };
        let target = match (&self.connection, &mut self.lingering) {
            (Some(Connection { udp: Some(udp), .. }), _) => Some(*udp),
            (_, Some((udp, remaining))) if *remaining > 0 => {
                *remaining -= 1;
                Some(*udp)
            }
            _ => None,
        };
        let Some(target) = target else {
            return;
        };
        if self.lose > 0 {
            self.lose -= 1;
            return;
        }
        state.encode(self.version, &mut self.datagram);
        // A send that fails (the client's socket is gone) is a lost state, nothing more.
        if udp.send_to(&self.datagram, target).is_ok() {
            self.stats.cycles += 1;
        }
    }
}

/// The reported external wrench of one state.
struct SensedWrench {
    /// `O_F_ext_hat_K`.
    o_f: [f64; 6],
    /// `K_F_ext_hat_K`.
    k_f: [f64; 6],
    /// `tau_ext_hat_filtered`.
    tau_ext: [f64; 7],
}

/// 1.0 where `|value|` exceeds its threshold, else 0.0: the state's contact and collision flags.
fn above<const N: usize>(values: &[f64; N], thresholds: &[f64; N]) -> [f64; N] {
    std::array::from_fn(|i| f64::from(u8::from(values[i].abs() > thresholds[i])))
}

/// A hand's spring-damper gains, copied out of its [`HandGuide`] so a cycle allocates nothing.
#[derive(Debug, Clone, Copy)]
struct HandGains {
    stiffness: f64,
    damping: f64,
    rotational_stiffness: f64,
    rotational_damping: f64,
}

impl HandGains {
    fn of(guide: &HandGuide) -> HandGains {
        HandGains {
            stiffness: guide.stiffness,
            damping: guide.damping,
            rotational_stiffness: guide.rotational_stiffness,
            rotational_damping: guide.rotational_damping,
        }
    }
}

/// A hand's pull on the end effector.
#[derive(Debug, Clone, Copy)]
struct HandPull {
    target: Vector3<f64>,
    anchor: Vector3<f64>,
    orientation: UnitQuaternion<f64>,
    gains: HandGains,
    /// `SetGuidingMode`'s translational and rotational freedoms.
    unlocked: [bool; 6],
}

/// The environment of one cycle: the surface and, while it guides, the hand.
struct Env {
    surface: Option<Surface>,
    hand: Option<HandPull>,
}

impl Env {
    fn new(surface: Option<Surface>, hand: Option<HandPull>) -> Env {
        Env { surface, hand }
    }

    /// The wrench the environment exerts on the robot (base frame, torque at the end effector).
    fn external(&self, pose: &EePose, twist: &Vector6<f64>) -> Vector6<f64> {
        let mut wrench = Vector6::zeros();
        let p = pose.position();
        if let Some(surface) = &self.surface {
            let depth = surface.z - p.z;
            if depth > 0.0 {
                let push = surface.stiffness * depth - surface.damping * twist[2];
                wrench[2] += push.max(0.0);
            }
        }
        if let Some(hand) = &self.hand {
            for k in 0..3 {
                if hand.unlocked[k] {
                    wrench[k] += hand.gains.stiffness * (hand.target[k] - p[k])
                        - hand.gains.damping * twist[k];
                }
            }
            let error = rotation_error(&pose.rotation(), &hand.orientation);
            for k in 0..3 {
                wrench[3 + k] += hand.gains.rotational_stiffness * error[k]
                    - hand.gains.rotational_damping * twist[3 + k];
            }
        }
        wrench
    }
}

impl Environment for Env {
    fn wrench(&mut self, pose: &EePose, twist: &Vector6<f64>) -> Vector6<f64> {
        let mut wrench = self.external(pose, twist);
        if let Some(hand) = &self.hand {
            // The robot itself holds the axes guiding mode locked; that is not an external force.
            let p = pose.position();
            for k in 0..3 {
                if !hand.unlocked[k] {
                    wrench[k] +=
                        GUIDING_LOCK.0 * (hand.anchor[k] - p[k]) - GUIDING_LOCK.1 * twist[k];
                }
            }
        }
        wrench
    }
}
