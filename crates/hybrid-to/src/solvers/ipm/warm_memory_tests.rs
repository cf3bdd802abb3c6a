//! Warm re-solves with and without the inertia memory
//! ([`super::IpmSettings::warm_start_inertia_memory`]).

use super::{IpmSettings, IpmSolver};
use crate::nlp::{EvalError, EvalOutput, EvalRequest, Iterate, Nlp, NlpBounds, NlpDims};
use crate::SparsityPattern;

/// `min (x₀² − 1)² + x₁²`: negative curvature at `|x₀| < 1/√3`, so a start
/// there needs `δ_w > 0` in its first iteration.
struct DoubleWell;

impl Nlp for DoubleWell {
    fn dims(&self) -> NlpDims {
        let mut hessian = SparsityPattern::empty(2, 2);
        hessian.rows = vec![0, 1];
        hessian.cols = vec![0, 1];
        NlpDims {
            n: 2,
            m: 0,
            jacobian: SparsityPattern::empty(0, 2),
            hessian,
        }
    }
    fn bounds(&self, out: &mut NlpBounds) {
        *out = NlpBounds::unbounded(2, 0);
    }
    fn initial_point(&self, out: &mut Iterate) {
        *out = Iterate::primal(vec![0.1, 0.5]);
    }
    fn eval(
        &mut self,
        x: &[f64],
        r: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        let (a, b) = (x[0], x[1]);
        if r.objective {
            out.objective = (a * a - 1.0).powi(2) + b * b;
        }
        if r.gradient {
            out.gradient
                .copy_from_slice(&[4.0 * a * (a * a - 1.0), 2.0 * b]);
        }
        if let Some(h) = r.hessian {
            let s = h.objective_factor;
            out.hessian
                .copy_from_slice(&[s * (12.0 * a * a - 4.0), s * 2.0]);
        }
        Ok(())
    }
}

/// Three warm solves from the same start: solutions, iterations and
/// factorisations of each.
fn three_warm_solves(memory: bool) -> Vec<(Vec<f64>, usize, usize)> {
    let settings = IpmSettings {
        warm_start_inertia_memory: memory,
        ..IpmSettings::default()
    };
    let Ok(mut solver) = IpmSolver::new(settings) else {
        panic!("default settings are valid");
    };
    let start = Iterate {
        x: vec![0.1, 0.5],
        lambda: Some(Vec::new()),
        z_lower: None,
        z_upper: None,
    };
    (0..3)
        .map(|_| {
            let sol = solver.solve_from(&mut DoubleWell, &start);
            assert!(sol.status.is_solved(), "{:?}", sol.status);
            assert!((sol.x[0].abs() - 1.0).abs() < 1e-6 && sol.x[1].abs() < 1e-6);
            let stats = solver
                .linear_algebra_stats()
                .map_or(0, |s| s.factorizations);
            (sol.x, sol.iterations, stats)
        })
        .collect()
}

#[test]
fn the_memory_skips_the_failing_unperturbed_trial_without_changing_the_iterates() {
    let with = three_warm_solves(true);
    let without = three_warm_solves(false);
    for (k, (w, wo)) in with.iter().zip(&without).enumerate() {
        // The skipped trial had the wrong inertia and no zero pivot: the
        // correction then accepts the same δ_w, so the iterates are equal.
        assert_eq!(w.0, wo.0, "solve {k}");
        assert_eq!(w.1, wo.1, "solve {k}");
    }
    // The first solve learns, the next ones save the unperturbed trial.
    assert_eq!(with[0].2, without[0].2);
    assert_eq!(with[1].2 + 1, without[1].2);
    assert_eq!(with[2].2 + 1, without[2].2);
}
