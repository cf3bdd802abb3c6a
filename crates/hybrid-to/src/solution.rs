//! What every solver returns: a status and a primal-dual point with statistics.

use crate::nlp::EvalError;
use std::time::Duration;

/// How a solve ended. Solver outcomes are statuses, not errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum SolveStatus {
    /// Converged to the requested tolerance.
    Solved,
    /// Converged to the acceptable tolerance only.
    SolvedToAcceptableLevel,
    /// Converged to a stationary point of the infeasibility.
    LocallyInfeasible,
    /// Stopped at the iteration limit.
    MaxIterations,
    /// Stopped at the wall-time limit.
    TimeLimit,
    /// The linear algebra or line search failed irrecoverably.
    NumericalFailure,
    /// The problem data or an evaluation was invalid (see [`Solution::error`]).
    InvalidProblem,
}

impl SolveStatus {
    /// Solved to the requested or the acceptable tolerance.
    pub fn is_success(self) -> bool {
        matches!(self, Self::Solved | Self::SolvedToAcceptableLevel)
    }

    /// Converged to the requested tolerance.
    pub fn is_solved(self) -> bool {
        self == Self::Solved
    }
}

/// Final optimality measures (unscaled, max-norms).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct KktErrors {
    /// Max violation of constraints and bounds.
    pub primal_infeasibility: f64,
    /// Max norm of the Lagrangian gradient.
    pub dual_infeasibility: f64,
    /// Max complementarity violation.
    pub complementarity: f64,
    /// The solver's scaled overall error used for termination.
    pub overall: f64,
}

/// Where the time went.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Timings {
    /// Wall time of the whole solve.
    pub total: Duration,
    /// Time spent in problem evaluations.
    pub evaluation: Duration,
    /// Time spent factorising and solving linear systems (or QPs).
    pub linear_solve: Duration,
}

/// The result of a solve: always returned, whatever the status.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Solution {
    /// How the solve ended.
    pub status: SolveStatus,
    /// Primal point (`n`).
    pub x: Vec<f64>,
    /// Constraint multipliers (`m`), Lagrangian `σ f + λᵀ g`.
    pub lambda: Vec<f64>,
    /// Lower-bound multipliers (`n`, ≥ 0).
    pub z_lower: Vec<f64>,
    /// Upper-bound multipliers (`n`, ≥ 0).
    pub z_upper: Vec<f64>,
    /// Constraint values at `x` (`m`).
    pub constraints: Vec<f64>,
    /// Objective value at `x`.
    pub objective: f64,
    /// Iterations taken.
    pub iterations: usize,
    /// Final optimality measures.
    pub kkt: KktErrors,
    /// Timing breakdown.
    pub timings: Timings,
    /// The evaluation error that ended the solve, if any.
    #[serde(skip)]
    pub error: Option<EvalError>,
}
