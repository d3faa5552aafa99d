//! The capture when sous is built without the `live-audio` feature: the same API, and
//! [`Capture::open`] says what to rebuild.

use crate::assemble::CaptureStats;
use crate::clock::FrameClock;
use crate::config::{MicConfig, SampleKind};
use crate::error::MicError;
use sous_api::AudioBlock;
use std::convert::Infallible;
use std::time::Instant;

/// The contact microphones, capturing. Without the `live-audio` feature no value of it exists:
/// [`Capture::open`] fails with [`MicError::NotBuilt`], so a backend's code is the same either way.
#[derive(Debug)]
pub struct Capture {
    never: Infallible,
}

impl Capture {
    /// Fails with [`MicError::NotBuilt`] once the configuration checks out (a wrong
    /// configuration is reported first).
    pub fn open(config: &MicConfig, epoch: Instant) -> Result<Capture, MicError> {
        let _ = epoch;
        config.validate()?;
        Err(MicError::NotBuilt)
    }

    /// Fails with [`MicError::NotBuilt`].
    pub fn list_devices() -> Result<Vec<String>, MicError> {
        Err(MicError::NotBuilt)
    }

    /// Never called: no capture exists.
    pub fn drain(&mut self, out: &mut AudioBlock) -> Result<(), MicError> {
        let _ = out;
        match self.never {}
    }

    /// Never called: no capture exists.
    pub fn stats(&self) -> CaptureStats {
        match self.never {}
    }

    /// Never called: no capture exists.
    pub fn callback_lag(&self) -> f64 {
        match self.never {}
    }

    /// Never called: no capture exists.
    pub fn time_of_frame(&self, frame: u64) -> f64 {
        let _ = frame;
        match self.never {}
    }

    /// Never called: no capture exists.
    pub fn frame_at_time(&self, t: f64) -> f64 {
        let _ = t;
        match self.never {}
    }

    /// Never called: no capture exists.
    pub fn clock(&self) -> &FrameClock {
        match self.never {}
    }

    /// Never called: no capture exists.
    pub fn device(&self) -> &str {
        match self.never {}
    }

    /// Never called: no capture exists.
    pub fn format(&self) -> SampleKind {
        match self.never {}
    }

    /// Never called: no capture exists.
    pub fn device_channels(&self) -> usize {
        match self.never {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MicChannel;

    #[test]
    fn open_without_the_feature_says_what_to_rebuild() {
        let config = MicConfig {
            device: "Scarlett".into(),
            rate: 48_000.0,
            channels: vec![MicChannel {
                name: "knife".into(),
                channel: 0,
            }],
        };
        assert_eq!(
            Capture::open(&config, Instant::now()).unwrap_err(),
            MicError::NotBuilt
        );
        assert_eq!(Capture::list_devices(), Err(MicError::NotBuilt));
        let bad = MicConfig {
            channels: vec![],
            ..config
        };
        assert!(matches!(
            Capture::open(&bad, Instant::now()),
            Err(MicError::BadConfig(_))
        ));
    }
}
