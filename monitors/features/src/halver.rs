//! A sharp 2:1 decimator for the constant-Q transform, close to libsoxr's "HQ" response.

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};

/// Taps of the lowpass (odd, so that it is centred on a sample).
pub(crate) const TAPS: usize = 361;
const DELAY: usize = (TAPS - 1) / 2;
/// Cutoff relative to the input Nyquist frequency: halfway between a passband end at 91.3 % of the
/// output band (where libsoxr's high-quality setting ends its passband, as librosa's output
/// confirms: other edges match it less well) and the output Nyquist frequency.
const CUTOFF: f64 = 0.5 * (0.913 + 1.0) * 0.5;
/// Kaiser window parameter (about 120 dB of stopband rejection).
const BETA: f64 = 12.0;

/// Modified Bessel function of the first kind, order 0 (power series; fine for the betas used here).
fn bessel_i0(x: f64) -> f64 {
    let q = x * x / 4.0;
    let mut term = 1.0;
    let mut sum = 1.0;
    for k in 1..200 {
        term *= q / (k * k) as f64;
        sum += term;
        if term < sum * 1e-17 {
            break;
        }
    }
    sum
}

/// The windowed-sinc lowpass (`scipy.signal.firwin(361, 0.47825, window=("kaiser", 12.0))` up to
/// rounding), unit gain at DC.
pub(crate) fn lowpass() -> Vec<f64> {
    let m = (TAPS - 1) as f64;
    let mut h: Vec<f64> = (0..TAPS)
        .map(|k| {
            let t = k as f64 - m / 2.0;
            let x = CUTOFF * t;
            let sinc = if x == 0.0 {
                1.0
            } else {
                (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
            };
            let r = 2.0 * k as f64 / m - 1.0;
            let w = bessel_i0(BETA * (1.0 - r * r).max(0.0).sqrt()) / bessel_i0(BETA);
            CUTOFF * sinc * w
        })
        .collect();
    let s: f64 = h.iter().sum();
    h.iter_mut().for_each(|v| *v /= s);
    h
}

/// One FFT size of the fast convolution, with the spectra of the even and odd taps at that size.
struct Size {
    n: usize,
    fwd: Arc<dyn RealToComplex<f64>>,
    inv: Arc<dyn ComplexToReal<f64>>,
    even: Vec<Complex<f64>>,
    odd: Vec<Complex<f64>>,
}

/// Halves a signal: lowpass, keep every other sample (delay compensated), scale by `1/sqrt(1/2)` as
/// librosa's `resample(..., scale=True)` does.
///
/// Computed at the output rate: with `xe`, `xo` the even and odd samples and `he`, `ho` the even and
/// odd taps, `y[m] = (he * xe)[m + 90] + (ho * xo)[m + 89]`, two half-length convolutions by FFT
/// that share one inverse transform. Plans and buffers are made for the signal lengths of one window
/// length, so halving does not allocate.
pub(crate) struct SincHalver {
    sizes: Vec<Size>,
    buf_e: Vec<f64>,
    buf_o: Vec<f64>,
    spec_e: Vec<Complex<f64>>,
    spec_o: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl std::fmt::Debug for SincHalver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SincHalver")
            .field("taps", &TAPS)
            .field("sizes", &self.sizes.iter().map(|s| s.n).collect::<Vec<_>>())
            .finish()
    }
}

/// Taps of each polyphase branch (the odd branch is delayed by one to align with the even one).
const BRANCH: usize = TAPS.div_ceil(2);

/// Transform length for an input of `len` samples: no wrap-around of the half-rate convolutions,
/// rounded up to an even 2^a 3^b 5^c, which rustfft transforms about as fast per point as a power
/// of two.
fn fft_size(len: usize) -> usize {
    let min = len.div_ceil(2) + BRANCH;
    (min..)
        .find(|&n| {
            let mut m = n;
            if m % 2 != 0 {
                return false;
            }
            for p in [2, 3, 5] {
                while m % p == 0 {
                    m /= p;
                }
            }
            m == 1
        })
        .unwrap_or(min.next_power_of_two())
}

impl SincHalver {
    /// A halver for the successive lengths `window, ceil(window / 2), …` (`levels` of them).
    pub(crate) fn new(window: usize, levels: usize, planner: &mut RealFftPlanner<f64>) -> Self {
        let h = lowpass();
        let mut sizes: Vec<Size> = Vec::new();
        let mut len = window;
        for _ in 0..levels {
            let n = fft_size(len);
            if !sizes.iter().any(|s| s.n == n) {
                let fwd = planner.plan_fft_forward(n);
                let inv = planner.plan_fft_inverse(n);
                // Fold in the inverse transform's 1/n and librosa's scale=True gain.
                let g = 1.0 / (n as f64 * 0.5f64.sqrt());
                let spectrum = |taps: &mut dyn Iterator<Item = f64>| {
                    let mut pad = vec![0.0; n];
                    for (p, t) in pad.iter_mut().zip(taps) {
                        *p = t * g;
                    }
                    let mut out = fwd.make_output_vec();
                    let _ = fwd.process(&mut pad, &mut out);
                    out
                };
                let even = spectrum(&mut h.iter().step_by(2).copied());
                let odd =
                    spectrum(&mut std::iter::once(0.0).chain(h.iter().skip(1).step_by(2).copied()));
                sizes.push(Size {
                    n,
                    fwd: fwd.clone(),
                    inv,
                    even,
                    odd,
                });
            }
            len = len.div_ceil(2);
        }
        let n_max = sizes.iter().map(|s| s.n).max().unwrap_or(0);
        let scratch_len = sizes
            .iter()
            .map(|s| s.fwd.get_scratch_len().max(s.inv.get_scratch_len()))
            .max()
            .unwrap_or(0);
        Self {
            sizes,
            buf_e: vec![0.0; n_max],
            buf_o: vec![0.0; n_max],
            spec_e: vec![Complex::new(0.0, 0.0); n_max / 2 + 1],
            spec_o: vec![Complex::new(0.0, 0.0); n_max / 2 + 1],
            scratch: vec![Complex::new(0.0, 0.0); scratch_len],
        }
    }

    /// `out = ceil(len / 2)` samples of the halved `x`.
    pub(crate) fn halve(&mut self, x: &[f64], out: &mut Vec<f64>) {
        out.clear();
        let need = fft_size(x.len());
        let Some(size) = self.sizes.iter().find(|s| s.n == need) else {
            return;
        };
        let n = size.n;
        let half = x.len().div_ceil(2);
        let (be, bo) = (&mut self.buf_e[..n], &mut self.buf_o[..n]);
        be.iter_mut().for_each(|v| *v = 0.0);
        bo.iter_mut().for_each(|v| *v = 0.0);
        for (i, pair) in x.chunks(2).enumerate() {
            be[i] = pair[0];
            if let Some(&o) = pair.get(1) {
                bo[i] = o;
            }
        }
        let (se, so) = (&mut self.spec_e[..n / 2 + 1], &mut self.spec_o[..n / 2 + 1]);
        let _ = size.fwd.process_with_scratch(be, se, &mut self.scratch);
        let _ = size.fwd.process_with_scratch(bo, so, &mut self.scratch);
        for (((e, o), he), ho) in se.iter_mut().zip(so.iter()).zip(&size.even).zip(&size.odd) {
            *e = *e * he + o * ho;
        }
        // Real signals and filters: the DC and Nyquist bins are real up to rounding.
        se[0].im = 0.0;
        se[n / 2].im = 0.0;
        let _ = size.inv.process_with_scratch(se, be, &mut self.scratch);
        out.extend_from_slice(&be[DELAY / 2..DELAY / 2 + half]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lowpass_passes_dc_and_stops_the_upper_half() {
        let h = lowpass();
        let gain = |f: f64| {
            let (mut re, mut im) = (0.0, 0.0);
            for (k, v) in h.iter().enumerate() {
                let a = -2.0 * std::f64::consts::PI * f * k as f64;
                re += v * a.cos();
                im += v * a.sin();
            }
            (re * re + im * im).sqrt()
        };
        assert!((gain(0.0) - 1.0).abs() < 1e-12);
        // Passband (91.3 % of the output band) within 1e-5, stopband from the output Nyquist.
        assert!((gain(0.25 * 0.9) - 1.0).abs() < 1e-5, "{}", gain(0.225));
        assert!(gain(0.25 * 1.02) < 1e-5, "{}", gain(0.255));
    }

    #[test]
    fn halving_by_fft_equals_direct_convolution() {
        let x: Vec<f64> = (0..1000)
            .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
            .collect();
        let mut planner = RealFftPlanner::new();
        let mut hv = SincHalver::new(1000, 1, &mut planner);
        let mut out = Vec::new();
        hv.halve(&x, &mut out);
        let h = lowpass();
        assert_eq!(out.len(), 500);
        for m in [0usize, 1, 250, 499] {
            let mut acc = 0.0;
            for (k, hk) in h.iter().enumerate() {
                let i = 2 * m as isize + DELAY as isize - k as isize;
                if i >= 0 && (i as usize) < x.len() {
                    acc += hk * x[i as usize];
                }
            }
            assert!((out[m] - acc / 0.5f64.sqrt()).abs() < 1e-12, "m {m}");
        }
    }
}
