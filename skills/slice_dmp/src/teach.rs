//! A seeded generator of slicing-stroke demonstrations that imitates kinesthetic teaching.
//!
//! In kinesthetic teaching a person holds the knife arm in guide mode and saws once: push the blade
//! forward, pull it back past the start, return, pressing down meanwhile; the arm's pose is recorded and
//! the recording is trimmed to the motion. No two strokes are alike. The generator reproduces that: for
//! demonstration `i` it draws (uniformly, within [`TeachingStyle`]'s ranges)
//!
//! * the duration `T`, the lateral amplitude `A` and the depth `D` of the stroke;
//! * a timing skew `δ`: the push takes a little more or less than half the stroke, `u(s) = s + δ sin(πs)`;
//! * a return ratio `b`: the pull goes `b·A` behind the start;
//! * a dip `d` of the hand during the saw, a drift `c` across the blade, a start offset;
//! * a physiological tremor (8–12 Hz, faded in and out with the motion) and sensor noise.
//!
//! With `s = t/T`, `m(s)` the minimum-jerk ramp and `r(s) = sin(2π m(u(s)))`:
//!
//! ```text
//! x(t) = x0 + A · r(s) · (b if r(s) < 0 else 1) + tremor
//! y(t) = y0 + c · m(s)
//! z(t) = z0 − D · m(s) + d · sin(2π m(s)) + tremor/2
//! ```
//!
//! and every coordinate gets Gaussian noise (Box–Muller on the generator's uniform draws). The random
//! numbers come from `rand_chacha::ChaCha8Rng` seeded with `seed_from_u64`, whose stream is fixed by
//! the algorithm, so a seed gives the same demonstrations on every platform (a value-breaking release
//! of `rand` or `rand_chacha`, which the lock file keeps out, would change them).

use crate::basis::min_jerk;
use crate::csv::Trajectory;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The ranges a [`generate_demos`] draws from. Distances in metres, times in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeachingStyle {
    /// Stroke duration range.
    pub duration: [f64; 2],
    /// Lateral amplitude range (forward excursion).
    pub amplitude: [f64; 2],
    /// Depth range: how far the stroke goes down.
    pub depth: [f64; 2],
    /// Largest timing skew `|δ|` of the push relative to the pull (fraction of the stroke).
    pub skew: f64,
    /// Range of the pull's excursion relative to the push's.
    pub return_ratio: [f64; 2],
    /// Largest dip of the hand during the saw.
    pub dip: f64,
    /// Largest drift across the blade.
    pub drift: f64,
    /// Largest offset of the start position, per axis.
    pub start_spread: f64,
    /// Tremor amplitude on X (half of it on Z).
    pub tremor: f64,
    /// Tremor frequency range, Hz.
    pub tremor_hz: [f64; 2],
    /// Standard deviation of the recording noise.
    pub noise: f64,
    /// Recording rate, Hz.
    pub rate_hz: f64,
}

impl Default for TeachingStyle {
    /// A two-second saw of about ±3 cm that goes down about 1.5 cm, recorded at 100 Hz.
    fn default() -> Self {
        Self {
            duration: [1.8, 2.2],
            amplitude: [0.022, 0.038],
            depth: [0.010, 0.020],
            skew: 0.015,
            return_ratio: [0.94, 1.06],
            dip: 0.0008,
            drift: 0.001,
            start_spread: 0.003,
            tremor: 0.0001,
            tremor_hz: [8.0, 12.0],
            noise: 0.00001,
            rate_hz: 100.0,
        }
    }
}

/// The seed of the demonstrations shipped with the crate.
pub const SHIPPED_SEED: u64 = 20191015;
/// The number of demonstrations shipped with the crate (as in the paper).
pub const SHIPPED_COUNT: usize = 10;

/// The demonstrations' random numbers: ChaCha8 with this module's uniform and normal draws.
#[derive(Debug, Clone)]
struct Draws(ChaCha8Rng);

impl Draws {
    /// Uniform in `[0, 1)` with 53 random bits.
    fn unit(&mut self) -> f64 {
        self.0.random::<f64>()
    }

    fn uniform(&mut self, [lo, hi]: [f64; 2]) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    fn symmetric(&mut self, half_width: f64) -> f64 {
        self.uniform([-half_width, half_width])
    }

    /// Standard normal by Box–Muller.
    fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.unit(); // in (0, 1], so the logarithm is finite
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// `count` demonstrations of a slicing stroke for `seed`, in the knife frame, as kinesthetic teaching
/// would record them (see the module documentation for the model).
pub fn generate_demos(style: &TeachingStyle, seed: u64, count: usize) -> Vec<Trajectory> {
    use std::f64::consts::PI;
    let mut rng = Draws(ChaCha8Rng::seed_from_u64(seed));
    let mut demos = Vec::with_capacity(count);
    for _ in 0..count {
        let duration = rng.uniform(style.duration);
        let amplitude = rng.uniform(style.amplitude);
        let depth = rng.uniform(style.depth);
        let skew = rng.symmetric(style.skew);
        let back = rng.uniform(style.return_ratio);
        let dip = rng.symmetric(style.dip);
        let drift = rng.symmetric(style.drift);
        let start = [
            rng.symmetric(style.start_spread),
            rng.symmetric(style.start_spread),
            rng.symmetric(style.start_spread),
        ];
        let tremor_hz = rng.uniform(style.tremor_hz);
        let tremor_phase = rng.uniform([0.0, 2.0 * PI]);

        // The recording is trimmed to the motion, so its samples run from 0 to the sample nearest T.
        let dt = 1.0 / style.rate_hz;
        let n = ((duration / dt).round() as usize).max(2) + 1;
        let t_end = (n - 1) as f64 * dt;
        let mut demo = Trajectory::with_capacity(n);
        for k in 0..n {
            let t = k as f64 * dt;
            let s = t / t_end;
            let u = s + skew * (PI * s).sin();
            let r = (2.0 * PI * min_jerk(u)).sin();
            let m = min_jerk(s);
            let fade = (PI * s).sin();
            let shake = style.tremor * fade * (2.0 * PI * tremor_hz * t + tremor_phase).sin();
            let lateral = amplitude * r * if r < 0.0 { back } else { 1.0 };
            let x = start[0] + lateral + shake + style.noise * rng.normal();
            let y = start[1] + drift * m + style.noise * rng.normal();
            let z = start[2] - depth * m
                + dip * (2.0 * PI * m).sin()
                + 0.5 * shake
                + style.noise * rng.normal();
            demo.push(t, x, y, z);
        }
        demos.push(demo);
    }
    demos
}
