//! The STFT front end, the mel and chroma filter banks, `power_to_db`, the DCT of the MFCC, the tuning
//! estimate and spectral contrast: librosa 0.11 operation by operation, in `f64`.

use std::f64::consts::PI;
use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

/// The only sample rate the features are defined for (the paper's contact microphones).
pub const SAMPLE_RATE: u32 = 44_100;
pub(crate) const SR: f64 = SAMPLE_RATE as f64;
/// FFT length of librosa's STFT front end.
pub const N_FFT: usize = 2048;
/// Hop of librosa's STFT front end (`n_fft / 4`).
pub const HOP: usize = 512;
/// Frequency bins of one STFT frame (`1 + n_fft / 2`).
pub const N_BINS: usize = N_FFT / 2 + 1;
/// MFCC coefficients kept (the paper's 40; librosa's default is 20).
pub const N_MFCC: usize = 40;
/// Mel bands.
pub const N_MELS: usize = 128;
/// Chroma classes.
pub const N_CHROMA: usize = 12;
/// Spectral contrast bands (`n_bands + 1`).
pub const N_CONTRAST: usize = 7;
/// Tonnetz dimensions.
pub const N_TONNETZ: usize = 6;

/// `scipy.signal.get_window("hann", n, fftbins=True)`: periodic Hann built as scipy does,
/// `0.5 + 0.5 cos(fac)` with `fac = linspace(-pi, pi, n + 1)[:-1]`.
pub(crate) fn hann_periodic(n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![1.0];
    }
    let step = (PI - (-PI)) / n as f64;
    (0..n)
        .map(|i| 0.5 + 0.5 * (i as f64 * step + (-PI)).cos())
        .collect()
}

/// `numpy.fft.rfftfreq(n_fft, 1 / sr)`, with numpy's order of operations.
pub(crate) fn fft_frequency(k: usize) -> f64 {
    k as f64 * (1.0 / (N_FFT as f64 * (1.0 / SR)))
}

/// Frames of librosa's centred STFT of a signal of `len` samples.
pub fn stft_frames(len: usize) -> usize {
    1 + len / HOP
}

/// The centred, zero-padded, periodic-Hann STFT (`librosa.stft` defaults since 0.9), with its plans and
/// buffers made once.
///
/// Frames go through the transform two at a time, as the real and imaginary parts of one complex
/// 2048-point FFT: the power of both comes out of `Z[k]` and `Z[N - k]` without the twiddle pass of a
/// real-input FFT, which costs about as much as the butterflies themselves. An odd last frame takes
/// the real-input transform.
pub(crate) struct Stft {
    real: Arc<dyn RealToComplex<f64>>,
    pair: Arc<dyn Fft<f64>>,
    window: Vec<f64>,
    frame_a: Vec<f64>,
    frame_b: Vec<f64>,
    output: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
    packed: Vec<Complex<f64>>,
    pair_scratch: Vec<Complex<f64>>,
}

impl std::fmt::Debug for Stft {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stft").field("n_fft", &N_FFT).finish()
    }
}

impl Stft {
    pub(crate) fn new(planner: &mut RealFftPlanner<f64>) -> Self {
        let real = planner.plan_fft_forward(N_FFT);
        let frame_a = real.make_input_vec();
        let frame_b = real.make_input_vec();
        let output = real.make_output_vec();
        let scratch = real.make_scratch_vec();
        let pair = FftPlanner::new().plan_fft_forward(N_FFT);
        let pair_scratch = vec![Complex::new(0.0, 0.0); pair.get_inplace_scratch_len()];
        Self {
            real,
            pair,
            window: hann_periodic(N_FFT),
            frame_a,
            frame_b,
            output,
            scratch,
            packed: vec![Complex::new(0.0, 0.0); N_FFT],
            pair_scratch,
        }
    }

    /// Power `|D|^2` of every frame of `x`, frame-major (`[t * N_BINS + f]`), through
    /// [`Stft::run_pairs`] into `pairs`. Magnitudes are taken as square roots only where a feature
    /// needs them.
    #[cfg(test)]
    pub(crate) fn run(&mut self, x: &[f64], pairs: &mut [[f64; 2]], power: &mut [f64]) {
        self.run_pairs(x, pairs);
        deinterleave_pairs(pairs, power);
    }

    /// Power `|D|^2` of every frame of `x`, two frames side by side: `pairs[p * N_BINS + f]` is
    /// `[|D[f, 2p]|^2, |D[f, 2p + 1]|^2]`, the second zero past the last frame. The mel bank then
    /// runs over both frames of a pair in one pass.
    pub(crate) fn run_pairs(&mut self, x: &[f64], pairs: &mut [[f64; 2]]) {
        let frames = stft_frames(x.len());
        let mut t = 0;
        while t + 1 < frames {
            let start = (t * HOP) as isize - (N_FFT / 2) as isize;
            if start >= 0 && start as usize + HOP + N_FFT <= x.len() {
                // Both frames inside the signal: window straight into the packed buffer.
                let s = start as usize;
                let xa = &x[s..s + N_FFT];
                let xb = &x[s + HOP..s + HOP + N_FFT];
                for (((z, a), b), w) in self.packed.iter_mut().zip(xa).zip(xb).zip(&self.window) {
                    *z = Complex::new(a * w, b * w);
                }
            } else {
                windowed_frame(x, t, &self.window, &mut self.frame_a);
                windowed_frame(x, t + 1, &self.window, &mut self.frame_b);
                for ((z, a), b) in self.packed.iter_mut().zip(&self.frame_a).zip(&self.frame_b) {
                    *z = Complex::new(*a, *b);
                }
            }
            self.pair
                .process_with_scratch(&mut self.packed, &mut self.pair_scratch);
            split_pair_power(&self.packed, &mut pairs[t / 2 * N_BINS..][..N_BINS]);
            t += 2;
        }
        if t < frames {
            windowed_frame(x, t, &self.window, &mut self.frame_a);
            // Lengths are fixed by construction, so the transform cannot fail.
            let _ = self.real.process_with_scratch(
                &mut self.frame_a,
                &mut self.output,
                &mut self.scratch,
            );
            let p = &mut pairs[t / 2 * N_BINS..][..N_BINS];
            // numpy squares hypot(re, im); re² + im² differs in the last bit and is far cheaper.
            for (c, p) in self.output.iter().zip(p.iter_mut()) {
                *p = [c.re * c.re + c.im * c.im, 0.0];
            }
        }
    }
}

/// Pairs of frames of [`Stft::run_pairs`] to frame-major power (`[t * N_BINS + f]`), as many frames
/// as `power` holds.
pub(crate) fn deinterleave_pairs(pairs: &[[f64; 2]], power: &mut [f64]) {
    for (pair, two) in pairs.chunks_exact(N_BINS).zip(power.chunks_mut(2 * N_BINS)) {
        let (a, b) = two.split_at_mut(N_BINS.min(two.len()));
        for (v, p) in a.iter_mut().zip(pair) {
            *v = p[0];
        }
        for (v, p) in b.iter_mut().zip(pair) {
            *v = p[1];
        }
    }
}

/// Frame `t` of the centred STFT of `x`, windowed, into `dst` (zeros where the frame reaches into
/// the padding).
fn windowed_frame(x: &[f64], t: usize, window: &[f64], dst: &mut [f64]) {
    let half = (N_FFT / 2) as isize;
    let start = (t * HOP) as isize - half;
    if start >= 0 && start as usize + N_FFT <= x.len() {
        let s = start as usize;
        for ((slot, v), w) in dst.iter_mut().zip(&x[s..s + N_FFT]).zip(window) {
            *slot = v * w;
        }
    } else {
        dst.iter_mut().for_each(|v| *v = 0.0);
        let first = start.max(0) as usize;
        let last = ((start + N_FFT as isize).max(0) as usize).min(x.len());
        if first < last {
            let off = (first as isize - start) as usize;
            let d = &mut dst[off..off + (last - first)];
            for ((d, v), w) in d.iter_mut().zip(&x[first..last]).zip(&window[off..]) {
                *d = v * w;
            }
        }
    }
}

/// Powers of the two real frames packed as `a + i b` into one transform `z`: with `w = Z[N - k]`,
/// `A[k] = (Z[k] + conj w) / 2` and `B[k] = (Z[k] - conj w) / 2i`, so
/// `|A|^2 = ((zr + wr)^2 + (zi - wi)^2) / 4` and `|B|^2 = ((zr - wr)^2 + (zi + wi)^2) / 4`.
fn split_pair_power(z: &[Complex<f64>], out: &mut [[f64; 2]]) {
    let n = z.len();
    let h = n / 2;
    // k = 0 and k = N/2 are their own mirror: A = zr, B = zi.
    for k in [0, h] {
        out[k] = [z[k].re * z[k].re, z[k].im * z[k].im];
    }
    let lower = &z[1..h];
    let upper = &z[h + 1..];
    for ((zk, wk), o) in lower.iter().zip(upper.iter().rev()).zip(&mut out[1..h]) {
        // As two-lane operations ([re, im]), which map onto one SSE2 register each.
        let s = [zk.re + wk.re, zk.im + wk.im];
        let d = [zk.re - wk.re, zk.im - wk.im];
        let s2 = [s[0] * s[0], s[1] * s[1]];
        let d2 = [d[0] * d[0], d[1] * d[1]];
        *o = [0.25 * (s2[0] + d2[1]), 0.25 * (d2[0] + s2[1])];
    }
}

// ---------------------------------------------------------------------------------------------
// Mel filter bank (Slaney scale and area normalisation).

fn hz_to_mel(f: f64) -> f64 {
    let f_sp = 200.0 / 3.0;
    let min_log_hz = 1000.0;
    let min_log_mel = min_log_hz / f_sp;
    let logstep = 6.4f64.ln() / 27.0;
    if f >= min_log_hz {
        min_log_mel + (f / min_log_hz).ln() / logstep
    } else {
        f / f_sp
    }
}

fn mel_to_hz(m: f64) -> f64 {
    let f_sp = 200.0 / 3.0;
    let min_log_hz = 1000.0;
    let min_log_mel = min_log_hz / f_sp;
    let logstep = 6.4f64.ln() / 27.0;
    if m >= min_log_mel {
        min_log_hz * (logstep * (m - min_log_mel)).exp()
    } else {
        f_sp * m
    }
}

/// `numpy.linspace(start, stop, n)`: `i * step + start`, the last element forced to `stop`.
pub(crate) fn linspace(start: f64, stop: f64, n: usize) -> Vec<f64> {
    let step = (stop - start) / (n - 1) as f64;
    let mut v: Vec<f64> = (0..n).map(|i| i as f64 * step + start).collect();
    if let Some(last) = v.last_mut() {
        *last = stop;
    }
    v
}

/// Centre frequencies of `librosa.mel_frequencies(n, fmin=0, fmax=sr/2)`.
pub(crate) fn mel_frequencies(n: usize) -> Vec<f64> {
    linspace(hz_to_mel(0.0), hz_to_mel(SR / 2.0), n)
        .into_iter()
        .map(mel_to_hz)
        .collect()
}

/// `librosa.filters.mel(sr=44100, n_fft=2048)`, stored as one run per band (its non-zero weights, zero-padded to whole blocks of four). The weights are
/// rounded to `f32` twice, as librosa stores the triangle in a float32 array and scales it in place.
#[derive(Debug, Clone)]
pub(crate) struct MelBank {
    rows: Vec<(usize, Vec<f64>)>,
}

impl MelBank {
    pub(crate) fn new() -> Self {
        let mel_f = mel_frequencies(N_MELS + 2);
        let fdiff: Vec<f64> = mel_f.windows(2).map(|w| w[1] - w[0]).collect();
        let mut rows = Vec::with_capacity(N_MELS);
        for i in 0..N_MELS {
            let enorm = 2.0 / (mel_f[i + 2] - mel_f[i]);
            let mut weights = Vec::new();
            let mut start = None;
            for k in 0..N_BINS {
                let fk = fft_frequency(k);
                let lower = -(mel_f[i] - fk) / fdiff[i];
                let upper = (mel_f[i + 2] - fk) / fdiff[i + 1];
                let w32 = 0f64.max(lower.min(upper)) as f32;
                let w = ((w32 as f64) * enorm) as f32 as f64;
                if w != 0.0 {
                    if start.is_none() {
                        start = Some(k);
                    }
                    weights.push(w);
                } else if start.is_some() {
                    break;
                }
            }
            rows.push((start.unwrap_or(0), weights));
        }
        // Pad every run with zero weights to a multiple of four (at the end, or at the front where the
        // end would pass the last bin), so that `apply` runs whole blocks of four without a scalar
        // tail: most low bands have one to three bins. Zero weights add exact zeros.
        for (start, w) in rows.iter_mut() {
            let pad = w.len().next_multiple_of(4) - w.len();
            let back = pad.min(N_BINS - (*start + w.len()));
            w.extend(std::iter::repeat_n(0.0, back));
            let front = pad - back;
            *start -= front;
            w.splice(0..0, std::iter::repeat_n(0.0, front));
        }
        Self { rows }
    }

    /// Each band's first bin and its weights (zero-padded to whole blocks of four).
    #[cfg(target_arch = "x86_64")]
    pub(crate) fn rows(&self) -> impl Iterator<Item = (usize, &[f64])> {
        self.rows.iter().map(|(start, w)| (*start, w.as_slice()))
    }

    /// Dense row `i` of the bank (for checks).
    #[cfg(test)]
    fn dense_row(&self, i: usize) -> Vec<f64> {
        let mut v = vec![0.0; N_BINS];
        let (s, w) = &self.rows[i];
        v[*s..*s + w.len()].copy_from_slice(w);
        v
    }

    /// Two frames side by side (the layout of [`Stft::run_pairs`]): `out_a[m] = sum_f W[m, f] *
    /// s[f][0]`, `out_b[m]` likewise from `s[f][1]`. Each product serves both frames, with no
    /// horizontal sums.
    pub(crate) fn apply_pair(&self, s: &[[f64; 2]], out_a: &mut [f64], out_b: &mut [f64]) {
        for (((start, w), oa), ob) in self.rows.iter().zip(out_a.iter_mut()).zip(out_b.iter_mut()) {
            let mut acc = [[0.0f64; 2]; 2];
            for (w2, s2) in w
                .chunks_exact(2)
                .zip(s[*start..*start + w.len()].chunks_exact(2))
            {
                for j in 0..2 {
                    acc[j][0] += w2[j] * s2[j][0];
                    acc[j][1] += w2[j] * s2[j][1];
                }
            }
            *oa = acc[0][0] + acc[1][0];
            *ob = acc[0][1] + acc[1][1];
        }
    }
}

/// `librosa.power_to_db(S, ref=1.0, amin=1e-10, top_db=80.0)` in place; the floor uses the maximum of
/// the whole slice, so a slice must hold exactly what one librosa call sees.
pub(crate) fn power_to_db(s: &mut [f64]) {
    const DB_PER_NEPER: f64 = 10.0 / std::f64::consts::LN_10;
    const AMIN: f64 = 1e-10;
    const TOP_DB: f64 = 80.0;
    // `- 10 log10(max(amin, ref))` is `- 0.0` for ref = 1. ln times 10/ln 10 is within an ulp or two
    // of 10 log10 and cheaper. `ln_normal` needs finite input; a slice with an infinite or NaN
    // power takes numpy's result below.
    let finite = s.iter().fold(true, |ok, v| ok & (*v < f64::INFINITY));
    if finite {
        // `max(amin, v)` with numpy's result for v < amin; no NaN can reach here.
        for v in s.iter_mut() {
            *v = DB_PER_NEPER * ln_normal(if *v > AMIN { *v } else { AMIN });
        }
    } else {
        // numpy's `maximum` and `max` propagate NaN, so one NaN power makes every value NaN; an
        // infinite power makes the maximum infinite and, through the floor, every value infinite.
        let all = if s.iter().any(|v| v.is_nan()) {
            f64::NAN
        } else {
            f64::INFINITY
        };
        s.iter_mut().for_each(|v| *v = all);
        return;
    }
    let floor = max_of(s) - TOP_DB;
    for v in s.iter_mut() {
        *v = if *v > floor { *v } else { floor };
    }
}

/// Natural logarithm of a positive, normal, finite `x` (fdlibm's `e_log.c`, error below one ulp),
/// without its branches for zero, subnormals, infinity and NaN, so that it inlines into the dB loop
/// instead of a call into libm per value.
#[inline]
#[allow(
    clippy::excessive_precision,
    reason = "fdlibm's constants as it publishes them; they round to the intended doubles"
)]
pub(crate) fn ln_normal(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    const LG1: f64 = 6.666_666_666_666_735_130e-01;
    const LG2: f64 = 3.999_999_999_940_941_908e-01;
    const LG3: f64 = 2.857_142_874_366_239_149e-01;
    const LG4: f64 = 2.222_219_843_214_978_396e-01;
    const LG5: f64 = 1.818_357_216_161_805_012e-01;
    const LG6: f64 = 1.531_383_769_920_937_332e-01;
    const LG7: f64 = 1.479_819_860_511_658_591e-01;
    let bits = x.to_bits();
    // Reduce x to 2^k (1 + f) with 1 + f in [sqrt(2)/2, sqrt(2)).
    let hx = ((bits >> 32) as u32).wrapping_add(0x3ff0_0000 - 0x3fe6_a09e);
    let k = (hx >> 20) as i32 - 0x3ff;
    let hx = (hx & 0x000f_ffff) + 0x3fe6_a09e;
    let m = f64::from_bits((u64::from(hx) << 32) | (bits & 0xffff_ffff));
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    let dk = f64::from(k);
    s * (hfsq + r) + dk * LN2_LO - hfsq + f + dk * LN2_HI
}

/// The first `N_MFCC` rows of `scipy.fft.dct(type=2, norm="ortho")` of length `N_MELS`, row-major
/// (`[k * N_MELS + i]`): the dense form, to check [`Dct`] against.
#[cfg(test)]
fn dct_matrix() -> Vec<f64> {
    let n = N_MELS as f64;
    let mut m = vec![0.0; N_MFCC * N_MELS];
    for k in 0..N_MFCC {
        let f = if k == 0 {
            (1.0 / (4.0 * n)).sqrt()
        } else {
            (1.0 / (2.0 * n)).sqrt()
        };
        for i in 0..N_MELS {
            m[k * N_MELS + i] = 2.0 * f * (PI * k as f64 * (2 * i + 1) as f64 / (2.0 * n)).cos();
        }
    }
    m
}

/// The DCT of the MFCC through a 128-point complex FFT (Makhoul's algorithm): with `v[n] = x[2n]`,
/// `v[N-1-n] = x[2n+1]` and `V = FFT(v)`, `sum_i x[i] cos(pi k (2i+1) / 2N) = Re(e^{-i pi k / 2N}
/// V[k])`. Two frames share one transform as its real and imaginary parts. The dense 40 × 128
/// product costs about four times as much on baseline x86-64, where the FFT library picks AVX at run
/// time.
pub(crate) struct Dct {
    fft: Arc<dyn Fft<f64>>,
    /// `f_k cos(pi k / 2N)` and `-f_k sin(pi k / 2N)`, `f_k` the ortho scale of row `k`.
    a: [f64; N_MFCC],
    b: [f64; N_MFCC],
    buf: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl std::fmt::Debug for Dct {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Dct").field("n", &N_MELS).finish()
    }
}

impl Dct {
    pub(crate) fn new(frames: usize) -> Self {
        let fft = FftPlanner::new().plan_fft_forward(N_MELS);
        let n = N_MELS as f64;
        let mut a = [0.0; N_MFCC];
        let mut b = [0.0; N_MFCC];
        for k in 0..N_MFCC {
            let f = if k == 0 {
                (1.0 / (4.0 * n)).sqrt()
            } else {
                (1.0 / (2.0 * n)).sqrt()
            };
            let theta = PI * k as f64 / (2.0 * n);
            a[k] = f * theta.cos();
            b[k] = -f * theta.sin();
        }
        let scratch = vec![Complex::new(0.0, 0.0); fft.get_inplace_scratch_len()];
        Self {
            fft,
            a,
            b,
            buf: vec![Complex::new(0.0, 0.0); frames.div_ceil(2) * N_MELS],
            scratch,
        }
    }

    /// `mfcc[t] = D db[t]` for every frame (`db` frame-major with `N_MELS` values, `mfcc` with
    /// `N_MFCC`).
    pub(crate) fn apply(&mut self, db: &[f64], mfcc: &mut [f64]) {
        const H: usize = N_MELS / 2;
        let frames = db.len() / N_MELS;
        let pairs = frames.div_ceil(2);
        let buf = &mut self.buf[..pairs * N_MELS];
        for (p, z) in buf.chunks_exact_mut(N_MELS).enumerate() {
            let x1 = &db[2 * p * N_MELS..][..N_MELS];
            let x2 = db.get((2 * p + 1) * N_MELS..(2 * p + 2) * N_MELS);
            let (zl, zh) = z.split_at_mut(H);
            match x2 {
                Some(x2) => {
                    for (((zl, zh), a), b) in zl
                        .iter_mut()
                        .zip(zh.iter_mut().rev())
                        .zip(x1.chunks_exact(2))
                        .zip(x2.chunks_exact(2))
                    {
                        *zl = Complex::new(a[0], b[0]);
                        *zh = Complex::new(a[1], b[1]);
                    }
                }
                None => {
                    for ((zl, zh), a) in zl
                        .iter_mut()
                        .zip(zh.iter_mut().rev())
                        .zip(x1.chunks_exact(2))
                    {
                        *zl = Complex::new(a[0], 0.0);
                        *zh = Complex::new(a[1], 0.0);
                    }
                }
            }
        }
        self.fft.process_with_scratch(buf, &mut self.scratch);
        for (p, z) in buf.chunks_exact(N_MELS).enumerate() {
            let t = 2 * p;
            // y1 = f Re(c (Z[k] + conj Z[N-k])), y2 = f Re(c (Z[k] - conj Z[N-k]) / i).
            for k in 0..N_MFCC {
                let (zk, w) = (z[k], z[(N_MELS - k) % N_MELS]);
                let (a, b) = (self.a[k], self.b[k]);
                mfcc[t * N_MFCC + k] = a * (zk.re + w.re) - b * (zk.im - w.im);
                if t + 1 < frames {
                    mfcc[(t + 1) * N_MFCC + k] = a * (zk.im + w.im) + b * (zk.re - w.re);
                }
            }
        }
    }
}

/// One chroma frame from a bank in the layout of [`chroma_bank`]: `out[c] = sum_k W[c, k] s[k]`.
pub(crate) fn chroma_apply(bank: &[f64], s: &[f64], out: &mut [f64]) {
    // Two interleaved sets of partial sums: a shorter dependency chain, still within the registers.
    let mut acc = [[0.0f64; N_CHROMA]; 2];
    let pairs = bank.chunks_exact(2 * N_CHROMA);
    let rest = pairs.remainder();
    let sp = s.chunks_exact(2);
    let srest = sp.remainder();
    for (w2, s2) in pairs.zip(sp) {
        for (j, a) in acc.iter_mut().enumerate() {
            for (ac, w) in a.iter_mut().zip(&w2[j * N_CHROMA..(j + 1) * N_CHROMA]) {
                *ac += w * s2[j];
            }
        }
    }
    for (col, sk) in rest.chunks_exact(N_CHROMA).zip(srest) {
        for (ac, w) in acc[0].iter_mut().zip(col) {
            *ac += w * sk;
        }
    }
    for ((o, a), b) in out.iter_mut().zip(&acc[0]).zip(&acc[1]) {
        *o = a + b;
    }
}

// ---------------------------------------------------------------------------------------------
// Chroma filter bank.

/// `librosa.filters.chroma(sr=44100, n_fft=2048, tuning)`, rounded to float32 as librosa stores it,
/// column-major (`[k * 12 + c]`).
pub(crate) fn chroma_bank(tuning: f64) -> Vec<f64> {
    let n_chroma = N_CHROMA as f64;
    let step = SR / N_FFT as f64;
    let a440 = 440.0 * 2f64.powf(tuning / n_chroma);
    let mut frqbins = Vec::with_capacity(N_FFT);
    frqbins.push(0.0);
    for k in 1..N_FFT {
        let f = k as f64 * step;
        frqbins.push(n_chroma * (f / (a440 / 16.0)).log2());
    }
    frqbins[0] = frqbins[1] - 1.5 * n_chroma;
    let mut binwidth: Vec<f64> = frqbins.windows(2).map(|w| (w[1] - w[0]).max(1.0)).collect();
    binwidth.push(1.0);
    let half = (n_chroma / 2.0).round();
    // Columns first: each column is L2-normalised over the 12 classes.
    let mut wts = vec![0.0f64; N_CHROMA * N_FFT];
    for i in 0..N_FFT {
        let mut norm = 0.0;
        for c in 0..N_CHROMA {
            let d = frqbins[i] - c as f64;
            let d = rem_euclid_np(d + half + 10.0 * n_chroma, n_chroma) - half;
            let z = 2.0 * d / binwidth[i];
            let w = (-0.5 * (z * z)).exp();
            wts[c * N_FFT + i] = w;
            norm += w * w;
        }
        let norm = norm.sqrt();
        let oct = (frqbins[i] / n_chroma - 5.0) / 2.0;
        let octw = (-0.5 * (oct * oct)).exp();
        for c in 0..N_CHROMA {
            let w = &mut wts[c * N_FFT + i];
            if norm >= f64::MIN_POSITIVE {
                *w /= norm;
            }
            *w *= octw;
        }
    }
    // base_c: roll the classes by -3 so that row 0 is C.
    let mut out = vec![0f64; N_CHROMA * N_BINS];
    for c in 0..N_CHROMA {
        let src = (c + 3) % N_CHROMA;
        for k in 0..N_BINS {
            out[k * N_CHROMA + c] = wts[src * N_FFT + k] as f32 as f64;
        }
    }
    out
}

/// `numpy.remainder` (the result takes the sign of the divisor).
pub(crate) fn rem_euclid_np(a: f64, b: f64) -> f64 {
    let m = a % b;
    if m != 0.0 && ((b < 0.0) != (m < 0.0)) {
        m + b
    } else {
        m
    }
}

// ---------------------------------------------------------------------------------------------
// Tuning estimate: piptrack, median threshold, pitch_tuning histogram.

/// Bins of the tuning histogram (`resolution = 0.01`).
pub(crate) const TUNING_BINS: usize = 100;

/// The tuning of histogram bin `i`: its left edge, `numpy.linspace(-0.5, 0.5, 101)[i]`.
pub(crate) fn tuning_of_bin(i: usize) -> f64 {
    i as f64 * (1.0 / TUNING_BINS as f64) + (-0.5)
}

/// First bin of piptrack's `150 <= f < 4000` mask at 44.1 kHz (150.7 Hz).
const TUNING_LO: usize = 7;
/// One past its last bin (3997.3 Hz).
const TUNING_HI: usize = 186;

/// Scratch of the tuning estimate, sized once.
#[derive(Debug, Default)]
pub(crate) struct TuningScratch {
    x: Vec<f64>,
    masked: Vec<f64>,
    pitch: Vec<f64>,
    mag: Vec<f64>,
    sorted: Vec<f64>,
}

impl TuningScratch {
    pub(crate) fn with_capacity(n: usize) -> Self {
        Self {
            x: Vec::with_capacity(N_BINS),
            masked: Vec::with_capacity(N_BINS),
            pitch: Vec::with_capacity(n),
            mag: Vec::with_capacity(n),
            sorted: Vec::with_capacity(n),
        }
    }
}

/// `librosa.estimate_tuning(S=S, sr=44100, n_fft=2048, bins_per_octave=bpo)` on the frame-major power
/// spectrogram `power` (`[t * N_BINS + f]`), with `S` the power itself or, if `magnitude`, its square
/// root. Returns the histogram bin of the estimate, or `None` when no
/// pitch was found (librosa then returns 0.0).
pub(crate) fn estimate_tuning_bin(
    power: &[f64],
    magnitude: bool,
    bpo: f64,
    sc: &mut TuningScratch,
) -> Option<usize> {
    sc.pitch.clear();
    sc.mag.clear();
    let frames = power.len() / N_BINS;
    // freq_mask: 150 <= f < 4000.
    let (lo, hi) = (TUNING_LO, TUNING_HI);
    // S * (S > ref) only matters on the bins the local-maximum test reads, k - 1 ..= k + 1 for k in
    // the mask; `x` holds them (power, or its square root when piptrack runs on magnitudes).
    let (a, b) = (lo - 1, hi + 1);
    for t in 0..frames {
        let p = &power[t * N_BINS..(t + 1) * N_BINS];
        sc.x.clear();
        let reference = if magnitude {
            sc.x.extend(p[a..b].iter().map(|v| v.sqrt()));
            // sqrt is monotonic and correctly rounded: the largest magnitude is sqrt(largest power).
            0.1 * max_of(p).sqrt()
        } else {
            sc.x.extend_from_slice(&p[a..b]);
            0.1 * max_of(p)
        };
        sc.masked.clear();
        sc.masked
            .extend(sc.x.iter().map(|&v| if v > reference { v } else { 0.0 }));
        let masked = &sc.masked;
        let x = &sc.x;
        for k in lo..hi {
            // util.localmax with edge padding: x[k] > x[k-1] and x[k] >= x[k+1].
            let xk = masked[k - a];
            if !(xk > masked[k - 1 - a] && xk >= masked[k + 1 - a]) {
                continue;
            }
            // Parabolic shift, zero at the edges; np.gradient, one-sided at the edges.
            // (The mask ends below the last bin, so both neighbours exist.)
            let (xl, xc, xr) = (x[k - 1 - a], x[k - a], x[k + 1 - a]);
            let a2 = xr + xl - 2.0 * xc;
            let b2 = (xr - xl) / 2.0;
            let shift = if b2.abs() >= a2.abs() { 0.0 } else { -b2 / a2 };
            let avg = (xr - xl) / 2.0;
            let pitch = (k as f64 + shift) * SR / N_FFT as f64;
            if pitch > 0.0 {
                sc.pitch.push(pitch);
                sc.mag.push(xc + 0.5 * avg * shift);
            }
        }
    }
    if sc.pitch.is_empty() {
        return None;
    }
    sc.sorted.clear();
    sc.sorted.extend_from_slice(&sc.mag);
    let threshold = median(&mut sc.sorted);
    let mut counts = [0usize; TUNING_BINS];
    let mut any = false;
    for (&p, &m) in sc.pitch.iter().zip(&sc.mag) {
        if m >= threshold {
            any = true;
            let octs = (p / 27.5).log2();
            // numpy.mod(x, 1.0) is exactly x - floor(x).
            let x = bpo * octs;
            let mut r = x - x.floor();
            if r >= 0.5 {
                r -= 1.0;
            }
            counts[histogram_bin(r)] += 1;
        }
    }
    if !any {
        return None;
    }
    // First maximum, as numpy's argmax.
    let mut best = 0;
    for (i, &c) in counts.iter().enumerate() {
        if c > counts[best] {
            best = i;
        }
    }
    Some(best)
}

/// numpy.histogram's bin for a value in [-0.5, 0.5): the truncated scaled index, corrected against the
/// linspace edges.
fn histogram_bin(r: f64) -> usize {
    let n = TUNING_BINS;
    let mut i = ((r - (-0.5)) / 1.0 * n as f64) as usize;
    if i >= n {
        i = n - 1;
    }
    let edge = |j: usize| {
        if j == n { 0.5 } else { tuning_of_bin(j) }
    };
    if r < edge(i) && i > 0 {
        i -= 1;
    }
    if r >= edge(i + 1) && i != n - 1 {
        i += 1;
    }
    i
}

/// numpy.median (mean of the two middle values for an even count); reorders `v`.
fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    let cmp = |a: &f64, b: &f64| a.total_cmp(b);
    let (_, &mut hi, _) = v.select_nth_unstable_by(n / 2, cmp);
    if n % 2 == 1 {
        hi
    } else {
        let lo = v[..n / 2].iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
        (lo + hi) / 2.0
    }
}

// ---------------------------------------------------------------------------------------------
// Spectral contrast.

/// One contrast band: the bins it sorts, and how many of the smallest / largest it averages.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ContrastBand {
    pub(crate) start: usize,
    pub(crate) end: usize,
    pub(crate) n: usize,
}

/// The 7 bands of `spectral_contrast(fmin=200, n_bands=6, quantile=0.02)` at 44.1 kHz, 2048-point FFT.
pub(crate) fn contrast_bands() -> [ContrastBand; N_CONTRAST] {
    let mut octa = [0.0f64; N_CONTRAST + 1];
    for (k, o) in octa.iter_mut().enumerate().skip(1) {
        *o = 200.0 * 2f64.powi(k as i32 - 1);
    }
    let mut bands = [ContrastBand {
        start: 0,
        end: 0,
        n: 1,
    }; N_CONTRAST];
    for k in 0..N_CONTRAST {
        let in_band: Vec<usize> = (0..N_BINS)
            .filter(|&i| {
                let f = fft_frequency(i);
                f >= octa[k] && f <= octa[k + 1]
            })
            .collect();
        let (mut first, mut last) = (in_band[0], in_band[in_band.len() - 1]);
        if k > 0 {
            first -= 1;
        }
        if k == N_CONTRAST - 1 {
            last = N_BINS - 1;
        }
        let count = last - first + 1;
        let n = ((0.02 * count as f64).round_ties_even() as usize).max(1);
        // The top bin is dropped from the sorted band, except in the last band.
        let end = if k < N_CONTRAST - 1 { last } else { last + 1 };
        bands[k] = ContrastBand {
            start: first,
            end,
            n,
        };
    }
    bands
}

/// Means of the square roots of the `n` smallest and of the `n` largest values of `v` (powers:
/// selecting on power and taking roots after equals selecting on magnitudes, sqrt being monotonic).
/// `scratch` is reused (capacity `v.len()` avoids any allocation).
pub(crate) fn valley_peak_sqrt(v: &[f64], n: usize, scratch: &mut Vec<f64>) -> (f64, f64) {
    let len = v.len();
    let n = n.min(len).max(1);
    if n == 1 {
        let lo = v.iter().fold(f64::INFINITY, |a, &b| a.min(b));
        return (lo.sqrt(), max_of(v).sqrt());
    }
    let valley = extreme_sqrt_mean(v, n, false, scratch);
    let peak = extreme_sqrt_mean(v, n, true, scratch);
    (valley, peak)
}

/// Chunks whose extreme is at most `t`.
fn len_of_candidates(extremes: &[f64], t: f64) -> usize {
    extremes.iter().filter(|&&e| e <= t).count()
}

/// Mean of the square roots of the `n` smallest (or largest) values of `v`.
///
/// The `n` smallest values are all at most `T`, the n-th smallest of the minima of 8-value chunks
/// (those minima are `n` distinct values of `v`), so only the few values up to `T` are selected
/// among.
fn extreme_sqrt_mean(v: &[f64], n: usize, largest: bool, scratch: &mut Vec<f64>) -> f64 {
    // Order-reversing key: select the largest as the smallest of the negated values.
    let key = |x: f64| if largest { -x } else { x };
    let cmp = |a: &f64, b: &f64| a.total_cmp(b);
    let mut extremes = [0.0f64; N_BINS.div_ceil(8)];
    let mut m = 0;
    // `if b < a` compiles to a plain minimum (the values are finite); a balanced tree per chunk keeps
    // the dependency chains short.
    let min = |a: f64, b: f64| if b < a { b } else { a };
    let chunks = v.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        let k: [f64; 8] = std::array::from_fn(|i| key(c[i]));
        extremes[m] = min(
            min(min(k[0], k[1]), min(k[2], k[3])),
            min(min(k[4], k[5]), min(k[6], k[7])),
        );
        m += 1;
    }
    if !rest.is_empty() {
        extremes[m] = rest.iter().fold(f64::INFINITY, |a, &b| min(a, key(b)));
        m += 1;
    }
    scratch.clear();
    if m >= n {
        let mut sorted = extremes;
        let (_, &mut t, _) = sorted[..m].select_nth_unstable_by(n - 1, cmp);
        // Only chunks whose extreme is within T hold candidates; copy those branch-free.
        scratch.resize(len_of_candidates(&extremes[..m], t) * 8, 0.0);
        let mut j = 0;
        for (c, &e) in v.chunks(8).zip(&extremes[..m]) {
            // (chunks(8) and the extremes above walk the same chunks.)
            if e <= t {
                for &x in c {
                    let k = key(x);
                    scratch[j] = k;
                    j += usize::from(k <= t);
                }
            }
        }
        scratch.truncate(j);
    } else {
        scratch.extend(v.iter().map(|&x| key(x)));
    }
    if scratch.len() > n {
        scratch.select_nth_unstable_by(n - 1, cmp);
    }
    scratch[..n].iter().map(|&k| key(k).sqrt()).sum::<f64>() / n as f64
}

/// Largest value of a slice of finite numbers, in a form that vectorises.
pub(crate) fn max_of(x: &[f64]) -> f64 {
    let mut acc = [f64::NEG_INFINITY; 8];
    let chunks = x.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for i in 0..8 {
            acc[i] = if c[i] > acc[i] { c[i] } else { acc[i] };
        }
    }
    let mut m = f64::NEG_INFINITY;
    for &v in acc.iter().chain(rest) {
        if v > m {
            m = v;
        }
    }
    m
}

/// `numpy.linspace(start, stop, n, endpoint=False)`.
pub(crate) fn linspace_open(start: f64, stop: f64, n: usize) -> Vec<f64> {
    let step = (stop - start) / n as f64;
    (0..n).map(|i| i as f64 * step + start).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn golden() -> serde_json::Value {
        serde_json::from_str(include_str!("../tests/fixtures/librosa_golden.json"))
            .expect("golden fixture")
    }

    fn f(v: &serde_json::Value) -> f64 {
        v.as_f64().expect("number")
    }

    #[test]
    fn mel_bank_is_librosas_float32_bank() {
        let g = golden();
        let c = &g["filterbank_checks"];
        let bank = MelBank::new();
        let rows: Vec<Vec<f64>> = (0..N_MELS).map(|i| bank.dense_row(i)).collect();
        let sum: f64 = rows.iter().flatten().sum();
        assert!((sum - f(&c["mel_fb_sum"])).abs() < 1e-12, "{sum}");
        let nonzero = rows.iter().flatten().filter(|v| **v != 0.0).count();
        assert_eq!(
            nonzero as u64,
            c["mel_fb_nonzero_count"].as_u64().unwrap_or(0)
        );
        for (bin, v) in c["mel_fb_row0_nonzero"].as_object().expect("row0") {
            let k: usize = bin.parse().expect("bin");
            assert_eq!(rows[0][k], f(v), "row 0 bin {k}");
        }
        let r127: f64 = rows[127].iter().sum();
        assert!((r127 - f(&c["mel_fb_row127_sum"])).abs() < 1e-15);
        let centres = mel_frequencies(N_MELS + 2);
        for (a, b) in centres
            .iter()
            .zip(c["mel_center_freqs_first5"].as_array().expect("a"))
        {
            assert!((a - f(b)).abs() < 1e-12);
        }
    }

    #[test]
    fn chroma_bank_is_librosas_float32_bank() {
        let g = golden();
        let c = &g["filterbank_checks"];
        let bank = chroma_bank(0.0);
        let sum: f64 = bank.iter().sum();
        assert!((sum - f(&c["chroma_fb_sum"])).abs() < 1e-9, "{sum}");
        for (cls, v) in c["chroma_fb_col10"]
            .as_array()
            .expect("col")
            .iter()
            .enumerate()
        {
            assert!(
                (bank[10 * N_CHROMA + cls] - f(v)).abs() < 1e-12,
                "class {cls}"
            );
        }
    }

    #[test]
    fn stft_power_matches_librosa() {
        let g = golden();
        let mut planner = RealFftPlanner::new();
        let mut stft = Stft::new(&mut planner);
        for (name, s) in g["signals"].as_object().expect("signals") {
            let y: Vec<f64> = s["signal"].as_array().expect("y").iter().map(f).collect();
            let frames = stft_frames(y.len());
            let mut power = vec![0.0; frames * N_BINS];
            let mut pairs = vec![[0.0; 2]; frames.div_ceil(2) * N_BINS];
            stft.run(&y, &mut pairs, &mut power);
            for (frame, key) in [
                (0, "stft_power_frame0_bins0_16"),
                (4, "stft_power_frame4_bins0_16"),
            ] {
                for (k, v) in s["intermediates"][key]
                    .as_array()
                    .expect("p")
                    .iter()
                    .enumerate()
                {
                    let (got, want) = (power[frame * N_BINS + k], f(v));
                    assert!(
                        (got - want).abs() <= 1e-9 * want.abs().max(1e-12),
                        "{name} frame {frame} bin {k}: {got} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn contrast_bands_follow_librosa() {
        let b = contrast_bands();
        assert_eq!(b[0].start, 0);
        assert_eq!(b[N_CONTRAST - 1].end, N_BINS);
        for w in b.windows(2) {
            assert!(w[1].start <= w[0].end);
        }
    }

    #[test]
    fn tuning_mask_bins() {
        assert!(fft_frequency(TUNING_LO) >= 150.0 && fft_frequency(TUNING_LO - 1) < 150.0);
        assert!(fft_frequency(TUNING_HI) >= 4000.0 && fft_frequency(TUNING_HI - 1) < 4000.0);
    }

    #[test]
    fn valley_and_peak_of_few_or_many() {
        let v: Vec<f64> = (0..100).map(|i| ((i * 37) % 100) as f64).collect();
        let sq: Vec<f64> = v.iter().map(|x| x * x).collect();
        let mut scratch = Vec::new();
        assert_eq!(valley_peak_sqrt(&sq, 3, &mut scratch), (1.0, 98.0));
        assert_eq!(valley_peak_sqrt(&sq, 20, &mut scratch), (9.5, 89.5));
        assert_eq!(
            valley_peak_sqrt(&sq[..5], 3, &mut scratch).0,
            (0.0 + 37.0 + 11.0) / 3.0
        );
        let flat = vec![4.0; 700];
        assert_eq!(valley_peak_sqrt(&flat, 15, &mut scratch), (2.0, 2.0));
    }

    #[test]
    fn mel_pair_matches_dense_bank() {
        let bank = MelBank::new();
        let pairs: Vec<[f64; 2]> = (0..N_BINS)
            .map(|k| [1.0 + (k as f64 * 0.37).sin(), (k as f64 * 0.011).exp()])
            .collect();
        let (mut a, mut b) = ([0.0; N_MELS], [0.0; N_MELS]);
        bank.apply_pair(&pairs, &mut a, &mut b);
        for m in 0..N_MELS {
            let row = bank.dense_row(m);
            for (lane, got) in [(0, a[m]), (1, b[m])] {
                let want: f64 = row.iter().zip(&pairs).map(|(w, p)| w * p[lane]).sum();
                assert!(
                    (got - want).abs() <= 1e-13 * want.abs(),
                    "band {m} lane {lane}"
                );
            }
        }
    }

    #[test]
    fn dct_by_fft_matches_dense_matrix() {
        let d = dct_matrix();
        for frames in [1, 2, 9] {
            let db: Vec<f64> = (0..frames * N_MELS)
                .map(|i| -80.0 + 60.0 * ((i as f64 * 0.731).sin() + (i as f64 * 0.053).cos()))
                .collect();
            let mut dct = Dct::new(frames);
            let mut y = vec![0.0; frames * N_MFCC];
            dct.apply(&db, &mut y);
            for t in 0..frames {
                let x = &db[t * N_MELS..(t + 1) * N_MELS];
                for k in 0..N_MFCC {
                    let dense: f64 = (0..N_MELS).map(|i| d[k * N_MELS + i] * x[i]).sum();
                    let got = y[t * N_MFCC + k];
                    assert!(
                        (got - dense).abs() <= 1e-12 * dense.abs().max(1.0),
                        "{t} {k}"
                    );
                }
            }
        }
    }

    #[test]
    fn ln_normal_is_within_an_ulp_of_libm() {
        // power_to_db sees max(amin, S) >= 1e-10; sweep from there up to 1e12.
        let mut v: f64 = 1e-10;
        while v < 1e12 {
            for x in [v, v.next_up(), f64::from_bits(v.to_bits() | 0xfff)] {
                let (got, want) = (ln_normal(x), x.ln());
                assert!(
                    (got - want).abs() <= 2.5e-16 * want.abs().max(1e-300),
                    "{x}"
                );
            }
            v *= 1.001_37;
        }
        assert_eq!(ln_normal(1.0), 0.0);
    }

    #[test]
    fn histogram_edges() {
        assert_eq!(histogram_bin(-0.5), 0);
        assert_eq!(histogram_bin(0.499_999), 99);
        assert_eq!(histogram_bin(0.0), 50);
        assert_eq!(tuning_of_bin(50), 0.0);
    }
}
