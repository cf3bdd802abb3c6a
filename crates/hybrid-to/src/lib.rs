//! Hybrid (multi-mode) trajectory optimisation.
//!
//! The crate solves nonlinear programs of the form
//!
//! ```text
//! minimise    f(x)            over x ∈ Rⁿ
//! subject to  g_l ≤ g(x) ≤ g_u     (m constraints; equality where g_l = g_u)
//!             x_l ≤ x   ≤ x_u      (bounds; ±∞ allowed)
//! ```
//!
//! [`nlp::Nlp`] is the contract between problem and solver: problems (the
//! term-based model, the `.nl` reader, the multi-mode transcription) implement
//! it, the solvers consume it and return a [`solution::Solution`].
//! The crate is generic: it never names a robot or an object.
//!
//! Problems are usually built with [`model::ProblemBuilder`]: cost and
//! constraint terms written once over [`model::Scalar`], with exact sparse
//! gradients, Jacobians and Lagrangian Hessians from a symbolic expression
//! graph compiled to a flat tape (see [`model`] for the math, the mechanism
//! and its limitations). [`derivative_check`] compares the derivatives of any
//! [`nlp::Nlp`] with finite differences.
//!
//! Sizes: `n` variables, `m` constraints throughout.

pub mod derivative_check;
pub mod linalg;
pub mod model;
pub mod nl;
pub mod nlp;
pub mod problems;
pub mod solution;
pub mod solvers;
pub mod transcription;

pub use nlp::{
    new_structure_id, EvalError, EvalOutput, EvalRequest, HessianRequest, Iterate, Nlp, NlpBounds,
    NlpDims, SparsityPattern,
};
pub use solution::{KktErrors, Solution, SolveStatus, Timings};
pub use solvers::ipm::{BarrierStrategy, IpmSettings, IpmSolver, KktFactorisation};
pub use solvers::qp::{ActiveSetQp, ActiveSetSettings, ActiveSetStatus};
pub use solvers::sqp::{HessianMode, RtiReport, SqpError, SqpRti, SqpSettings, SqpSolver};
