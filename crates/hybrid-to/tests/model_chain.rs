//! The hanging chain built with the model: sizes, sparsity, derivatives.
use hybrid_to::derivative_check::{check_derivatives, DerivativeCheckSettings};
use hybrid_to::problems::hanging_chain;
use hybrid_to::{EvalOutput, EvalRequest, Iterate, Nlp, NlpBounds};

#[test]
fn chain_sizes_and_structure() {
    let n_seg = 20;
    let chain = hanging_chain(n_seg).expect("chain");
    let dims = chain.dims();
    assert_eq!(dims.n, 4 * (n_seg + 1));
    assert_eq!(dims.m, 3 * n_seg + 5);
    // Each segment row: x1 defect reads 4 vars, x2 defect 6, x3 defect 4; boundaries 1.
    assert_eq!(dims.jacobian.nnz(), n_seg * (4 + 6 + 4) + 5);
    // Hessian: only x2 and x3 defects are nonlinear: per node u_j² diagonal,
    // (x1_j, u_j) cross term.
    assert_eq!(dims.hessian.nnz(), 2 * (n_seg + 1));
    for (&r, &c) in dims.hessian.rows.iter().zip(&dims.hessian.cols) {
        assert!(r >= c, "lower triangle");
    }
    let mut bounds = NlpBounds::default();
    chain.bounds(&mut bounds);
    assert_eq!(bounds.g_lower, bounds.g_upper);
    assert_eq!(bounds.g_lower[3 * n_seg + 4], 4.0);
}

#[test]
fn chain_derivatives_match_finite_differences() {
    let mut chain = hanging_chain(15).expect("chain");
    let mut start = Iterate::default();
    chain.initial_point(&mut start);
    let report = check_derivatives(&mut chain, &start.x, &DerivativeCheckSettings::default())
        .expect("check");
    assert!(report.passed, "{report:#?}");
}

#[test]
fn chain_start_satisfies_x1_boundary() {
    let mut chain = hanging_chain(10).expect("chain");
    let dims = chain.dims();
    let mut start = Iterate::default();
    chain.initial_point(&mut start);
    let mut out = EvalOutput::new(&dims);
    chain
        .eval(&start.x, &EvalRequest::values(), &mut out)
        .expect("eval");
    // x1(0) = a at the standard start: the first boundary row is satisfied.
    assert!((out.constraints[30] - 1.0).abs() < 1e-14);
    // Objective is x2_N.
    assert!((out.objective - start.x[3 * 11 - 1]).abs() < 1e-14);
}

mod model_support;

#[test]
fn chain_optimum_matches_cops() {
    // COPS 3.0 reports f* ≈ 5.0698 for nh = 100 (5.0685 in the limit).
    let mut chain = hanging_chain(100).expect("chain");
    let result = model_support::kkt_newton(&mut chain, 100, 1e-10).expect("newton");
    assert!((result.objective - 5.0698).abs() < 1e-3, "{result:?}");
    assert!(
        result.residual <= 1e-10 && result.iterations < 100,
        "{result:?}"
    );
}

#[test]
fn supernodal_kkt_with_exact_inertia_solves_the_chain_to_the_same_optimum() {
    use hybrid_to::{IpmSettings, IpmSolver, KktFactorisation, SolveStatus};
    let mut default = IpmSettings::default();
    default.tol = 1e-8;
    let mut exact = default.clone();
    exact.kkt_factorisation = KktFactorisation::Supernodal;
    exact.kkt_static_regularisation = 0.0;
    for n in [100, 200] {
        let mut chain = hanging_chain(n).expect("chain");
        let reference = IpmSolver::new(default.clone())
            .expect("settings")
            .solve(&mut chain);
        let mut solver = IpmSolver::new(exact.clone()).expect("settings");
        let solution = solver.solve(&mut chain);
        assert_eq!(solution.status, SolveStatus::Solved, "N = {n}");
        assert_eq!(reference.status, SolveStatus::Solved, "N = {n}");
        assert!(
            (solution.objective - reference.objective).abs() < 1e-7,
            "N = {n}: {} vs {}",
            solution.objective,
            reference.objective
        );
        let stats = solver.linear_algebra_stats().expect("stats");
        assert!(stats.factor_nnz > 0 && stats.factorizations >= solution.iterations);
        // A second solve reuses the analysis and gives the same answer.
        let again = solver.solve(&mut chain);
        assert!((again.objective - solution.objective).abs() < 1e-10);
    }
}
