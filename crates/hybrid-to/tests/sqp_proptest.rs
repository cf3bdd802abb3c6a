//! Property: on random strictly convex QPs with bounds and linear
//! constraints, the SQP solver agrees with Clarabel solving the QP directly,
//! in one or few iterations.

mod sqp_support;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use hybrid_to::{Nlp, NlpBounds, SolveStatus, SqpSettings, SqpSolver};
use proptest::prelude::*;
use sqp_support::DenseQp;

/// A random strictly convex QP with a known feasible point.
fn convex_qp() -> impl Strategy<Value = DenseQp> {
    (2usize..7, 0usize..5).prop_flat_map(|(n, m)| {
        (
            proptest::collection::vec(-1.0..1.0_f64, n * n),
            proptest::collection::vec(-2.0..2.0_f64, n),
            proptest::collection::vec(-1.0..1.0_f64, m * n),
            proptest::collection::vec(-1.0..1.0_f64, n),
            proptest::collection::vec((0u8..4, 0.0..1.0_f64, 0.0..1.0_f64), m),
            proptest::collection::vec((0u8..4, 0.0..1.0_f64, 0.0..1.0_f64), n),
            proptest::collection::vec(-3.0..3.0_f64, n),
        )
            .prop_map(move |(mm, q, a, feasible, gkind, xkind, x0)| {
                // P = M Mᵀ + 0.1 I.
                let mut p = vec![0.0; n * n];
                for i in 0..n {
                    for j in 0..n {
                        p[i * n + j] = (0..n).map(|k| mm[i * n + k] * mm[j * n + k]).sum::<f64>()
                            + if i == j { 0.1 } else { 0.0 };
                    }
                }
                let mut bounds = NlpBounds::unbounded(n, m);
                // Bounds around the feasible point: 0 free, 1 lower, 2 upper, 3 both
                // (equality for constraints when both offsets are tiny).
                let place = |kind: u8, centre: f64, lo: f64, hi: f64, eq_ok: bool| match kind {
                    1 => (centre - lo, f64::INFINITY),
                    2 => (f64::NEG_INFINITY, centre + hi),
                    3 if eq_ok && lo < 0.2 => (centre, centre),
                    3 => (centre - lo, centre + hi),
                    _ => (f64::NEG_INFINITY, f64::INFINITY),
                };
                for i in 0..m {
                    let ax: f64 = (0..n).map(|j| a[i * n + j] * feasible[j]).sum();
                    let (k, lo, hi) = gkind[i];
                    (bounds.g_lower[i], bounds.g_upper[i]) = place(k, ax, lo, hi, m <= n);
                }
                for j in 0..n {
                    let (k, lo, hi) = xkind[j];
                    (bounds.x_lower[j], bounds.x_upper[j]) = place(k, feasible[j], lo, hi, false);
                }
                DenseQp {
                    n,
                    m,
                    p,
                    q,
                    a,
                    bounds,
                    x0,
                }
            })
    })
}

/// Clarabel on the QP directly (its own cone form, written independently).
fn clarabel_reference(qp: &DenseQp) -> Option<Vec<f64>> {
    let n = qp.n;
    let mut p_trip = (Vec::new(), Vec::new(), Vec::new());
    for c in 0..n {
        for r in 0..=c {
            p_trip.0.push(r);
            p_trip.1.push(c);
            p_trip.2.push(qp.p[r * n + c]);
        }
    }
    let p = CscMatrix::new_from_triplets(n, n, p_trip.0, p_trip.1, p_trip.2);
    // Rows: equalities, then ≤ rows (sign-adjusted).
    let mut eq: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut ineq: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut add = |row: Vec<f64>, l: f64, u: f64| {
        if l == u {
            eq.push((row, l));
        } else {
            if u.is_finite() {
                ineq.push((row.clone(), u));
            }
            if l.is_finite() {
                ineq.push((row.iter().map(|v| -v).collect(), -l));
            }
        }
    };
    for i in 0..qp.m {
        add(
            qp.a[i * n..(i + 1) * n].to_vec(),
            qp.bounds.g_lower[i],
            qp.bounds.g_upper[i],
        );
    }
    for j in 0..n {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        add(e, qp.bounds.x_lower[j], qp.bounds.x_upper[j]);
    }
    let rows: Vec<(Vec<f64>, f64)> = eq.iter().cloned().chain(ineq.iter().cloned()).collect();
    let mut a_trip = (Vec::new(), Vec::new(), Vec::new());
    for (r, (row, _)) in rows.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            if v != 0.0 {
                a_trip.0.push(r);
                a_trip.1.push(c);
                a_trip.2.push(v);
            }
        }
    }
    let a = CscMatrix::new_from_triplets(rows.len(), n, a_trip.0, a_trip.1, a_trip.2);
    let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let mut cones = Vec::new();
    if !eq.is_empty() {
        cones.push(SupportedConeT::ZeroConeT(eq.len()));
    }
    if !ineq.is_empty() {
        cones.push(SupportedConeT::NonnegativeConeT(ineq.len()));
    }
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-11,
        tol_gap_rel: 1e-11,
        tol_feas: 1e-11,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &qp.q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    matches!(solver.solution.status, SolverStatus::Solved).then(|| solver.solution.x.clone())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn sqp_matches_clarabel_on_convex_qps(qp in convex_qp()) {
        let Some(reference) = clarabel_reference(&qp) else {
            // Clarabel must solve every generated QP (all are feasible).
            return Err(TestCaseError::fail("Clarabel failed on a feasible QP"));
        };
        let mut nlp = qp.clone();
        let s = SqpSolver::new(SqpSettings::default()).expect("settings").solve(&mut nlp);
        prop_assert_eq!(s.status, SolveStatus::Solved);
        prop_assert!(s.iterations <= 3, "{} iterations", s.iterations);
        for (a, b) in s.x.iter().zip(&reference) {
            prop_assert!((a - b).abs() <= 1e-6 * (1.0 + b.abs()), "x = {:?} vs {:?}", s.x, reference);
        }
        // The objective agrees too.
        let mut out = hybrid_to::EvalOutput::new(&nlp.dims());
        nlp.eval(&reference, &hybrid_to::EvalRequest::values(), &mut out).expect("eval");
        prop_assert!((s.objective - out.objective).abs() <= 1e-6 * (1.0 + out.objective.abs()));
    }
}
