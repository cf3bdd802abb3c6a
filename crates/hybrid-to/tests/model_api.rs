//! The model API: construction errors, CSE, exact sparsity, non-finite
//! reports naming the term, custom terms and the expression-level API.
use hybrid_to::derivative_check::{check_derivatives, DerivativeCheckSettings};
use hybrid_to::model::{
    Bounds, CustomTerm, ExprGraph, ModelError, ProblemBuilder, Scalar, Term, VarBlock,
};
use hybrid_to::problems::hanging_chain;
use hybrid_to::problems::hanging_chain::ChainSegment;
use hybrid_to::{EvalError, EvalOutput, EvalRequest, HessianRequest, Nlp};

#[test]
fn block_errors_are_typed() {
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    assert!(matches!(
        b.add_block(VarBlock::new("empty", 0)),
        Err(ModelError::Empty { .. })
    ));
    let bad = VarBlock::new("q", 2).with_bounds(vec![0.0], vec![1.0, 1.0]);
    assert!(matches!(
        b.add_block(bad),
        Err(ModelError::WrongLength { .. })
    ));
    let bad = VarBlock::new("q", 2).with_bounds(vec![0.0, 2.0], vec![1.0, 1.0]);
    assert!(matches!(
        b.add_block(bad),
        Err(ModelError::InvalidBounds { index: 1, .. })
    ));
    let bad = VarBlock::new("q", 1).with_uniform_bounds(f64::NAN, 1.0);
    assert!(matches!(
        b.add_block(bad),
        Err(ModelError::InvalidBounds { .. })
    ));
    let bad = VarBlock::new("q", 2).with_initial(vec![0.0, f64::INFINITY]);
    assert!(matches!(
        b.add_block(bad),
        Err(ModelError::NonFiniteInitial { index: 1, .. })
    ));
    let bad = VarBlock::new("q", 2).with_initial(vec![0.0]);
    assert!(matches!(
        b.add_block(bad),
        Err(ModelError::WrongLength { .. })
    ));
    let q = b.add_block(VarBlock::new("q", 3)).expect("valid block");
    assert!(matches!(
        b.var(q, 3),
        Err(ModelError::IndexOutOfRange {
            index: 3,
            len: 3,
            ..
        })
    ));
    assert!(matches!(
        b.vars(q, 1..4),
        Err(ModelError::IndexOutOfRange { .. })
    ));
    assert_eq!(b.var(q, 2).map(|v| v.index()), Ok(2));
    assert_eq!(b.block_range(q), Ok(0..3));
}

#[test]
fn term_errors_are_typed() {
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let q = b.add_block(VarBlock::new("q", 8)).expect("block");
    let v = b.block_vars(q).expect("vars");
    let seg = ChainSegment { h: 0.1 };
    // Wrong number of variables for the term.
    let err = b.add_constraint("short", &v[..7], &seg, Bounds::zero(3));
    assert!(
        matches!(err, Err(ModelError::WrongLength { .. })),
        "{err:?}"
    );
    // Wrong number of bound rows.
    let err = b.add_constraint("rows", &v, &seg, Bounds::zero(2));
    assert!(
        matches!(err, Err(ModelError::WrongLength { .. })),
        "{err:?}"
    );
    let err = b.add_constraint("inverted", &v, &seg, Bounds::uniform(3, 1.0, 0.0));
    assert!(
        matches!(err, Err(ModelError::InvalidBounds { .. })),
        "{err:?}"
    );
    // A variable of a bigger builder.
    let graph2 = ExprGraph::new();
    let mut other = ProblemBuilder::new(&graph2);
    let big = other.add_block(VarBlock::new("big", 20)).expect("block");
    let far = other.var(big, 15).expect("var");
    let err = b.add_cost_fn("far", &[far], 1, |x, out| out[0] = x[0]);
    assert!(
        matches!(err, Err(ModelError::UnknownVariable { index: 15, .. })),
        "{err:?}"
    );
    let err = b.add_cost_fn("none", &v, 0, |_, _| {});
    assert!(matches!(err, Err(ModelError::Empty { .. })), "{err:?}");
    assert!(matches!(hanging_chain(0), Err(ModelError::Empty { .. })));
}

#[test]
fn expressions_of_another_graph_are_rejected() {
    let g1 = ExprGraph::new();
    let g2 = ExprGraph::new();
    let mut b1 = ProblemBuilder::new(&g1);
    let mut b2 = ProblemBuilder::new(&g2);
    let x1 = b1.add_block(VarBlock::new("x", 1)).expect("block");
    let x2 = b2.add_block(VarBlock::new("x", 1)).expect("block");
    let e1 = b1.sx(b1.var(x1, 0).expect("var")).expect("sx");
    let e2 = b2.sx(b2.var(x2, 0).expect("var")).expect("sx");
    let err = b1.add_cost_expr("mixed", e1 * e2);
    assert!(
        matches!(err, Err(ModelError::ForeignExpression { .. })),
        "{err:?}"
    );
    assert!(matches!(
        b2.build(),
        Err(ModelError::ForeignExpression { .. })
    ));
}

fn arc<S: Scalar>(x: S) -> S {
    (x.square() + 1.0).sqrt()
}

#[test]
fn identical_terms_share_every_node() {
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let q = b.add_block(VarBlock::new("q", 8)).expect("block");
    let v = b.block_vars(q).expect("vars");
    let seg = ChainSegment { h: 0.1 };
    b.add_constraint("first", &v, &seg, Bounds::zero(3))
        .expect("first");
    let after_first = graph.len();
    b.add_constraint("second", &v, &seg, Bounds::zero(3))
        .expect("second");
    assert_eq!(
        graph.len(),
        after_first,
        "re-recording the same term must add no node"
    );
    // A sub-expression shared between terms: sqrt(1 + u²) at the joint of two segments.
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let q = b.add_block(VarBlock::new("u", 2)).expect("block");
    let u = b.block_vars(q).expect("vars");
    b.add_cost_fn("a", &u[..1], 1, |x, out| out[0] = arc(x[0]))
        .expect("a");
    let before = graph.len();
    b.add_cost_fn("b", &u[..1], 1, |x, out| out[0] = arc(x[0]) * 2.0)
        .expect("b");
    assert_eq!(
        graph.len(),
        before + 2,
        "only the constant 2 and the product are new"
    );
}

#[test]
fn structural_entries_are_nonzero_at_generic_points() {
    let mut chain = hanging_chain(12).expect("chain");
    let dims = chain.dims();
    let x: Vec<f64> = (0..dims.n)
        .map(|i| 0.3 + 0.37 * ((i * 7 % 11) as f64))
        .collect();
    let lambda: Vec<f64> = (0..dims.m).map(|i| 0.5 + (i % 5) as f64).collect();
    let mut out = EvalOutput::new(&dims);
    let req = EvalRequest {
        hessian: Some(HessianRequest {
            objective_factor: 1.0,
            lambda: &lambda,
        }),
        ..EvalRequest::first_order()
    };
    chain.eval(&x, &req, &mut out).expect("eval");
    assert!(
        out.jacobian.iter().all(|&v| v != 0.0),
        "no structural zero in J"
    );
    assert!(
        out.hessian.iter().all(|&v| v != 0.0),
        "no structural zero in H"
    );
    // And nothing is missing: the checker finds no entry outside the structure.
    let report =
        check_derivatives(&mut chain, &x, &DerivativeCheckSettings::default()).expect("check");
    assert!(
        report.passed && report.worst.iter().all(|e| e.in_structure),
        "{report:#?}"
    );
}

struct LogBarrier;
impl Term for LogBarrier {
    fn n_inputs(&self) -> usize {
        1
    }
    fn dim(&self) -> usize {
        1
    }
    fn eval<S: Scalar>(&self, x: &[S], out: &mut [S]) {
        out[0] = -x[0].ln();
    }
}

#[test]
fn non_finite_values_name_the_term_and_point() {
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let q = b.add_block(VarBlock::new("q", 2)).expect("block");
    let v = b.block_vars(q).expect("vars");
    b.add_cost_fn("quadratic", &v, 1, |x, out| {
        out[0] = x[0].square() + x[1].square()
    })
    .expect("quadratic");
    b.add_cost("log barrier", &v[1..], &LogBarrier)
        .expect("barrier");
    b.add_constraint_fn("root", &v[..1], Bounds::uniform(1, 0.0, 4.0), |x, out| {
        out[0] = x[0].sqrt()
    })
    .expect("root");
    let mut p = b.build().expect("build");
    let mut out = EvalOutput::new(&p.dims());
    match p.eval(&[1.0, -1.0], &EvalRequest::values(), &mut out) {
        Err(EvalError::NonFinite { term, quantity, x }) => {
            assert_eq!(term, "log barrier");
            assert_eq!(quantity, "value");
            assert_eq!(x, vec![1.0, -1.0]);
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    // sqrt is finite at 0 but its derivative is not: the Jacobian is blamed.
    match p.eval(&[0.0, 1.0], &EvalRequest::first_order(), &mut out) {
        Err(EvalError::NonFinite { term, quantity, .. }) => {
            assert_eq!(term, "root");
            assert_eq!(quantity, "jacobian");
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    assert!(p
        .eval(&[1.0, 1.0], &EvalRequest::first_order(), &mut out)
        .is_ok());
    assert!(matches!(
        p.eval(&[1.0], &EvalRequest::values(), &mut out),
        Err(EvalError::WrongLength {
            expected: 2,
            got: 1
        })
    ));
}

/// `(a - x)² + 10 (y - x²)²` with hand-written derivatives.
struct Rosenbrock;
impl CustomTerm for Rosenbrock {
    fn dim(&self) -> usize {
        1
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1)]
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 0), (1, 1)]
    }
    fn value(&mut self, x: &[f64], out: &mut [f64]) -> Result<(), String> {
        out[0] = (1.0 - x[0]).powi(2) + 10.0 * (x[1] - x[0] * x[0]).powi(2);
        Ok(())
    }
    fn jacobian(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), String> {
        let r = x[1] - x[0] * x[0];
        v[0] = -2.0 * (1.0 - x[0]) - 40.0 * x[0] * r;
        v[1] = 20.0 * r;
        Ok(())
    }
    fn hessian(&mut self, x: &[f64], w: &[f64], v: &mut [f64]) -> Result<(), String> {
        let r = x[1] - x[0] * x[0];
        v[0] = w[0] * (2.0 - 40.0 * r + 80.0 * x[0] * x[0]);
        v[1] = w[0] * (-40.0 * x[0]);
        v[2] = w[0] * 20.0;
        Ok(())
    }
}

#[test]
fn custom_terms_mix_with_recorded_terms() {
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let q = b
        .add_block(VarBlock::new("q", 3).with_initial(vec![0.5, -0.3, 1.2]))
        .expect("block");
    let v = b.block_vars(q).expect("vars");
    b.add_custom_cost("rosenbrock", &v[..2], Box::new(Rosenbrock))
        .expect("cost");
    b.add_custom_constraint(
        "rosenbrock row",
        &[v[2], v[0]],
        Box::new(Rosenbrock),
        Bounds::zero(1),
    )
    .expect("row");
    // The same variable twice: the off-diagonal entry lands on the diagonal.
    b.add_custom_constraint(
        "doubled",
        &[v[1], v[1]],
        Box::new(Rosenbrock),
        Bounds::zero(1),
    )
    .expect("doubled");
    b.add_constraint_fn("recorded", &v, Bounds::zero(1), |x, out| {
        out[0] = x[0] * x[1] * x[2]
    })
    .expect("recorded");
    let mut p = b.build().expect("build");
    let report = check_derivatives(
        &mut p,
        &[0.5, -0.3, 1.2],
        &DerivativeCheckSettings::default(),
    )
    .expect("check");
    assert!(report.passed, "{report:#?}");
    // Bad custom structures are typed errors.
    struct Bad;
    impl CustomTerm for Bad {
        fn dim(&self) -> usize {
            1
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 5)]
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 1)]
        }
        fn value(&mut self, _: &[f64], _: &mut [f64]) -> Result<(), String> {
            Err("never".into())
        }
        fn jacobian(&mut self, _: &[f64], _: &mut [f64]) -> Result<(), String> {
            Err("never".into())
        }
        fn hessian(&mut self, _: &[f64], _: &[f64], _: &mut [f64]) -> Result<(), String> {
            Err("never".into())
        }
    }
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let q = b.add_block(VarBlock::new("q", 2)).expect("block");
    let v = b.block_vars(q).expect("vars");
    let err = b.add_custom_cost("bad", &v, Box::new(Bad));
    assert!(
        matches!(err, Err(ModelError::InvalidStructure { .. })),
        "{err:?}"
    );
}

#[test]
fn custom_term_failures_are_reported() {
    struct Failing;
    impl CustomTerm for Failing {
        fn dim(&self) -> usize {
            1
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 0)]
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            Vec::new()
        }
        fn value(&mut self, x: &[f64], out: &mut [f64]) -> Result<(), String> {
            if x[0] < 0.0 {
                return Err("negative input".into());
            }
            out[0] = if x[0] > 10.0 { f64::NAN } else { x[0] };
            Ok(())
        }
        fn jacobian(&mut self, _: &[f64], v: &mut [f64]) -> Result<(), String> {
            v[0] = 1.0;
            Ok(())
        }
        fn hessian(&mut self, _: &[f64], _: &[f64], _: &mut [f64]) -> Result<(), String> {
            Ok(())
        }
    }
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let q = b.add_block(VarBlock::new("q", 1)).expect("block");
    let v = b.block_vars(q).expect("vars");
    b.add_custom_constraint("table", &v, Box::new(Failing), Bounds::zero(1))
        .expect("custom");
    let mut p = b.build().expect("build");
    let mut out = EvalOutput::new(&p.dims());
    let err = p.eval(&[-1.0], &EvalRequest::values(), &mut out);
    assert!(
        matches!(&err, Err(EvalError::User { term, .. }) if term == "table"),
        "{err:?}"
    );
    let err = p.eval(&[11.0], &EvalRequest::values(), &mut out);
    assert!(
        matches!(&err, Err(EvalError::NonFinite { term, .. }) if term == "table"),
        "{err:?}"
    );
}

#[test]
fn expression_level_api_builds_hs071() {
    // HS071: min x1 x4 (x1 + x2 + x3) + x3, s.t. x1x2x3x4 ≥ 25, Σ x² = 40.
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let q = b
        .add_block(
            VarBlock::new("x", 4)
                .with_uniform_bounds(1.0, 5.0)
                .with_initial(vec![1.0, 5.0, 5.0, 1.0]),
        )
        .expect("block");
    let vars = b.block_vars(q).expect("vars");
    let x = b.sx_vars(&vars).expect("sx");
    b.add_cost_expr("objective", x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
        .expect("f");
    b.add_constraint_expr(
        "hs071",
        &[
            x[0] * x[1] * x[2] * x[3],
            x.iter().fold(graph.constant(0.0), |s, &v| s + v.square()),
        ],
        Bounds::new(vec![25.0, 40.0], vec![f64::INFINITY, 40.0]),
    )
    .expect("g");
    let mut p = b.build().expect("build");
    let x0 = [1.0, 5.0, 5.0, 1.0];
    let mut out = EvalOutput::new(&p.dims());
    p.eval(&x0, &EvalRequest::first_order(), &mut out)
        .expect("eval");
    assert!((out.objective - 16.0).abs() < 1e-14);
    assert_eq!(out.constraints, vec![25.0, 52.0]);
    assert_eq!(out.gradient, vec![12.0, 1.0, 2.0, 11.0]);
    assert_eq!(p.dims().jacobian.nnz(), 8);
    assert_eq!(p.dims().hessian.nnz(), 10, "dense lower triangle of 4 x 4");
    let report =
        check_derivatives(&mut p, &x0, &DerivativeCheckSettings::default()).expect("check");
    assert!(report.passed, "{report:#?}");
}
