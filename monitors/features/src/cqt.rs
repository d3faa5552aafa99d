//! `librosa.feature.chroma_cqt` (and so `tonnetz(y=...)`) with the constant-Q transform of librosa 0.11,
//! its 2:1 resampling done by [`CqtResampler`] instead of libsoxr.

use std::f64::consts::PI;
use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use rustfft::FftPlanner;

use crate::halver::SincHalver;
use crate::spectral::{N_CHROMA, N_TONNETZ, hann_periodic};

/// Bins per octave of `chroma_cqt` (librosa >= 0.8).
pub(crate) const BPO: usize = 36;
const N_OCTAVES: usize = 7;
const N_BINS_CQT: usize = BPO * N_OCTAVES;
/// `hop_length` of `chroma_cqt`.
const HOP: usize = 512;
/// `note_to_hz("C1")`.
const C1: f64 = 32.703_195_662_574_83;
/// `window_bandwidth("hann")`.
#[cfg(test)]
const HANN_BANDWIDTH: f64 = 1.500_183_105_468_75;
/// Sample rate after the one early 2:1 downsampling that librosa performs at 44.1 kHz.
const SR_CQT: f64 = 22_050.0;

/// `scipy.signal.firwin(41, 0.5, window=("kaiser", 5.0))`, the filter of `resample_poly(x, 1, 2)`.
/// The taps at even offsets from the centre are zero in exact arithmetic (scipy gives values below
/// 2e-17) and are left out; that changes results by less than 1e-16 relative.
const HALF_BAND: [f64; 11] = [
    -0.001_051_458_772_675_121_5,
    0.002_508_966_812_147_714_6,
    -0.004_894_834_339_287_572,
    0.008_556_559_002_481_406,
    -0.013_989_973_238_435_15,
    0.022_023_120_574_074_614,
    -0.034_340_179_881_744_92,
    0.055_288_283_911_857_02,
    -0.100_930_197_397_733_86,
    0.316_700_345_680_300_75,
    0.500_258_735_298_030_1,
];

/// `librosa.resample(x, orig_sr=2, target_sr=1, res_type="polyphase", scale=True)`:
/// `y[m] = sum_k h[k] x[2m + 20 - k] / sqrt(1/2)`, `ceil(n / 2)` outputs. `pad` is scratch.
pub(crate) fn halve(x: &[f64], pad: &mut Vec<f64>, out: &mut Vec<f64>) {
    const EDGE: usize = 20;
    let n = x.len();
    let m_out = n.div_ceil(2);
    // Zero-extended copy, so that the filter loop needs no bounds logic.
    pad.clear();
    pad.resize(EDGE, 0.0);
    pad.extend_from_slice(x);
    pad.resize(n + 2 * EDGE + 2, 0.0);
    out.clear();
    let norm = 0.5f64.sqrt();
    for m in 0..m_out {
        // Centre of output m in `pad`.
        let w = &pad[2 * m..2 * m + 2 * EDGE + 1];
        // Taps h[k] for k = 1, 3, ..., 19 and their mirror images, then the centre tap k = 20.
        let mut a = 0.0;
        let mut b = 0.0;
        for j in (0..10).step_by(2) {
            let o = 19 - 2 * j;
            a += HALF_BAND[j] * (w[EDGE - o] + w[EDGE + o]);
            let o = 17 - 2 * j;
            b += HALF_BAND[j + 1] * (w[EDGE - o] + w[EDGE + o]);
        }
        out.push((HALF_BAND[10] * w[EDGE] + (a + b)) / norm);
    }
}

/// How the constant-Q transform halves the signal before its first octave and between octaves
/// (librosa's `res_type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CqtResampler {
    /// A 361-tap Kaiser(12) windowed-sinc lowpass, passband to 91.3 % of the output band and
    /// stopband from its Nyquist frequency (edges chosen to match libsoxr HQ, checked against
    /// librosa's output), applied by FFT convolution. Not identical to any librosa option, but the
    /// closest to librosa's default `soxr_hq`: tonnetz within about 2e-4 of default librosa.
    #[default]
    Sinc,
    /// librosa's `res_type="polyphase"` (`scipy.signal.resample_poly`, 41-tap Kaiser(5.0)),
    /// reproduced to 1e-8; tonnetz differs from default librosa by up to a few 1e-3, and by up to
    /// 3e-2 on short windows of swept tones.
    Polyphase,
}

/// One sparse row of an octave's frequency-domain filter basis.
#[derive(Debug, Clone)]
struct Row {
    bins: Vec<u32>,
    vals: Vec<Complex<f64>>,
}

/// The filters of one octave, transformed and sparsified as `__vqt_filter_fft` does.
#[derive(Clone)]
struct Octave {
    n_fft: usize,
    fft: Arc<dyn RealToComplex<f64>>,
    /// `exp(2 pi i m / n_fft)`, to shift one spectrum to another frame start.
    twiddle: Vec<Complex<f64>>,
    rows: Vec<Row>,
    /// Bins that any row uses.
    used: std::ops::Range<usize>,
}

impl std::fmt::Debug for Octave {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Octave")
            .field("n_fft", &self.n_fft)
            .field(
                "nonzeros",
                &self.rows.iter().map(|r| r.bins.len()).sum::<usize>(),
            )
            .finish()
    }
}

/// The whole constant-Q basis for one tuning.
#[derive(Debug, Clone)]
pub(crate) struct CqtBasis {
    octaves: Vec<Octave>,
    /// `1 / sqrt(lengths)` at the post-downsampling rate, per CQT bin (low to high).
    inv_sqrt_len: Vec<f64>,
}

/// `_relative_bandwidth`, from the log2 of the frequencies.
fn relative_bandwidth(freqs: &[f64]) -> Vec<f64> {
    let n = freqs.len();
    let logf: Vec<f64> = freqs.iter().map(|f| f.log2()).collect();
    let mut bpo = vec![0.0; n];
    bpo[0] = 1.0 / (logf[1] - logf[0]);
    bpo[n - 1] = 1.0 / (logf[n - 1] - logf[n - 2]);
    for k in 1..n - 1 {
        bpo[k] = 2.0 / (logf[k + 1] - logf[k - 1]);
    }
    bpo.iter()
        .map(|b| {
            let p = 2f64.powf(2.0 / b);
            (p - 1.0) / (p + 1.0)
        })
        .collect()
}

impl CqtBasis {
    /// Builds the basis for `tuning` (in fractions of a 36-per-octave bin).
    pub(crate) fn new(tuning: f64, planner: &mut RealFftPlanner<f64>) -> Self {
        let fmin = C1 * 2f64.powf(tuning / BPO as f64);
        let mut freqs = Vec::with_capacity(N_BINS_CQT);
        for o in 0..N_OCTAVES {
            for j in 0..BPO {
                let ratio = 2f64.powf((0.0 + j as f64) / BPO as f64);
                freqs.push(2f64.powi(o as i32) * ratio * fmin);
            }
        }
        let alpha = relative_bandwidth(&freqs);
        let inv_sqrt_len = freqs
            .iter()
            .zip(&alpha)
            .map(|(f, a)| 1.0 / ((1.0 / a) * SR_CQT / f).sqrt())
            .collect();
        let mut cplx = FftPlanner::<f64>::new();
        let mut octaves = Vec::with_capacity(N_OCTAVES);
        let mut my_sr = SR_CQT;
        for i in 0..N_OCTAVES {
            let hi = N_BINS_CQT - BPO * i;
            let lo = hi - BPO;
            octaves.push(Self::octave(
                &freqs[lo..hi],
                &alpha[lo..hi],
                my_sr,
                (SR_CQT / my_sr).sqrt(),
                planner,
                &mut cplx,
            ));
            my_sr /= 2.0;
        }
        Self {
            octaves,
            inv_sqrt_len,
        }
    }

    fn octave(
        freqs: &[f64],
        alpha: &[f64],
        sr: f64,
        gain: f64,
        planner: &mut RealFftPlanner<f64>,
        cplx: &mut FftPlanner<f64>,
    ) -> Octave {
        let lengths: Vec<f64> = freqs
            .iter()
            .zip(alpha)
            .map(|(f, a)| (1.0 / a) * sr / f)
            .collect();
        let max_len = lengths.iter().fold(0.0f64, |a, &b| a.max(b));
        let n_fft = 2f64.powf(max_len.log2().ceil()) as usize;
        let fft = cplx.plan_fft_forward(n_fft);
        let mut rows = Vec::with_capacity(freqs.len());
        let mut buf = vec![Complex::new(0.0, 0.0); n_fft];
        for (&ilen, &freq) in lengths.iter().zip(freqs) {
            // filters.wavelet: arange(-ilen // 2, ilen // 2) (floor division), phasor, periodic Hann of
            // the resulting length, L1 normalisation, centred in n_fft, stored as complex64.
            let start = (-ilen / 2.0).floor();
            let stop = (ilen / 2.0).floor();
            let n = (stop - start).ceil() as usize;
            let win = hann_periodic(n);
            let mut sig: Vec<Complex<f64>> = (0..n)
                .map(|j| {
                    let v = start + j as f64;
                    let ang = v * 2.0 * PI * freq / sr;
                    Complex::new(ang.cos(), ang.sin()) * win[j]
                })
                .collect();
            let l1: f64 = sig.iter().map(|c| c.re.hypot(c.im)).sum();
            if l1 >= f64::MIN_POSITIVE {
                for c in &mut sig {
                    *c /= l1;
                }
            }
            buf.iter_mut().for_each(|c| *c = Complex::new(0.0, 0.0));
            let lpad = (n_fft - n) / 2;
            let scale = ilen / n_fft as f64;
            for (j, c) in sig.iter().enumerate() {
                let re = ((c.re as f32) as f64 * scale) as f32;
                let im = ((c.im as f32) as f64 * scale) as f32;
                buf[lpad + j] = Complex::new(re as f64, im as f64);
            }
            fft.process(&mut buf);
            // librosa transforms the complex64 basis in single precision and sparsifies on float32
            // magnitudes; rounding the double-precision transform to f32 reproduces that to an ulp.
            let keep = n_fft / 2 + 1;
            let spec: Vec<Complex<f32>> = buf[..keep]
                .iter()
                .map(|c| Complex::new(c.re as f32, c.im as f32))
                .collect();
            let mags: Vec<f32> = spec.iter().map(|c| c.re.hypot(c.im)).collect();
            let norm: f32 = mags.iter().sum();
            let mut sorted = mags.clone();
            sorted.sort_by(|a, b| a.total_cmp(b));
            let mut cum = 0f32;
            let mut j = 0;
            for (idx, m) in sorted.iter().enumerate() {
                cum += m / norm;
                if cum >= 0.01 {
                    j = idx;
                    break;
                }
            }
            let threshold = sorted[j];
            let mut row = Row {
                bins: Vec::new(),
                vals: Vec::new(),
            };
            for (k, (c, m)) in spec.iter().zip(&mags).enumerate() {
                if *m >= threshold {
                    row.bins.push(k as u32);
                    row.vals.push(Complex::new(c.re as f64, c.im as f64) * gain);
                }
            }
            rows.push(row);
        }
        let twiddle = (0..n_fft)
            .map(|m| {
                let a = 2.0 * PI * m as f64 / n_fft as f64;
                Complex::new(a.cos(), a.sin())
            })
            .collect();
        let first = rows
            .iter()
            .filter_map(|r| r.bins.first())
            .min()
            .copied()
            .unwrap_or(0);
        let last = rows
            .iter()
            .filter_map(|r| r.bins.last())
            .max()
            .copied()
            .unwrap_or(0);
        Octave {
            n_fft,
            fft: planner.plan_fft_forward(n_fft),
            twiddle,
            rows,
            used: first as usize..last as usize + 1,
        }
    }

    /// Largest FFT of any octave.
    fn max_fft(&self) -> usize {
        self.octaves.iter().map(|o| o.n_fft).max().unwrap_or(0)
    }
}

/// Buffers of the constant-Q transform, reused for every window.
#[derive(Debug, Default)]
pub(crate) struct CqtScratch {
    resampler: CqtResampler,
    sinc: Option<SincHalver>,
    y: Vec<f64>,
    pad: Vec<f64>,
    next: Vec<f64>,
    frame: Vec<f64>,
    spec: Vec<Complex<f64>>,
    whole: Vec<Complex<f64>>,
    fft_scratch: Vec<Complex<f64>>,
    /// `|CQT|`, frame-major `[t * 252 + bin]`.
    cqt: Vec<f64>,
}

impl CqtScratch {
    pub(crate) fn new(
        window: usize,
        resampler: CqtResampler,
        planner: &mut RealFftPlanner<f64>,
    ) -> Self {
        let frames = 1 + window / HOP + 1;
        let half = window.div_ceil(2) + 1;
        Self {
            resampler,
            sinc: match resampler {
                CqtResampler::Polyphase => None,
                CqtResampler::Sinc => Some(SincHalver::new(window, N_OCTAVES, planner)),
            },
            y: Vec::with_capacity(half),
            pad: Vec::with_capacity(window + 64),
            next: Vec::with_capacity(half),
            frame: Vec::new(),
            spec: Vec::new(),
            whole: Vec::new(),
            fft_scratch: Vec::new(),
            cqt: vec![0.0; frames * N_BINS_CQT],
        }
    }

    fn fit(&mut self, basis: &CqtBasis) {
        let n = basis.max_fft();
        if self.frame.len() < n {
            self.frame.resize(n, 0.0);
            self.spec.resize(n / 2 + 1, Complex::new(0.0, 0.0));
            self.whole.resize(n / 2 + 1, Complex::new(0.0, 0.0));
        }
        for o in &basis.octaves {
            let s = o.fft.get_scratch_len();
            if self.fft_scratch.len() < s {
                self.fft_scratch.resize(s, Complex::new(0.0, 0.0));
            }
        }
    }
}

/// `|basis · spectrum|` for each sparse row.
fn rows_response(rows: &[Row], spec: &[Complex<f64>], out: &mut [f64]) {
    for (row, o) in rows.iter().zip(out.iter_mut()) {
        // Two partial sums halve the dependency chain.
        let (mut re0, mut im0, mut re1, mut im1) = (0.0, 0.0, 0.0, 0.0);
        let pairs = row.bins.chunks_exact(2).zip(row.vals.chunks_exact(2));
        for (b, v) in pairs {
            let (x0, x1) = (spec[b[0] as usize], spec[b[1] as usize]);
            re0 += v[0].re * x0.re - v[0].im * x0.im;
            im0 += v[0].re * x0.im + v[0].im * x0.re;
            re1 += v[1].re * x1.re - v[1].im * x1.im;
            im1 += v[1].re * x1.im + v[1].im * x1.re;
        }
        if row.bins.len() % 2 == 1 {
            let (b, v) = (row.bins[row.bins.len() - 1], row.vals[row.vals.len() - 1]);
            let x = spec[b as usize];
            re0 += v.re * x.re - v.im * x.im;
            im0 += v.re * x.im + v.im * x.re;
        }
        let (re, im) = (re0 + re1, im0 + im1);
        *o = (re * re + im * im).sqrt();
    }
}

/// Frames of `chroma_cqt` for a window of `len` samples (at least 2).
pub(crate) fn cqt_frames(len: usize) -> usize {
    let mut m = len.div_ceil(2);
    let mut hop = HOP / 2;
    let mut frames = usize::MAX;
    for _ in 0..N_OCTAVES {
        frames = frames.min(1 + m / hop);
        m = m.div_ceil(2);
        hop /= 2;
    }
    frames
}

/// `|cqt(x, sr=44100, hop_length=512, n_bins=252, bins_per_octave=36, res_type="polyphase")|` into
/// `sc.cqt`; returns the frame count.
pub(crate) fn cqt_magnitude(x: &[f64], basis: &CqtBasis, sc: &mut CqtScratch) -> usize {
    sc.fit(basis);
    let frames = cqt_frames(x.len());
    if sc.cqt.len() < frames * N_BINS_CQT {
        sc.cqt.resize(frames * N_BINS_CQT, 0.0);
    }
    // Early downsampling: 44.1 kHz -> 22.05 kHz, hop 512 -> 256.
    sc.halve_input(x);
    let mut hop = HOP / 2;
    for (i, oct) in basis.octaves.iter().enumerate() {
        let n = oct.n_fft;
        let half = (n / 2) as isize;
        let m = sc.y.len();
        let hi = N_BINS_CQT - BPO * i;
        let lo = hi - BPO;
        let mut whole_ready = false;
        for t in 0..frames {
            let start = (t * hop) as isize - half;
            let contains_all = start <= 0 && start + n as isize >= m as isize;
            let out = &mut sc.cqt[t * N_BINS_CQT..(t + 1) * N_BINS_CQT];
            if contains_all {
                // Every sample lies in this frame: its spectrum is that of the signal placed at 0,
                // shifted in phase by the frame start, so one transform serves all such frames.
                if !whole_ready {
                    sc.frame[..n].iter_mut().for_each(|v| *v = 0.0);
                    sc.frame[..m].copy_from_slice(&sc.y);
                    let _ = oct.fft.process_with_scratch(
                        &mut sc.frame[..n],
                        &mut sc.whole[..n / 2 + 1],
                        &mut sc.fft_scratch,
                    );
                    whole_ready = true;
                }
                let shift = start.rem_euclid(n as isize) as usize;
                let mask = n - 1;
                for b in oct.used.clone() {
                    sc.spec[b] = sc.whole[b] * oct.twiddle[(b * shift) & mask];
                }
                rows_response(&oct.rows, &sc.spec, &mut out[lo..hi]);
            } else {
                // Frame samples [start, start + n) of the zero-extended signal.
                let first = start.max(0) as usize;
                let last = ((start + n as isize).max(0) as usize).min(m);
                let frame = &mut sc.frame[..n];
                frame.iter_mut().for_each(|v| *v = 0.0);
                if first < last {
                    let off = (first as isize - start) as usize;
                    frame[off..off + (last - first)].copy_from_slice(&sc.y[first..last]);
                }
                let _ = oct.fft.process_with_scratch(
                    &mut sc.frame[..n],
                    &mut sc.spec[..n / 2 + 1],
                    &mut sc.fft_scratch,
                );
                rows_response(&oct.rows, &sc.spec, &mut out[lo..hi]);
            }
        }
        if i + 1 < N_OCTAVES {
            hop /= 2;
            sc.halve_y();
        }
    }
    for t in 0..frames {
        for (v, s) in sc.cqt[t * N_BINS_CQT..(t + 1) * N_BINS_CQT]
            .iter_mut()
            .zip(&basis.inv_sqrt_len)
        {
            *v *= s;
        }
    }
    frames
}

/// `chroma_cqt` of one frame of `|CQT|`: `cq_to_chroma(252, bins_per_octave=36)` (each class sums
/// its three bins, centred, over 7 octaves), then the max-normalisation of `norm=inf`.
pub(crate) fn chroma_from_cqt(c: &[f64], out: &mut [f64]) {
    for (cls, o) in out.iter_mut().enumerate().take(N_CHROMA) {
        let mut s = 0.0;
        for oct in 0..N_OCTAVES {
            let base = oct * BPO;
            for d in [BPO - 1, 0, 1] {
                s += c[base + (3 * cls + d) % BPO];
            }
        }
        *o = s;
    }
    normalize_max(out);
}

/// `util.normalize(x, norm=inf)`: divide by the largest magnitude unless it is below `tiny`.
pub(crate) fn normalize_max(x: &mut [f64]) {
    let m = x.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    if m >= f64::MIN_POSITIVE {
        x.iter_mut().for_each(|v| *v /= m);
    }
}

/// The tonnetz projection (`phi` of `librosa.feature.tonnetz`), 6 × 12 row-major.
pub(crate) fn tonnetz_matrix() -> [[f64; N_CHROMA]; N_TONNETZ] {
    let scale = [
        7.0 / 6.0,
        7.0 / 6.0,
        3.0 / 2.0,
        3.0 / 2.0,
        2.0 / 3.0,
        2.0 / 3.0,
    ];
    let r = [1.0, 1.0, 1.0, 1.0, 0.5, 0.5];
    let dim_map = crate::spectral::linspace_open(0.0, 12.0, N_CHROMA);
    let mut phi = [[0.0; N_CHROMA]; N_TONNETZ];
    for p in 0..N_TONNETZ {
        for c in 0..N_CHROMA {
            let mut v = scale[p] * dim_map[c];
            if p % 2 == 0 {
                v -= 0.5;
            }
            phi[p][c] = r[p] * (PI * v).cos();
        }
    }
    phi
}

/// Tonnetz of one chroma frame: L1-normalise (unless below `tiny`), then project.
pub(crate) fn tonnetz(phi: &[[f64; N_CHROMA]; N_TONNETZ], chroma: &[f64], out: &mut [f64]) {
    let l1: f64 = chroma.iter().map(|v| v.abs()).sum();
    let d = if l1 >= f64::MIN_POSITIVE { l1 } else { 1.0 };
    for (row, o) in phi.iter().zip(out.iter_mut()) {
        *o = row.iter().zip(chroma).map(|(p, c)| p * (c / d)).sum();
    }
}

impl CqtScratch {
    /// Early downsampling of the window into `y`.
    fn halve_input(&mut self, x: &[f64]) {
        match (&mut self.sinc, self.resampler) {
            (Some(h), CqtResampler::Sinc) => h.halve(x, &mut self.y),
            _ => halve(x, &mut self.pad, &mut self.y),
        }
    }

    /// The next octave's signal from `y`.
    fn halve_y(&mut self) {
        match (&mut self.sinc, self.resampler) {
            (Some(h), CqtResampler::Sinc) => h.halve(&self.y, &mut self.next),
            _ => halve(&self.y, &mut self.pad, &mut self.next),
        }
        std::mem::swap(&mut self.y, &mut self.next);
    }

    /// `|CQT|` of frame `t` (252 bins, low to high) after [`cqt_magnitude`].
    pub(crate) fn cqt_frame(&self, t: usize) -> &[f64] {
        &self.cqt[t * N_BINS_CQT..(t + 1) * N_BINS_CQT]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_band_has_unit_gain() {
        let s: f64 = HALF_BAND[10] + 2.0 * HALF_BAND[..10].iter().sum::<f64>();
        assert!((s - 1.0).abs() < 1e-15, "{s}");
    }

    #[test]
    fn librosa_downsamples_once_before_the_first_octave() {
        // __early_downsample_count at 44.1 kHz, hop 512, 7 octaves of 36 bins, for any tuning.
        for tuning in [-0.5, 0.0, 0.49] {
            let fmin = C1 * 2f64.powf(tuning / BPO as f64);
            let freqs: Vec<f64> = (0..N_BINS_CQT)
                .map(|k| {
                    2f64.powi((k / BPO) as i32) * 2f64.powf((k % BPO) as f64 / BPO as f64) * fmin
                })
                .collect();
            let alpha = relative_bandwidth(&freqs);
            let cutoff = freqs
                .iter()
                .zip(&alpha)
                .map(|(f, a)| f * (1.0 + 0.5 * HANN_BANDWIDTH / (1.0 / a)))
                .fold(0.0, f64::max);
            let count1 = ((22_050.0 / cutoff).log2().ceil() as i64 - 1 - 1).max(0);
            let count2 = (HOP.trailing_zeros() as i64 - N_OCTAVES as i64 + 1).max(0);
            assert_eq!(count1.min(count2), 1);
        }
    }

    #[test]
    fn frames_of_a_tenth_of_a_second() {
        assert_eq!(cqt_frames(4410), 9);
    }
}
