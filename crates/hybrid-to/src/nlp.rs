//! The NLP contract between problems and solvers.
//!
//! Conventions (as in Ipopt):
//! - the Lagrangian is `L(x, λ) = σ f(x) + λᵀ g(x)`, with `σ` the objective factor;
//! - the Jacobian of `g` is `m × n`, given as values in the order of
//!   [`NlpDims::jacobian`]'s triplets;
//! - the Hessian of the Lagrangian is `n × n` symmetric, given as its **lower
//!   triangle** (`row ≥ col`) in the order of [`NlpDims::hessian`]'s triplets;
//! - infinite bounds are `f64::INFINITY` / `f64::NEG_INFINITY`.
//!
//! A solver calls [`Nlp::dims`], [`Nlp::bounds`] and [`Nlp::initial_point`]
//! once per solve and [`Nlp::eval`] once per trial point with everything it
//! needs at that point (this replaces Ipopt's `new_x` flag).

use thiserror::Error;

/// A sparsity pattern in coordinate (triplet) form: entry `k` sits at
/// `(rows[k], cols[k])`. Entries are unique; order is the order of values.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct SparsityPattern {
    /// Number of rows of the matrix.
    pub nrows: usize,
    /// Number of columns of the matrix.
    pub ncols: usize,
    /// Row index of each structural non-zero.
    pub rows: Vec<usize>,
    /// Column index of each structural non-zero.
    pub cols: Vec<usize>,
}

impl SparsityPattern {
    /// An empty pattern of the given shape.
    pub fn empty(nrows: usize, ncols: usize) -> Self {
        Self {
            nrows,
            ncols,
            rows: Vec::new(),
            cols: Vec::new(),
        }
    }

    /// Number of structural non-zeros.
    pub fn nnz(&self) -> usize {
        self.rows.len()
    }
}

/// Sizes and derivative structure of a problem, computed once.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct NlpDims {
    /// Number of variables.
    pub n: usize,
    /// Number of constraints.
    pub m: usize,
    /// Structure of the constraint Jacobian (`m × n`).
    pub jacobian: SparsityPattern,
    /// Structure of the lower triangle of the Lagrangian Hessian (`n × n`).
    pub hessian: SparsityPattern,
}

/// Variable and constraint bounds.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NlpBounds {
    /// Lower variable bounds (`n`), `-∞` allowed.
    pub x_lower: Vec<f64>,
    /// Upper variable bounds (`n`), `+∞` allowed.
    pub x_upper: Vec<f64>,
    /// Lower constraint bounds (`m`), `-∞` allowed.
    pub g_lower: Vec<f64>,
    /// Upper constraint bounds (`m`), `+∞` allowed.
    pub g_upper: Vec<f64>,
}

impl NlpBounds {
    /// Bounds of the right sizes, all infinite.
    pub fn unbounded(n: usize, m: usize) -> Self {
        Self {
            x_lower: vec![f64::NEG_INFINITY; n],
            x_upper: vec![f64::INFINITY; n],
            g_lower: vec![f64::NEG_INFINITY; m],
            g_upper: vec![f64::INFINITY; m],
        }
    }
}

/// A primal(-dual) point: the start of a solve, or a warm start.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Iterate {
    /// Primal variables (`n`).
    pub x: Vec<f64>,
    /// Constraint multipliers (`m`), if known.
    pub lambda: Option<Vec<f64>>,
    /// Multipliers of the lower variable bounds (`n`, ≥ 0), if known.
    pub z_lower: Option<Vec<f64>>,
    /// Multipliers of the upper variable bounds (`n`, ≥ 0), if known.
    pub z_upper: Option<Vec<f64>>,
}

impl Iterate {
    /// A primal-only point.
    pub fn primal(x: Vec<f64>) -> Self {
        Self {
            x,
            ..Self::default()
        }
    }
}

/// What the Hessian of the Lagrangian is wanted with.
#[derive(Debug, Clone, Copy)]
pub struct HessianRequest<'a> {
    /// Objective factor `σ`.
    pub objective_factor: f64,
    /// Constraint multipliers `λ` (`m`).
    pub lambda: &'a [f64],
}

/// Which quantities [`Nlp::eval`] must compute at a point.
#[derive(Debug, Clone, Copy, Default)]
pub struct EvalRequest<'a> {
    /// Objective value `f(x)`.
    pub objective: bool,
    /// Objective gradient `∇f(x)`.
    pub gradient: bool,
    /// Constraint values `g(x)`.
    pub constraints: bool,
    /// Constraint Jacobian values.
    pub jacobian: bool,
    /// Lagrangian Hessian values (lower triangle), if wanted.
    pub hessian: Option<HessianRequest<'a>>,
}

impl EvalRequest<'_> {
    /// Values only: objective and constraints.
    pub fn values() -> Self {
        Self {
            objective: true,
            constraints: true,
            ..Self::default()
        }
    }

    /// Values and first derivatives.
    pub fn first_order() -> Self {
        Self {
            objective: true,
            gradient: true,
            constraints: true,
            jacobian: true,
            hessian: None,
        }
    }
}

/// Buffers that [`Nlp::eval`] fills; allocated once per problem and reused.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EvalOutput {
    /// Objective value.
    pub objective: f64,
    /// Objective gradient (`n`).
    pub gradient: Vec<f64>,
    /// Constraint values (`m`).
    pub constraints: Vec<f64>,
    /// Jacobian values, in the order of [`NlpDims::jacobian`].
    pub jacobian: Vec<f64>,
    /// Hessian values (lower triangle), in the order of [`NlpDims::hessian`].
    pub hessian: Vec<f64>,
}

impl EvalOutput {
    /// Buffers sized for `dims`, zero-filled.
    pub fn new(dims: &NlpDims) -> Self {
        Self {
            objective: 0.0,
            gradient: vec![0.0; dims.n],
            constraints: vec![0.0; dims.m],
            jacobian: vec![0.0; dims.jacobian.nnz()],
            hessian: vec![0.0; dims.hessian.nnz()],
        }
    }
}

/// Index of the first non-finite value, if any. The common all-finite case
/// is one branch-free pass (`v · 0` is `0` for finite `v`, NaN otherwise,
/// and the four lane sums vectorise); only a failure pays for the search.
pub(crate) fn first_non_finite(values: &[f64]) -> Option<usize> {
    let mut lanes = [0.0f64; 4];
    let chunks = values.chunks_exact(4);
    let mut tail = 0.0;
    for v in chunks.remainder() {
        tail += v * 0.0;
    }
    for c in chunks {
        for (l, v) in lanes.iter_mut().zip(c) {
            *l += v * 0.0;
        }
    }
    if lanes.iter().sum::<f64>() + tail == 0.0 {
        return None;
    }
    values.iter().position(|v| !v.is_finite())
}

/// A failed evaluation: which term, what went wrong.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EvalError {
    /// A term produced NaN or ±∞.
    #[error("term `{term}` produced a non-finite {quantity} at x = {x:?}")]
    NonFinite {
        /// Name of the offending term.
        term: String,
        /// Which quantity: "value", "gradient", "jacobian", "hessian".
        quantity: String,
        /// The point it was evaluated at.
        x: Vec<f64>,
    },
    /// The point has the wrong length.
    #[error("point has length {got}, the problem has {expected} variables")]
    WrongLength {
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A user-defined evaluation failed for its own reason.
    #[error("term `{term}` failed: {message}")]
    User {
        /// Name of the offending term.
        term: String,
        /// The user's explanation.
        message: String,
    },
}

/// A structure identifier no other call in this process returns (for
/// [`Nlp::structure_id`]).
pub fn new_structure_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// A nonlinear program as the solvers see it.
pub trait Nlp {
    /// Sizes and sparsity; called once per solve (unless
    /// [`Nlp::structure_id`] lets the solver reuse its copy).
    fn dims(&self) -> NlpDims;

    /// An identifier of the structure [`Nlp::dims`] returns, for problems
    /// whose sizes and sparsity never change: equal `Some` values promise
    /// equal `dims()`, so a solver that kept the structure of that
    /// identifier may skip `dims()` and the pattern comparison. Take one
    /// from [`new_structure_id`] when the structure is fixed (at build
    /// time) and never return it for another structure. Default `None`:
    /// `dims()` is called and compared on every solve.
    fn structure_id(&self) -> Option<u64> {
        None
    }

    /// True promises that the objective is constant (`∇f ≡ 0` at every
    /// `x`, e.g. an initial value problem posed as a feasibility problem).
    /// A solver may then skip derivative evaluations that would only serve
    /// the multipliers `y` (which are zero). Default `false`: nothing is
    /// assumed.
    fn objective_is_constant(&self) -> bool {
        false
    }

    /// True promises that [`Nlp::eval`] returns an error whenever a
    /// requested output is not finite, so that a solver need not scan the
    /// outputs again. Default `false`: the solvers check.
    fn outputs_checked_finite(&self) -> bool {
        false
    }

    /// Fills the bounds; `out`'s vectors are resized by the callee.
    fn bounds(&self, out: &mut NlpBounds);

    /// Fills the starting point (and optional multipliers).
    fn initial_point(&self, out: &mut Iterate);

    /// Evaluates what `request` asks for at `x` into `out`.
    ///
    /// # Errors
    /// An [`EvalError`] naming the term when a value is not finite or a user
    /// function fails; `out` is then unspecified.
    fn eval(
        &mut self,
        x: &[f64],
        request: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError>;
}

#[cfg(test)]
mod tests {
    use super::first_non_finite;

    #[test]
    fn first_non_finite_finds_the_first_bad_value_at_any_position() {
        for len in 0..11 {
            let mut v: Vec<f64> = (0..len).map(|i| -1e300 * i as f64).collect();
            assert_eq!(first_non_finite(&v), None, "all finite, length {len}");
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for at in 0..len {
                    let keep = v[at];
                    v[at] = bad;
                    if at + 1 < len {
                        v[len - 1] = f64::NAN;
                    }
                    assert_eq!(first_non_finite(&v), Some(at), "{bad} at {at} of {len}");
                    v[at] = keep;
                    if at + 1 < len {
                        v[len - 1] = -1e300 * (len - 1) as f64;
                    }
                }
            }
        }
    }
}
