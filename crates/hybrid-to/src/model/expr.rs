//! The expression graph: a hash-consed DAG of scalar operations, and [`Sx`],
//! the symbolic scalar that records into it.
//!
//! Every node is created once: building `a * b` twice returns the same node
//! (common sub-expression elimination by hash-consing), commutative operands
//! are ordered, and operations on constants are folded (`x * 0 → 0`,
//! `x + 0 → x`, `x * 1 → x`, `x - x → 0`, `x / c → x * (1/c)`, `x^2.0 →
//! powi(x, 2)`, …). Children always have smaller ids than their parents, so
//! ids are a topological order.

use super::scalar::Scalar;
use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt;
use std::hash::{BuildHasherDefault, Hasher};
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// Elementary functions of one argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum UnaryOp {
    Neg,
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
    Sinh,
    Cosh,
    Tanh,
    Abs,
    /// `sign(x)` with `sign(0) = 0`: the derivative of `abs`.
    Sign,
}

impl UnaryOp {
    pub(crate) fn apply(self, a: f64) -> f64 {
        match self {
            Self::Neg => -a,
            Self::Sqrt => a.sqrt(),
            Self::Exp => a.exp(),
            Self::Ln => a.ln(),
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
            Self::Abs => a.abs(),
            Self::Sign => sign(a),
        }
    }
}

/// `sign(x)`, 0 at 0, NaN for NaN.
pub(crate) fn sign(a: f64) -> f64 {
    if a > 0.0 {
        1.0
    } else if a < 0.0 {
        -1.0
    } else {
        a * 0.0
    }
}

/// Operations of two arguments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum BinaryOp {
    Add,
    Sub,
    Mul,
    Div,
    /// `a^b`.
    Pow,
    /// `atan2(a, b)` with `a` the ordinate.
    Atan2,
}

impl BinaryOp {
    pub(crate) fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Self::Add => a + b,
            Self::Sub => a - b,
            Self::Mul => a * b,
            Self::Div => a / b,
            Self::Pow => a.powf(b),
            Self::Atan2 => a.atan2(b),
        }
    }
}

/// One node of the graph. Constants are stored by bit pattern so that the
/// node can be hashed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Node {
    Const(u64),
    /// Decision variable by global index.
    Var(u32),
    /// Evaluation parameter (objective factor, multipliers) by index.
    Param(u32),
    Unary(UnaryOp, u32),
    Powi(u32, i32),
    Binary(BinaryOp, u32, u32),
}

/// A fast non-cryptographic hasher for node keys (multiply-rotate, as in
/// rustc's Fx hash): hash-consing is the hot path of recording and
/// differentiation, and the keys are not attacker-controlled.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct NodeHasher(u64);

impl Hasher for NodeHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }
    fn write_u8(&mut self, i: u8) {
        self.write_u64(u64::from(i));
    }
    fn write_u32(&mut self, i: u32) {
        self.write_u64(u64::from(i));
    }
    fn write_i32(&mut self, i: i32) {
        self.write_u64(i as u64);
    }
    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_usize(&mut self, i: usize) {
        self.write_u64(i as u64);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

/// The graph's storage, used directly (without `RefCell`) by the
/// differentiation and compilation passes.
#[derive(Debug, Default)]
pub(crate) struct GraphData {
    pub(crate) nodes: Vec<Node>,
    /// Whether a node depends on a decision variable (else its derivative is 0).
    pub(crate) depends: Vec<bool>,
    index: HashMap<Node, u32, BuildHasherDefault<NodeHasher>>,
    /// Set when expressions of two graphs were mixed or the graph overflowed.
    pub(crate) poisoned: bool,
}

impl GraphData {
    /// The node `node`, created if new.
    pub(crate) fn intern(&mut self, node: Node) -> u32 {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let Ok(id) = u32::try_from(self.nodes.len()) else {
            self.poisoned = true;
            return 0;
        };
        let depends = match node {
            Node::Const(_) | Node::Param(_) => false,
            Node::Var(_) => true,
            Node::Unary(_, a) | Node::Powi(a, _) => self.dep(a),
            Node::Binary(_, a, b) => self.dep(a) || self.dep(b),
        };
        self.nodes.push(node);
        self.depends.push(depends);
        self.index.insert(node, id);
        id
    }

    fn dep(&self, id: u32) -> bool {
        self.depends.get(id as usize).copied().unwrap_or(false)
    }

    /// The constant value of `id`, if it is a constant.
    pub(crate) fn const_value(&self, id: u32) -> Option<f64> {
        match self.nodes.get(id as usize) {
            Some(Node::Const(bits)) => Some(f64::from_bits(*bits)),
            _ => None,
        }
    }

    fn is_const(&self, id: u32, value: f64) -> bool {
        self.const_value(id) == Some(value)
    }

    pub(crate) fn constant(&mut self, value: f64) -> u32 {
        self.intern(Node::Const(value.to_bits()))
    }

    pub(crate) fn var(&mut self, index: u32) -> u32 {
        self.intern(Node::Var(index))
    }

    pub(crate) fn param(&mut self, index: u32) -> u32 {
        self.intern(Node::Param(index))
    }

    /// `op(a)` with constant folding.
    pub(crate) fn unary(&mut self, op: UnaryOp, a: u32) -> u32 {
        if let Some(v) = self.const_value(a) {
            return self.constant(op.apply(v));
        }
        match (op, self.nodes.get(a as usize)) {
            (UnaryOp::Neg, Some(Node::Unary(UnaryOp::Neg, inner))) => *inner,
            (UnaryOp::Abs, Some(Node::Unary(UnaryOp::Abs, _))) => a,
            _ => self.intern(Node::Unary(op, a)),
        }
    }

    /// `a^n` with folding of `n = 0, 1`.
    pub(crate) fn powi(&mut self, a: u32, n: i32) -> u32 {
        if let Some(v) = self.const_value(a) {
            return self.constant(v.powi(n));
        }
        match n {
            0 => self.constant(1.0),
            1 => a,
            _ => self.intern(Node::Powi(a, n)),
        }
    }

    /// `op(a, b)` with constant folding and algebraic simplification.
    pub(crate) fn binary(&mut self, op: BinaryOp, a: u32, b: u32) -> u32 {
        let (ca, cb) = (self.const_value(a), self.const_value(b));
        if let (Some(x), Some(y)) = (ca, cb) {
            return self.constant(op.apply(x, y));
        }
        match op {
            BinaryOp::Add => {
                if ca == Some(0.0) {
                    return b;
                }
                if cb == Some(0.0) {
                    return a;
                }
                self.intern(Node::Binary(op, a.min(b), a.max(b)))
            }
            BinaryOp::Sub => {
                if cb == Some(0.0) {
                    return a;
                }
                if ca == Some(0.0) {
                    return self.unary(UnaryOp::Neg, b);
                }
                if a == b {
                    return self.constant(0.0);
                }
                self.intern(Node::Binary(op, a, b))
            }
            BinaryOp::Mul => {
                if ca == Some(0.0) || cb == Some(0.0) {
                    return self.constant(0.0);
                }
                if ca == Some(1.0) {
                    return b;
                }
                if cb == Some(1.0) {
                    return a;
                }
                if ca == Some(-1.0) {
                    return self.unary(UnaryOp::Neg, b);
                }
                if cb == Some(-1.0) {
                    return self.unary(UnaryOp::Neg, a);
                }
                if a == b {
                    return self.powi(a, 2);
                }
                self.intern(Node::Binary(op, a.min(b), a.max(b)))
            }
            BinaryOp::Div => {
                if ca == Some(0.0) {
                    return self.constant(0.0);
                }
                if let Some(y) = cb {
                    let inv = self.constant(1.0 / y);
                    return self.binary(BinaryOp::Mul, a, inv);
                }
                if a == b {
                    return self.constant(1.0);
                }
                self.intern(Node::Binary(op, a, b))
            }
            BinaryOp::Pow => {
                if let Some(p) = cb {
                    if p == 0.5 {
                        return self.unary(UnaryOp::Sqrt, a);
                    }
                    if p.fract() == 0.0 && p.abs() <= 64.0 {
                        // Exact for |p| ≤ 64; the cast cannot truncate.
                        return self.powi(a, p as i32);
                    }
                }
                if self.is_const(a, 1.0) {
                    return self.constant(1.0);
                }
                self.intern(Node::Binary(op, a, b))
            }
            BinaryOp::Atan2 => self.intern(Node::Binary(op, a, b)),
        }
    }

    pub(crate) fn add(&mut self, a: u32, b: u32) -> u32 {
        self.binary(BinaryOp::Add, a, b)
    }
    pub(crate) fn sub(&mut self, a: u32, b: u32) -> u32 {
        self.binary(BinaryOp::Sub, a, b)
    }
    pub(crate) fn mul(&mut self, a: u32, b: u32) -> u32 {
        self.binary(BinaryOp::Mul, a, b)
    }
    pub(crate) fn div(&mut self, a: u32, b: u32) -> u32 {
        self.binary(BinaryOp::Div, a, b)
    }
    pub(crate) fn neg(&mut self, a: u32) -> u32 {
        self.unary(UnaryOp::Neg, a)
    }
    pub(crate) fn scale(&mut self, c: f64, a: u32) -> u32 {
        let c = self.constant(c);
        self.mul(c, a)
    }
}

/// An expression graph that [`Sx`] values record into.
///
/// Create one per problem, hand it to
/// [`ProblemBuilder::new`](super::ProblemBuilder::new), and build
/// expressions with [`Sx`]'s operators. The graph uses interior mutability so
/// that `Sx` can be `Copy` and its operators need no explicit context.
#[derive(Debug, Default)]
pub struct ExprGraph {
    pub(crate) data: RefCell<GraphData>,
}

impl ExprGraph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of distinct nodes recorded so far (after CSE and folding).
    pub fn len(&self) -> usize {
        self.data.borrow().nodes.len()
    }

    /// Whether no node has been recorded.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The constant `value` as an expression of this graph.
    pub fn constant(&self, value: f64) -> Sx<'_> {
        let id = self.data.borrow_mut().constant(value);
        Sx::node(self, id)
    }

    /// Whether expressions of another graph were mixed into this one.
    pub(crate) fn is_poisoned(&self) -> bool {
        self.data.borrow().poisoned
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Repr {
    Const(f64),
    Node(u32),
}

/// A symbolic scalar: a constant, or a node of an [`ExprGraph`].
///
/// `Sx` is `Copy` and implements [`Scalar`], so generic terms record
/// themselves when called with `Sx` inputs. Operations on two constants are
/// folded without touching any graph. Mixing expressions of two different
/// graphs is detected and reported when the problem is built
/// ([`ModelError::ForeignExpression`](super::ModelError::ForeignExpression)).
#[derive(Clone, Copy)]
pub struct Sx<'g> {
    graph: Option<&'g ExprGraph>,
    repr: Repr,
}

impl fmt::Debug for Sx<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.repr {
            Repr::Const(v) => write!(f, "Sx::Const({v})"),
            Repr::Node(id) => write!(f, "Sx::Node({id})"),
        }
    }
}

impl<'g> Sx<'g> {
    pub(crate) fn node(graph: &'g ExprGraph, id: u32) -> Self {
        Self {
            graph: Some(graph),
            repr: Repr::Node(id),
        }
    }

    /// A constant not yet attached to a graph.
    pub fn constant(value: f64) -> Self {
        Self {
            graph: None,
            repr: Repr::Const(value),
        }
    }

    /// The value if this expression is a constant (after folding).
    pub fn as_constant(&self) -> Option<f64> {
        match self.repr {
            Repr::Const(v) => Some(v),
            Repr::Node(id) => self.graph.and_then(|g| g.data.borrow().const_value(id)),
        }
    }

    /// The node id of this expression inside `graph`, interning a constant;
    /// `None` if it belongs to another graph.
    pub(crate) fn id_in(&self, graph: &ExprGraph) -> Option<u32> {
        match (self.repr, self.graph) {
            (Repr::Const(v), _) => Some(graph.data.borrow_mut().constant(v)),
            (Repr::Node(id), Some(g)) if std::ptr::eq(g, graph) => Some(id),
            _ => None,
        }
    }

    fn unary(self, op: UnaryOp) -> Self {
        match (self.repr, self.graph) {
            (Repr::Const(v), _) => Self::constant(op.apply(v)),
            (Repr::Node(id), Some(g)) => {
                let id = g.data.borrow_mut().unary(op, id);
                Self::node(g, id)
            }
            (Repr::Node(_), None) => self,
        }
    }

    fn binary(self, op: BinaryOp, other: Self) -> Self {
        if let (Repr::Const(a), Repr::Const(b)) = (self.repr, other.repr) {
            return Self::constant(op.apply(a, b));
        }
        let Some(g) = self.graph.or(other.graph) else {
            return self;
        };
        match (self.id_in(g), other.id_in(g)) {
            (Some(a), Some(b)) => {
                let id = g.data.borrow_mut().binary(op, a, b);
                Self::node(g, id)
            }
            _ => {
                // Expressions of two graphs: poison both, report at build.
                g.data.borrow_mut().poisoned = true;
                if let Some(h) = other.graph {
                    h.data.borrow_mut().poisoned = true;
                }
                self
            }
        }
    }
}

impl Add for Sx<'_> {
    type Output = Self;
    fn add(self, rhs: Self) -> Self {
        self.binary(BinaryOp::Add, rhs)
    }
}
impl Sub for Sx<'_> {
    type Output = Self;
    fn sub(self, rhs: Self) -> Self {
        self.binary(BinaryOp::Sub, rhs)
    }
}
impl Mul for Sx<'_> {
    type Output = Self;
    fn mul(self, rhs: Self) -> Self {
        self.binary(BinaryOp::Mul, rhs)
    }
}
impl Div for Sx<'_> {
    type Output = Self;
    fn div(self, rhs: Self) -> Self {
        self.binary(BinaryOp::Div, rhs)
    }
}
impl Neg for Sx<'_> {
    type Output = Self;
    fn neg(self) -> Self {
        self.unary(UnaryOp::Neg)
    }
}
impl Add<f64> for Sx<'_> {
    type Output = Self;
    fn add(self, rhs: f64) -> Self {
        self.binary(BinaryOp::Add, Sx::constant(rhs))
    }
}
impl Sub<f64> for Sx<'_> {
    type Output = Self;
    fn sub(self, rhs: f64) -> Self {
        self.binary(BinaryOp::Sub, Sx::constant(rhs))
    }
}
impl Mul<f64> for Sx<'_> {
    type Output = Self;
    fn mul(self, rhs: f64) -> Self {
        self.binary(BinaryOp::Mul, Sx::constant(rhs))
    }
}
impl Div<f64> for Sx<'_> {
    type Output = Self;
    fn div(self, rhs: f64) -> Self {
        self.binary(BinaryOp::Div, Sx::constant(rhs))
    }
}
impl<'g> Add<Sx<'g>> for f64 {
    type Output = Sx<'g>;
    fn add(self, rhs: Sx<'g>) -> Sx<'g> {
        Sx::constant(self).binary(BinaryOp::Add, rhs)
    }
}
impl<'g> Sub<Sx<'g>> for f64 {
    type Output = Sx<'g>;
    fn sub(self, rhs: Sx<'g>) -> Sx<'g> {
        Sx::constant(self).binary(BinaryOp::Sub, rhs)
    }
}
impl<'g> Mul<Sx<'g>> for f64 {
    type Output = Sx<'g>;
    fn mul(self, rhs: Sx<'g>) -> Sx<'g> {
        Sx::constant(self).binary(BinaryOp::Mul, rhs)
    }
}
impl<'g> Div<Sx<'g>> for f64 {
    type Output = Sx<'g>;
    fn div(self, rhs: Sx<'g>) -> Sx<'g> {
        Sx::constant(self).binary(BinaryOp::Div, rhs)
    }
}

macro_rules! assign_ops {
    ($($tr:ident $method:ident $op:tt),*) => {$(
        impl $tr for Sx<'_> {
            fn $method(&mut self, rhs: Self) {
                *self = *self $op rhs;
            }
        }
        impl $tr<f64> for Sx<'_> {
            fn $method(&mut self, rhs: f64) {
                *self = *self $op rhs;
            }
        }
    )*};
}
assign_ops!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

impl From<f64> for Sx<'_> {
    fn from(value: f64) -> Self {
        Sx::constant(value)
    }
}

impl Scalar for Sx<'_> {
    fn from_f64(value: f64) -> Self {
        Sx::constant(value)
    }
    fn powi(self, n: i32) -> Self {
        match (self.repr, self.graph) {
            (Repr::Const(v), _) => Self::constant(v.powi(n)),
            (Repr::Node(id), Some(g)) => {
                let id = g.data.borrow_mut().powi(id, n);
                Self::node(g, id)
            }
            (Repr::Node(_), None) => self,
        }
    }
    fn powf(self, p: f64) -> Self {
        self.binary(BinaryOp::Pow, Sx::constant(p))
    }
    fn pow(self, p: Self) -> Self {
        self.binary(BinaryOp::Pow, p)
    }
    fn sqrt(self) -> Self {
        self.unary(UnaryOp::Sqrt)
    }
    fn exp(self) -> Self {
        self.unary(UnaryOp::Exp)
    }
    fn ln(self) -> Self {
        self.unary(UnaryOp::Ln)
    }
    fn log10(self) -> Self {
        self.unary(UnaryOp::Log10)
    }
    fn sin(self) -> Self {
        self.unary(UnaryOp::Sin)
    }
    fn cos(self) -> Self {
        self.unary(UnaryOp::Cos)
    }
    fn tan(self) -> Self {
        self.unary(UnaryOp::Tan)
    }
    fn asin(self) -> Self {
        self.unary(UnaryOp::Asin)
    }
    fn acos(self) -> Self {
        self.unary(UnaryOp::Acos)
    }
    fn atan(self) -> Self {
        self.unary(UnaryOp::Atan)
    }
    fn atan2(self, x: Self) -> Self {
        self.binary(BinaryOp::Atan2, x)
    }
    fn sinh(self) -> Self {
        self.unary(UnaryOp::Sinh)
    }
    fn cosh(self) -> Self {
        self.unary(UnaryOp::Cosh)
    }
    fn tanh(self) -> Self {
        self.unary(UnaryOp::Tanh)
    }
    fn abs(self) -> Self {
        self.unary(UnaryOp::Abs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_consing_shares_nodes() {
        let g = ExprGraph::new();
        let x = {
            let id = g.data.borrow_mut().var(0);
            Sx::node(&g, id)
        };
        let y = {
            let id = g.data.borrow_mut().var(1);
            Sx::node(&g, id)
        };
        let a = (x * y).sin();
        let before = g.len();
        let b = (y * x).sin();
        assert_eq!(g.len(), before, "y*x must reuse x*y");
        assert_eq!(a.id_in(&g), b.id_in(&g));
    }

    #[test]
    fn folding_removes_trivial_nodes() {
        let g = ExprGraph::new();
        let id = g.data.borrow_mut().var(0);
        let x = Sx::node(&g, id);
        assert_eq!((x * 0.0).as_constant(), Some(0.0));
        assert_eq!((x - x).as_constant(), Some(0.0));
        assert_eq!((x + 0.0).id_in(&g), Some(id));
        assert_eq!((x * 1.0).id_in(&g), Some(id));
        assert_eq!((Sx::constant(2.0) * 3.0).as_constant(), Some(6.0));
        assert_eq!((-(-x)).id_in(&g), Some(id));
    }

    #[test]
    fn mixing_graphs_poisons() {
        let g = ExprGraph::new();
        let h = ExprGraph::new();
        let a = {
            let id = g.data.borrow_mut().var(0);
            Sx::node(&g, id)
        };
        let b = {
            let id = h.data.borrow_mut().var(0);
            Sx::node(&h, id)
        };
        let _ = a + b;
        assert!(g.is_poisoned() && h.is_poisoned());
    }
}
