//! Random QPs for the property tests (shared by the SQP and IPM tests) and
//! Clarabel as the independent reference on them.

use super::DenseQp;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use hybrid_to::NlpBounds;
use proptest::prelude::*;

/// Bounds of one kind around `centre`: 0 free, 1 lower, 2 upper, 3 both
/// (an equality when `eq_ok` and the lower offset is tiny).
fn place(kind: u8, centre: f64, lo: f64, hi: f64, eq_ok: bool) -> (f64, f64) {
    match kind {
        1 => (centre - lo, f64::INFINITY),
        2 => (f64::NEG_INFINITY, centre + hi),
        3 if eq_ok && lo < 0.2 => (centre, centre),
        3 => (centre - lo, centre + hi),
        _ => (f64::NEG_INFINITY, f64::INFINITY),
    }
}

/// What a random QP is made of.
#[derive(Debug, Clone, Copy)]
pub enum Curvature {
    /// `P = M Mᵀ + 0.1 I` (strictly convex).
    StrictlyConvex,
    /// `P = (M + Mᵀ)/2`, possibly indefinite; every variable gets a finite
    /// box so that a minimum exists.
    Indefinite,
}

/// A random QP `min ½xᵀPx + qᵀx` with bounds and linear constraints built
/// around a known feasible point (returned as the problem's `x0` is *not*
/// that point: the start is random too). Returns the QP and the feasible point.
pub fn random_qp(curvature: Curvature) -> impl Strategy<Value = (DenseQp, Vec<f64>)> {
    (2usize..7, 0usize..5).prop_flat_map(move |(n, m)| {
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
                let mut p = vec![0.0; n * n];
                for i in 0..n {
                    for j in 0..n {
                        p[i * n + j] = match curvature {
                            Curvature::StrictlyConvex => {
                                (0..n).map(|k| mm[i * n + k] * mm[j * n + k]).sum::<f64>()
                                    + if i == j { 0.1 } else { 0.0 }
                            }
                            Curvature::Indefinite => 0.5 * (mm[i * n + j] + mm[j * n + i]),
                        };
                    }
                }
                let mut bounds = NlpBounds::unbounded(n, m);
                for i in 0..m {
                    let ax: f64 = (0..n).map(|j| a[i * n + j] * feasible[j]).sum();
                    let (k, lo, hi) = gkind[i];
                    (bounds.g_lower[i], bounds.g_upper[i]) = place(k, ax, lo, hi, m <= n);
                }
                for j in 0..n {
                    let (k, lo, hi) = xkind[j];
                    let k = match curvature {
                        Curvature::StrictlyConvex => k,
                        Curvature::Indefinite => 3,
                    };
                    (bounds.x_lower[j], bounds.x_upper[j]) =
                        place(k, feasible[j], 0.05 + lo, 0.05 + hi, false);
                }
                let qp = DenseQp {
                    n,
                    m,
                    p,
                    q,
                    a,
                    bounds,
                    x0,
                };
                (qp, feasible)
            })
    })
}

/// A random strictly convex QP with a known feasible point.
pub fn convex_qp() -> impl Strategy<Value = DenseQp> {
    random_qp(Curvature::StrictlyConvex).prop_map(|(qp, _)| qp)
}

/// A random convex QP whose constraints contain a contradictory pair
/// `aᵀx ≥ b + gap` and `aᵀx ≤ b` (the first constraint duplicated).
pub fn contradictory_qp() -> impl Strategy<Value = DenseQp> {
    (
        random_qp(Curvature::StrictlyConvex),
        0.1..2.0_f64,
        -1.0..1.0_f64,
    )
        .prop_map(|((mut qp, _), gap, b)| {
            let n = qp.n;
            let row: Vec<f64> = (0..n).map(|j| if j == 0 { 1.0 } else { 0.5 }).collect();
            for (lower, upper) in [(b + gap, f64::INFINITY), (f64::NEG_INFINITY, b)] {
                qp.a.extend_from_slice(&row);
                qp.bounds.g_lower.push(lower);
                qp.bounds.g_upper.push(upper);
                qp.m += 1;
            }
            qp
        })
}

/// Clarabel's primal-dual solution of a QP: `x` and the multipliers of the
/// linear constraints in the NLP convention (`∇f + Aᵀλ − z_l + z_u = 0`).
#[derive(Debug, Clone)]
pub struct Reference {
    /// Primal solution.
    pub x: Vec<f64>,
    /// Constraint multipliers.
    pub lambda: Vec<f64>,
}

/// Clarabel on the QP directly (its own cone form, written independently of
/// the solvers under test); `None` unless Clarabel reports `Solved`.
pub fn clarabel_reference(qp: &DenseQp) -> Option<Reference> {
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
    // Rows: equalities, then ≤ rows (sign-adjusted); each remembers its
    // constraint (None for a bound) and sign.
    type Row = (Vec<f64>, f64, Option<usize>, f64);
    let mut eq: Vec<Row> = Vec::new();
    let mut ineq: Vec<Row> = Vec::new();
    let mut add = |row: Vec<f64>, l: f64, u: f64, owner: Option<usize>| {
        if l == u {
            eq.push((row, l, owner, 1.0));
        } else {
            if u.is_finite() {
                ineq.push((row.clone(), u, owner, 1.0));
            }
            if l.is_finite() {
                ineq.push((row.iter().map(|v| -v).collect(), -l, owner, -1.0));
            }
        }
    };
    for i in 0..qp.m {
        add(
            qp.a[i * n..(i + 1) * n].to_vec(),
            qp.bounds.g_lower[i],
            qp.bounds.g_upper[i],
            Some(i),
        );
    }
    for j in 0..n {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        add(e, qp.bounds.x_lower[j], qp.bounds.x_upper[j], None);
    }
    let rows: Vec<Row> = eq.iter().cloned().chain(ineq.iter().cloned()).collect();
    let mut a_trip = (Vec::new(), Vec::new(), Vec::new());
    for (r, (row, ..)) in rows.iter().enumerate() {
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
    // Tight tolerances first; a random QP that Clarabel cannot close that far (rare,
    // ill-conditioned draws) gets a second try at 1e-9, still well inside the tests'
    // 1e-6 comparisons, before the case is declared without a reference.
    let mut solved = None;
    for tol in [1e-11, 1e-9] {
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: tol,
            tol_gap_rel: tol,
            tol_feas: tol,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p, &qp.q, &a, &b, &cones, settings).ok()?;
        solver.solve();
        if matches!(solver.solution.status, SolverStatus::Solved) {
            solved = Some(solver);
            break;
        }
    }
    let solver = solved?;
    let mut lambda = vec![0.0; qp.m];
    for (row, &z) in rows.iter().zip(&solver.solution.z) {
        if let Some(i) = row.2 {
            lambda[i] += row.3 * z;
        }
    }
    Some(Reference {
        x: solver.solution.x.clone(),
        lambda,
    })
}
