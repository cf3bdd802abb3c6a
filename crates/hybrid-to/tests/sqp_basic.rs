//! SQP on hand-written problems: reference optima, statuses, warm starts.

mod sqp_support;

use approx::assert_relative_eq;
use hybrid_to::{EvalError, HessianMode, Iterate, Nlp, SolveStatus, SqpSettings, SqpSolver};
use sqp_support::{Contradictory, DiskOutsideBox, DiskRosenbrock, HandChain, Hs071, NanObjective};

fn solver(hessian: HessianMode) -> SqpSolver {
    SqpSolver::new(SqpSettings::default().with_hessian(hessian)).expect("valid settings")
}

#[test]
fn hs071_exact_and_bfgs() {
    for mode in [HessianMode::Exact, HessianMode::DampedBfgs] {
        let s = solver(mode).solve(&mut Hs071);
        assert!(s.status.is_success(), "{mode:?}: {:?}", s.status);
        assert_relative_eq!(s.objective, 17.014_017_145_179_164, max_relative = 1e-8);
        assert!(s.kkt.primal_infeasibility < 1e-8);
        println!(
            "HS071 {mode:?}: {} iterations, f = {}",
            s.iterations, s.objective
        );
        // Ipopt's published multipliers: λ = (−0.5522, 0.1615) in L = f + λᵀg.
        assert_relative_eq!(s.lambda[0], -0.552_293_48, max_relative = 1e-5);
        assert_relative_eq!(s.lambda[1], 0.161_468_99, max_relative = 1e-5);
        assert_relative_eq!(s.z_lower[0], 1.087_871, max_relative = 1e-5);
    }
}

#[test]
fn rosenbrock_on_the_disk() {
    for mode in [HessianMode::Exact, HessianMode::DampedBfgs] {
        let s = solver(mode).solve(&mut DiskRosenbrock);
        match mode {
            HessianMode::Exact => assert_eq!(s.status, SolveStatus::Solved),
            _ => assert!(s.status.is_success(), "{mode:?}: {:?}", s.status),
        }
        assert_relative_eq!(s.objective, 0.045_674_808_719_160_5, max_relative = 1e-6);
        assert_relative_eq!(s.x[0] * s.x[0] + s.x[1] * s.x[1], 1.0, epsilon = 1e-8);
        println!("disk Rosenbrock {mode:?}: {} iterations", s.iterations);
    }
}

#[test]
fn contradictory_linear_constraints_are_locally_infeasible() {
    let s = solver(HessianMode::Exact).solve(&mut Contradictory);
    assert_eq!(s.status, SolveStatus::LocallyInfeasible);
    assert!(s.iterations <= 10, "{} iterations", s.iterations);
    // The least-violation point has x₀ + x₁ between 1 and 2: violation 1 in l1.
    let sum = s.x[0] + s.x[1];
    assert!((1.0 - 1e-6..=2.0 + 1e-6).contains(&sum), "sum = {sum}");
}

#[test]
fn nonlinear_constraint_outside_the_box_is_locally_infeasible() {
    let s = solver(HessianMode::Exact).solve(&mut DiskOutsideBox);
    assert_eq!(s.status, SolveStatus::LocallyInfeasible);
    // Least violation: x = (2, 0).
    assert_relative_eq!(s.x[0], 2.0, epsilon = 1e-6);
    assert!(s.x[1].abs() < 1e-4);
}

#[test]
fn nan_at_the_start_is_an_invalid_problem_with_the_error_kept() {
    let s = solver(HessianMode::Exact).solve(&mut NanObjective {
        threshold: f64::NEG_INFINITY,
    });
    assert_eq!(s.status, SolveStatus::InvalidProblem);
    match s.error {
        Some(EvalError::NonFinite { quantity, x, .. }) => {
            assert_eq!(quantity, "value");
            assert_eq!(x, vec![0.0]);
        }
        other => panic!("expected a NonFinite error, got {other:?}"),
    }
}

#[test]
fn nan_at_trial_points_is_backtracked_over() {
    // NaN beyond x = 4 while the optimum of (x − 5)² pulls to 5: the solver
    // must stay where the function is defined and never report the NaN.
    let mut nlp = NanObjective { threshold: 4.0 };
    let s = SqpSolver::new(SqpSettings::default().with_max_iter(60))
        .expect("settings")
        .solve(&mut nlp);
    assert!(s.objective.is_finite());
    assert!(s.x[0] <= 4.0);
    assert_ne!(s.status, SolveStatus::Solved);
}

#[test]
fn wrong_sizes_are_an_invalid_problem() {
    struct Broken;
    impl Nlp for Broken {
        fn dims(&self) -> hybrid_to::NlpDims {
            Hs071.dims()
        }
        fn bounds(&self, out: &mut hybrid_to::NlpBounds) {
            *out = hybrid_to::NlpBounds::unbounded(3, 2);
        }
        fn initial_point(&self, out: &mut Iterate) {
            Hs071.initial_point(out);
        }
        fn eval(
            &mut self,
            x: &[f64],
            r: &hybrid_to::EvalRequest<'_>,
            out: &mut hybrid_to::EvalOutput,
        ) -> Result<(), EvalError> {
            Hs071.eval(x, r, out)
        }
    }
    let s = solver(HessianMode::Exact).solve(&mut Broken);
    assert_eq!(s.status, SolveStatus::InvalidProblem);
    assert!(s.error.is_some());
}

#[test]
fn hanging_chain_and_warm_start() {
    let mut chain = HandChain { nh: 50, b: 3.0 };
    let sqp = solver(HessianMode::Exact);
    let cold = sqp.solve(&mut chain);
    assert_eq!(cold.status, SolveStatus::Solved);
    // COPS reports 5.0686 for fine grids; nh = 50 is within 1e-3 of it.
    assert!(
        (cold.objective - 5.0686).abs() < 5e-3,
        "f = {}",
        cold.objective
    );
    let warm_start = Iterate {
        x: cold.x.clone(),
        lambda: Some(cold.lambda.clone()),
        z_lower: Some(cold.z_lower.clone()),
        z_upper: Some(cold.z_upper.clone()),
    };
    let warm = sqp.solve_from(&mut chain, &warm_start);
    assert_eq!(warm.status, SolveStatus::Solved);
    assert!(
        warm.iterations <= 1,
        "warm start took {} iterations",
        warm.iterations
    );
    println!(
        "chain nh=50: cold {} iterations, warm {}",
        cold.iterations, warm.iterations
    );
}

#[test]
fn limits_give_their_statuses() {
    let s = SqpSolver::new(SqpSettings::default().with_max_iter(1))
        .expect("settings")
        .solve(&mut DiskRosenbrock);
    assert_eq!(s.status, SolveStatus::MaxIterations);
    assert_eq!(s.iterations, 1);
    let mut settings = SqpSettings::default();
    settings.time_limit = Some(std::time::Duration::ZERO);
    let s = SqpSolver::new(settings)
        .expect("settings")
        .solve(&mut DiskRosenbrock);
    assert_eq!(s.status, SolveStatus::TimeLimit);
}

#[test]
fn model_built_hanging_chain_is_solved() {
    let mut chain = hybrid_to::problems::hanging_chain(100).expect("chain");
    let s = solver(HessianMode::Exact).solve(&mut chain);
    assert_eq!(s.status, SolveStatus::Solved);
    assert!(s.kkt.primal_infeasibility <= 1e-8);
    // COPS: about 5.0685 for large N.
    assert!((s.objective - 5.0685).abs() < 2e-3, "f = {}", s.objective);
    println!(
        "model chain N=100: {} iterations, f = {}",
        s.iterations, s.objective
    );
}
