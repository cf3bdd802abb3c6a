//! The error type of the problem readers.

use thiserror::Error;

/// Why a problem file could not be read.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum NlError {
    /// A text `.nl` file is malformed at a line (1-based).
    #[error("line {line}: {message}")]
    Text {
        /// 1-based line number.
        line: usize,
        /// What was expected or found.
        message: String,
    },
    /// A binary `.nl` file is malformed at a byte offset.
    #[error("byte offset {offset}: {message}")]
    Binary {
        /// 0-based byte offset.
        offset: usize,
        /// What was expected or found.
        message: String,
    },
    /// The file uses a construct the solvers cannot handle.
    #[error("unsupported construct: {construct}")]
    Unsupported {
        /// The construct, named (e.g. "integer variables", "complementarity constraints").
        construct: String,
    },
    /// A Hock-Schittkowski-format problem is malformed.
    #[error("problem {problem}, line {line}: {message}")]
    PlainMath {
        /// The problem's name (e.g. "HS71"), or "" before the first problem.
        problem: String,
        /// 1-based line number in the document.
        line: usize,
        /// What was expected or found.
        message: String,
    },
    /// The model rejected the parsed problem (bounds, starting point, sizes).
    #[error("model: {0}")]
    Model(#[from] crate::model::ModelError),
    /// The parsed problem is inconsistent (sizes, bounds).
    #[error("invalid problem: {0}")]
    Invalid(String),
    /// Reading or writing a file failed.
    #[error("i/o error on {path}: {message}")]
    Io {
        /// The file concerned.
        path: String,
        /// The operating system's message.
        message: String,
    },
}
