//! Cutting a running episode into windows: the streaming extractor the learned monitors use, fed
//! cycle by cycle, with what the robot was doing and what the simulator knows beside each window.

use crate::window::{MICS, WindowRow};
use sous_api::ContactState;
use sous_features::{FeatureError, StreamConfig, StreamingExtractor};
use std::collections::VecDeque;

/// The paper's window (s).
pub const PAPER_WINDOW_S: f64 = 0.1;
/// The wrench rate of the paper's force features (Hz): its last ten samples span one window.
pub const WRENCH_RATE_HZ: f64 = 100.0;

/// Why an episode could not be windowed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EpisodeError {
    /// The window or hop does not fit the audio.
    #[error("window {window_s} s with hop {hop_s} s at {rate} Hz: {reason}")]
    Timing {
        /// Window (s).
        window_s: f64,
        /// Hop (s).
        hop_s: f64,
        /// Audio rate (Hz).
        rate: f64,
        /// What is wrong.
        reason: &'static str,
    },
    /// The robot has other than the paper's four microphones.
    #[error("the features need {MICS} microphones; the robot has {0}")]
    Microphones(usize),
    /// The features could not be computed (a non-finite sample).
    #[error(transparent)]
    Features(#[from] FeatureError),
}

/// What an episode is, written into each of its rows.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeInfo {
    /// The collection protocol.
    pub protocol: String,
    /// The food on the board (empty for the board protocols, which run without one).
    pub food: String,
    /// The simulator seed.
    pub seed: u64,
    /// The food's catalog φ (cm): φ_x, φ_z.
    pub phi_cm: [f32; 2],
}

impl EpisodeInfo {
    /// The episode's name: `protocol/food/seed` (`protocol/-/seed` without a food).
    pub fn name(&self) -> String {
        let food = if self.food.is_empty() {
            "-"
        } else {
            &self.food
        };
        format!("{}/{food}/{}", self.protocol, self.seed)
    }
}

/// One control cycle of an episode, as the windower needs it.
#[derive(Debug, Clone, Copy)]
pub struct CycleData<'a> {
    /// Time since the episode began (s).
    pub t: f64,
    /// New audio since the last cycle, interleaved over the microphones.
    pub audio: &'a [f32],
    /// The knife's latest wrench `[fx, fy, fz, tx, ty, tz]` (N, Nm), world frame.
    pub wrench: [f64; 6],
    /// When that wrench was sampled (s since the episode began).
    pub wrench_t: f64,
    /// The knife arm's running skill (node kind), empty when none.
    pub skill: &'a str,
    /// When that skill started (s since the episode began).
    pub skill_since: f64,
    /// The simulator's true contact state, when it has one.
    pub truth: Option<ContactState>,
}

/// Window and hop of a windower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Windowing {
    /// Window length (s); the paper's 0.1 s.
    pub window_s: f64,
    /// Hop between window ends (s): 0.01 for a 100 Hz monitor, 0.1 for the paper's non-overlapping
    /// windows.
    pub hop_s: f64,
}

impl Default for Windowing {
    fn default() -> Self {
        Windowing {
            window_s: PAPER_WINDOW_S,
            hop_s: 0.01,
        }
    }
}

#[derive(Debug, Clone)]
struct CycleRecord {
    t: f64,
    truth: Option<ContactState>,
}

/// Cuts one episode into rows as it runs.
#[derive(Debug)]
pub struct Windower {
    info: EpisodeInfo,
    name: String,
    rate: f64,
    windowing: Windowing,
    extractor: StreamingExtractor,
    /// The last window's samples per microphone, for the loudness columns.
    rings: Vec<VecDeque<f32>>,
    window_samples: usize,
    cycles: VecDeque<CycleRecord>,
    next_wrench_t: f64,
    rows: Vec<WindowRow>,
    scratch: Vec<f64>,
}

impl Windower {
    /// A windower for an episode recorded at `audio_rate` Hz on `channels` microphones.
    pub fn new(
        info: EpisodeInfo,
        windowing: Windowing,
        audio_rate: f64,
        channels: usize,
    ) -> Result<Self, EpisodeError> {
        let timing = |reason| EpisodeError::Timing {
            window_s: windowing.window_s,
            hop_s: windowing.hop_s,
            rate: audio_rate,
            reason,
        };
        if channels != MICS {
            return Err(EpisodeError::Microphones(channels));
        }
        if !(audio_rate.is_finite() && audio_rate >= 1000.0) {
            return Err(timing("the audio rate must be at least 1 kHz"));
        }
        if !(windowing.window_s.is_finite() && (0.02..=1.0).contains(&windowing.window_s)) {
            return Err(timing("the window must be 0.02 to 1 s"));
        }
        if !(windowing.hop_s.is_finite() && windowing.hop_s > 0.0) {
            return Err(timing("the hop must be above 0"));
        }
        let window = (windowing.window_s * audio_rate).round() as usize;
        let hop = (windowing.hop_s * audio_rate).round() as usize;
        if hop == 0 || hop > window {
            return Err(timing(
                "the hop must be at least one sample and at most the window",
            ));
        }
        let extractor = StreamingExtractor::new(StreamConfig {
            window,
            hop,
            channels,
            ..StreamConfig::PAPER_100HZ
        })?;
        Ok(Windower {
            name: info.name(),
            info,
            rate: audio_rate,
            windowing,
            extractor,
            rings: vec![VecDeque::with_capacity(window + 1); channels],
            window_samples: window,
            cycles: VecDeque::new(),
            next_wrench_t: 0.0,
            rows: Vec::new(),
            scratch: Vec::new(),
        })
    }

    /// Adds one control cycle; every window its audio completes becomes a row.
    pub fn cycle(&mut self, c: &CycleData<'_>) -> Result<(), EpisodeError> {
        if c.wrench_t + 1e-9 >= self.next_wrench_t {
            self.extractor.push_wrench(c.wrench);
            // On the 100 Hz grid, whatever the robot's wrench rate.
            self.next_wrench_t =
                (self.next_wrench_t + 1.0 / WRENCH_RATE_HZ).max(c.wrench_t + 0.5 / WRENCH_RATE_HZ);
        }
        self.cycles.push_back(CycleRecord {
            t: c.t,
            truth: c.truth,
        });
        let keep_from = c.t - self.windowing.window_s - 0.01;
        while self.cycles.front().is_some_and(|r| r.t < keep_from) {
            self.cycles.pop_front();
        }
        self.scratch.clear();
        self.scratch.extend(c.audio.iter().map(|&v| f64::from(v)));
        let channels = self.rings.len();
        let Self {
            extractor,
            rings,
            rows,
            cycles,
            info,
            name,
            rate,
            window_samples,
            windowing,
            ..
        } = self;
        let mut pending: Vec<(u64, Vec<f32>, [f32; MICS])> = Vec::new();
        // The audio is pushed a frame at a time, so that the loudness rings hold exactly the
        // samples of the window that frame completes.
        for frame in self.scratch.chunks_exact(channels) {
            for (ring, &v) in rings.iter_mut().zip(frame) {
                ring.push_back(v as f32);
                if ring.len() > *window_samples {
                    ring.pop_front();
                }
            }
            extractor.push_audio(frame, |w| {
                let mut rms = [0.0f32; MICS];
                for (r, ring) in rms.iter_mut().zip(rings.iter()) {
                    let sum: f64 = ring.iter().map(|&v| f64::from(v) * f64::from(v)).sum();
                    *r = (sum / ring.len().max(1) as f64).sqrt() as f32;
                }
                pending.push((
                    w.end_sample,
                    w.features.iter().map(|&v| v as f32).collect(),
                    rms,
                ));
            })?;
        }
        for (end_sample, features, audio_rms) in pending {
            let t_end = end_sample as f64 / *rate;
            let t_start = t_end - windowing.window_s;
            let (truth, truth_fraction) = majority(cycles, t_start, t_end);
            rows.push(WindowRow {
                episode: name.clone(),
                protocol: info.protocol.clone(),
                food: info.food.clone(),
                seed: info.seed,
                index: rows.len() as u32,
                t_start,
                t_end,
                skill: c.skill.to_string(),
                skill_t: (t_end - c.skill_since).max(0.0),
                truth: truth.map(|s| s.name().to_string()).unwrap_or_default(),
                truth_fraction,
                label: String::new(),
                phi_x_cm: info.phi_cm[0],
                phi_z_cm: info.phi_cm[1],
                force_z: c.wrench[2] as f32,
                force_norm: (c.wrench[0].powi(2) + c.wrench[1].powi(2) + c.wrench[2].powi(2)).sqrt()
                    as f32,
                audio_rms,
                features,
            });
        }
        Ok(())
    }

    /// The rows so far.
    pub fn rows(&self) -> &[WindowRow] {
        &self.rows
    }

    /// The episode's rows.
    pub fn finish(self) -> Vec<WindowRow> {
        self.rows
    }
}

/// The state that covers most cycles in `(t_start, t_end]`, and the fraction it covers.
fn majority(
    cycles: &VecDeque<CycleRecord>,
    t_start: f64,
    t_end: f64,
) -> (Option<ContactState>, f32) {
    let mut counts = [0usize; ContactState::ALL.len()];
    let mut total = 0usize;
    for r in cycles
        .iter()
        .filter(|r| r.t > t_start && r.t <= t_end + 1e-9)
    {
        if let Some(s) = r.truth
            && let Some(i) = ContactState::ALL.iter().position(|x| *x == s)
        {
            counts[i] += 1;
            total += 1;
        }
    }
    // Ties go to the state listed first, so the choice does not depend on the cycles' order.
    let Some((i, n)) = counts
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))
    else {
        return (None, 0.0);
    };
    if total == 0 {
        return (None, 0.0);
    }
    (Some(ContactState::ALL[i]), *n as f32 / total as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info() -> EpisodeInfo {
        EpisodeInfo {
            protocol: "food_hits".into(),
            food: "kiwi".into(),
            seed: 3,
            phi_cm: [1.5, -0.5],
        }
    }

    /// One second at 1 kHz: 44.1 audio frames a cycle (44 or 45), in the air for 0.6 s, then on
    /// the food.
    fn windows(windowing: Windowing) -> Vec<WindowRow> {
        let mut w = Windower::new(info(), windowing, 44_100.0, MICS).unwrap();
        let mut sent = 0usize;
        for k in 1..=1000 {
            let t = k as f64 / 1000.0;
            let frames = (t * 44_100.0).round() as usize - sent;
            let audio: Vec<f32> = (0..frames * MICS)
                .map(|i| (0.01 * ((sent * MICS + i) as f32 * 0.37).sin()) * (1 + i % MICS) as f32)
                .collect();
            sent += frames;
            let contact = t > 0.6;
            w.cycle(&CycleData {
                t,
                audio: &audio,
                wrench: [0.0, 0.0, if contact { 2.0 } else { 0.1 }, 0.0, 0.0, 0.0],
                wrench_t: t,
                skill: if contact {
                    "hold"
                } else {
                    "move_until_contact"
                },
                skill_since: if contact { 0.6 } else { 0.0 },
                truth: Some(if contact {
                    ContactState::HittingObject
                } else {
                    ContactState::InAir
                }),
            })
            .unwrap();
        }
        w.finish()
    }

    #[test]
    fn windows_end_every_hop_with_their_context_and_the_truth_of_most_of_them() {
        let rows = windows(Windowing::default());
        // Windows end at 0.1, 0.11, …, 1.0 s.
        assert_eq!(rows.len(), 91);
        assert!((rows[0].t_end - 0.1).abs() < 1e-9 && (rows[90].t_end - 1.0).abs() < 1e-9);
        assert!(rows.iter().all(|r| r.features.len() == WindowRow::FEATURES));
        assert_eq!(rows[5].episode, "food_hits/kiwi/3");
        assert_eq!((rows[5].phi_x_cm, rows[5].phi_z_cm), (1.5, -0.5));
        // Louder microphones have larger RMS: the columns follow the channels.
        assert!(rows[5].audio_rms[3] > rows[5].audio_rms[0] * 3.0);
        let at = |t: f64| rows.iter().find(|r| (r.t_end - t).abs() < 1e-6).unwrap();
        // The window (0.55, 0.65] is half in the air: the earlier class wins a tie; (0.56, 0.66]
        // is mostly on the food.
        assert_eq!(at(0.65).truth, "in_air");
        assert_eq!(at(0.66).truth, "hitting_object");
        assert!((at(0.66).truth_fraction - 0.6).abs() < 0.02);
        assert_eq!(at(0.8).skill, "hold");
        assert!((at(0.8).skill_t - 0.2).abs() < 1e-9);
        // The newest wrench sample is the last of the 60 wrench features' z column.
        assert_eq!(at(0.8).features[772 + 9 * 6 + 2], 2.0);
        assert!((at(0.8).force_norm - 2.0).abs() < 1e-6);
    }

    #[test]
    fn the_paper_windows_do_not_overlap_and_bad_timing_is_refused() {
        let rows = windows(Windowing {
            window_s: 0.1,
            hop_s: 0.1,
        });
        assert_eq!(rows.len(), 10);
        for bad in [(0.1, 0.0), (0.1, 0.2), (0.001, 0.001), (f64::NAN, 0.01)] {
            let windowing = Windowing {
                window_s: bad.0,
                hop_s: bad.1,
            };
            assert!(
                Windower::new(info(), windowing, 44_100.0, MICS).is_err(),
                "{bad:?}"
            );
        }
        assert!(matches!(
            Windower::new(info(), Windowing::default(), 44_100.0, 2),
            Err(EpisodeError::Microphones(2))
        ));
    }
}
