//! The SQP step QP on the crate's active-set solver: translation of the
//! linearisation at `x` into the solver's data and of its solution back.

use super::problem::BoundKind;
use super::qp::QpSolution;
use crate::nlp::NlpDims;
use crate::solvers::qp::{ActiveSetQp, ActiveSetSettings, ActiveSetStatus, QpStructure, QpValues};

/// The linearisation the step QP is built from (scaled problem).
pub(crate) struct StepInput<'a> {
    /// Lagrangian Hessian values in the problem's (lower-triangle) order.
    pub(crate) hessian: &'a [f64],
    pub(crate) gradient: &'a [f64],
    pub(crate) jacobian: &'a [f64],
    /// Constraint values `c` of `g_l ≤ c + J d ≤ g_u`.
    pub(crate) constraints: &'a [f64],
    pub(crate) g_lower: &'a [f64],
    pub(crate) g_upper: &'a [f64],
    pub(crate) x: &'a [f64],
    pub(crate) x_lower: &'a [f64],
    pub(crate) x_upper: &'a [f64],
}

/// The active-set QP with its right-hand-side buffers.
pub(crate) struct ActiveSetStep {
    qp: ActiveSetQp,
    row_lower: Vec<f64>,
    row_upper: Vec<f64>,
    d_lower: Vec<f64>,
    d_upper: Vec<f64>,
    hess_rows: Vec<usize>,
    hess_cols: Vec<usize>,
    /// `z_u − z_l` for seeding.
    bound_work: Vec<f64>,
}

impl ActiveSetStep {
    /// Lays out and analyses the KKT matrix of the step QP.
    pub(crate) fn new(dims: &NlpDims, x_kinds: &[BoundKind]) -> Result<Self, String> {
        let structure = QpStructure {
            n: dims.n,
            m: dims.m,
            hessian: dims.hessian.clone(),
            constraints: dims.jacobian.clone(),
            bounded: x_kinds.iter().map(|k| *k != BoundKind::Free).collect(),
        };
        let qp = ActiveSetQp::new(&structure, ActiveSetSettings::default())
            .map_err(|e| e.to_string())?;
        Ok(Self {
            qp,
            row_lower: vec![0.0; dims.m],
            row_upper: vec![0.0; dims.m],
            d_lower: vec![0.0; dims.n],
            d_upper: vec![0.0; dims.n],
            hess_rows: dims.hessian.rows.clone(),
            hess_cols: dims.hessian.cols.clone(),
            bound_work: vec![0.0; dims.n],
        })
    }

    /// Solves the step QP into `out`; `same_matrices` reuses the previous
    /// factorisation (second-order correction). False if not solved.
    pub(crate) fn solve(
        &mut self,
        input: &StepInput<'_>,
        same_matrices: bool,
        out: &mut QpSolution,
    ) -> bool {
        for i in 0..self.row_lower.len() {
            self.row_lower[i] = input.g_lower[i] - input.constraints[i];
            self.row_upper[i] = input.g_upper[i] - input.constraints[i];
        }
        for j in 0..self.d_lower.len() {
            self.d_lower[j] = input.x_lower[j] - input.x[j];
            self.d_upper[j] = input.x_upper[j] - input.x[j];
        }
        let values = QpValues {
            hessian: input.hessian,
            gradient: input.gradient,
            constraints: input.jacobian,
            lower: &self.row_lower,
            upper: &self.row_upper,
            x_lower: &self.d_lower,
            x_upper: &self.d_upper,
        };
        let status = if same_matrices {
            self.qp.solve_same_matrices(&values)
        } else {
            self.qp.solve(&values)
        };
        out.iterations = u32::try_from(self.qp.iterations()).unwrap_or(u32::MAX);
        if status != ActiveSetStatus::Solved {
            tracing::debug!(?status, "SQP: active-set QP not solved");
            return false;
        }
        out.step.copy_from_slice(self.qp.x());
        self.qp
            .multipliers_into(&mut out.lambda, &mut out.z_lower, &mut out.z_upper);
        true
    }

    /// Seeds the working set from (scaled) multipliers above `relative`
    /// times the largest of them (at least `relative`).
    pub(crate) fn seed(&mut self, lambda: &[f64], z_lower: &[f64], z_upper: &[f64], relative: f64) {
        let largest = lambda
            .iter()
            .chain(z_lower)
            .chain(z_upper)
            .fold(0.0_f64, |a, v| a.max(v.abs()));
        for ((b, &u), &l) in self.bound_work.iter_mut().zip(z_upper).zip(z_lower) {
            *b = u - l;
        }
        let threshold = relative * largest.max(1.0);
        self.qp
            .seed_working_set(lambda, &self.bound_work, threshold);
    }

    /// The Hessian shift of the last solve.
    pub(crate) fn shift(&self) -> f64 {
        self.qp.hessian_shift()
    }

    /// `dᵀ (H + δ I) d` for the Hessian values of the last solve.
    pub(crate) fn quadratic_form(&self, hessian: &[f64], d: &[f64]) -> f64 {
        let mut sum = self.shift() * d.iter().map(|v| v * v).sum::<f64>();
        for ((&r, &c), &h) in self.hess_rows.iter().zip(&self.hess_cols).zip(hessian) {
            let v = h * d[r] * d[c];
            sum += if r == c { v } else { 2.0 * v };
        }
        sum
    }
}
