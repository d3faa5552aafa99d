//! Audio and force features that reproduce librosa 0.11, with a streaming extractor for monitors.
//!
//! The cutting paper's monitors look at each 0.1 s window of four contact microphones (44.1 kHz) as
//! librosa features averaged over the window, per channel: 40 MFCC, 12 chroma, 128 mel bands, 7
//! spectral contrast values and 6 tonnetz dimensions (193 per channel, 772 for four), plus the last 10
//! wrench samples of 6 axes (60), 832 in all. This crate computes exactly those numbers, so that a
//! model trained in Python on librosa features runs in sous and the other way round, and computes
//! them fast enough to slide the window every 10 ms.
//!
//! # What is reproduced
//!
//! Each family is the frame mean of one librosa 0.11 call with its defaults, `sr=44100`, on one
//! channel at a time (as a per-channel call; never a `(4, n)` array, whose `power_to_db` floor would
//! couple the channels):
//!
//! | family | librosa call | frames |
//! |---|---|---|
//! | MFCC | `feature.mfcc(y, sr, n_mfcc=40)` (Slaney mel, `power_to_db` floor 80 dB, DCT-II ortho) | `1 + n // 512` |
//! | chroma | `feature.chroma_stft(y, sr)` (power STFT, `estimate_tuning`, float32 bank) | same |
//! | mel | `feature.melspectrogram(y, sr)` (power, float32 Slaney bank) | same |
//! | contrast | `feature.spectral_contrast(y, sr)` | same |
//! | tonnetz | `feature.tonnetz(y, sr)` (constant-Q chroma), resampler below | CQT frames |
//!
//! Front end: `n_fft` 2048, hop 512, periodic Hann, centred with zero padding (librosa >= 0.9), in
//! `f64`. Input is float64; a WAV file's integer samples are scaled by `2^(bits-1)` as soundfile
//! does.
//!
//! Two code paths compute it. On CPUs with AVX-512 (F and DQ, detected at run time) the STFT, the
//! mel and chroma banks and `power_to_db` run on this crate's own AVX-512 kernels, an FFT written
//! for the 2048 points of librosa's frames among them, which make the MFCC about twice as fast as
//! the portable path. Elsewhere, or with [`Extractor::portable`], the portable path runs
//! (`realfft`/`rustfft` and plain loops). The tests hold both to the golden file and to each other.
//!
//! Measured against the golden file (three signals, per-frame values and means, largest error,
//! absolute or relative above 1), on either path: mel 1.9e-15, MFCC 1.8e-13, chroma 3.2e-15,
//! contrast 3.8e-11 (tuning estimates identical).
//!
//! # Tonnetz: the constant-Q chroma and its resampler
//!
//! `tonnetz(y=...)` runs `chroma_cqt`, a 252-bin constant-Q transform that librosa computes octave by
//! octave, halving the signal with libsoxr (`res_type="soxr_hq"`) before the first octave and after
//! each. This crate implements librosa's CQT operation by operation (tuning estimate at 36 bins per
//! octave, wavelet basis rounded to complex64 as librosa stores it, sparsified at 1 %, per-octave
//! responses, length scaling, `cq_to_chroma`); only the resampler differs, chosen by
//! [`CqtResampler`]:
//!
//! * [`CqtResampler::Sinc`] (default): a 361-tap Kaiser(12) windowed-sinc lowpass, passband to
//!   91.3 % of the output band, stopband from its Nyquist frequency (edges chosen to match libsoxr
//!   HQ, checked against librosa's output), applied by FFT convolution at the output rate. It is
//!   this crate's own filter, not libsoxr's, but the tonnetz it gives is within 1.6e-4 of default
//!   librosa on the golden signals (per frame; means 9.8e-5) and within 1.9e-4 on every unseen case
//!   of the cross-check script.
//! * [`CqtResampler::Polyphase`]: librosa's `res_type="polyphase"`, `scipy.signal.resample_poly(x,
//!   1, 2)` (41-tap Kaiser(5.0)), exactly reproducible: 1.4e-8 from librosa run with that option
//!   (`tonnetz_variants.cqt_polyphase` of the golden file). Its wide transition band makes it differ
//!   from default librosa by up to 3.6e-3 on the golden signals and by up to 3e-2 on short windows
//!   of a swept tone; it is about 0.1 ms per four-channel window cheaper.
//!
//! The default follows what a librosa user gets, since models are trained on default librosa
//! features. The tonnetz-from-`chroma_stft` shortcut is not offered: it differs by up to 0.23.
//!
//! # The 832-feature vector
//!
//! `[mic0: mfcc 40 | chroma 12 | mel 128 | contrast 7 | tonnetz 6] … [mic3: …] [wrench: 10 × (fx, fy,
//! fz, tx, ty, tz), oldest first]`; see [`layout`] for the indices, [`layout::feature_name`] for a
//! name per index and [`Subset`] for the ablation subsets (`mfcc`, `forces`, `mfcc+forces`, one
//! family, one microphone, …).
//!
//! # Use
//!
//! ```
//! use sous_features::{Extractor, Families, Family};
//!
//! let y: Vec<f64> = (0..4410)
//!     .map(|n| 0.5 * (2.0 * std::f64::consts::PI * 440.0 * n as f64 / 44100.0).sin())
//!     .collect();
//! let mut ex = Extractor::new(4410)?;
//! let f = ex.compute(&y, Families::ALL)?;
//! assert_eq!(f.n_frames(), 9);
//! assert_eq!(f.means().len(), 193);
//! let chroma = f.mean(Family::Chroma);
//! assert_eq!(chroma[9], 1.0); // A is the loudest class in every frame
//! # Ok::<(), sous_features::FeatureError>(())
//! ```
//!
//! For a monitor, [`StreamingExtractor`] keeps one ring buffer per channel and the last 10 wrench
//! samples, and hands out the feature vector of every window (any window length and hop) through a
//! callback, reusing its FFT plans and buffers. [`wav`] reads WAV files and builds the report printed
//! by `sous features`.
//!
//! # Cost
//!
//! One 0.1 s four-channel window on one core of a 2-core Xeon: all 772 audio features about 1 ms
//! (librosa 0.11: 160 ms), MFCC only about 0.17 ms (librosa: 6.5 ms). See the crate README.
//!
//! # Limitations
//!
//! * 44.1 kHz only (the filter banks, contrast bands and CQT octave plan are those of that rate);
//!   other rates are refused.
//! * The chroma bank and CQT basis depend on each window's tuning estimate (100 possible values).
//!   They are built on first use and kept, so a window with a tuning not met before allocates and
//!   costs about 10 ms once; [`Extractor::prepare_all_tunings`] builds all of them up front.
//! * Floating-point sums are not in numpy's order, and the FFT is not pocketfft: values agree to about
//!   1e-13 relative, except where librosa itself is ill-conditioned (the valley of a nearly silent
//!   contrast band).
//! * Tonnetz is not bit-for-bit default librosa (libsoxr is not linked); see above.
//! * Only librosa's default parameters (the paper's) are implemented, not the general API.

#[cfg(target_arch = "x86_64")]
#[allow(
    unsafe_code,
    reason = "AVX-512 loads, stores and the calls into target-feature functions, behind a CPU check"
)]
mod avx512;
mod cqt;
mod error;
mod extractor;
mod halver;
pub mod layout;
mod spectral;
pub mod stream;
pub mod wav;

pub use cqt::CqtResampler;
pub use error::FeatureError;
pub use extractor::{ChannelFeatures, Extractor, Families, Family, MIN_WINDOW};
pub use layout::{CHANNEL_LEN, PAPER_LEN, Subset};
pub use spectral::{HOP, N_FFT, SAMPLE_RATE, stft_frames};
pub use stream::{StreamConfig, StreamingExtractor, WindowFeatures};

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
