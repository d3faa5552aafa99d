//! [`SimBackend`]: the simulated [`Backend`].

use crate::arm::{ArmSim, ContactForce};
use crate::audio::{AcousticInput, AudioEngine, BackgroundNoise, FoodAcoustics};
use crate::cutting::{KnifeGeom, Scene};
use crate::food::{FoodInstance, FoodLibrary, FoodSpec};
use crate::rng::{Noise, Purpose, stream};
use crate::setup::{BoardSurface, Fault, FaultStream, SimError, SimSetup, ToolKind};
use crate::wrench::WrenchSensor;
use nalgebra::{Isometry3, Vector3};
use rand::Rng;
use sous_api::{
    ARM_JOINTS, ArmCommand, ArmState, Backend, BackendError, BackendInfo, ContactState,
    GroundTruth, Observation,
};
use std::path::{Path, PathBuf};

/// How far inside the board's +x edge the food's free end stays (m): room for the knife to land on
/// the board beyond the food, where the localisation starts.
const FREE_END_MARGIN: f64 = 0.04;

/// How to build a simulator beyond its setup file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimOptions {
    /// The episode's seed: with the food's name it fixes the food instance, sensor biases, gains,
    /// the knife's sharpness and every noise sample, each from a stream of its own
    /// ([`crate::rng::stream`]).
    pub seed: u64,
    /// A food to put on the board instead of the setup file's (`Some("")` is not allowed; use
    /// `empty_board`).
    pub food: Option<String>,
    /// No food at all.
    pub empty_board: bool,
    /// Faults added to the setup file's.
    pub faults: Vec<Fault>,
    /// Leave the microphones out (faster; observations carry no audio).
    pub no_audio: bool,
}

/// The state of the food and the cut, for tests, scripted drivers and evaluation (never for monitors).
#[derive(Debug, Clone, PartialEq)]
pub struct FoodState {
    /// The drawn instance, including its current extent.
    pub food: FoodInstance,
    /// Height of the board's top (m).
    pub board_top: f64,
    /// The open crack, if any: (x, depth).
    pub crack: Option<(f64, f64)>,
}

/// What an episode drew besides its food instance: the sensors' and the knife's nuisances (for tests
/// and evaluation, never for monitors).
#[derive(Debug, Clone, PartialEq)]
pub struct Nuisances {
    /// The knife's sharpness (BSI).
    pub knife_bsi: f64,
    /// Per arm: the constant part of the wrench estimate's bias (force N, torque N·m).
    pub wrench_bias: Vec<[f64; 6]>,
    /// Per arm: the wrench estimate's unmodelled payload mass (kg).
    pub payload_error: Vec<f64>,
    /// Per microphone: the gain offset (dB), drawn with or without the microphones simulated.
    pub mic_gains_db: Vec<f64>,
    /// The ego-noise levels of the knife and tong arms.
    pub ego_levels: [f64; 2],
    /// The board the episode drew (material and mode frequencies).
    pub board: BoardSurface,
    /// The food's shift from the setup's placement (x, y, m) and its yaw (rad).
    pub food_pose: [f64; 3],
    /// The kitchen background's steady level (dBFS), if the setup has a background.
    pub background_dbfs: Option<f64>,
}

/// The simulated bimanual cutting setup.
#[derive(Debug)]
pub struct SimBackend {
    info: BackendInfo,
    setup: SimSetup,
    dt: f64,
    tick: u64,
    t: f64,
    arms: Vec<ArmSim>,
    knife: usize,
    tong: Option<usize>,
    last_cmd: Vec<ArmCommand>,
    scene: Scene,
    food_spec: Option<FoodSpec>,
    wrench: Vec<WrenchSensor>,
    mic_gains_db: Vec<f64>,
    food_pose: [f64; 3],
    background_dbfs: Option<f64>,
    ego_levels: [f64; 2],
    contact_wrench: Vec<(Vector3<f64>, Vector3<f64>)>,
    audio: Option<AudioEngine>,
    audio_buf: Vec<f32>,
    audio_first: u64,
    faults: Vec<Fault>,
    stalled_wrench: Vec<Option<(sous_api::Wrench, f64)>>,
    contact: ContactState,
    board_contact_since: Option<f64>,
    last_board_t: f64,
    thresholds: [f64; 6],
}

pub(crate) fn resolve(base: &Path, rel: &str) -> PathBuf {
    let p = Path::new(rel);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

impl SimBackend {
    /// Builds the simulator of the setup file at `path` with `seed` and the file's own food.
    pub fn from_setup_file(path: impl AsRef<Path>, seed: u64) -> Result<SimBackend, SimError> {
        Self::from_setup_file_with(
            path,
            &SimOptions {
                seed,
                ..Default::default()
            },
        )
    }

    /// Builds the simulator of the setup file at `path` with `options`.
    pub fn from_setup_file_with(
        path: impl AsRef<Path>,
        options: &SimOptions,
    ) -> Result<SimBackend, SimError> {
        let path = path.as_ref();
        let setup = SimSetup::from_file(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::new(setup, dir, options)
    }

    /// Builds the simulator of `setup`, whose relative paths are relative to `dir`.
    pub fn new(
        mut setup: SimSetup,
        dir: &Path,
        options: &SimOptions,
    ) -> Result<SimBackend, SimError> {
        setup.faults.extend(options.faults.iter().cloned());
        setup.validate(&dir.join("<setup>"))?;
        let urdf = resolve(dir, &setup.urdf);
        let model = sous_kinematics::RobotModel::from_urdf_file(&urdf)?;
        let dt = 1.0 / setup.control_rate;
        let mut arms = Vec::new();
        let root = model.root().unwrap_or("panda_link0").to_string();
        for a in &setup.arms {
            let chain = model
                .chain(&root, &a.flange_link)?
                .with_tool(a.tool_frame.isometry(), &format!("{}_tool", a.name));
            let width = match a.tool {
                ToolKind::Tongs => setup.tongs.max_width,
                ToolKind::Knife => 0.0,
            };
            let arm = ArmSim::new(
                chain,
                a.base.isometry(),
                a.q0,
                a.cartesian_mass,
                a.rotational_inertia,
                width,
            )?;
            arms.push(arm);
        }
        let food_name = if options.empty_board {
            None
        } else {
            options.food.clone().or(setup.food.clone())
        };
        let library = FoodLibrary::new(resolve(dir, &setup.foods_dir));
        let food_spec = match &food_name {
            Some(n) => Some(library.load(n)?),
            None => None,
        };
        // Each purpose draws from a stream of its own, keyed by the seed, the food's name and the
        // purpose: a food file's draws do not shift the sensors', and foods do not share nuisances.
        let key = food_name.as_deref().unwrap_or("");
        let rng = |purpose: Purpose| stream(options.seed, key, purpose);
        // The board of this episode (one of the setup's, its modes shifted) and the kitchen's
        // background level; the mode shifts come last, as many as the drawn board has.
        let mut kitchen = rng(Purpose::Kitchen);
        let boards = 1 + setup.board.alternatives.len();
        let pick = ((kitchen.random::<f64>() * boards as f64) as usize).min(boards - 1);
        let background = setup.background.map(|b| {
            let [lo, hi] = b.level_dbfs;
            let db = lo + (hi - lo) * kitchen.random::<f64>();
            let amp = |db: f64| 10f64.powf(db / 20.0);
            (
                db,
                BackgroundNoise {
                    level: amp(db),
                    events_per_s: b.events_per_s,
                    event_peak: b.event_dbfs.map(amp),
                },
            )
        });
        let mut surface = match pick {
            0 => setup.board.surface(),
            i => setup.board.alternatives[i - 1].clone(),
        };
        for m in &mut surface.modes {
            m.hz *= 1.0 + setup.board.mode_spread * (2.0 * kitchen.random::<f64>() - 1.0);
        }
        setup.board = setup.board.with_surface(surface);
        // Where the food lies this time: shifted and turned, its free end kept off the board's edge.
        let fp = setup.food_placement;
        let mut pose_rng = rng(Purpose::Pose);
        let mut spread = |s: f64| s * (2.0 * pose_rng.random::<f64>() - 1.0);
        let shift = [spread(fp.spread[0]), spread(fp.spread[1])];
        let yaw = spread(fp.yaw_deg.to_radians());
        let center = [fp.center[0] + shift[0], fp.center[1] + shift[1]];
        let end_limit = setup.board.center[0] + setup.board.size[0] / 2.0 - FREE_END_MARGIN;
        let mut food_pose = [shift[0], shift[1], yaw];
        let food = food_spec.as_ref().map(|s| {
            let mut f = FoodInstance::draw(s, center, &mut rng(Purpose::Food));
            f.yaw = yaw;
            if f.x_max > end_limit {
                food_pose[0] -= f.x_max - end_limit;
                f.shift_x(end_limit - f.x_max);
            }
            f
        });
        let [blo, bhi] = setup.knife.sharpness_bsi;
        let bsi = blo + (bhi - blo) * rng(Purpose::Knife).random::<f64>();
        let knife = KnifeGeom {
            edge_length: setup.knife.edge_length,
            spine: setup.knife.spine,
            tan_alpha: setup.knife.spine / (2.0 * setup.knife.blade_height),
            bsi,
        };
        let food_sound = food.as_ref().map(|f| FoodAcoustics {
            modes: f.body_modes(),
            fracture: f.fracture,
            bar_speed: f.bar_speed,
            texture: f.texture,
        });
        let scene = Scene::new(setup.board.clone(), food, knife, setup.substeps);
        let (mut bias_rng, mut noise_rng) = (rng(Purpose::WrenchBias), rng(Purpose::WrenchNoise));
        let mut wrench: Vec<WrenchSensor> = arms
            .iter()
            .map(|_| {
                let noise = Noise::from_rng(&mut noise_rng);
                WrenchSensor::new(&setup.wrench, dt, &mut bias_rng, noise)
            })
            .collect();
        // The first estimate is there at t = 0, before any step.
        for (w, a) in wrench.iter_mut().zip(&arms) {
            w.update(
                0.0,
                dt,
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
                &a.q,
            );
        }
        let mut gain_rng = rng(Purpose::MicGains);
        let gains: Vec<f64> = setup
            .mics
            .iter()
            .map(|_| setup.gain_spread_db * (2.0 * gain_rng.random::<f64>() - 1.0))
            .collect();
        let mut ego_rng = rng(Purpose::EgoNoise);
        let ego = [
            0.7 + 0.6 * ego_rng.random::<f64>(),
            0.7 + 0.6 * ego_rng.random::<f64>(),
        ];
        let audio_rng = Noise::from_rng(&mut rng(Purpose::AudioNoise));
        let audio = if options.no_audio || setup.mics.is_empty() {
            None
        } else {
            Some(AudioEngine::new(
                &setup,
                &gains,
                ego,
                food_sound.as_ref(),
                background.map(|b| (b.1, Noise::from_rng(&mut rng(Purpose::BackgroundNoise)))),
                audio_rng,
            ))
        };
        let mut info = crate::package::backend_info(&setup, audio.is_some());
        for (described, arm) in info.arms.iter_mut().zip(&arms) {
            described.joints = arm.limits.iter().map(crate::package::joint_info).collect();
        }
        let last_cmd = arms.iter().map(|a| ArmCommand::hold(a.pose)).collect();
        let n = arms.len();
        Ok(SimBackend {
            info,
            dt,
            tick: 0,
            t: 0.0,
            knife: setup.knife_arm(),
            tong: setup.tong_arm(),
            last_cmd,
            scene,
            food_spec,
            wrench,
            mic_gains_db: gains,
            ego_levels: ego,
            food_pose,
            background_dbfs: background.map(|b| b.0),
            contact_wrench: vec![(Vector3::zeros(), Vector3::zeros()); n],
            audio,
            audio_buf: Vec::new(),
            audio_first: 0,
            faults: setup.faults.clone(),
            stalled_wrench: vec![None; n],
            contact: ContactState::InAir,
            board_contact_since: None,
            last_board_t: f64::NEG_INFINITY,
            thresholds: setup.wrench.contact_thresholds,
            arms,
            setup,
        })
    }

    /// The setup this simulator was built from, with the board this episode drew in place of the
    /// setup's boards (no alternatives, its modes already shifted).
    pub fn setup(&self) -> &SimSetup {
        &self.setup
    }

    /// The commands of the latest period, per arm, as the simulator applied them.
    pub fn last_commands(&self) -> &[ArmCommand] {
        &self.last_cmd
    }

    /// The food file of the food on the board.
    pub fn food_spec(&self) -> Option<&FoodSpec> {
        self.food_spec.as_ref()
    }

    /// What this episode drew besides its food instance (for tests and evaluation).
    pub fn nuisances(&self) -> Nuisances {
        Nuisances {
            knife_bsi: self.scene.knife.bsi,
            wrench_bias: self.wrench.iter().map(WrenchSensor::bias0).collect(),
            payload_error: self
                .wrench
                .iter()
                .map(WrenchSensor::payload_error)
                .collect(),
            mic_gains_db: self.mic_gains_db.clone(),
            ego_levels: self.ego_levels,
            board: self.scene.board.surface(),
            food_pose: self.food_pose,
            background_dbfs: self.background_dbfs,
        }
    }

    /// The food and the cut as they are now (ground truth: for labelling, tests and evaluation).
    pub fn food_state(&self) -> Option<FoodState> {
        self.scene.food.as_ref().map(|f| FoodState {
            food: f.clone(),
            board_top: self.scene.board.top(),
            crack: self.scene.crack.map(|c| (c.x, c.depth)),
        })
    }

    /// Tool pose of arm `i` (world).
    pub fn tool_pose(&self, i: usize) -> Option<Isometry3<f64>> {
        self.arms.get(i).map(|a| a.pose)
    }

    /// The true contact force on arm `i`'s tool (N, world), without sensor effects.
    pub fn true_contact_force(&self, i: usize) -> Option<Vector3<f64>> {
        self.contact_wrench.get(i).map(|w| w.0)
    }

    /// The knife's report of the last period (what the physics did).
    pub fn knife_report(&self) -> &crate::cutting::KnifeReport {
        &self.scene.knife_report
    }

    /// Whether the tongs hold the food.
    pub fn food_held(&self) -> bool {
        self.scene.food_held
    }

    /// Index of the knife arm.
    pub fn knife_arm(&self) -> usize {
        self.knife
    }

    /// Index of the tong arm.
    pub fn tong_arm(&self) -> Option<usize> {
        self.tong
    }

    fn classify(&mut self) -> ContactState {
        let r = &self.scene.knife_report;
        let slip_min = 0.004;
        if r.board_normal > 0.05 {
            self.last_board_t = self.t;
            let since = *self.board_contact_since.get_or_insert(self.t);
            if r.board_slip > slip_min && self.t - since > 0.02 {
                ContactState::ScrapingBoard
            } else {
                ContactState::HittingBoard
            }
        } else if self.t - self.last_board_t < 0.01 {
            // A bounce off the board is still part of the hit.
            ContactState::HittingBoard
        } else {
            self.board_contact_since = None;
            if r.embedded {
                ContactState::SlicingObject
            // The knife's side on the food's end face counts as it does on its top: by the force
            // it feels. A blade rising through a finished cut grazes the new face with none.
            } else if r.food_normal > 0.05 {
                if !r.side && r.food_slip > 0.5 * slip_min && r.pop == 0.0 {
                    ContactState::ScrapingObject
                } else {
                    ContactState::HittingObject
                }
            } else {
                ContactState::InAir
            }
        }
    }

    fn fault_active(&self, start: f64, duration: Option<f64>) -> bool {
        self.t >= start && duration.is_none_or(|d| self.t < start + d)
    }
}

impl Backend for SimBackend {
    fn info(&self) -> &BackendInfo {
        &self.info
    }

    fn now(&self) -> f64 {
        self.t
    }

    fn observe(&mut self, out: &mut Observation) -> Result<(), BackendError> {
        out.t = self.t;
        out.arms.resize_with(self.arms.len(), ArmState::default);
        for (i, (a, s)) in self.arms.iter().zip(out.arms.iter_mut()).enumerate() {
            s.q = a.q;
            s.dq = a.dq;
            s.pose = a.pose;
            s.twist = a.twist;
            s.jacobian = a.jacobian();
            let (w, wt) = match self.stalled_wrench[i] {
                Some((w, t)) => (w, t),
                None => (self.wrench[i].sample, self.wrench[i].sample_t),
            };
            s.wrench = w;
            s.wrench_t = wt;
            let v = w.to_vector();
            for k in 0..6 {
                s.contact[k] = v[k].abs() > self.thresholds[k];
            }
            s.gripper_width = a.gripper_width;
        }
        out.audio.channels = self.info.mics.len();
        out.audio.first_frame = self.audio_first;
        out.audio.samples.clear();
        out.audio.samples.extend_from_slice(&self.audio_buf);
        Ok(())
    }

    fn step(&mut self, commands: &[ArmCommand]) -> Result<(), BackendError> {
        if commands.len() != self.arms.len() {
            return Err(BackendError::BadCommand(format!(
                "expected {} arm commands, got {}",
                self.arms.len(),
                commands.len()
            )));
        }
        if let Some((i, _)) = commands.iter().enumerate().find(|(_, c)| !c.is_valid()) {
            return Err(BackendError::BadCommand(format!(
                "command for arm `{}` has a non-finite or negative value",
                self.info.arms[i].name
            )));
        }
        let dt = self.dt;
        let substeps = self.setup.substeps;
        self.scene.begin_period();
        for (i, &cmd) in commands.iter().enumerate() {
            let is_knife = i == self.knife;
            let is_tong = Some(i) == self.tong;
            let arm = &mut self.arms[i];
            let scene = &mut self.scene;
            let mass = arm.mass;
            let edge = arm.pose.rotation * Vector3::x();
            arm.step(&cmd, dt, substeps, Vector3::zeros(), |p, v, h| {
                if is_knife {
                    scene.knife_contact(p, v, h, edge, mass)
                } else if is_tong {
                    scene.tong_contact(p, v, mass)
                } else {
                    ContactForce::default()
                }
            });
            // Tongs: the jaws move towards the commanded opening and stop on the food.
            if is_tong && let Some(g) = cmd.gripper {
                {
                    let target = g.width.clamp(0.0, self.setup.tongs.max_width);
                    let step = self.setup.tongs.speed * dt;
                    let mut w = arm.gripper_width + (target - arm.gripper_width).clamp(-step, step);
                    if let Some(food) = self.scene.food.as_ref()
                        && let Some(sec) = food.section(arm.pose.translation.x)
                    {
                        let z = arm.pose.translation.z - self.scene.board.top();
                        if z < sec.top() && z > 0.0 && w < sec.width() && g.force > 0.5 {
                            w = w.max(sec.width() * 0.9);
                            self.scene.tong_report.holding = true;
                        }
                    }
                    arm.gripper_width = w;
                }
            }
        }
        self.scene.end_period(substeps);
        self.t = (self.tick + 1) as f64 * dt;
        self.tick += 1;
        // Contact wrench per arm (force at the tool origin, world frame).
        let kf = self.scene.knife_report.force;
        let tf = self.scene.tong_report.force;
        for i in 0..self.arms.len() {
            let f = if i == self.knife {
                kf
            } else if Some(i) == self.tong {
                tf
            } else {
                Vector3::zeros()
            };
            let a = &self.arms[i];
            let torque = if i == self.knife {
                let [cx, cy] = self.scene.knife_report.contact_xy;
                let r = Vector3::new(cx, cy, a.pose.translation.z) - a.pose.translation.vector;
                if r.norm() < 0.3 {
                    r.cross(&f)
                } else {
                    Vector3::zeros()
                }
            } else {
                Vector3::zeros()
            };
            self.contact_wrench[i] = (f, torque);
            let v = Vector3::new(a.twist[0], a.twist[1], a.twist[2]);
            let q: [f64; ARM_JOINTS] = a.q;
            self.wrench[i].update(self.t, dt, f, torque, a.accel, v, &q);
        }
        self.contact = self.classify();
        // Audio of this period.
        self.audio_first += (self.audio_buf.len() / self.info.mics.len().max(1)) as u64;
        self.audio_buf.clear();
        if let Some(audio) = self.audio.as_mut() {
            let food = self.scene.food.as_ref();
            let width = food
                .and_then(|f| f.section(self.arms[self.knife].pose.translation.x.min(f.x_max)))
                .map_or(0.04, |s| s.width());
            let input = AcousticInput {
                knife: self.scene.knife_report,
                tong: self.scene.tong_report,
                knife_arm_speed: self.arms[self.knife].joint_speed(),
                tong_arm_speed: self.tong.map_or(0.0, |t| self.arms[t].joint_speed()),
                food_e_star: food.map_or(0.0, |f| f.e_star_skin),
                // The crack's material, as the cutting model has it: the flesh's modulus once the
                // skin is open, the rind's toughness within the skin's thickness.
                crack_e_star: food.map_or(0.0, |f| f.e_star),
                crack_toughness: food.map_or(0.0, |f| match self.scene.crack {
                    Some(c) if c.depth < f.skin_thickness => f.rind_toughness,
                    _ => f.toughness,
                }),
                food_crispness: food.map_or(0.0, |f| f.crispness),
                food_loss: food.map_or(0.2, |f| f.loss_factor),
                food_roughness: food.map_or(0.0, |f| f.skin_roughness),
                food_width: width,
            };
            audio.render(&input, dt, &mut self.audio_buf);
        }
        self.apply_faults();
        self.last_cmd.copy_from_slice(commands);
        Ok(())
    }

    fn ground_truth(&self) -> Option<GroundTruth> {
        Some(GroundTruth {
            t: self.t,
            contact: self.contact,
            food: self.food_spec.as_ref().map(|s| s.name.clone()),
            slices: self.scene.slices.clone(),
            peak_force: self.scene.peak_force,
        })
    }
}

impl SimBackend {
    fn apply_faults(&mut self) {
        let nch = self.info.mics.len();
        let frames = self.audio_buf.len() / nch.max(1);
        let t0 = self.t - self.dt;
        let faults = std::mem::take(&mut self.faults);
        for f in &faults {
            match f.clone() {
                Fault::MicDropout {
                    mic,
                    start,
                    duration,
                } => {
                    if self.fault_active(start, duration)
                        && let Some(ch) = self.info.mics.iter().position(|m| m.name == mic)
                    {
                        for n in 0..frames {
                            self.audio_buf[n * nch + ch] = 0.0;
                        }
                    }
                }
                Fault::WrenchStall {
                    arm,
                    start,
                    duration,
                } => {
                    if let Some(i) = self.info.arm_index(&arm) {
                        if self.fault_active(start, duration) {
                            if self.stalled_wrench[i].is_none() {
                                self.stalled_wrench[i] =
                                    Some((self.wrench[i].sample, self.wrench[i].sample_t));
                            }
                        } else {
                            self.stalled_wrench[i] = None;
                        }
                    }
                }
                Fault::WrenchSpike { arm, at, force } => {
                    if let Some(i) = self.info.arm_index(&arm)
                        && self.wrench[i].sample_t >= at - 1e-9
                        && self.wrench[i].sample_t < at + 1.0 / self.setup.wrench.rate - 1e-9
                        && (self.wrench[i].sample_t - self.t).abs() < 1e-9
                    {
                        self.wrench[i].sample.force += Vector3::from(force);
                    }
                }
                Fault::NanSample { stream, at } => match stream {
                    FaultStream::Wrench(arm) => {
                        if let Some(i) = self.info.arm_index(&arm)
                            && at > t0
                            && at <= self.t
                        {
                            self.wrench[i].sample.force.x = f64::NAN;
                            self.wrench[i].sample_t = self.t;
                        }
                    }
                    FaultStream::Mic(mic) => {
                        if at > t0
                            && at <= self.t
                            && frames > 0
                            && let Some(ch) = self.info.mics.iter().position(|m| m.name == mic)
                        {
                            self.audio_buf[ch] = f32::NAN;
                        }
                    }
                },
            }
        }
        self.faults = faults;
    }
}
