//! A warm-startable sparse QP solver for SQP sub-problems: a primal-dual
//! active-set method on the sparse KKT matrix.
//!
//! The problem, in the step `d ∈ Rⁿ`:
//!
//! ```text
//! minimise    ½ dᵀ H d + qᵀ d
//! subject to  l ≤ A d ≤ u        (m rows; equality where l = u)
//!             d_l ≤ d ≤ d_u      (bounds; ±∞ allowed)
//! ```
//!
//! Method (Hintermüller, Ito & Kunisch's primal-dual active set, the
//! semismooth Newton method on the complementarity conditions): for a
//! working set `W` of rows held at one of their sides, solve the
//! equality-constrained KKT system
//!
//! ```text
//! [ H + δ_w I   A_Wᵀ ] [ d ]   [ −q  ]
//! [ A_W         −δ_c ] [ y ] = [ t_W ]
//! ```
//!
//! then move every violated row into `W` and every row whose multiplier has
//! the wrong sign out of it, and repeat until `W` stops changing. The KKT
//! matrix keeps one sparsity pattern for every working set (rows outside `W`
//! get a zero row and a `−1` pivot, which forces their multiplier to zero),
//! so the fill-reducing ordering and the symbolic analysis
//! ([`crate::linalg::SimplicialLdlt`]) are computed once per structure and
//! each iteration costs one numeric factorisation and a few solves. The
//! working set is kept between solves: warm-started from the previous QP of
//! an SQP run (or seeded from multipliers), a QP whose active set did not
//! change costs a single factorisation.
//!
//! `H` need not be convex: the inertia of the factorisation (read from
//! `D`) tells whether `H` is positive definite on the null space of the
//! working rows; if not, `δ_w` grows on Ipopt's ladder (the step then
//! belongs to the regularised QP, reported as
//! [`ActiveSetQp::hessian_shift`]). `δ_c` and a static `ε` on the Hessian diagonal (default `1e-8` each) make the matrix
//! quasi-definite; iterative refinement against the unregularised system
//! removes its effect.
//!
//! The returned point is checked: primal feasibility, stationarity and the
//! signs of the multipliers must hold to the settings' tolerances, else the
//! status says why it is not [`ActiveSetStatus::Solved`].
//!
//! # Limitations
//! - The primal-dual active-set iteration is not guaranteed to terminate on
//!   every QP (it may cycle on degenerate ones); the iteration limit then
//!   ends the solve with [`ActiveSetStatus::IterationLimit`], and the SQP
//!   solver falls back to Clarabel.
//! - Infeasible QPs are not detected as such (they end at the iteration
//!   limit or in a numerical failure).
//! - Each change of the working set refactorises the whole KKT matrix (no
//!   low-rank updates).

mod active_set;
mod kkt;
mod settings;

pub use active_set::{ActiveSetQp, ActiveSetStatus, QpStructure, QpValues, RowState};
pub use settings::ActiveSetSettings;

use thiserror::Error;

/// Why an [`ActiveSetQp`] could not be set up.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum QpError {
    /// A settings field is out of range.
    #[error("invalid QP setting `{name}`: {reason}")]
    InvalidSetting {
        /// Field name.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The structure is inconsistent (sizes, indices, repeated entries).
    #[error("invalid QP structure: {0}")]
    InvalidStructure(String),
}
