//! Small hand-written problems for the interior-point tests.
#![allow(dead_code, clippy::needless_range_loop)]

use hybrid_to::{
    EvalError, EvalOutput, EvalRequest, Iterate, Nlp, NlpBounds, NlpDims, SparsityPattern,
};

/// Dense lower-triangle pattern of an `n × n` matrix.
pub fn dense_lower(n: usize) -> SparsityPattern {
    let mut p = SparsityPattern::empty(n, n);
    for i in 0..n {
        for j in 0..=i {
            p.rows.push(i);
            p.cols.push(j);
        }
    }
    p
}

/// Dense `m × n` pattern, row-major.
pub fn dense(m: usize, n: usize) -> SparsityPattern {
    let mut p = SparsityPattern::empty(m, n);
    for i in 0..m {
        for j in 0..n {
            p.rows.push(i);
            p.cols.push(j);
        }
    }
    p
}

/// HS071: `min x1 x4 (x1 + x2 + x3) + x3` s.t. `x1 x2 x3 x4 ≥ 25`,
/// `Σ x² = 40`, `1 ≤ x ≤ 5`; f* = 17.0140173.
#[derive(Debug, Clone, Default)]
pub struct Hs071;

impl Nlp for Hs071 {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 4,
            m: 2,
            jacobian: dense(2, 4),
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
        if r.objective {
            out.objective = x1 * x4 * (x1 + x2 + x3) + x3;
        }
        if r.gradient {
            out.gradient.copy_from_slice(&[
                x4 * (2.0 * x1 + x2 + x3),
                x1 * x4,
                x1 * x4 + 1.0,
                x1 * (x1 + x2 + x3),
            ]);
        }
        if r.constraints {
            out.constraints[0] = x1 * x2 * x3 * x4;
            out.constraints[1] = x1 * x1 + x2 * x2 + x3 * x3 + x4 * x4;
        }
        if r.jacobian {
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
        }
        if let Some(h) = r.hessian {
            let s = h.objective_factor;
            let (l0, l1) = (h.lambda[0], h.lambda[1]);
            // Lower triangle row-major: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) ...
            out.hessian.copy_from_slice(&[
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
            ]);
        }
        Ok(())
    }
}

/// `min ½ xᵀ P x + qᵀ x` s.t. `l ≤ A x ≤ u`, `x_l ≤ x ≤ x_u` (dense data).
#[derive(Debug, Clone)]
pub struct Qp {
    pub p: Vec<Vec<f64>>,
    pub q: Vec<f64>,
    pub a: Vec<Vec<f64>>,
    pub l: Vec<f64>,
    pub u: Vec<f64>,
    pub xl: Vec<f64>,
    pub xu: Vec<f64>,
    pub x0: Vec<f64>,
}

impl Nlp for Qp {
    fn dims(&self) -> NlpDims {
        let n = self.q.len();
        NlpDims {
            n,
            m: self.a.len(),
            jacobian: dense(self.a.len(), n),
            hessian: dense_lower(n),
        }
    }
    fn bounds(&self, out: &mut NlpBounds) {
        *out = NlpBounds {
            x_lower: self.xl.clone(),
            x_upper: self.xu.clone(),
            g_lower: self.l.clone(),
            g_upper: self.u.clone(),
        };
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
        let n = self.q.len();
        let px: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| self.p[i][j] * x[j]).sum())
            .collect();
        if r.objective {
            out.objective = (0..n).map(|i| 0.5 * x[i] * px[i] + self.q[i] * x[i]).sum();
        }
        if r.gradient {
            for i in 0..n {
                out.gradient[i] = px[i] + self.q[i];
            }
        }
        if r.constraints {
            for (k, row) in self.a.iter().enumerate() {
                out.constraints[k] = row.iter().zip(x).map(|(a, x)| a * x).sum();
            }
        }
        if r.jacobian {
            let mut k = 0;
            for row in &self.a {
                for v in row {
                    out.jacobian[k] = *v;
                    k += 1;
                }
            }
        }
        if let Some(h) = r.hessian {
            let mut k = 0;
            for i in 0..n {
                for j in 0..=i {
                    out.hessian[k] = h.objective_factor * self.p[i][j];
                    k += 1;
                }
            }
        }
        Ok(())
    }
}
