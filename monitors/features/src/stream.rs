//! Sliding-window features over live audio and wrench streams, for monitors.

use crate::FeatureError;
use crate::cqt::CqtResampler;
use crate::extractor::{Extractor, Families, Family};
use crate::layout::{CHANNEL_LEN, WRENCH_AXES, WRENCH_LEN, WRENCH_SAMPLES};

/// Configuration of a [`StreamingExtractor`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamConfig {
    /// Samples per window (4410 = 0.1 s at 44.1 kHz, the paper's window).
    pub window: usize,
    /// Samples between window ends (441 = 10 ms, a 100 Hz monitor).
    pub hop: usize,
    /// Audio channels (the paper's rig has 4 contact microphones).
    pub channels: usize,
    /// Families computed; the others stay 0 in the output.
    pub families: Families,
    /// Resampler of the constant-Q transform behind tonnetz.
    pub resampler: CqtResampler,
}

impl StreamConfig {
    /// The paper's features (4 channels, all families, 0.1 s windows) every 10 ms.
    pub const PAPER_100HZ: StreamConfig = StreamConfig {
        window: 4410,
        hop: 441,
        channels: 4,
        families: Families::ALL,
        resampler: CqtResampler::Sinc,
    };
}

/// One window's feature vector, as handed to the callback of [`StreamingExtractor::push_audio`].
#[derive(Debug)]
pub struct WindowFeatures<'a> {
    /// Index (per channel, counted from the first sample pushed) one past the window's last sample.
    pub end_sample: u64,
    /// `193 · channels` audio means in the layout of [`crate::layout`], then 60 wrench values.
    pub features: &'a [f64],
}

/// Computes the feature vector of every window of a live stream, without allocating once warm.
///
/// Audio is pushed interleaved (`[ch0, ch1, …, ch0, ch1, …]`), wrench samples one by one; each time a
/// window is complete (after `window` samples, then every `hop`), its audio features are computed
/// channel by channel and the last 10 wrench samples pushed so far are appended (oldest first, zeros
/// before 10 have arrived).
#[derive(Debug)]
pub struct StreamingExtractor {
    config: StreamConfig,
    extractor: Extractor,
    /// One circular buffer of `window` samples per channel.
    rings: Vec<Vec<f64>>,
    pos: usize,
    pushed: u64,
    next_end: u64,
    wrench: [[f64; WRENCH_AXES]; WRENCH_SAMPLES],
    wrench_pos: usize,
    scratch: Vec<f64>,
    out: Vec<f64>,
}

impl StreamingExtractor {
    /// A streaming extractor; plans, banks and buffers are made here.
    pub fn new(config: StreamConfig) -> Result<Self, FeatureError> {
        if config.hop == 0 {
            return Err(FeatureError::WindowTooShort { min: 1, got: 0 });
        }
        if config.channels == 0 {
            return Err(FeatureError::ChannelCount {
                expected: 1,
                got: 0,
            });
        }
        Ok(Self {
            extractor: Extractor::with_resampler(config.window, config.resampler)?,
            rings: vec![vec![0.0; config.window]; config.channels],
            pos: 0,
            pushed: 0,
            next_end: config.window as u64,
            wrench: [[0.0; WRENCH_AXES]; WRENCH_SAMPLES],
            wrench_pos: 0,
            scratch: vec![0.0; config.window],
            out: vec![0.0; CHANNEL_LEN * config.channels + WRENCH_LEN],
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &StreamConfig {
        &self.config
    }

    /// Length of the feature vectors: `193 · channels + 60` (832 for four microphones).
    pub fn feature_len(&self) -> usize {
        self.out.len()
    }

    /// Builds the filter banks of every tuning estimate now, so that no window ever allocates
    /// (see [`Extractor::prepare_all_tunings`]).
    pub fn prepare_all_tunings(&mut self) {
        self.extractor.prepare_all_tunings();
    }

    /// Records one wrench sample `[fx, fy, fz, tx, ty, tz]`.
    pub fn push_wrench(&mut self, wrench: [f64; WRENCH_AXES]) {
        self.wrench[self.wrench_pos] = wrench;
        self.wrench_pos = (self.wrench_pos + 1) % WRENCH_SAMPLES;
    }

    /// Appends interleaved audio (a whole number of frames of `channels` samples) and calls
    /// `on_window` for every window completed by it, in order.
    pub fn push_audio<F>(
        &mut self,
        interleaved: &[f64],
        mut on_window: F,
    ) -> Result<(), FeatureError>
    where
        F: FnMut(&WindowFeatures<'_>),
    {
        let n_ch = self.config.channels;
        if !interleaved.len().is_multiple_of(n_ch) {
            return Err(FeatureError::ChannelCount {
                expected: n_ch,
                got: interleaved.len() % n_ch,
            });
        }
        if let Some((i, &value)) = interleaved.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(FeatureError::NonFinite {
                channel: i % n_ch,
                index: (self.pushed + (i / n_ch) as u64) as usize,
                value,
            });
        }
        let window = self.config.window;
        for frame in interleaved.chunks_exact(n_ch) {
            for (ring, &v) in self.rings.iter_mut().zip(frame) {
                ring[self.pos] = v;
            }
            self.pos = (self.pos + 1) % window;
            self.pushed += 1;
            if self.pushed == self.next_end {
                self.next_end += self.config.hop as u64;
                self.compute_window()?;
                on_window(&WindowFeatures {
                    end_sample: self.pushed,
                    features: &self.out,
                });
            }
        }
        Ok(())
    }

    fn compute_window(&mut self) -> Result<(), FeatureError> {
        let window = self.config.window;
        for c in 0..self.config.channels {
            // The oldest sample sits at the write position.
            let ring = &self.rings[c];
            let (tail, head) = ring.split_at(self.pos);
            self.scratch[..head.len()].copy_from_slice(head);
            self.scratch[head.len()..window].copy_from_slice(tail);
            let f = self
                .extractor
                .compute(&self.scratch, self.config.families)
                .map_err(|e| match e {
                    FeatureError::NonFinite { index, value, .. } => FeatureError::NonFinite {
                        channel: c,
                        index,
                        value,
                    },
                    e => e,
                })?;
            let block = &mut self.out[c * CHANNEL_LEN..(c + 1) * CHANNEL_LEN];
            for fam in Family::ALL {
                let dst = &mut block[fam.offset()..fam.offset() + fam.width()];
                if self.config.families.contains(fam) {
                    dst.copy_from_slice(f.mean(fam));
                } else {
                    dst.iter_mut().for_each(|v| *v = 0.0);
                }
            }
        }
        let base = CHANNEL_LEN * self.config.channels;
        for s in 0..WRENCH_SAMPLES {
            let w = &self.wrench[(self.wrench_pos + s) % WRENCH_SAMPLES];
            self.out[base + s * WRENCH_AXES..base + (s + 1) * WRENCH_AXES].copy_from_slice(w);
        }
        Ok(())
    }
}
