//! Errors of feature extraction and of WAV input.

/// Why features could not be computed, or a WAV file could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FeatureError {
    /// A window did not have the length the extractor was built for.
    #[error("window of {got} samples, the extractor was built for {expected}")]
    WindowLength {
        /// Samples the extractor expects.
        expected: usize,
        /// Samples it was given.
        got: usize,
    },
    /// A window too short to analyse (the constant-Q transform halves it before its first octave).
    #[error("a window must hold at least {min} samples, got {got}")]
    WindowTooShort {
        /// The smallest usable window.
        min: usize,
        /// The window asked for.
        got: usize,
    },
    /// A window or hop duration that is not a positive, finite number of seconds.
    #[error("{what} must be a positive, finite duration in seconds, got {value}")]
    BadDuration {
        /// `window` or `hop`.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A window or hop longer than sous analyses.
    #[error("{what} must be at most {max} s, got {value}")]
    TooLong {
        /// `window` or `hop`.
        what: &'static str,
        /// The longest accepted, seconds.
        max: f64,
        /// The value given.
        value: f64,
    },
    /// An analysis that would compute more windows than sous does in one run.
    #[error(
        "{windows} windows of {channels} channel(s) is more than the {max} channel-windows sous analyses at once; use a longer hop"
    )]
    TooManyWindows {
        /// Windows in the file at this hop.
        windows: usize,
        /// Channels of the file.
        channels: usize,
        /// The most channel-windows analysed.
        max: usize,
    },
    /// A sample that is NaN or infinite.
    #[error("sample {index} of channel {channel} is not finite ({value})")]
    NonFinite {
        /// Channel of the sample.
        channel: usize,
        /// Index of the sample within its channel.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Audio at a sample rate other than the one the features are defined for.
    #[error("sample rate {got} Hz, the features are defined at {expected} Hz")]
    SampleRate {
        /// The only supported rate.
        expected: u32,
        /// The rate of the input.
        got: u32,
    },
    /// A buffer or stream with the wrong number of channels.
    #[error("{got} channels, expected {expected}")]
    ChannelCount {
        /// Channels expected.
        expected: usize,
        /// Channels given.
        got: usize,
    },
    /// A WAV sample format that is not supported.
    #[error("unsupported WAV sample format: {0}")]
    UnsupportedFormat(String),
    /// A WAV file without samples.
    #[error("the file holds no samples")]
    Empty,
    /// A WAV file shorter than one analysis window.
    #[error("{samples} samples per channel, shorter than one window of {window} samples")]
    ShorterThanWindow {
        /// Samples per channel in the file.
        samples: usize,
        /// Samples in one window.
        window: usize,
    },
    /// A WAV file that ends before its header says it should, or is otherwise malformed.
    #[error("not a readable WAV file: {0}")]
    Wav(String),
    /// The file could not be opened or read.
    #[error("{0}")]
    Io(#[from] std::io::Error),
}
