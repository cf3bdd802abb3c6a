//! Reading problems from text: AMPL `.nl` files (and writing `.sol` files),
//! and the plain-math format of the Hock-Schittkowski reference problems.
//!
//! Readers produce a [`ProblemExpr`]: an [`ExprGraph`] of the objective and
//! constraint functions with bounds and starting point, evaluable in `f64`
//! on its own.

pub mod compile;
pub mod driver;
pub mod error;
pub mod expr;
pub mod plain_math;

pub use compile::{eval_nodes, CompiledNlp};
pub use error::NlError;
pub use expr::{BinaryOp, ConstraintExpr, ExprGraph, Node, NodeId, ProblemExpr, Sense, UnaryOp};
pub mod options;
pub mod reader;
pub mod sol;
mod source;

pub use reader::{read_nl, NlHeader, NlModel};
