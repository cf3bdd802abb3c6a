//! Real-time iterations (Diehl's RTI): a persistent solver that performs a
//! fixed number of SQP iterations per call from the stored primal-dual
//! point, for a problem that changes between calls.

use super::core::{evaluate, Core, StepOutcome};
use super::error::SqpError;
use super::settings::SqpSettings;
use crate::nlp::{EvalError, EvalRequest, Iterate, Nlp, NlpBounds};
use crate::solution::{KktErrors, Solution, SolveStatus};
use std::time::{Duration, Instant};

/// What one [`SqpRti::step`] call did.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct RtiReport {
    /// `Solved`: the stored point already met `tol` for the current problem
    /// (no step taken); `MaxIterations`: the configured iterations were done
    /// (the normal outcome); `LocallyInfeasible`, `NumericalFailure`,
    /// `InvalidProblem` (see [`SqpRti::last_error`]): the call stopped early
    /// and the stored point is the one before the failed iteration.
    pub status: SolveStatus,
    /// SQP iterations (steps) taken in this call.
    pub iterations: usize,
    /// KKT errors at the point where the last iteration started (user
    /// units; `overall` is the solver's scaled measure).
    pub kkt: KktErrors,
    /// Objective at that point.
    pub objective: f64,
    /// Max-norm of the last step taken (0 if none).
    pub step_norm: f64,
    /// QP solver iterations in this call (working sets factorised on the
    /// active-set path, interior-point iterations on Clarabel's).
    pub qp_iterations: u64,
    /// Wall time of the call.
    pub elapsed: Duration,
    /// Part of it spent in problem evaluations.
    pub evaluation: Duration,
    /// Part of it spent convexifying the Hessian and solving QPs.
    pub qp_solve: Duration,
    /// Diagonal shift `δ` of the last QP Hessian (0 if none).
    pub regularization: f64,
    /// Active-set convexification weight `ρ` of the last QP Hessian (0 if none).
    pub active_set_weight: f64,
}

/// A persistent SQP solver for real-time iterations.
///
/// Set-up (`new`) evaluates the problem once, fixes the scaling, lays out the
/// QP and sets up the QP solver and the Hessian factorisation. Each
/// [`step`](Self::step) re-reads the bounds (a new initial state enters as
/// `x_l = x_u` on the state variables), then runs
/// [`SqpSettings::rti_iterations`] full SQP iterations: evaluate at the
/// stored point, regularise the Hessian, solve the QP, take the full step
/// (or backtrack if [`SqpSettings::rti_line_search`]), update the multipliers.
/// The call itself allocates nothing as long as the problem's `eval` and
/// `bounds` do not and the pattern of finite/equal bounds is unchanged
/// (a changed pattern rebuilds the QP layout once).
///
/// The sparsity of the problem must not change after set-up; build a new
/// object for a new structure. Shifting a trajectory in time is the
/// transcription's job: pass the shifted guess to [`set_point`](Self::set_point).
pub struct SqpRti<N: Nlp> {
    nlp: N,
    core: Core,
}

impl<N: Nlp> SqpRti<N> {
    /// Sets up from the problem's initial point (projected into the bounds).
    ///
    /// # Errors
    /// Invalid settings or problem data, an evaluation failure at the start
    /// point, or a QP set-up failure.
    pub fn new(nlp: N, settings: SqpSettings) -> Result<Self, SqpError> {
        let mut start = Iterate::default();
        nlp.initial_point(&mut start);
        Self::with_start(nlp, &start, settings)
    }

    /// Sets up from a given primal-dual point (projected into the bounds).
    ///
    /// # Errors
    /// As [`SqpRti::new`].
    pub fn with_start(
        mut nlp: N,
        start: &Iterate,
        settings: SqpSettings,
    ) -> Result<Self, SqpError> {
        settings.validate()?;
        let dims = nlp.dims();
        let mut bounds = NlpBounds::default();
        nlp.bounds(&mut bounds);
        let mut core = Core::new(&dims, bounds, settings)?;
        core.start(&mut nlp, start, 0.0)?;
        core.evaluate_point(&mut nlp)?;
        core.warm_up_qps()?;
        core.stats = Default::default();
        Ok(Self { nlp, core })
    }

    /// Runs the configured number of SQP iterations from the stored point
    /// on the problem as it is now.
    pub fn step(&mut self) -> RtiReport {
        let clock = Instant::now();
        let qp_before = self.core.stats.qp_iterations;
        let eval_before = self.core.stats.evaluation;
        let linear_before = self.core.stats.linear_solve;
        let mut report = RtiReport {
            status: SolveStatus::MaxIterations,
            iterations: 0,
            kkt: self.core.kkt,
            objective: self.core.eval.objective,
            step_norm: 0.0,
            qp_iterations: 0,
            elapsed: Duration::ZERO,
            evaluation: Duration::ZERO,
            qp_solve: Duration::ZERO,
            regularization: 0.0,
            active_set_weight: 0.0,
        };
        if let Err(message) = self.core.refresh_bounds(&self.nlp) {
            self.core.last_error = Some(EvalError::User {
                term: "<bounds>".to_string(),
                message,
            });
            report.status = SolveStatus::InvalidProblem;
        } else {
            for _ in 0..self.core.settings.rti_iterations {
                if self.core.evaluate_point(&mut self.nlp).is_err() {
                    report.status = SolveStatus::InvalidProblem;
                    break;
                }
                report.kkt = self.core.unscaled_kkt();
                report.objective = self.core.eval.objective;
                if self.core.kkt.overall <= self.core.settings.tol {
                    report.status = SolveStatus::Solved;
                    break;
                }
                let line_search = self.core.settings.rti_line_search;
                match self.core.take_step(&mut self.nlp, line_search) {
                    StepOutcome::Stepped => {
                        report.iterations += 1;
                        report.step_norm = self.core.last_step_norm();
                    }
                    StepOutcome::Converged => {
                        report.status = SolveStatus::Solved;
                        report.kkt = self.core.unscaled_kkt();
                        break;
                    }
                    StepOutcome::LocallyInfeasible => {
                        report.status = SolveStatus::LocallyInfeasible;
                        break;
                    }
                    StepOutcome::NumericalFailure => {
                        report.status = SolveStatus::NumericalFailure;
                        break;
                    }
                    StepOutcome::EvaluationFailed => {
                        report.status = SolveStatus::InvalidProblem;
                        break;
                    }
                }
            }
        }
        report.qp_iterations = self.core.stats.qp_iterations - qp_before;
        report.elapsed = clock.elapsed();
        report.evaluation = self.core.stats.evaluation - eval_before;
        report.qp_solve = self.core.stats.linear_solve - linear_before;
        report.regularization = self.core.last_delta;
        report.active_set_weight = self.core.rho;
        report
    }

    /// The problem (read-only).
    pub fn problem(&self) -> &N {
        &self.nlp
    }

    /// The problem, to change its parameters or bounds between calls
    /// (not its sparsity).
    pub fn problem_mut(&mut self) -> &mut N {
        &mut self.nlp
    }

    /// Gives the problem back.
    pub fn into_problem(self) -> N {
        self.nlp
    }

    /// The settings in use.
    pub fn settings(&self) -> &SqpSettings {
        &self.core.settings
    }

    /// The stored primal point.
    pub fn x(&self) -> &[f64] {
        &self.core.x
    }

    /// Writes the stored multipliers in user units (`λ` of `σ f + λᵀ g`,
    /// bound multipliers `≥ 0`) without allocating.
    ///
    /// # Errors
    /// [`SqpError::InvalidProblem`] if a buffer has the wrong length.
    pub fn multipliers_into(
        &self,
        lambda: &mut [f64],
        z_lower: &mut [f64],
        z_upper: &mut [f64],
    ) -> Result<(), SqpError> {
        let (n, m) = (self.core.n, self.core.m);
        if lambda.len() != m || z_lower.len() != n || z_upper.len() != n {
            return Err(SqpError::InvalidProblem(format!(
                "multiplier buffers must have lengths {m}, {n}, {n}"
            )));
        }
        self.core.user_multipliers(lambda, z_lower, z_upper);
        Ok(())
    }

    /// Replaces the stored primal-dual point (e.g. a guess shifted in time
    /// by the transcription). Multipliers absent from `start` become zero.
    ///
    /// # Errors
    /// Wrong lengths or non-finite values.
    pub fn set_point(&mut self, start: &Iterate) -> Result<(), SqpError> {
        if start.x.len() != self.core.n {
            return Err(SqpError::Evaluation(EvalError::WrongLength {
                expected: self.core.n,
                got: start.x.len(),
            }));
        }
        if start.x.iter().any(|v| !v.is_finite()) {
            return Err(SqpError::InvalidProblem("start point is not finite".into()));
        }
        self.core.set_multipliers(start)?;
        self.core.x.copy_from_slice(&start.x);
        Ok(())
    }

    /// The evaluation or bounds error behind the last `InvalidProblem`.
    pub fn last_error(&self) -> Option<&EvalError> {
        self.core.last_error.as_ref()
    }

    /// Iterations taken since set-up.
    pub fn total_iterations(&self) -> usize {
        self.core.stats.iterations
    }

    /// The stored point as a [`Solution`] (allocates; evaluates the problem
    /// at the point). Its status is `Solved` if the KKT error meets `tol`,
    /// else `MaxIterations`, or `InvalidProblem` if the evaluation fails.
    pub fn solution(&mut self) -> Solution {
        let clock = Instant::now();
        let status = match self.core.evaluate_point(&mut self.nlp) {
            Ok(()) if self.core.kkt.overall <= self.core.settings.tol => SolveStatus::Solved,
            Ok(()) => SolveStatus::MaxIterations,
            Err(_) => SolveStatus::InvalidProblem,
        };
        self.core.solution(status, clock.elapsed())
    }

    /// Objective and constraint values at the stored point (allocates).
    ///
    /// # Errors
    /// The evaluation error.
    pub fn values(&mut self) -> Result<(f64, Vec<f64>), EvalError> {
        let mut out = self.core.eval.clone();
        let mut clock = Duration::ZERO;
        evaluate(
            &mut self.nlp,
            &self.core.x,
            &EvalRequest::values(),
            &mut out,
            &mut clock,
        )?;
        Ok((out.objective, out.constraints))
    }
}
