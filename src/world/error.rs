//! The world's error type.

use thiserror::Error;

/// Everything that can go wrong when setting up or driving a [`World`](super::World).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum WorldError {
    /// A configuration or input parameter is out of its valid range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// The offending field.
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// An arm index other than 0 or 1.
    #[error("arm index {arm} out of range (the world has arms 0 and 1)")]
    InvalidArm {
        /// The index that was passed.
        arm: usize,
    },
    /// A state, command or duration contains NaN or infinity.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which input.
        what: String,
    },
    /// The body or environment failed its own validation.
    #[error("invalid object model: {0}")]
    Model(#[from] estimation::EstimationError),
    /// An environment variant the world does not simulate.
    #[error("unsupported environment variant")]
    UnsupportedEnvironment,
    /// The simulation produced a non-finite state (a parameter set outside the stable range).
    #[error("simulation diverged at t = {t} s")]
    Diverged {
        /// Simulated time of the failure (s).
        t: f64,
    },
}

impl WorldError {
    /// An [`WorldError::InvalidParameter`] for `name` with `reason`.
    pub(crate) fn invalid(name: &str, reason: impl Into<String>) -> Self {
        Self::InvalidParameter {
            name: name.to_owned(),
            reason: reason.into(),
        }
    }

    /// A [`WorldError::NonFinite`] for `what`.
    pub(crate) fn non_finite(what: &str) -> Self {
        Self::NonFinite {
            what: what.to_owned(),
        }
    }
}
