//! Options of the SQP solver and of its real-time-iteration mode.

use super::error::SqpError;
use std::time::Duration;

/// How the Hessian of the Lagrangian in the QP sub-problem is formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum HessianMode {
    /// The problem's exact Hessian, shifted by `δ I` until positive definite
    /// (checked by an `LDLᵀ` factorisation; `δ` follows Ipopt's update rule).
    #[default]
    Exact,
    /// A dense damped-BFGS approximation (Powell's damping keeps it positive
    /// definite); the problem's Hessian is never requested. Cost `O(n²)` per
    /// iteration: meant for small problems or costly Hessians.
    DampedBfgs,
}

/// Which solver takes the QP sub-problems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum QpSolverKind {
    /// The crate's primal-dual active-set solver on the sparse KKT matrix
    /// ([`crate::solvers::qp::ActiveSetQp`]), warm-started from the previous
    /// QP's working set; the Hessian is not convexified beforehand (the KKT
    /// inertia decides on a shift). When it fails (iteration limit, an
    /// inconsistent linearisation, numerical trouble) the iteration falls
    /// back to the Clarabel path. Only with [`HessianMode::Exact`].
    #[default]
    ActiveSet,
    /// Clarabel on the convexified QP for every sub-problem.
    Clarabel,
}

/// Options of [`super::SqpSolver`] and [`super::SqpRti`].
///
/// Tolerances apply to the internally scaled problem (gradient-based scaling
/// as in Ipopt, see `max_gradient`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct SqpSettings {
    /// Termination tolerance on the scaled KKT error (max of primal, dual and
    /// complementarity measures). Default `1e-8`.
    pub tol: f64,
    /// Acceptable KKT error; reached for `acceptable_iter` consecutive
    /// iterations it ends the solve as `SolvedToAcceptableLevel`. Default `1e-6`.
    pub acceptable_tol: f64,
    /// Consecutive acceptable iterations needed. Default `15`.
    pub acceptable_iter: usize,
    /// Maximum number of SQP iterations (QP solves with a step). Default `200`.
    pub max_iter: usize,
    /// Wall-time limit of a solve. Default `None` (unlimited).
    pub time_limit: Option<Duration>,
    /// Hessian of the QP sub-problem. Default [`HessianMode::Exact`].
    pub hessian: HessianMode,
    /// Gradient-based scaling: objective and each constraint are scaled so
    /// that their gradient max-norm at the start point is at most this.
    /// Default `100` (Ipopt's `nlp_scaling_max_gradient`).
    pub max_gradient: f64,
    /// Relative push of a cold start point into the bounds (Ipopt's
    /// `bound_push`/`bound_frac`); `0` only projects. Default `1e-2`.
    pub bound_push: f64,
    /// First regularisation `δ` tried when the Hessian is not positive
    /// definite. Default `1e-4`.
    pub regularization_initial: f64,
    /// Smallest regularisation kept between iterations. Default `1e-20`.
    pub regularization_min: f64,
    /// Largest regularisation before giving up (`NumericalFailure`). Default `1e40`.
    pub regularization_max: f64,
    /// Armijo constant of the line search on the l1 merit function. Default `1e-4`.
    pub armijo: f64,
    /// Backtracking factor of the step length. Default `0.5`.
    pub backtrack: f64,
    /// Smallest step length before the line search fails. Default `1e-10`.
    pub min_step: f64,
    /// Try a second-order correction when the full step is rejected. Default `true`.
    pub second_order_correction: bool,
    /// Penalty of the l1 merit function is kept at least
    /// `penalty_margin · ‖λ‖∞ + 1e-6` (scaled multipliers). Default `1.1`.
    pub penalty_margin: f64,
    /// Penalty on the elastic slacks when a QP's linearised constraints are
    /// inconsistent (scaled units). Default `1e4`.
    pub elastic_penalty: f64,
    /// Tolerance of the QP sub-problem solver (Clarabel's gap and feasibility
    /// tolerances). Default `1e-10`.
    pub qp_tol: f64,
    /// Iteration limit of one QP solve. Default `200`.
    pub qp_max_iter: u32,
    /// Solver of the QP sub-problems. Default [`QpSolverKind::ActiveSet`].
    pub qp_solver: QpSolverKind,
    /// Keep Clarabel's solver (its equilibration, KKT structure and symbolic
    /// factorisation) across QPs and only overwrite the data; `false` sets
    /// Clarabel up afresh for every QP (slower; for measurements). Default `true`.
    pub qp_reuse: bool,
    /// Real-time iterations: full SQP iterations per [`super::SqpRti::step`]
    /// call. Default `1`.
    pub rti_iterations: usize,
    /// Real-time iterations: backtrack on the merit function instead of
    /// taking the full step (Diehl's RTI takes the full step). Default `false`.
    pub rti_line_search: bool,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            tol: 1e-8,
            acceptable_tol: 1e-6,
            acceptable_iter: 15,
            max_iter: 200,
            time_limit: None,
            hessian: HessianMode::Exact,
            max_gradient: 100.0,
            bound_push: 1e-2,
            regularization_initial: 1e-4,
            regularization_min: 1e-20,
            regularization_max: 1e40,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step: 1e-10,
            second_order_correction: true,
            penalty_margin: 1.1,
            elastic_penalty: 1e4,
            qp_tol: 1e-10,
            qp_max_iter: 200,
            qp_solver: QpSolverKind::ActiveSet,
            qp_reuse: true,
            rti_iterations: 1,
            rti_line_search: false,
        }
    }
}

impl SqpSettings {
    /// Checks every field's range.
    ///
    /// # Errors
    /// [`SqpError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), SqpError> {
        let positive = [
            ("tol", self.tol),
            ("acceptable_tol", self.acceptable_tol),
            ("max_gradient", self.max_gradient),
            ("regularization_initial", self.regularization_initial),
            ("regularization_min", self.regularization_min),
            ("regularization_max", self.regularization_max),
            ("armijo", self.armijo),
            ("backtrack", self.backtrack),
            ("min_step", self.min_step),
            ("elastic_penalty", self.elastic_penalty),
            ("qp_tol", self.qp_tol),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(SqpError::InvalidSetting {
                    name,
                    reason: format!("must be finite and > 0, got {value}"),
                });
            }
        }
        let open_unit = [
            ("armijo", self.armijo),
            ("backtrack", self.backtrack),
            ("min_step", self.min_step),
        ];
        for (name, value) in open_unit {
            if value >= 1.0 {
                return Err(SqpError::InvalidSetting {
                    name,
                    reason: format!("must be < 1, got {value}"),
                });
            }
        }
        if !(self.bound_push.is_finite() && (0.0..0.5).contains(&self.bound_push)) {
            return Err(SqpError::InvalidSetting {
                name: "bound_push",
                reason: format!("must be in [0, 0.5), got {}", self.bound_push),
            });
        }
        if !(self.penalty_margin.is_finite() && self.penalty_margin >= 1.0) {
            return Err(SqpError::InvalidSetting {
                name: "penalty_margin",
                reason: format!("must be finite and >= 1, got {}", self.penalty_margin),
            });
        }
        if self.regularization_min > self.regularization_initial
            || self.regularization_initial > self.regularization_max
        {
            return Err(SqpError::InvalidSetting {
                name: "regularization_initial",
                reason: "need regularization_min <= regularization_initial <= regularization_max"
                    .to_string(),
            });
        }
        let counts = [
            ("max_iter", self.max_iter),
            ("acceptable_iter", self.acceptable_iter),
            ("rti_iterations", self.rti_iterations),
            ("qp_max_iter", self.qp_max_iter as usize),
        ];
        for (name, value) in counts {
            if value == 0 {
                return Err(SqpError::InvalidSetting {
                    name,
                    reason: "must be at least 1".to_string(),
                });
            }
        }
        Ok(())
    }

    /// The same settings with another termination tolerance.
    #[must_use]
    pub fn with_tol(mut self, tol: f64) -> Self {
        self.tol = tol;
        self
    }

    /// The same settings with another Hessian mode.
    #[must_use]
    pub fn with_hessian(mut self, hessian: HessianMode) -> Self {
        self.hessian = hessian;
        self
    }

    /// The same settings with another QP sub-problem solver.
    #[must_use]
    pub fn with_qp_solver(mut self, qp_solver: QpSolverKind) -> Self {
        self.qp_solver = qp_solver;
        self
    }

    /// The same settings with another iteration limit.
    #[must_use]
    pub fn with_max_iter(mut self, max_iter: usize) -> Self {
        self.max_iter = max_iter;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert!(SqpSettings::default().validate().is_ok());
    }

    #[test]
    fn bad_fields_are_named() {
        let s = SqpSettings {
            tol: f64::NAN,
            ..SqpSettings::default()
        };
        assert!(matches!(
            s.validate(),
            Err(SqpError::InvalidSetting { name: "tol", .. })
        ));
        let s = SqpSettings {
            backtrack: 1.5,
            ..SqpSettings::default()
        };
        assert!(matches!(
            s.validate(),
            Err(SqpError::InvalidSetting {
                name: "backtrack",
                ..
            })
        ));
        let s = SqpSettings::default().with_max_iter(0);
        assert!(s.validate().is_err());
    }

    #[test]
    fn settings_round_trip_through_json() {
        let s = SqpSettings::default().with_hessian(HessianMode::DampedBfgs);
        let text = serde_json::to_string(&s).expect("serialise");
        let back: SqpSettings = serde_json::from_str(&text).expect("deserialise");
        assert_eq!(s, back);
    }
}
