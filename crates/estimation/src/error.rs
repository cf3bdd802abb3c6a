//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in this crate. Rejected inputs leave the filter untouched.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EstimationError {
    /// A setting or model parameter is out of range (non-positive mass, NaN noise, ...).
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Name of the parameter.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A measurement's timestamp is not strictly after the last accepted one
    /// (out of order or duplicate).
    #[error("measurement at t = {t} s is not after the last accepted time {last} s")]
    NonIncreasingTime {
        /// Timestamp of the rejected measurement (s).
        t: f64,
        /// Timestamp of the last accepted measurement (s).
        last: f64,
    },
    /// A measurement holds NaN or infinite values.
    #[error("measurement at t = {t} s has a non-finite value")]
    NonFiniteMeasurement {
        /// Timestamp of the rejected measurement (s, may itself be NaN).
        t: f64,
    },
    /// A measured quaternion is too far from unit norm to be renormalised.
    #[error("measurement at t = {t} s: quaternion norm {norm} is outside 1 +- {tolerance}")]
    NonUnitQuaternion {
        /// Timestamp of the rejected measurement (s).
        t: f64,
        /// Norm of the measured quaternion.
        norm: f64,
        /// Accepted deviation of the norm from 1.
        tolerance: f64,
    },
    /// The filter has not received enough samples to initialise.
    #[error("the filter is not initialised yet ({have} of {need} samples)")]
    NotInitialised {
        /// Samples buffered so far.
        have: usize,
        /// Samples needed.
        need: usize,
    },
    /// A requested time lies before the time of the state it should start from.
    #[error("requested time {t} s is before the start time {start} s")]
    TimeBeforeStart {
        /// Requested time (s).
        t: f64,
        /// Start time (s).
        start: f64,
    },
    /// The requested knot times are not finite and non-decreasing.
    #[error("knot {index} at t = {t} s is not finite or precedes the previous knot")]
    BadKnot {
        /// Index of the offending knot.
        index: usize,
        /// Its time (s).
        t: f64,
    },
    /// An initial state holds NaN or infinite values.
    #[error("the state is not finite")]
    NonFiniteState,
    /// A linear-algebra step failed (singular innovation covariance, diverged state, ...).
    #[error("numerical failure in {step}")]
    NumericalFailure {
        /// The step that failed.
        step: String,
    },
    /// A data file could not be read.
    #[error("cannot read {path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// The operating-system error.
        reason: String,
    },
    /// A data file is malformed.
    #[error("{path}, line {line}: {reason}")]
    Parse {
        /// The file.
        path: String,
        /// One-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

impl EstimationError {
    pub(crate) fn invalid(name: &str, reason: impl Into<String>) -> Self {
        Self::InvalidParameter {
            name: name.to_owned(),
            reason: reason.into(),
        }
    }
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, EstimationError>;
