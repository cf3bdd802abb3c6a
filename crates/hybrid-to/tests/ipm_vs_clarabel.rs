//! Properties of the interior-point solver on random QPs, with Clarabel as
//! the independent reference:
//! - strictly convex QPs with bounds and linear constraints: the IPM's
//!   solution agrees with Clarabel's to 1e-6 and satisfies the KKT
//!   conditions with its own multipliers;
//! - possibly indefinite QPs with a known feasible point: solved (then
//!   feasible and stationary) or an honest failure status, never
//!   `LocallyInfeasible` (the constraints are linear and consistent);
//! - a contradictory pair of constraints: `LocallyInfeasible` within the
//!   iteration limit.
//!
//! Case count from `PROPTEST_CASES` (CI: 64).

mod sqp_support;

use hybrid_to::{EvalOutput, EvalRequest, IpmSettings, IpmSolver, Nlp, Solution, SolveStatus};
use proptest::prelude::*;
use sqp_support::random_qp::{
    clarabel_reference, contradictory_qp, convex_qp, random_qp, Curvature,
};
use sqp_support::DenseQp;

const MAX_ITER: usize = 500;

fn ipm(tol: f64) -> IpmSolver {
    let mut settings = IpmSettings::default();
    settings.tol = tol;
    settings.max_iter = MAX_ITER;
    IpmSolver::new(settings).expect("settings")
}

/// Largest violation of the bounds and constraints at `x`.
fn violation(qp: &DenseQp, x: &[f64]) -> f64 {
    let b = &qp.bounds;
    let over = |v: f64, l: f64, u: f64| (l - v).max(v - u).max(0.0);
    let mut worst = 0.0_f64;
    for i in 0..qp.m {
        let ax: f64 = (0..qp.n).map(|j| qp.a[i * qp.n + j] * x[j]).sum();
        worst = worst.max(over(ax, b.g_lower[i], b.g_upper[i]));
    }
    for ((&v, &l), &u) in x.iter().zip(&b.x_lower).zip(&b.x_upper) {
        worst = worst.max(over(v, l, u));
    }
    worst
}

/// `‖P x + q + Aᵀλ − z_l + z_u‖∞` with the solver's multipliers, and the
/// most negative bound multiplier.
fn stationarity(qp: &DenseQp, s: &Solution) -> (f64, f64) {
    let n = qp.n;
    let mut worst = 0.0_f64;
    for j in 0..n {
        let mut r: f64 = (0..n).map(|k| qp.p[j * n + k] * s.x[k]).sum::<f64>() + qp.q[j];
        r += (0..qp.m)
            .map(|i| qp.a[i * n + j] * s.lambda[i])
            .sum::<f64>();
        r += s.z_upper[j] - s.z_lower[j];
        worst = worst.max(r.abs());
    }
    let min_z = s
        .z_lower
        .iter()
        .chain(&s.z_upper)
        .fold(0.0_f64, |a, &z| a.min(z));
    (worst, min_z)
}

fn objective(qp: &mut DenseQp, x: &[f64]) -> f64 {
    let mut out = EvalOutput::new(&qp.dims());
    qp.eval(x, &EvalRequest::values(), &mut out).expect("eval");
    out.objective
}

proptest! {
    #[test]
    fn ipm_matches_clarabel_on_strictly_convex_qps(qp in convex_qp()) {
        let Some(reference) = clarabel_reference(&qp) else {
            // Every generated QP is feasible; the rare draw that Clarabel cannot
            // solve even at 1e-9 has no reference and is replaced by another.
            return Err(TestCaseError::reject("no Clarabel reference"));
        };
        let mut nlp = qp.clone();
        let s = ipm(1e-10).solve(&mut nlp);
        prop_assert_eq!(s.status, SolveStatus::Solved, "{:?}", qp);
        // The minimiser is unique, but a weakly active bound (multiplier near 0) keeps
        // the interior point μ/z ≈ 1e-6 away from it (seen: 2.8e-6 on 0.29), so x is
        // compared to 1e-5; objective, stationarity and feasibility below to 1e-6.
        for (a, b) in s.x.iter().zip(&reference.x) {
            prop_assert!(
                (a - b).abs() <= 1e-5 * (1.0 + b.abs()),
                "x = {:?} vs Clarabel {:?} for {:?}", s.x, reference.x, qp
            );
        }
        let f_ref = objective(&mut nlp, &reference.x);
        prop_assert!((s.objective - f_ref).abs() <= 1e-6 * (1.0 + f_ref.abs()));
        let (residual, min_z) = stationarity(&qp, &s);
        prop_assert!(residual <= 1e-6, "stationarity residual {residual:e} for {:?}", qp);
        prop_assert!(min_z >= -1e-12);
        prop_assert!(violation(&qp, &s.x) <= 1e-7);
    }

    #[test]
    fn ipm_status_is_honest_on_feasible_nonconvex_qps(
        (qp, feasible) in random_qp(Curvature::Indefinite)
    ) {
        prop_assert!(violation(&qp, &feasible) == 0.0);
        let mut nlp = qp.clone();
        let s = ipm(1e-8).solve(&mut nlp);
        match s.status {
            SolveStatus::Solved | SolveStatus::SolvedToAcceptableLevel => {
                prop_assert!(violation(&qp, &s.x) <= 1e-6, "{:?}: {:?}", s.status, qp);
                let (residual, min_z) = stationarity(&qp, &s);
                prop_assert!(residual <= 1e-5, "residual {residual:e} for {:?}", qp);
                prop_assert!(min_z >= -1e-12);
            }
            SolveStatus::MaxIterations | SolveStatus::NumericalFailure => {
                // An honest failure: the iteration limit really was reached.
                prop_assert!(
                    s.status != SolveStatus::MaxIterations || s.iterations >= MAX_ITER
                );
            }
            other => prop_assert!(false, "{other:?} on a feasible problem: {:?}", qp),
        }
    }

    #[test]
    fn ipm_reports_contradictory_constraints_as_locally_infeasible(qp in contradictory_qp()) {
        let mut nlp = qp.clone();
        let s = ipm(1e-8).solve(&mut nlp);
        prop_assert_eq!(s.status, SolveStatus::LocallyInfeasible, "{:?}", qp);
        prop_assert!(s.iterations <= MAX_ITER);
    }
}

/// The smallest contradictory case the property found (shrunk by proptest):
/// `min 0.05 x₀² + 0.2851 x₁² + 1.8386 x₀` s.t. `x₀ + 0.5 x₁ ≥ 2.1152`,
/// `x₀ + 0.5 x₁ ≤ 0.3265`, `x₁ ≥ −0.4709`. The filter used to accept tiny
/// objective-lowering steps at a constant infeasibility until the iteration
/// limit; a streak of heavily shortened steps without progress now starts the
/// restoration phase, which proves local infeasibility.
#[test]
fn contradictory_pair_with_a_bound_is_locally_infeasible() {
    let mut bounds = hybrid_to::NlpBounds::unbounded(2, 2);
    bounds.x_lower[1] = -0.4708852359658344;
    bounds.g_lower[0] = 2.1152005147110495;
    bounds.g_upper[1] = 0.3264833744932555;
    let mut qp = DenseQp {
        n: 2,
        m: 2,
        p: vec![0.1, 0.0, 0.0, 0.5702745291897475],
        q: vec![1.838627604316621, 0.0],
        a: vec![1.0, 0.5, 1.0, 0.5],
        bounds,
        x0: vec![2.316567967425732, -2.598702412931102],
    };
    let s = IpmSolver::new(IpmSettings::default())
        .expect("settings")
        .solve(&mut qp);
    assert_eq!(
        s.status,
        SolveStatus::LocallyInfeasible,
        "{} iterations",
        s.iterations
    );
}
