//! The crate's one error type.

use thiserror::Error;

/// What went wrong: a parameter out of its domain, or an input the model cannot take.
///
/// Every variant names the offending value, so a labelling run over many recordings can say which
/// setting or which sample was at fault. A failed call leaves the detector's state as it was.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// A Normal-Gamma prior parameter is non-finite or out of its domain.
    #[error("changepoint: prior parameter {name} = {value} is invalid: {requirement}")]
    InvalidPrior {
        /// `mu0`, `kappa0`, `alpha0` or `beta0`.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be.
        requirement: &'static str,
    },
    /// The constant hazard's expected run length λ is non-finite or below 1 (H = 1/λ must be a
    /// probability).
    #[error("changepoint: hazard lambda = {lambda} is invalid: it must be finite and at least 1")]
    InvalidHazard {
        /// The value given.
        lambda: f64,
    },
    /// A bounded run-length window must keep at least run lengths 0 and 1.
    #[error("changepoint: max run length {max} is invalid: it must be at least 1")]
    InvalidMaxRunLength {
        /// The value given.
        max: usize,
    },
    /// An observation was NaN or infinite; it was not applied.
    #[error("changepoint: observation {index} is not finite ({value})")]
    NonFiniteObservation {
        /// 0-based index of the observation in the stream since the last reset.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// An observation so far from the data seen that the model's sufficient statistics would
    /// overflow f64; it was not applied.
    #[error("changepoint: observation {index} = {value} overflows the model's statistics")]
    Overflow {
        /// 0-based index of the observation in the stream since the last reset.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A changepoint-extraction option is out of its domain.
    #[error("changepoint: option {name} = {value} is invalid: {requirement}")]
    InvalidOption {
        /// The option's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be.
        requirement: &'static str,
    },
    /// A force-gradient parameter is non-finite or out of its domain.
    #[error("changepoint: gradient parameter {name} = {value} is invalid: {requirement}")]
    InvalidGradient {
        /// `sample_rate`, `slope`, `window` or `min_level`.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be.
        requirement: &'static str,
    },
    /// A sample of a signal given to the gradient detector was NaN or infinite.
    #[error("changepoint: signal sample {index} is not finite ({value})")]
    NonFiniteSample {
        /// 0-based index of the sample.
        index: usize,
        /// The value given.
        value: f64,
    },
}
