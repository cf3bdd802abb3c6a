//! Properties of the active-set QP solver (`solvers::qp`) on random strictly
//! convex QPs with bounds and linear constraints: its solution agrees with
//! Clarabel's to 1e-6 and, solved again from its own working set, the same
//! QP takes one factorisation.

mod sqp_support;

use hybrid_to::solvers::qp::{QpStructure, QpValues};
use hybrid_to::{ActiveSetQp, ActiveSetSettings, ActiveSetStatus, SparsityPattern};
use proptest::prelude::*;
use sqp_support::random_qp::{clarabel_reference, convex_qp};
use sqp_support::DenseQp;

fn structure(qp: &DenseQp) -> QpStructure {
    let (n, m) = (qp.n, qp.m);
    let lower: Vec<(usize, usize)> = (0..n).flat_map(|r| (0..=r).map(move |c| (r, c))).collect();
    QpStructure {
        n,
        m,
        hessian: SparsityPattern {
            nrows: n,
            ncols: n,
            rows: lower.iter().map(|p| p.0).collect(),
            cols: lower.iter().map(|p| p.1).collect(),
        },
        constraints: SparsityPattern {
            nrows: m,
            ncols: n,
            rows: (0..m).flat_map(|i| std::iter::repeat_n(i, n)).collect(),
            cols: (0..m).flat_map(|_| 0..n).collect(),
        },
        bounded: (0..n)
            .map(|j| qp.bounds.x_lower[j].is_finite() || qp.bounds.x_upper[j].is_finite())
            .collect(),
    }
}

fn lower_triangle(qp: &DenseQp) -> Vec<f64> {
    let n = qp.n;
    (0..n)
        .flat_map(|r| (0..=r).map(move |c| (r, c)))
        .map(|(r, c)| qp.p[r * n + c])
        .collect()
}

/// The QP's numbers with `hessian` its lower triangle.
fn values<'a>(qp: &'a DenseQp, hessian: &'a [f64]) -> QpValues<'a> {
    QpValues {
        hessian,
        gradient: &qp.q,
        constraints: &qp.a,
        lower: &qp.bounds.g_lower,
        upper: &qp.bounds.g_upper,
        x_lower: &qp.bounds.x_lower,
        x_upper: &qp.bounds.x_upper,
    }
}

/// The primal-dual updates cycled on this QP (found by the property below) until the
/// iteration limit; the dual fallback solves it.
#[test]
fn a_qp_on_which_the_primal_dual_updates_cycle_is_solved() {
    let inf = f64::INFINITY;
    let qp = DenseQp {
        n: 2,
        m: 1,
        p: vec![0.1, 0.0, 0.0, 0.1],
        q: vec![0.6797384910634611, -1.9874855444913186],
        a: vec![-0.24825304904749035, 0.3602201771539191],
        bounds: hybrid_to::NlpBounds {
            x_lower: vec![-0.05, -inf],
            x_upper: vec![0.589406217113738, 0.3106531439627827],
            g_lower: vec![-inf],
            g_upper: vec![0.0],
        },
        x0: vec![0.0, 0.0],
    };
    let reference = clarabel_reference(&qp).expect("Clarabel solves it");
    let mut solver =
        ActiveSetQp::new(&structure(&qp), ActiveSetSettings::default()).expect("set-up");
    let hessian = lower_triangle(&qp);
    let values = values(&qp, &hessian);
    assert_eq!(solver.solve(&values), ActiveSetStatus::Solved);
    for (a, b) in solver.x().iter().zip(&reference.x) {
        assert!(
            (a - b).abs() <= 1e-6 * (1.0 + b.abs()),
            "{:?} vs {:?}",
            solver.x(),
            reference.x
        );
    }
    // Solved again from its own (optimal) working set: one factorisation.
    assert_eq!(solver.solve(&values), ActiveSetStatus::Solved);
    assert_eq!((solver.iterations(), solver.factorizations()), (1, 1));
}

proptest! {
    #[test]
    fn active_set_qp_matches_clarabel(qp in convex_qp()) {
        let Some(reference) = clarabel_reference(&qp) else {
            // Every generated QP is feasible; the rare draw that Clarabel cannot
            // solve even at 1e-9 has no reference and is replaced by another.
            return Err(TestCaseError::reject("no Clarabel reference"));
        };
        let mut solver = ActiveSetQp::new(&structure(&qp), ActiveSetSettings::default())
            .expect("set-up");
        let hessian = lower_triangle(&qp);
        let values = values(&qp, &hessian);
        prop_assert_eq!(solver.solve(&values), ActiveSetStatus::Solved, "{:?}", qp);
        prop_assert_eq!(solver.hessian_shift(), 0.0);
        for (a, b) in solver.x().iter().zip(&reference.x) {
            prop_assert!(
                (a - b).abs() <= 1e-6 * (1.0 + b.abs()),
                "x = {:?} vs Clarabel {:?} for {:?}", solver.x(), reference.x, qp
            );
        }
        // Warm: the stored working set is optimal, one factorisation.
        prop_assert_eq!(solver.solve(&values), ActiveSetStatus::Solved);
        prop_assert_eq!((solver.iterations(), solver.factorizations()), (1, 1));
    }
}
