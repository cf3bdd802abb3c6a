//! Property: on random strictly convex QPs with bounds and linear
//! constraints, the SQP solver agrees with Clarabel solving the QP directly,
//! in one or few iterations.

mod sqp_support;

use hybrid_to::{Nlp, SolveStatus, SqpSettings, SqpSolver};
use proptest::prelude::*;
use sqp_support::random_qp::{clarabel_reference, convex_qp};

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn sqp_matches_clarabel_on_convex_qps(qp in convex_qp()) {
        let Some(reference) = clarabel_reference(&qp).map(|r| r.x) else {
            // Every generated QP is feasible; the rare draw that Clarabel cannot
            // solve even at 1e-9 has no reference and is replaced by another.
            return Err(TestCaseError::reject("no Clarabel reference"));
        };
        let mut nlp = qp.clone();
        let s = SqpSolver::new(SqpSettings::default()).expect("settings").solve(&mut nlp);
        prop_assert_eq!(s.status, SolveStatus::Solved);
        prop_assert!(s.iterations <= 3, "{} iterations", s.iterations);
        // Both stop at KKT residuals near 1e-8; the generator's curvature goes down to
        // 0.1, so the minimisers may differ by ~1e-7 / 0.1 = 1e-6 (seen: 1.3e-6 on 0.32):
        // x is compared to 1e-5, the objective below to 1e-6.
        for (a, b) in s.x.iter().zip(&reference) {
            prop_assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "x = {:?} vs {:?}", s.x, reference);
        }
        // The objective agrees too.
        let mut out = hybrid_to::EvalOutput::new(&nlp.dims());
        nlp.eval(&reference, &hybrid_to::EvalRequest::values(), &mut out).expect("eval");
        prop_assert!((s.objective - out.objective).abs() <= 1e-6 * (1.0 + out.objective.abs()));
    }
}
