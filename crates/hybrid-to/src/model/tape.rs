//! The compiled instruction tape: the part of the graph needed for a set of
//! outputs, flattened into straight-line code over one `f64` work array.
//!
//! Work-array layout: `[variables (n) | parameters | constants | temporaries]`.
//! Variables and parameters are copied in before a pass, constants are
//! written once at compile time, and each instruction writes one temporary.
//! Temporaries are recycled once their last reader has run (a linear-scan
//! register allocation), which keeps the work array small and in cache.
//! A pass allocates nothing.

use super::expr::{BinaryOp, GraphData, Node, UnaryOp};
use super::scalar::Scalar;

/// One tape operation; operands are work-array slots.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Op {
    Unary(UnaryOp),
    Square,
    Powi(i32),
    Binary(BinaryOp),
}

#[derive(Debug, Clone, Copy)]
struct Instr {
    op: Op,
    dst: u32,
    a: u32,
    b: u32,
}

/// Straight-line code computing a fixed list of outputs.
#[derive(Debug, Clone)]
pub(crate) struct Tape {
    instrs: Vec<Instr>,
    /// Initial work array: zeros for inputs, constants in place.
    init: Vec<f64>,
    n_vars: usize,
    n_params: usize,
    /// Work-array slot of each output.
    pub(crate) outputs: Vec<u32>,
}

impl Tape {
    /// Compiles the sub-graph needed for `outputs`. Variable `i` reads slot
    /// `i`, parameter `p` slot `n_vars + p`.
    pub(crate) fn compile(g: &GraphData, outputs: &[u32], n_vars: usize, n_params: usize) -> Self {
        let len = g.nodes.len();
        // Reachability (iterative DFS) from the outputs.
        let mut needed = vec![false; len];
        let mut stack: Vec<u32> = Vec::new();
        for &o in outputs {
            if !needed[o as usize] {
                needed[o as usize] = true;
                stack.push(o);
            }
        }
        while let Some(v) = stack.pop() {
            let mut visit = |c: u32| {
                if !needed[c as usize] {
                    needed[c as usize] = true;
                    stack.push(c);
                }
            };
            match g.nodes[v as usize] {
                Node::Unary(_, a) | Node::Powi(a, _) => visit(a),
                Node::Binary(_, a, b) => {
                    visit(a);
                    visit(b);
                }
                _ => {}
            }
        }
        // Constants get fixed slots after the inputs.
        let mut slot = vec![u32::MAX; len];
        let mut init = vec![0.0; n_vars + n_params];
        for (id, node) in g.nodes.iter().enumerate() {
            if !needed[id] {
                continue;
            }
            match *node {
                Node::Var(i) => slot[id] = i,
                Node::Param(p) => slot[id] = (n_vars as u32) + p,
                Node::Const(bits) => {
                    slot[id] = init.len() as u32;
                    init.push(f64::from_bits(bits));
                }
                _ => {}
            }
        }
        let temp_base = init.len() as u32;
        // Last use of every computed node (in node order = instruction order);
        // outputs live to the end.
        let mut last_use = vec![0u32; len];
        let is_temp = |id: usize| {
            matches!(
                g.nodes[id],
                Node::Unary(..) | Node::Powi(..) | Node::Binary(..)
            )
        };
        for (id, node) in g.nodes.iter().enumerate() {
            if !needed[id] {
                continue;
            }
            match *node {
                Node::Unary(_, a) | Node::Powi(a, _) => last_use[a as usize] = id as u32,
                Node::Binary(_, a, b) => {
                    last_use[a as usize] = id as u32;
                    last_use[b as usize] = id as u32;
                }
                _ => {}
            }
        }
        for &o in outputs {
            last_use[o as usize] = u32::MAX;
        }
        // Free lists of temporaries released after each node.
        let mut release_at: Vec<Vec<u32>> = vec![Vec::new(); len];
        for id in 0..len {
            if needed[id] && is_temp(id) && last_use[id] != u32::MAX {
                let at = last_use[id].max(id as u32) as usize;
                release_at[at].push(id as u32);
            }
        }
        let mut free: Vec<u32> = Vec::new();
        let mut n_temps = 0u32;
        let mut instrs = Vec::new();
        for id in 0..len {
            if !needed[id] {
                continue;
            }
            let (op, a, b) = match g.nodes[id] {
                Node::Unary(op, a) => (Op::Unary(op), slot[a as usize], 0),
                Node::Powi(a, 2) => (Op::Square, slot[a as usize], 0),
                Node::Powi(a, n) => (Op::Powi(n), slot[a as usize], 0),
                Node::Binary(op, a, b) => (Op::Binary(op), slot[a as usize], slot[b as usize]),
                _ => continue,
            };
            // Operands are read before the destination is written, so a slot
            // freed by this very instruction may be its destination.
            for &r in &release_at[id] {
                if r as usize != id {
                    free.push(slot[r as usize]);
                }
            }
            let dst = free.pop().unwrap_or_else(|| {
                n_temps += 1;
                temp_base + n_temps - 1
            });
            slot[id] = dst;
            instrs.push(Instr { op, dst, a, b });
            if release_at[id].contains(&(id as u32)) {
                // Never read (dead but needed? cannot happen for outputs).
                free.push(dst);
            }
        }
        init.resize((temp_base + n_temps) as usize, 0.0);
        let outputs = outputs.iter().map(|&o| slot[o as usize]).collect();
        Self {
            instrs,
            init,
            n_vars,
            n_params,
            outputs,
        }
    }

    /// Number of instructions.
    pub(crate) fn len(&self) -> usize {
        self.instrs.len()
    }

    /// Length of the work array.
    pub(crate) fn work_len(&self) -> usize {
        self.init.len()
    }

    /// A fresh work array for this tape.
    pub(crate) fn work(&self) -> Vec<f64> {
        self.init.clone()
    }

    /// Runs the tape on `x` and `params`; results stay in `work` at
    /// [`Tape::outputs`]. `work` must come from [`Tape::work`].
    pub(crate) fn run(&self, x: &[f64], params: &[f64], work: &mut [f64]) {
        let n = self.n_vars.min(x.len());
        work[..n].copy_from_slice(&x[..n]);
        let p = self.n_params.min(params.len());
        work[self.n_vars..self.n_vars + p].copy_from_slice(&params[..p]);
        for ins in &self.instrs {
            let a = work[ins.a as usize];
            let v = match ins.op {
                Op::Binary(op) => {
                    let b = work[ins.b as usize];
                    match op {
                        BinaryOp::Add => a + b,
                        BinaryOp::Sub => a - b,
                        BinaryOp::Mul => a * b,
                        BinaryOp::Div => a / b,
                        BinaryOp::Pow => a.powf(b),
                        BinaryOp::Atan2 => a.atan2(b),
                    }
                }
                Op::Square => a * a,
                Op::Powi(n) => Scalar::powi(a, n),
                Op::Unary(op) => op.apply(a),
            };
            work[ins.dst as usize] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tape_reuses_temporaries_and_computes() {
        let mut g = GraphData::default();
        let x = g.var(0);
        let y = g.var(1);
        // ((x*y) + sin(x)) * exp(y) - x
        let xy = g.mul(x, y);
        let s = g.unary(UnaryOp::Sin, x);
        let t = g.add(xy, s);
        let e = g.unary(UnaryOp::Exp, y);
        let u = g.mul(t, e);
        let out = g.sub(u, x);
        let tape = Tape::compile(&g, &[out], 2, 0);
        let mut w = tape.work();
        tape.run(&[0.3, -0.7], &[], &mut w);
        let (xv, yv) = (0.3f64, -0.7f64);
        let expected = (xv * yv + xv.sin()) * yv.exp() - xv;
        assert!((w[tape.outputs[0] as usize] - expected).abs() < 1e-15);
        assert_eq!(tape.len(), 6);
        assert!(tape.work_len() < 2 + 6, "temporaries must be recycled");
    }
}
