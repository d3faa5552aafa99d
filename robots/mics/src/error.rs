//! Why the microphones could not be opened or stopped delivering.

/// Why the microphones could not be opened, or why capture stopped.
///
/// The errors of [`Capture::open`](crate::Capture::open) (every variant but [`MicError::Stream`] and
/// [`MicError::Stalled`]) come before anything moves: a command exits 2 on them. [`MicError::Stream`]
/// and [`MicError::Stalled`] come from [`Capture::drain`](crate::Capture::drain) during a run: a
/// sensor failure stops motion. Every message says what to do about it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MicError {
    /// The microphone configuration itself is wrong (no channels, a rate that is not a whole
    /// number of Hz, two microphones on one channel …).
    #[error("microphones: {0}")]
    BadConfig(String),

    /// No input device's name contains the configured `device`.
    #[error(
        "no audio input device's name contains \"{wanted}\"; the input devices are: {}. \
         Set the microphones' `device` to a part of one of these names, and check that the \
         audio interface is plugged in and powered",
        list_or_none(available)
    )]
    NoDevice {
        /// The configured substring.
        wanted: String,
        /// The names of the input devices there are.
        available: Vec<String>,
    },

    /// Several input devices' names contain the configured `device`.
    #[error(
        "\"{wanted}\" names several audio input devices: {}. Make the microphones' `device` \
         longer so that it names exactly one",
        list_or_none(matches)
    )]
    AmbiguousDevice {
        /// The configured substring.
        wanted: String,
        /// The names of every input device that contains it.
        matches: Vec<String>,
    },

    /// The device cannot capture at the configured rate.
    #[error(
        "the audio input device \"{device}\" cannot capture at {wanted} Hz; it supports {supported}. \
         Set the microphones' `rate` to one of these"
    )]
    WrongRate {
        /// The device's name.
        device: String,
        /// The configured rate (Hz).
        wanted: f64,
        /// What the device supports, for people (`44100-96000 Hz with 8 channels (f32)`).
        supported: String,
    },

    /// The device has fewer input channels than the configured channels need.
    #[error(
        "the audio input device \"{device}\" has {has} input channels at this rate, but the \
         microphones read channels up to {}, so they need {wanted}. Channels count from 0 (the \
         interface's input 1 is channel 0): use channels below {has}, or another device",
        wanted.saturating_sub(1)
    )]
    TooFewChannels {
        /// The device's name.
        device: String,
        /// How many channels the configuration needs (its highest channel index plus one).
        wanted: usize,
        /// The most input channels the device offers at the configured rate.
        has: usize,
    },

    /// The device offers no sample format sous can convert (f32, f64, i16, i32, u16).
    #[error(
        "the audio input device \"{device}\" offers only the sample formats {formats} at this rate \
         and channel count, and sous reads f32, f64, i16, i32 or u16. Choose another device or \
         another rate"
    )]
    UnsupportedFormat {
        /// The device's name.
        device: String,
        /// The formats it offers, for people.
        formats: String,
    },

    /// The sound system could not list its devices.
    #[error(
        "the sound system could not list its input devices: {0}. Check that it works on this \
         machine (`arecord -l` lists the capture devices) and that this user may use audio \
         (the `audio` group)"
    )]
    Host(String),

    /// The device was found but its stream could not be started.
    #[error(
        "could not start capturing from \"{device}\": {message}. Check that no other program \
         holds the device and that this user may use audio (the `audio` group), then run again"
    )]
    Open {
        /// The device's name.
        device: String,
        /// What the sound system said.
        message: String,
    },

    /// The running stream failed (the device was unplugged, the driver gave up).
    #[error(
        "the microphone stream failed: {0}. Motion was stopped; check the audio interface's cable \
         and power, then run again"
    )]
    Stream(String),

    /// The device stopped delivering audio, or skipped so much that the run's audio no longer lines
    /// up with the robot.
    #[error(
        "the microphones of \"{device}\" delivered nothing for {seconds:.3} s. Motion was stopped; \
         check the audio interface's cable and that no other program holds it, then run again"
    )]
    Stalled {
        /// The device's name.
        device: String,
        /// How long (s) the audio was missing.
        seconds: f64,
    },

    /// The live capture was not compiled in.
    #[error(
        "this sous was built without the `live-audio` feature, so it cannot capture the contact \
         microphones. Rebuild sous with the `live-audio` feature (it needs ALSA's development \
         files: `apt-get install libasound2-dev pkg-config`), or remove `microphones` from the \
         setup file"
    )]
    NotBuilt,
}

/// The names, comma-separated, or `(none)`.
fn list_or_none(names: &[String]) -> String {
    if names.is_empty() {
        "(none)".into()
    } else {
        names
            .iter()
            .map(|n| format!("\"{n}\""))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_device_lists_the_devices_and_says_what_to_do() {
        let e = MicError::NoDevice {
            wanted: "Focusrite".into(),
            available: vec!["HDA Intel PCH".into(), "USB Audio CODEC".into()],
        };
        let m = e.to_string();
        assert!(m.contains("\"Focusrite\""), "{m}");
        assert!(m.contains("\"HDA Intel PCH\", \"USB Audio CODEC\""), "{m}");
        assert!(m.contains("Set the microphones' `device`"), "{m}");
        let none = MicError::NoDevice {
            wanted: "x".into(),
            available: vec![],
        };
        assert!(none.to_string().contains("(none)"));
    }

    #[test]
    fn too_few_channels_names_the_highest_channel() {
        let m = MicError::TooFewChannels {
            device: "Scarlett 2i2".into(),
            wanted: 4,
            has: 2,
        }
        .to_string();
        assert!(m.contains("has 2 input channels"), "{m}");
        assert!(m.contains("channels up to 3, so they need 4"), "{m}");
    }

    #[test]
    fn not_built_names_the_feature() {
        let m = MicError::NotBuilt.to_string();
        assert!(
            m.starts_with("this sous was built without the `live-audio` feature"),
            "{m}"
        );
        assert!(m.contains("Rebuild sous"), "{m}");
    }
}
