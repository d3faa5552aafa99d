//! Contact-microphone synthesis (`reference/cutting-physics.md` §3): a source–filter model.
//!
//! Excitations computed from the physics of each control period (impact force pulses, scraping noise,
//! fracture crackle, skin pops) drive the modal responses of knife, tongs and board (two-pole
//! resonators, van den Doel & Pai); motor ego-noise is added on the arm-mounted microphones; each
//! channel then goes through a piezo front end (high-pass, disc resonance, noise floor, mains hum,
//! clipping, 16-bit quantisation). Soft impacts last many milliseconds, so their energy sits below the
//! high-pass and inside the motor hum, which is why they look like "in air"; board hits last a fraction
//! of a millisecond and ring the board modes, loud on the under-board microphones.
//!
//! Synthesis runs in blocks of up to [`BLOCK`] frames (a 1 kHz control period is 44 or 45 frames at
//! 44.1 kHz), in passes over the block: first the excitations, both arms' motor noise and every draw
//! from the noise stream, frame by frame in the order the model defines; then the modal banks; then
//! each channel's front end. Each pass is a short loop whose filter states stay in registers, and
//! filters of the same kind run in lockstep, a lane each (both arms' motor noise, four banks, four
//! channels), which compiles to SIMD on any x86-64 (SSE2) or AArch64 core. A lane computes exactly
//! the operations of a single filter in the same order, so the samples do not depend on the blocking
//! or the grouping.

use crate::cutting::{KNIFE_IMPACT_MASS, KnifeReport, TongReport};
use crate::food::Fracture;
use crate::rng::Noise;
use crate::setup::{EgoNoiseSetup, MicMount, MicSetup, Mode, SimSetup};
use std::f64::consts::PI;
use std::ops::{Add, Mul, Sub};
use wide::{f64x2, f64x4};

/// Output per N·ms of force impulse of one unit-gain mode [est, calibrated so that a 30 mm/s board hit
/// nearly fills the under-board channels].
const MODE_SCALE: f64 = 0.02;
/// Fracture crackle amplitude scale [est].
const CRACKLE_SCALE: f64 = 0.1;
/// Scraping excitation scale [est].
const SCRAPE_SCALE: f64 = 0.06;
/// Share of the knife's motor vibration that reaches the tongs through a firm contact and the food,
/// at the food's strongest resonance [est]: a passive path passes at most what drives it.
const KNIFE_TO_FOOD: f64 = 0.5;
/// Length of the under-board delay line: delays are shorter than it.
const RING: usize = 128;
/// The longest under-board delay (frames).
const MAX_DELAY: usize = RING - 1;
/// Bending-wave speed in the board, for the under-board delays (m/s) [est].
const BOARD_WAVE_SPEED: f64 = 500.0;
/// Most frames synthesised per pass (a longer control period is split into blocks).
pub const BLOCK: usize = 64;

/// Lanes computed in lockstep: `wide`'s portable SIMD vectors (SSE2 on x86-64, NEON on AArch64,
/// plain arrays elsewhere) with the operators of `f64`, lane by lane, so that each lane does exactly
/// the scalar arithmetic (no fused multiply-add, no reassociation).
macro_rules! lanes {
    ($name:ident, $simd:ty, $n:literal) => {
        #[derive(Debug, Clone, Copy, Default, PartialEq)]
        struct $name($simd);

        impl $name {
            #[inline(always)]
            fn new(v: [f64; $n]) -> $name {
                $name(<$simd>::new(v))
            }

            #[inline(always)]
            fn splat(v: f64) -> $name {
                $name(<$simd>::splat(v))
            }

            #[inline(always)]
            fn lanes(&self) -> &[f64; $n] {
                self.0.as_array()
            }

            #[inline(always)]
            #[allow(dead_code, reason = "not every lane width writes single lanes")]
            fn lanes_mut(&mut self) -> &mut [f64; $n] {
                self.0.as_mut_array()
            }
        }

        lanes!(@op $name, Add, add, +);
        lanes!(@op $name, Sub, sub, -);
        lanes!(@op $name, Mul, mul, *);
    };
    (@op $name:ident, $tr:ident, $f:ident, $op:tt) => {
        impl $tr for $name {
            type Output = $name;
            #[inline(always)]
            fn $f(self, o: $name) -> $name {
                $name(self.0 $op o.0)
            }
        }
        impl $tr<f64> for $name {
            type Output = $name;
            #[inline(always)]
            fn $f(self, o: f64) -> $name {
                self $op $name::splat(o)
            }
        }
        impl $tr<$name> for f64 {
            type Output = $name;
            #[inline(always)]
            fn $f(self, o: $name) -> $name {
                $name::splat(self) $op o
            }
        }
    };
}
lanes!(L2, f64x2, 2);
lanes!(L4, f64x4, 4);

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

/// A bank of two-pole resonators in fixed-size arrays; unused slots have zero coefficients. Its output
/// is the sum of the modes as a balanced tree over the eight slots (see [`bank_kernel`]).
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

    /// Whether the modes still ring above −140 dB (below that a period without excitation is skipped).
    fn ringing(&self) -> bool {
        self.y1
            .iter()
            .zip(&self.y2)
            .any(|(a, b)| a.abs() + b.abs() > 1e-7)
    }
}

/// Runs four banks over a block, one per lane: lane `l` of `y[n]` is bank `l`'s output for lane `l`
/// of `x[n]`. A bank that is not `on` keeps its state and gives zeros, as if it had been skipped.
fn bank_quad(banks: &mut [ModalBank; 4], on: [bool; 4], x: &[L4], y: &mut [L4]) {
    if on == [false; 4] {
        y.fill(L4::default());
        return;
    }
    // Only the slots some lane uses are computed: the others would add zeros.
    let used = banks
        .iter()
        .zip(on)
        .map(|(b, on)| if on { b.modes.len() } else { 0 })
        .max()
        .unwrap_or(0);
    let kernel = match used {
        0 => bank_kernel::<0>,
        1 => bank_kernel::<1>,
        2 => bank_kernel::<2>,
        3 => bank_kernel::<3>,
        4 => bank_kernel::<4>,
        5 => bank_kernel::<5>,
        6 => bank_kernel::<6>,
        7 => bank_kernel::<7>,
        _ => bank_kernel::<8>,
    };
    let kept: [_; 4] = std::array::from_fn(|l| (banks[l].y1, banks[l].y2));
    kernel(banks, x, y);
    for (l, (bank, (y1, y2))) in banks.iter_mut().zip(kept).enumerate() {
        if !on[l] {
            bank.y1 = y1;
            bank.y2 = y2;
            y.iter_mut().for_each(|y| y.lanes_mut()[l] = 0.0);
        }
    }
}

/// [`bank_quad`] with the first `M` slots computed.
fn bank_kernel<const M: usize>(banks: &mut [ModalBank; 4], x: &[L4], y: &mut [L4]) {
    let slot = |f: fn(&ModalBank) -> &[f64; MAX_MODES]| -> [L4; M] {
        std::array::from_fn(|m| L4::new(std::array::from_fn(|l| f(&banks[l])[m])))
    };
    let (a1, a2, b) = (slot(|b| &b.a1), slot(|b| &b.a2), slot(|b| &b.b));
    let (mut s1, mut s2) = (slot(|b| &b.y1), slot(|b| &b.y2));
    for (x, y) in x.iter().zip(y.iter_mut()) {
        // Slots beyond M are zero, exactly what a resonator with zero coefficients computes; the sum
        // is the same balanced tree over eight slots whatever M.
        let mut v = [L4::default(); MAX_MODES];
        for m in 0..M {
            v[m] = a1[m] * s1[m] + a2[m] * s2[m] + b[m] * *x;
        }
        s2 = s1;
        s1.copy_from_slice(&v[..M]);
        *y = ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
    }
    for (l, bank) in banks.iter_mut().enumerate() {
        for m in 0..M {
            bank.y1[m] = s1[m].lanes()[l];
            bank.y2[m] = s2[m].lanes()[l];
        }
    }
}

/// The piezo front end's second-order Butterworth high-pass, direct form I. Its numerator is
/// `b0·[1, −2, 1]`: `b1 = −(1 + c)/a0` is exactly `−2·b0` and `b2` is `b0` (halving is exact), so
/// `b2` is not stored.
#[derive(Debug, Clone, Copy, Default)]
struct HighPass {
    b0: f64,
    b1: f64,
    a1: f64,
    a2: f64,
    x1: f64,
    x2: f64,
    y1: f64,
    y2: f64,
}

impl HighPass {
    fn new(fc: f64, fs: f64) -> HighPass {
        let w = 2.0 * PI * fc / fs;
        let alpha = w.sin() / (2.0 * std::f64::consts::FRAC_1_SQRT_2);
        let c = w.cos();
        let a0 = 1.0 + alpha;
        HighPass {
            b0: (1.0 + c) / 2.0 / a0,
            b1: -(1.0 + c) / a0,
            a1: -2.0 * c / a0,
            a2: (1.0 - alpha) / a0,
            ..Default::default()
        }
    }
}

/// The disc resonance: a constant-peak band-pass, direct form I, fed by the high-pass. Its numerator
/// is `b0·[1, 0, −1]` (`b2 = −alpha/a0` is exactly `−b0`), and its input history is the high-pass's
/// output history, so neither is stored.
#[derive(Debug, Clone, Copy, Default)]
struct Resonance {
    b0: f64,
    a1: f64,
    a2: f64,
    y1: f64,
    y2: f64,
}

impl Resonance {
    fn new(fc: f64, q: f64, fs: f64) -> Resonance {
        let w = 2.0 * PI * fc / fs;
        let alpha = w.sin() / (2.0 * q);
        let c = w.cos();
        let a0 = 1.0 + alpha;
        Resonance {
            b0: alpha / a0,
            a1: -2.0 * c / a0,
            a2: (1.0 - alpha) / a0,
            ..Default::default()
        }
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
    /// The speed the rotation was last set for.
    speed: f64,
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
            speed: f64::NAN,
        }
    }

    fn set_speed(&mut self, speed: f64, fs: f64) {
        // The rotation and level are functions of the speed alone: an arm holding its speed keeps them.
        if speed != self.speed {
            self.speed = speed;
            let f0 = self.cfg.idle_hz + self.cfg.hz_per_rad_s * speed;
            let w = 2.0 * PI * f0.min(fs / 10.0) / fs;
            self.rot_c = w.cos();
            self.rot_s = w.sin();
            self.amp_target = (self.cfg.idle + self.cfg.per_speed * speed) * self.level;
        }
        // Keep the phasor on the unit circle.
        let n = (self.c * self.c + self.s * self.s).sqrt();
        self.c /= n;
        self.s /= n;
    }
}

/// Both arms' motor noise in lockstep: lane 0 the knife arm's, lane 1 the tong arm's.
#[derive(Debug, Clone, Copy)]
struct EgoPair {
    rot_c: L2,
    rot_s: L2,
    target: L2,
    c: L2,
    s: L2,
    amp: L2,
    lp: L2,
}

impl EgoPair {
    fn load(e: [&EgoNoise; 2]) -> EgoPair {
        let lanes = |f: fn(&EgoNoise) -> f64| L2::new(e.map(f));
        EgoPair {
            rot_c: lanes(|e| e.rot_c),
            rot_s: lanes(|e| e.rot_s),
            target: lanes(|e| e.amp_target),
            c: lanes(|e| e.c),
            s: lanes(|e| e.s),
            amp: lanes(|e| e.amp),
            lp: lanes(|e| e.lp),
        }
    }

    fn store(&self, e: [&mut EgoNoise; 2]) {
        for (l, e) in e.into_iter().enumerate() {
            e.c = self.c.lanes()[l];
            e.s = self.s.lanes()[l];
            e.amp = self.amp.lanes()[l];
            e.lp = self.lp.lanes()[l];
        }
    }

    /// One frame of both noises; `r` holds this frame's two uniform draws in [-1, 1).
    #[inline(always)]
    fn tick(&mut self, r: L2) -> L2 {
        let c = self.c * self.rot_c - self.s * self.rot_s;
        let s = self.s * self.rot_c + self.c * self.rot_s;
        self.c = c;
        self.s = s;
        self.amp = self.amp + (self.target - self.amp) * 0.002;
        let s2 = 2.0 * s * c;
        let s3 = s * (3.0 - 4.0 * s * s);
        let c2 = 1.0 - 2.0 * s * s;
        let s4 = 2.0 * s2 * c2;
        self.lp = self.lp + (r - self.lp) * 0.25;
        self.amp * (s + 0.6 * s2 + 0.35 * s3 + 0.25 * s4 + 0.5 * self.lp)
    }
}

#[derive(Debug, Clone, Default)]
struct FrontEnd {
    hp: HighPass,
    res: Resonance,
    gain: f64,
    floor: f64,
    hum: f64,
}

/// The filters of four channels' front ends over a block, in place (a lane per channel): the signal
/// at each piezo in, high-passed, through the disc resonance and amplified out. Each product and sum
/// is the general direct-form-I biquad's, in its order; what [`HighPass`] and [`Resonance`] leave out
/// (a zero term, a repeated coefficient, a duplicated history) is work saved. The two filters are
/// recursive, so a frame waits for the one before: four channels in one loop (two SSE2 pairs, or one
/// AVX vector) keep the core busy while it waits.
fn front_filters(fe: [&mut FrontEnd; 4], x: &mut [L4]) {
    let lanes = |f: fn(&FrontEnd) -> f64| L4::new(std::array::from_fn(|l| f(fe[l])));
    let (hb0, hb1, ha1, ha2) = (
        lanes(|f| f.hp.b0),
        lanes(|f| f.hp.b1),
        lanes(|f| f.hp.a1),
        lanes(|f| f.hp.a2),
    );
    let (rb0, ra1, ra2) = (
        lanes(|f| f.res.b0),
        lanes(|f| f.res.a1),
        lanes(|f| f.res.a2),
    );
    let gain = lanes(|f| f.gain);
    let (mut x1, mut x2) = (lanes(|f| f.hp.x1), lanes(|f| f.hp.x2));
    let (mut h1, mut h2) = (lanes(|f| f.hp.y1), lanes(|f| f.hp.y2));
    let (mut r1, mut r2) = (lanes(|f| f.res.y1), lanes(|f| f.res.y2));
    for x in x.iter_mut() {
        let h = hb0 * *x + hb1 * x1 + hb0 * x2 - ha1 * h1 - ha2 * h2;
        (x2, x1) = (x1, *x);
        // b0·h + 0·h1 − b0·h2: the zero term adds ±0, and adding −(b0·h2) is subtracting b0·h2.
        let r = rb0 * h - rb0 * h2 - ra1 * r1 - ra2 * r2;
        (h2, h1) = (h1, h);
        (r2, r1) = (r1, r);
        *x = (h + 0.5 * r) * gain;
    }
    for (l, f) in fe.into_iter().enumerate() {
        (f.hp.x1, f.hp.x2) = (x1.lanes()[l], x2.lanes()[l]);
        (f.hp.y1, f.hp.y2) = (h1.lanes()[l], h2.lanes()[l]);
        (f.res.y1, f.res.y2) = (r1.lanes()[l], r2.lanes()[l]);
    }
}

/// The converters of four channels over a block (a lane per channel): noise floor, mains hum,
/// clipping and 16-bit steps, values in [-1, 1]; `noise` holds the channels' noise-floor values of
/// each frame (uniform in [-1, 1)), `mains` the hum.
fn front_convert(fe: [&FrontEnd; 4], v: &[L4], noise: &[L4], mains: &[f64], out: &mut [[f32; 4]]) {
    let floor = L4::new(fe.map(|f| f.floor));
    let hum = L4::new(fe.map(|f| f.hum));
    let (lo, hi) = (f64x4::splat(-1.0), f64x4::splat(1.0));
    for (((v, noise), mains), out) in v.iter().zip(noise).zip(mains).zip(out.iter_mut()) {
        let y = *v + floor * *noise + hum * *mains;
        // `fast_clamp` is `f64::clamp` here, NaN passing through included.
        let y = L4(y.0.fast_clamp(lo, hi)) * 32767.0;
        // 16-bit converter: round to the nearest step (adding and removing 1.5·2^52 rounds in the FPU
        // without a libm call).
        const MAGIC: f64 = 6_755_399_441_055_744.0;
        let q = ((y + MAGIC) - MAGIC) * (1.0 / 32767.0);
        *out = q.lanes().map(|v| v as f32);
    }
}

/// The four 16-bit noise-floor values of one frame, uniform in [-1, 1), from one 64-bit draw: field
/// `l` is channel `l`'s (mod 4).
#[inline]
fn noise_floor(bits: u64) -> L4 {
    // A 16-bit field k placed in the mantissa of 1.0 gives 1 + k/65536: twice that less 3 is exactly
    // k·2/65536 − 1, without an integer conversion.
    let one_plus = |k: u64| f64::from_bits(0x3FF0_0000_0000_0000 | ((k & 0xFFFF) << 36));
    L4::new(std::array::from_fn(|l| one_plus(bits >> (16 * l)))) * 2.0 - 3.0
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
    /// Effective modulus (Pa) of the food's surface, skin or rind, which an impact meets; 0
    /// without food.
    pub food_e_star: f64,
    /// Effective modulus (Pa) of the flesh the open crack runs through (the cutting model's, once
    /// the skin has opened), for the crackle.
    pub crack_e_star: f64,
    /// Toughness (J/m²) of what the crack runs through: the rind while it is shallower than the
    /// skin, the flesh below.
    pub crack_toughness: f64,
    /// Food crispness.
    pub food_crispness: f64,
    /// Food loss factor.
    pub food_loss: f64,
    /// Food skin roughness.
    pub food_roughness: f64,
    /// Food section width under the knife (m).
    pub food_width: f64,
}

/// What the food brings to the sound for a whole episode.
#[derive(Debug, Clone, PartialEq)]
pub struct FoodAcoustics {
    /// The food's own body modes, excited by hits, fracture, scraping and the knife's vibration,
    /// heard through the tongs that hold it and the board under it.
    pub modes: Vec<Mode>,
    /// How it breaks, which shapes each fracture burst.
    pub fracture: Fracture,
    /// Bar wave speed √(E/ρ) of the flesh (m/s): stiffer cell walls ring higher when they snap.
    pub bar_speed: f64,
    /// Correlation length of the skin's surface profile (m): the scraping noise is low-passed at
    /// slip speed over it.
    pub texture: f64,
}

/// Kitchen background noise of one episode: a steady rumble and transients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BackgroundNoise {
    /// RMS of the rumble (full scale at a unit-gain microphone).
    pub level: f64,
    /// Mean transients per second.
    pub events_per_s: f64,
    /// Peak of a transient (full scale), drawn log-uniformly in this range.
    pub event_peak: [f64; 2],
}

/// How the bursts of one fracture class sound (`reference/cutting-physics.md` §3.3): each burst is a
/// decaying oscillation; bursts may come in clusters.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BurstShape {
    /// Per-frame rotation of the burst's phasor, its decay included: a burst rings down with its
    /// time constant.
    rot: (f64, f64),
    /// Bursts that follow one in a cluster: at least `.0`, plus up to `.1` more (none when both 0).
    cluster: (usize, usize),
    /// Mean frames between the bursts of a cluster.
    cluster_gap: f64,
    /// Amplitude of a burst against a crisp click's.
    gain: f64,
}

impl BurstShape {
    /// The shape of `fracture` for a flesh of bar speed `c` (m/s), at `fs`.
    fn new(fracture: Fracture, c: f64, fs: f64) -> BurstShape {
        // [est] Snapping cell walls ring at a frequency that rises with the wall's stiffness: crisp
        // tissue a few kHz (contact AE, Zdunek), fibres a kHz or so, soft tissue a few hundred Hz.
        let stiff = (c / 20.0).sqrt();
        let rot = |hz: f64, tau: f64| {
            let w = 2.0 * PI * hz.min(0.45 * fs) / fs;
            let r = (-1.0 / (tau * fs)).exp();
            (r * w.cos(), r * w.sin())
        };
        // A burst is emitted as its first difference, which scales its ringing frequency by
        // 2·sin(ω/2): divided out, so that each class keeps its level at its own frequency.
        let level = |(c, s): (f64, f64)| 1.0 / (2.0 * (0.5 * s.atan2(c)).sin()).max(1e-3);
        // Contact AE bursts last 20–200 µs.
        let crisp = rot((2000.0 * stiff).clamp(2000.0, 12_000.0), 1e-4);
        match fracture {
            Fracture::Crisp => BurstShape {
                rot: crisp,
                cluster: (0, 0),
                cluster_gap: 1.0,
                gain: level(crisp),
            },
            Fracture::Layered => BurstShape {
                rot: crisp,
                // 3–10 bursts within 5–20 ms as each layer gives.
                cluster: (2, 7),
                cluster_gap: 2e-3 * fs,
                gain: level(crisp),
            },
            Fracture::Fibrous => {
                let r = rot((600.0 * stiff).clamp(500.0, 4000.0), 6e-4);
                BurstShape {
                    rot: r,
                    // A string gives in a run of a few snaps.
                    cluster: (1, 4),
                    cluster_gap: 3e-3 * fs,
                    gain: 0.1 * level(r),
                }
            }
            Fracture::Soft => {
                let r = rot((150.0 * stiff).clamp(60.0, 800.0), 2e-3);
                BurstShape {
                    rot: r,
                    cluster: (0, 0),
                    cluster_gap: 1.0,
                    gain: 0.005 * level(r),
                }
            }
        }
    }
}

/// Fracture crackle: decaying bursts at a rate set by the crack's growth, shaped by the fracture
/// class.
#[derive(Debug, Clone, Copy)]
struct Crackle {
    rate: f64,
    /// `rate / fs`, the expected bursts per frame.
    step: f64,
    amp: f64,
    wait: f64,
    shape: BurstShape,
    /// The ringing bursts' phasor.
    re: f64,
    im: f64,
    /// Bursts still to come in the running cluster.
    cluster_left: usize,
    /// The phasor's last output: a burst is emitted as its first difference, so that it carries no
    /// DC (a snapping cell wall moves and comes back).
    last: f64,
}

impl Crackle {
    fn new(shape: BurstShape) -> Crackle {
        Crackle {
            rate: 0.0,
            step: 0.0,
            amp: 0.0,
            wait: 1.0,
            shape,
            re: 0.0,
            im: 0.0,
            cluster_left: 0,
            last: 0.0,
        }
    }

    fn active(&self) -> bool {
        self.rate > 0.0
            || self.cluster_left > 0
            || self.re != 0.0
            || self.im != 0.0
            || self.last != 0.0
    }

    #[inline]
    fn tick(&mut self, rng: &mut Noise) -> f64 {
        let v = self.phasor(rng);
        let d = v - self.last;
        self.last = v;
        d
    }

    /// The bursts' phasor, one frame on: what rings decays, and a new burst adds to it in sine
    /// phase, so that no burst starts or ends with a step.
    #[inline]
    fn phasor(&mut self, rng: &mut Noise) -> f64 {
        if self.re != 0.0 || self.im != 0.0 {
            let (c, s) = self.shape.rot;
            (self.re, self.im) = (self.re * c - self.im * s, self.re * s + self.im * c);
        }
        if self.rate <= 0.0 && self.cluster_left == 0 {
            return self.re;
        }
        self.wait -= if self.cluster_left > 0 {
            1.0 / self.shape.cluster_gap
        } else {
            self.step
        };
        if self.wait > 0.0 {
            return self.re;
        }
        self.wait = rng.exponential();
        // Power-law amplitudes p(A) ∝ A^-1.75 over two decades.
        let u = rng.uniform();
        let a = (1.0 - u * (1.0 - 0.01f64.powf(0.75)))
            .powf(-1.0 / 0.75)
            .min(100.0)
            * 0.01;
        let sign = if rng.uniform() < 0.5 { 1.0 } else { -1.0 };
        self.im += self.amp * a * 10.0 * self.shape.gain * sign;
        let (c0, c1) = self.shape.cluster;
        if self.cluster_left > 0 {
            self.cluster_left -= 1;
        } else if c0 + c1 > 0 {
            self.cluster_left = c0 + (rng.uniform() * (c1 + 1) as f64) as usize;
        }
        self.re
    }
}

/// Kitchen background: a low-passed rumble and transients that ring a random frequency, from a
/// noise stream of its own (the kitchen does not shift the other sounds' draws).
#[derive(Debug, Clone)]
struct Background {
    noise: BackgroundNoise,
    rng: Noise,
    /// The rumble's low-pass state and coefficient.
    lp: f64,
    lp_coef: f64,
    /// `events_per_s / fs`.
    step: f64,
    fs: f64,
    wait: f64,
    /// The running transient's phasor and rotation.
    re: f64,
    im: f64,
    rot: (f64, f64),
}

impl Background {
    fn new(noise: BackgroundNoise, rng: Noise, fs: f64) -> Background {
        Background {
            noise,
            rng,
            lp: 0.0,
            // [est] A kitchen's rumble sits below a few hundred Hz.
            lp_coef: 1.0 - (-2.0 * PI * 300.0 / fs).exp(),
            step: noise.events_per_s / fs,
            fs,
            wait: 1.0,
            re: 0.0,
            im: 0.0,
            rot: (0.0, 0.0),
        }
    }

    #[inline]
    fn tick(&mut self) -> f64 {
        let fs = self.fs;
        let rng = &mut self.rng;
        // A one-pole low-pass y += a·(x − y) of white noise keeps a/(2 − a) of its power; the draw
        // is uniform in [-1, 1) (power 1/3).
        self.lp += (rng.signed() - self.lp) * self.lp_coef;
        if self.step > 0.0 {
            self.wait -= self.step;
            if self.wait <= 0.0 {
                self.wait = rng.exponential();
                let [lo, hi] = self.noise.event_peak;
                let peak = lo * (hi / lo.max(1e-12)).powf(rng.uniform());
                // [est] Something set down or dropped: a ring between 200 Hz and 5 kHz (below the
                // Nyquist frequency) that dies in 10–80 ms.
                let hz = (200.0 * 25f64.powf(rng.uniform())).min(0.45 * fs);
                let tau = 0.01 + 0.07 * rng.uniform();
                let w = 2.0 * PI * hz / fs;
                let r = (-1.0 / (tau * fs)).exp();
                // A new ring takes over the phasor's rotation and adds to what still rings, in sine
                // phase: no step.
                self.rot = (r * w.cos(), r * w.sin());
                self.im += peak;
            }
        }
        let (c, s) = self.rot;
        (self.re, self.im) = (self.re * c - self.im * s, self.re * s + self.im * c);
        let a = self.lp_coef;
        self.noise.level * self.lp * (3.0 * (2.0 - a) / a).sqrt() + self.re
    }
}

/// One block's intermediate signals, allocated once per engine.
#[derive(Debug, Clone)]
struct Scratch {
    knife_x: [f64; BLOCK],
    crackle: [f64; BLOCK],
    /// The kitchen's background of each frame; zeros throughout for a setup without one.
    background: [f64; BLOCK],
    /// The two motor noises of each frame (knife arm, tong arm).
    ego: [L2; BLOCK],
    /// The four noise-floor values and the mains hum of each frame.
    noise: [L4; BLOCK],
    mains: [f64; BLOCK],
    /// The board's excitation: the [`MAX_DELAY`] frames before this block, then this block's.
    board_x: [f64; MAX_DELAY + BLOCK],
    /// The food bank's input of each frame.
    food_in: [f64; BLOCK],
    /// Each bank's input and output: bank `k` is lane `k % 4` of entry `k / 4`.
    bank_x: Vec<[L4; BLOCK]>,
    bank_y: Vec<[L4; BLOCK]>,
    /// Each channel's signal through its front-end filters: channel `c` is lane `c % 2` of entry
    /// `c / 2`.
    chan_x: Vec<[L4; BLOCK]>,
    /// Each channel's samples, in lanes like `chan_x`.
    chan_out: Vec<[[f32; 4]; BLOCK]>,
}

/// Index of the knife's bank in [`AudioEngine::banks`]; the tongs' is next, then the under-board ones.
const KNIFE_BANK: usize = 0;
/// Index of the tongs' bank.
const TONG_BANK: usize = 1;
/// Index of the first under-board bank; the food's bank follows the under-board ones.
const BOARD_BANK: usize = 2;

/// The sources of one control period and the states that run through it frame by frame: force
/// pulses, crackle, scraping noise, the food-borne path to the tongs, both arms' motor noise and the
/// mains hum.
#[derive(Debug, Clone)]
struct Excitation {
    knife_pulse: Pulse,
    board_pulse: Pulse,
    food_pulse: Pulse,
    tong_pulse: Pulse,
    crackle: Crackle,
    /// Scraping level on the knife and on the board: (at the period's start, at its end).
    knife_scrape: (f64, f64),
    board_scrape: (f64, f64),
    scrape_lp_k: f64,
    scrape_lp_b: f64,
    scrape_coef_k: f64,
    scrape_coef_b: f64,
    food_lp: f64,
    food_lp_coef: f64,
    tong_coupling: f64,
    /// How much of the knife's motor vibration passes into the food through the edge's contact:
    /// (at the period's start, at its end).
    knife_to_food: (f64, f64),
    background: Option<Background>,
    ego_knife: EgoNoise,
    ego_tong: EgoNoise,
    mains_c: f64,
    mains_s: f64,
    mains_rc: f64,
    mains_rs: f64,
}

impl Excitation {
    /// Runs the frames from `first` (of `1 / inv` in this period) to `first + len`, drawing from `rng`
    /// in the model's order, into `sc`: the knife's and tongs' bank inputs (lanes 0 and 1 of
    /// `tool_x`), the knife's direct signal and crackle, the board's excitation, motor noises, noise
    /// floors and hum.
    fn run(&mut self, rng: &mut Noise, first: usize, inv: f64, len: usize, sc: &mut Scratch) {
        let (k0, k1) = self.knife_scrape;
        let (b0, b1) = self.board_scrape;
        let (f0, f1) = self.knife_to_food;
        let Some(tool_x) = sc.bank_x.first_mut() else {
            return;
        };
        // The states in locals for the loop (so that they live in registers), written back after.
        let (mut knife_pulse, mut board_pulse) = (self.knife_pulse, self.board_pulse);
        let (mut food_pulse, mut tong_pulse) = (self.food_pulse, self.tong_pulse);
        let mut crackle_state = self.crackle;
        let (mut lp_k, mut lp_b, mut food_lp) = (self.scrape_lp_k, self.scrape_lp_b, self.food_lp);
        let (coef_k, coef_b, food_coef) =
            (self.scrape_coef_k, self.scrape_coef_b, self.food_lp_coef);
        let tong_coupling = self.tong_coupling;
        let (mut mains_c, mut mains_s) = (self.mains_c, self.mains_s);
        let (mains_rc, mains_rs) = (self.mains_rc, self.mains_rs);
        let mut ego = EgoPair::load([&self.ego_knife, &self.ego_tong]);
        let mut background = self.background.take();
        let mut r = rng.clone();
        #[allow(
            clippy::needless_range_loop,
            reason = "the frame's signals go to seven arrays indexed together, in lockstep"
        )]
        for i in 0..len.min(BLOCK) {
            let a = ((first + i) as f64 + 1.0) * inv;
            let ks = k0 + (k1 - k0) * a;
            let bs = b0 + (b1 - b0) * a;
            let crackle = crackle_state.tick(&mut r);
            let mut knife_x = knife_pulse.tick() + crackle;
            if ks > 0.0 {
                lp_k += (r.signed() - lp_k) * coef_k;
                knife_x += ks * lp_k;
            }
            let mut board_x = board_pulse.tick() + 0.2 * crackle;
            if bs > 0.0 {
                lp_b += (r.signed() - lp_b) * coef_b;
                board_x += bs * lp_b;
                knife_x += 0.5 * bs * lp_b;
            }
            let food_x = food_pulse.tick();
            knife_x += food_x;
            // The food's body rings under whatever excites it: the hit, its own fracture and the
            // skin being scraped (the knife's motor vibration is added below, once drawn).
            sc.food_in[i] = food_x + crackle + if ks > 0.0 { ks * lp_k } else { 0.0 };
            // The food rests on the board: a hard hit on it reaches the under-board microphones too.
            board_x += 0.3 * food_x;
            // Food-borne vibration reaches the tongs through a lossy path.
            food_lp += (crackle + food_x - food_lp) * food_coef;
            let tong_x = tong_pulse.tick() + tong_coupling * food_lp;
            let tool = tool_x[i].lanes_mut();
            tool[KNIFE_BANK] = knife_x;
            tool[TONG_BANK] = tong_x;
            sc.knife_x[i] = knife_x;
            sc.crackle[i] = crackle;
            sc.board_x[MAX_DELAY + i] = board_x;
            // The knife arm's motor-noise draw comes first, then the tong arm's.
            let r_knife = r.signed();
            sc.ego[i] = ego.tick(L2::new([r_knife, r.signed()]));
            // The knife arm's vibration reaches the food through the edge wherever they touch: what
            // the tongs then hear is that vibration through the food's body modes.
            let kf = f0 + (f1 - f0) * a;
            if kf > 0.0 {
                sc.food_in[i] += kf * sc.ego[i].lanes()[0];
            }
            let mc = mains_c * mains_rc - mains_s * mains_rs;
            let ms = mains_s * mains_rc + mains_c * mains_rs;
            (mains_c, mains_s) = (mc, ms);
            sc.mains[i] = ms;
            // One draw gives the four noise-floor values of this frame.
            sc.noise[i] = noise_floor(r.next_u64());
            if let Some(bg) = background.as_mut() {
                sc.background[i] = bg.tick();
            }
        }
        *rng = r;
        (self.knife_pulse, self.board_pulse) = (knife_pulse, board_pulse);
        (self.food_pulse, self.tong_pulse) = (food_pulse, tong_pulse);
        self.crackle = crackle_state;
        (self.scrape_lp_k, self.scrape_lp_b, self.food_lp) = (lp_k, lp_b, food_lp);
        (self.mains_c, self.mains_s) = (mains_c, mains_s);
        self.background = background;
        ego.store([&mut self.ego_knife, &mut self.ego_tong]);
    }
}

/// The four (or however many) contact microphones.
#[derive(Debug, Clone)]
pub struct AudioEngine {
    fs: f64,
    sources: Vec<Source>,
    /// One front end per channel, then silent ones up to a multiple of four (lanes).
    fronts: Vec<FrontEnd>,
    /// Knife, tongs, one bank per under-board microphone, the food's, then empty ones up to a
    /// multiple of four.
    banks: Vec<ModalBank>,
    /// Index of the food's bank in `banks`.
    food_bank: usize,
    /// Correlation length of the food's skin (m), for its scraping noise.
    food_texture: f64,
    /// The drive that gives the food bank a steady-state gain of one at its strongest mode: a
    /// resonator with unit impulse response rings 1/(2ζω) times louder under a steady tone at its
    /// frequency than the tone (ω in radians per frame).
    food_steady_gain: f64,
    knife_embedded_zeta: f64,
    tong_grip_zeta: f64,
    board_k: f64,
    board_roughness: f64,
    board_quiet_frames: usize,
    board_delay: Vec<usize>,
    board_gain: Vec<f64>,
    exc: Excitation,
    /// The loss factor `exc.food_lp_coef` was computed for.
    food_lp_eta: f64,
    tong_hum: f64,
    rng: Noise,
    scratch: Box<Scratch>,
    /// Frames produced so far (per channel).
    pub frames: u64,
    frame_acc: f64,
}

impl AudioEngine {
    /// The engine of `setup`'s microphones; `gains_db` are this episode's per-channel gain offsets,
    /// `food` what the episode's food brings to the sound (none on an empty board), `background`
    /// the kitchen's noise with its own noise stream.
    pub fn new(
        setup: &SimSetup,
        gains_db: &[f64],
        ego_levels: [f64; 2],
        food: Option<&FoodAcoustics>,
        background: Option<(BackgroundNoise, Noise)>,
        rng: Noise,
    ) -> AudioEngine {
        let fs = setup.audio_rate;
        let mut sources = Vec::new();
        let mut fronts = Vec::new();
        let mut banks = vec![
            ModalBank::new(&setup.knife.modes, fs),
            ModalBank::new(&setup.tongs.modes, fs),
        ];
        for (i, m) in setup.mics.iter().enumerate() {
            let src = match m.mount {
                MicMount::KnifeHandle => Source::Knife,
                MicMount::Tong => Source::Tong,
                MicMount::UnderBoard([x, y]) => {
                    let index = banks.len() - BOARD_BANK;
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
                    banks.push(ModalBank::new(&modes, fs));
                    Source::Board { x, y, index }
                }
            };
            sources.push(src);
            fronts.push(front_end(m, gains_db.get(i).copied().unwrap_or(0.0), fs));
        }
        let n_board = banks.len() - BOARD_BANK;
        let food_bank = banks.len();
        // A small, stiff food's modes can lie above what a low audio rate carries.
        let food_modes: Vec<Mode> = food.map_or(Vec::new(), |f| {
            f.modes
                .iter()
                .map(|m| Mode {
                    hz: m.hz.min(0.45 * fs),
                    ..*m
                })
                .collect()
        });
        banks.push(ModalBank::new(&food_modes, fs));
        banks.resize(banks.len().next_multiple_of(4), ModalBank::new(&[], fs));
        fronts.resize(fronts.len().next_multiple_of(4), FrontEnd::default());
        let w_mains = 2.0 * PI * 60.0 / fs;
        let scratch = Box::new(Scratch {
            knife_x: [0.0; BLOCK],
            crackle: [0.0; BLOCK],
            background: [0.0; BLOCK],
            food_in: [0.0; BLOCK],
            ego: [L2::default(); BLOCK],
            noise: [L4::default(); BLOCK],
            mains: [0.0; BLOCK],
            board_x: [0.0; MAX_DELAY + BLOCK],
            bank_x: vec![[L4::default(); BLOCK]; banks.len() / 4],
            bank_y: vec![[L4::default(); BLOCK]; banks.len() / 4],
            chan_x: vec![[L4::default(); BLOCK]; fronts.len() / 4],
            chan_out: vec![[[0.0; 4]; BLOCK]; fronts.len() / 4],
        });
        AudioEngine {
            fs,
            sources,
            fronts,
            banks,
            knife_embedded_zeta: setup.knife.embedded_damping,
            tong_grip_zeta: setup.tongs.gripping_damping,
            board_k: setup.board.stiffness,
            board_roughness: setup.board.roughness,
            board_quiet_frames: 0,
            food_bank,
            food_texture: food.map_or(5e-6, |f| f.texture),
            food_steady_gain: food.map_or(0.0, |_| {
                let peak = food_modes
                    .iter()
                    .map(|m| m.gain / (2.0 * m.zeta * 2.0 * PI * m.hz / fs))
                    .fold(0.0, f64::max);
                if peak > 0.0 { 1.0 / peak } else { 0.0 }
            }),
            board_delay: vec![0; n_board],
            board_gain: vec![1.0; n_board],
            exc: Excitation {
                knife_pulse: Pulse::default(),
                board_pulse: Pulse::default(),
                food_pulse: Pulse::default(),
                tong_pulse: Pulse::default(),
                crackle: Crackle::new(BurstShape::new(
                    food.map_or(Fracture::Crisp, |f| f.fracture),
                    food.map_or(50.0, |f| f.bar_speed),
                    fs,
                )),
                knife_scrape: (0.0, 0.0),
                board_scrape: (0.0, 0.0),
                scrape_lp_k: 0.0,
                scrape_lp_b: 0.0,
                scrape_coef_k: 0.5,
                scrape_coef_b: 0.5,
                food_lp: 0.0,
                food_lp_coef: 0.5,
                tong_coupling: 0.05,
                knife_to_food: (0.0, 0.0),
                background: background.map(|(b, rng)| Background::new(b, rng, fs)),
                ego_knife: EgoNoise::new(&setup.ego_noise, ego_levels[0]),
                ego_tong: EgoNoise::new(&setup.ego_noise, ego_levels[1]),
                mains_c: 1.0,
                mains_s: 0.0,
                mains_rc: w_mains.cos(),
                mains_rs: w_mains.sin(),
            },
            food_lp_eta: f64::NAN,
            tong_hum: 1.0,
            rng,
            scratch,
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
        let (k0, k1) = self.exc.knife_scrape;
        let (b0, b1) = self.exc.board_scrape;
        // Banks with nothing to ring are skipped (most of the time in air): same output, less work.
        let crackling = self.exc.crackle.active();
        let pulses = self.exc.knife_pulse.active() || self.exc.food_pulse.active();
        let knife_on = crackling
            || pulses
            || k0 > 0.0
            || k1 > 0.0
            || b0 > 0.0
            || b1 > 0.0
            || self.banks[KNIFE_BANK].ringing();
        let board_in = crackling
            || self.exc.board_pulse.active()
            || self.exc.food_pulse.active()
            || b0 > 0.0
            || b1 > 0.0;
        if board_in {
            self.board_quiet_frames = 0;
        }
        let boards = BOARD_BANK..BOARD_BANK + self.board_delay.len();
        let board_on =
            self.board_quiet_frames < 2 * RING || self.banks[boards].iter().any(ModalBank::ringing);
        let tong_on = crackling
            || self.exc.tong_pulse.active()
            || self.exc.food_pulse.active()
            || self.exc.food_lp.abs() > 1e-9
            || self.banks[TONG_BANK].ringing();
        let (f0, f1) = self.exc.knife_to_food;
        let food_on = crackling
            || self.exc.food_pulse.active()
            || k0 > 0.0
            || k1 > 0.0
            || f0 > 0.0
            || f1 > 0.0
            || self.banks[self.food_bank].ringing();
        self.board_quiet_frames += frames;
        let start = out.len();
        out.resize(start + frames * nch, 0.0);
        let inv = 1.0 / frames.max(1) as f64;
        for (b, block) in out[start..].chunks_mut(BLOCK * nch.max(1)).enumerate() {
            self.render_block(
                b * BLOCK,
                inv,
                [knife_on, tong_on, board_on, food_on],
                block,
            );
        }
        self.frames += frames as u64;
        self.exc.knife_scrape.0 = k1;
        self.exc.board_scrape.0 = b1;
        self.exc.knife_to_food.0 = f1;
        let n = (self.exc.mains_c * self.exc.mains_c + self.exc.mains_s * self.exc.mains_s).sqrt();
        self.exc.mains_c /= n;
        self.exc.mains_s /= n;
    }

    /// Synthesises the frames from `first` (of this period) into `out`, interleaved; `on` says which
    /// banks ring this period (knife, tongs, board, food).
    fn render_block(&mut self, first: usize, inv: f64, on: [bool; 4], out: &mut [f32]) {
        let nch = self.sources.len();
        let len = out.len().checked_div(nch).unwrap_or(0).min(BLOCK);
        let sc = &mut *self.scratch;
        // Excitations, motor noise and every noise draw, frame by frame.
        self.exc.run(&mut self.rng, first, inv, len, sc);
        // Under-board inputs: the board's excitation delayed by the bending wave's travel.
        for (b, (&d, &g)) in self.board_delay.iter().zip(&self.board_gain).enumerate() {
            let k = BOARD_BANK + b;
            let from = MAX_DELAY - d.min(MAX_DELAY);
            for (x, h) in sc.bank_x[k / 4][..len]
                .iter_mut()
                .zip(&sc.board_x[from..from + len])
            {
                x.lanes_mut()[k % 4] = *h * g;
            }
        }
        let fb = self.food_bank;
        for (x, f) in sc.bank_x[fb / 4][..len].iter_mut().zip(&sc.food_in) {
            x.lanes_mut()[fb % 4] = *f;
        }
        // The banks, four at a time.
        let [knife_on, tong_on, board_on, food_on] = on;
        let is_on = |k: usize| match k {
            KNIFE_BANK => knife_on,
            TONG_BANK => tong_on,
            _ if k == fb => food_on,
            _ => board_on && k < fb,
        };
        for (q, ((banks, x), y)) in self
            .banks
            .chunks_exact_mut(4)
            .zip(&sc.bank_x)
            .zip(sc.bank_y.iter_mut())
            .enumerate()
        {
            let Ok(banks) = <&mut [ModalBank; 4]>::try_from(banks) else {
                continue;
            };
            let on = std::array::from_fn(|l| is_on(4 * q + l));
            bank_quad(banks, on, &x[..len], &mut y[..len]);
        }
        // Each channel's signal at its piezo.
        let bank_y = |k: usize| {
            sc.bank_y[k / 4][..len]
                .iter()
                .map(move |y| y.lanes()[k % 4])
        };
        // [est] The food's vibration reaches the tongs that squeeze it fully and the board it rests
        // on a little; the background is air- and table-borne, strongest under the board.
        let food_to_tong = self.exc.tong_coupling;
        for (ch, src) in self.sources.iter().enumerate() {
            let x = sc.chan_x[ch / 4][..len]
                .iter_mut()
                .map(|x| &mut x.lanes_mut()[ch % 4]);
            match *src {
                // Acoustic emission reaches the handle's piezo directly as well as through the modes.
                Source::Knife => {
                    for ((((x, ky), kx), c), e) in x
                        .zip(bank_y(KNIFE_BANK))
                        .zip(&sc.knife_x)
                        .zip(&sc.crackle)
                        .zip(&sc.ego)
                    {
                        *x = ky + 0.05 * kx + c + e.lanes()[0];
                    }
                    // The background, air-borne to the handle. (The food's body is not added here:
                    // the handle hears the food through the crackle and the pulses above, and the
                    // body's modes, which the knife's own vibration drives, would hear it twice.)
                    for (x, g) in sc.chan_x[ch / 4][..len].iter_mut().zip(&sc.background) {
                        x.lanes_mut()[ch % 4] += 0.3 * g;
                    }
                }
                Source::Tong => {
                    for ((((x, ty), e), fy), g) in x
                        .zip(bank_y(TONG_BANK))
                        .zip(&sc.ego)
                        .zip(bank_y(fb))
                        .zip(&sc.background)
                    {
                        *x = ty + self.tong_hum * e.lanes()[1] + food_to_tong * fy + 0.3 * g;
                    }
                }
                Source::Board { index, .. } => {
                    for (((((x, b), ky), e), fy), g) in x
                        .zip(bank_y(BOARD_BANK + index))
                        .zip(bank_y(KNIFE_BANK))
                        .zip(&sc.ego)
                        .zip(bank_y(fb))
                        .zip(&sc.background)
                    {
                        let [ek, et] = *e.lanes();
                        *x = b + 0.03 * ky + 0.08 * (ek + et) + 0.05 * fy + g;
                    }
                }
            }
        }
        // The front ends, four channels at a time.
        for ((fronts, x), y) in self
            .fronts
            .chunks_exact_mut(4)
            .zip(sc.chan_x.iter_mut())
            .zip(sc.chan_out.iter_mut())
        {
            let [f0, f1, f2, f3] = fronts else {
                continue;
            };
            front_filters([&mut *f0, &mut *f1, &mut *f2, &mut *f3], &mut x[..len]);
            front_convert(
                [f0, f1, f2, f3],
                &x[..len],
                &sc.noise[..len],
                &sc.mains[..len],
                &mut y[..len],
            );
        }
        for (i, frame) in out.chunks_exact_mut(nch).enumerate() {
            for (lanes, y) in frame.chunks_mut(4).zip(&sc.chan_out) {
                match <&mut [f32; 4]>::try_from(&mut *lanes) {
                    Ok(four) => *four = y[i],
                    Err(_) => lanes.copy_from_slice(&y[i][..lanes.len()]),
                }
            }
        }
        sc.board_x.copy_within(len..len + MAX_DELAY, 0);
    }

    fn prepare(&mut self, input: &AcousticInput) {
        let fs = self.fs;
        let k = &input.knife;
        self.banks[KNIFE_BANK].set_damping(if k.embedded || k.side {
            Some(self.knife_embedded_zeta)
        } else {
            None
        });
        let holding = input.tong.holding;
        self.banks[TONG_BANK].set_damping(if holding {
            Some(self.tong_grip_zeta)
        } else {
            None
        });
        self.exc.tong_coupling = if holding { 1.0 } else { 0.02 };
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
            self.exc
                .knife_pulse
                .start(tc, f * MODE_SCALE / fs * 1e3, fs);
            self.exc
                .board_pulse
                .start(tc, f * MODE_SCALE / fs * 1e3, fs);
        }
        if input.tong.board_impact > 1e-4 {
            let tc = PI * (0.3 / self.board_k).sqrt();
            let f = input.tong.board_impact * (self.board_k * 0.3).sqrt();
            self.exc.tong_pulse.start(tc, f * MODE_SCALE / fs * 1e3, fs);
            self.exc
                .board_pulse
                .start(tc, f * MODE_SCALE / fs * 1e3, fs);
        }
        let eta = input.food_loss;
        if k.food_impact > 1e-4 && input.food_e_star > 0.0 {
            // Contact stiffness of an edge on the food, lowered by a lossy (spongy) skin.
            let kf = input.food_e_star * input.food_width.clamp(0.01, 0.06) * (1.0 - eta).powi(2);
            let tc = PI * (m / kf).sqrt();
            let f = k.food_impact * (kf * m).sqrt() * (1.0 - eta);
            self.exc.food_pulse.start(tc, f * MODE_SCALE / fs * 1e3, fs);
        }
        if k.pop > 0.0 {
            // The skin pop: the stored indentation force drops within a millisecond or so.
            self.exc
                .food_pulse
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
        self.exc.knife_scrape.1 = (skin + flank) * SCRAPE_SCALE / fs * 1e3;
        // [est] The edge passes more of the blade's vibration the harder it presses, up to a few
        // newtons, and all of it once embedded.
        let to_food = KNIFE_TO_FOOD * self.food_steady_gain;
        self.exc.knife_to_food.1 = if k.embedded || k.side {
            to_food
        } else if k.food_normal > 0.0 {
            to_food * (k.food_normal / 4.0).min(1.0).sqrt()
        } else {
            0.0
        };
        let board = if k.board_slip > 1e-3 && k.board_normal > 0.0 {
            self.board_roughness * k.board_normal.powf(0.75) * (k.board_slip / 0.02).powf(0.75)
        } else {
            0.0
        };
        // [est] The board's roughness noise is scaled down against the skin's so that a 10 N scrape
        // stays below clipping on the nearer under-board microphone.
        self.exc.board_scrape.1 = 0.3 * board * SCRAPE_SCALE / fs * 1e3;
        let cutoff = |v: f64, l: f64| {
            let fc = (v / l).clamp(80.0, fs / 4.0);
            1.0 - (-2.0 * PI * fc / fs).exp()
        };
        // The skin's own texture outside; inside, the flanks slide over cut cells (a few µm of wall
        // roughness) at the sawing or the sinking speed, whichever is faster. [est] The reference
        // low-passes at v/ℓ_c with a 0.1–1 mm contact patch, which would make every skin sound
        // alike; the skin's correlation length (`texture_um`) sets it here instead.
        self.exc.scrape_coef_k = if k.embedded {
            cutoff(k.food_slip.max(k.crack_speed), 2e-6)
        } else {
            cutoff(k.food_slip, self.food_texture)
        };
        self.exc.scrape_coef_b = cutoff(k.board_slip, 1e-6);
        // Fracture crackle: rate ∝ c·(dA/dt)/A_cell, amplitude ∝ √(R·A_cell)·√E.
        let a_cell = 4e-8;
        self.exc.crackle.rate = input.food_crispness * 0.03 * k.crack_rate / a_cell;
        self.exc.crackle.step = self.exc.crackle.rate / fs;
        self.exc.crackle.amp = CRACKLE_SCALE
            * (input.crack_toughness * a_cell).sqrt()
            * input.crack_e_star.sqrt()
            * 1e3
            / fs;
        if eta != self.food_lp_eta {
            self.food_lp_eta = eta;
            let fc = 8000.0 * (0.1 / eta.max(0.02)).min(1.0);
            self.exc.food_lp_coef = 1.0 - (-2.0 * PI * fc / fs).exp();
        }
        // Under-board paths from the contact point.
        let [cx, cy] = k.contact_xy;
        for src in &self.sources {
            if let Source::Board { x, y, index } = *src {
                let r = ((x - cx).powi(2) + (y - cy).powi(2)).sqrt();
                self.board_delay[index] =
                    ((r / BOARD_WAVE_SPEED * fs).round() as usize).min(MAX_DELAY);
                self.board_gain[index] = (0.15 / r.max(0.05)).min(3.0);
            }
        }
        self.exc.ego_knife.set_speed(input.knife_arm_speed, fs);
        self.exc.ego_tong.set_speed(input.tong_arm_speed, fs);
    }

    /// Decaying filter states would end up subnormal, which costs a hundred cycles per operation:
    /// values far below the 16-bit output's resolution are set to zero once per period.
    fn flush_denormals(&mut self) {
        // A select rather than a branch: the loops below compile to SIMD compares and masks.
        let tiny = |v: &mut f64| *v = if v.abs() < 1e-30 { 0.0 } else { *v };
        tiny(&mut self.exc.food_lp);
        tiny(&mut self.exc.scrape_lp_k);
        tiny(&mut self.exc.scrape_lp_b);
        // A burst rung down far below the 16-bit step is over (the banks it drives may rest).
        let c = &mut self.exc.crackle;
        if c.re.abs() + c.im.abs() < 1e-9 {
            (c.re, c.im) = (0.0, 0.0);
        }
        tiny(&mut c.last);
        if let Some(bg) = self.exc.background.as_mut() {
            tiny(&mut bg.re);
            tiny(&mut bg.im);
            tiny(&mut bg.lp);
        }
        for bank in &mut self.banks {
            bank.y1.iter_mut().chain(bank.y2.iter_mut()).for_each(tiny);
        }
        self.scratch.board_x[..MAX_DELAY].iter_mut().for_each(tiny);
    }
}

fn front_end(m: &MicSetup, extra_db: f64, fs: f64) -> FrontEnd {
    FrontEnd {
        hp: HighPass::new(m.highpass_hz, fs),
        res: Resonance::new(m.resonance_hz, 8.0, fs),
        gain: 10f64.powf((m.gain_db + extra_db) / 20.0),
        floor: 10f64.powf(m.noise_floor_dbfs / 20.0) * 3f64.sqrt(),
        hum: 10f64.powf((m.noise_floor_dbfs - 6.0) / 20.0),
    }
}
