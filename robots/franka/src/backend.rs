//! [`FrankaBackend`]: the executor's view of the real arms. `observe` reads each arm's latest
//! state from its control thread; `step` hands each thread its next setpoint and returns at the
//! next millisecond of wall time. An arm that fails (a reflex, a lost connection) makes every
//! other arm hold where it is and the step fail with the robot's own reason.

use crate::arm::{ArmConnection, ArmLink, ArmSample};
use crate::gripper::GripperLink;
use crate::law::{LawLimits, Setpoint, Target};
use crate::setup::CheckedSetup;
use sous_api::{
    ArmCommand, ArmInfo, ArmState, Backend, BackendError, BackendInfo, Capabilities, ClockKind,
    MicInfo, Observation, SetupError, Wrench,
};
use std::time::{Duration, Instant};

/// The control period of the FCI: 1 kHz.
pub const CONTROL_PERIOD: f64 = 0.001;

/// How long an arm may take to connect and be configured.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);

/// The description of the robot a checked setup file gives, read without connecting.
pub fn backend_info(checked: &CheckedSetup) -> BackendInfo {
    let s = &checked.setup;
    let mics: Vec<MicInfo> = s
        .microphones
        .iter()
        .flat_map(|m| m.channels.iter())
        .map(|c| MicInfo {
            name: c.name.clone(),
        })
        .collect();
    BackendInfo {
        name: "franka".into(),
        arms: s
            .arms
            .iter()
            .zip(&checked.joints)
            .map(|(a, joints)| ArmInfo {
                name: a.name.clone(),
                base: a.base.isometry(),
                tool: a.role.tool_name().into(),
                joints: joints.clone(),
            })
            .collect(),
        audio_rate: if mics.is_empty() {
            0.0
        } else {
            s.microphones.as_ref().map_or(0.0, |m| m.rate)
        },
        mics,
        // The robot estimates its external wrench every cycle.
        wrench_rate: 1.0 / CONTROL_PERIOD,
        control_period: CONTROL_PERIOD,
        clock: ClockKind::Wall,
        capabilities: Capabilities {
            contact_flags: true,
            ground_truth: false,
        },
    }
}

/// One arm as the backend drives it.
#[derive(Debug)]
struct ArmRuntime {
    name: String,
    link: ArmLink,
    gripper: Option<GripperLink>,
    /// The fake robot this arm talks to, when the setup asks for one; stopped after `link`.
    fake: Option<sous_franka_fake::FakeRobot>,
    sequence: u64,
}

/// The real robot (or its fake): one control thread per arm.
#[derive(Debug)]
pub struct FrankaBackend {
    info: BackendInfo,
    arms: Vec<ArmRuntime>,
    /// The contact microphones, when the setup has them.
    mics: Option<sous_mics::Capture>,
    epoch: Instant,
    next_deadline: Instant,
    overruns: u64,
    failure: Option<String>,
}

impl FrankaBackend {
    /// Connects every arm of a checked setup (starting the fake robots it names), configures
    /// them, and starts their control loops holding where they are.
    pub fn open(checked: &CheckedSetup) -> Result<FrankaBackend, SetupError> {
        let s = &checked.setup;
        let path = checked.path.display();
        let info = backend_info(checked);
        let epoch = Instant::now();
        // The microphones first: a missing device or a wrong rate is bad input, before any arm
        // is connected.
        let mics = match &s.microphones {
            Some(m) => Some(
                sous_mics::Capture::open(&m.config(), epoch)
                    .map_err(|e| SetupError::new(format!("{path}: microphones: {e}")))?,
            ),
            None => None,
        };
        let mut arms = Vec::with_capacity(s.arms.len());
        for (a, joints) in s.arms.iter().zip(&checked.joints) {
            let reached = a
                .reach(s.realtime)
                .map_err(|e| SetupError::new(format!("{path}: {e}")))?;
            let limits = &s.safety;
            let connection = ArmConnection {
                name: a.name.clone(),
                address: reached.address,
                fci: reached.fci,
                realtime: reached.realtime,
                base: a.base.isometry(),
                flange_to_tool: a.tool.flange_to_tool.isometry(),
                load: (a.tool.mass, a.tool.center_of_mass, a.tool.inertia),
                collision: (
                    a.collision.lower_torque,
                    a.collision.upper_torque,
                    a.collision.lower_force,
                    a.collision.upper_force,
                ),
                limits: LawLimits {
                    effort: std::array::from_fn(|i| joints.get(i).map_or(0.0, |j| j.effort)),
                    max_torque_rate: limits.max_joint_torque_rate,
                    max_tracking_error: limits.max_tracking_error,
                    max_tracking_angle: limits.max_tracking_angle,
                    max_stiffness: [limits.max_stiffness, limits.max_rotational_stiffness],
                    max_push: [limits.max_push, limits.max_push_torque],
                    max_force: limits.max_force,
                    nullspace_stiffness: a.impedance.nullspace_stiffness,
                    rest: a.impedance.rest,
                    max_setpoint_age_cycles: (a.impedance.max_setpoint_age / CONTROL_PERIOD).ceil()
                        as u32,
                },
            };
            let link = ArmLink::open(connection, epoch, CONNECT_TIMEOUT)
                .map_err(|e| SetupError::new(format!("{path}: {e}")))?;
            let gripper = match &a.gripper {
                Some(g) => Some(
                    GripperLink::open(&a.name, &g.address, g.speed)
                        .map_err(|e| SetupError::new(format!("{path}: {e}")))?,
                ),
                None => None,
            };
            arms.push(ArmRuntime {
                name: a.name.clone(),
                link,
                gripper,
                fake: reached.fake,
                sequence: 0,
            });
        }
        for arm in &mut arms {
            arm.link.start_control();
        }
        let now = Instant::now();
        Ok(FrankaBackend {
            info,
            arms,
            mics,
            epoch,
            next_deadline: now,
            overruns: 0,
            failure: None,
        })
    }

    /// The fake robot of an arm, when the setup file asked for one (tests and dry runs).
    pub fn fake(&self, arm: &str) -> Option<&sous_franka_fake::FakeRobot> {
        self.arms
            .iter()
            .find(|a| a.name == arm)
            .and_then(|a| a.fake.as_ref())
    }

    /// Checks every arm; on the first failure, every other arm holds where it is and the
    /// failure is kept (and reported again on every later call).
    fn check_arms(&mut self) -> Result<(), BackendError> {
        if self.failure.is_none() {
            let failed = self.arms.iter().find_map(|a| {
                let gripper = a.gripper.as_ref().and_then(GripperLink::failure);
                a.link
                    .shared
                    .failure()
                    .or(gripper)
                    .map(|e| format!("arm `{}`: {e}", a.name))
            });
            if let Some(reason) = failed {
                for arm in &mut self.arms {
                    arm.link.write(Setpoint::HoldHere);
                }
                let others: Vec<&str> = self
                    .arms
                    .iter()
                    .filter(|a| a.link.shared.failure().is_none())
                    .map(|a| a.name.as_str())
                    .collect();
                let held = if others.is_empty() {
                    String::new()
                } else {
                    format!("; holding {} where it is", others.join(", "))
                };
                tracing::error!("{reason}{held}");
                self.failure = Some(format!("{reason}{held}"));
            }
        }
        match &self.failure {
            Some(reason) => Err(BackendError::Robot(reason.clone())),
            None => Ok(()),
        }
    }
}

impl Drop for FrankaBackend {
    fn drop(&mut self) {
        for arm in &mut self.arms {
            arm.link.close();
            if let Some(g) = &mut arm.gripper {
                g.close();
            }
            if let Some(f) = &arm.fake {
                f.stop();
            }
        }
    }
}

fn arm_state(sample: &ArmSample, gripper_width: f64, out: &mut ArmState) {
    out.q = sample.q;
    out.dq = sample.dq;
    out.pose = sample.pose;
    out.twist = sample.twist;
    let e = &sample.external;
    out.wrench = Wrench {
        force: nalgebra::Vector3::new(e[0], e[1], e[2]),
        torque: nalgebra::Vector3::new(e[3], e[4], e[5]),
    };
    out.wrench_t = sample.t;
    out.contact = sample.contact;
    out.gripper_width = gripper_width;
    out.jacobian = Some(sample.jacobian);
}

impl Backend for FrankaBackend {
    fn info(&self) -> &BackendInfo {
        &self.info
    }

    fn now(&self) -> f64 {
        self.epoch.elapsed().as_secs_f64()
    }

    fn observe(&mut self, out: &mut Observation) -> Result<(), BackendError> {
        out.t = self.now();
        out.arms.resize_with(self.arms.len(), ArmState::default);
        for (arm, state) in self.arms.iter_mut().zip(out.arms.iter_mut()) {
            let width = arm.gripper.as_ref().map_or(0.0, GripperLink::width);
            arm_state(arm.link.read(), width, state);
        }
        match &mut self.mics {
            Some(m) => {
                if let Err(e) = m.drain(&mut out.audio) {
                    self.check_arms()?;
                    for arm in &mut self.arms {
                        arm.link.write(Setpoint::HoldHere);
                    }
                    return Err(BackendError::Sensor(format!("microphones: {e}")));
                }
            }
            None => {
                out.audio.samples.clear();
                out.audio.channels = 0;
            }
        }
        self.check_arms()
    }

    fn step(&mut self, commands: &[ArmCommand]) -> Result<(), BackendError> {
        self.check_arms()?;
        if commands.len() != self.arms.len() {
            return Err(BackendError::BadCommand(format!(
                "{} commands for {} arms",
                commands.len(),
                self.arms.len()
            )));
        }
        for (arm, cmd) in self.arms.iter_mut().zip(commands) {
            if !cmd.is_valid() {
                return Err(BackendError::BadCommand(format!(
                    "arm `{}`: a command with a non-finite or negative value",
                    arm.name
                )));
            }
            arm.sequence += 1;
            let f = &cmd.feedforward;
            arm.link.write(Setpoint::Track(Target {
                pose: cmd.target,
                stiffness: cmd.stiffness,
                damping_ratio: cmd.damping_ratio,
                feedforward: [
                    f.force.x, f.force.y, f.force.z, f.torque.x, f.torque.y, f.torque.z,
                ],
                sequence: arm.sequence,
            }));
            if let Some(g) = cmd.gripper {
                match &mut arm.gripper {
                    Some(link) => link.command(g),
                    None => {
                        return Err(BackendError::BadCommand(format!(
                            "arm `{}` has no gripper in the setup file, and a skill commands one",
                            arm.name
                        )));
                    }
                }
            }
        }
        // The tree ticks at the control rate on wall time: wait for the next millisecond.
        let period = Duration::from_secs_f64(CONTROL_PERIOD);
        self.next_deadline += period;
        let now = Instant::now();
        if self.next_deadline > now {
            std::thread::sleep(self.next_deadline - now);
        } else if now - self.next_deadline > period {
            // Late by more than a period (the host was busy): start counting from now.
            self.overruns += 1;
            self.next_deadline = now;
        }
        self.check_arms()
    }

    fn figures(&self) -> Vec<(String, f64)> {
        let mut figures: Vec<(String, f64)> = self
            .arms
            .iter()
            .flat_map(|a| a.link.shared.stats.figures(&a.name))
            .collect();
        figures.push(("executor.overruns".into(), self.overruns as f64));
        for arm in &self.arms {
            if let Some(fake) = &arm.fake {
                let s = fake.stats();
                figures.push((
                    format!("{}.fake_longest_missed_commands", arm.name),
                    s.longest_miss as f64,
                ));
            }
        }
        figures
    }
}
