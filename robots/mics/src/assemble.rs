//! From device callbacks to one [`AudioBlock`] per control cycle.
//!
//! [`BlockAssembler::new`] makes the two halves: the [`FrameWriter`] that the audio callback owns
//! and the [`BlockAssembler`] that the control loop owns. The writer picks the configured channels
//! out of each callback's interleaved frames, converts them to f32 and puts them, with the
//! callback's capture timestamp, into a lock-free ring as one record; it never allocates, locks or
//! waits, and drops a whole callback when the ring is full. The assembler drains the ring each
//! cycle, fits the frame ↔ time line from the timestamps, fills the frames a gap in the timestamps
//! says were lost with zeros (so that frame `n` is always the `n`-th frame period since the start),
//! and replaces non-finite samples with 0.

use crate::clock::FrameClock;
use crate::config::ChannelMap;
use crate::error::MicError;
use crate::ring::{RingReader, RingWriter, ring};
use sous_api::AudioBlock;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// Words of a record's header: the frame count, then the capture time's f64 bits, low word first.
const HEADER: usize = 3;
/// The most audio (s) a ring may hold, whatever the options say.
const MAX_CAPACITY: f64 = 10.0;
/// The largest ring (words, 64 MiB).
const MAX_WORDS: usize = 1 << 24;
/// How long (s) a running [`Capture`](crate::Capture) may go without a callback before draining
/// fails with [`MicError::Stalled`].
pub const STALL_TIMEOUT: f64 = 0.5;
/// How long (s) after [`Capture::open`](crate::Capture::open) the first callback may take.
pub const START_TIMEOUT: f64 = 2.0;
/// A gap is larger than the tolerance and also larger than this many times the fit's residual.
const GAP_RESIDUALS: f64 = 6.0;

/// A sample type a device delivers, converted to sous's f32 in [-1, 1].
pub trait DeviceSample: Copy + Send + 'static {
    /// The sample as f32 full scale.
    fn to_f32(self) -> f32;
}

impl DeviceSample for f32 {
    fn to_f32(self) -> f32 {
        self
    }
}

impl DeviceSample for f64 {
    fn to_f32(self) -> f32 {
        self as f32
    }
}

impl DeviceSample for i16 {
    /// `i16::MIN` is -1; `i16::MAX` is just under 1.
    fn to_f32(self) -> f32 {
        f32::from(self) / 32_768.0
    }
}

impl DeviceSample for i32 {
    /// `i32::MIN` is -1; `i32::MAX` is just under 1.
    fn to_f32(self) -> f32 {
        (f64::from(self) / 2_147_483_648.0) as f32
    }
}

impl DeviceSample for u16 {
    /// Offset binary: 32768 is 0.
    fn to_f32(self) -> f32 {
        (f32::from(self) - 32_768.0) / 32_768.0
    }
}

/// When a callback's frames were captured and when the callback ran, both in backend time (s since
/// the backend's `Instant` epoch).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamp {
    /// The capture instant of the callback's first frame.
    pub capture: f64,
    /// When the callback ran.
    pub arrival: f64,
}

/// How a [`BlockAssembler`] buffers and judges gaps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssemblerOptions {
    /// Seconds of audio the ring holds (at most 10): how long the control loop may go without
    /// draining before callbacks are dropped.
    pub capacity: f64,
    /// A callback whose capture time is later than the fit predicts by more than this (s) follows
    /// lost frames. Larger than the timestamps' jitter, smaller than a callback's length.
    pub gap_tolerance: f64,
    /// A gap longer than this (s) is not filled: the audio is too broken to line up, and draining
    /// fails with [`MicError::Stalled`].
    pub max_gap: f64,
}

impl Default for AssemblerOptions {
    fn default() -> Self {
        AssemblerOptions {
            capacity: 0.5,
            gap_tolerance: 0.002,
            max_gap: 1.0,
        }
    }
}

/// What the writer tells the assembler, beyond the ring.
#[derive(Debug)]
struct Counters {
    callbacks: AtomicU64,
    ring_full_frames: AtomicU64,
    /// f64 bits of the last callback's arrival time; NaN before the first.
    last_arrival: AtomicU64,
}

/// How the capture has gone so far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptureStats {
    /// Callbacks the device has made.
    pub callbacks: u64,
    /// Device frames delivered by `drain` (not counting the zeros that fill gaps).
    pub frames: u64,
    /// Gaps found in the timestamps: each is an overrun, frames the device captured and sous lost.
    pub overruns: u64,
    /// Frames lost in those gaps, each delivered as zeros.
    pub dropped_frames: u64,
    /// Of those, frames the callback dropped because the ring was full (the control loop did not
    /// drain in time).
    pub ring_full_frames: u64,
    /// Overruns the sound system itself reported (its xrun notices); 0 without a live device.
    pub driver_xruns: u64,
    /// NaN or infinite samples, each delivered as 0.
    pub non_finite: u64,
    /// Seconds since the last callback ran; `None` before the first.
    pub last_callback_age: Option<f64>,
    /// The device's rate as the timestamps measure it (Hz).
    pub measured_rate: f64,
    /// The RMS distance (s) of the capture timestamps from the fitted line.
    pub fit_residual: f64,
}

/// The callback's half: puts each callback's frames into the ring.
#[derive(Debug)]
pub struct FrameWriter {
    ring: RingWriter,
    picks: Box<[usize]>,
    device_channels: usize,
    counters: Arc<Counters>,
}

impl FrameWriter {
    /// Puts one callback's interleaved frames (the device's channel count each) into the ring, with
    /// their stamp. Never allocates, locks or waits: if the ring lacks room for all of them, the
    /// whole callback is dropped (counted, and seen as a gap by the assembler) and it returns false.
    /// A trailing partial frame is ignored.
    pub fn push<S: DeviceSample>(&mut self, data: &[S], stamp: Stamp) -> bool {
        self.counters.callbacks.fetch_add(1, Ordering::Relaxed);
        self.counters
            .last_arrival
            .store(stamp.arrival.to_bits(), Ordering::Relaxed);
        let frames = data.len() / self.device_channels;
        if frames == 0 {
            return true;
        }
        let channels = self.picks.len();
        let Ok(count) = u32::try_from(frames) else {
            self.dropped(frames);
            return false;
        };
        let bits = stamp.capture.to_bits();
        let (dc, picks) = (self.device_channels, &self.picks);
        let written = self
            .ring
            .write_with(HEADER + frames * channels, |i| match i {
                0 => count,
                1 => bits as u32,
                2 => (bits >> 32) as u32,
                _ => {
                    let j = i - HEADER;
                    data[(j / channels) * dc + picks[j % channels]]
                        .to_f32()
                        .to_bits()
                }
            });
        if !written {
            self.dropped(frames);
        }
        written
    }

    fn dropped(&self, frames: usize) {
        self.counters
            .ring_full_frames
            .fetch_add(frames as u64, Ordering::Relaxed);
    }

    /// How many frames one callback could put into the ring now.
    pub fn free_frames(&self) -> usize {
        self.ring.free().saturating_sub(HEADER) / self.picks.len()
    }
}

/// The control loop's half: one [`AudioBlock`] per cycle, and the frame ↔ time fit.
#[derive(Debug)]
pub struct BlockAssembler {
    ring: RingReader,
    channels: usize,
    device: String,
    options: AssemblerOptions,
    clock: FrameClock,
    next_frame: u64,
    frames: u64,
    overruns: u64,
    dropped_frames: u64,
    non_finite: u64,
    counters: Arc<Counters>,
    failed: Option<MicError>,
}

impl BlockAssembler {
    /// The two halves for a device `device` (its name, for messages) whose frames `map` describes,
    /// running at `rate` Hz.
    pub fn new(
        map: &ChannelMap,
        rate: f64,
        device: &str,
        options: AssemblerOptions,
    ) -> Result<(FrameWriter, BlockAssembler), MicError> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(MicError::BadConfig(format!(
                "`rate` {rate} Hz is not a positive rate: give the device's rate, such as 48000"
            )));
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !(positive(options.capacity)
            && positive(options.gap_tolerance)
            && positive(options.max_gap))
        {
            return Err(MicError::BadConfig(format!(
                "the capture options {options:?} must all be positive seconds"
            )));
        }
        let channels = map.channels();
        let frames = (options.capacity.min(MAX_CAPACITY) * rate).ceil() as usize;
        // Room for the frames, and for the headers of callbacks as short as 16 frames.
        let words = (frames * channels + HEADER * (frames / 16 + 16)).min(MAX_WORDS);
        let (writer, reader) = ring(words);
        let counters = Arc::new(Counters {
            callbacks: AtomicU64::new(0),
            ring_full_frames: AtomicU64::new(0),
            last_arrival: AtomicU64::new(f64::NAN.to_bits()),
        });
        Ok((
            FrameWriter {
                ring: writer,
                picks: map.picks().into(),
                device_channels: map.device_channels(),
                counters: Arc::clone(&counters),
            },
            BlockAssembler {
                ring: reader,
                channels,
                device: device.into(),
                options,
                clock: FrameClock::new(rate),
                next_frame: 0,
                frames: 0,
                overruns: 0,
                dropped_frames: 0,
                non_finite: 0,
                counters,
                failed: None,
            },
        ))
    }

    /// sous's channel count.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Fills `out` with every frame that arrived since the last drain (possibly none): its
    /// `first_frame` is the index of the first (frames since the start of the run, lost frames
    /// included), `channels` the configured channel count, `samples` the frames interleaved in the
    /// configured order. Never blocks; keeps `out.samples`' allocation. Returns the number of
    /// frames, or [`MicError::Stalled`] (from then on) if a gap was too long to fill.
    pub fn drain(&mut self, out: &mut AudioBlock) -> Result<usize, MicError> {
        out.first_frame = self.next_frame;
        out.channels = self.channels;
        out.samples.clear();
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        while let Some((frames, capture)) = self.next_record() {
            let gap = self.gap_before(capture);
            if gap as f64 > self.options.max_gap * self.clock.rate() {
                let e = MicError::Stalled {
                    device: self.device.clone(),
                    seconds: gap as f64 / self.clock.rate(),
                };
                self.failed = Some(e.clone());
                self.ring.consume(HEADER + frames * self.channels);
                return Err(e);
            }
            if gap > 0 {
                self.overruns += 1;
                self.dropped_frames += gap;
                let zeros = usize::try_from(gap).unwrap_or(0) * self.channels;
                out.samples.resize(out.samples.len() + zeros, 0.0);
                self.next_frame += gap;
            }
            self.clock.add(self.next_frame, capture);
            self.copy_record(frames, &mut out.samples);
            self.next_frame += frames as u64;
            self.frames += frames as u64;
        }
        Ok(out.frames())
    }

    /// The next whole record's frame count and capture time, if one has been published.
    fn next_record(&self) -> Option<(usize, f64)> {
        let frames = self.ring.peek(0)? as usize;
        let lo = u64::from(self.ring.peek(1)?);
        let hi = u64::from(self.ring.peek(2)?);
        // The writer publishes a record at once, so its samples are there too.
        self.ring.peek(HEADER + frames * self.channels - 1)?;
        Some((frames, f64::from_bits(lo | (hi << 32))))
    }

    /// Frames lost before a record captured at `capture`: how much later it is than the fit
    /// predicts for the next frame, if that is beyond the tolerance; 0 otherwise.
    fn gap_before(&self, capture: f64) -> u64 {
        if !capture.is_finite() || self.clock.points() == 0 {
            return 0;
        }
        let late = capture - self.clock.time_of_frame(self.next_frame);
        let tolerance = self
            .options
            .gap_tolerance
            .max(GAP_RESIDUALS * self.clock.residual_rms());
        if late > tolerance {
            (late * self.clock.rate()).round() as u64
        } else {
            0
        }
    }

    /// Moves one record's samples into `samples`, replacing non-finite ones with 0.
    fn copy_record(&mut self, frames: usize, samples: &mut Vec<f32>) {
        let n = frames * self.channels;
        samples.reserve(n);
        for i in 0..n {
            let x = self.ring.peek(HEADER + i).map_or(f32::NAN, f32::from_bits);
            if x.is_finite() {
                samples.push(x);
            } else {
                self.non_finite += 1;
                samples.push(0.0);
            }
        }
        self.ring.consume(HEADER + n);
    }

    /// The backend time (s) at which frame `frame` was captured, from the fit; NaN before the first
    /// callback has been drained.
    pub fn time_of_frame(&self, frame: u64) -> f64 {
        self.clock.time_of_frame(frame)
    }

    /// The (fractional) frame captured at backend time `t`; NaN before the first drained callback.
    pub fn frame_at_time(&self, t: f64) -> f64 {
        self.clock.frame_at_time(t)
    }

    /// The frame ↔ time fit.
    pub fn clock(&self) -> &FrameClock {
        &self.clock
    }

    /// The index of the next frame `drain` will deliver.
    pub fn next_frame(&self) -> u64 {
        self.next_frame
    }

    /// The capture's figures at backend time `now` (s).
    pub fn stats(&self, now: f64) -> CaptureStats {
        let last = f64::from_bits(self.counters.last_arrival.load(Ordering::Relaxed));
        CaptureStats {
            callbacks: self.counters.callbacks.load(Ordering::Relaxed),
            frames: self.frames,
            overruns: self.overruns,
            dropped_frames: self.dropped_frames,
            ring_full_frames: self.counters.ring_full_frames.load(Ordering::Relaxed),
            driver_xruns: 0,
            non_finite: self.non_finite,
            last_callback_age: last.is_finite().then(|| (now - last).max(0.0)),
            measured_rate: self.clock.rate(),
            fit_residual: self.clock.residual_rms(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{MicChannel, MicConfig};

    const RATE: f64 = 44_100.0;

    fn map(device_channels: usize, picks: &[usize]) -> ChannelMap {
        let config = MicConfig {
            device: "test".into(),
            rate: RATE,
            channels: picks
                .iter()
                .enumerate()
                .map(|(i, &channel)| MicChannel {
                    name: format!("mic{i}"),
                    channel,
                })
                .collect(),
        };
        ChannelMap::new(&config, "test", device_channels).unwrap()
    }

    /// Interleaved frames `first..first + n` of a device with `dc` channels; sample = frame * 100 +
    /// channel, scaled into [-1, 1].
    fn frames(first: u64, n: usize, dc: usize) -> Vec<f32> {
        (0..n * dc)
            .map(|i| value(first + (i / dc) as u64, i % dc))
            .collect()
    }

    fn value(frame: u64, channel: usize) -> f32 {
        ((frame % 10_000) * 100 + channel as u64) as f32 / 1e6
    }

    fn stamp(frame: u64) -> Stamp {
        let t = 3.0 + frame as f64 / RATE;
        Stamp {
            capture: t,
            arrival: t + 0.004,
        }
    }

    #[test]
    fn the_channel_map_picks_the_configured_channels_in_order() {
        let (mut w, mut a) =
            BlockAssembler::new(&map(6, &[4, 1, 5]), RATE, "test", Default::default()).unwrap();
        assert!(w.push(&frames(0, 10, 6), stamp(0)));
        let mut block = AudioBlock::default();
        assert_eq!(a.drain(&mut block), Ok(10));
        assert_eq!(block.channels, 3);
        assert_eq!(block.first_frame, 0);
        for f in 0..10 {
            assert_eq!(
                &block.samples[f * 3..f * 3 + 3],
                &[value(f as u64, 4), value(f as u64, 1), value(f as u64, 5)]
            );
        }
        assert_eq!(a.drain(&mut block), Ok(0));
        assert_eq!(block.first_frame, 10);
    }

    #[test]
    fn frames_in_equal_frames_out_across_threads() {
        const CHUNK: usize = 256;
        const CHUNKS: u64 = 2_000;
        let (mut w, mut a) = BlockAssembler::new(
            &map(4, &[0, 1, 2, 3]),
            RATE,
            "test",
            AssemblerOptions {
                capacity: 0.05,
                ..Default::default()
            },
        )
        .unwrap();
        let producer = std::thread::spawn(move || {
            let mut dropped = 0;
            for k in 0..CHUNKS {
                let first = k * CHUNK as u64;
                let data = frames(first, CHUNK, 4);
                // A real callback never waits; this test's producer does, so that nothing is lost.
                while w.free_frames() < CHUNK {
                    std::thread::yield_now();
                }
                if !w.push(&data, stamp(first)) {
                    dropped += 1;
                }
            }
            dropped
        });
        let mut block = AudioBlock::default();
        let mut got: Vec<f32> = Vec::new();
        let mut next = 0;
        while got.len() < CHUNKS as usize * CHUNK * 4 {
            a.drain(&mut block).unwrap();
            assert_eq!(block.first_frame, next, "blocks are contiguous");
            next += block.frames() as u64;
            got.extend_from_slice(&block.samples);
            if block.samples.is_empty() {
                std::thread::yield_now();
            }
        }
        assert_eq!(producer.join().unwrap(), 0);
        assert_eq!(got, frames(0, CHUNKS as usize * CHUNK, 4));
        let s = a.stats(1e9);
        assert_eq!((s.overruns, s.dropped_frames, s.non_finite), (0, 0, 0));
        assert_eq!(s.callbacks, CHUNKS);
        assert_eq!(s.frames, CHUNKS * CHUNK as u64);
    }

    #[test]
    fn a_gap_in_the_timestamps_is_an_overrun_filled_with_zeros() {
        let (mut w, mut a) =
            BlockAssembler::new(&map(2, &[1]), RATE, "test", Default::default()).unwrap();
        let mut block = AudioBlock::default();
        let chunk = 441;
        for k in [0u64, 1, 2, 5, 6] {
            // Chunks 3 and 4 never arrive: 882 frames, 20 ms, lost.
            let first = k * chunk as u64;
            assert!(w.push(&frames(first, chunk, 2), stamp(first)));
        }
        assert_eq!(a.drain(&mut block), Ok(7 * chunk));
        let s = a.stats(0.0);
        assert_eq!((s.overruns, s.dropped_frames), (1, 2 * chunk as u64));
        assert_eq!(s.frames, 5 * chunk as u64);
        assert!(
            block.samples[3 * chunk..5 * chunk]
                .iter()
                .all(|&x| x == 0.0)
        );
        assert_eq!(block.samples[5 * chunk], value(5 * chunk as u64, 1));
        assert_eq!(a.next_frame(), 7 * chunk as u64);
        // The index still counts frame periods: frame 5 × 441 is where chunk 5 was captured.
        assert!((a.time_of_frame(5 * chunk as u64) - stamp(5 * chunk as u64).capture).abs() < 1e-9);
    }

    #[test]
    fn a_full_ring_drops_whole_callbacks_and_the_gap_shows() {
        let (mut w, mut a) = BlockAssembler::new(
            &map(1, &[0]),
            RATE,
            "test",
            AssemblerOptions {
                capacity: 0.01,
                ..Default::default()
            },
        )
        .unwrap();
        let chunk = 128;
        let mut pushed = 0;
        let mut k = 0u64;
        while w.push(&frames(k * chunk, chunk as usize, 1), stamp(k * chunk)) {
            pushed += 1;
            k += 1;
        }
        let refused = k;
        // Two more callbacks are refused while nobody drains; then the loop drains and they resume.
        assert!(!w.push(
            &frames((k + 1) * chunk, chunk as usize, 1),
            stamp((k + 1) * chunk)
        ));
        let mut block = AudioBlock::default();
        assert_eq!(a.drain(&mut block), Ok(pushed * chunk as usize));
        let resume = refused + 2;
        assert!(w.push(
            &frames(resume * chunk, chunk as usize, 1),
            stamp(resume * chunk)
        ));
        assert_eq!(a.drain(&mut block), Ok(3 * chunk as usize));
        assert_eq!(block.first_frame, refused * chunk);
        let s = a.stats(0.0);
        assert_eq!(s.ring_full_frames, 2 * chunk);
        assert_eq!((s.overruns, s.dropped_frames), (1, 2 * chunk));
        assert_eq!(block.samples[2 * chunk as usize], value(resume * chunk, 0));
    }

    #[test]
    fn non_finite_samples_become_zero_and_are_counted() {
        let (mut w, mut a) =
            BlockAssembler::new(&map(2, &[0, 1]), RATE, "test", Default::default()).unwrap();
        let data = [0.5, f32::NAN, f32::INFINITY, -0.25, f32::NEG_INFINITY, 1.0];
        assert!(w.push(&data, stamp(0)));
        let mut block = AudioBlock::default();
        assert_eq!(a.drain(&mut block), Ok(3));
        assert_eq!(block.samples, vec![0.5, 0.0, 0.0, -0.25, 0.0, 1.0]);
        assert_eq!(a.stats(0.0).non_finite, 3);
    }

    #[test]
    fn integer_formats_convert_to_full_scale() {
        assert_eq!(i16::MIN.to_f32(), -1.0);
        assert_eq!(0i16.to_f32(), 0.0);
        assert!((i16::MAX.to_f32() - 1.0).abs() < 1e-4);
        assert_eq!(i32::MIN.to_f32(), -1.0);
        assert_eq!((1i32 << 30).to_f32(), 0.5);
        assert!((i32::MAX.to_f32() - 1.0).abs() < 1e-6);
        assert_eq!(32_768u16.to_f32(), 0.0);
        assert_eq!(0u16.to_f32(), -1.0);
        assert_eq!(0.25f64.to_f32(), 0.25);
        // Through the writer: an i16 device's frames arrive as f32.
        let (mut w, mut a) =
            BlockAssembler::new(&map(2, &[1]), RATE, "test", Default::default()).unwrap();
        assert!(w.push(&[0i16, -16_384, 7, 16_384], stamp(0)));
        let mut block = AudioBlock::default();
        a.drain(&mut block).unwrap();
        assert_eq!(block.samples, vec![-0.5, 0.5]);
    }

    #[test]
    fn a_gap_too_long_to_fill_stops_the_capture() {
        let (mut w, mut a) =
            BlockAssembler::new(&map(1, &[0]), RATE, "test", Default::default()).unwrap();
        assert!(w.push(&frames(0, 441, 1), stamp(0)));
        let later = 3 * RATE as u64;
        assert!(w.push(&frames(later, 441, 1), stamp(later)));
        let mut block = AudioBlock::default();
        let err = a.drain(&mut block).unwrap_err();
        assert!(
            matches!(err, MicError::Stalled { seconds, .. } if (seconds - 2.99).abs() < 1e-3),
            "{err:?}"
        );
        assert_eq!(a.drain(&mut block), Err(err), "the failure sticks");
    }

    #[test]
    fn stats_report_the_last_callback_age() {
        let (mut w, a) =
            BlockAssembler::new(&map(1, &[0]), RATE, "test", Default::default()).unwrap();
        assert_eq!(a.stats(10.0).last_callback_age, None);
        w.push(&frames(0, 4, 1), stamp(0));
        let age = a.stats(3.5).last_callback_age.unwrap();
        assert!((age - 0.496).abs() < 1e-9, "{age}");
    }

    #[test]
    fn bad_options_are_refused() {
        let m = map(1, &[0]);
        assert!(matches!(
            BlockAssembler::new(&m, 0.0, "t", Default::default()),
            Err(MicError::BadConfig(_))
        ));
        let bad = AssemblerOptions {
            max_gap: f64::NAN,
            ..Default::default()
        };
        assert!(matches!(
            BlockAssembler::new(&m, RATE, "t", bad),
            Err(MicError::BadConfig(_))
        ));
    }

    /// A small deterministic generator for the jitter (xorshift64*).
    struct Jitter(u64);

    impl Jitter {
        /// Uniform in [-1, 1).
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
            x as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    /// The timing claim of the crate's docs: on a 44.1 kHz device whose clock runs 40 ppm fast,
    /// with 256-frame callbacks whose capture timestamps jitter uniformly by ±0.5 ms, the fit after
    /// 60 s puts every frame within one sample period (22.7 µs) of its true capture time, and
    /// during the run, from 10 s on, the newest frame within 2.5 periods.
    #[test]
    fn time_of_frame_is_within_a_sample_period_under_jitter() {
        let true_rate = RATE * (1.0 + 40e-6);
        let t0 = 17.25;
        let chunk = 256usize;
        let chunks = (60.0 * RATE) as u64 / chunk as u64;
        let (mut w, mut a) =
            BlockAssembler::new(&map(1, &[0]), RATE, "test", Default::default()).unwrap();
        let mut jitter = Jitter(0x5eed_1234_abcd_0042);
        let mut block = AudioBlock::default();
        let data = vec![0.0f32; chunk];
        let mut worst_jitter: f64 = 0.0;
        let mut worst_online: f64 = 0.0;
        for k in 0..chunks {
            let first = k * chunk as u64;
            let j = 0.5e-3 * jitter.next();
            worst_jitter = worst_jitter.max(j.abs());
            let truth = t0 + first as f64 / true_rate;
            assert!(w.push(
                &data,
                Stamp {
                    capture: truth + j,
                    arrival: truth + 0.003
                }
            ));
            a.drain(&mut block).unwrap();
            let ahead = first + chunk as u64;
            if truth > t0 + 10.0 {
                let err = a.time_of_frame(ahead) - (t0 + ahead as f64 / true_rate);
                worst_online = worst_online.max(err.abs());
            }
        }
        assert!(worst_jitter > 0.49e-3, "the jitter spans ±0.5 ms");
        let s = a.stats(0.0);
        assert_eq!(s.overruns, 0, "jitter is not taken for gaps");
        let last = chunks * chunk as u64;
        let mut worst_final: f64 = 0.0;
        for n in (0..=last).step_by(97) {
            let err = a.time_of_frame(n) - (t0 + n as f64 / true_rate);
            worst_final = worst_final.max(err.abs());
        }
        // Over 40 seeds the worst of these were 0.61 and 1.69 periods.
        assert!(
            worst_final < 1.0 / RATE,
            "{} periods off after 60 s",
            worst_final * RATE
        );
        assert!(
            worst_online < 2.5 / RATE,
            "{} periods off during the run",
            worst_online * RATE
        );
        let ppm = (s.measured_rate / true_rate - 1.0) * 1e6;
        assert!(ppm.abs() < 1.0, "measured rate {ppm} ppm off");
        // Uniform ±0.5 ms has an RMS of 0.5 / √3 ms; the fit's residual measures it.
        assert!((s.fit_residual / (0.5e-3 / 3f64.sqrt()) - 1.0).abs() < 0.05);
    }
}
