//! WAV input and the per-window report of `sous features`.

use std::io::Read;
use std::path::Path;

use crate::extractor::{Extractor, Families, Family};
use crate::spectral::SAMPLE_RATE;
use crate::{FeatureError, MIN_WINDOW};

/// Audio of a WAV file as float64 channels in [-1, 1) (integer PCM divided by 2^(bits-1), as
/// soundfile and `librosa.load` scale it).
#[derive(Debug, Clone, PartialEq)]
pub struct Audio {
    /// Sample rate in Hz.
    pub sample_rate: u32,
    /// One vector per channel, all the same length.
    pub channels: Vec<Vec<f64>>,
}

impl Audio {
    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, Vec::len)
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The most channels a WAV file may have (a multichannel audio interface has up to 64).
pub const MAX_CHANNELS: usize = 64;

/// The longest window or hop, seconds.
pub const MAX_SECONDS: f64 = 60.0;

/// The most windows times channels [`analyse`] computes (some seconds of work on one core; 1000 s
/// of one channel at the default hop of 0.1 s): a longer hop covers a longer file.
pub const MAX_CHANNEL_WINDOWS: usize = 10_000;

/// Reads a WAV file of at most [`sous_api::input::MAX_WAV_BYTES`]: 8, 16, 24 or 32-bit integer PCM
/// or 32-bit float, 1 to [`MAX_CHANNELS`] channels, at 44.1 kHz, every sample finite.
pub fn read_wav(path: &Path) -> Result<Audio, FeatureError> {
    let file = sous_api::input::open_capped(path, sous_api::input::MAX_WAV_BYTES)?;
    read_wav_from(std::io::BufReader::new(file))
}

/// [`read_wav`] from any reader.
pub fn read_wav_from<R: Read>(reader: R) -> Result<Audio, FeatureError> {
    let reader = hound::WavReader::new(reader).map_err(wav_error)?;
    let spec = reader.spec();
    let n_ch = spec.channels as usize;
    if n_ch == 0 || n_ch > MAX_CHANNELS {
        return Err(FeatureError::Wav(format!(
            "{n_ch} channels; sous reads 1 to {MAX_CHANNELS}"
        )));
    }
    if spec.sample_rate != SAMPLE_RATE {
        return Err(FeatureError::SampleRate {
            expected: SAMPLE_RATE,
            got: spec.sample_rate,
        });
    }
    let interleaved: Vec<f64> = match (spec.sample_format, spec.bits_per_sample) {
        (hound::SampleFormat::Float, 32) => reader
            .into_samples::<f32>()
            .map(|s| s.map(f64::from))
            .collect::<Result<_, _>>()
            .map_err(wav_error)?,
        (hound::SampleFormat::Int, bits @ (8 | 16 | 24 | 32)) => {
            let scale = 1.0 / f64::from(1u32 << (bits - 1));
            reader
                .into_samples::<i32>()
                .map(|s| s.map(|v| f64::from(v) * scale))
                .collect::<Result<_, _>>()
                .map_err(wav_error)?
        }
        (fmt, bits) => {
            let kind = match fmt {
                hound::SampleFormat::Float => "float",
                hound::SampleFormat::Int => "integer",
            };
            return Err(FeatureError::UnsupportedFormat(format!(
                "{bits}-bit {kind} (expected 16-bit integer, 32-bit float, or 8/24/32-bit integer)"
            )));
        }
    };
    if interleaved.is_empty() {
        return Err(FeatureError::Empty);
    }
    if !interleaved.len().is_multiple_of(n_ch) {
        return Err(FeatureError::Wav(format!(
            "{} samples do not fill whole frames of {n_ch} channels (truncated)",
            interleaved.len()
        )));
    }
    let frames = interleaved.len() / n_ch;
    let mut channels = vec![Vec::with_capacity(frames); n_ch];
    for (i, &v) in interleaved.iter().enumerate() {
        if !v.is_finite() {
            return Err(FeatureError::NonFinite {
                channel: i % n_ch,
                index: i / n_ch,
                value: v,
            });
        }
        channels[i % n_ch].push(v);
    }
    Ok(Audio {
        sample_rate: spec.sample_rate,
        channels,
    })
}

fn wav_error(e: hound::Error) -> FeatureError {
    match e {
        // Reads inside the WAV parser fail when the file ends before its header or data does.
        hound::Error::IoError(io) => {
            FeatureError::Wav(format!("{io} (the file is empty or truncated)"))
        }
        hound::Error::FormatError(m) => FeatureError::Wav(m.to_string()),
        hound::Error::Unsupported => FeatureError::UnsupportedFormat("this WAV variant".into()),
        other => FeatureError::Wav(other.to_string()),
    }
}

/// Samples in `seconds` at 44.1 kHz (rounded), checked to be a usable window or hop.
pub fn seconds_to_samples(what: &'static str, seconds: f64) -> Result<usize, FeatureError> {
    if !seconds.is_finite() || seconds <= 0.0 {
        return Err(FeatureError::BadDuration {
            what,
            value: seconds,
        });
    }
    if seconds > MAX_SECONDS {
        return Err(FeatureError::TooLong {
            what,
            max: MAX_SECONDS,
            value: seconds,
        });
    }
    let n = (seconds * f64::from(SAMPLE_RATE)).round();
    let min = if what == "window" { MIN_WINDOW } else { 1 };
    if n < min as f64 {
        return Err(FeatureError::WindowTooShort {
            min,
            got: n as usize,
        });
    }
    Ok(n as usize)
}

/// The five families of one channel of one window: the means over the window's frames.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ChannelReport {
    /// 40 MFCC.
    pub mfcc: Vec<f64>,
    /// 12 chroma classes, C first.
    pub chroma: Vec<f64>,
    /// 128 mel bands (power).
    pub mel: Vec<f64>,
    /// 7 spectral contrast values.
    pub contrast: Vec<f64>,
    /// 6 tonnetz dimensions.
    pub tonnetz: Vec<f64>,
}

/// One window of the report.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WindowReport {
    /// Start of the window in seconds.
    pub t: f64,
    /// One entry per channel of the file.
    pub channels: Vec<ChannelReport>,
}

/// What `sous features --json` prints.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Report {
    /// Sample rate of the file (always 44100).
    pub sample_rate: u32,
    /// Samples per window.
    pub window_samples: usize,
    /// Samples between window starts.
    pub hop_samples: usize,
    /// Windows at `0, hop, 2·hop, …` that fit entirely in the file.
    pub windows: Vec<WindowReport>,
}

/// Features of every whole window of `audio` (windows start at 0 and every `hop` samples; a tail
/// shorter than a window is not analysed).
pub fn analyse(audio: &Audio, window: usize, hop: usize) -> Result<Report, FeatureError> {
    if audio.sample_rate != SAMPLE_RATE {
        return Err(FeatureError::SampleRate {
            expected: SAMPLE_RATE,
            got: audio.sample_rate,
        });
    }
    let n = audio.len();
    if n == 0 {
        return Err(FeatureError::Empty);
    }
    if n < window {
        return Err(FeatureError::ShorterThanWindow { samples: n, window });
    }
    if hop == 0 {
        return Err(FeatureError::WindowTooShort { min: 1, got: 0 });
    }
    let count = 1 + (n - window) / hop;
    if count.saturating_mul(audio.channels.len()) > MAX_CHANNEL_WINDOWS {
        return Err(FeatureError::TooManyWindows {
            windows: count,
            channels: audio.channels.len(),
            max: MAX_CHANNEL_WINDOWS,
        });
    }
    let mut ex = Extractor::new(window)?;
    let mut windows = Vec::with_capacity(count);
    for w in 0..count {
        let start = w * hop;
        let mut channels = Vec::with_capacity(audio.channels.len());
        for (c, ch) in audio.channels.iter().enumerate() {
            let f = ex
                .compute(&ch[start..start + window], Families::ALL)
                .map_err(|e| match e {
                    FeatureError::NonFinite { index, value, .. } => FeatureError::NonFinite {
                        channel: c,
                        index: start + index,
                        value,
                    },
                    e => e,
                })?;
            channels.push(ChannelReport {
                mfcc: f.mean(Family::Mfcc).to_vec(),
                chroma: f.mean(Family::Chroma).to_vec(),
                mel: f.mean(Family::Mel).to_vec(),
                contrast: f.mean(Family::Contrast).to_vec(),
                tonnetz: f.mean(Family::Tonnetz).to_vec(),
            });
        }
        windows.push(WindowReport {
            t: start as f64 / f64::from(SAMPLE_RATE),
            channels,
        });
    }
    Ok(Report {
        sample_rate: audio.sample_rate,
        window_samples: window,
        hop_samples: hop,
        windows,
    })
}

/// Writes `audio` as a 32-bit float WAV (for tests and tools).
pub fn write_wav_f32(path: &Path, audio: &Audio) -> Result<(), FeatureError> {
    let spec = hound::WavSpec {
        channels: audio.channels.len() as u16,
        sample_rate: audio.sample_rate,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut w = hound::WavWriter::create(path, spec).map_err(wav_error)?;
    for i in 0..audio.len() {
        for ch in &audio.channels {
            w.write_sample(ch[i] as f32).map_err(wav_error)?;
        }
    }
    w.finalize().map_err(wav_error)
}
