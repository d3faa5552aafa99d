//! The live capture through cpal (the `live-audio` feature).

use crate::assemble::{
    AssemblerOptions, BlockAssembler, CaptureStats, DeviceSample, STALL_TIMEOUT, START_TIMEOUT,
    Stamp,
};
use crate::clock::{CallbackClock, FrameClock};
use crate::config::{ChannelMap, ConfigRange, MicConfig, SampleKind, choose_config, choose_device};
use crate::error::MicError;
use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
use sous_api::AudioBlock;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// What the stream's error callback tells the control loop.
#[derive(Debug)]
struct Health {
    failed: AtomicBool,
    message: Mutex<Option<String>>,
    xruns: AtomicU64,
    /// f64 bits of the last [`CallbackClock::lag`].
    lag: AtomicU64,
}

impl Health {
    /// Sorts a stream error: an xrun is counted (the gap it leaves is found in the timestamps), a
    /// refused real-time priority or a rerouting is harmless, anything else stops the run.
    fn report(&self, e: &cpal::Error) {
        match e.kind() {
            cpal::ErrorKind::Xrun => {
                self.xruns.fetch_add(1, Ordering::Relaxed);
            }
            cpal::ErrorKind::RealtimeDenied | cpal::ErrorKind::DeviceChanged => {}
            _ => {
                // Never wait in a callback: if the control loop is reading the message right now,
                // the flag alone says the stream failed.
                if let Ok(mut m) = self.message.try_lock() {
                    m.get_or_insert_with(|| e.to_string());
                }
                self.failed.store(true, Ordering::Release);
            }
        }
    }
}

/// The contact microphones, capturing: the stream runs on the sound system's own thread and fills
/// a lock-free ring; [`Capture::drain`] empties it once per control cycle.
pub struct Capture {
    /// Kept alive: dropping it stops the stream.
    _stream: cpal::Stream,
    assembler: BlockAssembler,
    health: Arc<Health>,
    epoch: Instant,
    opened: f64,
    device: String,
    format: SampleKind,
    device_channels: usize,
    /// The first failure `drain` returned; it returns it from then on.
    failed: Option<MicError>,
}

impl std::fmt::Debug for Capture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Capture")
            .field("device", &self.device)
            .field("format", &self.format)
            .field("device_channels", &self.device_channels)
            .field("assembler", &self.assembler)
            .field("failed", &self.failed)
            .finish_non_exhaustive()
    }
}

impl Capture {
    /// Finds the input device whose name contains `config.device`, checks that it captures at
    /// `config.rate` with enough channels, and starts an f32 stream from it (converting the
    /// device's i16, i32, u16 or f64 samples), stamped on the clock of `epoch`. Call it before
    /// anything moves: every error here is the setup's or the machine's, to fix before a run.
    pub fn open(config: &MicConfig, epoch: Instant) -> Result<Capture, MicError> {
        config.validate()?;
        let host = cpal::default_host();
        let devices = input_devices(&host)?;
        let names: Vec<String> = devices.iter().map(|(n, _)| n.clone()).collect();
        let index = choose_device(&config.device, &names)?;
        let Some((name, device)) = devices.into_iter().nth(index) else {
            return Err(MicError::NoDevice {
                wanted: config.device.clone(),
                available: names,
            });
        };
        let open_error = |e: cpal::Error| MicError::Open {
            device: name.clone(),
            message: e.to_string(),
        };
        let ranges: Vec<ConfigRange> = device
            .supported_input_configs()
            .map_err(open_error)?
            .map(|r| ConfigRange {
                channels: usize::from(r.channels()),
                min_rate: f64::from(r.min_sample_rate()),
                max_rate: f64::from(r.max_sample_rate()),
                format: sample_kind(r.sample_format()),
            })
            .collect();
        let chosen = choose_config(config, &name, &ranges)?;
        let map = ChannelMap::new(config, &name, chosen.channels)?;
        let (writer, assembler) =
            BlockAssembler::new(&map, config.rate, &name, AssemblerOptions::default())?;
        let stream_config = cpal::StreamConfig {
            channels: u16::try_from(chosen.channels).unwrap_or(u16::MAX),
            // A validated rate is a whole number of Hz up to 192 kHz.
            sample_rate: config.rate as u32,
            buffer_size: cpal::BufferSize::Default,
        };
        let health = Arc::new(Health {
            failed: AtomicBool::new(false),
            message: Mutex::new(None),
            xruns: AtomicU64::new(0),
            lag: AtomicU64::new(f64::NAN.to_bits()),
        });
        let built = match chosen.format {
            SampleKind::F32 => build::<f32>(&device, stream_config, writer, epoch, &health),
            SampleKind::F64 => build::<f64>(&device, stream_config, writer, epoch, &health),
            SampleKind::I32 => build::<i32>(&device, stream_config, writer, epoch, &health),
            SampleKind::I16 => build::<i16>(&device, stream_config, writer, epoch, &health),
            SampleKind::U16 => build::<u16>(&device, stream_config, writer, epoch, &health),
            SampleKind::Other(format) => {
                return Err(MicError::UnsupportedFormat {
                    device: name,
                    formats: format.into(),
                });
            }
        };
        let stream = built.map_err(open_error)?;
        stream.play().map_err(open_error)?;
        Ok(Capture {
            _stream: stream,
            assembler,
            health,
            epoch,
            opened: epoch.elapsed().as_secs_f64(),
            device: name,
            format: chosen.format,
            device_channels: chosen.channels,
            failed: None,
        })
    }

    /// The names of the input devices there are, as [`Capture::open`] matches them (`name (id)`).
    pub fn list_devices() -> Result<Vec<String>, MicError> {
        let host = cpal::default_host();
        Ok(input_devices(&host)?.into_iter().map(|(n, _)| n).collect())
    }

    /// Fills `out` with the audio that arrived since the last call (possibly none; see
    /// [`BlockAssembler::drain`]). Never blocks. Fails, and keeps failing, once the stream has
    /// failed ([`MicError::Stream`]) or stalled ([`MicError::Stalled`]: no callback for
    /// [`STALL_TIMEOUT`], none in the [`START_TIMEOUT`] after opening, or a gap in the audio longer
    /// than a second): the backend then stops the run, since a sensor failure stops motion.
    pub fn drain(&mut self, out: &mut AudioBlock) -> Result<(), MicError> {
        if let Some(e) = &self.failed {
            out.channels = self.assembler.channels();
            out.samples.clear();
            return Err(e.clone());
        }
        let result = self.check_stream().and_then(|()| {
            self.assembler.drain(out)?;
            self.check_silence()
        });
        if let Err(e) = &result {
            out.samples.clear();
            self.failed = Some(e.clone());
        }
        result
    }

    /// Whether the stream's error callback reported a failure.
    fn check_stream(&self) -> Result<(), MicError> {
        if !self.health.failed.load(Ordering::Acquire) {
            return Ok(());
        }
        let message = match self.health.message.try_lock() {
            Ok(m) => m.clone(),
            Err(_) => None,
        };
        Err(MicError::Stream(message.unwrap_or_else(|| {
            format!("the sound system reported an error on \"{}\"", self.device)
        })))
    }

    /// Whether the callbacks stopped coming, or never started.
    fn check_silence(&self) -> Result<(), MicError> {
        let now = self.now();
        let silent = match self.assembler.stats(now).last_callback_age {
            Some(age) if age > STALL_TIMEOUT => Some(age),
            None if now - self.opened > START_TIMEOUT => Some(now - self.opened),
            _ => None,
        };
        match silent {
            Some(seconds) => Err(MicError::Stalled {
                device: self.device.clone(),
                seconds,
            }),
            None => Ok(()),
        }
    }

    /// The capture's figures so far.
    pub fn stats(&self) -> CaptureStats {
        CaptureStats {
            driver_xruns: self.health.xruns.load(Ordering::Relaxed),
            ..self.assembler.stats(self.now())
        }
    }

    /// How much later (s) than its sound-system timestamp the last callback ran, on the backend's
    /// clock ([`CallbackClock::lag`]); NaN before the first callback.
    pub fn callback_lag(&self) -> f64 {
        f64::from_bits(self.health.lag.load(Ordering::Relaxed))
    }

    /// The backend time (s since the epoch) at which frame `frame` was captured; NaN before the
    /// first callback has been drained.
    pub fn time_of_frame(&self, frame: u64) -> f64 {
        self.assembler.time_of_frame(frame)
    }

    /// The (fractional) frame captured at backend time `t`; NaN before the first drained callback.
    pub fn frame_at_time(&self, t: f64) -> f64 {
        self.assembler.frame_at_time(t)
    }

    /// The frame ↔ time fit.
    pub fn clock(&self) -> &FrameClock {
        self.assembler.clock()
    }

    /// The device's name (`name (id)`).
    pub fn device(&self) -> &str {
        &self.device
    }

    /// The sample format the device delivers (converted to f32).
    pub fn format(&self) -> SampleKind {
        self.format
    }

    /// The device's interleaved channel count.
    pub fn device_channels(&self) -> usize {
        self.device_channels
    }

    fn now(&self) -> f64 {
        self.epoch.elapsed().as_secs_f64()
    }
}

/// The input devices with the names `open` matches: `name (id)`.
fn input_devices(host: &cpal::Host) -> Result<Vec<(String, cpal::Device)>, MicError> {
    let devices = host
        .input_devices()
        .map_err(|e| MicError::Host(e.to_string()))?;
    Ok(devices
        .map(|d| {
            let name = d
                .description()
                .map(|x| x.name().to_string())
                .unwrap_or_else(|_| "(unnamed)".into());
            let label = match d.id() {
                Ok(id) => format!("{name} ({})", id.id()),
                Err(_) => name,
            };
            (label, d)
        })
        .collect())
}

fn sample_kind(f: cpal::SampleFormat) -> SampleKind {
    match f {
        cpal::SampleFormat::F32 => SampleKind::F32,
        cpal::SampleFormat::F64 => SampleKind::F64,
        cpal::SampleFormat::I32 => SampleKind::I32,
        cpal::SampleFormat::I16 => SampleKind::I16,
        cpal::SampleFormat::U16 => SampleKind::U16,
        cpal::SampleFormat::I8 => SampleKind::Other("i8"),
        cpal::SampleFormat::I24 => SampleKind::Other("i24"),
        cpal::SampleFormat::I64 => SampleKind::Other("i64"),
        cpal::SampleFormat::U8 => SampleKind::Other("u8"),
        cpal::SampleFormat::U24 => SampleKind::Other("u24"),
        cpal::SampleFormat::U32 => SampleKind::Other("u32"),
        cpal::SampleFormat::U64 => SampleKind::Other("u64"),
        _ => SampleKind::Other("another format"),
    }
}

/// Builds the stream: its data callback stamps each buffer and hands it to the writer; it never
/// allocates, locks or waits.
fn build<S: DeviceSample + cpal::SizedSample>(
    device: &cpal::Device,
    config: cpal::StreamConfig,
    mut writer: crate::assemble::FrameWriter,
    epoch: Instant,
    health: &Arc<Health>,
) -> Result<cpal::Stream, cpal::Error> {
    let mut clock = CallbackClock::new();
    let data_health = Arc::clone(health);
    let error_health = Arc::clone(health);
    device.build_input_stream::<S, _, _>(
        config,
        move |data: &[S], info: &cpal::InputCallbackInfo| {
            let now = epoch.elapsed().as_secs_f64();
            let stamps = info.timestamp();
            let callback = stamps.callback.as_nanos();
            let capture = clock.capture_time(now, callback, stamps.capture.as_nanos());
            data_health
                .lag
                .store(clock.lag(now, callback).to_bits(), Ordering::Relaxed);
            writer.push(
                data,
                Stamp {
                    capture,
                    arrival: now,
                },
            );
        },
        move |e: cpal::Error| error_health.report(&e),
        None,
    )
}

/// The backend that owns a [`Capture`] moves between threads.
const _: fn() = || {
    fn send<T: Send>() {}
    send::<Capture>();
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MicChannel;

    /// Through the real sound system of whatever machine runs the tests (often none): a device
    /// nobody has is refused with the list of those there are, or with the host's own error.
    #[test]
    fn a_device_nobody_has_is_refused_before_anything_starts() {
        let config = MicConfig {
            device: "no such interface 7f3a".into(),
            rate: 48_000.0,
            channels: vec![MicChannel {
                name: "knife".into(),
                channel: 0,
            }],
        };
        match Capture::open(&config, Instant::now()) {
            Err(MicError::NoDevice { wanted, available }) => {
                assert_eq!(wanted, config.device);
                assert_eq!(Capture::list_devices(), Ok(available));
            }
            Err(MicError::Host(_)) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn every_format_cpal_names_has_a_kind() {
        assert_eq!(sample_kind(cpal::SampleFormat::F32), SampleKind::F32);
        assert_eq!(sample_kind(cpal::SampleFormat::I16), SampleKind::I16);
        assert_eq!(
            sample_kind(cpal::SampleFormat::I24),
            SampleKind::Other("i24")
        );
    }
}
