//! The interior-point solver on small hand-written problems: a nonconvex
//! NLP, a QP, infeasible and non-finite problems, warm start, limits.

#![allow(clippy::needless_range_loop)]

mod ipm_common;

use hybrid_to::solvers::ipm::{BarrierStrategy, IpmSettings, IpmSolver};
use hybrid_to::{
    EvalError, EvalOutput, EvalRequest, Iterate, Nlp, NlpBounds, NlpDims, SolveStatus,
};
use ipm_common::{dense, dense_lower, Hs071, Qp};

fn solver() -> IpmSolver {
    IpmSolver::new(IpmSettings::default()).unwrap()
}

#[test]
fn hs071_is_solved_like_ipopt() {
    let mut s = solver();
    let sol = s.solve(&mut Hs071);
    assert_eq!(sol.status, SolveStatus::Solved, "{sol:?}");
    assert!(
        (sol.objective - 17.014_017_145).abs() < 1e-6,
        "{}",
        sol.objective
    );
    let x_star = [1.0, 4.742_999_64, 3.821_149_98, 1.379_408_29];
    for (a, b) in sol.x.iter().zip(x_star) {
        assert!((a - b).abs() < 1e-5, "{:?}", sol.x);
    }
    // Ipopt takes 8 iterations; allow some slack but not a different path.
    assert!(sol.iterations <= 15, "{} iterations", sol.iterations);
    assert!(sol.kkt.overall <= 1e-8);
    // Lower bound on x1 active: z_lower[0] > 0, stationarity holds.
    assert!(sol.z_lower[0] > 0.1);
    assert!(!s.iteration_log().is_empty());
}

#[test]
fn hs071_adaptive_barrier_also_solves() {
    let mut settings = IpmSettings::default();
    settings.barrier_strategy = BarrierStrategy::Adaptive;
    let mut s = IpmSolver::new(settings).unwrap();
    let sol = s.solve(&mut Hs071);
    assert_eq!(sol.status, SolveStatus::Solved, "{sol:?}");
    assert!((sol.objective - 17.014_017_145).abs() < 1e-6);
}

#[test]
fn warm_start_from_the_solution_takes_few_iterations() {
    let mut s = solver();
    let cold = s.solve(&mut Hs071);
    let start = Iterate {
        x: cold.x.clone(),
        lambda: Some(cold.lambda.clone()),
        z_lower: Some(cold.z_lower.clone()),
        z_upper: Some(cold.z_upper.clone()),
    };
    let warm = s.solve_from(&mut Hs071, &start);
    assert_eq!(warm.status, SolveStatus::Solved);
    assert!((warm.objective - cold.objective).abs() < 1e-7);
    assert!(
        warm.iterations < cold.iterations,
        "{} vs {}",
        warm.iterations,
        cold.iterations
    );
}

#[test]
fn qp_with_bounds_and_constraints_matches_kkt() {
    let mut qp = Qp {
        p: vec![vec![4.0, 1.0], vec![1.0, 2.0]],
        q: vec![1.0, 1.0],
        a: vec![vec![1.0, 1.0]],
        l: vec![1.0],
        u: vec![1.0],
        xl: vec![0.0, 0.0],
        xu: vec![0.7, 0.7],
        x0: vec![0.0, 0.0],
    };
    let sol = solver().solve(&mut qp);
    assert_eq!(sol.status, SolveStatus::Solved, "{sol:?}");
    // OSQP's example: x* = (0.3, 0.7), f* = 1.88.
    assert!(
        (sol.x[0] - 0.3).abs() < 1e-6 && (sol.x[1] - 0.7).abs() < 1e-6,
        "{:?}",
        sol.x
    );
    assert!((sol.objective - 1.88).abs() < 1e-6);
    // Stationarity with the reported multipliers: ∇f + Aᵀλ − z_L + z_U = 0.
    let grad = [4.0 * 0.3 + 0.7 + 1.0, 0.3 + 2.0 * 0.7 + 1.0];
    for i in 0..2 {
        let r = grad[i] + sol.lambda[0] - sol.z_lower[i] + sol.z_upper[i];
        assert!(r.abs() < 1e-6, "stationarity residual {r}");
    }
}

#[test]
fn contradictory_linear_constraints_are_locally_infeasible() {
    let mut qp = Qp {
        p: vec![vec![1.0, 0.0], vec![0.0, 1.0]],
        q: vec![0.0, 0.0],
        a: vec![vec![1.0, 1.0], vec![1.0, 1.0]],
        l: vec![3.0, f64::NEG_INFINITY],
        u: vec![f64::INFINITY, 1.0],
        xl: vec![f64::NEG_INFINITY; 2],
        xu: vec![f64::INFINITY; 2],
        x0: vec![0.0, 0.0],
    };
    let settings = IpmSettings::default();
    let max_iter = settings.max_iter;
    let sol = IpmSolver::new(settings).unwrap().solve(&mut qp);
    assert_eq!(sol.status, SolveStatus::LocallyInfeasible, "{sol:?}");
    assert!(sol.iterations <= max_iter);
}

/// `min x1² + x2²` s.t. `x1² + x2² ≤ 1`, `x1 ≥ 2`: no feasible point.
struct DiskAndBound;

impl Nlp for DiskAndBound {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 2,
            m: 1,
            jacobian: dense(1, 2),
            hessian: dense_lower(2),
        }
    }
    fn bounds(&self, out: &mut NlpBounds) {
        *out = NlpBounds {
            x_lower: vec![2.0, f64::NEG_INFINITY],
            x_upper: vec![f64::INFINITY; 2],
            g_lower: vec![f64::NEG_INFINITY],
            g_upper: vec![1.0],
        };
    }
    fn initial_point(&self, out: &mut Iterate) {
        *out = Iterate::primal(vec![3.0, 1.0]);
    }
    fn eval(
        &mut self,
        x: &[f64],
        r: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        let v = x[0] * x[0] + x[1] * x[1];
        if r.objective {
            out.objective = v;
        }
        if r.gradient {
            out.gradient.copy_from_slice(&[2.0 * x[0], 2.0 * x[1]]);
        }
        if r.constraints {
            out.constraints[0] = v;
        }
        if r.jacobian {
            out.jacobian.copy_from_slice(&[2.0 * x[0], 2.0 * x[1]]);
        }
        if let Some(h) = r.hessian {
            let d = 2.0 * (h.objective_factor + h.lambda[0]);
            out.hessian.copy_from_slice(&[d, 0.0, d]);
        }
        Ok(())
    }
}

#[test]
fn nonlinear_infeasible_problem_is_locally_infeasible() {
    let sol = solver().solve(&mut DiskAndBound);
    assert_eq!(sol.status, SolveStatus::LocallyInfeasible, "{sol:?}");
}

/// `min sqrt(x − 10)` with no bounds: NaN at the start.
struct NanObjective;

impl Nlp for NanObjective {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 1,
            m: 0,
            jacobian: dense(0, 1),
            hessian: dense_lower(1),
        }
    }
    fn bounds(&self, out: &mut NlpBounds) {
        *out = NlpBounds::unbounded(1, 0);
    }
    fn initial_point(&self, out: &mut Iterate) {
        *out = Iterate::primal(vec![0.0]);
    }
    fn eval(
        &mut self,
        x: &[f64],
        r: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        let s = (x[0] - 10.0).sqrt();
        if r.objective {
            out.objective = s;
        }
        if r.gradient {
            out.gradient[0] = 0.5 / s;
        }
        if r.hessian.is_some() {
            out.hessian[0] = -0.25 / (s * s * s);
        }
        Ok(())
    }
}

#[test]
fn nan_objective_is_an_invalid_problem_naming_the_term() {
    let sol = solver().solve(&mut NanObjective);
    assert_eq!(sol.status, SolveStatus::InvalidProblem);
    match sol.error {
        Some(EvalError::NonFinite { term, .. }) => assert!(term.contains("objective"), "{term}"),
        other => panic!("expected a NonFinite error, got {other:?}"),
    }
}

#[test]
fn bad_problem_data_is_invalid_not_a_panic() {
    let mut qp = Qp {
        p: vec![vec![1.0]],
        q: vec![0.0],
        a: vec![],
        l: vec![],
        u: vec![],
        xl: vec![2.0],
        xu: vec![1.0],
        x0: vec![0.0],
    };
    assert_eq!(solver().solve(&mut qp).status, SolveStatus::InvalidProblem);
    qp.xl = vec![0.0];
    qp.x0 = vec![f64::NAN];
    assert_eq!(solver().solve(&mut qp).status, SolveStatus::InvalidProblem);
}

#[test]
fn iteration_limit_is_reported() {
    let mut settings = IpmSettings::default();
    settings.max_iter = 2;
    let sol = IpmSolver::new(settings).unwrap().solve(&mut Hs071);
    assert_eq!(sol.status, SolveStatus::MaxIterations);
    assert_eq!(sol.iterations, 2);
}

#[test]
fn invalid_settings_are_rejected() {
    let mut settings = IpmSettings::default();
    settings.tol = 0.0;
    assert!(IpmSolver::new(settings).is_err());
}
