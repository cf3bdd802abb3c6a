//! Errors detected while building a model.

use thiserror::Error;

/// A problem that cannot be built as specified. Every variant names what is
/// wrong (block or term name, index, sizes).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A variable block or term of length/dimension 0.
    #[error("`{name}` has no entries (length 0)")]
    Empty {
        /// Name of the block or term.
        name: String,
    },
    /// A vector of the wrong length (bounds, initial values).
    #[error("`{name}`: {what} has length {got}, expected {expected}")]
    WrongLength {
        /// Name of the block or term.
        name: String,
        /// Which vector.
        what: String,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A bound pair with `lower > upper` or a NaN.
    #[error("`{name}` entry {index}: invalid bounds [{lower}, {upper}]")]
    InvalidBounds {
        /// Name of the block or term.
        name: String,
        /// Entry index inside the block or term.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// An initial value that is NaN or infinite.
    #[error("block `{name}` entry {index}: initial value {value} is not finite")]
    NonFiniteInitial {
        /// Block name.
        name: String,
        /// Entry index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A block id that does not belong to this builder.
    #[error("unknown variable block id {id}")]
    UnknownBlock {
        /// The raw id.
        id: usize,
    },
    /// An index past the end of a block.
    #[error("block `{name}`: index {index} out of range (length {len})")]
    IndexOutOfRange {
        /// Block name.
        name: String,
        /// The index asked for.
        index: usize,
        /// Block length.
        len: usize,
    },
    /// A variable id that does not belong to this builder.
    #[error("term `{term}`: variable {index} does not exist (n = {n})")]
    UnknownVariable {
        /// Term name.
        term: String,
        /// The raw variable index.
        index: usize,
        /// Number of variables.
        n: usize,
    },
    /// A term left one of its outputs unwritten.
    #[error("term `{term}` did not write output {row}")]
    OutputNotWritten {
        /// Term name.
        term: String,
        /// Output row inside the term.
        row: usize,
    },
    /// A custom term's derivative structure is malformed.
    #[error("custom term `{term}`: {message}")]
    InvalidStructure {
        /// Term name.
        term: String,
        /// What is wrong.
        message: String,
    },
    /// Expressions of two different [`ExprGraph`](super::ExprGraph)s were combined.
    #[error("an expression of another graph was used (term `{term}`)")]
    ForeignExpression {
        /// Term name, or `<graph>` when detected at build time.
        term: String,
    },
    /// The model exceeds the 2³² node / variable limit.
    #[error("model too large: {what}")]
    TooLarge {
        /// What overflowed.
        what: String,
    },
}
