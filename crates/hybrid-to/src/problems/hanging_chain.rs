//! The COPS hanging chain (Dolan, Moré & Munson 2004, problem 4).
//!
//! A chain of length `L = 4` and uniform density hangs between heights
//! `a = 1` (at `t = 0`) and `b = 3` (at `t = 1`); find the shape of least
//! potential energy. With the height `x1(t)`, its slope `u = x1'`, the
//! energy `x2' = x1 √(1 + u²)` and the arc length `x3' = √(1 + u²)`:
//! ```text
//! minimise    x2(1)
//! subject to  x1' = u,  x2' = x1 √(1+u²),  x3' = √(1+u²)   (trapezoidal rule, N segments)
//!             x1(0) = a,  x1(1) = b,  x2(0) = 0,  x3(0) = 0,  x3(1) = L
//! ```
//! Variables (`n = 4 (N + 1)`): `x = [u_0..u_N, x1_0..x1_N, x2_0..x2_N, x3_0..x3_N]`.
//! Constraints (`m = 3 N + 5`): for each segment `j` the three trapezoidal
//! defects (`x1`, `x2`, `x3`), then the five boundary conditions, all
//! equalities. The standard COPS starting point, with `t_k = k / N` and
//! `t_min = 1/4`, is `u = x3 = 4 |b - a| (t - t_min)`,
//! `x1 = 4 |b - a| t (t/2 - t_min) + a`, `x2 = x1 u`.
//! The optimal energy is about 5.0685 for large `N`.

use crate::model::{
    Bounds, ExprGraph, ModelError, Problem, ProblemBuilder, Scalar, Term, VarBlock,
};

/// Chain length `L`.
pub const CHAIN_LENGTH: f64 = 4.0;
/// Height at `t = 0`.
pub const CHAIN_START_HEIGHT: f64 = 1.0;
/// Height at `t = 1`.
pub const CHAIN_END_HEIGHT: f64 = 3.0;

/// Trapezoidal defects of one segment. Inputs `[u_j, u_j+1, x1_j, x1_j+1,
/// x2_j, x2_j+1, x3_j, x3_j+1]`, outputs the `x1`, `x2`, `x3` defects.
#[derive(Debug, Clone, Copy)]
pub struct ChainSegment {
    /// Segment length in `t`, `h = 1/N`.
    pub h: f64,
}

impl Term for ChainSegment {
    fn n_inputs(&self) -> usize {
        8
    }
    fn dim(&self) -> usize {
        3
    }
    fn eval<S: Scalar>(&self, x: &[S], out: &mut [S]) {
        let (u0, u1, a0, a1, e0, e1, l0, l1) = (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]);
        let s0 = (u0.square() + 1.0).sqrt();
        let s1 = (u1.square() + 1.0).sqrt();
        let half_h = 0.5 * self.h;
        out[0] = a1 - a0 - (u0 + u1) * half_h;
        out[1] = e1 - e0 - (a0 * s0 + a1 * s1) * half_h;
        out[2] = l1 - l0 - (s0 + s1) * half_h;
    }
}

/// The hanging chain with `n_segments` segments, at its standard start.
///
/// # Errors
/// [`ModelError::Empty`] when `n_segments == 0`.
///
/// # Example
/// ```
/// use hybrid_to::{problems::hanging_chain, Nlp};
/// let chain = hanging_chain(100)?;
/// assert_eq!(chain.dims().n, 404);
/// assert_eq!(chain.dims().m, 305);
/// # Ok::<(), hybrid_to::model::ModelError>(())
/// ```
pub fn hanging_chain(n_segments: usize) -> Result<Problem, ModelError> {
    if n_segments == 0 {
        return Err(ModelError::Empty {
            name: "hanging chain segments".to_owned(),
        });
    }
    let nh = n_segments;
    let h = 1.0 / nh as f64;
    let (a, b, len) = (CHAIN_START_HEIGHT, CHAIN_END_HEIGHT, CHAIN_LENGTH);
    let tmin = if b > a { 0.25 } else { 0.75 };
    let slope = |t: f64| 4.0 * (b - a).abs() * (t - tmin);
    let height = |t: f64| 4.0 * (b - a).abs() * t * (0.5 * t - tmin) + a;
    let ts: Vec<f64> = (0..=nh).map(|k| k as f64 * h).collect();
    let graph = ExprGraph::new();
    let mut builder = ProblemBuilder::new(&graph);
    let u = builder.add_block(
        VarBlock::new("u", nh + 1).with_initial(ts.iter().map(|&t| slope(t)).collect()),
    )?;
    let x1 = builder.add_block(
        VarBlock::new("x1", nh + 1).with_initial(ts.iter().map(|&t| height(t)).collect()),
    )?;
    let x2 = builder.add_block(
        VarBlock::new("x2", nh + 1)
            .with_initial(ts.iter().map(|&t| height(t) * slope(t)).collect()),
    )?;
    let x3 = builder.add_block(
        VarBlock::new("x3", nh + 1).with_initial(ts.iter().map(|&t| slope(t)).collect()),
    )?;
    let segment = ChainSegment { h };
    for j in 0..nh {
        let mut vars = Vec::with_capacity(8);
        for block in [u, x1, x2, x3] {
            vars.push(builder.var(block, j)?);
            vars.push(builder.var(block, j + 1)?);
        }
        builder.add_constraint(&format!("segment {j}"), &vars, &segment, Bounds::zero(3))?;
    }
    let energy = builder.var(x2, nh)?;
    builder.add_cost_fn("potential energy", &[energy], 1, |x, out| out[0] = x[0])?;
    let boundary = [
        ("x1", x1, 0, a),
        ("x1", x1, nh, b),
        ("x2", x2, 0, 0.0),
        ("x3", x3, 0, 0.0),
        ("x3", x3, nh, len),
    ];
    for (name, block, k, value) in boundary {
        let v = builder.var(block, k)?;
        let term = format!("boundary {name}[{k}]");
        builder.add_constraint_fn(&term, &[v], Bounds::equal(vec![value]), |x, out| {
            out[0] = x[0];
        })?;
    }
    builder.build()
}
