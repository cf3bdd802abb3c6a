//! Symbolic reverse-mode differentiation on the expression graph.
//!
//! [`Differentiator::gradient`] sweeps the sub-graph of one output in reverse
//! topological order and builds, as new graph nodes, the adjoint of every
//! node; the adjoints of the variables are the gradient. Because the
//! adjoints are themselves expressions, the same sweep applied to a gradient
//! entry yields a row of the Hessian (reverse-over-reverse). Only nodes that
//! depend on a variable receive adjoints, and constant folding drops zero
//! contributions, so the resulting sparsity is structural and exact.

use super::expr::{BinaryOp, GraphData, Node, UnaryOp};

const NONE: u32 = u32::MAX;

/// Scratch space reused across many gradient sweeps (no per-sweep allocation
/// proportional to the graph).
#[derive(Debug, Default)]
pub(crate) struct Differentiator {
    stamp: Vec<u32>,
    adjoint: Vec<u32>,
    generation: u32,
    order: Vec<u32>,
    stack: Vec<u32>,
}

impl Differentiator {
    /// Marks the nodes reachable from `roots` that depend on a variable and
    /// leaves them in `self.order`, sorted by decreasing id.
    fn collect(&mut self, g: &GraphData, roots: &[u32]) {
        let len = g.nodes.len();
        if self.stamp.len() < len {
            self.stamp.resize(len, 0);
            self.adjoint.resize(len, NONE);
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.generation = 1;
        }
        let gen = self.generation;
        self.order.clear();
        self.stack.clear();
        for &r in roots {
            if g.depends[r as usize] && self.stamp[r as usize] != gen {
                self.stamp[r as usize] = gen;
                self.stack.push(r);
            }
        }
        while let Some(v) = self.stack.pop() {
            self.order.push(v);
            self.adjoint[v as usize] = NONE;
            let visit = |c: u32, stamp: &mut Vec<u32>, stack: &mut Vec<u32>| {
                if g.depends[c as usize] && stamp[c as usize] != gen {
                    stamp[c as usize] = gen;
                    stack.push(c);
                }
            };
            match g.nodes[v as usize] {
                Node::Unary(_, a) | Node::Powi(a, _) => visit(a, &mut self.stamp, &mut self.stack),
                Node::Binary(_, a, b) => {
                    visit(a, &mut self.stamp, &mut self.stack);
                    visit(b, &mut self.stamp, &mut self.stack);
                }
                Node::Const(_) | Node::Var(_) | Node::Param(_) => {}
            }
        }
        self.order.sort_unstable_by(|a, b| b.cmp(a));
    }

    fn accumulate(&mut self, g: &mut GraphData, node: u32, contribution: u32) {
        if !g.depends[node as usize] || g.const_value(contribution) == Some(0.0) {
            return;
        }
        let slot = &mut self.adjoint[node as usize];
        *slot = if *slot == NONE {
            contribution
        } else {
            let prev = *slot;
            g.add(prev, contribution)
        };
    }

    /// The gradient of `output` as `(variable, expression)` pairs sorted by
    /// variable, entries that fold to zero dropped. `out` is overwritten.
    pub(crate) fn gradient(&mut self, g: &mut GraphData, output: u32, out: &mut Vec<(u32, u32)>) {
        out.clear();
        self.collect(g, &[output]);
        if self.order.is_empty() {
            return;
        }
        let one = g.constant(1.0);
        self.adjoint[output as usize] = one;
        let order = std::mem::take(&mut self.order);
        for &v in &order {
            let a = self.adjoint[v as usize];
            if a == NONE || g.const_value(a) == Some(0.0) {
                continue;
            }
            self.propagate(g, v, a, out);
        }
        self.order = order;
        out.sort_unstable_by_key(|&(var, _)| var);
    }

    /// Pushes the adjoint `a` of node `v` to its children.
    fn propagate(&mut self, g: &mut GraphData, v: u32, a: u32, out: &mut Vec<(u32, u32)>) {
        match g.nodes[v as usize] {
            Node::Var(i) => out.push((i, a)),
            Node::Const(_) | Node::Param(_) => {}
            Node::Unary(op, c) => {
                let d = unary_adjoint(g, op, c, v, a);
                if let Some(d) = d {
                    self.accumulate(g, c, d);
                }
            }
            Node::Powi(c, n) => {
                let p = g.powi(c, n - 1);
                let np = g.scale(f64::from(n), p);
                let d = g.mul(a, np);
                self.accumulate(g, c, d);
            }
            Node::Binary(op, l, r) => {
                let (dl, dr) = binary_adjoint(g, op, l, r, v, a);
                if let Some(dl) = dl {
                    self.accumulate(g, l, dl);
                }
                if let Some(dr) = dr {
                    self.accumulate(g, r, dr);
                }
            }
        }
    }
}

/// `a * op'(c)` for `y = op(c)`; `None` when the derivative is zero.
fn unary_adjoint(g: &mut GraphData, op: UnaryOp, c: u32, y: u32, a: u32) -> Option<u32> {
    Some(match op {
        UnaryOp::Neg => g.neg(a),
        UnaryOp::Sqrt => {
            // d sqrt(c) = 1 / (2 y)
            let half = g.constant(0.5);
            let d = g.div(half, y);
            g.mul(a, d)
        }
        UnaryOp::Exp => g.mul(a, y),
        UnaryOp::Ln => g.div(a, c),
        UnaryOp::Log10 => {
            let d = g.scale(std::f64::consts::LN_10, c);
            g.div(a, d)
        }
        UnaryOp::Sin => {
            let d = g.unary(UnaryOp::Cos, c);
            g.mul(a, d)
        }
        UnaryOp::Cos => {
            let s = g.unary(UnaryOp::Sin, c);
            let d = g.mul(a, s);
            g.neg(d)
        }
        UnaryOp::Tan => {
            // 1 + tan²
            let y2 = g.powi(y, 2);
            let one = g.constant(1.0);
            let d = g.add(one, y2);
            g.mul(a, d)
        }
        UnaryOp::Asin | UnaryOp::Acos => {
            let c2 = g.powi(c, 2);
            let one = g.constant(1.0);
            let r = g.sub(one, c2);
            let s = g.unary(UnaryOp::Sqrt, r);
            let d = g.div(a, s);
            if op == UnaryOp::Acos {
                g.neg(d)
            } else {
                d
            }
        }
        UnaryOp::Atan => {
            let c2 = g.powi(c, 2);
            let one = g.constant(1.0);
            let r = g.add(one, c2);
            g.div(a, r)
        }
        UnaryOp::Sinh => {
            let d = g.unary(UnaryOp::Cosh, c);
            g.mul(a, d)
        }
        UnaryOp::Cosh => {
            let d = g.unary(UnaryOp::Sinh, c);
            g.mul(a, d)
        }
        UnaryOp::Tanh => {
            let y2 = g.powi(y, 2);
            let one = g.constant(1.0);
            let d = g.sub(one, y2);
            g.mul(a, d)
        }
        UnaryOp::Abs => {
            let d = g.unary(UnaryOp::Sign, c);
            g.mul(a, d)
        }
        UnaryOp::Sign => return None,
    })
}

/// Adjoint contributions to the left and right operands of `y = op(l, r)`.
fn binary_adjoint(
    g: &mut GraphData,
    op: BinaryOp,
    l: u32,
    r: u32,
    y: u32,
    a: u32,
) -> (Option<u32>, Option<u32>) {
    let dl = g.depends[l as usize];
    let dr = g.depends[r as usize];
    match op {
        BinaryOp::Add => (Some(a), Some(a)),
        BinaryOp::Sub => (Some(a), dr.then(|| g.neg(a))),
        BinaryOp::Mul => (dl.then(|| g.mul(a, r)), dr.then(|| g.mul(a, l))),
        BinaryOp::Div => {
            let left = dl.then(|| g.div(a, r));
            let right = dr.then(|| {
                let q = g.div(y, r);
                let d = g.mul(a, q);
                g.neg(d)
            });
            (left, right)
        }
        BinaryOp::Pow => {
            let left = dl.then(|| {
                // r * l^(r-1)
                let one = g.constant(1.0);
                let rm1 = g.sub(r, one);
                let p = g.binary(BinaryOp::Pow, l, rm1);
                let d = g.mul(r, p);
                g.mul(a, d)
            });
            let right = dr.then(|| {
                // y * ln(l)
                let ln = g.unary(UnaryOp::Ln, l);
                let d = g.mul(y, ln);
                g.mul(a, d)
            });
            (left, right)
        }
        BinaryOp::Atan2 => {
            // y = atan2(l, r): dy/dl = r / (l² + r²), dy/dr = -l / (l² + r²)
            let l2 = g.powi(l, 2);
            let r2 = g.powi(r, 2);
            let den = g.add(l2, r2);
            let left = dl.then(|| {
                let q = g.div(r, den);
                g.mul(a, q)
            });
            let right = dr.then(|| {
                let q = g.div(l, den);
                let d = g.mul(a, q);
                g.neg(d)
            });
            (left, right)
        }
    }
}
