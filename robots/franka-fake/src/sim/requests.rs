//! The TCP requests: `Connect`, `Move`, `StopMove`, recovery and the setters, answered as the
//! control box answers them.

use std::net::{Ipv4Addr, SocketAddr};

use franka::wire::robot::{v5, v10};
use franka::wire::{ROBOT_HEADER_LEN, f64s_to_f64};

use super::{ActiveHand, Load, Malformed, Sim, Thresholds, expect_empty};
use crate::wire::{self, Cmd, INVALID_ARGUMENT, MoveReply, NOT_POSSIBLE, SUCCESS, request};

impl Sim {
    // ---- requests ----------------------------------------------------------------------------

    pub(crate) fn handle(
        &mut self,
        generation: u64,
        command: u32,
        command_id: u32,
        message: &[u8],
    ) -> Result<(), Malformed> {
        let cmd = Cmd::from_wire(self.version, command).ok_or(Malformed)?;
        let payload_len = message.len() - ROBOT_HEADER_LEN;
        let status = match cmd {
            Cmd::Connect => {
                let request = request!(v10::ConnectRequest, message).ok_or(Malformed)?;
                let accepted = request.version.get() == wire::version_number(self.version);
                if accepted {
                    let udp = SocketAddr::from((Ipv4Addr::LOCALHOST, request.udp_port.get()));
                    if let Some(connection) = self.connection.as_mut() {
                        connection.udp = Some(udp);
                    }
                    if let Some(hand) = self.config_hand.take() {
                        self.hand = Some(ActiveHand::new(hand, self.message_id + 1));
                    }
                }
                let reply = wire::connect_reply(accepted, self.version);
                self.send(generation, command, command_id, &reply);
                return Ok(());
            }
            Cmd::Move => {
                let reply =
                    match wire::decode_move(self.version, message).map_err(|()| Malformed)? {
                        None => MoveReply::InvalidArgumentRejected,
                        Some(modes) => self.start_motion(generation, command_id, modes),
                    };
                reply.byte(self.version)
            }
            Cmd::StopMove => {
                expect_empty(payload_len)?;
                self.end_motion(MoveReply::Preempted);
                SUCCESS
            }
            Cmd::AutomaticErrorRecovery => {
                expect_empty(payload_len)?;
                if self.motion.is_some() {
                    NOT_POSSIBLE
                } else {
                    self.reflex_mode = false;
                    self.errors = [false; franka::errors::ERROR_COUNT];
                    SUCCESS
                }
            }
            Cmd::GetCartesianLimit => {
                request!(v5::GetCartesianLimitRequest, message).ok_or(Malformed)?;
                let reply = wire::cartesian_limit_reply();
                self.send(generation, command, command_id, &reply);
                return Ok(());
            }
            Cmd::LoadModelLibrary => {
                request!(v5::LoadModelLibraryRequest, message).ok_or(Malformed)?;
                // The fake has no model library to hand out; a client uses
                // `franka::Model::native_fer` (what `Robot::load_model` does on an FER) instead.
                v5::LoadModelLibraryStatus::Error.to_u8()
            }
            Cmd::GetRobotModel => {
                expect_empty(payload_len)?;
                let mut reply = vec![SUCCESS];
                reply.extend_from_slice(franka::model::FR3_URDF.as_bytes());
                self.send(generation, command, command_id, &reply);
                return Ok(());
            }
            setter => self.set(setter, message)?,
        };
        self.send(generation, command, command_id, &[status]);
        Ok(())
    }

    /// The setters: parse, refuse during a motion as the robot does, store.
    fn set(&mut self, cmd: Cmd, message: &[u8]) -> Result<u8, Malformed> {
        /// A setter's answer once its payload parsed.
        fn answer(moving: bool, valid: bool) -> u8 {
            if moving {
                NOT_POSSIBLE
            } else if !valid {
                INVALID_ARGUMENT
            } else {
                SUCCESS
            }
        }
        let moving = self.motion.is_some();
        let finite = |values: &[f64]| values.iter().all(|v| v.is_finite());
        let status = match cmd {
            Cmd::SetCollisionBehavior => {
                let r = request!(v10::SetCollisionBehaviorRequest, message).ok_or(Malformed)?;
                let thresholds = Thresholds {
                    lower_torque: f64s_to_f64(&r.lower_torque_thresholds_nominal),
                    upper_torque: f64s_to_f64(&r.upper_torque_thresholds_nominal),
                    lower_force: f64s_to_f64(&r.lower_force_thresholds_nominal),
                    upper_force: f64s_to_f64(&r.upper_force_thresholds_nominal),
                };
                let all = [
                    &thresholds.lower_torque[..],
                    &thresholds.upper_torque,
                    &thresholds.lower_force,
                    &thresholds.upper_force,
                    &f64s_to_f64(&r.lower_torque_thresholds_acceleration),
                    &f64s_to_f64(&r.upper_torque_thresholds_acceleration),
                    &f64s_to_f64(&r.lower_force_thresholds_acceleration),
                    &f64s_to_f64(&r.upper_force_thresholds_acceleration),
                ];
                let valid = all
                    .iter()
                    .all(|v| v.iter().all(|x| x.is_finite() && *x >= 0.0));
                let status = answer(moving, valid);
                if status == SUCCESS {
                    self.thresholds = thresholds;
                }
                status
            }
            Cmd::SetJointImpedance => {
                let r = request!(v10::SetJointImpedanceRequest, message).ok_or(Malformed)?;
                answer(moving, finite(&f64s_to_f64(&r.K_theta)))
            }
            Cmd::SetCartesianImpedance => {
                let r = request!(v10::SetCartesianImpedanceRequest, message).ok_or(Malformed)?;
                answer(moving, finite(&f64s_to_f64(&r.K_x)))
            }
            Cmd::SetGuidingMode => {
                let r = request!(v10::SetGuidingModeRequest, message).ok_or(Malformed)?;
                let status = answer(moving, true);
                if status == SUCCESS {
                    self.guiding_mode = r.guiding_mode.map(|b| b != 0);
                }
                status
            }
            Cmd::SetEEToK => {
                let r = request!(v10::SetEEToKRequest, message).ok_or(Malformed)?;
                let t = f64s_to_f64(&r.EE_T_K);
                let status = answer(moving, finite(&t));
                if status == SUCCESS {
                    self.ee_t_k = t;
                }
                status
            }
            Cmd::SetNEToEE => {
                let r = request!(v10::SetNEToEERequest, message).ok_or(Malformed)?;
                let t = f64s_to_f64(&r.NE_T_EE);
                let status = answer(moving, finite(&t));
                if status == SUCCESS {
                    self.ne_t_ee = t;
                }
                status
            }
            Cmd::SetLoad => {
                let r = request!(v10::SetLoadRequest, message).ok_or(Malformed)?;
                let load = Load {
                    mass: r.m_load.get(),
                    com: f64s_to_f64(&r.F_x_Cload),
                    inertia: f64s_to_f64(&r.I_load),
                };
                let valid = load.mass.is_finite()
                    && load.mass >= 0.0
                    && finite(&load.com)
                    && finite(&load.inertia);
                let status = answer(moving, valid);
                if status == SUCCESS {
                    self.load = load;
                }
                status
            }
            Cmd::SetFilters => {
                let r = request!(v5::SetFiltersRequest, message).ok_or(Malformed)?;
                let frequencies = [
                    r.joint_position_filter_frequency.get(),
                    r.joint_velocity_filter_frequency.get(),
                    r.cartesian_position_filter_frequency.get(),
                    r.cartesian_velocity_filter_frequency.get(),
                    r.controller_filter_frequency.get(),
                ];
                answer(
                    moving,
                    frequencies.iter().all(|f| f.is_finite() && *f > 0.0),
                )
            }
            _ => return Err(Malformed),
        };
        Ok(status)
    }
}
