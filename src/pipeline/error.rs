//! The pipeline's error type.

use thiserror::Error;

/// Everything that can stop the catching pipeline.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// A setting is out of range.
    #[error("invalid pipeline setting `{name}`: {reason}")]
    InvalidSetting {
        /// The field.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// An input (state, plan, measurement) is malformed.
    #[error("invalid input `{name}`: {reason}")]
    InvalidInput {
        /// What was passed.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// Planning was asked for before the filter had enough data.
    #[error("not enough data: {have_s:.3} s of measurements, {need_s:.3} s needed")]
    NotReady {
        /// Span of the measurements so far (s).
        have_s: f64,
        /// Span needed (s).
        need_s: f64,
    },
    /// The estimator or predictor failed.
    #[error("estimation: {0}")]
    Estimation(#[from] estimation::EstimationError),
    /// Contact selection failed.
    #[error("contact selection: {0}")]
    Contact(#[from] contact::ContactError),
    /// The IK, kinematics or force set points failed.
    #[error("robot driver: {0}")]
    Driver(#[from] iiwa_driver::DriverError),
}

impl PipelineError {
    pub(crate) fn setting(name: &'static str, reason: impl Into<String>) -> Self {
        Self::InvalidSetting {
            name,
            reason: reason.into(),
        }
    }

    pub(crate) fn input(name: &'static str, reason: impl Into<String>) -> Self {
        Self::InvalidInput {
            name,
            reason: reason.into(),
        }
    }
}

/// Results of the pipeline.
pub type Result<T> = std::result::Result<T, PipelineError>;
