//! The setup file of the real robot (`robots/franka.ron`): per arm its address, role, base pose,
//! tool, collision thresholds and impedance defaults; the microphones; the safety envelope. Every
//! value is checked before anything connects, with a message that names the file and the field.

use serde::Deserialize;
use sous_api::input::check_range as range;
use sous_api::{JointInfo, Pose, SafetyLimits};
use std::path::{Path, PathBuf};

/// The largest number of arms one setup drives.
const MAX_ARMS: usize = 4;
/// The longest name (arm, link, microphone, device) a setup may use.
const MAX_NAME: usize = 128;
/// Largest distance (m) of an arm's base from the world origin.
const MAX_POSITION: f64 = 5.0;
/// Largest flange-to-tool offset (m).
const MAX_TOOL_OFFSET: f64 = 0.5;

/// Why the setup file could not be used. A command exits 2 on it, before anything moves.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct FrankaSetupError(pub String);

/// Where an arm's robot is.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub enum Address {
    /// A robot's control box on the network (`Robot("172.16.0.2")`), FCI port 1337 unless
    /// `host:port` says otherwise.
    Robot(String),
    /// A fake robot on loopback, started by sous for this run (`sous-franka-fake`), for dry runs and
    /// tests; its configuration says how its arm starts and what it touches.
    Fake(Box<sous_franka_fake::FakeConfig>),
}

/// The FCI version an arm's control box speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
pub enum Fci {
    /// Franka Emika Robot (Panda, FER): FCI v5.
    #[default]
    V5,
    /// Franka Research 3: FCI v10.
    V10,
}

/// What an arm holds; trees refer to arms by name, the role names the tool.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum Role {
    /// The knife arm.
    Knife,
    /// The tong arm (a Franka Hand with tongs as fingers).
    Tongs,
}

impl Role {
    /// The tool's name as backends report it.
    pub fn tool_name(self) -> &'static str {
        match self {
            Role::Knife => "knife",
            Role::Tongs => "tongs",
        }
    }
}

/// The tool mounted on a flange: its mass for the robot's gravity compensation and its frame.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tool {
    /// Mass (kg) of the tool beyond what Desk's end-effector setting already includes.
    pub mass: f64,
    /// Centre of mass (m) in the flange frame.
    pub center_of_mass: [f64; 3],
    /// Inertia (kg·m²) about the centre of mass: the diagonal (xx, yy, zz).
    pub inertia: [f64; 3],
    /// The tool frame (knife edge, tong tips) relative to the flange. sous sets the robot's
    /// end-effector frame to it, so the robot's pose, Jacobian and wrench estimate are the tool's.
    pub flange_to_tool: Pose,
}

/// Collision thresholds set on the robot (`set_collision_behavior`): between the lower and the
/// upper threshold the robot reports contact; above the upper one it stops with a reflex.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Collision {
    /// Joint torques (Nm) from which a contact is reported.
    pub lower_torque: [f64; 7],
    /// Joint torques (Nm) from which the robot stops.
    pub upper_torque: [f64; 7],
    /// Cartesian forces (N) and torques (Nm), x y z rx ry rz, from which a contact is reported.
    pub lower_force: [f64; 6],
    /// Cartesian forces (N) and torques (Nm) from which the robot stops.
    pub upper_force: [f64; 6],
}

/// The impedance law's defaults for an arm.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Impedance {
    /// Stiffness of the nullspace posture spring (Nm/rad) pulling the elbow towards `rest`.
    pub nullspace_stiffness: f64,
    /// The posture (rad) the nullspace spring pulls towards.
    pub rest: [f64; 7],
    /// A setpoint older than this (s) means the executor stalled: the arm holds where it is.
    pub max_setpoint_age: f64,
}

/// The Franka Hand of an arm, on its own connection.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gripper {
    /// The hand's address (usually the robot's).
    pub address: String,
    /// Speed (m/s) of the fingers when they move.
    pub speed: f64,
}

/// One arm of the setup.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Arm")]
pub struct ArmSetup {
    /// The arm's name; trees refer to it (`knife`, `tong`).
    pub name: String,
    /// What the arm holds.
    pub role: Role,
    /// Where the robot is.
    pub address: Address,
    /// The control box's FCI version.
    #[serde(default)]
    pub fci: Fci,
    /// The arm's base in the world frame.
    pub base: Pose,
    /// The URDF link the tool is mounted on.
    pub flange_link: String,
    /// The tool.
    pub tool: Tool,
    /// Collision thresholds set on the robot.
    pub collision: Collision,
    /// Impedance defaults.
    pub impedance: Impedance,
    /// The arm's gripper, if it has one.
    #[serde(default)]
    pub gripper: Option<Gripper>,
}

/// Where to connect to an arm, with the fake robot behind the address when the setup names one
/// (it serves as long as this lives).
#[derive(Debug)]
pub struct Reached {
    /// `host` or `host:port`.
    pub address: String,
    /// The fake robot started for the arm, if any.
    pub fake: Option<sous_franka_fake::FakeRobot>,
    /// The control box's FCI version.
    pub fci: franka::FciVersion,
    /// Real-time priority of the connection's control thread.
    pub realtime: franka::RealtimeConfig,
}

impl ArmSetup {
    /// The arm's address, starting its fake robot when the setup asks for one; `realtime` is the
    /// setup's, which a fake on loopback does not need.
    pub fn reach(&self, realtime: Realtime) -> Result<Reached, String> {
        let fci = match self.fci {
            Fci::V5 => franka::FciVersion::V5,
            Fci::V10 => franka::FciVersion::V10,
        };
        Ok(match &self.address {
            Address::Robot(host) => Reached {
                address: host.clone(),
                fake: None,
                fci,
                realtime: match realtime {
                    Realtime::Enforce => franka::RealtimeConfig::Enforce,
                    Realtime::Ignore => franka::RealtimeConfig::Ignore,
                },
            },
            Address::Fake(config) => {
                let fake = sous_franka_fake::FakeRobot::start((**config).clone())
                    .map_err(|e| format!("arm `{}`: the fake robot: {e}", self.name))?;
                Reached {
                    address: fake.address(),
                    fake: Some(fake),
                    fci,
                    realtime: franka::RealtimeConfig::Ignore,
                }
            }
        })
    }
}

/// One microphone channel of the audio interface.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Mic")]
pub struct MicSetup {
    /// The channel's name (`knife_handle`, `tong`, `board_a`, `board_b`).
    pub name: String,
    /// The interface's input channel (0-based).
    pub channel: usize,
}

/// The contact microphones: one multi-channel audio interface.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Microphones {
    /// The capture device's name as the sound system lists it (a substring is enough).
    pub device: String,
    /// Sample rate (Hz) the device must run at.
    pub rate: f64,
    /// The channels sous reads, in the order monitors see them.
    pub channels: Vec<MicSetup>,
}

impl Microphones {
    /// The capture's configuration.
    pub fn config(&self) -> sous_mics::MicConfig {
        sous_mics::MicConfig {
            device: self.device.clone(),
            rate: self.rate,
            channels: self
                .channels
                .iter()
                .map(|c| sous_mics::MicChannel {
                    name: c.name.clone(),
                    channel: c.channel,
                })
                .collect(),
        }
    }
}

/// Whether the control threads must run in real time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
pub enum Realtime {
    /// libfranka's default: the control threads get `SCHED_FIFO` priority or the run is refused.
    #[default]
    Enforce,
    /// Run without real-time priority (a fake robot, a development machine).
    Ignore,
}

/// The real robot's setup file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrankaSetup {
    /// The robot description, relative to the setup file.
    pub urdf: String,
    /// Real-time priority of the control threads.
    #[serde(default)]
    pub realtime: Realtime,
    /// The arms.
    pub arms: Vec<ArmSetup>,
    /// The contact microphones, if any.
    #[serde(default)]
    pub microphones: Option<Microphones>,
    /// The limits of the safety envelope, as in every setup file.
    pub safety: SafetyLimits,
}

/// A setup file, checked, with what its URDF says about each arm.
#[derive(Debug, Clone)]
pub struct CheckedSetup {
    /// The setup.
    pub setup: FrankaSetup,
    /// The setup file.
    pub path: PathBuf,
    /// The URDF joint limits of each arm, in the order of `setup.arms`.
    pub joints: Vec<Vec<JointInfo>>,
}

impl FrankaSetup {
    /// Reads and checks a setup file and its URDF, connecting to nothing.
    pub fn load(path: &Path) -> Result<CheckedSetup, FrankaSetupError> {
        let setup: FrankaSetup = sous_api::input::read_ron(path).map_err(FrankaSetupError)?;
        setup.check_file(path)
    }

    /// Parses and checks setup text; `path` names it in errors and anchors the URDF's path.
    pub fn parse(text: &str, path: &Path) -> Result<CheckedSetup, FrankaSetupError> {
        let setup: FrankaSetup =
            sous_api::input::parse_ron(text, path).map_err(FrankaSetupError)?;
        setup.check_file(path)
    }

    fn check_file(self, path: &Path) -> Result<CheckedSetup, FrankaSetupError> {
        let located = |m: String| FrankaSetupError(format!("{}: {m}", path.display()));
        self.check().map_err(located)?;
        let joints = self.check_robot(path).map_err(located)?;
        Ok(CheckedSetup {
            setup: self,
            path: path.to_path_buf(),
            joints,
        })
    }

    fn check(&self) -> Result<(), String> {
        name("urdf", &self.urdf, 4096)?;
        if self.arms.is_empty() || self.arms.len() > MAX_ARMS {
            return Err(format!(
                "the setup has {} arms; it needs 1..={MAX_ARMS}",
                self.arms.len()
            ));
        }
        for (i, a) in self.arms.iter().enumerate() {
            let field = |f: &str| format!("arms[{i}] (`{}`).{f}", a.name);
            name(&format!("arms[{i}].name"), &a.name, MAX_NAME)?;
            if self.arms[..i].iter().any(|b| b.name == a.name) {
                return Err(format!("two arms are named `{}`", a.name));
            }
            name(&field("flange_link"), &a.flange_link, MAX_NAME)?;
            match &a.address {
                Address::Robot(host) => {
                    name(&field("address"), host, 253)?;
                    if host.chars().any(|c| c.is_whitespace() || c == '/') {
                        return Err(format!(
                            "{}: `{host}` is not a host name or address",
                            field("address")
                        ));
                    }
                }
                Address::Fake(config) => config
                    .validate()
                    .map_err(|e| format!("{}: {e}", field("address")))?,
            }
            a.base.check(&field("base"), MAX_POSITION)?;
            let t = &a.tool;
            range(
                &field("tool.mass"),
                t.mass,
                0.0,
                3.0,
                "kg (the Panda's payload)",
            )?;
            for (k, c) in t.center_of_mass.iter().enumerate() {
                range(
                    &field(&format!("tool.center_of_mass[{k}]")),
                    *c,
                    -0.5,
                    0.5,
                    "m",
                )?;
            }
            for (k, c) in t.inertia.iter().enumerate() {
                range(&field(&format!("tool.inertia[{k}]")), *c, 0.0, 1.0, "kg·m²")?;
            }
            t.flange_to_tool
                .check(&field("tool.flange_to_tool"), MAX_TOOL_OFFSET)?;
            let c = &a.collision;
            for (k, (lo, hi)) in c.lower_torque.iter().zip(&c.upper_torque).enumerate() {
                range(
                    &field(&format!("collision.lower_torque[{k}]")),
                    *lo,
                    0.0,
                    100.0,
                    "Nm",
                )?;
                range(
                    &field(&format!("collision.upper_torque[{k}]")),
                    *hi,
                    *lo,
                    100.0,
                    "Nm (and not below lower_torque)",
                )?;
            }
            for (k, (lo, hi)) in c.lower_force.iter().zip(&c.upper_force).enumerate() {
                range(
                    &field(&format!("collision.lower_force[{k}]")),
                    *lo,
                    0.0,
                    100.0,
                    "N or Nm",
                )?;
                range(
                    &field(&format!("collision.upper_force[{k}]")),
                    *hi,
                    *lo,
                    100.0,
                    "N or Nm (and not below lower_force)",
                )?;
            }
            let m = &a.impedance;
            range(
                &field("impedance.nullspace_stiffness"),
                m.nullspace_stiffness,
                0.0,
                100.0,
                "Nm/rad",
            )?;
            for (k, q) in m.rest.iter().enumerate() {
                range(
                    &field(&format!("impedance.rest[{k}]")),
                    *q,
                    -3.2,
                    3.2,
                    "rad",
                )?;
            }
            range(
                &field("impedance.max_setpoint_age"),
                m.max_setpoint_age,
                0.002,
                0.1,
                "s",
            )?;
            if let Some(g) = &a.gripper {
                name(&field("gripper.address"), &g.address, 253)?;
                range(
                    &field("gripper.speed"),
                    g.speed,
                    0.001,
                    0.1,
                    "m/s (the Franka Hand's)",
                )?;
            }
        }
        if self.arms.iter().filter(|a| a.role == Role::Knife).count() > 1 {
            return Err("the setup has more than one arm with role Knife".into());
        }
        if let Some(m) = &self.microphones {
            name("microphones.device", &m.device, MAX_NAME)?;
            for (i, c) in m.channels.iter().enumerate() {
                name(
                    &format!("microphones.channels[{i}].name"),
                    &c.name,
                    MAX_NAME,
                )?;
            }
            // The rate, the count and the channel map: the microphone crate's own check.
            m.config().validate().map_err(|e| e.to_string())?;
        }
        self.safety.validate()
    }

    /// Reads the URDF and checks each arm's chain: seven joints from the root to its flange link.
    fn check_robot(&self, path: &Path) -> Result<Vec<Vec<JointInfo>>, String> {
        let dir = path.parent().unwrap_or(Path::new("."));
        let urdf = dir.join(&self.urdf);
        let model =
            sous_kinematics::RobotModel::from_urdf_file(&urdf).map_err(|e| format!("urdf: {e}"))?;
        let root = model.root().unwrap_or_default().to_string();
        let mut joints = Vec::with_capacity(self.arms.len());
        for (i, a) in self.arms.iter().enumerate() {
            let chain = model
                .chain(&root, &a.flange_link)
                .map_err(|e| format!("arms[{i}] (`{}`).flange_link: {e}", a.name))?;
            if chain.dof() != sous_api::ARM_JOINTS {
                return Err(format!(
                    "arms[{i}] (`{}`).flange_link: the chain from `{root}` to `{}` has {} movable joints; an arm has {}",
                    a.name,
                    a.flange_link,
                    chain.dof(),
                    sous_api::ARM_JOINTS
                ));
            }
            for (k, (q, joint)) in a.impedance.rest.iter().zip(chain.joints()).enumerate() {
                let l = joint.limits;
                if *q < l.lower || *q > l.upper {
                    return Err(format!(
                        "arms[{i}] (`{}`).impedance.rest[{k}] = {q} rad is outside the limits {}..={} of joint `{}`",
                        a.name, l.lower, l.upper, joint.name
                    ));
                }
            }
            joints.push(
                chain
                    .limits()
                    .iter()
                    .map(|l| JointInfo {
                        lower: l.lower,
                        upper: l.upper,
                        velocity: l.velocity,
                        effort: l.effort,
                    })
                    .collect(),
            );
        }
        Ok(joints)
    }
}

fn name(field: &str, value: &str, max: usize) -> Result<(), String> {
    if value.is_empty() || value.len() > max || value.chars().any(char::is_control) {
        return Err(format!("`{field}` must be 1 to {max} printable characters"));
    }
    Ok(())
}
