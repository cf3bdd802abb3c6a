//! Hand-written test problems for the SQP tests and benchmarks.
#![allow(dead_code)]

pub mod random_qp;

use hybrid_to::{
    EvalError, EvalOutput, EvalRequest, Iterate, Nlp, NlpBounds, NlpDims, SparsityPattern,
};

fn dense_jacobian(m: usize, n: usize) -> SparsityPattern {
    SparsityPattern {
        nrows: m,
        ncols: n,
        rows: (0..m).flat_map(|i| std::iter::repeat_n(i, n)).collect(),
        cols: (0..m).flat_map(|_| 0..n).collect(),
    }
}

fn dense_lower(n: usize) -> SparsityPattern {
    let pairs: Vec<(usize, usize)> = (0..n).flat_map(|r| (0..=r).map(move |c| (r, c))).collect();
    SparsityPattern {
        nrows: n,
        ncols: n,
        rows: pairs.iter().map(|p| p.0).collect(),
        cols: pairs.iter().map(|p| p.1).collect(),
    }
}

/// `min ½ xᵀPx + qᵀx  s.t.  g_l ≤ A x ≤ g_u, x_l ≤ x ≤ x_u` with dense data.
#[derive(Debug, Clone)]
pub struct DenseQp {
    pub n: usize,
    pub m: usize,
    /// Row-major `n × n`, symmetric positive definite.
    pub p: Vec<f64>,
    pub q: Vec<f64>,
    /// Row-major `m × n`.
    pub a: Vec<f64>,
    pub bounds: NlpBounds,
    pub x0: Vec<f64>,
}

impl Nlp for DenseQp {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: self.n,
            m: self.m,
            jacobian: dense_jacobian(self.m, self.n),
            hessian: dense_lower(self.n),
        }
    }
    fn bounds(&self, out: &mut NlpBounds) {
        out.clone_from(&self.bounds);
    }
    fn initial_point(&self, out: &mut Iterate) {
        *out = Iterate::primal(self.x0.clone());
    }
    fn eval(
        &mut self,
        x: &[f64],
        r: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        let n = self.n;
        let mut f = 0.0;
        for i in 0..n {
            let px: f64 = (0..n).map(|j| self.p[i * n + j] * x[j]).sum();
            f += 0.5 * x[i] * px + self.q[i] * x[i];
            out.gradient[i] = px + self.q[i];
        }
        out.objective = f;
        for i in 0..self.m {
            out.constraints[i] = (0..n).map(|j| self.a[i * n + j] * x[j]).sum();
        }
        out.jacobian.copy_from_slice(&self.a);
        if let Some(h) = r.hessian {
            let mut k = 0;
            for row in 0..n {
                for col in 0..=row {
                    out.hessian[k] = h.objective_factor * self.p[row * n + col];
                    k += 1;
                }
            }
        }
        Ok(())
    }
}

/// HS071, Ipopt's canonical example: f* = 17.0140173.
#[derive(Debug, Clone, Default)]
pub struct Hs071;

impl Nlp for Hs071 {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 4,
            m: 2,
            jacobian: dense_jacobian(2, 4),
            hessian: dense_lower(4),
        }
    }
    fn bounds(&self, out: &mut NlpBounds) {
        *out = NlpBounds {
            x_lower: vec![1.0; 4],
            x_upper: vec![5.0; 4],
            g_lower: vec![25.0, 40.0],
            g_upper: vec![f64::INFINITY, 40.0],
        };
    }
    fn initial_point(&self, out: &mut Iterate) {
        *out = Iterate::primal(vec![1.0, 5.0, 5.0, 1.0]);
    }
    fn eval(
        &mut self,
        x: &[f64],
        r: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        let (x1, x2, x3, x4) = (x[0], x[1], x[2], x[3]);
        out.objective = x1 * x4 * (x1 + x2 + x3) + x3;
        out.gradient.copy_from_slice(&[
            x4 * (2.0 * x1 + x2 + x3),
            x1 * x4,
            x1 * x4 + 1.0,
            x1 * (x1 + x2 + x3),
        ]);
        out.constraints[0] = x1 * x2 * x3 * x4;
        out.constraints[1] = x1 * x1 + x2 * x2 + x3 * x3 + x4 * x4;
        out.jacobian.copy_from_slice(&[
            x2 * x3 * x4,
            x1 * x3 * x4,
            x1 * x2 * x4,
            x1 * x2 * x3,
            2.0 * x1,
            2.0 * x2,
            2.0 * x3,
            2.0 * x4,
        ]);
        if let Some(h) = r.hessian {
            let (s, l0, l1) = (h.objective_factor, h.lambda[0], h.lambda[1]);
            // Lower triangle row by row: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) ... (3,3).
            let v = [
                s * 2.0 * x4 + l1 * 2.0,
                s * x4 + l0 * x3 * x4,
                l1 * 2.0,
                s * x4 + l0 * x2 * x4,
                l0 * x1 * x4,
                l1 * 2.0,
                s * (2.0 * x1 + x2 + x3) + l0 * x2 * x3,
                s * x1 + l0 * x1 * x3,
                s * x1 + l0 * x1 * x2,
                l1 * 2.0,
            ];
            out.hessian.copy_from_slice(&v);
        }
        Ok(())
    }
}

/// Rosenbrock on the unit disk: `min 100 (y − x²)² + (1 − x)²  s.t.  x² + y² ≤ 1`.
#[derive(Debug, Clone, Default)]
pub struct DiskRosenbrock;

impl Nlp for DiskRosenbrock {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 2,
            m: 1,
            jacobian: dense_jacobian(1, 2),
            hessian: dense_lower(2),
        }
    }
    fn bounds(&self, out: &mut NlpBounds) {
        *out = NlpBounds::unbounded(2, 1);
        out.g_upper[0] = 1.0;
    }
    fn initial_point(&self, out: &mut Iterate) {
        *out = Iterate::primal(vec![-1.2, 1.0]);
    }
    fn eval(
        &mut self,
        x: &[f64],
        r: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        let (a, b) = (x[0], x[1]);
        out.objective = 100.0 * (b - a * a).powi(2) + (1.0 - a).powi(2);
        out.gradient[0] = -400.0 * a * (b - a * a) - 2.0 * (1.0 - a);
        out.gradient[1] = 200.0 * (b - a * a);
        out.constraints[0] = a * a + b * b;
        out.jacobian.copy_from_slice(&[2.0 * a, 2.0 * b]);
        if let Some(h) = r.hessian {
            let s = h.objective_factor;
            let l = h.lambda[0];
            out.hessian[0] = s * (1200.0 * a * a - 400.0 * b + 2.0) + 2.0 * l;
            out.hessian[1] = s * (-400.0 * a);
            out.hessian[2] = s * 200.0 + 2.0 * l;
        }
        Ok(())
    }
}

/// Contradictory constraints `x₀ + x₁ ≥ 2`, `x₀ + x₁ ≤ 1` (optionally with
/// a nonlinear objective).
#[derive(Debug, Clone, Default)]
pub struct Contradictory;

impl Nlp for Contradictory {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 2,
            m: 2,
            jacobian: dense_jacobian(2, 2),
            hessian: dense_lower(2),
        }
    }
    fn bounds(&self, out: &mut NlpBounds) {
        *out = NlpBounds::unbounded(2, 2);
        out.g_lower[0] = 2.0;
        out.g_upper[1] = 1.0;
    }
    fn initial_point(&self, out: &mut Iterate) {
        *out = Iterate::primal(vec![3.0, -1.0]);
    }
    fn eval(
        &mut self,
        x: &[f64],
        r: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        out.objective = x[0].powi(4) + x[1] * x[1];
        out.gradient
            .copy_from_slice(&[4.0 * x[0].powi(3), 2.0 * x[1]]);
        let s = x[0] + x[1];
        out.constraints.copy_from_slice(&[s, s]);
        out.jacobian.copy_from_slice(&[1.0, 1.0, 1.0, 1.0]);
        if let Some(h) = r.hessian {
            let f = h.objective_factor;
            out.hessian
                .copy_from_slice(&[f * 12.0 * x[0] * x[0], 0.0, 2.0 * f]);
        }
        Ok(())
    }
}

/// A circle constraint outside the variable box: `x² + y² ≤ 1`, `x ≥ 2`.
#[derive(Debug, Clone, Default)]
pub struct DiskOutsideBox;

impl Nlp for DiskOutsideBox {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 2,
            m: 1,
            jacobian: dense_jacobian(1, 2),
            hessian: dense_lower(2),
        }
    }
    fn bounds(&self, out: &mut NlpBounds) {
        *out = NlpBounds::unbounded(2, 1);
        out.x_lower[0] = 2.0;
        out.g_upper[0] = 1.0;
    }
    fn initial_point(&self, out: &mut Iterate) {
        *out = Iterate::primal(vec![3.0, 1.0]);
    }
    fn eval(
        &mut self,
        x: &[f64],
        r: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        out.objective = x[0] + x[1];
        out.gradient.copy_from_slice(&[1.0, 1.0]);
        out.constraints[0] = x[0] * x[0] + x[1] * x[1];
        out.jacobian.copy_from_slice(&[2.0 * x[0], 2.0 * x[1]]);
        if let Some(h) = r.hessian {
            let l = h.lambda[0];
            out.hessian.copy_from_slice(&[2.0 * l, 0.0, 2.0 * l]);
        }
        Ok(())
    }
}

/// Returns NaN in the objective once `x₀ > threshold` (NaN everywhere when
/// the threshold is −∞).
#[derive(Debug, Clone)]
pub struct NanObjective {
    pub threshold: f64,
}

impl Nlp for NanObjective {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 1,
            m: 0,
            jacobian: SparsityPattern::empty(0, 1),
            hessian: dense_lower(1),
        }
    }
    fn bounds(&self, out: &mut NlpBounds) {
        *out = NlpBounds::unbounded(1, 0);
    }
    fn initial_point(&self, out: &mut Iterate) {
        *out = Iterate::primal(vec![0.0]);
    }
    fn eval(
        &mut self,
        x: &[f64],
        r: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        let nan = x[0] > self.threshold;
        out.objective = if nan { f64::NAN } else { (x[0] - 5.0).powi(2) };
        out.gradient[0] = 2.0 * (x[0] - 5.0);
        if let Some(h) = r.hessian {
            out.hessian[0] = 2.0 * h.objective_factor;
        }
        Ok(())
    }
}

/// The COPS hanging chain (Dolan, Moré & Munson 2004) written by hand:
/// chain of length `L = 4` between heights `a = 1` and `b` over `[0, 1]`,
/// `nh` intervals, trapezoidal rule. Variables per node `(u, x₁, x₂, x₃)`:
/// slope, height, potential-energy integral, length integral.
/// `b` can change between solves (it enters through the bounds).
#[derive(Debug, Clone)]
pub struct HandChain {
    pub nh: usize,
    pub b: f64,
}

impl HandChain {
    pub const A: f64 = 1.0;
    pub const LENGTH: f64 = 4.0;

    fn var(j: usize, k: usize) -> usize {
        4 * j + k
    }
}

impl Nlp for HandChain {
    fn dims(&self) -> NlpDims {
        let nh = self.nh;
        let n = 4 * (nh + 1);
        let m = 3 * nh;
        let mut rows = Vec::new();
        let mut cols = Vec::new();
        for j in 0..nh {
            // x1: x1[j+1] − x1[j] − h/2 (u[j] + u[j+1])
            for c in [
                Self::var(j, 1),
                Self::var(j + 1, 1),
                Self::var(j, 0),
                Self::var(j + 1, 0),
            ] {
                rows.push(3 * j);
                cols.push(c);
            }
            // x2: x2[j+1] − x2[j] − h/2 (x1[j] s[j] + x1[j+1] s[j+1])
            for c in [
                Self::var(j, 2),
                Self::var(j + 1, 2),
                Self::var(j, 0),
                Self::var(j + 1, 0),
                Self::var(j, 1),
                Self::var(j + 1, 1),
            ] {
                rows.push(3 * j + 1);
                cols.push(c);
            }
            // x3: x3[j+1] − x3[j] − h/2 (s[j] + s[j+1])
            for c in [
                Self::var(j, 3),
                Self::var(j + 1, 3),
                Self::var(j, 0),
                Self::var(j + 1, 0),
            ] {
                rows.push(3 * j + 2);
                cols.push(c);
            }
        }
        let mut hr = Vec::new();
        let mut hc = Vec::new();
        for j in 0..=nh {
            // (u,u) and (x1,u) per node.
            hr.push(Self::var(j, 0));
            hc.push(Self::var(j, 0));
            hr.push(Self::var(j, 1));
            hc.push(Self::var(j, 0));
        }
        NlpDims {
            n,
            m,
            jacobian: SparsityPattern {
                nrows: m,
                ncols: n,
                rows,
                cols,
            },
            hessian: SparsityPattern {
                nrows: n,
                ncols: n,
                rows: hr,
                cols: hc,
            },
        }
    }

    fn bounds(&self, out: &mut NlpBounds) {
        let nh = self.nh;
        let n = 4 * (nh + 1);
        for v in [
            &mut out.x_lower,
            &mut out.x_upper,
            &mut out.g_lower,
            &mut out.g_upper,
        ] {
            v.clear();
        }
        out.x_lower.resize(n, f64::NEG_INFINITY);
        out.x_upper.resize(n, f64::INFINITY);
        out.g_lower.resize(3 * nh, 0.0);
        out.g_upper.resize(3 * nh, 0.0);
        let mut fix = |i: usize, v: f64| {
            out.x_lower[i] = v;
            out.x_upper[i] = v;
        };
        fix(Self::var(0, 1), Self::A);
        fix(Self::var(nh, 1), self.b);
        fix(Self::var(0, 2), 0.0);
        fix(Self::var(0, 3), 0.0);
        fix(Self::var(nh, 3), Self::LENGTH);
    }

    fn initial_point(&self, out: &mut Iterate) {
        // COPS start: u = 4|b − a|(t − t_min), x1 its integral, x2, x3 by the trapezoidal rule.
        let nh = self.nh;
        let h = 1.0 / nh as f64;
        let (a, b) = (Self::A, self.b);
        let tmin = if b > a { 0.25 } else { 0.75 };
        let mut x = vec![0.0; 4 * (nh + 1)];
        for j in 0..=nh {
            let t = j as f64 * h;
            x[Self::var(j, 0)] = 4.0 * (b - a).abs() * (t - tmin);
            x[Self::var(j, 1)] = 4.0 * (b - a).abs() * t * (0.5 * t - tmin) + a;
        }
        for j in 0..nh {
            let (u0, u1) = (x[Self::var(j, 0)], x[Self::var(j + 1, 0)]);
            let (s0, s1) = ((1.0 + u0 * u0).sqrt(), (1.0 + u1 * u1).sqrt());
            let (y0, y1) = (x[Self::var(j, 1)], x[Self::var(j + 1, 1)]);
            x[Self::var(j + 1, 2)] = x[Self::var(j, 2)] + 0.5 * h * (y0 * s0 + y1 * s1);
            x[Self::var(j + 1, 3)] = x[Self::var(j, 3)] + 0.5 * h * (s0 + s1);
        }
        *out = Iterate::primal(x);
    }

    fn eval(
        &mut self,
        x: &[f64],
        r: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        let nh = self.nh;
        let h = 1.0 / nh as f64;
        let hh = 0.5 * h;
        out.objective = x[Self::var(nh, 2)];
        out.gradient.iter_mut().for_each(|g| *g = 0.0);
        out.gradient[Self::var(nh, 2)] = 1.0;
        let s = |u: f64| (1.0 + u * u).sqrt();
        let mut k = 0;
        for j in 0..nh {
            let (u0, u1) = (x[Self::var(j, 0)], x[Self::var(j + 1, 0)]);
            let (y0, y1) = (x[Self::var(j, 1)], x[Self::var(j + 1, 1)]);
            let (s0, s1) = (s(u0), s(u1));
            out.constraints[3 * j] = y1 - y0 - hh * (u0 + u1);
            out.constraints[3 * j + 1] =
                x[Self::var(j + 1, 2)] - x[Self::var(j, 2)] - hh * (y0 * s0 + y1 * s1);
            out.constraints[3 * j + 2] =
                x[Self::var(j + 1, 3)] - x[Self::var(j, 3)] - hh * (s0 + s1);
            // Order as in dims.
            let ordered = [
                -1.0,
                1.0,
                -hh,
                -hh,
                -1.0,
                1.0,
                -hh * y0 * u0 / s0,
                -hh * y1 * u1 / s1,
                -hh * s0,
                -hh * s1,
                -1.0,
                1.0,
                -hh * u0 / s0,
                -hh * u1 / s1,
            ];
            out.jacobian[k..k + 14].copy_from_slice(&ordered);
            k += 14;
        }
        if let Some(hr) = r.hessian {
            out.hessian.iter_mut().for_each(|v| *v = 0.0);
            for j in 0..nh {
                let l2 = hr.lambda[3 * j + 1];
                let l3 = hr.lambda[3 * j + 2];
                for (node, _) in [(j, 0), (j + 1, 1)] {
                    let u = x[Self::var(node, 0)];
                    let y = x[Self::var(node, 1)];
                    let su = s(u);
                    let d2s = 1.0 / (su * su * su);
                    // −hh (λ₂ y s''(u) + λ₃ s''(u)) on (u,u); −hh λ₂ s'(u) on (x1,u).
                    out.hessian[2 * node] += -hh * (l2 * y + l3) * d2s;
                    out.hessian[2 * node + 1] += -hh * l2 * u / su;
                }
            }
        }
        Ok(())
    }
}
