//! Errors of the SQP solver's set-up (solver outcomes are statuses).

use thiserror::Error;

/// Why an SQP solver or real-time-iteration object could not be set up.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SqpError {
    /// A settings field is out of range.
    #[error("invalid SQP setting `{name}`: {reason}")]
    InvalidSetting {
        /// Field name.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The problem's sizes, sparsity or bounds are inconsistent.
    #[error("invalid problem data: {0}")]
    InvalidProblem(String),
    /// The problem failed to evaluate at the start point.
    #[error("evaluation failed at the start point: {0}")]
    Evaluation(#[from] crate::nlp::EvalError),
    /// The QP sub-problem solver rejected the sub-problem's structure.
    #[error("QP sub-problem set-up failed: {0}")]
    QpSetup(String),
}
