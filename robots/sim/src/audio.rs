//! Contact-microphone synthesis (`reference/cutting-physics.md` §3): a source–filter model.
//!
//! Excitations computed from the physics of each control period (impact force pulses, scraping noise,
//! fracture crackle, skin pops) drive the modal responses of knife, tongs and board (two-pole
//! resonators, van den Doel & Pai); motor ego-noise is added on the arm-mounted microphones; each
//! channel then goes through a piezo front end (high-pass, disc resonance, noise floor, mains hum,
//! clipping, 16-bit quantisation). Soft impacts last many milliseconds, so their energy sits below the
//! high-pass and inside the motor hum, which is why they look like "in air"; board hits last a fraction
//! of a millisecond and ring the board modes, loud on the under-board microphones.

use crate::cutting::{KNIFE_IMPACT_MASS, KnifeReport, TongReport};
use crate::rng::Noise;
use crate::setup::{EgoNoiseSetup, MicMount, MicSetup, Mode, SimSetup};
use std::f64::consts::PI;

/// Output per N·ms of force impulse of one unit-gain mode [est, calibrated so that a 30 mm/s board hit
/// nearly fills the under-board channels].
const MODE_SCALE: f64 = 0.02;
/// Fracture crackle amplitude scale [est].
const CRACKLE_SCALE: f64 = 0.1;
/// Scraping excitation scale [est].
const SCRAPE_SCALE: f64 = 0.06;
/// Length of the under-board delay line (a power of two).
const RING: usize = 128;
/// Bending-wave speed in the board, for the under-board delays (m/s) [est].
const BOARD_WAVE_SPEED: f64 = 500.0;

#[derive(Debug, Clone, Copy)]
struct Resonator {
    a1: f64,
    a2: f64,
    b: f64,
}

impl Resonator {
    /// Coefficients of `mode` at damping `zeta`, normalised so that a unit impulse rings with amplitude
    /// `gain` whatever the frequency.
    fn new(mode: &Mode, zeta: f64, fs: f64) -> Resonator {
        let w = 2.0 * PI * mode.hz / fs;
        let rad = (-zeta * w).exp();
        Resonator {
            a1: 2.0 * rad * (w * (1.0 - zeta * zeta).max(0.0).sqrt()).cos(),
            a2: -rad * rad,
            b: mode.gain * w.sin().max(1e-6),
        }
    }
}

/// Most modes a bank holds (the setup file is checked against it).
pub const MAX_MODES: usize = 8;

/// A bank of two-pole resonators in fixed-size arrays, so that the per-sample update of all modes
/// compiles to straight-line (vectorisable) code; unused slots have zero coefficients.
#[derive(Debug, Clone)]
struct ModalBank {
    modes: Vec<Mode>,
    a1: [f64; MAX_MODES],
    a2: [f64; MAX_MODES],
    b: [f64; MAX_MODES],
    y1: [f64; MAX_MODES],
    y2: [f64; MAX_MODES],
    zeta: Option<f64>,
    fs: f64,
}

impl ModalBank {
    fn new(modes: &[Mode], fs: f64) -> ModalBank {
        let mut bank = ModalBank {
            modes: modes.iter().take(MAX_MODES).copied().collect(),
            a1: [0.0; MAX_MODES],
            a2: [0.0; MAX_MODES],
            b: [0.0; MAX_MODES],
            y1: [0.0; MAX_MODES],
            y2: [0.0; MAX_MODES],
            zeta: Some(f64::NAN),
            fs,
        };
        bank.set_damping(None);
        bank
    }

    /// Overrides every mode's damping (`None`: the modes' own).
    fn set_damping(&mut self, zeta: Option<f64>) {
        if zeta == self.zeta {
            return;
        }
        self.zeta = zeta;
        for (i, m) in self.modes.iter().enumerate() {
            let r = Resonator::new(m, zeta.map_or(m.zeta, |z| z.max(m.zeta)), self.fs);
            self.a1[i] = r.a1;
            self.a2[i] = r.a2;
            self.b[i] = r.b;
        }
    }

    #[inline]
    fn tick(&mut self, x: f64) -> f64 {
        let mut y = [0.0; MAX_MODES];
        #[allow(
            clippy::needless_range_loop,
            reason = "five arrays indexed together, in lockstep"
        )]
        for i in 0..MAX_MODES {
            y[i] = self.a1[i] * self.y1[i] + self.a2[i] * self.y2[i] + self.b[i] * x;
        }
        self.y2 = self.y1;
        self.y1 = y;
        ((y[0] + y[1]) + (y[2] + y[3])) + ((y[4] + y[5]) + (y[6] + y[7]))
    }

    /// Whether the modes still ring above −140 dB (below that a period without excitation is skipped).
    fn ringing(&self) -> bool {
        self.y1
            .iter()
            .zip(&self.y2)
            .any(|(a, b)| a.abs() + b.abs() > 1e-7)
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Biquad {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
    x1: f64,
    x2: f64,
    y1: f64,
    y2: f64,
}

impl Biquad {
    fn highpass(fc: f64, fs: f64) -> Biquad {
        let w = 2.0 * PI * fc / fs;
        let alpha = w.sin() / (2.0 * std::f64::consts::FRAC_1_SQRT_2);
        let c = w.cos();
        let a0 = 1.0 + alpha;
        Biquad {
            b0: (1.0 + c) / 2.0 / a0,
            b1: -(1.0 + c) / a0,
            b2: (1.0 + c) / 2.0 / a0,
            a1: -2.0 * c / a0,
            a2: (1.0 - alpha) / a0,
            ..Default::default()
        }
    }

    fn bandpass(fc: f64, q: f64, fs: f64) -> Biquad {
        let w = 2.0 * PI * fc / fs;
        let alpha = w.sin() / (2.0 * q);
        let c = w.cos();
        let a0 = 1.0 + alpha;
        Biquad {
            b0: alpha / a0,
            b1: 0.0,
            b2: -alpha / a0,
            a1: -2.0 * c / a0,
            a2: (1.0 - alpha) / a0,
            ..Default::default()
        }
    }

    #[inline]
    fn tick(&mut self, x: f64) -> f64 {
        let y = self.b0 * x + self.b1 * self.x1 + self.b2 * self.x2
            - self.a1 * self.y1
            - self.a2 * self.y2;
        self.x2 = self.x1;
        self.x1 = x;
        self.y2 = self.y1;
        self.y1 = y;
        y
    }
}

/// A half-sine force pulse (N·ms per sample once scaled).
#[derive(Debug, Clone, Copy, Default)]
struct Pulse {
    n: usize,
    len: usize,
    amp: f64,
}

impl Pulse {
    fn start(&mut self, duration_s: f64, amp: f64, fs: f64) {
        let len = (duration_s * fs).round().max(1.0) as usize;
        // A new pulse replaces a weaker one still running.
        if self.n >= self.len || amp > self.amp {
            *self = Pulse { n: 0, len, amp };
        }
    }

    fn active(&self) -> bool {
        self.n < self.len
    }

    #[inline]
    fn tick(&mut self) -> f64 {
        if self.n >= self.len {
            return 0.0;
        }
        let v = self.amp * (PI * (self.n as f64 + 0.5) / self.len as f64).sin();
        self.n += 1;
        v
    }
}

/// Motor noise of one arm: a harmonic series at a speed-dependent fundamental plus a broadband floor.
#[derive(Debug, Clone)]
struct EgoNoise {
    cfg: EgoNoiseSetup,
    c: f64,
    s: f64,
    rot_c: f64,
    rot_s: f64,
    amp: f64,
    amp_target: f64,
    lp: f64,
    level: f64,
}

impl EgoNoise {
    fn new(cfg: &EgoNoiseSetup, level: f64) -> EgoNoise {
        EgoNoise {
            cfg: cfg.clone(),
            c: 1.0,
            s: 0.0,
            rot_c: 1.0,
            rot_s: 0.0,
            amp: cfg.idle * level,
            amp_target: cfg.idle * level,
            lp: 0.0,
            level,
        }
    }

    fn set_speed(&mut self, speed: f64, fs: f64) {
        let f0 = self.cfg.idle_hz + self.cfg.hz_per_rad_s * speed;
        let w = 2.0 * PI * f0.min(fs / 10.0) / fs;
        self.rot_c = w.cos();
        self.rot_s = w.sin();
        self.amp_target = (self.cfg.idle + self.cfg.per_speed * speed) * self.level;
        // Keep the phasor on the unit circle.
        let n = (self.c * self.c + self.s * self.s).sqrt();
        self.c /= n;
        self.s /= n;
    }

    #[inline]
    fn tick(&mut self, rng: &mut Noise) -> f64 {
        let c = self.c * self.rot_c - self.s * self.rot_s;
        let s = self.s * self.rot_c + self.c * self.rot_s;
        self.c = c;
        self.s = s;
        self.amp += (self.amp_target - self.amp) * 0.002;
        let s2 = 2.0 * s * c;
        let s3 = s * (3.0 - 4.0 * s * s);
        let c2 = 1.0 - 2.0 * s * s;
        let s4 = 2.0 * s2 * c2;
        self.lp += (rng.signed() - self.lp) * 0.25;
        self.amp * (s + 0.6 * s2 + 0.35 * s3 + 0.25 * s4 + 0.5 * self.lp)
    }
}

#[derive(Debug, Clone)]
struct FrontEnd {
    hp: Biquad,
    res: Biquad,
    gain: f64,
    floor: f64,
    hum: f64,
}

impl FrontEnd {
    /// One sample; `noise` is uniform in [-1, 1).
    #[inline]
    fn tick(&mut self, x: f64, noise: f64, mains: f64) -> f32 {
        let h = self.hp.tick(x);
        let y = (h + 0.5 * self.res.tick(h)) * self.gain + self.floor * noise + self.hum * mains;
        let y = y.clamp(-1.0, 1.0) * 32767.0;
        // 16-bit converter: round to the nearest step (adding and removing 1.5·2^52 rounds in the FPU
        // without a libm call).
        const MAGIC: f64 = 6_755_399_441_055_744.0;
        (((y + MAGIC) - MAGIC) * (1.0 / 32767.0)) as f32
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    Knife,
    Tong,
    Board { x: f64, y: f64, index: usize },
}

/// What the physics of one control period hands to the sound.
#[derive(Debug, Clone, Copy, Default)]
pub struct AcousticInput {
    /// The knife's contacts.
    pub knife: KnifeReport,
    /// The tongs' contacts.
    pub tong: TongReport,
    /// Summed joint speed of the knife arm (rad/s).
    pub knife_arm_speed: f64,
    /// Summed joint speed of the tong arm (rad/s).
    pub tong_arm_speed: f64,
    /// Food effective modulus (Pa), 0 without food.
    pub food_e_star: f64,
    /// Food toughness (J/m²).
    pub food_toughness: f64,
    /// Food crispness.
    pub food_crispness: f64,
    /// Food loss factor.
    pub food_loss: f64,
    /// Food skin roughness.
    pub food_roughness: f64,
    /// Food section width under the knife (m).
    pub food_width: f64,
}

/// The four (or however many) contact microphones.
#[derive(Debug, Clone)]
pub struct AudioEngine {
    fs: f64,
    sources: Vec<Source>,
    fronts: Vec<FrontEnd>,
    knife_bank: ModalBank,
    tong_bank: ModalBank,
    board_banks: Vec<ModalBank>,
    knife_embedded_zeta: f64,
    tong_grip_zeta: f64,
    board_k: f64,
    board_roughness: f64,
    knife_pulse: Pulse,
    board_pulse: Pulse,
    food_pulse: Pulse,
    tong_pulse: Pulse,
    ring: Vec<f64>,
    ring_pos: usize,
    board_quiet_frames: usize,
    board_delay: Vec<usize>,
    board_gain: Vec<f64>,
    ego_knife: EgoNoise,
    ego_tong: EgoNoise,
    knife_scrape: (f64, f64),
    board_scrape: (f64, f64),
    scrape_lp_k: f64,
    scrape_lp_b: f64,
    scrape_coef_k: f64,
    scrape_coef_b: f64,
    crackle_rate: f64,
    crackle_amp: f64,
    crackle_wait: f64,
    burst_left: usize,
    burst_amp: f64,
    food_lp: f64,
    food_lp_coef: f64,
    tong_coupling: f64,
    tong_hum: f64,
    mains_c: f64,
    mains_s: f64,
    mains_rc: f64,
    mains_rs: f64,
    rng: Noise,
    last_crackle: f64,
    /// Frames produced so far (per channel).
    pub frames: u64,
    frame_acc: f64,
}

impl AudioEngine {
    /// The engine of `setup`'s microphones; `gains_db` are this episode's per-channel gain offsets.
    pub fn new(
        setup: &SimSetup,
        gains_db: &[f64],
        ego_levels: [f64; 2],
        rng: Noise,
    ) -> AudioEngine {
        let fs = setup.audio_rate;
        let mut sources = Vec::new();
        let mut fronts = Vec::new();
        let mut board_banks = Vec::new();
        for (i, m) in setup.mics.iter().enumerate() {
            let src = match m.mount {
                MicMount::KnifeHandle => Source::Knife,
                MicMount::Tong => Source::Tong,
                MicMount::UnderBoard([x, y]) => {
                    let index = board_banks.len();
                    // Each under-board position sees the board modes with its own mode shapes.
                    let modes: Vec<Mode> = setup
                        .board
                        .modes
                        .iter()
                        .enumerate()
                        .map(|(k, md)| {
                            let phase = (k as f64 + 1.0) * (x * 7.0 + y * 11.0);
                            Mode {
                                gain: md.gain * (0.6 + 0.4 * phase.sin().abs()),
                                ..*md
                            }
                        })
                        .collect();
                    board_banks.push(ModalBank::new(&modes, fs));
                    Source::Board { x, y, index }
                }
            };
            sources.push(src);
            fronts.push(front_end(m, gains_db.get(i).copied().unwrap_or(0.0), fs));
        }
        let n_board = board_banks.len();
        let w_mains = 2.0 * PI * 60.0 / fs;
        AudioEngine {
            fs,
            sources,
            fronts,
            knife_bank: ModalBank::new(&setup.knife.modes, fs),
            tong_bank: ModalBank::new(&setup.tongs.modes, fs),
            board_banks,
            knife_embedded_zeta: setup.knife.embedded_damping,
            tong_grip_zeta: setup.tongs.gripping_damping,
            board_k: setup.board.stiffness,
            board_roughness: setup.board.roughness,
            knife_pulse: Pulse::default(),
            board_pulse: Pulse::default(),
            food_pulse: Pulse::default(),
            tong_pulse: Pulse::default(),
            ring: vec![0.0; RING],
            ring_pos: 0,
            board_quiet_frames: 0,
            board_delay: vec![0; n_board],
            board_gain: vec![1.0; n_board],
            ego_knife: EgoNoise::new(&setup.ego_noise, ego_levels[0]),
            ego_tong: EgoNoise::new(&setup.ego_noise, ego_levels[1]),
            knife_scrape: (0.0, 0.0),
            board_scrape: (0.0, 0.0),
            scrape_lp_k: 0.0,
            scrape_lp_b: 0.0,
            scrape_coef_k: 0.5,
            scrape_coef_b: 0.5,
            crackle_rate: 0.0,
            crackle_amp: 0.0,
            crackle_wait: 1.0,
            burst_left: 0,
            burst_amp: 0.0,
            food_lp: 0.0,
            food_lp_coef: 0.5,
            tong_coupling: 0.05,
            tong_hum: 1.0,
            mains_c: 1.0,
            mains_s: 0.0,
            mains_rc: w_mains.cos(),
            mains_rs: w_mains.sin(),
            rng,
            last_crackle: 0.0,
            frames: 0,
            frame_acc: 0.0,
        }
    }

    /// Number of channels.
    pub fn channels(&self) -> usize {
        self.sources.len()
    }

    /// Synthesises the frames of one control period of `dt` seconds, appending interleaved samples.
    pub fn render(&mut self, input: &AcousticInput, dt: f64, out: &mut Vec<f32>) {
        self.frame_acc += dt * self.fs;
        let frames = self.frame_acc.floor() as usize;
        self.frame_acc -= frames as f64;
        self.prepare(input);
        self.flush_denormals();
        let nch = self.sources.len();
        out.reserve(frames * nch);
        let inv = 1.0 / frames.max(1) as f64;
        let (k0, k1) = self.knife_scrape;
        let (b0, b1) = self.board_scrape;
        // Banks with nothing to ring are skipped (most of the time in air): same output, less work.
        let crackling = self.crackle_rate > 0.0 || self.burst_left > 0;
        let pulses = self.knife_pulse.active() || self.food_pulse.active();
        let knife_on = crackling
            || pulses
            || k0 > 0.0
            || k1 > 0.0
            || b0 > 0.0
            || b1 > 0.0
            || self.knife_bank.ringing();
        let board_in = crackling
            || self.board_pulse.active()
            || self.food_pulse.active()
            || b0 > 0.0
            || b1 > 0.0;
        if board_in {
            self.board_quiet_frames = 0;
        }
        let board_on =
            self.board_quiet_frames < 2 * RING || self.board_banks.iter().any(ModalBank::ringing);
        let tong_on = crackling
            || self.tong_pulse.active()
            || self.food_pulse.active()
            || self.food_lp.abs() > 1e-9
            || self.tong_bank.ringing();
        self.board_quiet_frames += frames;
        for n in 0..frames {
            let a = (n as f64 + 1.0) * inv;
            let ks = k0 + (k1 - k0) * a;
            let bs = b0 + (b1 - b0) * a;
            let crackle = self.crackle();
            self.last_crackle = crackle;
            let mut knife_x = self.knife_pulse.tick() + crackle;
            if ks > 0.0 {
                self.scrape_lp_k += (self.rng.signed() - self.scrape_lp_k) * self.scrape_coef_k;
                knife_x += ks * self.scrape_lp_k;
            }
            let mut board_x = self.board_pulse.tick() + 0.2 * crackle;
            if bs > 0.0 {
                self.scrape_lp_b += (self.rng.signed() - self.scrape_lp_b) * self.scrape_coef_b;
                board_x += bs * self.scrape_lp_b;
                knife_x += 0.5 * bs * self.scrape_lp_b;
            }
            let food_x = self.food_pulse.tick();
            knife_x += food_x;
            // The food rests on the board: a hard hit on it reaches the under-board microphones too.
            board_x += 0.3 * food_x;
            // Food-borne vibration reaches the tongs through a lossy path.
            self.food_lp += (crackle + food_x - self.food_lp) * self.food_lp_coef;
            let tong_x = self.tong_pulse.tick() + self.tong_coupling * self.food_lp;
            let knife_y = if knife_on {
                self.knife_bank.tick(knife_x)
            } else {
                0.0
            };
            let tong_y = if tong_on {
                self.tong_bank.tick(tong_x)
            } else {
                0.0
            };
            self.ring[self.ring_pos] = board_x;
            let ego_k = self.ego_knife.tick(&mut self.rng);
            let ego_t = self.ego_tong.tick(&mut self.rng);
            let mc = self.mains_c * self.mains_rc - self.mains_s * self.mains_rs;
            let ms = self.mains_s * self.mains_rc + self.mains_c * self.mains_rs;
            self.mains_c = mc;
            self.mains_s = ms;
            // One draw gives the four 16-bit noise-floor values of this frame.
            let bits = self.rng.next_u64();
            for ch in 0..nch {
                let x = match self.sources[ch] {
                    // Acoustic emission reaches the handle's piezo directly as well as through the modes.
                    Source::Knife => knife_y + 0.05 * knife_x + self.last_crackle + ego_k,
                    Source::Tong => tong_y + self.tong_hum * ego_t,
                    Source::Board { index, .. } => {
                        let d = self.board_delay[index];
                        let pos = (self.ring_pos + RING - d) & (RING - 1);
                        let xin = self.ring[pos] * self.board_gain[index];
                        let b = if board_on {
                            self.board_banks[index].tick(xin)
                        } else {
                            0.0
                        };
                        b + 0.03 * knife_y + 0.08 * (ego_k + ego_t)
                    }
                };
                let r = ((bits >> ((ch & 3) * 16)) & 0xFFFF) as f64 * (2.0 / 65536.0) - 1.0;
                let s = self.fronts[ch].tick(x, r, ms);
                out.push(s);
            }
            self.ring_pos = (self.ring_pos + 1) & (RING - 1);
        }
        self.frames += frames as u64;
        self.knife_scrape.0 = k1;
        self.board_scrape.0 = b1;
        let n = (self.mains_c * self.mains_c + self.mains_s * self.mains_s).sqrt();
        self.mains_c /= n;
        self.mains_s /= n;
    }

    fn prepare(&mut self, input: &AcousticInput) {
        let fs = self.fs;
        let k = &input.knife;
        self.knife_bank.set_damping(if k.embedded || k.side {
            Some(self.knife_embedded_zeta)
        } else {
            None
        });
        let holding = input.tong.holding;
        self.tong_bank.set_damping(if holding {
            Some(self.tong_grip_zeta)
        } else {
            None
        });
        self.tong_coupling = if holding { 1.0 } else { 0.02 };
        // Gripping food damps the tongs' motor vibration, the more the lossier the food (the paper's
        // reason why the tong microphone tells foods apart best).
        self.tong_hum = if holding {
            (0.6 - input.food_loss).clamp(0.2, 0.6)
        } else {
            1.0
        };
        let m = KNIFE_IMPACT_MASS;
        // Board impact: T_c = π√(m/k), F_peak = v√(km).
        if k.board_impact > 1e-4 {
            let tc = PI * (m / self.board_k).sqrt();
            let f = k.board_impact * (self.board_k * m).sqrt();
            self.knife_pulse.start(tc, f * MODE_SCALE / fs * 1e3, fs);
            self.board_pulse.start(tc, f * MODE_SCALE / fs * 1e3, fs);
        }
        if input.tong.board_impact > 1e-4 {
            let tc = PI * (0.3 / self.board_k).sqrt();
            let f = input.tong.board_impact * (self.board_k * 0.3).sqrt();
            self.tong_pulse.start(tc, f * MODE_SCALE / fs * 1e3, fs);
            self.board_pulse.start(tc, f * MODE_SCALE / fs * 1e3, fs);
        }
        let eta = input.food_loss;
        if k.food_impact > 1e-4 && input.food_e_star > 0.0 {
            // Contact stiffness of an edge on the food, lowered by a lossy (spongy) skin.
            let kf = input.food_e_star * input.food_width.clamp(0.01, 0.06) * (1.0 - eta).powi(2);
            let tc = PI * (m / kf).sqrt();
            let f = k.food_impact * (kf * m).sqrt() * (1.0 - eta);
            self.food_pulse.start(tc, f * MODE_SCALE / fs * 1e3, fs);
        }
        if k.pop > 0.0 {
            // The skin pop: the stored indentation force drops within a millisecond or so.
            self.food_pulse
                .start(8e-4, k.pop * 0.1 * MODE_SCALE / fs * 1e3, fs);
        }
        // Scraping: level ∝ F^0.75 · v^0.75 · roughness.
        let skin = if k.food_slip > 1e-3 && k.food_normal > 0.0 && !k.embedded {
            input.food_roughness * k.food_normal.powf(0.75) * (k.food_slip / 0.02).powf(0.75)
        } else {
            0.0
        };
        let flank = if k.embedded && k.crack_speed > 1e-3 {
            0.08 * k.flank_friction.powf(0.75) * (k.crack_speed / 0.02).powf(0.75)
        } else {
            0.0
        };
        self.knife_scrape.1 = (skin + flank) * SCRAPE_SCALE / fs * 1e3;
        let board = if k.board_slip > 1e-3 && k.board_normal > 0.0 {
            self.board_roughness * k.board_normal.powf(0.75) * (k.board_slip / 0.02).powf(0.75)
        } else {
            0.0
        };
        // [est] The board's roughness noise is scaled down against the skin's so that a 10 N scrape
        // stays below clipping on the nearer under-board microphone.
        self.board_scrape.1 = 0.3 * board * SCRAPE_SCALE / fs * 1e3;
        let cutoff = |v: f64, l: f64| {
            let fc = (v / l).clamp(300.0, fs / 4.0);
            1.0 - (-2.0 * PI * fc / fs).exp()
        };
        self.scrape_coef_k = cutoff(k.food_slip.max(k.crack_speed), 2e-6);
        self.scrape_coef_b = cutoff(k.board_slip, 1e-6);
        // Fracture crackle: rate ∝ c·(dA/dt)/A_cell, amplitude ∝ √(R·A_cell)·√E.
        let a_cell = 4e-8;
        self.crackle_rate = input.food_crispness * 0.03 * k.crack_rate / a_cell;
        self.crackle_amp =
            CRACKLE_SCALE * (input.food_toughness * a_cell).sqrt() * input.food_e_star.sqrt() * 1e3
                / fs;
        let fc = 8000.0 * (0.1 / eta.max(0.02)).min(1.0);
        self.food_lp_coef = 1.0 - (-2.0 * PI * fc / fs).exp();
        // Under-board paths from the contact point.
        let [cx, cy] = k.contact_xy;
        for src in &self.sources {
            if let Source::Board { x, y, index } = *src {
                let r = ((x - cx).powi(2) + (y - cy).powi(2)).sqrt();
                self.board_delay[index] =
                    ((r / BOARD_WAVE_SPEED * fs).round() as usize).min(self.ring.len() - 1);
                self.board_gain[index] = (0.15 / r.max(0.05)).min(3.0);
            }
        }
        self.ego_knife.set_speed(input.knife_arm_speed, fs);
        self.ego_tong.set_speed(input.tong_arm_speed, fs);
    }

    /// Decaying filter states would end up subnormal, which costs a hundred cycles per operation:
    /// values far below the 16-bit output's resolution are set to zero once per period.
    fn flush_denormals(&mut self) {
        let tiny = |v: &mut f64| {
            if v.abs() < 1e-30 {
                *v = 0.0;
            }
        };
        tiny(&mut self.food_lp);
        tiny(&mut self.scrape_lp_k);
        tiny(&mut self.scrape_lp_b);
        for bank in std::iter::once(&mut self.knife_bank)
            .chain(std::iter::once(&mut self.tong_bank))
            .chain(self.board_banks.iter_mut())
        {
            bank.y1.iter_mut().chain(bank.y2.iter_mut()).for_each(tiny);
        }
        for r in &mut self.ring {
            tiny(r);
        }
    }

    #[inline]
    fn crackle(&mut self) -> f64 {
        if self.burst_left > 0 {
            self.burst_left -= 1;
            self.burst_amp = -self.burst_amp * 0.6;
            return self.burst_amp;
        }
        if self.crackle_rate <= 0.0 {
            return 0.0;
        }
        self.crackle_wait -= self.crackle_rate / self.fs;
        if self.crackle_wait > 0.0 {
            return 0.0;
        }
        self.crackle_wait = self.rng.exponential();
        // Power-law amplitudes p(A) ∝ A^-1.75 over two decades.
        let u = self.rng.uniform();
        let a = (1.0 - u * (1.0 - 0.01f64.powf(0.75)))
            .powf(-1.0 / 0.75)
            .min(100.0)
            * 0.01;
        self.burst_left = 1 + (self.rng.uniform() * 4.0) as usize;
        self.burst_amp =
            self.crackle_amp * a * 10.0 * if self.rng.uniform() < 0.5 { 1.0 } else { -1.0 };
        self.burst_amp
    }
}

fn front_end(m: &MicSetup, extra_db: f64, fs: f64) -> FrontEnd {
    FrontEnd {
        hp: Biquad::highpass(m.highpass_hz, fs),
        res: Biquad::bandpass(m.resonance_hz, 8.0, fs),
        gain: 10f64.powf((m.gain_db + extra_db) / 20.0),
        floor: 10f64.powf(m.noise_floor_dbfs / 20.0) * 3f64.sqrt(),
        hum: 10f64.powf((m.noise_floor_dbfs - 6.0) / 20.0),
    }
}
