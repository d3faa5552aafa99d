//! The setup file (`robots/sim.ron`): arms, tools, board, microphones, food placement, sensor models and
//! faults, with loading errors located at `file:line:col`.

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
    let text = sous_api::input::read_text(path).map_err(|e| SimError::Io {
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

pub use sous_api::Pose;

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
    /// Other boards of the same size an episode may lie on instead (a kitchen has more than one):
    /// each episode draws one of this board and these, all equally likely.
    #[serde(default)]
    pub alternatives: Vec<BoardSurface>,
    /// Per-episode relative spread of every mode frequency of the drawn board (±, e.g. 0.07 for
    /// ±7 %): no two boards ring alike, and a board lies differently on the table each time.
    #[serde(default)]
    pub mode_spread: f64,
}

/// What sets a board's contact and sound apart, for the board's [`BoardSetup::alternatives`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "BoardSurface")]
pub struct BoardSurface {
    /// Material.
    pub material: BoardMaterial,
    /// Contact stiffness of a tool edge on the board (N/m).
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

    /// This board's own surface (the first of the boards an episode draws from).
    pub fn surface(&self) -> BoardSurface {
        BoardSurface {
            material: self.material,
            stiffness: self.stiffness,
            damping_ratio: self.damping_ratio,
            friction: self.friction,
            roughness: self.roughness,
            modes: self.modes.clone(),
        }
    }

    /// The board of this size with `surface` and nothing left to draw (the drawn board of an
    /// episode: no alternatives, no mode spread).
    pub fn with_surface(&self, surface: BoardSurface) -> BoardSetup {
        BoardSetup {
            material: surface.material,
            stiffness: surface.stiffness,
            damping_ratio: surface.damping_ratio,
            friction: surface.friction,
            roughness: surface.roughness,
            modes: surface.modes,
            alternatives: Vec::new(),
            mode_spread: 0.0,
            ..self.clone()
        }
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
    /// World (x, y) of the food's centre on the board, on average.
    pub center: [f64; 2],
    /// Per-episode spread of the centre (±x, ±y, m): nobody puts a food down twice in one place.
    /// A food whose free end would lie within 4 cm of the board's +x edge (shifted there, or a long
    /// instance) is moved back along x, so that the knife can always land on the board beyond it.
    #[serde(default)]
    pub spread: [f64; 2],
    /// Per-episode spread of the food's yaw about z (±degrees).
    #[serde(default)]
    pub yaw_deg: f64,
}

/// Kitchen background noise reaching the contact microphones: a steady rumble (fridge, extractor,
/// traffic) and transients (a pot set down, cutlery), air- and table-borne, so tens of dB below
/// what the parts they are glued to carry (`reference/cutting-physics.md` §3.6, §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Background")]
pub struct BackgroundSetup {
    /// The steady noise's level (RMS, dBFS at a unit-gain microphone), drawn per episode in this
    /// range.
    pub level_dbfs: [f64; 2],
    /// Mean rate of transients (per s).
    pub events_per_s: f64,
    /// Peak level of a transient (dBFS), drawn per transient in this range.
    pub event_dbfs: [f64; 2],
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
    /// Kitchen background noise; none when `None`.
    #[serde(default)]
    pub background: Option<BackgroundSetup>,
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

    /// Checks every value against its documented range (`docs/inputs.md`, the limits in
    /// [`limits`]) and the cross references (arm and microphone names of faults). The message names
    /// the file and the field.
    pub fn validate(&self, path: &Path) -> Result<(), SimError> {
        self.check().map_err(|message| SimError::Invalid {
            path: path.to_path_buf(),
            message,
        })
    }

    fn check(&self) -> Result<(), String> {
        use limits::*;
        use sous_api::input::check_range as range;
        name("urdf", &self.urdf, 4096)?;
        name("foods_dir", &self.foods_dir, 4096)?;
        if let Some(f) = &self.food {
            food_name("food", f)?;
        }
        range(
            "control_rate",
            self.control_rate,
            CONTROL_RATE.0,
            CONTROL_RATE.1,
            "Hz",
        )?;
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return Err(format!(
                "substeps must be within 1..={MAX_SUBSTEPS}, got {}",
                self.substeps
            ));
        }
        range(
            "audio_rate",
            self.audio_rate,
            AUDIO_RATE.0,
            AUDIO_RATE.1,
            "Hz",
        )?;
        let nyquist = self.audio_rate / 2.0;
        self.check_arms()?;
        let k = &self.knife;
        range(
            "knife.edge_length",
            k.edge_length,
            EDGE_LENGTH.0,
            EDGE_LENGTH.1,
            "m",
        )?;
        range(
            "knife.blade_height",
            k.blade_height,
            BLADE_HEIGHT.0,
            BLADE_HEIGHT.1,
            "m",
        )?;
        range("knife.spine", k.spine, SPINE.0, SPINE.1, "m")?;
        if k.spine >= k.blade_height {
            return Err("knife.spine must be thinner than knife.blade_height".into());
        }
        let [lo, hi] = k.sharpness_bsi;
        range("knife.sharpness_bsi[0]", lo, BSI.0, BSI.1, "")?;
        range(
            "knife.sharpness_bsi[1]",
            hi,
            lo,
            BSI.1,
            "(and not below sharpness_bsi[0])",
        )?;
        range(
            "knife.embedded_damping",
            k.embedded_damping,
            ZETA.0,
            ZETA.1,
            "",
        )?;
        let t = &self.tongs;
        range(
            "tongs.max_width",
            t.max_width,
            TONG_WIDTH.0,
            TONG_WIDTH.1,
            "m",
        )?;
        range("tongs.speed", t.speed, TONG_SPEED.0, TONG_SPEED.1, "m/s")?;
        range(
            "tongs.gripping_damping",
            t.gripping_damping,
            ZETA.0,
            ZETA.1,
            "",
        )?;
        let b = &self.board;
        position("board.center", &b.center)?;
        for (i, (v, (lo, hi))) in b.size.iter().zip(BOARD_SIZE).enumerate() {
            range(&format!("board.size[{i}]"), *v, lo, hi, "m")?;
        }
        check_board_surface("board", &b.surface())?;
        for (i, a) in b.alternatives.iter().enumerate() {
            check_board_surface(&format!("board.alternatives[{i}]"), a)?;
            check_modes(&format!("board.alternatives[{i}].modes"), &a.modes, nyquist)?;
        }
        range("board.mode_spread", b.mode_spread, 0.0, MODE_SPREAD, "")?;
        // Shifted up by the spread, every board mode must stay below the Nyquist frequency.
        let boards = std::iter::once(("board".to_string(), &b.modes)).chain(
            b.alternatives
                .iter()
                .enumerate()
                .map(|(i, a)| (format!("board.alternatives[{i}]"), &a.modes)),
        );
        for (what, modes) in boards {
            if let Some(m) = modes
                .iter()
                .find(|m| m.hz * (1.0 + b.mode_spread) >= nyquist)
            {
                return Err(format!(
                    "{what}: a mode at {} Hz shifted by board.mode_spread = {} reaches the Nyquist frequency {nyquist} Hz",
                    m.hz, b.mode_spread
                ));
            }
        }
        for (what, modes) in [
            ("knife.modes", &k.modes),
            ("tongs.modes", &t.modes),
            ("board.modes", &b.modes),
        ] {
            check_modes(what, modes, nyquist)?;
        }
        let fp = &self.food_placement;
        position2("food_placement.center", &fp.center)?;
        for (i, v) in fp.spread.iter().enumerate() {
            range(
                &format!("food_placement.spread[{i}]"),
                *v,
                0.0,
                PLACEMENT_SPREAD,
                "m",
            )?;
        }
        range("food_placement.yaw_deg", fp.yaw_deg, 0.0, MAX_YAW_DEG, "°")?;
        if let Some(bg) = &self.background {
            for (what, [lo, hi]) in [
                ("background.level_dbfs", bg.level_dbfs),
                ("background.event_dbfs", bg.event_dbfs),
            ] {
                range(
                    &format!("{what}[0]"),
                    lo,
                    NOISE_FLOOR_DBFS.0,
                    NOISE_FLOOR_DBFS.1,
                    "dBFS",
                )?;
                range(
                    &format!("{what}[1]"),
                    hi,
                    lo,
                    NOISE_FLOOR_DBFS.1,
                    "dBFS (and not below [0])",
                )?;
            }
            range(
                "background.events_per_s",
                bg.events_per_s,
                0.0,
                MAX_EVENT_RATE,
                "/s",
            )?;
        }
        self.check_mics(nyquist)?;
        range(
            "gain_spread_db",
            self.gain_spread_db,
            GAIN_SPREAD_DB.0,
            GAIN_SPREAD_DB.1,
            "dB",
        )?;
        self.check_wrench()?;
        let e = &self.ego_noise;
        range(
            "ego_noise.idle",
            e.idle,
            EGO_AMPLITUDE.0,
            EGO_AMPLITUDE.1,
            "(full scale)",
        )?;
        range(
            "ego_noise.per_speed",
            e.per_speed,
            EGO_AMPLITUDE.0,
            EGO_AMPLITUDE.1,
            "(full scale per rad/s)",
        )?;
        range(
            "ego_noise.hz_per_rad_s",
            e.hz_per_rad_s,
            0.0,
            EGO_HZ_PER_RAD_S,
            "Hz·s/rad",
        )?;
        range(
            "ego_noise.idle_hz",
            e.idle_hz,
            0.0,
            nyquist,
            "Hz (the Nyquist frequency)",
        )?;
        self.check_faults()
    }

    fn check_arms(&self) -> Result<(), String> {
        use limits::*;
        use sous_api::input::check_range as range;
        if self.arms.is_empty() || self.arms.len() > MAX_ARMS {
            return Err(format!(
                "the setup has {} arms; it needs 1..={MAX_ARMS}",
                self.arms.len()
            ));
        }
        for (i, a) in self.arms.iter().enumerate() {
            let field = |f: &str| format!("arms[{i}] (`{}`).{f}", a.name);
            name(&format!("arms[{i}].name"), &a.name, MAX_NAME)?;
            name(&field("flange_link"), &a.flange_link, MAX_NAME)?;
            if self.arms[..i].iter().any(|b| b.name == a.name) {
                return Err(format!("two arms are named `{}`", a.name));
            }
            a.base.check(&field("base"), MAX_POSITION)?;
            a.tool_frame.check(&field("tool_frame"), MAX_TOOL_OFFSET)?;
            for (j, q) in a.q0.iter().enumerate() {
                range(
                    &field(&format!("q0[{j}]")),
                    *q,
                    -MAX_ANGLE,
                    MAX_ANGLE,
                    "rad",
                )?;
            }
            range(
                &field("cartesian_mass"),
                a.cartesian_mass,
                CARTESIAN_MASS.0,
                CARTESIAN_MASS.1,
                "kg",
            )?;
            range(
                &field("rotational_inertia"),
                a.rotational_inertia,
                INERTIA.0,
                INERTIA.1,
                "kg·m²",
            )?;
        }
        if self
            .arms
            .iter()
            .filter(|a| a.tool == ToolKind::Knife)
            .count()
            != 1
        {
            return Err("the setup needs exactly one arm with tool Knife".into());
        }
        if self
            .arms
            .iter()
            .filter(|a| a.tool == ToolKind::Tongs)
            .count()
            > 1
        {
            return Err("the setup has more than one arm with tool Tongs".into());
        }
        Ok(())
    }

    fn check_mics(&self, nyquist: f64) -> Result<(), String> {
        use limits::*;
        use sous_api::input::check_range as range;
        if self.mics.len() > MAX_MICS {
            return Err(format!(
                "the setup has {} microphones; at most {MAX_MICS} are synthesised",
                self.mics.len()
            ));
        }
        for (i, m) in self.mics.iter().enumerate() {
            let field = |f: &str| format!("mics[{i}] (`{}`).{f}", m.name);
            name(&format!("mics[{i}].name"), &m.name, MAX_NAME)?;
            if self.mics[..i].iter().any(|n| n.name == m.name) {
                return Err(format!("two microphones are named `{}`", m.name));
            }
            if let MicMount::UnderBoard(xy) = &m.mount {
                position2(&field("mount"), xy)?;
            }
            range(
                &field("gain_db"),
                m.gain_db,
                MIC_GAIN_DB.0,
                MIC_GAIN_DB.1,
                "dB",
            )?;
            range(
                &field("highpass_hz"),
                m.highpass_hz,
                HIGHPASS_HZ.0,
                HIGHPASS_HZ.1,
                "Hz",
            )?;
            range(
                &field("resonance_hz"),
                m.resonance_hz,
                RESONANCE_HZ_MIN,
                nyquist,
                "Hz (the Nyquist frequency)",
            )?;
            if m.highpass_hz >= m.resonance_hz {
                return Err(format!(
                    "{} must be below resonance_hz",
                    field("highpass_hz")
                ));
            }
            range(
                &field("noise_floor_dbfs"),
                m.noise_floor_dbfs,
                NOISE_FLOOR_DBFS.0,
                NOISE_FLOOR_DBFS.1,
                "dBFS",
            )?;
        }
        Ok(())
    }

    fn check_wrench(&self) -> Result<(), String> {
        use limits::*;
        use sous_api::input::check_range as range;
        let w = &self.wrench;
        range(
            "wrench.rate",
            w.rate,
            WRENCH_RATE_MIN,
            self.control_rate,
            "Hz (at most control_rate)",
        )?;
        range(
            "wrench.cutoff_hz",
            w.cutoff_hz,
            CUTOFF_HZ_MIN,
            self.control_rate / 2.0,
            "Hz (half the control rate)",
        )?;
        range("wrench.bias_force", w.bias_force, 0.0, BIAS_FORCE, "N")?;
        range("wrench.bias_torque", w.bias_torque, 0.0, BIAS_TORQUE, "Nm")?;
        range("wrench.noise_rest", w.noise_rest, 0.0, NOISE_REST, "N")?;
        range(
            "wrench.noise_per_speed",
            w.noise_per_speed,
            0.0,
            NOISE_PER_SPEED,
            "N·s/m",
        )?;
        let [lo, hi] = w.payload_error;
        range(
            "wrench.payload_error[0]",
            lo,
            -PAYLOAD_ERROR,
            PAYLOAD_ERROR,
            "kg",
        )?;
        range(
            "wrench.payload_error[1]",
            hi,
            lo,
            PAYLOAD_ERROR,
            "kg (and not below payload_error[0])",
        )?;
        range(
            "wrench.friction_residual",
            w.friction_residual,
            0.0,
            FRICTION_RESIDUAL,
            "N",
        )?;
        range("wrench.drift", w.drift, 0.0, DRIFT, "N/√s")?;
        for (i, v) in w.contact_thresholds.iter().enumerate() {
            let (max, unit) = if i < 3 {
                (CONTACT_FORCE, "N")
            } else {
                (CONTACT_TORQUE, "Nm")
            };
            range(
                &format!("wrench.contact_thresholds[{i}]"),
                *v,
                CONTACT_MIN,
                max,
                unit,
            )?;
        }
        Ok(())
    }

    fn check_faults(&self) -> Result<(), String> {
        use limits::*;
        use sous_api::input::check_range as range;
        if self.faults.len() > MAX_FAULTS {
            return Err(format!(
                "the setup has {} faults; at most {MAX_FAULTS}",
                self.faults.len()
            ));
        }
        for (i, f) in self.faults.iter().enumerate() {
            let field = |n: &str| format!("faults[{i}].{n}");
            let time = |n: &str, v: f64| range(&field(n), v, 0.0, MAX_TIME, "s");
            let duration = |d: &Option<f64>| match d {
                Some(d) => range(&field("duration"), *d, MIN_DURATION, MAX_TIME, "s"),
                None => Ok(()),
            };
            let (mic, arm) = match f {
                Fault::MicDropout {
                    mic,
                    start,
                    duration: d,
                } => {
                    time("start", *start)?;
                    duration(d)?;
                    (Some(mic), None)
                }
                Fault::WrenchStall {
                    arm,
                    start,
                    duration: d,
                } => {
                    time("start", *start)?;
                    duration(d)?;
                    (None, Some(arm))
                }
                Fault::WrenchSpike { arm, at, force } => {
                    time("at", *at)?;
                    for (k, v) in force.iter().enumerate() {
                        range(
                            &field(&format!("force[{k}]")),
                            *v,
                            -SPIKE_FORCE,
                            SPIKE_FORCE,
                            "N",
                        )?;
                    }
                    (None, Some(arm))
                }
                Fault::NanSample { stream, at } => {
                    time("at", *at)?;
                    match stream {
                        FaultStream::Mic(m) => (Some(m), None),
                        FaultStream::Wrench(a) => (None, Some(a)),
                    }
                }
            };
            if let Some(m) = mic
                && !self.mics.iter().any(|x| &x.name == m)
            {
                return Err(format!(
                    "fault names microphone `{m}`, which the setup does not have"
                ));
            }
            if let Some(a) = arm
                && !self.arms.iter().any(|x| &x.name == a)
            {
                return Err(format!(
                    "fault names arm `{a}`, which the setup does not have"
                ));
            }
        }
        Ok(())
    }

    /// Reads the robot description the setup names (its `urdf`, relative to the setup file at
    /// `path`) and checks that every arm's `flange_link` is a link of it with a chain of
    /// [`sous_api::ARM_JOINTS`] movable joints from the root, and that `q0` is within the joint
    /// limits: what `sous validate` checks of the robot without starting the simulation. Returns
    /// each arm's joint limits, base to flange.
    pub fn check_robot(
        &self,
        path: &Path,
    ) -> Result<Vec<Vec<sous_kinematics::JointLimits>>, SimError> {
        let dir = path.parent().unwrap_or(Path::new("."));
        let urdf = crate::backend::resolve(dir, &self.urdf);
        let model = sous_kinematics::RobotModel::from_urdf_file(&urdf).map_err(|e| match e {
            // A file that cannot be read is named with the field that names it.
            sous_kinematics::KinError::Io { .. } => SimError::Invalid {
                path: path.to_path_buf(),
                message: format!("urdf: {e}"),
            },
            e => SimError::Kinematics(e),
        })?;
        let root = model.root().unwrap_or_default().to_string();
        let mut limits = Vec::with_capacity(self.arms.len());
        for (i, a) in self.arms.iter().enumerate() {
            let bad = |message: String| SimError::Invalid {
                path: path.to_path_buf(),
                message: format!("arms[{i}] (`{}`).flange_link: {message}", a.name),
            };
            let chain = model
                .chain(&root, &a.flange_link)
                .map_err(|e| bad(e.to_string()))?;
            if chain.dof() != sous_api::ARM_JOINTS {
                return Err(bad(format!(
                    "the chain from `{root}` to `{}` in {} has {} movable joints; an arm has {}",
                    a.flange_link,
                    urdf.display(),
                    chain.dof(),
                    sous_api::ARM_JOINTS
                )));
            }
            for (j, (q, joint)) in a.q0.iter().zip(chain.joints()).enumerate() {
                let l = joint.limits;
                if *q < l.lower || *q > l.upper {
                    return Err(SimError::Invalid {
                        path: path.to_path_buf(),
                        message: format!(
                            "arms[{i}] (`{}`).q0[{j}] = {q} rad is outside the limits {}..={} of joint `{}`",
                            a.name, l.lower, l.upper, joint.name
                        ),
                    });
                }
            }
            limits.push(chain.limits());
        }
        Ok(limits)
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

/// The documented physical range of every number of a setup file (`docs/inputs.md` gives the
/// reasons). Pairs are `(min, max)`, inclusive.
pub mod limits {
    /// Control rate (Hz): a slow industrial loop to ten times the Panda's 1 kHz.
    pub const CONTROL_RATE: (f64, f64) = (100.0, 10_000.0);
    /// Physics sub-steps per control period.
    pub const MAX_SUBSTEPS: usize = 100;
    /// Audio sample rate (Hz): telephone to studio rates.
    pub const AUDIO_RATE: (f64, f64) = (8_000.0, 192_000.0);
    /// Arms of one setup.
    pub const MAX_ARMS: usize = 8;
    /// Contact microphones of one setup.
    pub const MAX_MICS: usize = 16;
    /// Injected faults of one setup.
    pub const MAX_FAULTS: usize = 1000;
    /// Length of a name (arm, microphone, link), bytes.
    pub const MAX_NAME: usize = 64;
    /// Largest world coordinate (m): a room around the robot.
    pub const MAX_POSITION: f64 = 10.0;
    /// Largest tool offset from the flange along an axis (m).
    pub const MAX_TOOL_OFFSET: f64 = 1.0;
    /// Largest angle of a pose or of q0 (rad): one turn each way.
    pub const MAX_ANGLE: f64 = std::f64::consts::TAU;
    /// Effective translational mass of a tool (kg).
    pub const CARTESIAN_MASS: (f64, f64) = (0.1, 50.0);
    /// Effective rotational inertia of a tool (kg·m²).
    pub const INERTIA: (f64, f64) = (1e-4, 10.0);
    /// Knife edge length (m): a paring knife to a long slicer.
    pub const EDGE_LENGTH: (f64, f64) = (0.02, 0.5);
    /// Knife blade height (m).
    pub const BLADE_HEIGHT: (f64, f64) = (0.005, 0.2);
    /// Knife spine thickness (m).
    pub const SPINE: (f64, f64) = (0.0002, 0.01);
    /// Blade sharpness index (dimensionless; kitchen knives 0.8–1.2, a dull blade about 5).
    pub const BSI: (f64, f64) = (0.1, 10.0);
    /// A damping ratio ζ of a mode or contact (underdamped, exclusive of 0 and 1 in practice).
    pub const ZETA: (f64, f64) = (1e-5, 0.99);
    /// Largest tong opening (m).
    pub const TONG_WIDTH: (f64, f64) = (0.005, 0.3);
    /// Tong opening speed (m/s).
    pub const TONG_SPEED: (f64, f64) = (0.001, 1.0);
    /// Board length, width and thickness (m).
    pub const BOARD_SIZE: [(f64, f64); 3] = [(0.05, 2.0), (0.05, 2.0), (0.002, 0.2)];
    /// Board contact stiffness (N/m).
    pub const BOARD_STIFFNESS: (f64, f64) = (1e3, 1e9);
    /// Board contact damping ratio.
    pub const BOARD_DAMPING: (f64, f64) = (0.0, 2.0);
    /// A friction coefficient.
    pub const FRICTION: (f64, f64) = (0.0, 2.0);
    /// A relative gain (mode amplitude, roughness).
    pub const GAIN: (f64, f64) = (0.0, 10.0);
    /// Lowest mode frequency (Hz).
    pub const MODE_HZ_MIN: f64 = 1.0;
    /// Microphone preamp gain (dB).
    pub const MIC_GAIN_DB: (f64, f64) = (-60.0, 60.0);
    /// Microphone high-pass corner (Hz).
    pub const HIGHPASS_HZ: (f64, f64) = (0.1, 1000.0);
    /// Lowest piezo resonance (Hz).
    pub const RESONANCE_HZ_MIN: f64 = 100.0;
    /// Microphone noise floor (dBFS).
    pub const NOISE_FLOOR_DBFS: (f64, f64) = (-160.0, 0.0);
    /// Per-episode gain spread (dB).
    pub const GAIN_SPREAD_DB: (f64, f64) = (0.0, 20.0);
    /// Relative spread of board mode frequencies.
    pub const MODE_SPREAD: f64 = 0.5;
    /// Spread of the food's position (m).
    pub const PLACEMENT_SPREAD: f64 = 0.1;
    /// Spread of the food's yaw (degrees).
    pub const MAX_YAW_DEG: f64 = 45.0;
    /// Rate of background transients (per s).
    pub const MAX_EVENT_RATE: f64 = 100.0;
    /// Lowest wrench-estimate rate (Hz); the highest is the control rate.
    pub const WRENCH_RATE_MIN: f64 = 1.0;
    /// Lowest low-pass corner of the wrench estimate (Hz); the highest is half the control rate.
    pub const CUTOFF_HZ_MIN: f64 = 0.1;
    /// Largest static force bias (N).
    pub const BIAS_FORCE: f64 = 100.0;
    /// Largest static torque bias (Nm).
    pub const BIAS_TORQUE: f64 = 20.0;
    /// Largest white force noise at rest (N).
    pub const NOISE_REST: f64 = 10.0;
    /// Largest speed-dependent noise (N·s/m).
    pub const NOISE_PER_SPEED: f64 = 100.0;
    /// Largest unmodelled payload (kg), the Panda's 3 kg payload with margin.
    pub const PAYLOAD_ERROR: f64 = 10.0;
    /// Largest joint-friction residual at the tool (N).
    pub const FRICTION_RESIDUAL: f64 = 50.0;
    /// Largest bias drift (N/√s).
    pub const DRIFT: f64 = 10.0;
    /// Smallest contact threshold (N or Nm).
    pub const CONTACT_MIN: f64 = 0.01;
    /// Largest force contact threshold (N).
    pub const CONTACT_FORCE: f64 = 1000.0;
    /// Largest torque contact threshold (Nm).
    pub const CONTACT_TORQUE: f64 = 200.0;
    /// Ego-noise amplitude (full scale).
    pub const EGO_AMPLITUDE: (f64, f64) = (0.0, 1.0);
    /// Largest ego-noise fundamental per joint speed (Hz·s/rad).
    pub const EGO_HZ_PER_RAD_S: f64 = 10_000.0;
    /// Latest fault time (s): one day.
    pub const MAX_TIME: f64 = 86_400.0;
    /// Shortest fault duration (s).
    pub const MIN_DURATION: f64 = 1e-6;
    /// Largest spike force per axis (N).
    pub const SPIKE_FORCE: f64 = 10_000.0;
}

/// A non-empty name of at most `max` bytes.
fn name(field: &str, v: &str, max: usize) -> Result<(), String> {
    if v.trim().is_empty() || v.len() > max {
        return Err(format!(
            "{field} must be a non-empty name of at most {max} bytes, got {v:?}"
        ));
    }
    Ok(())
}

/// A food's class name, which becomes a file name: `[a-z0-9_]`, 1 to 64 bytes (see
/// [`sous_food::class_name`]).
pub fn food_name(field: &str, v: &str) -> Result<(), String> {
    sous_food::class_name(field, v)
}

fn position(field: &str, v: &[f64; 3]) -> Result<(), String> {
    for (i, x) in v.iter().enumerate() {
        sous_api::input::check_range(
            &format!("{field}[{i}]"),
            *x,
            -limits::MAX_POSITION,
            limits::MAX_POSITION,
            "m",
        )?;
    }
    Ok(())
}

/// A board's contact and surface numbers in their documented ranges, named under `what`.
fn check_board_surface(what: &str, b: &BoardSurface) -> Result<(), String> {
    use limits::*;
    use sous_api::input::check_range as range;
    let field = |f: &str| format!("{what}.{f}");
    range(
        &field("stiffness"),
        b.stiffness,
        BOARD_STIFFNESS.0,
        BOARD_STIFFNESS.1,
        "N/m",
    )?;
    range(
        &field("damping_ratio"),
        b.damping_ratio,
        BOARD_DAMPING.0,
        BOARD_DAMPING.1,
        "",
    )?;
    range(&field("friction"), b.friction, FRICTION.0, FRICTION.1, "")?;
    range(&field("roughness"), b.roughness, GAIN.0, GAIN.1, "")
}

/// At most [`crate::audio::MAX_MODES`] modes, each below the Nyquist frequency with its damping and
/// gain in range.
fn check_modes(what: &str, modes: &[Mode], nyquist: f64) -> Result<(), String> {
    use limits::*;
    use sous_api::input::check_range as range;
    if modes.len() > crate::audio::MAX_MODES {
        return Err(format!(
            "{what} has {} modes; at most {} are synthesised",
            modes.len(),
            crate::audio::MAX_MODES
        ));
    }
    for (i, m) in modes.iter().enumerate() {
        let field = |f: &str| format!("{what}[{i}].{f}");
        range(
            &field("hz"),
            m.hz,
            MODE_HZ_MIN,
            nyquist,
            "Hz (the Nyquist frequency of audio_rate)",
        )?;
        if m.hz >= nyquist {
            return Err(format!(
                "{} = {} Hz is not below the Nyquist frequency {nyquist} Hz",
                field("hz"),
                m.hz
            ));
        }
        range(&field("zeta"), m.zeta, ZETA.0, ZETA.1, "")?;
        range(&field("gain"), m.gain, GAIN.0, GAIN.1, "")?;
    }
    Ok(())
}

fn position2(field: &str, v: &[f64; 2]) -> Result<(), String> {
    position(field, &[v[0], v[1], 0.0])
}
