//! Contact microphones for sous: a multi-channel audio interface captured live, cut into one
//! [`AudioBlock`](sous_api::AudioBlock) per control cycle, and time-stamped on the robot's clock.
//!
//! The real backend opens a [`Capture`] from the setup file's [`MicConfig`] before any arm moves
//! (every [`MicError`] of [`Capture::open`] is a setup or machine problem, exit 2), then calls
//! [`Capture::drain`] once per control cycle to fill the observation's audio. A stream that fails
//! or stalls makes `drain` fail, and the backend stops the run: a sensor failure stops motion.
//!
//! ```no_run
//! use sous_mics::{Capture, MicChannel, MicConfig};
//! let config = MicConfig {
//!     device: "Scarlett".into(),
//!     rate: 48_000.0,
//!     channels: vec![
//!         MicChannel { name: "knife_handle".into(), channel: 0 },
//!         MicChannel { name: "board_a".into(), channel: 1 },
//!     ],
//! };
//! let epoch = std::time::Instant::now(); // the backend's clock, shared with the arms
//! let mut capture = Capture::open(&config, epoch)?;
//! let mut block = sous_api::AudioBlock::default();
//! capture.drain(&mut block)?; // every control cycle
//! let t = capture.time_of_frame(block.first_frame); // when its first frame was captured
//! # let _ = t;
//! # Ok::<(), sous_mics::MicError>(())
//! ```
//!
//! # How it works
//!
//! The sound system calls the stream's data callback on its own thread with a buffer of
//! interleaved frames (the device's channel count each) and two timestamps: when the callback was
//! invoked and when the buffer's first frame was captured. The callback's [`FrameWriter`] picks the
//! configured channels in order (the [`ChannelMap`]), converts the samples to f32 ([`DeviceSample`]:
//! i16, i32, u16 and f64 devices too), and writes them with the capture time as one record into a
//! fixed-capacity ring. Each control cycle the [`BlockAssembler`] reads every record that arrived,
//! fits the frame ↔ time line, fills lost frames with zeros, replaces NaN and infinite samples with
//! 0, and fills the block: `first_frame` (frames per channel since the start), `channels`, the
//! interleaved `samples`. [`Capture`] is the two put together on a cpal stream; the assembler, the
//! ring and the clocks are plain code, built and tested without a device.
//!
//! # Timing model
//!
//! Audio and wrench are stamped on one clock: seconds since the backend's `Instant` epoch, the
//! clock on which the arms' control threads stamp each wrench sample (`ArmState::wrench_t`).
//!
//! 1. [`CallbackClock`] maps the sound system's stream clock onto the epoch: at the first callback
//!    it pairs the callback's timestamp with `Instant::now()` read in that callback, and from then
//!    on places each capture timestamp by how far the stream clock has moved (capture − callback,
//!    plus callback − first callback). Later callbacks' scheduling delays do not enter.
//! 2. [`FrameClock`] fits `t(n) = t₀ + n / rate` by running least squares over one point per
//!    callback (its first frame's index, its capture time), so the measured rate absorbs the
//!    device clock's drift and the timestamps' jitter averages out. [`Capture::time_of_frame`] and
//!    [`Capture::frame_at_time`] read the line: the audio of a wrench window `[t_a, t_b]` is frames
//!    `frame_at_time(t_a)..frame_at_time(t_b)`.
//! 3. Frame `n` is always the `n`-th frame period since the start: a callback that arrives later
//!    than the line predicts, by more than [`AssemblerOptions::gap_tolerance`] (2 ms, and more
//!    than 6 residuals), follows lost frames; they are counted as an overrun
//!    ([`CaptureStats::overruns`], [`CaptureStats::dropped_frames`]) and delivered as zeros, so
//!    the line stays straight and the blocks stay contiguous.
//!
//! The audio's time error is the device's capture-timestamp accuracy plus the fit's residual. The
//! first is the sound system's: on Linux cpal stamps ALSA buffers with the driver's high-resolution
//! timestamp on `CLOCK_MONOTONIC`, the clock `Instant` reads, to well under a millisecond; the
//! converter's own delay before the driver sees a frame is a constant that no software timestamp
//! shows, and the anchor adds one constant offset of a few tens of microseconds (the first
//! callback's scheduling delay, which [`Capture::callback_lag`] shows along with any drift between
//! the two clocks). The second is measured: [`CaptureStats::fit_residual`] is the RMS distance of
//! the capture timestamps from the line, and the line itself is off by about `2 σ / √N` at the
//! newest frame after `N` callbacks. The test `time_of_frame_is_within_a_sample_period_under_jitter`
//! holds the fit to this: a 44.1 kHz stream whose clock runs 40 ppm fast, 256-frame callbacks
//! whose capture stamps jitter uniformly by ±0.5 ms; after 60 s `time_of_frame` is within one sample
//! period (22.7 µs) of the true capture time of every frame, during the run the newest frame is
//! within 2.5 sample periods from 10 s on (`2 σ / √N` is 0.6 periods there; the worst over 40
//! seeds was 1.7), the measured rate is within 1 ppm of the true one and `fit_residual` recovers
//! the jitter's RMS (0.29 ms) within 5 %.
//!
//! # Why the ring is lock-free
//!
//! The data callback runs on the sound system's real-time thread with a deadline of one buffer:
//! if it waited for a lock the control loop holds, or allocated, the driver would overrun and
//! frames would be lost. So the ring is a single-producer single-consumer ring of `AtomicU32` words
//! (an f32 travels as its bits) with fixed capacity, allocated when the capture opens: the callback
//! writes a record and publishes it with one release store of its write index, the control loop
//! reads up to that index and frees the words with one release store of its read index. Neither
//! side ever waits for the other; when the control loop falls behind by more than the ring holds
//! (0.5 s), the callback drops the whole buffer, and the gap shows in the timestamps. No `unsafe`
//! is needed.
//!
//! # Optional cargo features
//!
//! - `live-audio`: the live [`Capture`] through cpal (ALSA on Linux; building it needs ALSA's
//!   development files, `libasound2-dev`, and `pkg-config`). Without it [`Capture::open`] fails
//!   with [`MicError::NotBuilt`], and everything else builds and runs everywhere.
//!
//! # Limitations
//!
//! - A gap shorter than the tolerance (2 ms) is not found: it shifts the line by at most that
//!   much, and the fit then absorbs it.
//! - The fit weighs the whole run equally; a device clock whose rate wanders (with temperature)
//!   during a long run is followed only on average.
//! - Only the sound system's default host is used (ALSA on Linux).

mod assemble;
#[cfg(feature = "live-audio")]
mod capture;
#[cfg(not(feature = "live-audio"))]
#[path = "capture_stub.rs"]
mod capture;
mod clock;
mod config;
mod error;
mod ring;

pub use assemble::{
    AssemblerOptions, BlockAssembler, CaptureStats, DeviceSample, FrameWriter, STALL_TIMEOUT,
    START_TIMEOUT, Stamp,
};
pub use capture::Capture;
pub use clock::{CallbackClock, FrameClock};
pub use config::{
    ChannelMap, ChosenConfig, ConfigRange, MAX_CHANNEL, MAX_MICS, MAX_RATE, MIN_RATE, MicChannel,
    MicConfig, SampleKind, choose_config, choose_device, describe_ranges,
};
pub use error::MicError;
