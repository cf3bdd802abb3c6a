//! The interior-point solver's square-system Newton path: it agrees with
//! the full method, reports the multipliers of the full KKT conditions, and
//! hands over to the full method when Newton's method cannot finish.

use hybrid_to::model::{Bounds, ExprGraph, Problem, ProblemBuilder, Scalar, Sx, VarBlock};
use hybrid_to::{IpmSettings, IpmSolver, Iterate, Nlp, SolveStatus};

mod common;
use common::ivp;

fn solver(square_newton: bool) -> IpmSolver {
    let mut s = IpmSettings::default();
    s.square_newton = square_newton;
    IpmSolver::new(s).expect("valid settings")
}

fn square_stats(ipm: &IpmSolver) -> bool {
    ipm.linear_algebra_stats()
        .expect("a solve ran")
        .square_newton
}

#[test]
fn swing_ivp_agrees_with_the_full_method_cold_and_warm() {
    let graph = ExprGraph::new();
    let mut problem = ivp::swing_ivp(&graph, &ivp::swing_state(20.0));
    let (mut fast, mut full) = (solver(true), solver(false));
    let a = fast.solve(&mut problem);
    let b = full.solve(&mut problem);
    assert_eq!(a.status, SolveStatus::Solved);
    assert_eq!(b.status, SolveStatus::Solved);
    assert!(square_stats(&fast));
    assert!(!square_stats(&full));
    let worst =
        a.x.iter()
            .zip(&b.x)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
    assert!(worst < 1e-7, "paths differ by {worst}");
    assert!(a.kkt.primal_infeasibility <= 1e-8);
    // The objective is constant: every multiplier is zero.
    assert!(a.lambda.iter().all(|&l| l == 0.0));
    // Warm start from the solution of a nearby release.
    let mut nearby = ivp::swing_ivp(&graph, &ivp::swing_state(20.5));
    let start = Iterate {
        x: a.x.clone(),
        lambda: Some(a.lambda.clone()),
        z_lower: Some(a.z_lower.clone()),
        z_upper: Some(a.z_upper.clone()),
    };
    let warm = fast.solve_from(&mut nearby, &start);
    assert_eq!(warm.status, SolveStatus::Solved);
    assert!(warm.iterations <= 3, "{} warm iterations", warm.iterations);
    let stats = fast.linear_algebra_stats().expect("stats");
    assert!(stats.square_newton);
    assert_eq!(stats.analyses, 0, "the analysis is reused");
}

/// `min (a − 5)² + b²` s.t. `a + b + c = 4`, `a − b = 1`, `c = 1` fixed:
/// the feasible point `(2, 1)` with `λ = (2, 4)` and `z_L(c) = 2`.
fn linear_square() -> Problem {
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let q = b
        .add_block(VarBlock::new("ab", 2).with_initial(vec![0.0, 0.0]))
        .expect("block");
    let c = b
        .add_block(
            VarBlock::new("c", 1)
                .with_bounds(vec![1.0], vec![1.0])
                .with_initial(vec![1.0]),
        )
        .expect("block");
    let mut v = b.block_vars(q).expect("vars");
    v.extend(b.block_vars(c).expect("vars"));
    b.add_cost_fn("distance", &v[..2], 1, |x, out| {
        out[0] = (x[0] - 5.0).square() + x[1].square()
    })
    .expect("cost");
    b.add_constraint_fn("sum", &v, Bounds::equal(vec![4.0]), |x, out| {
        out[0] = x[0] + x[1] + x[2]
    })
    .expect("sum");
    b.add_constraint_fn("difference", &v[..2], Bounds::equal(vec![1.0]), |x, out| {
        out[0] = x[0] - x[1]
    })
    .expect("difference");
    b.build().expect("build")
}

#[test]
fn square_path_reports_the_full_kkt_multipliers() {
    let mut p = linear_square();
    let (mut fast, mut full) = (solver(true), solver(false));
    let a = fast.solve(&mut p);
    let b = full.solve(&mut p);
    assert!(square_stats(&fast));
    for sol in [&a, &b] {
        assert_eq!(sol.status, SolveStatus::Solved);
        approx::assert_abs_diff_eq!(sol.x[0], 2.0, epsilon = 1e-8);
        approx::assert_abs_diff_eq!(sol.x[1], 1.0, epsilon = 1e-8);
        approx::assert_abs_diff_eq!(sol.lambda[0], 2.0, epsilon = 1e-6);
        approx::assert_abs_diff_eq!(sol.lambda[1], 4.0, epsilon = 1e-6);
        approx::assert_abs_diff_eq!(sol.z_lower[2] - sol.z_upper[2], 2.0, epsilon = 1e-6);
        approx::assert_abs_diff_eq!(sol.objective, 10.0, epsilon = 1e-8);
    }
    // Linear constraints: one Newton step.
    assert_eq!(a.iterations, 1);
}

/// One unbounded variable, one equation `e(x) = 0`, start `x0`.
fn one_equation(e: for<'g> fn(Sx<'g>) -> Sx<'g>, x0: f64) -> Problem {
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let q = b
        .add_block(VarBlock::new("x", 1).with_initial(vec![x0]))
        .expect("block");
    let v = b.block_vars(q).expect("vars");
    b.add_constraint_fn("equation", &v, Bounds::zero(1), |x, out| out[0] = e(x[0]))
        .expect("equation");
    b.build().expect("build")
}

#[test]
fn singular_start_hands_over_to_the_full_method() {
    // x³ − 1 = 0 from x = 0, where the Jacobian vanishes: the answer is the
    // full method's, whatever it is (x = 0 is stationary for ‖c‖).
    let mut p = one_equation(|x| x.powi(3) - 1.0, 0.0);
    let mut fast = solver(true);
    let a = fast.solve(&mut p);
    assert!(!square_stats(&fast), "the full method finished the solve");
    let b = solver(false).solve(&mut p);
    assert_eq!(a.status, b.status);
    assert_eq!(a.x, b.x);
    assert_eq!(a.iterations, b.iterations, "no Newton iteration was taken");
}

#[test]
fn equation_without_a_root_is_not_reported_solved() {
    // x² + 1 = 0: Newton's line search fails, the full method takes over
    // and ends with an honest status.
    let mut p = one_equation(|x| x.square() + 1.0, 1.0);
    assert_eq!(p.dims().m, 1);
    let mut fast = solver(true);
    let sol = fast.solve(&mut p);
    assert!(!sol.status.is_solved(), "{:?}", sol.status);
    assert!(!square_stats(&fast));
}

#[test]
fn watchdog_returns_to_its_checkpoint_when_full_steps_diverge() {
    // atan(x) = 0 from x = 1.5: full Newton steps diverge (|x| grows each
    // step), so the watchdog gives up, returns to the start and backtracks.
    let mut p = one_equation(|x| x.atan(), 1.5);
    let mut fast = solver(true);
    let sol = fast.solve(&mut p);
    assert_eq!(sol.status, SolveStatus::Solved);
    assert!(square_stats(&fast), "the Newton path finished the solve");
    assert!(sol.x[0].abs() < 1e-8, "x = {}", sol.x[0]);
    let log = fast.iteration_log();
    assert!(
        log.iter().any(|r| r.alpha_pr < 1.0),
        "a backtracking step after the watchdog"
    );
}

#[test]
fn watchdog_takes_full_steps_from_the_constant_guess() {
    // The swing IVP's first full steps raise ‖c‖ and are taken anyway:
    // Newton's quadratic convergence instead of short damped steps.
    let graph = ExprGraph::new();
    let mut problem = ivp::swing_ivp(&graph, &ivp::swing_state(20.0));
    let mut fast = solver(true);
    let sol = fast.solve(&mut problem);
    assert_eq!(sol.status, SolveStatus::Solved);
    assert!(square_stats(&fast));
    assert!(fast
        .iteration_log()
        .iter()
        .all(|r| r.iter == 0 || r.alpha_pr == 1.0));
    assert!(sol.iterations <= 5, "{} iterations", sol.iterations);
}

#[test]
fn structure_ids_are_per_problem_and_a_shared_solver_matches_fresh_ones() {
    let graph = ExprGraph::new();
    let mut swing = ivp::swing_ivp(&graph, &ivp::swing_state(20.0));
    let mut other = ivp::swing_ivp(&graph, &ivp::swing_state(20.5));
    let mut flight = ivp::free_flight_ivp(&graph, &ivp::free_flight_state());
    let ids = [
        swing.structure_id(),
        other.structure_id(),
        flight.structure_id(),
    ];
    assert!(ids.iter().all(Option::is_some), "{ids:?}");
    assert!(ids[0] != ids[1] && ids[1] != ids[2] && ids[0] != ids[2]);
    assert_eq!(swing.structure_id(), ids[0], "the identifier is stable");
    // One solver through problems of two structures and back (the cached
    // structure must follow the problem), against a fresh solver for each.
    let mut shared = solver(true);
    for which in [0, 2, 1, 0] {
        let problem: &mut dyn Nlp = match which {
            0 => &mut swing,
            1 => &mut other,
            _ => &mut flight,
        };
        let a = shared.solve(problem);
        let b = solver(true).solve(problem);
        assert_eq!(a.status, SolveStatus::Solved);
        assert_eq!(a.iterations, b.iterations);
        assert_eq!(a.x, b.x);
    }
}

#[test]
fn constant_objectives_are_recognised_structurally() {
    // No cost term (the reference IVPs, an equation): constant.
    let graph = ExprGraph::new();
    assert!(ivp::swing_ivp(&graph, &ivp::swing_state(20.0)).objective_is_constant());
    let mut equation = one_equation(|x| x.square() - 2.0, 1.0);
    assert!(equation.objective_is_constant());
    // A real cost: not constant.
    assert!(!linear_square().objective_is_constant());
    // The square path's values-only last step still returns the solution
    // and (zero) multipliers of a constant objective.
    let mut ipm = solver(true);
    let s = ipm.solve(&mut equation);
    assert_eq!(s.status, SolveStatus::Solved);
    approx::assert_abs_diff_eq!(s.x[0], 2.0f64.sqrt(), epsilon = 1e-9);
    assert!(s.lambda.iter().all(|&l| l == 0.0));
    assert!(square_stats(&ipm));
}

#[test]
fn model_problems_check_their_own_outputs() {
    // The promise behind `outputs_checked_finite`: a non-finite output is
    // an error of the model's `eval`, so the solver's second scan may go.
    let mut p = one_equation(|x| x.ln(), -1.0);
    assert!(p.outputs_checked_finite());
    let dims = p.dims();
    let mut out = hybrid_to::EvalOutput::new(&dims);
    let request = hybrid_to::EvalRequest::first_order();
    assert!(p.eval(&[-1.0], &request, &mut out).is_err());
    assert!(p.eval(&[2.0], &request, &mut out).is_ok());
    // And the solver still reports the failure instead of a solution.
    let mut ipm = solver(true);
    let s = ipm.solve(&mut p);
    assert_ne!(s.status, SolveStatus::Solved);
}
