//! Force-gradient onsets, and moving a coarse label boundary onto the nearest detected event.
//!
//! A stiff contact (the knife striking the board, a tong closing on food) makes the force climb much
//! faster than cutting or free motion does, so the first sample where the force's slope passes a
//! threshold marks the contact's onset more sharply than a level threshold, which fires only once
//! the force has built up. This is the offline counterpart of the `force.gradient` monitor in
//! `sous-monitors-force`, with the same fit (a least-squares line over a trailing window) so that
//! labels and the live detector agree on what an onset is.

use crate::Error;

/// Parameters of [`onsets`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradientParams {
    /// Samples per second of the signal (Hz): 1000 for the arm's 1 kHz state, about 100 for the
    /// wrench estimate.
    pub sample_rate: f64,
    /// Threshold on the fitted slope (signal units per second, N/s for a force); an onset needs
    /// the slope strictly above it.
    pub slope: f64,
    /// Length of the trailing window the slope is fitted over (s); it must span at least two
    /// samples. Longer windows smooth noise but add up to one window of lag on a ramp.
    pub window: f64,
    /// The signal itself must be at least this at the onset sample (signal units), so a quick
    /// wiggle on a quiet, baseline-subtracted signal never counts.
    pub min_level: f64,
}

impl GradientParams {
    /// Checks the parameters and returns the window's length in samples.
    pub fn window_samples(&self) -> Result<usize, Error> {
        let invalid = |name, value, requirement| Error::InvalidGradient {
            name,
            value,
            requirement,
        };
        if !(self.sample_rate.is_finite() && self.sample_rate > 0.0) {
            return Err(invalid(
                "sample_rate",
                self.sample_rate,
                "it must be finite and positive",
            ));
        }
        if !(self.slope.is_finite() && self.slope >= 0.0) {
            return Err(invalid("slope", self.slope, "it must be finite and ≥ 0"));
        }
        if !self.min_level.is_finite() {
            return Err(invalid("min_level", self.min_level, "it must be finite"));
        }
        let samples = self.window * self.sample_rate;
        // The upper bound only keeps the cast below meaningful; no recording is that long.
        if !(samples.is_finite() && (1.5..=1e12).contains(&samples)) {
            return Err(invalid(
                "window",
                self.window,
                "it must span at least 2 samples at the sample rate",
            ));
        }
        Ok(samples.round() as usize)
    }
}

/// Indices where the fitted slope first rises above the threshold with the signal at or above
/// `min_level`: one onset per rise, re-armed once the slope falls back to the threshold or below.
///
/// The slope at sample i is fitted over samples i − w + 1..=i (w = the window in samples), so an
/// onset is never reported before the force starts to climb: on a step it is the step's first
/// sample, on a ramp it comes at most one window late. Samples before the first full window have
/// no slope. A falling signal (a force that drops on contact) is handled by negating it.
pub fn onsets(signal: &[f64], params: &GradientParams) -> Result<Vec<usize>, Error> {
    let w = params.window_samples()?;
    if let Some((index, &value)) = signal.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::NonFiniteSample { index, value });
    }
    let mut found = Vec::new();
    let mut armed = true;
    for i in w.saturating_sub(1)..signal.len() {
        let slope = fitted_slope(&signal[i + 1 - w..=i], params.sample_rate);
        if slope <= params.slope {
            armed = true;
        } else if armed && signal[i] >= params.min_level {
            found.push(i);
            armed = false;
        }
    }
    Ok(found)
}

/// Least-squares slope of equally spaced samples (units per second).
///
/// With the sample times centred on the window's middle, Σ(k − k̄) = 0 and the slope is
/// Σ(k − k̄)·v_k / Σ(k − k̄)², where Σ(k − k̄)² = w(w² − 1)/12. Each window is summed afresh: a
/// running sum would be O(1) per sample but drifts over a long recording, and w is small.
fn fitted_slope(window: &[f64], sample_rate: f64) -> f64 {
    let w = window.len() as f64;
    let mid = (w - 1.0) / 2.0;
    let num: f64 = window
        .iter()
        .enumerate()
        .map(|(k, v)| (k as f64 - mid) * v)
        .sum();
    num / (w * (w * w - 1.0) / 12.0) * sample_rate
}

/// Moves a coarse label boundary (the sample where the executing skill changed) to the nearest
/// candidate within `search_window` samples either side, or `None` when there is none.
///
/// The candidates are detected event samples: [`crate::Changepoint::start`] values and
/// [`onsets`], in any order. The skill switches when the robot *decides* the event happened, a
/// little after the sensors show it; labelling the learned monitors from the sensors' own boundary
/// keeps that latency out of their training data. A tie between an earlier and a later candidate
/// goes to the earlier one, the side the physical event lies on.
pub fn refine_boundary(
    coarse: usize,
    search_window: usize,
    candidates: impl IntoIterator<Item = usize>,
) -> Option<usize> {
    candidates
        .into_iter()
        .filter(|&c| c.abs_diff(coarse) <= search_window)
        .min_by_key(|&c| (c.abs_diff(coarse), c))
}

#[cfg(test)]
mod tests {
    use super::*;

    const RATE: f64 = 1000.0;

    fn params(slope: f64, window: f64, min_level: f64) -> GradientParams {
        GradientParams {
            sample_rate: RATE,
            slope,
            window,
            min_level,
        }
    }

    /// Zero-mean noise, uniform in ±amplitude, from a fixed xorshift64 sequence.
    fn noise(n: usize, amplitude: f64, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                amplitude * (2.0 * (s >> 11) as f64 / (1u64 << 53) as f64 - 1.0)
            })
            .collect()
    }

    fn step(n: usize, at: usize, height: f64) -> Vec<f64> {
        (0..n).map(|i| if i < at { 0.0 } else { height }).collect()
    }

    #[test]
    fn fitted_slope_of_a_line_is_exact() {
        let line: Vec<f64> = (0..7).map(|k| 3.0 + 0.25 * k as f64).collect();
        assert!((fitted_slope(&line, RATE) - 250.0).abs() < 1e-9);
    }

    #[test]
    fn a_step_is_found_at_its_first_sample() {
        // A 10 N step seen through a 10-sample window: the first fit containing it has slope
        // 6h/(w(w + 1))·rate ≈ 545 N/s, above 100 N/s.
        let got = onsets(&step(1000, 500, 10.0), &params(100.0, 0.01, 1.0)).unwrap();
        assert_eq!(got, [500]);
    }

    #[test]
    fn a_ramp_is_found_within_one_window_and_a_slow_one_not_at_all() {
        // 200 N/s from sample 300, threshold 100 N/s, 20-sample window.
        let ramp = |rate_n_per_s: f64| -> Vec<f64> {
            (0..1000)
                .map(|i| (i as f64 - 300.0).max(0.0) * rate_n_per_s / RATE)
                .collect()
        };
        let got = onsets(&ramp(200.0), &params(100.0, 0.02, 0.0)).unwrap();
        assert_eq!(got.len(), 1, "{got:?}");
        assert!((301..320).contains(&got[0]), "{got:?}");
        // Cutting-speed rise (50 N/s) stays below the threshold however long it lasts.
        assert!(
            onsets(&ramp(50.0), &params(100.0, 0.02, 0.0))
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn noise_alone_gives_nothing_and_noise_on_a_step_gives_the_step() {
        // ±0.1 N uniform noise over a 30-sample fit: slope s.d. ≈ 0.058·1000·√(12/26970) ≈ 1.2 N/s.
        let quiet = noise(5000, 0.1, 0x9e37_79b9_7f4a_7c15);
        assert!(onsets(&quiet, &params(20.0, 0.03, 0.0)).unwrap().is_empty());
        let stepped: Vec<f64> = quiet
            .iter()
            .zip(step(5000, 2500, 5.0))
            .map(|(n, s)| n + s)
            .collect();
        let got = onsets(&stepped, &params(20.0, 0.03, 1.0)).unwrap();
        assert_eq!(got, [2500]);
    }

    #[test]
    fn min_level_gates_and_each_rise_rearms() {
        // Two rises of 4 N each, a quiet stretch between them.
        let mut signal = step(600, 100, 4.0);
        for v in &mut signal[400..] {
            *v += 4.0;
        }
        assert_eq!(
            onsets(&signal, &params(100.0, 0.01, 0.0)).unwrap(),
            [100, 400]
        );
        // Only the second rise reaches 5 N.
        assert_eq!(onsets(&signal, &params(100.0, 0.01, 5.0)).unwrap(), [400]);
    }

    #[test]
    fn bad_parameters_and_samples_are_rejected() {
        let name_of = |p: GradientParams| match onsets(&[0.0; 10], &p) {
            Err(Error::InvalidGradient { name, .. }) => name,
            other => panic!("expected InvalidGradient, got {other:?}"),
        };
        let good = params(100.0, 0.01, 0.0);
        assert_eq!(
            name_of(GradientParams {
                sample_rate: 0.0,
                ..good
            }),
            "sample_rate"
        );
        assert_eq!(
            name_of(GradientParams {
                slope: f64::NAN,
                ..good
            }),
            "slope"
        );
        assert_eq!(
            name_of(GradientParams {
                window: 0.001,
                ..good
            }),
            "window"
        );
        assert_eq!(
            name_of(GradientParams {
                min_level: f64::INFINITY,
                ..good
            }),
            "min_level"
        );
        let err = onsets(&[0.0, 1.0, f64::NAN], &good).unwrap_err();
        assert!(matches!(err, Error::NonFiniteSample { index: 2, .. }));
    }

    #[test]
    fn a_signal_shorter_than_the_window_has_no_onsets() {
        assert!(
            onsets(&[0.0, 100.0], &params(1.0, 0.01, 0.0))
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn refine_boundary_takes_the_nearest_candidate_in_the_window() {
        let candidates = [100, 205, 300];
        assert_eq!(refine_boundary(210, 10, candidates), Some(205));
        assert_eq!(refine_boundary(250, 20, candidates), None);
        assert_eq!(refine_boundary(200, 5, [205, 195]), Some(195));
        assert_eq!(refine_boundary(3, 10, [0, 20]), Some(0));
        assert_eq!(refine_boundary(300, 0, candidates), Some(300));
        assert_eq!(refine_boundary(50, 1000, []), None);
    }
}
