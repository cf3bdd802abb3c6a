//! The term-based problem model: variables in named blocks, costs and
//! constraints written once over a generic scalar, with exact derivatives.
//!
//! # The problem
//! ```text
//! minimise    f(x) = Σ_cost terms c_t(x_t)
//! subject to  g_l ≤ g(x) ≤ g_u,   g = (constraint terms g_t(x_t) stacked)
//!             x_l ≤ x ≤ x_u
//! ```
//! where `x_t` is the list of variables a term reads. The model provides
//! `f`, `∇f`, `g`, the Jacobian `J = ∂g/∂x` (sparse, row-major) and the lower
//! triangle of `∇²L` with `L = σ f + λᵀ g` (sparse, column-major), and
//! implements [`crate::Nlp`].
//!
//! # Mechanism
//! Each term is written once as `fn eval<S: Scalar>(&self, x: &[S], out: &mut [S])`
//! ([`Term`]). When a term is added, it is called once with symbolic inputs
//! ([`Sx`]); every operation records a node of an [`ExprGraph`] — a
//! hash-consed DAG, so common sub-expressions (within and across terms) are
//! stored once and operations on constants are folded. At
//! [`ProblemBuilder::build`] the graph is differentiated symbolically, as
//! CasADi's SX does:
//! - a reverse sweep per output gives `∇f` and each row of `J` as new graph
//!   nodes, with only the entries that are not identically zero (structural
//!   sparsity);
//! - a reverse sweep of `L` (with `σ` and `λ` as graph parameters) gives
//!   `∇L`, and a reverse sweep of each entry `∂L/∂x_j` gives row `j` of the
//!   Hessian (reverse-over-reverse), of which the lower triangle is kept.
//!
//! Everything needed for an [`EvalRequest`](crate::EvalRequest) is then
//! compiled into one flat instruction tape (three tapes: values, first order,
//! full) that runs over a preallocated `f64` work array with recycled
//! registers: one pass computes all requested quantities, sharing every
//! common sub-expression between `f`, `g`, `∇f`, `J` and `∇²L`, with no
//! allocation per evaluation.
//!
//! Why not forward-mode dual numbers: a dual-number Hessian of `n`
//! variables needs `O(n)` hyper-dual passes over every term (or colouring,
//! which is heuristic), and carries a derivative vector through each
//! operation at run time. Recording once and differentiating symbolically
//! moves all of that to build time: the tape contains only the arithmetic of
//! the exact sparse second derivatives, which runs at the speed of
//! straight-line `f64` code.
//!
//! # Limitations
//! - A term is recorded once: it must not branch on the values of its
//!   inputs (there is no `min`, `max` or comparison in [`Scalar`]).
//!   `abs` is available; its derivative at 0 is taken as 0.
//! - Simplifications are algebraic identities over the reals (`x * 0 → 0`,
//!   `x - x → 0`, `x / x → 1`); they hold wherever the original expression is
//!   finite.
//! - Building is `O(Σ size of each derivative's sub-graph)`: fine for sparse
//!   problems, quadratic for dense Hessians.
//! - Terms that cannot be recorded (external code) implement [`CustomTerm`]
//!   with hand-written derivatives; the [`crate::derivative_check`] checks them.
//!
//! # Errors
//! Wrong sizes, bad bounds and unknown ids are [`ModelError`]s at
//! construction. A NaN or infinity produced in an evaluation is an
//! [`EvalError::NonFinite`](crate::EvalError::NonFinite) naming the term
//! (a term whose value is non-finite, else the first term that reads the
//! offending entry's variables) and the point.

mod builder;
mod diff;
mod error;
mod expr;
mod problem;
mod scalar;
mod tape;

pub use builder::{Bounds, CustomTerm, ProblemBuilder, Term, TermId, VarBlock, VarBlockId, VarId};
pub use error::ModelError;
pub use expr::{ExprGraph, Sx};
pub use problem::{ModelStats, Problem};
pub use scalar::Scalar;
