//! Line-search sequential quadratic programming with real-time iterations.
//!
//! At an iterate `(x, λ, z)` the solver solves the QP sub-problem
//!
//! ```text
//! minimise_d  ½ dᵀ H̃ d + ∇f(x)ᵀ d      (H̃: convexified Hessian)
//! subject to  g_l ≤ g(x) + J(x) d ≤ g_u,   x_l ≤ x + d ≤ x_u
//! ```
//!
//! with `H` the exact Hessian of `L = σ f + λᵀ g` (or a damped-BFGS
//! approximation, [`HessianMode`]).
//!
//! QP sub-problems ([`QpSolverKind`]): by default the crate's primal-dual
//! active-set solver ([`crate::solvers::qp::ActiveSetQp`]) on the sparse KKT
//! matrix, warm-started from the previous QP's working set (seeded from the
//! start multipliers), with `H` as it is: the KKT inertia decides on a
//! diagonal shift. If that QP is not solved (iteration limit, numerical
//! trouble, an inconsistent linearisation) or its multipliers exceed the
//! elastic penalty, the iteration takes the Clarabel path. There `H̃` is `H`
//! made positive definite (each candidate tested by an `LDLᵀ` factorisation):
//! `H` itself if it is; else `H + ρ (J_Aᵀ J_A + I_A)` on the predicted active
//! set `A` (equalities, fixed variables, inequalities and bounds with
//! non-negligible multipliers), with the matching linear term so that the
//! added `½ ρ ‖J_A d − r_A‖²` vanishes with its gradient where the predicted
//! constraints hold; else `H + δ I` with `δ` on Ipopt's ladder. The QP goes to
//! Clarabel in cone form (zero cone for equalities and fixed variables,
//! non-negative cone for each finite side of each inequality and bound). The
//! matrices are laid out once and updated in place, so Clarabel's set-up runs
//! once per problem. The QP multipliers are the new `λ, z`.
//!
//! Globalisation: backtracking on the l1 exact-penalty merit
//! `φ(x) = σ f(x) + ν ‖viol g(x)‖₁` (penalty `ν ≥ 1.1 ‖λ_QP‖∞`, raised by
//! Nocedal & Wright's model rule (18.36) when the step would not descend,
//! never decreased), with one second-order correction when the full step is
//! rejected (the QP re-solved with `g(x + d) − J d` in place of `g(x)`,
//! which overcomes the Maratos effect).
//!
//! Inconsistent linearisations: if the QP is infeasible (or Clarabel fails,
//! or its multipliers exceed the elastic penalty),
//! the elastic QP is solved, with slacks `p, q ≥ 0` on every constraint
//! (`g + J d + p − q`) and penalty `ν_e Σ (p + q)`. When even that step cannot
//! reduce the linearised l1 infeasibility the point is a stationary point of
//! the infeasibility and the solve ends `LocallyInfeasible`.
//!
//! Termination on Ipopt's scaled KKT error (max of primal infeasibility,
//! dual infeasibility and complementarity, the latter two divided by a
//! multiplier-size factor), measured both with the current multipliers and
//! with the QP's; acceptable-level, iteration and wall-time limits.
//! The problem is scaled internally by Ipopt's gradient-based rule
//! (objective and each constraint so that their gradient max-norm at the
//! start point is ≤ 100); reported values are in user units.
//!
//! [`SqpRti`] keeps the primal-dual point between calls and runs a fixed
//! number of iterations per call (Diehl's real-time iteration) for a
//! problem whose bounds or parameters changed in between.
//!
//! # Limitations
//! - Each working-set change of the active-set QP refactorises the whole KKT
//!   matrix; one factorisation is the floor of an RTI step's cost.
//! - On the Clarabel path the Hessian is made positive definite on the
//!   whole space (Clarabel needs a convex QP), and Clarabel, an
//!   interior-point solver, cannot warm-start: each QP costs ~10–30 sparse
//!   factorisations.
//! - Damped BFGS is dense (`O(n²)` memory and work per iteration).
//! - Bounds are never relaxed: the elastic mode applies to general
//!   constraints only.

mod active_set_step;
mod core;
mod error;
mod hessian;
mod kkt;
mod problem;
mod qp;
mod rti;
mod settings;
mod solver;

pub use error::SqpError;
pub use rti::{RtiReport, SqpRti};
pub use settings::{HessianMode, QpSolverKind, SqpSettings};
pub use solver::SqpSolver;
