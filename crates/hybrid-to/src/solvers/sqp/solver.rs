//! The SQP driver: iterate to a KKT point, a limit or a failure.

use super::core::{Core, StepOutcome};
use super::error::SqpError;
use super::settings::SqpSettings;
use crate::nlp::{EvalError, Iterate, Nlp, NlpBounds};
use crate::solution::{KktErrors, Solution, SolveStatus, Timings};
use std::time::Instant;

/// Line-search SQP solver (see the [module docs](super)).
///
/// # Example
/// ```
/// use hybrid_to::solvers::sqp::{SqpSettings, SqpSolver};
/// # use hybrid_to::{EvalError, EvalOutput, EvalRequest, Iterate, Nlp, NlpBounds, NlpDims, SparsityPattern};
/// // min (x - 2)²  s.t.  x ≤ 1
/// struct Tiny;
/// impl Nlp for Tiny {
///     fn dims(&self) -> NlpDims {
///         NlpDims {
///             n: 1,
///             m: 1,
///             jacobian: SparsityPattern { nrows: 1, ncols: 1, rows: vec![0], cols: vec![0] },
///             hessian: SparsityPattern { nrows: 1, ncols: 1, rows: vec![0], cols: vec![0] },
///         }
///     }
///     fn bounds(&self, out: &mut NlpBounds) {
///         *out = NlpBounds::unbounded(1, 1);
///         out.g_upper[0] = 1.0;
///     }
///     fn initial_point(&self, out: &mut Iterate) { *out = Iterate::primal(vec![0.0]); }
///     fn eval(&mut self, x: &[f64], r: &EvalRequest<'_>, out: &mut EvalOutput) -> Result<(), EvalError> {
///         out.objective = (x[0] - 2.0).powi(2);
///         out.gradient[0] = 2.0 * (x[0] - 2.0);
///         out.constraints[0] = x[0];
///         out.jacobian[0] = 1.0;
///         if let Some(h) = r.hessian { out.hessian[0] = 2.0 * h.objective_factor; }
///         Ok(())
///     }
/// }
/// let solution = SqpSolver::new(SqpSettings::default()).unwrap().solve(&mut Tiny);
/// assert!(solution.status.is_solved());
/// approx::assert_relative_eq!(solution.x[0], 1.0, epsilon = 1e-8);
/// approx::assert_relative_eq!(solution.lambda[0], 2.0, epsilon = 1e-6);
/// ```
#[derive(Debug, Clone)]
pub struct SqpSolver {
    settings: SqpSettings,
}

impl SqpSolver {
    /// A solver with validated settings.
    ///
    /// # Errors
    /// [`SqpError::InvalidSetting`] for an out-of-range field.
    pub fn new(settings: SqpSettings) -> Result<Self, SqpError> {
        settings.validate()?;
        Ok(Self { settings })
    }

    /// The settings in use.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// Solves from the problem's initial point (pushed into the bounds by
    /// `bound_push`); multipliers given there warm-start the duals.
    pub fn solve<N: Nlp + ?Sized>(&self, nlp: &mut N) -> Solution {
        let mut start = Iterate::default();
        nlp.initial_point(&mut start);
        self.run(nlp, &start, self.settings.bound_push)
    }

    /// Solves from a given primal-dual point (warm start): the point is only
    /// projected into the bounds, not pushed.
    pub fn solve_from<N: Nlp + ?Sized>(&self, nlp: &mut N, start: &Iterate) -> Solution {
        self.run(nlp, start, 0.0)
    }

    fn run<N: Nlp + ?Sized>(&self, nlp: &mut N, start: &Iterate, push: f64) -> Solution {
        let clock = Instant::now();
        let dims = nlp.dims();
        let mut bounds = NlpBounds::default();
        nlp.bounds(&mut bounds);
        let mut core = match Core::new(&dims, bounds, self.settings.clone()) {
            Ok(core) => core,
            Err(e) => return invalid(dims.n, dims.m, e, clock, &start.x),
        };
        if let Err(e) = core.start(nlp, start, push) {
            core.last_error = Some(e);
            return core.solution(SolveStatus::InvalidProblem, clock.elapsed());
        }
        let status = drive(&mut core, nlp, clock);
        tracing::debug!(
            ?status,
            iterations = core.stats.iterations,
            qp_iterations = core.stats.qp_iterations,
            elastic = core.stats.elastic_steps,
            soc = core.stats.soc_steps,
            "SQP finished"
        );
        core.solution(status, clock.elapsed())
    }
}

/// The main loop: evaluate, test, step.
fn drive<N: Nlp + ?Sized>(core: &mut Core, nlp: &mut N, clock: Instant) -> SolveStatus {
    loop {
        if core.evaluate_point(nlp).is_err() {
            return SolveStatus::InvalidProblem;
        }
        let s = &core.settings;
        tracing::trace!(
            iteration = core.stats.iterations,
            objective = core.eval.objective,
            primal = core.kkt.primal_infeasibility,
            dual = core.kkt.dual_infeasibility,
            compl = core.kkt.complementarity,
            penalty = core.penalty,
            delta = core.last_delta,
            "SQP iteration"
        );
        if core.kkt.overall <= s.tol {
            return SolveStatus::Solved;
        }
        if core.acceptable_count >= s.acceptable_iter {
            return SolveStatus::SolvedToAcceptableLevel;
        }
        if core.stats.iterations >= s.max_iter {
            return SolveStatus::MaxIterations;
        }
        if s.time_limit.is_some_and(|limit| clock.elapsed() >= limit) {
            return SolveStatus::TimeLimit;
        }
        let acceptable_now = core.kkt.overall <= s.acceptable_tol;
        match core.take_step(nlp, true) {
            StepOutcome::Stepped => {}
            StepOutcome::Converged => return SolveStatus::Solved,
            StepOutcome::LocallyInfeasible => return SolveStatus::LocallyInfeasible,
            StepOutcome::NumericalFailure if acceptable_now => {
                return SolveStatus::SolvedToAcceptableLevel
            }
            StepOutcome::NumericalFailure => return SolveStatus::NumericalFailure,
            StepOutcome::EvaluationFailed => return SolveStatus::InvalidProblem,
        }
    }
}

/// A solution for a problem rejected before any evaluation.
fn invalid(n: usize, m: usize, error: SqpError, clock: Instant, start: &[f64]) -> Solution {
    tracing::debug!(%error, "SQP: invalid problem");
    Solution {
        status: SolveStatus::InvalidProblem,
        x: if start.len() == n {
            start.to_vec()
        } else {
            vec![f64::NAN; n]
        },
        lambda: vec![0.0; m],
        z_lower: vec![0.0; n],
        z_upper: vec![0.0; n],
        constraints: vec![f64::NAN; m],
        objective: f64::NAN,
        iterations: 0,
        kkt: KktErrors::default(),
        timings: Timings {
            total: clock.elapsed(),
            ..Timings::default()
        },
        error: Some(match error {
            SqpError::Evaluation(e) => e,
            other => EvalError::User {
                term: "<problem data>".to_string(),
                message: other.to_string(),
            },
        }),
    }
}
