//! The QP sub-problem in Clarabel's cone form, built once and updated in place.
//!
//! In the step `d` (and, in elastic mode, slacks `p, q ≥ 0` per constraint):
//!
//! ```text
//! minimise  ½ dᵀ H d + ∇fᵀ d  (+ ν Σ (pᵢ + qᵢ))
//! s.t.      g_l ≤ c + J d (+ p − q) ≤ g_u,     x_l ≤ x + d ≤ x_u
//! ```
//!
//! Clarabel wants `A z + s = b`, `s ∈ K` with `K` = zero cone (equalities:
//! `g_l = g_u` and fixed variables) × non-negative cone (each finite side of
//! each inequality and bound, and the slacks). Only finite sides become rows,
//! so the layout depends on which bounds are finite; it is rebuilt only when
//! that pattern changes. The matrices keep their structure between
//! iterations and are overwritten in place (Clarabel's data updates), so a
//! QP solve after set-up allocates nothing.

use super::problem::BoundKind;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// One row of the cone-form constraint matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Row {
    /// `J_i d (+p−q) = g_l − c` (zero cone).
    ConstraintEq(usize),
    /// `J_i d (+p−q) ≤ g_u − c`.
    ConstraintUpper(usize),
    /// `−J_i d (−p+q) ≤ c − g_l`.
    ConstraintLower(usize),
    /// `d_j = x_l − x` (zero cone).
    VariableEq(usize),
    /// `d_j ≤ x_u − x`.
    VariableUpper(usize),
    /// `−d_j ≤ x − x_l`.
    VariableLower(usize),
    /// `−slack ≤ 0`.
    Slack,
}

/// Where a value of the cone matrix comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    /// `sign ·` Jacobian entry.
    Jacobian(usize, f64),
    /// A constant.
    Constant(f64),
}

/// The upper triangle of the QP Hessian (`n × n`, diagonal always present).
#[derive(Debug, Clone)]
pub(crate) struct HessianPattern {
    /// CSC column pointers (`n + 1`).
    pub(crate) colptr: Vec<usize>,
    /// CSC row indices.
    pub(crate) rowval: Vec<usize>,
    /// Position of each diagonal entry in `rowval`.
    pub(crate) diagonal: Vec<usize>,
}

impl HessianPattern {
    /// Builds the CSC upper triangle from `(row, col)` pairs of the upper
    /// triangle (duplicates merged); the diagonal is added. Returns the
    /// pattern and, for each input pair, its position.
    pub(crate) fn from_upper_pairs(n: usize, pairs: &[(usize, usize)]) -> (Self, Vec<usize>) {
        let mut all: Vec<(usize, usize)> = pairs
            .iter()
            .map(|&(r, c)| (c, r))
            .chain((0..n).map(|j| (j, j)))
            .collect();
        all.sort_unstable();
        all.dedup();
        let mut colptr = vec![0; n + 1];
        for &(c, _) in &all {
            colptr[c + 1] += 1;
        }
        for j in 0..n {
            colptr[j + 1] += colptr[j];
        }
        let rowval: Vec<usize> = all.iter().map(|&(_, r)| r).collect();
        let position = |r: usize, c: usize| -> usize {
            let start = colptr[c];
            start + rowval[start..colptr[c + 1]].partition_point(|&x| x < r)
        };
        let diagonal = (0..n).map(|j| position(j, j)).collect();
        let positions = pairs.iter().map(|&(r, c)| position(r, c)).collect();
        (
            Self {
                colptr,
                rowval,
                diagonal,
            },
            positions,
        )
    }

    /// Number of stored entries.
    pub(crate) fn nnz(&self) -> usize {
        self.rowval.len()
    }
}

/// The data of one QP (all in the scaled problem).
pub(crate) struct QpData<'a> {
    /// Upper-triangle Hessian values in [`HessianPattern`] order.
    pub(crate) hessian: &'a [f64],
    /// Objective gradient (`n`).
    pub(crate) gradient: &'a [f64],
    /// Constraint values `c` used in the linearisation (`m`).
    pub(crate) constraints: &'a [f64],
    /// Jacobian values in the problem's triplet order.
    pub(crate) jacobian: &'a [f64],
    /// Current point (`n`).
    pub(crate) x: &'a [f64],
    /// Bounds (constraint bounds scaled).
    pub(crate) x_lower: &'a [f64],
    /// Upper variable bounds.
    pub(crate) x_upper: &'a [f64],
    /// Lower constraint bounds (scaled).
    pub(crate) g_lower: &'a [f64],
    /// Upper constraint bounds (scaled).
    pub(crate) g_upper: &'a [f64],
    /// Penalty on elastic slacks (ignored in normal mode).
    pub(crate) elastic_penalty: f64,
}

/// How a QP solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum QpStatus {
    /// Solved (possibly to Clarabel's reduced accuracy).
    Solved,
    /// The linearised constraints are inconsistent.
    Infeasible,
    /// Clarabel failed (iteration limit, numerical trouble).
    Failed,
}

/// The primal-dual QP solution in NLP terms.
#[derive(Debug, Clone, Default)]
pub(crate) struct QpSolution {
    /// Step (`n`).
    pub(crate) step: Vec<f64>,
    /// Constraint multipliers (`m`, scaled problem).
    pub(crate) lambda: Vec<f64>,
    /// Lower-bound multipliers (`n`).
    pub(crate) z_lower: Vec<f64>,
    /// Upper-bound multipliers (`n`).
    pub(crate) z_upper: Vec<f64>,
    /// Interior-point iterations of the QP solver.
    pub(crate) iterations: u32,
}

impl QpSolution {
    pub(crate) fn new(n: usize, m: usize) -> Self {
        Self {
            step: vec![0.0; n],
            lambda: vec![0.0; m],
            z_lower: vec![0.0; n],
            z_upper: vec![0.0; n],
            iterations: 0,
        }
    }
}

/// One QP (normal or elastic) with its Clarabel solver.
pub(crate) struct QpInstance {
    n: usize,
    m: usize,
    elastic: bool,
    rows: Vec<Row>,
    cones: Vec<SupportedConeT<f64>>,
    p: CscMatrix<f64>,
    a: CscMatrix<f64>,
    a_sources: Vec<Source>,
    q: Vec<f64>,
    b: Vec<f64>,
    settings: DefaultSettings<f64>,
    solver: Option<DefaultSolver<f64>>,
    /// Rebuild Clarabel's solver for every QP instead of updating it.
    rebuild_each_solve: bool,
}

/// Inputs of [`QpInstance::new`].
pub(crate) struct QpStructure<'a> {
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) jac_rows: &'a [usize],
    pub(crate) jac_cols: &'a [usize],
    pub(crate) hessian: &'a HessianPattern,
    pub(crate) x_kinds: &'a [BoundKind],
    pub(crate) g_kinds: &'a [BoundKind],
    pub(crate) elastic: bool,
}

impl QpInstance {
    /// Lays out rows and builds the matrix structures (no Clarabel call yet).
    pub(crate) fn new(s: &QpStructure<'_>, tol: f64, max_iter: u32) -> Self {
        let (n, m) = (s.n, s.m);
        let nvars = if s.elastic { n + 2 * m } else { n };
        let mut rows = Vec::new();
        for (i, k) in s.g_kinds.iter().enumerate() {
            if *k == BoundKind::Fixed {
                rows.push(Row::ConstraintEq(i));
            }
        }
        for (j, k) in s.x_kinds.iter().enumerate() {
            if *k == BoundKind::Fixed {
                rows.push(Row::VariableEq(j));
            }
        }
        let n_zero = rows.len();
        for (i, k) in s.g_kinds.iter().enumerate() {
            if k.has_upper() {
                rows.push(Row::ConstraintUpper(i));
            }
            if k.has_lower() {
                rows.push(Row::ConstraintLower(i));
            }
        }
        for (j, k) in s.x_kinds.iter().enumerate() {
            if k.has_upper() {
                rows.push(Row::VariableUpper(j));
            }
            if k.has_lower() {
                rows.push(Row::VariableLower(j));
            }
        }
        let first_slack_row = rows.len();
        if s.elastic {
            rows.extend(std::iter::repeat_n(Row::Slack, 2 * m));
        }
        let n_nonneg = rows.len() - n_zero;

        // Rows of each constraint with their sign.
        let mut constraint_rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); m];
        for (ri, row) in rows.iter().enumerate() {
            match *row {
                Row::ConstraintEq(i) | Row::ConstraintUpper(i) => {
                    constraint_rows[i].push((ri, 1.0))
                }
                Row::ConstraintLower(i) => constraint_rows[i].push((ri, -1.0)),
                _ => {}
            }
        }
        let mut triplets: Vec<(usize, usize, Source)> = Vec::new();
        for (k, (&r, &c)) in s.jac_rows.iter().zip(s.jac_cols).enumerate() {
            for &(ri, sign) in &constraint_rows[r] {
                triplets.push((c, ri, Source::Jacobian(k, sign)));
            }
        }
        for (ri, row) in rows.iter().enumerate() {
            match *row {
                Row::VariableEq(j) | Row::VariableUpper(j) => {
                    triplets.push((j, ri, Source::Constant(1.0)));
                }
                Row::VariableLower(j) => triplets.push((j, ri, Source::Constant(-1.0))),
                _ => {}
            }
        }
        if s.elastic {
            for (i, list) in constraint_rows.iter().enumerate() {
                for &(ri, sign) in list {
                    triplets.push((n + i, ri, Source::Constant(sign)));
                    triplets.push((n + m + i, ri, Source::Constant(-sign)));
                }
            }
            for k in 0..2 * m {
                triplets.push((n + k, first_slack_row + k, Source::Constant(-1.0)));
            }
        }
        triplets.sort_unstable_by_key(|&(c, r, _)| (c, r));
        let mut colptr = vec![0; nvars + 1];
        for &(c, _, _) in &triplets {
            colptr[c + 1] += 1;
        }
        for j in 0..nvars {
            colptr[j + 1] += colptr[j];
        }
        let rowval = triplets.iter().map(|&(_, r, _)| r).collect();
        let a_sources: Vec<Source> = triplets.iter().map(|&(_, _, src)| src).collect();
        let a = CscMatrix::new(
            rows.len(),
            nvars,
            colptr,
            rowval,
            vec![0.0; a_sources.len()],
        );

        let mut p_colptr = s.hessian.colptr.clone();
        let last = p_colptr.last().copied().unwrap_or(0);
        p_colptr.resize(nvars + 1, last);
        let p = CscMatrix::new(
            nvars,
            nvars,
            p_colptr,
            s.hessian.rowval.clone(),
            vec![0.0; s.hessian.nnz()],
        );

        let mut cones = Vec::new();
        if n_zero > 0 {
            cones.push(SupportedConeT::ZeroConeT(n_zero));
        }
        if n_nonneg > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(n_nonneg));
        }
        let settings = DefaultSettings {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            max_iter,
            tol_gap_abs: tol,
            tol_gap_rel: tol,
            tol_feas: tol,
            ..DefaultSettings::default()
        };
        let nrows = rows.len();
        Self {
            n,
            m,
            elastic: s.elastic,
            rows,
            cones,
            p,
            a,
            a_sources,
            q: vec![0.0; nvars],
            b: vec![0.0; nrows],
            settings,
            solver: None,
            rebuild_each_solve: false,
        }
    }

    /// Forces a fresh Clarabel set-up for every solve (for measurements).
    pub(crate) fn set_rebuild_each_solve(&mut self, rebuild: bool) {
        self.rebuild_each_solve = rebuild;
    }

    /// Fills the data and sets up Clarabel's solver now, without solving.
    pub(crate) fn prepare(&mut self, data: &QpData<'_>) -> Result<(), String> {
        self.fill(data);
        self.solver = Some(self.new_solver()?);
        Ok(())
    }

    /// Clarabel's set-up on the current data.
    fn new_solver(&self) -> Result<DefaultSolver<f64>, String> {
        DefaultSolver::new(
            &self.p,
            &self.q,
            &self.a,
            &self.b,
            &self.cones,
            self.settings.clone(),
        )
        .map_err(|e| e.to_string())
    }

    /// Writes all data of the QP (matrices, vectors).
    fn fill(&mut self, data: &QpData<'_>) {
        let n = self.n;
        self.p.nzval.copy_from_slice(data.hessian);
        for (v, src) in self.a.nzval.iter_mut().zip(&self.a_sources) {
            *v = match *src {
                Source::Jacobian(k, sign) => sign * data.jacobian.get(k).copied().unwrap_or(0.0),
                Source::Constant(c) => c,
            };
        }
        self.q[..n].copy_from_slice(data.gradient);
        if self.elastic {
            self.q[n..]
                .iter_mut()
                .for_each(|v| *v = data.elastic_penalty);
        }
        self.fill_b(data);
    }

    /// Writes the right-hand side only (for the second-order correction).
    fn fill_b(&mut self, data: &QpData<'_>) {
        for (b, row) in self.b.iter_mut().zip(&self.rows) {
            *b = match *row {
                Row::ConstraintEq(i) => data.g_lower[i] - data.constraints[i],
                Row::ConstraintUpper(i) => data.g_upper[i] - data.constraints[i],
                Row::ConstraintLower(i) => data.constraints[i] - data.g_lower[i],
                Row::VariableEq(j) => data.x_lower[j] - data.x[j],
                Row::VariableUpper(j) => data.x_upper[j] - data.x[j],
                Row::VariableLower(j) => data.x[j] - data.x_lower[j],
                Row::Slack => 0.0,
            };
        }
    }

    /// Solves the QP for `data`; `rhs_only` keeps the matrices and `q` of the
    /// previous solve and changes `b` only.
    pub(crate) fn solve(
        &mut self,
        data: &QpData<'_>,
        rhs_only: bool,
        out: &mut QpSolution,
    ) -> Result<QpStatus, String> {
        if rhs_only && self.solver.is_some() {
            self.fill_b(data);
        } else {
            self.fill(data);
        }
        let reuse = !self.rebuild_each_solve;
        let solver = match (self.solver.as_mut(), reuse) {
            (Some(solver), true) => {
                let updated = if rhs_only {
                    solver.update_b(&self.b)
                } else {
                    solver.update_data(&self.p.nzval, &self.q, &self.a.nzval, &self.b)
                };
                updated.map_err(|e| e.to_string())?;
                solver
            }
            _ => {
                let solver = self.new_solver()?;
                self.solver.insert(solver)
            }
        };
        solver.solve();
        let sol = &solver.solution;
        out.iterations = sol.iterations;
        let status = match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => QpStatus::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return Ok(QpStatus::Infeasible)
            }
            _ => return Ok(QpStatus::Failed),
        };
        out.step.copy_from_slice(&sol.x[..self.n]);
        out.lambda.iter_mut().for_each(|v| *v = 0.0);
        out.z_lower.iter_mut().for_each(|v| *v = 0.0);
        out.z_upper.iter_mut().for_each(|v| *v = 0.0);
        for (row, &z) in self.rows.iter().zip(&sol.z) {
            match *row {
                Row::ConstraintEq(i) | Row::ConstraintUpper(i) => out.lambda[i] += z,
                Row::ConstraintLower(i) => out.lambda[i] -= z,
                Row::VariableEq(j) => {
                    out.z_upper[j] = z.max(0.0);
                    out.z_lower[j] = (-z).max(0.0);
                }
                Row::VariableUpper(j) => out.z_upper[j] = z,
                Row::VariableLower(j) => out.z_lower[j] = z,
                Row::Slack => {}
            }
        }
        debug_assert_eq!(out.lambda.len(), self.m);
        Ok(status)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hessian_pattern_adds_the_diagonal_and_locates_entries() {
        // Lower-triangle entries (1,0) and (1,1) given as upper pairs (0,1), (1,1).
        let (p, pos) = HessianPattern::from_upper_pairs(3, &[(0, 1), (1, 1)]);
        assert_eq!(p.colptr, vec![0, 1, 3, 4]);
        assert_eq!(p.rowval, vec![0, 0, 1, 2]);
        assert_eq!(p.diagonal, vec![0, 2, 3]);
        assert_eq!(pos, vec![1, 2]);
    }

    /// min ½‖d‖² − d₀ s.t. d₀ + d₁ ≤ 0.5 (c = 0), 0 ≤ x + d with x = 0.
    #[test]
    fn small_qp_solution_and_multipliers() {
        let (hp, _) = HessianPattern::from_upper_pairs(2, &[]);
        let structure = QpStructure {
            n: 2,
            m: 1,
            jac_rows: &[0, 0],
            jac_cols: &[0, 1],
            hessian: &hp,
            x_kinds: &[BoundKind::Lower, BoundKind::Lower],
            g_kinds: &[BoundKind::Upper],
            elastic: false,
        };
        let mut qp = QpInstance::new(&structure, 1e-10, 100);
        let data = QpData {
            hessian: &[1.0, 1.0],
            gradient: &[-1.0, 0.0],
            constraints: &[0.0],
            jacobian: &[1.0, 1.0],
            x: &[0.0, 0.0],
            x_lower: &[0.0, 0.0],
            x_upper: &[f64::INFINITY, f64::INFINITY],
            g_lower: &[f64::NEG_INFINITY],
            g_upper: &[0.5],
            elastic_penalty: 0.0,
        };
        let mut out = QpSolution::new(2, 1);
        assert_eq!(qp.solve(&data, false, &mut out), Ok(QpStatus::Solved));
        // Optimum d = (0.5, 0) with λ = 0.5 and z_lower[1] = 0.5.
        assert!((out.step[0] - 0.5).abs() < 1e-8 && out.step[1].abs() < 1e-8);
        assert!((out.lambda[0] - 0.5).abs() < 1e-7);
        assert!((out.z_lower[1] - 0.5).abs() < 1e-7);
        // Stationarity: H d + ∇f + Jᵀλ − z_l + z_u = 0.
        let r0 = out.step[0] - 1.0 + out.lambda[0] - out.z_lower[0] + out.z_upper[0];
        let r1 = out.step[1] + out.lambda[0] - out.z_lower[1] + out.z_upper[1];
        assert!(r0.abs() < 1e-7 && r1.abs() < 1e-7);
        // Re-solve with a new right-hand side through the update path.
        let data2 = QpData {
            g_upper: &[0.25],
            ..data
        };
        assert_eq!(qp.solve(&data2, true, &mut out), Ok(QpStatus::Solved));
        assert!((out.step[0] - 0.25).abs() < 1e-8);
    }

    #[test]
    fn inconsistent_linearisation_is_infeasible_and_elastic_is_not() {
        let (hp, _) = HessianPattern::from_upper_pairs(1, &[]);
        let mut structure = QpStructure {
            n: 1,
            m: 2,
            jac_rows: &[0, 1],
            jac_cols: &[0, 0],
            hessian: &hp,
            x_kinds: &[BoundKind::Free],
            g_kinds: &[BoundKind::Lower, BoundKind::Upper],
            elastic: false,
        };
        let data = QpData {
            hessian: &[1.0],
            gradient: &[0.0],
            constraints: &[0.0, 0.0],
            jacobian: &[1.0, 1.0],
            x: &[0.0],
            x_lower: &[f64::NEG_INFINITY],
            x_upper: &[f64::INFINITY],
            g_lower: &[1.0, f64::NEG_INFINITY],
            g_upper: &[f64::INFINITY, -1.0],
            elastic_penalty: 10.0,
        };
        let mut out = QpSolution::new(1, 2);
        let mut qp = QpInstance::new(&structure, 1e-10, 100);
        assert_eq!(qp.solve(&data, false, &mut out), Ok(QpStatus::Infeasible));
        structure.elastic = true;
        let mut qp = QpInstance::new(&structure, 1e-10, 100);
        assert_eq!(qp.solve(&data, false, &mut out), Ok(QpStatus::Solved));
        assert!(out.step[0].abs() < 1e-6);
    }
}
