//! The crate's error type.

use thiserror::Error;

/// Everything that can go wrong in this crate. Library code returns these instead of panicking.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WaveletError {
    /// The wavelet name is not one of the supported PyWavelets names.
    #[error(
        "unknown wavelet '{name}': expected haar, db1..db10, sym2..sym10, coif1..coif5, \
         bior/rbio 1.1 1.3 1.5 2.2 2.4 2.6 2.8 3.1 3.3 3.5 3.7 3.9 4.4 5.5 6.8"
    )]
    UnknownWavelet {
        /// The name that was asked for.
        name: String,
    },
    /// The boundary mode name is not known.
    #[error(
        "unknown boundary mode '{name}': expected zero, constant, symmetric, reflect, periodic, smooth, periodization"
    )]
    UnknownMode {
        /// The name that was asked for.
        name: String,
    },
    /// A user-supplied filter bank is unusable.
    #[error("invalid filter bank '{name}': {reason}")]
    InvalidFilterBank {
        /// Name given to the filter bank.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The sliding window is shorter than the estimator allows.
    #[error("window of {window} samples is too short: the estimator needs at least {min}")]
    WindowTooShort {
        /// Requested window length.
        window: usize,
        /// Minimum window length.
        min: usize,
    },
    /// A buffer or coefficient array has the wrong length.
    #[error("length mismatch in {what}: expected {expected}, got {got}")]
    LengthMismatch {
        /// Which argument.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Length supplied.
        got: usize,
    },
    /// A coefficient array is too short for the filter.
    #[error("{what}: needs at least {min} coefficients for this filter, got {got}")]
    TooShort {
        /// Which argument.
        what: &'static str,
        /// Minimum length.
        min: usize,
        /// Length supplied.
        got: usize,
    },
    /// A transform was asked of an empty signal.
    #[error("empty input: {what} needs at least one sample")]
    EmptySignal {
        /// Which operation.
        what: &'static str,
    },
    /// The number of decomposition levels is not usable.
    #[error("invalid decomposition level {level}: {reason}")]
    InvalidLevel {
        /// Requested level.
        level: usize,
        /// Why it is refused.
        reason: &'static str,
    },
    /// The stationary transform needs a length divisible by `2^level`.
    #[error("stationary transform of level {level} needs a length divisible by 2^{level}; got {len}")]
    SwtLength {
        /// Signal length.
        len: usize,
        /// Requested level.
        level: usize,
    },
    /// A numeric parameter is out of its domain (negative or non-finite noise level, …).
    #[error("invalid parameter {what} = {value}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// Value supplied.
        value: f64,
    },
}
