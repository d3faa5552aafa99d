//! The FCI wire seen from the robot's side: decoding what a client sends (requests over TCP, robot
//! commands over UDP) with franka-rs's own wire structs, and encoding what a robot sends (the UDP
//! robot state, the status replies).
//!
//! franka-rs's wire structs are packed, little-endian and decoded through its public
//! [`franka::wire::parse_response`]; the state is encoded here field by field in the order of
//! [`franka::wire::robot::v5::RobotState`] (all `double`) or
//! [`franka::wire::robot::v10::RobotState`] (all `float`, plus the accelerometers), which a test
//! checks by decoding it back with franka-rs.

#![allow(
    non_snake_case,
    reason = "the state's fields keep libfranka's names (O_T_EE, tau_J_d, ...)"
)]

use franka::wire::robot::{v5, v10};
use franka::wire::{HeaderLayout, f64s_to_f64};

use crate::config::FakeFci;

/// Largest request the fake accepts: the biggest real one is `SetCollisionBehavior`'s 416-byte
/// payload; anything far beyond is a broken or hostile client.
pub(crate) const MAX_REQUEST_LEN: usize = 4096;

/// A TCP command, named independently of its version's numbering.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Cmd {
    Connect,
    Move,
    StopMove,
    GetCartesianLimit,
    SetCollisionBehavior,
    SetJointImpedance,
    SetCartesianImpedance,
    SetGuidingMode,
    SetEEToK,
    SetNEToEE,
    SetLoad,
    SetFilters,
    AutomaticErrorRecovery,
    LoadModelLibrary,
    GetRobotModel,
}

impl Cmd {
    /// The command a wire id means in `version`, `None` for an id it does not have.
    pub(crate) fn from_wire(version: FakeFci, id: u32) -> Option<Cmd> {
        Some(match version {
            FakeFci::V5 => match v5::Command::from_u32(id)? {
                v5::Command::Connect => Cmd::Connect,
                v5::Command::Move => Cmd::Move,
                v5::Command::StopMove => Cmd::StopMove,
                v5::Command::GetCartesianLimit => Cmd::GetCartesianLimit,
                v5::Command::SetCollisionBehavior => Cmd::SetCollisionBehavior,
                v5::Command::SetJointImpedance => Cmd::SetJointImpedance,
                v5::Command::SetCartesianImpedance => Cmd::SetCartesianImpedance,
                v5::Command::SetGuidingMode => Cmd::SetGuidingMode,
                v5::Command::SetEEToK => Cmd::SetEEToK,
                v5::Command::SetNEToEE => Cmd::SetNEToEE,
                v5::Command::SetLoad => Cmd::SetLoad,
                v5::Command::SetFilters => Cmd::SetFilters,
                v5::Command::AutomaticErrorRecovery => Cmd::AutomaticErrorRecovery,
                v5::Command::LoadModelLibrary => Cmd::LoadModelLibrary,
            },
            FakeFci::V10 => match v10::Command::from_u32(id)? {
                v10::Command::Connect => Cmd::Connect,
                v10::Command::Move => Cmd::Move,
                v10::Command::StopMove => Cmd::StopMove,
                v10::Command::SetCollisionBehavior => Cmd::SetCollisionBehavior,
                v10::Command::SetJointImpedance => Cmd::SetJointImpedance,
                v10::Command::SetCartesianImpedance => Cmd::SetCartesianImpedance,
                v10::Command::SetGuidingMode => Cmd::SetGuidingMode,
                v10::Command::SetEEToK => Cmd::SetEEToK,
                v10::Command::SetNEToEE => Cmd::SetNEToEE,
                v10::Command::SetLoad => Cmd::SetLoad,
                v10::Command::AutomaticErrorRecovery => Cmd::AutomaticErrorRecovery,
                v10::Command::GetRobotModel => Cmd::GetRobotModel,
            },
        })
    }
}

/// The FCI version number a protocol announces in `Connect`.
pub(crate) fn version_number(version: FakeFci) -> u16 {
    match version {
        FakeFci::V5 => v5::ROBOT_VERSION,
        FakeFci::V10 => franka::wire::ROBOT_VERSION,
    }
}

/// Decodes a request payload of exactly `size_of::<T>()` bytes, `None` for any other length.
///
/// `parse_response` wants a whole message (header and payload); the header is skipped unread.
macro_rules! request {
    ($type:ty, $message:expr) => {{
        let message: &[u8] = $message;
        if message.len() == ::franka::wire::ROBOT_HEADER_LEN + ::std::mem::size_of::<$type>() {
            ::franka::wire::parse_response::<$type>(::franka::wire::HeaderLayout::Robot, message)
                .ok()
        } else {
            None
        }
    }};
}
pub(crate) use request;

/// The modes a `Move` asks for, as the state reports them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct MoveModes {
    /// The state's `MotionGeneratorMode` byte (v5 and v10 agree on 0-4; v10 adds `None` = 5).
    pub generator: Generator,
    /// The state's `ControllerMode` byte.
    pub controller: Controller,
}

/// Motion generators, in the state's numbering.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Generator {
    Idle = 0,
    JointPosition = 1,
    JointVelocity = 2,
    CartesianPosition = 3,
    CartesianVelocity = 4,
    /// Torque-only control; FCI v10 only.
    None = 5,
}

/// Controllers, in the state's numbering.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Controller {
    JointImpedance = 0,
    CartesianImpedance = 1,
    External = 2,
}

/// Decodes a `Move` request into the modes it asks for; `Err(())` for a malformed payload,
/// `Ok(None)` for modes the version does not have.
pub(crate) fn decode_move(version: FakeFci, message: &[u8]) -> Result<Option<MoveModes>, ()> {
    let (controller, generator) = match version {
        FakeFci::V5 => {
            let request = request!(v5::MoveRequest, message).ok_or(())?;
            (
                request.controller_mode.get(),
                request.motion_generator_mode.get(),
            )
        }
        FakeFci::V10 => {
            let request = request!(v10::MoveRequest, message).ok_or(())?;
            (
                request.controller_mode.get(),
                request.motion_generator_mode.get(),
            )
        }
    };
    let controller = match v10::MoveControllerMode::from_u32(controller) {
        Some(v10::MoveControllerMode::JointImpedance) => Controller::JointImpedance,
        Some(v10::MoveControllerMode::CartesianImpedance) => Controller::CartesianImpedance,
        Some(v10::MoveControllerMode::ExternalController) => Controller::External,
        None => return Ok(None),
    };
    // Both versions number the request's generators 0-3 alike; only v10 has `None` (4).
    let generator = match v10::MoveMotionGeneratorMode::from_u32(generator) {
        Some(v10::MoveMotionGeneratorMode::JointPosition) => Generator::JointPosition,
        Some(v10::MoveMotionGeneratorMode::JointVelocity) => Generator::JointVelocity,
        Some(v10::MoveMotionGeneratorMode::CartesianPosition) => Generator::CartesianPosition,
        Some(v10::MoveMotionGeneratorMode::CartesianVelocity) => Generator::CartesianVelocity,
        Some(v10::MoveMotionGeneratorMode::None)
            if version == FakeFci::V10 && controller == Controller::External =>
        {
            Generator::None
        }
        _ => return Ok(None),
    };
    Ok(Some(MoveModes {
        generator,
        controller,
    }))
}

/// One robot command a client sent over UDP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct WireCommand {
    pub message_id: u64,
    pub q_c: [f64; 7],
    pub dq_c: [f64; 7],
    pub O_T_EE_c: [f64; 16],
    pub O_dP_EE_c: [f64; 6],
    pub elbow_c: [f64; 2],
    pub valid_elbow: bool,
    pub motion_generation_finished: bool,
    pub tau_J_d: [f64; 7],
    /// FCI v10 only.
    pub torque_command_finished: bool,
}

impl WireCommand {
    /// Whether every number in the command is finite.
    pub(crate) fn is_finite(&self) -> bool {
        self.q_c
            .iter()
            .chain(&self.dq_c)
            .chain(&self.O_T_EE_c)
            .chain(&self.O_dP_EE_c)
            .chain(&self.elbow_c)
            .chain(&self.tau_J_d)
            .all(|v| v.is_finite())
    }
}

/// Size of a robot command datagram: 370 bytes on v5, 371 on v10.
pub(crate) fn command_len(version: FakeFci) -> usize {
    match version {
        FakeFci::V5 => std::mem::size_of::<v5::RobotCommand>(),
        FakeFci::V10 => std::mem::size_of::<v10::RobotCommand>(),
    }
}

/// Decodes a robot command datagram; `None` unless it has exactly the version's length.
///
/// `framed` holds [`ROBOT_HEADER_LEN`] unused bytes and then the datagram, so that franka-rs's
/// message parser can be used as it is.
pub(crate) fn decode_command(version: FakeFci, framed: &[u8]) -> Option<WireCommand> {
    macro_rules! fields {
        ($c:expr, $finished:expr) => {
            WireCommand {
                message_id: $c.message_id.get(),
                q_c: f64s_to_f64(&$c.motion.q_c),
                dq_c: f64s_to_f64(&$c.motion.dq_c),
                O_T_EE_c: f64s_to_f64(&$c.motion.O_T_EE_c),
                O_dP_EE_c: f64s_to_f64(&$c.motion.O_dP_EE_c),
                elbow_c: f64s_to_f64(&$c.motion.elbow_c),
                valid_elbow: $c.motion.valid_elbow != 0,
                motion_generation_finished: $c.motion.motion_generation_finished != 0,
                tau_J_d: f64s_to_f64(&$c.control.tau_J_d),
                torque_command_finished: $finished,
            }
        };
    }
    match version {
        FakeFci::V5 => {
            let c = request!(v5::RobotCommand, framed)?;
            Some(fields!(c, false))
        }
        FakeFci::V10 => {
            let c = request!(v10::RobotCommand, framed)?;
            Some(fields!(c, c.control.torque_command_finished != 0))
        }
    }
}

/// Status bytes of the replies the fake gives, in the version's numbering.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum MoveReply {
    Success,
    MotionStarted,
    Preempted,
    CommandNotPossibleRejected,
    InvalidArgumentRejected,
    ReflexAborted,
}

impl MoveReply {
    pub(crate) fn byte(self, version: FakeFci) -> u8 {
        match version {
            FakeFci::V5 => match self {
                MoveReply::Success => v5::MoveStatus::Success,
                MoveReply::MotionStarted => v5::MoveStatus::MotionStarted,
                MoveReply::Preempted => v5::MoveStatus::Preempted,
                MoveReply::CommandNotPossibleRejected => v5::MoveStatus::CommandNotPossibleRejected,
                MoveReply::InvalidArgumentRejected => v5::MoveStatus::InvalidArgumentRejected,
                MoveReply::ReflexAborted => v5::MoveStatus::ReflexAborted,
            }
            .to_u8(),
            FakeFci::V10 => match self {
                MoveReply::Success => franka::MoveStatus::Success,
                MoveReply::MotionStarted => franka::MoveStatus::MotionStarted,
                MoveReply::Preempted => franka::MoveStatus::Preempted,
                MoveReply::CommandNotPossibleRejected => {
                    franka::MoveStatus::CommandNotPossibleRejected
                }
                MoveReply::InvalidArgumentRejected => franka::MoveStatus::InvalidArgumentRejected,
                MoveReply::ReflexAborted => franka::MoveStatus::ReflexAborted,
            }
            .to_u8(),
        }
    }
}

/// `Success`: the same byte in every status family of both versions.
pub(crate) const SUCCESS: u8 = 0;
/// `kCommandNotPossibleRejected` of the getter/setter, `StopMove` and `AutomaticErrorRecovery`
/// families: 1 in both versions.
pub(crate) const NOT_POSSIBLE: u8 = 1;
/// `kInvalidArgumentRejected` of the getter/setter family: 2 in both versions.
pub(crate) const INVALID_ARGUMENT: u8 = v5::GetterSetterStatus::InvalidArgumentRejected.to_u8();

/// A whole reply message: the robot header (`size` counts it) and the payload.
pub(crate) fn reply(command: u32, command_id: u32, payload: &[u8]) -> Vec<u8> {
    let mut message = HeaderLayout::Robot.encode_header(command, command_id, payload.len());
    message.extend_from_slice(payload);
    message
}

/// The `Connect` reply: status, then the server's version.
pub(crate) fn connect_reply(accepted: bool, version: FakeFci) -> Vec<u8> {
    let status = if accepted {
        v10::ConnectStatus::Success
    } else {
        v10::ConnectStatus::IncompatibleLibraryVersion
    };
    let mut payload = vec![status.to_u8()];
    payload.extend_from_slice(&version_number(version).to_le_bytes());
    payload
}

/// The `GetCartesianLimit` reply (FCI v5): success, an inactive zero-size wall at the origin.
pub(crate) fn cartesian_limit_reply() -> Vec<u8> {
    let mut payload = Vec::with_capacity(std::mem::size_of::<v5::GetCartesianLimitResponse>());
    payload.push(SUCCESS);
    payload.extend(std::iter::repeat_n(0u8, 3 * 8));
    for value in crate::config::IDENTITY {
        payload.extend_from_slice(&value.to_le_bytes());
    }
    payload.push(0);
    payload
}

/// One robot state, in franka-rs's field order, before it is put on the wire.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct WireState {
    pub message_id: u64,
    pub O_T_EE: [f64; 16],
    pub O_T_EE_d: [f64; 16],
    pub F_T_EE: [f64; 16],
    pub EE_T_K: [f64; 16],
    pub F_T_NE: [f64; 16],
    pub NE_T_EE: [f64; 16],
    pub m_ee: f64,
    pub I_ee: [f64; 9],
    pub F_x_Cee: [f64; 3],
    pub m_load: f64,
    pub I_load: [f64; 9],
    pub F_x_Cload: [f64; 3],
    pub elbow: [f64; 2],
    pub elbow_d: [f64; 2],
    pub tau_J: [f64; 7],
    pub tau_J_d: [f64; 7],
    pub dtau_J: [f64; 7],
    pub q: [f64; 7],
    pub q_d: [f64; 7],
    pub dq: [f64; 7],
    pub dq_d: [f64; 7],
    pub ddq_d: [f64; 7],
    pub joint_contact: [f64; 7],
    pub cartesian_contact: [f64; 6],
    pub joint_collision: [f64; 7],
    pub cartesian_collision: [f64; 6],
    pub tau_ext_hat_filtered: [f64; 7],
    pub O_F_ext_hat_K: [f64; 6],
    pub K_F_ext_hat_K: [f64; 6],
    pub O_dP_EE_d: [f64; 6],
    pub O_ddP_O: [f64; 3],
    pub elbow_c: [f64; 2],
    pub delbow_c: [f64; 2],
    pub ddelbow_c: [f64; 2],
    pub O_T_EE_c: [f64; 16],
    pub O_dP_EE_c: [f64; 6],
    pub O_ddP_EE_c: [f64; 6],
    pub theta: [f64; 7],
    pub dtheta: [f64; 7],
    pub motion_generator_mode: u8,
    pub controller_mode: u8,
    pub errors: [bool; franka::errors::ERROR_COUNT],
    pub reflex_reason: [bool; franka::errors::ERROR_COUNT],
    pub robot_mode: u8,
    pub control_command_success_rate: f64,
}

impl Default for WireState {
    fn default() -> Self {
        WireState {
            message_id: 0,
            O_T_EE: [0.0; 16],
            O_T_EE_d: [0.0; 16],
            F_T_EE: [0.0; 16],
            EE_T_K: [0.0; 16],
            F_T_NE: [0.0; 16],
            NE_T_EE: [0.0; 16],
            m_ee: 0.0,
            I_ee: [0.0; 9],
            F_x_Cee: [0.0; 3],
            m_load: 0.0,
            I_load: [0.0; 9],
            F_x_Cload: [0.0; 3],
            elbow: [0.0; 2],
            elbow_d: [0.0; 2],
            tau_J: [0.0; 7],
            tau_J_d: [0.0; 7],
            dtau_J: [0.0; 7],
            q: [0.0; 7],
            q_d: [0.0; 7],
            dq: [0.0; 7],
            dq_d: [0.0; 7],
            ddq_d: [0.0; 7],
            joint_contact: [0.0; 7],
            cartesian_contact: [0.0; 6],
            joint_collision: [0.0; 7],
            cartesian_collision: [0.0; 6],
            tau_ext_hat_filtered: [0.0; 7],
            O_F_ext_hat_K: [0.0; 6],
            K_F_ext_hat_K: [0.0; 6],
            O_dP_EE_d: [0.0; 6],
            O_ddP_O: [0.0; 3],
            elbow_c: [0.0; 2],
            delbow_c: [0.0; 2],
            ddelbow_c: [0.0; 2],
            O_T_EE_c: [0.0; 16],
            O_dP_EE_c: [0.0; 6],
            O_ddP_EE_c: [0.0; 6],
            theta: [0.0; 7],
            dtheta: [0.0; 7],
            motion_generator_mode: 0,
            controller_mode: 0,
            errors: [false; franka::errors::ERROR_COUNT],
            reflex_reason: [false; franka::errors::ERROR_COUNT],
            robot_mode: 0,
            control_command_success_rate: 0.0,
        }
    }
}

/// Size of a state datagram: 2373 bytes on v5, 1377 on v10.
pub(crate) fn state_len(version: FakeFci) -> usize {
    match version {
        FakeFci::V5 => std::mem::size_of::<v5::RobotState>(),
        FakeFci::V10 => std::mem::size_of::<v10::RobotState>(),
    }
}

impl WireState {
    /// Writes the state datagram of `version` into `out` (cleared first).
    pub(crate) fn encode(&self, version: FakeFci, out: &mut Vec<u8>) {
        out.clear();
        out.extend_from_slice(&self.message_id.to_le_bytes());
        // v5 streams every number as a double, v10 as a float.
        let mut put = |values: &[f64]| {
            for &v in values {
                match version {
                    FakeFci::V5 => out.extend_from_slice(&v.to_le_bytes()),
                    FakeFci::V10 => out.extend_from_slice(&(v as f32).to_le_bytes()),
                }
            }
        };
        put(&self.O_T_EE);
        put(&self.O_T_EE_d);
        put(&self.F_T_EE);
        put(&self.EE_T_K);
        put(&self.F_T_NE);
        put(&self.NE_T_EE);
        put(&[self.m_ee]);
        put(&self.I_ee);
        put(&self.F_x_Cee);
        put(&[self.m_load]);
        put(&self.I_load);
        put(&self.F_x_Cload);
        put(&self.elbow);
        put(&self.elbow_d);
        put(&self.tau_J);
        put(&self.tau_J_d);
        put(&self.dtau_J);
        put(&self.q);
        put(&self.q_d);
        put(&self.dq);
        put(&self.dq_d);
        put(&self.ddq_d);
        put(&self.joint_contact);
        put(&self.cartesian_contact);
        put(&self.joint_collision);
        put(&self.cartesian_collision);
        put(&self.tau_ext_hat_filtered);
        put(&self.O_F_ext_hat_K);
        put(&self.K_F_ext_hat_K);
        put(&self.O_dP_EE_d);
        put(&self.O_ddP_O);
        put(&self.elbow_c);
        put(&self.delbow_c);
        put(&self.ddelbow_c);
        put(&self.O_T_EE_c);
        put(&self.O_dP_EE_c);
        put(&self.O_ddP_EE_c);
        put(&self.theta);
        put(&self.dtheta);
        if version == FakeFci::V10 {
            // The FR3's two accelerometer blocks (6x3 floats each); the fake has no base motion.
            put(&[0.0; 36]);
        }
        out.push(self.motion_generator_mode);
        out.push(self.controller_mode);
        out.extend(self.errors.iter().map(|&e| u8::from(e)));
        out.extend(self.reflex_reason.iter().map(|&e| u8::from(e)));
        out.push(self.robot_mode);
        match version {
            FakeFci::V5 => out.extend_from_slice(&self.control_command_success_rate.to_le_bytes()),
            FakeFci::V10 => {
                out.extend_from_slice(&(self.control_command_success_rate as f32).to_le_bytes())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use franka::wire::{ROBOT_HEADER_LEN, parse_response};

    /// A state whose every number differs, so that a field written in the wrong place is seen.
    fn numbered_state() -> WireState {
        let mut counter = 0.0;
        let mut next = || {
            counter += 1.0;
            counter
        };
        let mut fill = |values: &mut [f64]| values.iter_mut().for_each(|v| *v = next());
        let mut s = WireState {
            message_id: 4242,
            ..WireState::default()
        };
        fill(&mut s.O_T_EE);
        fill(&mut s.O_T_EE_d);
        fill(&mut s.F_T_EE);
        fill(&mut s.EE_T_K);
        fill(&mut s.F_T_NE);
        fill(&mut s.NE_T_EE);
        s.m_ee = 0.5;
        fill(&mut s.I_ee);
        fill(&mut s.F_x_Cee);
        s.m_load = 0.25;
        fill(&mut s.I_load);
        fill(&mut s.F_x_Cload);
        fill(&mut s.elbow);
        fill(&mut s.elbow_d);
        fill(&mut s.tau_J);
        fill(&mut s.tau_J_d);
        fill(&mut s.dtau_J);
        fill(&mut s.q);
        fill(&mut s.q_d);
        fill(&mut s.dq);
        fill(&mut s.dq_d);
        fill(&mut s.ddq_d);
        fill(&mut s.joint_contact);
        fill(&mut s.cartesian_contact);
        fill(&mut s.joint_collision);
        fill(&mut s.cartesian_collision);
        fill(&mut s.tau_ext_hat_filtered);
        fill(&mut s.O_F_ext_hat_K);
        fill(&mut s.K_F_ext_hat_K);
        fill(&mut s.O_dP_EE_d);
        fill(&mut s.O_ddP_O);
        fill(&mut s.elbow_c);
        fill(&mut s.delbow_c);
        fill(&mut s.ddelbow_c);
        fill(&mut s.O_T_EE_c);
        fill(&mut s.O_dP_EE_c);
        fill(&mut s.O_ddP_EE_c);
        fill(&mut s.theta);
        fill(&mut s.dtheta);
        s.motion_generator_mode = 2;
        s.controller_mode = 2;
        s.errors[7] = true;
        s.reflex_reason[25] = true;
        s.robot_mode = 4;
        s.control_command_success_rate = 0.75;
        s
    }

    fn framed(bytes: &[u8]) -> Vec<u8> {
        let mut message = vec![0u8; ROBOT_HEADER_LEN];
        message.extend_from_slice(bytes);
        message
    }

    fn check_decoded(s: &WireState, d: &franka::RobotState) {
        assert_eq!(d.time.as_millis(), s.message_id);
        assert_eq!(d.O_T_EE, s.O_T_EE);
        assert_eq!(d.O_T_EE_d, s.O_T_EE_d);
        assert_eq!(d.F_T_EE, s.F_T_EE);
        assert_eq!(d.EE_T_K, s.EE_T_K);
        assert_eq!(d.F_T_NE, s.F_T_NE);
        assert_eq!(d.NE_T_EE, s.NE_T_EE);
        assert_eq!((d.m_ee, d.m_load), (s.m_ee, s.m_load));
        assert_eq!((d.I_ee, d.F_x_Cee), (s.I_ee, s.F_x_Cee));
        assert_eq!((d.I_load, d.F_x_Cload), (s.I_load, s.F_x_Cload));
        assert_eq!((d.elbow, d.elbow_d), (s.elbow, s.elbow_d));
        assert_eq!(
            (d.tau_J, d.tau_J_d, d.dtau_J),
            (s.tau_J, s.tau_J_d, s.dtau_J)
        );
        assert_eq!((d.q, d.q_d, d.dq), (s.q, s.q_d, s.dq));
        assert_eq!((d.dq_d, d.ddq_d), (s.dq_d, s.ddq_d));
        assert_eq!(
            (d.joint_contact, d.cartesian_contact),
            (s.joint_contact, s.cartesian_contact)
        );
        assert_eq!(
            (d.joint_collision, d.cartesian_collision),
            (s.joint_collision, s.cartesian_collision)
        );
        assert_eq!(d.tau_ext_hat_filtered, s.tau_ext_hat_filtered);
        assert_eq!(
            (d.O_F_ext_hat_K, d.K_F_ext_hat_K),
            (s.O_F_ext_hat_K, s.K_F_ext_hat_K)
        );
        assert_eq!((d.O_dP_EE_d, d.O_ddP_O), (s.O_dP_EE_d, s.O_ddP_O));
        assert_eq!(
            (d.elbow_c, d.delbow_c, d.ddelbow_c),
            (s.elbow_c, s.delbow_c, s.ddelbow_c)
        );
        assert_eq!(
            (d.O_T_EE_c, d.O_dP_EE_c, d.O_ddP_EE_c),
            (s.O_T_EE_c, s.O_dP_EE_c, s.O_ddP_EE_c)
        );
        assert_eq!((d.theta, d.dtheta), (s.theta, s.dtheta));
        assert_eq!(d.current_errors.names(), vec!["cartesian_reflex"]);
        assert_eq!(
            d.last_motion_errors.names(),
            vec!["communication_constraints_violation"]
        );
        assert_eq!(d.robot_mode, franka::RobotMode::Reflex);
        assert_eq!(d.control_command_success_rate, 0.75);
    }

    #[test]
    fn a_v5_state_decodes_field_for_field_with_franka_rs() {
        let s = numbered_state();
        let mut bytes = Vec::new();
        s.encode(FakeFci::V5, &mut bytes);
        assert_eq!(bytes.len(), state_len(FakeFci::V5));
        assert_eq!(bytes.len(), 2373);
        let wire: v5::RobotState = parse_response(HeaderLayout::Robot, &framed(&bytes)).unwrap();
        assert_eq!(wire.motion_generator_mode, 2);
        assert_eq!(wire.controller_mode, 2);
        check_decoded(&s, &franka::RobotState::from_wire_v5(&wire));
    }

    #[test]
    fn a_v10_state_decodes_field_for_field_with_franka_rs() {
        // Small integers are exact in f32, so the comparison can stay exact.
        let s = numbered_state();
        let mut bytes = Vec::new();
        s.encode(FakeFci::V10, &mut bytes);
        assert_eq!(bytes.len(), state_len(FakeFci::V10));
        assert_eq!(bytes.len(), 1377);
        let wire: v10::RobotState = parse_response(HeaderLayout::Robot, &framed(&bytes)).unwrap();
        check_decoded(&s, &franka::RobotState::from_wire(&wire));
    }

    #[test]
    fn commands_decode_only_at_their_exact_length() {
        let mut datagram = vec![0u8; command_len(FakeFci::V5)];
        datagram[..8].copy_from_slice(&17u64.to_le_bytes());
        // tau_J_d[0] sits after the message id and the 306-byte motion generator command.
        datagram[8 + 306..8 + 314].copy_from_slice(&1.5f64.to_le_bytes());
        datagram[8 + 305] = 1; // motion_generation_finished
        let command = decode_command(FakeFci::V5, &framed(&datagram)).unwrap();
        assert_eq!(command.message_id, 17);
        assert_eq!(command.tau_J_d[0], 1.5);
        assert!(command.motion_generation_finished);
        assert!(decode_command(FakeFci::V5, &framed(&datagram[..369])).is_none());
        assert!(decode_command(FakeFci::V10, &framed(&datagram)).is_none());
    }

    #[test]
    fn move_requests_map_to_state_modes() {
        let v5_torque = [2u32.to_le_bytes(), 1u32.to_le_bytes()].concat();
        let mut message = vec![0u8; ROBOT_HEADER_LEN];
        message.extend_from_slice(&v5_torque);
        message.extend(std::iter::repeat_n(0u8, 48));
        assert_eq!(
            decode_move(FakeFci::V5, &message),
            Ok(Some(MoveModes {
                generator: Generator::JointVelocity,
                controller: Controller::External
            }))
        );
        message[16..20].copy_from_slice(&4u32.to_le_bytes());
        assert_eq!(decode_move(FakeFci::V5, &message), Ok(None));
        assert_eq!(decode_move(FakeFci::V5, &message[..40]), Err(()));
        assert_eq!(cartesian_limit_reply().len(), 154);
    }
}
