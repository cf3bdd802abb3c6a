//! Sparse symmetric linear algebra for the KKT systems of the solvers.
//!
//! The interior-point method factorises, at every iterate, the symmetric
//! indefinite matrix
//!
//! ```text
//! K = [ W + Σ + δ_w I     Aᵀ   ]
//!     [       A        −δ_c I  ]
//! ```
//!
//! and needs its inertia (how many positive, negative and zero eigenvalues)
//! to decide whether the step is a descent direction. [`SymmetricFactor`] is
//! the backend seam: symbolic analysis once per sparsity pattern, a numeric
//! factorisation per iterate that reports the [`Inertia`], and an in-place
//! solve.
//!
//! The shipped backend, [`SimplicialLdlt`], is a simplicial up-looking
//! `L D Lᵀ` with 1×1 pivots (the QDLDL algorithm) on a fill-reducing order
//! (faer's approximate minimum degree, AMD). Why this design:
//! - Sylvester's law of inertia makes the signs of `D` the exact inertia of
//!   `K` whenever the factorisation exists, so the inertia correction of the
//!   IPM reads it directly from `D`, as Ipopt does with MA27/MUMPS;
//! - the IPM adds a static regularisation (`+ε` on the primal, `−ε` on the
//!   dual diagonal, `ε = 1e-9`) and removes its effect by iterative
//!   refinement; the regularised matrix is quasi-definite whenever the
//!   Hessian block is positive definite, so *any* symmetric order admits
//!   1×1 pivots and plain AMD can be used on the whole matrix;
//! - the symbolic work (ordering, elimination tree, column counts, the map
//!   from input entries to factor slots) is done once, and re-factorisations
//!   allocate nothing.
//!
//! A block-respecting order ([`ordering::block_respecting_order`], every
//! dual node after its primal neighbours) is available for matrices without
//! that regularisation; it is safe without it but fills far more (on the
//! reference MMTO's 783×783 KKT matrix it made the factorisation dense
//! enough to take 95 % of the solve time).
//!
//! Limitation: without dynamic (Bunch-Kaufman) pivoting a zero pivot stops
//! the factorisation; it is reported as a singular matrix (`zero > 0`), and
//! the caller regularises or re-analyses with the offending primal node
//! moved after its dual neighbours ([`SimplicialLdlt::defer`]).
//!
//! The second backend, [`SupernodalLdlt`], needs no static regularisation
//! for an exact inertia: a supernodal left-looking `L D Lᵀ` whose `D` has
//! 1×1 and 2×2 blocks, with Bunch–Kaufman pivoting inside each supernode
//! (dense panel kernels). A node with a (numerically) zero diagonal — a
//! constraint row, or a variable that enters only linearly — that AMD would
//! eliminate before all its neighbours is moved next to its first
//! neighbour (no fill changes) and kept in its supernode, so the stable
//! 2×2 pivot `[0 a; a d]` (one eigenvalue of each sign) is available; a
//! zero pivot without a partner in its supernode gives that node a partner
//! (a pair in the compressed graph AMD orders) and orders again. The order
//! is chosen at the first factorisation (it needs the values to see which
//! diagonals are zero) and reused. Limitation: pivots are searched only
//! inside supernodes, so a non-singular matrix can still stop at a zero
//! pivot (reported, the inertia is never wrong); on the very sparse KKT
//! matrices here (supernodes of 1–7 columns) it executes about 1.3–2.2×
//! the instructions of the simplicial factor.

// Index loops over several parallel arrays are the clearest form of
// the numerical kernels here.
#![allow(clippy::needless_range_loop)]

pub mod ldlt;
pub mod ordering;
mod pairing;
mod panel;
pub mod supernodal;
mod symbolic;
pub mod symmetric;
#[cfg(test)]
mod test_support;

pub use ldlt::SimplicialLdlt;

/// `max(m, |v|)` for a running maximum `m` that started at `+0`: the same
/// value as `m.max(v.abs())` (a NaN `v` is skipped by both), in one
/// comparison instead of `f64::max`'s NaN handling, which dominated the
/// norm loops of the solvers.
#[inline(always)]
pub(crate) fn max_abs(m: f64, v: f64) -> f64 {
    let a = v.abs();
    if a > m {
        a
    } else {
        m
    }
}
pub use supernodal::{SupernodalLdlt, SupernodalSettings};
pub use symmetric::SymmetricPattern;

use thiserror::Error;

/// Numbers of positive, negative and zero pivots of `D` in `K = L D Lᵀ`,
/// equal to the numbers of eigenvalues of `K` of each sign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Inertia {
    /// Positive eigenvalues.
    pub positive: usize,
    /// Negative eigenvalues.
    pub negative: usize,
    /// Zero (numerically singular) eigenvalues; when non-zero the
    /// factorisation stopped at the first zero pivot and cannot be used.
    pub zero: usize,
}

impl Inertia {
    /// True when the factor is usable and has exactly `positive` and
    /// `negative` eigenvalues of each sign.
    pub fn is(&self, positive: usize, negative: usize) -> bool {
        self.zero == 0 && self.positive == positive && self.negative == negative
    }
}

/// Failures of the sparse linear algebra.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LinSolveError {
    /// The sparsity pattern is malformed (index out of range, not square).
    #[error("invalid sparsity pattern: {0}")]
    InvalidPattern(String),
    /// A value array or right-hand side has the wrong length.
    #[error("expected {expected} values, got {got}")]
    WrongLength {
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A matrix value is NaN or infinite.
    #[error("non-finite matrix value at entry {0}")]
    NonFinite(usize),
    /// `factor` was called before `analyse`, or `solve_in_place` before a
    /// successful non-singular `factor`.
    #[error("the factorisation is not available: {0}")]
    NotFactored(&'static str),
    /// The fill-reducing ordering failed.
    #[error("ordering failed: {0}")]
    Ordering(String),
    /// A backend setting is out of range (the field is named).
    #[error("invalid linear-solver setting: {0}")]
    InvalidSettings(&'static str),
}

/// A sparse symmetric (indefinite) factorisation backend.
///
/// Lifecycle: [`analyse`](Self::analyse) once per pattern, then
/// [`factor`](Self::factor) per set of values, then any number of
/// [`solve_in_place`](Self::solve_in_place).
pub trait SymmetricFactor {
    /// Symbolic analysis of a symmetric pattern (ordering, elimination tree,
    /// storage). Values later passed to `factor` follow the pattern's
    /// entry order.
    ///
    /// # Errors
    /// [`LinSolveError::InvalidPattern`] or [`LinSolveError::Ordering`].
    fn analyse(&mut self, pattern: &SymmetricPattern) -> Result<(), LinSolveError>;

    /// Numeric factorisation; returns the inertia read from `D`.
    ///
    /// # Errors
    /// Wrong length, non-finite values, or no prior analysis.
    fn factor(&mut self, values: &[f64]) -> Result<Inertia, LinSolveError>;

    /// Solves `K x = b` in place (`rhs` holds `b` on entry, `x` on exit).
    ///
    /// # Errors
    /// Wrong length, or no usable factorisation.
    fn solve_in_place(&self, rhs: &mut [f64]) -> Result<(), LinSolveError>;
}
