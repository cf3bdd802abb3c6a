//! From a parsed [`ProblemExpr`] to an [`Nlp`] with exact derivatives.
//!
//! The reader's graph is evaluated once over the model's symbolic scalar
//! ([`Sx`]), which records it into the model's expression graph; the model
//! then differentiates it symbolically (exact sparse gradient, Jacobian and
//! Lagrangian Hessian) and compiles evaluation tapes. No derivative is
//! written here.

use super::expr::{BinaryOp, ExprGraph, Node, ProblemExpr, Sense, UnaryOp};
use super::NlError;
use crate::model::{self, Bounds, Problem, ProblemBuilder, Scalar, VarBlock};
use crate::nlp::{EvalError, EvalOutput, EvalRequest, Iterate, Nlp, NlpBounds, NlpDims};

/// Values of every node of `graph` at `x`, over any [`Scalar`].
///
/// With `f64` this is a second evaluator; with [`Sx`](crate::model::Sx) it
/// records the graph into the model.
pub fn eval_nodes<S: Scalar>(graph: &ExprGraph, x: &[S]) -> Vec<S> {
    let nan = S::from_f64(f64::NAN);
    let mut v: Vec<S> = Vec::with_capacity(graph.len());
    for node in graph.nodes() {
        let get = |v: &[S], id: super::NodeId| v.get(id.index()).copied().unwrap_or(nan);
        let value = match node {
            Node::Const(c) => S::from_f64(*c),
            Node::Var(j) => x.get(*j).copied().unwrap_or(nan),
            Node::Unary(op, a) => unary(*op, get(&v, *a)),
            Node::Binary(BinaryOp::Pow, a, b) => match graph.constant_value(*b) {
                Some(p) if p == p.trunc() && p.abs() <= 64.0 => get(&v, *a).powi(p as i32),
                Some(p) => get(&v, *a).powf(p),
                None => get(&v, *a).pow(get(&v, *b)),
            },
            Node::Binary(op, a, b) => binary(*op, get(&v, *a), get(&v, *b)),
            Node::Sum(terms) => {
                let mut acc = S::from_f64(0.0);
                for &t in terms {
                    acc += get(&v, t);
                }
                acc
            }
        };
        v.push(value);
    }
    v
}

fn unary<S: Scalar>(op: UnaryOp, a: S) -> S {
    match op {
        UnaryOp::Neg => -a,
        UnaryOp::Abs => a.abs(),
        UnaryOp::Sqrt => a.sqrt(),
        UnaryOp::Exp => a.exp(),
        UnaryOp::Log => a.ln(),
        UnaryOp::Log10 => a.log10(),
        UnaryOp::Sin => a.sin(),
        UnaryOp::Cos => a.cos(),
        UnaryOp::Tan => a.tan(),
        UnaryOp::Asin => a.asin(),
        UnaryOp::Acos => a.acos(),
        UnaryOp::Atan => a.atan(),
        UnaryOp::Sinh => a.sinh(),
        UnaryOp::Cosh => a.cosh(),
        UnaryOp::Tanh => a.tanh(),
        // The inverse hyperbolic functions by their logarithmic forms.
        UnaryOp::Asinh => (a + (a * a + 1.0).sqrt()).ln(),
        UnaryOp::Acosh => (a + (a * a - 1.0).sqrt()).ln(),
        UnaryOp::Atanh => ((a + 1.0) / (-a + 1.0)).ln() * 0.5,
    }
}

fn binary<S: Scalar>(op: BinaryOp, a: S, b: S) -> S {
    match op {
        BinaryOp::Add => a + b,
        BinaryOp::Sub => a - b,
        BinaryOp::Mul => a * b,
        BinaryOp::Div => a / b,
        BinaryOp::Pow => a.pow(b),
        BinaryOp::Atan2 => a.atan2(b),
    }
}

/// A parsed problem compiled by the model: an [`Nlp`] with exact sparse
/// derivatives, minimising `σ f` (`σ = -1` for a maximisation).
#[derive(Debug)]
pub struct CompiledNlp {
    problem: Problem,
    sense: Sense,
    lambda0: Option<Vec<f64>>,
}

impl CompiledNlp {
    /// Compiles `p`: the objective becomes the cost `σ f`, constraint `i`
    /// the term `p.constraint_names[i]` (or `c{i}`).
    ///
    /// # Errors
    /// [`NlError::Model`] when the model rejects the data (e.g. a lower
    /// bound above its upper bound, a non-finite start, no variables).
    pub fn new(p: &ProblemExpr) -> Result<Self, NlError> {
        if p.x0.len() != p.n || p.x_lower.len() != p.n || p.x_upper.len() != p.n {
            return Err(NlError::Invalid(format!(
                "x0 and bounds need {} entries each",
                p.n
            )));
        }
        let graph = model::ExprGraph::new();
        let mut b = ProblemBuilder::new(&graph);
        let block = b.add_block(
            VarBlock::new("x", p.n)
                .with_bounds(p.x_lower.clone(), p.x_upper.clone())
                .with_initial(p.x0.clone()),
        )?;
        let vars = b.block_vars(block)?;
        let xs = b.sx_vars(&vars)?;
        let values = eval_nodes(&p.graph, &xs);
        let node = |id: super::NodeId| {
            values
                .get(id.index())
                .copied()
                .ok_or_else(|| NlError::Invalid(format!("node {} does not exist", id.0)))
        };
        let f = node(p.objective)?;
        let f = match p.sense {
            Sense::Minimize => f,
            Sense::Maximize => -f,
        };
        b.add_cost_expr("objective", f)?;
        for (i, c) in p.constraints.iter().enumerate() {
            let name = p
                .constraint_names
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("c{i}"));
            b.add_constraint_expr(
                &name,
                &[node(c.body)?],
                Bounds::new(vec![c.lower], vec![c.upper]),
            )?;
        }
        let problem = b.build()?;
        let lambda0 = match &p.lambda0 {
            Some(l) if l.len() == p.m() => Some(l.clone()),
            Some(l) => {
                return Err(NlError::Invalid(format!(
                    "{} initial multipliers for {} constraints",
                    l.len(),
                    p.m()
                )))
            }
            None => None,
        };
        Ok(Self {
            problem,
            sense: p.sense,
            lambda0,
        })
    }

    /// `σ`: `1` when minimising, `-1` when the original problem maximises.
    pub fn objective_sign(&self) -> f64 {
        match self.sense {
            Sense::Minimize => 1.0,
            Sense::Maximize => -1.0,
        }
    }

    /// The original problem's sense.
    pub fn sense(&self) -> Sense {
        self.sense
    }

    /// The compiled model.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }
}

impl Nlp for CompiledNlp {
    fn dims(&self) -> NlpDims {
        self.problem.dims()
    }

    fn bounds(&self, out: &mut NlpBounds) {
        self.problem.bounds(out);
    }

    fn initial_point(&self, out: &mut Iterate) {
        self.problem.initial_point(out);
        if out.lambda.is_none() {
            out.lambda.clone_from(&self.lambda0);
        }
    }

    fn eval(
        &mut self,
        x: &[f64],
        request: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        self.problem.eval(x, request, out)
    }
}
