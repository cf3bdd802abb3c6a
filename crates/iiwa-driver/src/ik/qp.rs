//! A box-constrained QP with block-diagonal 7×7 Hessian blocks, solved by
//! Clarabel with the sparsity fixed at set-up and only data updated per cycle.
//!
//! Clarabel's form: `min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ≥ 0`, here with
//! `A = [I; −I]` and `b = [upper; −lower]`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{SMatrix, SVector};

use super::IkStatus;
use crate::error::{DriverError, Result};

pub(crate) struct BoxQp {
    n: usize,
    solver: DefaultSolver<f64>,
    p_values: Vec<f64>,
    q_values: Vec<f64>,
    b_values: Vec<f64>,
}

impl std::fmt::Debug for BoxQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BoxQp")
            .field("n", &self.n)
            .finish_non_exhaustive()
    }
}

/// Entries of one upper-triangular 7×7 block, column-major.
const BLOCK_NNZ: usize = 28;

impl BoxQp {
    pub(crate) fn new(blocks: usize, max_iter: u32) -> Result<Self> {
        let n = 7 * blocks;
        // P: upper triangle of each diagonal block, initialised to identity.
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::with_capacity(BLOCK_NNZ * blocks);
        let mut nzval = Vec::with_capacity(BLOCK_NNZ * blocks);
        colptr.push(0);
        for c in 0..n {
            let base = c - c % 7;
            for r in base..=c {
                rowval.push(r);
                nzval.push(if r == c { 1.0 } else { 0.0 });
            }
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(n, n, colptr, rowval, nzval.clone());
        // A = [I; −I].
        let a_colptr: Vec<usize> = (0..=n).map(|c| 2 * c).collect();
        let a_rowval: Vec<usize> = (0..n).flat_map(|c| [c, n + c]).collect();
        let a_nzval: Vec<f64> = (0..n).flat_map(|_| [1.0, -1.0]).collect();
        let a = CscMatrix::new(2 * n, n, a_colptr, a_rowval, a_nzval);
        let q = vec![0.0; n];
        let b = vec![1.0; 2 * n];
        let settings = DefaultSettings {
            verbose: false,
            presolve_enable: false,
            iterative_refinement_enable: false,
            max_iter,
            ..DefaultSettings::default()
        };
        let cones = [SupportedConeT::NonnegativeConeT(2 * n)];
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).map_err(|e| {
            DriverError::QpSetup {
                reason: e.to_string(),
            }
        })?;
        if !solver.is_data_update_allowed() {
            return Err(DriverError::QpSetup {
                reason: "Clarabel does not allow data updates for this problem".into(),
            });
        }
        Ok(Self {
            n,
            solver,
            p_values: nzval,
            q_values: q,
            b_values: b,
        })
    }

    /// Sets block `k`'s Hessian (symmetric, upper triangle used) and gradient.
    pub(crate) fn set_block(&mut self, k: usize, h: &SMatrix<f64, 7, 7>, g: &SVector<f64, 7>) {
        let offset = BLOCK_NNZ * k;
        let mut idx = 0;
        for c in 0..7 {
            for r in 0..=c {
                if let Some(v) = self.p_values.get_mut(offset + idx) {
                    *v = 0.5 * (h[(r, c)] + h[(c, r)]);
                }
                idx += 1;
            }
            if let Some(v) = self.q_values.get_mut(7 * k + c) {
                *v = g[c];
            }
        }
    }

    /// Solves with `lower ≤ x ≤ upper`; returns the status and iterations.
    pub(crate) fn solve(&mut self, lower: &[f64], upper: &[f64]) -> (IkStatus, u32) {
        for i in 0..self.n {
            let (lo, hi) = (
                lower.get(i).copied().unwrap_or(0.0),
                upper.get(i).copied().unwrap_or(0.0),
            );
            if let Some(v) = self.b_values.get_mut(i) {
                *v = hi;
            }
            if let Some(v) = self.b_values.get_mut(self.n + i) {
                *v = -lo;
            }
        }
        let updated = self.solver.update_P(&self.p_values).is_ok()
            && self.solver.update_q(&self.q_values).is_ok()
            && self.solver.update_b(&self.b_values).is_ok();
        if !updated {
            return (IkStatus::Fallback, 0);
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        let status = match sol.status {
            SolverStatus::Solved => IkStatus::Solved,
            SolverStatus::AlmostSolved => IkStatus::ReducedAccuracy,
            _ => IkStatus::Fallback,
        };
        let finite = sol.x.iter().all(|x| x.is_finite());
        (
            if finite { status } else { IkStatus::Fallback },
            sol.iterations,
        )
    }

    /// Component `i` of the last solution (0 if absent).
    pub(crate) fn solution(&self, i: usize) -> f64 {
        self.solver.solution.x.get(i).copied().unwrap_or(0.0)
    }
}
