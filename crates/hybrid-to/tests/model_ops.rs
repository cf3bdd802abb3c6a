//! Every operation the `Scalar` trait offers: the tape's values agree with
//! plain `f64` evaluation, and its gradient, Jacobian and Hessian agree with
//! finite differences, at random points in each operation's domain.
use hybrid_to::derivative_check::{check_derivatives, DerivativeCheckSettings};
use hybrid_to::model::{Bounds, ExprGraph, Problem, ProblemBuilder, Scalar, Term, VarBlock};
use hybrid_to::{EvalOutput, EvalRequest, Nlp};
use proptest::prelude::*;

/// One operation under test, applied to two inputs.
#[derive(Debug, Clone, Copy)]
enum Case {
    Add,
    Sub,
    Mul,
    Div,
    Neg,
    AddConst,
    SubConst,
    MulConst,
    DivConst,
    Powi(i32),
    Powf(f64),
    Pow,
    Sqrt,
    Exp,
    Ln,
    Log10,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Atan2,
    Sinh,
    Cosh,
    Tanh,
    Abs,
    Square,
    Assign,
}

const CASES: [Case; 33] = [
    Case::Add,
    Case::Sub,
    Case::Mul,
    Case::Div,
    Case::Neg,
    Case::AddConst,
    Case::SubConst,
    Case::MulConst,
    Case::DivConst,
    Case::Powi(-3),
    Case::Powi(-1),
    Case::Powi(2),
    Case::Powi(3),
    Case::Powi(5),
    Case::Powf(1.7),
    Case::Powf(-0.6),
    Case::Powf(0.5),
    Case::Pow,
    Case::Sqrt,
    Case::Exp,
    Case::Ln,
    Case::Log10,
    Case::Sin,
    Case::Cos,
    Case::Tan,
    Case::Asin,
    Case::Acos,
    Case::Atan,
    Case::Atan2,
    Case::Sinh,
    Case::Cosh,
    Case::Tanh,
    Case::Abs,
];

impl Case {
    /// Maps `(s, t) ∈ [0, 1]²` into the operation's domain (away from
    /// singularities and kinks).
    fn point(self, s: f64, t: f64) -> [f64; 2] {
        let lerp = |a: f64, b: f64, u: f64| a + (b - a) * u;
        let x = match self {
            Self::Powf(_) | Self::Pow | Self::Sqrt | Self::Ln | Self::Log10 => lerp(0.2, 3.0, s),
            Self::Asin | Self::Acos => lerp(-0.85, 0.85, s),
            Self::Tan => lerp(-1.2, 1.2, s),
            Self::Abs | Self::Powi(_) | Self::Div => {
                let m = lerp(0.3, 2.0, s);
                if t > 0.5 {
                    m
                } else {
                    -m
                }
            }
            _ => lerp(-2.0, 2.0, s),
        };
        let y = match self {
            Self::Div | Self::Atan2 => lerp(0.4, 2.0, t),
            _ => lerp(-1.5, 1.5, t),
        };
        [x, y]
    }

    fn apply<S: Scalar>(self, x: S, y: S) -> S {
        match self {
            Self::Add => x + y,
            Self::Sub => x - y,
            Self::Mul => x * y,
            Self::Div => y / x,
            Self::Neg => -x * y,
            Self::AddConst => (x + 2.5) * y,
            Self::SubConst => (x - 2.5) * y,
            Self::MulConst => x * 3.0 * y,
            Self::DivConst => x / 4.0 * y,
            Self::Powi(n) => x.powi(n) * y,
            Self::Powf(p) => x.powf(p) * y,
            Self::Pow => x.pow(y),
            Self::Sqrt => x.sqrt() * y,
            Self::Exp => (x * y).exp(),
            Self::Ln => x.ln() * y,
            Self::Log10 => x.log10() * y,
            Self::Sin => (x * y).sin(),
            Self::Cos => (x * y).cos(),
            Self::Tan => x.tan() * y,
            Self::Asin => x.asin() * y,
            Self::Acos => x.acos() * y,
            Self::Atan => (x * y).atan(),
            Self::Atan2 => x.atan2(y),
            Self::Sinh => x.sinh() * y,
            Self::Cosh => x.cosh() * y,
            Self::Tanh => (x * y).tanh(),
            Self::Abs => x.abs() * y,
            Self::Square => x.square() * y,
            Self::Assign => {
                let mut z = x;
                z += y;
                z *= x;
                z -= 1.5;
                z /= 2.0;
                z *= 3.0;
                z += 0.5;
                z -= y;
                z /= y + 3.0;
                z
            }
        }
    }
}

/// `[op(x, y) (x + y)]` as cost, `[op(x, y), op(x, y)² y]` as constraints.
struct OpTerm {
    case: Case,
    cost: bool,
}

impl Term for OpTerm {
    fn n_inputs(&self) -> usize {
        2
    }
    fn dim(&self) -> usize {
        if self.cost {
            1
        } else {
            2
        }
    }
    fn eval<S: Scalar>(&self, x: &[S], out: &mut [S]) {
        let v = self.case.apply(x[0], x[1]);
        if self.cost {
            out[0] = v * (x[0] + x[1]);
        } else {
            out[0] = v;
            out[1] = v.square() * x[1];
        }
    }
}

fn build(case: Case) -> Problem {
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let block = b.add_block(VarBlock::new("xy", 2)).expect("block");
    let vars = b.block_vars(block).expect("vars");
    b.add_cost("cost", &vars, &OpTerm { case, cost: true })
        .expect("cost");
    b.add_constraint(
        "constraint",
        &vars,
        &OpTerm { case, cost: false },
        Bounds::zero(2),
    )
    .expect("constraint");
    b.build().expect("build")
}

fn check(case: Case, s: f64, t: f64) -> Result<(), TestCaseError> {
    let mut problem = build(case);
    let x = case.point(s, t);
    let mut out = EvalOutput::new(&problem.dims());
    problem
        .eval(&x, &EvalRequest::values(), &mut out)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let mut direct = [0.0; 2];
    OpTerm { case, cost: false }.eval(&x, &mut direct);
    let mut cost = [0.0];
    OpTerm { case, cost: true }.eval(&x, &mut cost);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
    prop_assert!(
        close(out.objective, cost[0]),
        "{case:?} cost {} vs {}",
        out.objective,
        cost[0]
    );
    prop_assert!(close(out.constraints[0], direct[0]), "{case:?} g0");
    prop_assert!(close(out.constraints[1], direct[1]), "{case:?} g1");
    let report = check_derivatives(&mut problem, &x, &DerivativeCheckSettings::default())
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert!(report.passed, "{case:?} at {x:?}: {report:#?}");
    Ok(())
}

proptest! {
    #[test]
    fn every_op_matches_f64_and_finite_differences(s in 0.0f64..1.0, t in 0.0f64..1.0) {
        for case in CASES.iter().copied().chain([Case::Square, Case::Assign]) {
            check(case, s, t)?;
        }
    }
}

#[test]
fn constant_only_term_folds_to_constant() {
    let graph = ExprGraph::new();
    let mut b = ProblemBuilder::new(&graph);
    let block = b.add_block(VarBlock::new("x", 1)).expect("block");
    let v = b.block_vars(block).expect("vars");
    b.add_cost_fn("constant", &v, 1, |_, out| {
        out[0] = hybrid_to::model::Sx::constant(2.0).sqrt() * 3.0;
    })
    .expect("cost");
    let mut p = b.build().expect("build");
    let mut out = EvalOutput::new(&p.dims());
    p.eval(&[0.3], &EvalRequest::first_order(), &mut out)
        .expect("eval");
    assert!((out.objective - 3.0 * 2f64.sqrt()).abs() < 1e-15);
    assert_eq!(out.gradient, vec![0.0]);
    assert_eq!(p.dims().hessian.nnz(), 0);
}
