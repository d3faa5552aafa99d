//! The setup file (`robots/sim.ron`): arms, tools, board, microphones, food placement, sensor models and
//! faults, with loading errors located at `file:line:col`.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Why a setup or food file could not be used. Every variant is bad input (a command exits 2 on it).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read.
    #[error("{path}: cannot read: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        message: String,
    },
    /// A RON file does not parse or does not match the schema.
    #[error("{path}:{line}:{col}: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What the parser said.
        message: String,
    },
    /// A file parses but a value is out of range or inconsistent.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The robot description could not be used.
    #[error(transparent)]
    Kinematics(#[from] sous_kinematics::KinError),
    /// The food asked for has no file.
    #[error("no food named `{name}` in {dir}{hint}")]
    UnknownFood {
        /// The name asked for.
        name: String,
        /// The food folder.
        dir: PathBuf,
        /// A "did you mean" hint or the list of foods.
        hint: String,
    },
}

/// Reads a RON file into `T`, turning ron's spanned errors into located [`SimError::Syntax`].
pub(crate) fn read_ron<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, SimError> {
    let text = std::fs::read_to_string(path).map_err(|e| SimError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    parse_ron(&text, path)
}

/// Parses RON text; `path` names it in errors.
pub(crate) fn parse_ron<T: for<'de> Deserialize<'de>>(
    text: &str,
    path: &Path,
) -> Result<T, SimError> {
    ron::Options::default()
        .from_str(text)
        .map_err(|e: ron::error::SpannedError| SimError::Syntax {
            path: path.to_path_buf(),
            line: e.span.start.line,
            col: e.span.start.col,
            message: e.code.to_string(),
        })
}

/// A rigid pose: position (m) and roll, pitch, yaw (rad, URDF convention `Rz·Ry·Rx`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// Position (m).
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw (rad).
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl Pose {
    /// As an isometry.
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.xyz[0], self.xyz[1], self.xyz[2]),
            UnitQuaternion::from_euler_angles(self.rpy[0], self.rpy[1], self.rpy[2]),
        )
    }
}

/// One arm of the setup.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Arm")]
pub struct ArmSetup {
    /// Name trees use (`knife`, `tong`).
    pub name: String,
    /// Which tool the arm carries.
    pub tool: ToolKind,
    /// The URDF link the tool is mounted on.
    pub flange_link: String,
    /// The arm's base in the world frame.
    pub base: Pose,
    /// The tool frame relative to the flange link.
    pub tool_frame: Pose,
    /// Initial joint positions (rad).
    pub q0: [f64; 7],
    /// Effective translational mass of the tool under impedance control (kg).
    pub cartesian_mass: f64,
    /// Effective rotational inertia of the tool (kg·m²).
    pub rotational_inertia: f64,
}

/// The tool an arm carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ToolKind {
    /// A kitchen knife; its tool frame is the middle of the edge, x along the edge, z up the blade.
    Knife,
    /// Tongs; their tool frame is between the tips, z up.
    Tongs,
}

/// The knife.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Knife")]
pub struct KnifeSetup {
    /// Edge length (m).
    pub edge_length: f64,
    /// Blade height (m).
    pub blade_height: f64,
    /// Spine thickness (m); sets the flank half-angle.
    pub spine: f64,
    /// Blade sharpness index, range of the per-episode draw (knife wear).
    pub sharpness_bsi: [f64; 2],
    /// Vibration modes of the knife held in its handle.
    pub modes: Vec<Mode>,
    /// Damping ratio of the knife modes while the blade is embedded in food.
    pub embedded_damping: f64,
}

/// The tongs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Tongs")]
pub struct TongSetup {
    /// Largest opening (m).
    pub max_width: f64,
    /// Opening speed (m/s).
    pub speed: f64,
    /// Vibration modes of the tongs.
    pub modes: Vec<Mode>,
    /// Damping ratio of the tong modes while they grip or press food.
    pub gripping_damping: f64,
}

/// One vibration mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mode {
    /// Frequency (Hz).
    pub hz: f64,
    /// Damping ratio ζ.
    pub zeta: f64,
    /// Relative amplitude.
    pub gain: f64,
}

/// What the board is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BoardMaterial {
    /// Hardwood (maple, beech).
    Hardwood,
    /// High-density polyethylene.
    Hdpe,
    /// Bamboo.
    Bamboo,
}

/// The cutting board.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Board")]
pub struct BoardSetup {
    /// Centre of the board's bottom face, world frame (m); the board is axis aligned.
    pub center: [f64; 3],
    /// Length (x), width (y), thickness (z), m.
    pub size: [f64; 3],
    /// Material.
    pub material: BoardMaterial,
    /// Contact stiffness of a tool edge on the board (N/m), dominated by the tool's grip.
    pub stiffness: f64,
    /// Contact damping ratio.
    pub damping_ratio: f64,
    /// Kinetic friction coefficient, steel on the board.
    pub friction: f64,
    /// Roughness gain of scraping noise.
    pub roughness: f64,
    /// Vibration modes of the board lying on the table.
    pub modes: Vec<Mode>,
}

impl BoardSetup {
    /// Height of the top face (m).
    pub fn top(&self) -> f64 {
        self.center[2] + self.size[2]
    }
}

/// Where a microphone is glued.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum MicMount {
    /// On the knife handle.
    KnifeHandle,
    /// On the right tong.
    Tong,
    /// Under the board at this world (x, y).
    UnderBoard([f64; 2]),
}

/// One contact microphone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Mic")]
pub struct MicSetup {
    /// Channel name.
    pub name: String,
    /// Where it sits.
    pub mount: MicMount,
    /// Gain of the preamp (dB); each episode draws ±`gain_spread_db` around it.
    pub gain_db: f64,
    /// High-pass corner of the piezo front end (Hz).
    pub highpass_hz: f64,
    /// Resonance of the piezo disc (Hz).
    pub resonance_hz: f64,
    /// Noise floor (dBFS, RMS).
    pub noise_floor_dbfs: f64,
}

/// Where the food lies: its long axis along world x, its free (cut) end towards +x.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoodPlacement {
    /// World (x, y) of the food's centre on the board.
    pub center: [f64; 2],
}

/// The wrench-estimate model (see `reference/panda.md` §6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "WrenchSensor")]
pub struct WrenchSetup {
    /// Output rate (Hz).
    pub rate: f64,
    /// Low-pass corner of the estimate (Hz).
    pub cutoff_hz: f64,
    /// Largest static force bias per axis (N); drawn per episode, smooth in q.
    pub bias_force: f64,
    /// Largest static torque bias per axis (Nm).
    pub bias_torque: f64,
    /// White force noise at rest (N, σ).
    pub noise_rest: f64,
    /// Extra force noise per m/s of tool speed (N·s/m, σ).
    pub noise_per_speed: f64,
    /// Unmodelled payload mass range (kg).
    pub payload_error: [f64; 2],
    /// Coulomb-like joint-friction residual seen at the tool (N).
    pub friction_residual: f64,
    /// Random-walk drift of the bias (N/√s).
    pub drift: f64,
    /// Cartesian contact-flag thresholds (N, N, N, Nm, Nm, Nm), like `setCollisionBehavior`'s lower ones.
    pub contact_thresholds: [f64; 6],
}

/// Robot ego-noise (motor hum) model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "EgoNoise")]
pub struct EgoNoiseSetup {
    /// Hum amplitude with the arm holding still (full scale).
    pub idle: f64,
    /// Extra amplitude per rad/s of summed joint speed.
    pub per_speed: f64,
    /// Fundamental per rad/s of joint speed (Hz·s/rad), the gear ratio times pole pairs over 2π.
    pub hz_per_rad_s: f64,
    /// Fundamental of the servo hum at rest (Hz).
    pub idle_hz: f64,
}

/// A sensor fault injected at a given time, for reliability tests.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Fault {
    /// A microphone channel reads zero from `start` for `duration` seconds (forever when `None`).
    MicDropout {
        /// The channel name.
        mic: String,
        /// Start time (s).
        start: f64,
        /// Duration (s).
        duration: Option<f64>,
    },
    /// An arm's wrench estimate stops updating from `start` (its `wrench_t` freezes).
    WrenchStall {
        /// The arm.
        arm: String,
        /// Start time (s).
        start: f64,
        /// Duration (s), forever when `None`.
        duration: Option<f64>,
    },
    /// One wrench sample at time `at` reads `force` (N) added to the true estimate.
    WrenchSpike {
        /// The arm.
        arm: String,
        /// Time (s).
        at: f64,
        /// Added force (N).
        force: [f64; 3],
    },
    /// One sample of a stream at time `at` is NaN.
    NanSample {
        /// Which stream.
        stream: FaultStream,
        /// Time (s).
        at: f64,
    },
}

/// A sensor stream a [`Fault::NanSample`] hits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum FaultStream {
    /// The wrench estimate of an arm.
    Wrench(String),
    /// A microphone channel.
    Mic(String),
}

/// The whole setup file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSetup {
    /// The robot description, relative to the setup file.
    pub urdf: String,
    /// The food folder, relative to the setup file.
    pub foods_dir: String,
    /// The food on the board by default (a file `<foods_dir>/<food>.ron`); `None` for an empty board.
    pub food: Option<String>,
    /// Control rate (Hz); one `step` advances 1/control_rate.
    pub control_rate: f64,
    /// Physics sub-steps per control period (stiff board contact).
    pub substeps: usize,
    /// Audio sample rate (Hz).
    pub audio_rate: f64,
    /// The arms (their order is the order of observations and commands).
    pub arms: Vec<ArmSetup>,
    /// The knife.
    pub knife: KnifeSetup,
    /// The tongs.
    pub tongs: TongSetup,
    /// The board.
    pub board: BoardSetup,
    /// Where the food lies.
    pub food_placement: FoodPlacement,
    /// The contact microphones (their order is the channel order).
    pub mics: Vec<MicSetup>,
    /// Per-episode spread of microphone gains (dB).
    pub gain_spread_db: f64,
    /// The wrench estimate.
    pub wrench: WrenchSetup,
    /// Motor noise.
    pub ego_noise: EgoNoiseSetup,
    /// Injected faults.
    #[serde(default)]
    pub faults: Vec<Fault>,
    /// The limits of the safety envelope that sous enforces on every command of a run.
    pub safety: sous_api::SafetyLimits,
}

impl SimSetup {
    /// Reads and checks a setup file.
    pub fn from_file(path: &Path) -> Result<SimSetup, SimError> {
        let setup: SimSetup = read_ron(path)?;
        setup.validate(path)?;
        Ok(setup)
    }

    /// Parses and checks setup text; `path` names it in errors.
    pub fn from_str(text: &str, path: &Path) -> Result<SimSetup, SimError> {
        let setup: SimSetup = parse_ron(text, path)?;
        setup.validate(path)?;
        Ok(setup)
    }

    /// Checks ranges and cross references.
    pub fn validate(&self, path: &Path) -> Result<(), SimError> {
        let bad = |message: String| SimError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        let positive = |name: &str, v: f64| -> Result<(), SimError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(format!("{name} must be positive, got {v}")))
            }
        };
        positive("control_rate", self.control_rate)?;
        positive("audio_rate", self.audio_rate)?;
        positive("wrench.rate", self.wrench.rate)?;
        if self.wrench.rate > self.control_rate {
            return Err(bad("wrench.rate cannot exceed control_rate".into()));
        }
        if self.substeps == 0 || self.substeps > 100 {
            return Err(bad(format!(
                "substeps must be 1..=100, got {}",
                self.substeps
            )));
        }
        if self.arms.is_empty() {
            return Err(bad("the setup has no arms".into()));
        }
        for a in &self.arms {
            positive(
                &format!("arm `{}` cartesian_mass", a.name),
                a.cartesian_mass,
            )?;
            positive(
                &format!("arm `{}` rotational_inertia", a.name),
                a.rotational_inertia,
            )?;
            if self.arms.iter().filter(|b| b.name == a.name).count() > 1 {
                return Err(bad(format!("two arms are named `{}`", a.name)));
            }
        }
        if self
            .arms
            .iter()
            .filter(|a| a.tool == ToolKind::Knife)
            .count()
            != 1
        {
            return Err(bad("the setup needs exactly one arm with tool Knife".into()));
        }
        positive("knife.edge_length", self.knife.edge_length)?;
        positive("knife.spine", self.knife.spine)?;
        positive("knife.blade_height", self.knife.blade_height)?;
        positive("board.stiffness", self.board.stiffness)?;
        for (i, s) in self.board.size.iter().enumerate() {
            positive(&format!("board.size[{i}]"), *s)?;
        }
        for (what, modes) in [
            ("knife", &self.knife.modes),
            ("tongs", &self.tongs.modes),
            ("board", &self.board.modes),
        ] {
            if modes.len() > crate::audio::MAX_MODES {
                return Err(bad(format!(
                    "{what} has {} modes; at most {} are synthesised",
                    modes.len(),
                    crate::audio::MAX_MODES
                )));
            }
        }
        for m in self
            .knife
            .modes
            .iter()
            .chain(&self.tongs.modes)
            .chain(&self.board.modes)
        {
            positive("mode hz", m.hz)?;
            if m.hz >= self.audio_rate / 2.0 {
                return Err(bad(format!(
                    "mode at {} Hz is above the Nyquist frequency",
                    m.hz
                )));
            }
            if !(m.zeta > 0.0 && m.zeta < 1.0) {
                return Err(bad(format!(
                    "mode damping must be in (0, 1), got {}",
                    m.zeta
                )));
            }
        }
        for m in &self.mics {
            if self.mics.iter().filter(|n| n.name == m.name).count() > 1 {
                return Err(bad(format!("two microphones are named `{}`", m.name)));
            }
            positive(&format!("mic `{}` highpass_hz", m.name), m.highpass_hz)?;
            positive(&format!("mic `{}` resonance_hz", m.name), m.resonance_hz)?;
        }
        for f in &self.faults {
            let (mic, arm) = match f {
                Fault::MicDropout { mic, .. } => (Some(mic), None),
                Fault::NanSample {
                    stream: FaultStream::Mic(m),
                    ..
                } => (Some(m), None),
                Fault::WrenchStall { arm, .. } | Fault::WrenchSpike { arm, .. } => {
                    (None, Some(arm))
                }
                Fault::NanSample {
                    stream: FaultStream::Wrench(a),
                    ..
                } => (None, Some(a)),
            };
            if let Some(m) = mic
                && !self.mics.iter().any(|x| &x.name == m)
            {
                return Err(bad(format!(
                    "fault names microphone `{m}`, which the setup does not have"
                )));
            }
            if let Some(a) = arm
                && !self.arms.iter().any(|x| &x.name == a)
            {
                return Err(bad(format!(
                    "fault names arm `{a}`, which the setup does not have"
                )));
            }
        }
        Ok(())
    }

    /// The knife arm's index.
    pub fn knife_arm(&self) -> usize {
        self.arms
            .iter()
            .position(|a| a.tool == ToolKind::Knife)
            .unwrap_or(0)
    }

    /// The tong arm's index, if there is one.
    pub fn tong_arm(&self) -> Option<usize> {
        self.arms.iter().position(|a| a.tool == ToolKind::Tongs)
    }
}
