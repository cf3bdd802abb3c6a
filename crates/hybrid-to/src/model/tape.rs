//! The compiled instruction tape: the part of the graph needed for a set of
//! outputs, flattened into straight-line code over one `f64` work array.
//!
//! Work-array layout: `[variables (n) | parameters | constants | temporaries]`.
//! Variables and parameters are copied in before a pass, constants are
//! written once at compile time, and each instruction writes one temporary.
//! Temporaries are recycled once their last reader has run (a linear-scan
//! register allocation), which keeps the work array small and in cache.
//! Instructions are ordered by level (one past their deepest operand) and,
//! within a level, by operation, so a pass is a sequence of tight loops each
//! applying one operation (few mispredicted branches, independent work).
//! A pass allocates nothing.

use super::expr::{sign, BinaryOp, GraphData, Node, UnaryOp};

/// Work arrays of at most this many slots are indexed through a mask that
/// the compiler can prove in range (no bounds check per operand).
const SMALL_WORK: usize = 1 << 16;

/// Slot access of a work array.
trait Slots {
    fn get(&self, slot: u32) -> f64;
    fn set(&mut self, slot: u32, value: f64);
}

impl Slots for [f64] {
    #[inline(always)]
    fn get(&self, slot: u32) -> f64 {
        self[slot as usize]
    }
    #[inline(always)]
    fn set(&mut self, slot: u32, value: f64) {
        self[slot as usize] = value;
    }
}

/// Slots of a small tape are below [`SMALL_WORK`], so the mask changes
/// nothing but lets the compiler drop the bounds checks.
impl Slots for [f64; SMALL_WORK] {
    #[inline(always)]
    fn get(&self, slot: u32) -> f64 {
        self[slot as usize & (SMALL_WORK - 1)]
    }
    #[inline(always)]
    fn set(&mut self, slot: u32, value: f64) {
        self[slot as usize & (SMALL_WORK - 1)] = value;
    }
}

/// One tape operation (flat, for a single jump table); operands are
/// work-array slots, `Powi` keeps its exponent in `b`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Op {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Atan2,
    Square,
    Powi,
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
    Sign,
}

impl Op {
    fn unary(op: UnaryOp) -> Self {
        match op {
            UnaryOp::Neg => Self::Neg,
            UnaryOp::Sqrt => Self::Sqrt,
            UnaryOp::Exp => Self::Exp,
            UnaryOp::Ln => Self::Ln,
            UnaryOp::Log10 => Self::Log10,
            UnaryOp::Sin => Self::Sin,
            UnaryOp::Cos => Self::Cos,
            UnaryOp::Tan => Self::Tan,
            UnaryOp::Asin => Self::Asin,
            UnaryOp::Acos => Self::Acos,
            UnaryOp::Atan => Self::Atan,
            UnaryOp::Sinh => Self::Sinh,
            UnaryOp::Cosh => Self::Cosh,
            UnaryOp::Tanh => Self::Tanh,
            UnaryOp::Abs => Self::Abs,
            UnaryOp::Sign => Self::Sign,
        }
    }

    fn binary(op: BinaryOp) -> Self {
        match op {
            BinaryOp::Add => Self::Add,
            BinaryOp::Sub => Self::Sub,
            BinaryOp::Mul => Self::Mul,
            BinaryOp::Div => Self::Div,
            BinaryOp::Pow => Self::Pow,
            BinaryOp::Atan2 => Self::Atan2,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Instr {
    dst: u32,
    a: u32,
    b: u32,
}

/// A stretch of instructions `start..end` of one operation.
#[derive(Debug, Clone, Copy)]
struct Run {
    op: Op,
    start: u32,
    end: u32,
}

/// Straight-line code computing a fixed list of outputs.
#[derive(Debug, Clone)]
pub(crate) struct Tape {
    instrs: Vec<Instr>,
    runs: Vec<Run>,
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
        // Level schedule: a node runs one level after its deepest operand.
        // Within a level the instructions are independent, so they are
        // grouped by operation: the evaluator then runs long stretches of one
        // operation without unpredictable branches.
        let mut level = vec![0u32; len];
        let mut schedule: Vec<(u32, Op, u32)> = Vec::new();
        for id in 0..len {
            if !needed[id] {
                continue;
            }
            let (op, l) = match g.nodes[id] {
                Node::Unary(op, a) => (Op::unary(op), level[a as usize]),
                Node::Powi(a, 2) => (Op::Square, level[a as usize]),
                Node::Powi(a, _) => (Op::Powi, level[a as usize]),
                Node::Binary(op, a, b) => {
                    (Op::binary(op), level[a as usize].max(level[b as usize]))
                }
                _ => continue,
            };
            level[id] = l + 1;
            schedule.push((l + 1, op, id as u32));
        }
        schedule.sort_unstable_by_key(|&(l, op, id)| (l, op as u8, id));
        // Last use of every computed node, as a schedule position; outputs
        // live to the end.
        let mut last_use = vec![0u32; len];
        for (p, &(_, _, id)) in schedule.iter().enumerate() {
            let p = p as u32;
            match g.nodes[id as usize] {
                Node::Unary(_, a) | Node::Powi(a, _) => {
                    last_use[a as usize] = last_use[a as usize].max(p)
                }
                Node::Binary(_, a, b) => {
                    last_use[a as usize] = last_use[a as usize].max(p);
                    last_use[b as usize] = last_use[b as usize].max(p);
                }
                _ => {}
            }
        }
        for &o in outputs {
            last_use[o as usize] = u32::MAX;
        }
        // Temporaries released at each schedule position (linear scan).
        let mut release_at: Vec<Vec<u32>> = vec![Vec::new(); schedule.len()];
        for &(_, _, id) in &schedule {
            let at = last_use[id as usize];
            if let Some(list) = release_at.get_mut(at as usize) {
                list.push(id);
            }
        }
        let mut free: Vec<u32> = Vec::new();
        let mut n_temps = 0u32;
        let mut instrs = Vec::with_capacity(schedule.len());
        let mut runs: Vec<Run> = Vec::new();
        for (p, &(_, op, id)) in schedule.iter().enumerate() {
            let (a, b) = match g.nodes[id as usize] {
                Node::Unary(_, a) => (slot[a as usize], 0),
                // The exponent's bits ride in the second operand.
                Node::Powi(a, n) => (slot[a as usize], n as u32),
                Node::Binary(_, a, b) => (slot[a as usize], slot[b as usize]),
                _ => continue,
            };
            // Operands are read before the destination is written, so a slot
            // freed by this very instruction may be its destination.
            for &r in &release_at[p] {
                free.push(slot[r as usize]);
            }
            let dst = free.pop().unwrap_or_else(|| {
                n_temps += 1;
                temp_base + n_temps - 1
            });
            slot[id as usize] = dst;
            let k = instrs.len() as u32;
            instrs.push(Instr { dst, a, b });
            match runs.last_mut() {
                Some(run) if run.op == op && run.end == k => run.end = k + 1,
                _ => runs.push(Run {
                    op,
                    start: k,
                    end: k + 1,
                }),
            }
        }
        init.resize((temp_base + n_temps) as usize, 0.0);
        let outputs = outputs.iter().map(|&o| slot[o as usize]).collect();
        Self {
            instrs,
            runs,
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

    /// A fresh work array for this tape: padded to [`SMALL_WORK`] slots when
    /// it fits, so that the evaluator can index it without bounds checks
    /// (the padding is never touched, so it costs address space only).
    pub(crate) fn work(&self) -> Vec<f64> {
        let mut work = if self.init.len() <= SMALL_WORK {
            vec![0.0; SMALL_WORK]
        } else {
            vec![0.0; self.init.len()]
        };
        work[..self.init.len()].copy_from_slice(&self.init);
        work
    }

    /// Runs the tape on `x` and `params`; results stay in `work` at
    /// [`Tape::outputs`]. `work` must come from [`Tape::work`].
    pub(crate) fn run(&self, x: &[f64], params: &[f64], work: &mut [f64]) {
        let n = self.n_vars.min(x.len());
        work[..n].copy_from_slice(&x[..n]);
        let p = self.n_params.min(params.len());
        work[self.n_vars..self.n_vars + p].copy_from_slice(&params[..p]);
        match <&mut [f64; SMALL_WORK]>::try_from(&mut *work) {
            Ok(small) => self.execute(small),
            Err(_) => self.execute(work),
        }
    }

    /// `out[k] = work[slots[k]]` (`work` from [`Tape::work`]).
    pub(crate) fn gather(work: &[f64], slots: &[u32], out: &mut [f64]) {
        fn copy<W: Slots + ?Sized>(work: &W, slots: &[u32], out: &mut [f64]) {
            for (o, &s) in out.iter_mut().zip(slots) {
                *o = work.get(s);
            }
        }
        match <&[f64; SMALL_WORK]>::try_from(work) {
            Ok(small) => copy(small, slots, out),
            Err(_) => copy(work, slots, out),
        }
    }

    /// `out[positions[k]] = work[slots[k]]` (`work` from [`Tape::work`]).
    pub(crate) fn scatter(work: &[f64], slots: &[u32], positions: &[usize], out: &mut [f64]) {
        fn copy<W: Slots + ?Sized>(work: &W, slots: &[u32], positions: &[usize], out: &mut [f64]) {
            for (&p, &s) in positions.iter().zip(slots) {
                out[p] = work.get(s);
            }
        }
        match <&[f64; SMALL_WORK]>::try_from(work) {
            Ok(small) => copy(small, slots, positions, out),
            Err(_) => copy(work, slots, positions, out),
        }
    }

    /// The instructions, over either kind of work array.
    fn execute<W: Slots + ?Sized>(&self, work: &mut W) {
        for run in &self.runs {
            let instrs = self
                .instrs
                .get(run.start as usize..run.end as usize)
                .unwrap_or(&[]);
            macro_rules! binary {
                (|$a:ident, $b:ident| $e:expr) => {
                    for i in instrs {
                        let $a = work.get(i.a);
                        let $b = work.get(i.b);
                        work.set(i.dst, $e);
                    }
                };
            }
            macro_rules! unary {
                (|$a:ident| $e:expr) => {
                    for i in instrs {
                        let $a = work.get(i.a);
                        work.set(i.dst, $e);
                    }
                };
            }
            match run.op {
                Op::Add => binary!(|a, b| a + b),
                Op::Sub => binary!(|a, b| a - b),
                Op::Mul => binary!(|a, b| a * b),
                Op::Div => binary!(|a, b| a / b),
                Op::Pow => binary!(|a, b| a.powf(b)),
                Op::Atan2 => binary!(|a, b| a.atan2(b)),
                Op::Square => unary!(|a| a * a),
                Op::Powi => {
                    for i in instrs {
                        work.set(i.dst, work.get(i.a).powi(i.b as i32));
                    }
                }
                Op::Neg => unary!(|a| -a),
                Op::Sqrt => unary!(|a| a.sqrt()),
                Op::Exp => unary!(|a| a.exp()),
                Op::Ln => unary!(|a| a.ln()),
                Op::Log10 => unary!(|a| a.log10()),
                Op::Sin => unary!(|a| a.sin()),
                Op::Cos => unary!(|a| a.cos()),
                Op::Tan => unary!(|a| a.tan()),
                Op::Asin => unary!(|a| a.asin()),
                Op::Acos => unary!(|a| a.acos()),
                Op::Atan => unary!(|a| a.atan()),
                Op::Sinh => unary!(|a| a.sinh()),
                Op::Cosh => unary!(|a| a.cosh()),
                Op::Tanh => unary!(|a| a.tanh()),
                Op::Abs => unary!(|a| a.abs()),
                Op::Sign => unary!(|a| sign(a)),
            }
        }
    }

    /// Number of runs of one operation (for statistics).
    pub(crate) fn runs(&self) -> usize {
        self.runs.len()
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

    #[test]
    fn large_work_arrays_take_the_checked_path_with_the_same_results() {
        // x_first * x_last + sin(x_last) over more variables than the
        // unchecked path's slots, and the same expression over two.
        let n = SMALL_WORK + 10;
        let expression = |last: u32| {
            let mut g = GraphData::default();
            let a = g.var(0);
            let b = g.var(last);
            let ab = g.mul(a, b);
            let s = g.unary(UnaryOp::Sin, b);
            let out = g.add(ab, s);
            (g, out)
        };
        let (g, out) = expression(n as u32 - 1);
        let big = Tape::compile(&g, &[out], n, 0);
        assert!(big.work_len() > SMALL_WORK);
        let mut x = vec![0.0; n];
        x[0] = 1.5;
        x[n - 1] = -0.25;
        let mut w = big.work();
        big.run(&x, &[], &mut w);
        let mut values = [0.0];
        Tape::gather(&w, &big.outputs, &mut values);

        let (g, out) = expression(1);
        let small = Tape::compile(&g, &[out], 2, 0);
        let mut w = small.work();
        assert_eq!(w.len(), SMALL_WORK);
        small.run(&[1.5, -0.25], &[], &mut w);
        let mut expected = [0.0];
        Tape::scatter(&w, &small.outputs, &[0], &mut expected);
        assert_eq!(values, expected);
        assert_eq!(values[0], 1.5 * -0.25 + (-0.25f64).sin());
    }
}
