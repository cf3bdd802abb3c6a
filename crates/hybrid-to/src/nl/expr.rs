//! A small expression graph: the common target of the problem readers.
//!
//! Readers (the `.nl` reader, the Hock-Schittkowski text parser) build their
//! problems into an [`ExprGraph`]: a directed acyclic graph of constants,
//! variables, unary and binary operations and n-ary sums, stored in an arena
//! where every node's children come before it. Shared sub-expressions (AMPL's
//! defined variables, the definitions of a Hock-Schittkowski problem) are
//! shared nodes, so nothing is duplicated.
//!
//! The graph knows how to evaluate itself in `f64` (so a reader is testable
//! on its own); derivatives come from converting it into the crate's model.

use serde::{Deserialize, Serialize};

/// Index of a node in an [`ExprGraph`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct NodeId(pub u32);

impl NodeId {
    /// The node's position in the arena.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Functions of one argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum UnaryOp {
    /// `-a`.
    Neg,
    /// `|a|`.
    Abs,
    /// `√a`.
    Sqrt,
    /// `eᵃ`.
    Exp,
    /// Natural logarithm.
    Log,
    /// Base-10 logarithm.
    Log10,
    /// Sine (radians).
    Sin,
    /// Cosine (radians).
    Cos,
    /// Tangent (radians).
    Tan,
    /// Arc sine.
    Asin,
    /// Arc cosine.
    Acos,
    /// Arc tangent.
    Atan,
    /// Hyperbolic sine.
    Sinh,
    /// Hyperbolic cosine.
    Cosh,
    /// Hyperbolic tangent.
    Tanh,
    /// Inverse hyperbolic sine.
    Asinh,
    /// Inverse hyperbolic cosine.
    Acosh,
    /// Inverse hyperbolic tangent.
    Atanh,
}

impl UnaryOp {
    /// Applies the function to an `f64`.
    pub fn apply(self, a: f64) -> f64 {
        match self {
            Self::Neg => -a,
            Self::Abs => a.abs(),
            Self::Sqrt => a.sqrt(),
            Self::Exp => a.exp(),
            Self::Log => a.ln(),
            Self::Log10 => a.log10(),
            Self::Sin => a.sin(),
            Self::Cos => a.cos(),
            Self::Tan => a.tan(),
            Self::Asin => a.asin(),
            Self::Acos => a.acos(),
            Self::Atan => a.atan(),
            Self::Sinh => a.sinh(),
            Self::Cosh => a.cosh(),
            Self::Tanh => a.tanh(),
            Self::Asinh => a.asinh(),
            Self::Acosh => a.acosh(),
            Self::Atanh => a.atanh(),
        }
    }

    /// The function of a lowercase name (`"sin"`, `"log10"`, …), if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "abs" => Self::Abs,
            "sqrt" => Self::Sqrt,
            "exp" => Self::Exp,
            "log" | "ln" => Self::Log,
            "log10" => Self::Log10,
            "sin" => Self::Sin,
            "cos" => Self::Cos,
            "tan" => Self::Tan,
            "asin" => Self::Asin,
            "acos" => Self::Acos,
            "atan" => Self::Atan,
            "sinh" => Self::Sinh,
            "cosh" => Self::Cosh,
            "tanh" => Self::Tanh,
            "asinh" => Self::Asinh,
            "acosh" => Self::Acosh,
            "atanh" => Self::Atanh,
            _ => return None,
        })
    }
}

/// Functions of two arguments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum BinaryOp {
    /// `a + b`.
    Add,
    /// `a - b`.
    Sub,
    /// `a · b`.
    Mul,
    /// `a / b`.
    Div,
    /// `aᵇ` (real power).
    Pow,
    /// `atan2(a, b)`: the angle of the point `(b, a)`.
    Atan2,
}

impl BinaryOp {
    /// Applies the function to two `f64`s.
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Self::Add => a + b,
            Self::Sub => a - b,
            Self::Mul => a * b,
            Self::Div => a / b,
            Self::Pow => real_pow(a, b),
            Self::Atan2 => a.atan2(b),
        }
    }
}

/// `aᵇ` with integer exponents done exactly (so `(-2)³ = -8`).
fn real_pow(a: f64, b: f64) -> f64 {
    if b == b.trunc() && b.abs() <= 64.0 {
        // The cast is exact: |b| ≤ 64 and b is integral.
        a.powi(b as i32)
    } else {
        a.powf(b)
    }
}

/// One node of the graph; children always have smaller ids.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Node {
    /// A constant.
    Const(f64),
    /// Variable `x[j]` (0-based).
    Var(usize),
    /// A function of one node.
    Unary(UnaryOp, NodeId),
    /// A function of two nodes.
    Binary(BinaryOp, NodeId, NodeId),
    /// The sum of any number of nodes (0 for none).
    Sum(Vec<NodeId>),
}

/// An arena of expression nodes with light constant folding.
///
/// Builders fold operations on constants and the identities `a + 0`, `a · 1`,
/// `a · 0 = 0`, `a¹`, `a⁰ = 1`, which keeps data-driven sums (zero matrix
/// entries) structurally sparse.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExprGraph {
    nodes: Vec<Node>,
}

impl ExprGraph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph has no node.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// All nodes, children before parents.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The node of an id, if it exists.
    pub fn node(&self, id: NodeId) -> Option<&Node> {
        self.nodes.get(id.index())
    }

    /// The value of a constant node.
    pub fn constant_value(&self, id: NodeId) -> Option<f64> {
        match self.node(id) {
            Some(Node::Const(c)) => Some(*c),
            _ => None,
        }
    }

    fn push(&mut self, node: Node) -> NodeId {
        // Graphs beyond 4 billion nodes are out of scope; saturate rather than wrap.
        let id = NodeId(u32::try_from(self.nodes.len()).unwrap_or(u32::MAX));
        self.nodes.push(node);
        id
    }

    /// A constant node.
    pub fn constant(&mut self, value: f64) -> NodeId {
        self.push(Node::Const(value))
    }

    /// Variable `x[j]` (0-based).
    pub fn var(&mut self, j: usize) -> NodeId {
        self.push(Node::Var(j))
    }

    /// `op(a)`, folded when `a` is constant.
    pub fn unary(&mut self, op: UnaryOp, a: NodeId) -> NodeId {
        if let Some(c) = self.constant_value(a) {
            return self.constant(op.apply(c));
        }
        if op == UnaryOp::Neg {
            if let Some(Node::Unary(UnaryOp::Neg, inner)) = self.node(a) {
                return *inner;
            }
        }
        self.push(Node::Unary(op, a))
    }

    /// `op(a, b)`, folded when both are constant or an identity applies.
    pub fn binary(&mut self, op: BinaryOp, a: NodeId, b: NodeId) -> NodeId {
        let ca = self.constant_value(a);
        let cb = self.constant_value(b);
        if let (Some(x), Some(y)) = (ca, cb) {
            return self.constant(op.apply(x, y));
        }
        match op {
            BinaryOp::Add if ca == Some(0.0) => return b,
            BinaryOp::Add | BinaryOp::Sub if cb == Some(0.0) => return a,
            BinaryOp::Sub if ca == Some(0.0) => return self.unary(UnaryOp::Neg, b),
            BinaryOp::Mul if ca == Some(0.0) || cb == Some(0.0) => return self.constant(0.0),
            BinaryOp::Mul if ca == Some(1.0) => return b,
            BinaryOp::Mul | BinaryOp::Div if cb == Some(1.0) => return a,
            BinaryOp::Mul if ca == Some(-1.0) => return self.unary(UnaryOp::Neg, b),
            BinaryOp::Mul if cb == Some(-1.0) => return self.unary(UnaryOp::Neg, a),
            BinaryOp::Div if ca == Some(0.0) => return self.constant(0.0),
            BinaryOp::Pow if cb == Some(1.0) => return a,
            BinaryOp::Pow if cb == Some(0.0) => return self.constant(1.0),
            _ => {}
        }
        self.push(Node::Binary(op, a, b))
    }

    /// `a + b`.
    pub fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(BinaryOp::Add, a, b)
    }

    /// `a - b`.
    pub fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(BinaryOp::Sub, a, b)
    }

    /// `a · b`.
    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(BinaryOp::Mul, a, b)
    }

    /// `-a`.
    pub fn neg(&mut self, a: NodeId) -> NodeId {
        self.unary(UnaryOp::Neg, a)
    }

    /// The sum of `terms`; constants are collected into one term.
    pub fn sum(&mut self, terms: &[NodeId]) -> NodeId {
        let mut constant = 0.0;
        let mut kept = Vec::with_capacity(terms.len());
        for &t in terms {
            match self.node(t) {
                Some(Node::Const(c)) => constant += *c,
                Some(Node::Sum(inner)) => kept.extend_from_slice(inner),
                _ => kept.push(t),
            }
        }
        if constant != 0.0 || kept.is_empty() {
            let c = self.constant(constant);
            if kept.is_empty() {
                return c;
            }
            kept.push(c);
        }
        if kept.len() == 1 {
            return kept[0];
        }
        self.push(Node::Sum(kept))
    }

    /// The product of `factors` (1 for none), as a chain of multiplications.
    pub fn product(&mut self, factors: &[NodeId]) -> NodeId {
        let mut acc = self.constant(1.0);
        for &f in factors {
            acc = self.mul(acc, f);
        }
        acc
    }

    /// `Σ coef_j · x[j] + constant` as one sum node.
    pub fn linear(&mut self, terms: &[(usize, f64)], constant: f64) -> NodeId {
        let mut ids = Vec::with_capacity(terms.len() + 1);
        for &(j, a) in terms {
            let x = self.var(j);
            let c = self.constant(a);
            ids.push(self.mul(c, x));
        }
        let c = self.constant(constant);
        ids.push(c);
        self.sum(&ids)
    }

    /// The largest variable index used plus one (0 when no variable).
    pub fn variables_used(&self) -> usize {
        self.nodes
            .iter()
            .filter_map(|n| match n {
                Node::Var(j) => Some(j + 1),
                _ => None,
            })
            .max()
            .unwrap_or(0)
    }

    /// Values of all nodes at `x` (children-first order).
    ///
    /// A variable index beyond `x` evaluates to NaN rather than panicking.
    pub fn eval_all(&self, x: &[f64]) -> Vec<f64> {
        let mut v: Vec<f64> = Vec::with_capacity(self.nodes.len());
        let get = |v: &Vec<f64>, id: NodeId| v.get(id.index()).copied().unwrap_or(f64::NAN);
        for node in &self.nodes {
            let value = match node {
                Node::Const(c) => *c,
                Node::Var(j) => x.get(*j).copied().unwrap_or(f64::NAN),
                Node::Unary(op, a) => op.apply(get(&v, *a)),
                Node::Binary(op, a, b) => op.apply(get(&v, *a), get(&v, *b)),
                Node::Sum(terms) => terms.iter().map(|&t| get(&v, t)).sum(),
            };
            v.push(value);
        }
        v
    }

    /// The value of one node at `x` (NaN for an unknown id).
    pub fn eval(&self, id: NodeId, x: &[f64]) -> f64 {
        self.eval_all(x)
            .get(id.index())
            .copied()
            .unwrap_or(f64::NAN)
    }
}

/// Sense of an objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Sense {
    /// Minimise the objective.
    #[default]
    Minimize,
    /// Maximise the objective.
    Maximize,
}

/// A constraint `lower ≤ body(x) ≤ upper` (equal bounds: an equality).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ConstraintExpr {
    /// The constraint function.
    pub body: NodeId,
    /// Lower bound, `-∞` allowed.
    pub lower: f64,
    /// Upper bound, `+∞` allowed.
    pub upper: f64,
}

/// A whole problem as an expression graph: what the readers produce.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProblemExpr {
    /// The shared expression arena.
    pub graph: ExprGraph,
    /// Number of variables `n`.
    pub n: usize,
    /// The objective function (in its own sense).
    pub objective: NodeId,
    /// Whether the objective is minimised or maximised.
    pub sense: Sense,
    /// The constraints, in order.
    pub constraints: Vec<ConstraintExpr>,
    /// Names of the constraints for messages (may be empty: then `c0, c1, ...`).
    pub constraint_names: Vec<String>,
    /// Lower variable bounds (`n`).
    pub x_lower: Vec<f64>,
    /// Upper variable bounds (`n`).
    pub x_upper: Vec<f64>,
    /// Starting point (`n`).
    pub x0: Vec<f64>,
    /// Initial constraint multipliers (`m`), if given.
    pub lambda0: Option<Vec<f64>>,
}

impl ProblemExpr {
    /// Number of constraints `m`.
    pub fn m(&self) -> usize {
        self.constraints.len()
    }

    /// Objective value at `x` (in the problem's own sense).
    pub fn objective_at(&self, x: &[f64]) -> f64 {
        self.graph.eval(self.objective, x)
    }

    /// Constraint values at `x`.
    pub fn constraints_at(&self, x: &[f64]) -> Vec<f64> {
        let v = self.graph.eval_all(x);
        self.constraints
            .iter()
            .map(|c| v.get(c.body.index()).copied().unwrap_or(f64::NAN))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluates_and_folds() {
        let mut g = ExprGraph::new();
        let x0 = g.var(0);
        let x1 = g.var(1);
        let two = g.constant(2.0);
        let sq = g.binary(BinaryOp::Pow, x0, two);
        let s = g.sin_of(x1);
        let total = g.sum(&[sq, s, two]);
        let v = g.eval(total, &[3.0, 0.5]);
        assert!((v - (9.0 + 0.5f64.sin() + 2.0)).abs() < 1e-14);
        let zero = g.constant(0.0);
        let before = g.len();
        let folded = g.mul(zero, x0);
        assert_eq!(g.constant_value(folded), Some(0.0));
        assert_eq!(g.len(), before + 1);
    }

    #[test]
    fn integer_powers_of_negatives_are_real() {
        assert_eq!(BinaryOp::Pow.apply(-2.0, 3.0), -8.0);
        assert!(BinaryOp::Pow.apply(-2.0, 0.5).is_nan());
    }

    impl ExprGraph {
        fn sin_of(&mut self, a: NodeId) -> NodeId {
            self.unary(UnaryOp::Sin, a)
        }
    }
}
