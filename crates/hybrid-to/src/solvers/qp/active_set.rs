//! The primal-dual active-set iteration (see the [module docs](super)).

use super::kkt::{FillInput, KktLayout};
use super::{ActiveSetSettings, QpError};
use crate::linalg::{SimplicialLdlt, SymmetricFactor};
use crate::nlp::SparsityPattern;

/// Ipopt's growth of the Hessian shift after a first failure (`κ̄⁺`).
const GROW_FIRST: f64 = 100.0;
/// Growth of the Hessian shift otherwise (`κ⁺`).
const GROW: f64 = 8.0;
/// Decrease of the remembered shift for the next solve (`κ⁻`).
const SHRINK: f64 = 1.0 / 3.0;
/// Smallest shift tried after a remembered one.
const SHIFT_MIN: f64 = 1e-20;
/// Full primal-dual updates before only the single worst row may change.
const CYCLE_GUARD: usize = 8;
/// Primal-dual iterations after which a solve restarts with the dual method
/// ([`ActiveSetQp::dual_fallback`]): the single-row updates can cycle too.
const DUAL_FALLBACK_AFTER: usize = 3 * CYCLE_GUARD;
/// Largest regularisation of the working rows' pivots (relative to each
/// row's largest entry) tried after zero pivots on rows.
const MAX_ROW_REGULARIZATION: f64 = 1e-5;

/// The structure of a QP: fixed for the solver's lifetime.
#[derive(Debug, Clone, PartialEq)]
pub struct QpStructure {
    /// Number of variables `n`.
    pub n: usize,
    /// Number of constraint rows `m`.
    pub m: usize,
    /// Lower triangle of `H` (`n × n`; diagonal entries optional).
    pub hessian: SparsityPattern,
    /// Pattern of `A` (`m × n`).
    pub constraints: SparsityPattern,
    /// Which variables may have a finite bound (`n`); the others must stay
    /// unbounded in every [`QpValues`].
    pub bounded: Vec<bool>,
}

/// The numbers of one QP, in the order of the [`QpStructure`]'s patterns.
#[derive(Debug, Clone, Copy)]
pub struct QpValues<'a> {
    /// Values of `H` (lower-triangle entries).
    pub hessian: &'a [f64],
    /// Linear term `q` (`n`).
    pub gradient: &'a [f64],
    /// Values of `A`.
    pub constraints: &'a [f64],
    /// Lower sides `l` of the rows (`m`, `−∞` allowed).
    pub lower: &'a [f64],
    /// Upper sides `u` of the rows (`m`, `+∞` allowed).
    pub upper: &'a [f64],
    /// Lower bounds `d_l` (`n`).
    pub x_lower: &'a [f64],
    /// Upper bounds `d_u` (`n`).
    pub x_upper: &'a [f64],
}

/// Where a row (constraint or bound) is in the working set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum RowState {
    /// Not in the working set (multiplier zero).
    #[default]
    Inactive,
    /// Held at its lower side (equalities too).
    Lower,
    /// Held at its upper side.
    Upper,
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum ActiveSetStatus {
    /// A verified KKT point of the (possibly `δ_w`-shifted) QP.
    Solved,
    /// The working set kept changing until the iteration limit.
    IterationLimit,
    /// No Hessian shift gave the right inertia, or the final point failed
    /// the feasibility / stationarity / sign checks.
    NumericalFailure,
    /// Wrong lengths, non-finite values, `l > u`, or a finite bound on a
    /// variable declared unbounded in the structure.
    InvalidData,
}

/// The active-set QP solver; keeps its working set between solves.
///
/// # Example
/// ```
/// use hybrid_to::solvers::qp::{ActiveSetQp, ActiveSetSettings, ActiveSetStatus, QpStructure, QpValues};
/// use hybrid_to::SparsityPattern;
/// // min ½‖d‖² − d₀  s.t.  d₀ + d₁ ≤ 0.5
/// let structure = QpStructure {
///     n: 2,
///     m: 1,
///     hessian: SparsityPattern { nrows: 2, ncols: 2, rows: vec![0, 1], cols: vec![0, 1] },
///     constraints: SparsityPattern { nrows: 1, ncols: 2, rows: vec![0, 0], cols: vec![0, 1] },
///     bounded: vec![false, false],
/// };
/// let mut qp = ActiveSetQp::new(&structure, ActiveSetSettings::default()).unwrap();
/// let inf = f64::INFINITY;
/// let status = qp.solve(&QpValues {
///     hessian: &[1.0, 1.0],
///     gradient: &[-1.0, 0.0],
///     constraints: &[1.0, 1.0],
///     lower: &[-inf],
///     upper: &[0.5],
///     x_lower: &[-inf, -inf],
///     x_upper: &[inf, inf],
/// });
/// assert_eq!(status, ActiveSetStatus::Solved);
/// approx::assert_relative_eq!(qp.x()[0], 0.75, epsilon = 1e-9);
/// approx::assert_relative_eq!(qp.constraint_multipliers()[0], 0.25, epsilon = 1e-9);
/// ```
#[derive(Debug, Clone)]
pub struct ActiveSetQp {
    settings: ActiveSetSettings,
    layout: KktLayout,
    factor: SimplicialLdlt,
    values: Vec<f64>,
    exact: Vec<f64>,
    state: Vec<RowState>,
    active: Vec<bool>,
    row_lower: Vec<f64>,
    row_upper: Vec<f64>,
    row_value: Vec<f64>,
    solution: Vec<f64>,
    rhs: Vec<f64>,
    residual: Vec<f64>,
    work: Vec<f64>,
    /// The factor matches the current working set and matrices.
    factor_valid: bool,
    shift: f64,
    last_shift: f64,
    iterations: usize,
    factorizations: usize,
    residual_norm: f64,
}

impl ActiveSetQp {
    /// Lays out the KKT matrix and runs its symbolic analysis.
    ///
    /// # Errors
    /// [`QpError::InvalidSetting`] or [`QpError::InvalidStructure`].
    pub fn new(structure: &QpStructure, settings: ActiveSetSettings) -> Result<Self, QpError> {
        settings.validate()?;
        let layout = KktLayout::new(
            structure.n,
            structure.m,
            &structure.hessian,
            &structure.constraints,
            &structure.bounded,
        )
        .map_err(QpError::InvalidStructure)?;
        let mut factor = SimplicialLdlt::new();
        factor
            .analyse(&layout.pattern)
            .map_err(|e| QpError::InvalidStructure(e.to_string()))?;
        let (dim, rows, nnz) = (layout.dim(), layout.rows(), layout.pattern.nnz());
        Ok(Self {
            settings,
            layout,
            factor,
            values: vec![0.0; nnz],
            exact: vec![0.0; nnz],
            state: vec![RowState::Inactive; rows],
            active: vec![false; rows],
            row_lower: vec![0.0; rows],
            row_upper: vec![0.0; rows],
            row_value: vec![0.0; rows],
            solution: vec![0.0; dim],
            rhs: vec![0.0; dim],
            residual: vec![0.0; dim],
            work: vec![0.0; dim],
            factor_valid: false,
            shift: 0.0,
            last_shift: 0.0,
            iterations: 0,
            factorizations: 0,
            residual_norm: 0.0,
        })
    }

    /// Solves the QP, starting from the working set of the previous solve
    /// (or the seeded one).
    pub fn solve(&mut self, values: &QpValues<'_>) -> ActiveSetStatus {
        self.factor_valid = false;
        self.run(values)
    }

    /// Solves a QP whose `H` and `A` are those of the previous solve (only
    /// `q` and the bounds changed, e.g. a second-order correction): the
    /// factorisation is reused while the working set stays the same.
    pub fn solve_same_matrices(&mut self, values: &QpValues<'_>) -> ActiveSetStatus {
        self.run(values)
    }

    /// The primal solution `d` of the last solve.
    pub fn x(&self) -> &[f64] {
        &self.solution[..self.layout.n]
    }

    /// Multipliers `λ` of the constraint rows (`Hd + q + Aᵀλ − z_l + z_u = 0`;
    /// `λ > 0` at an upper side, `< 0` at a lower side).
    pub fn constraint_multipliers(&self) -> &[f64] {
        &self.solution[self.layout.n..self.layout.n + self.layout.m]
    }

    /// Writes the constraint and bound multipliers (`z_l, z_u ≥ 0`).
    /// Buffers of the wrong length are left untouched.
    pub fn multipliers_into(&self, lambda: &mut [f64], z_lower: &mut [f64], z_upper: &mut [f64]) {
        let (n, m) = (self.layout.n, self.layout.m);
        if lambda.len() != m || z_lower.len() != n || z_upper.len() != n {
            return;
        }
        lambda.copy_from_slice(self.constraint_multipliers());
        z_lower.iter_mut().for_each(|z| *z = 0.0);
        z_upper.iter_mut().for_each(|z| *z = 0.0);
        for (k, &j) in self.layout.bounded.iter().enumerate() {
            let y = self.solution[n + m + k];
            z_upper[j] = y.max(0.0);
            z_lower[j] = (-y).max(0.0);
        }
    }

    /// The working set: constraint rows first, then the bounded variables in
    /// increasing index order.
    pub fn working_set(&self) -> &[RowState] {
        &self.state
    }

    /// Empties the working set (equalities re-enter at the next solve).
    pub fn reset_working_set(&mut self) {
        self.state.iter_mut().for_each(|s| *s = RowState::Inactive);
        self.factor_valid = false;
    }

    /// Seeds the working set from multipliers: a row whose multiplier exceeds
    /// `threshold` in magnitude is held at the side its sign names.
    /// `bound_multipliers[j]` is `z_u − z_l` of variable `j`. A restart: the
    /// remembered Hessian shift is forgotten too. Wrong lengths leave the
    /// working set unchanged.
    pub fn seed_working_set(
        &mut self,
        constraint_multipliers: &[f64],
        bound_multipliers: &[f64],
        threshold: f64,
    ) {
        let (n, m) = (self.layout.n, self.layout.m);
        if constraint_multipliers.len() != m || bound_multipliers.len() != n {
            return;
        }
        let side = |y: f64| {
            if y > threshold {
                RowState::Upper
            } else if y < -threshold {
                RowState::Lower
            } else {
                RowState::Inactive
            }
        };
        for (s, &y) in self.state.iter_mut().zip(constraint_multipliers) {
            *s = side(y);
        }
        for (k, &j) in self.layout.bounded.iter().enumerate() {
            self.state[m + k] = side(bound_multipliers[j]);
        }
        self.factor_valid = false;
        self.last_shift = 0.0;
    }

    /// Working-set iterations (factorised working sets) of the last solve.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// Numeric factorisations of the last solve (inertia corrections included).
    pub fn factorizations(&self) -> usize {
        self.factorizations
    }

    /// Max-norm of the KKT residual (unregularised system) of the last
    /// linear solve, after iterative refinement.
    pub fn residual_norm(&self) -> f64 {
        self.residual_norm
    }

    /// Entries of the KKT factor `L` (below the diagonal): the work of one
    /// factorisation grows with it.
    pub fn factor_nnz(&self) -> usize {
        self.factor.factor_nnz()
    }

    /// Dimension of the KKT matrix (`n` + constraint rows + bounded variables).
    pub fn kkt_dim(&self) -> usize {
        self.layout.dim()
    }

    /// The Hessian shift `δ_w` of the last solve (0 if none was needed).
    pub fn hessian_shift(&self) -> f64 {
        self.shift
    }

    /// Checks lengths and values; writes the row bounds.
    fn load_bounds(&mut self, v: &QpValues<'_>) -> bool {
        let (n, m) = (self.layout.n, self.layout.m);
        let lengths_ok = v.hessian.len() == self.layout.hessian_slot.len()
            && v.constraints.len() == self.layout.jacobian_slot.len()
            && v.gradient.len() == n
            && v.x_lower.len() == n
            && v.x_upper.len() == n
            && v.lower.len() == m
            && v.upper.len() == m;
        if !lengths_ok {
            return false;
        }
        let finite = |s: &[f64]| s.iter().all(|a| a.is_finite());
        if !(finite(v.hessian) && finite(v.constraints) && finite(v.gradient)) {
            return false;
        }
        let consistent = |l: f64, u: f64| {
            !(l.is_nan() || u.is_nan() || l > u || l == f64::INFINITY || u == f64::NEG_INFINITY)
        };
        for i in 0..m {
            if !consistent(v.lower[i], v.upper[i]) {
                return false;
            }
            self.row_lower[i] = v.lower[i];
            self.row_upper[i] = v.upper[i];
        }
        for j in 0..n {
            let (l, u) = (v.x_lower[j], v.x_upper[j]);
            if !consistent(l, u) {
                return false;
            }
            match self.layout.bound_row_of.get(j) {
                Some(&k) if k != usize::MAX => {
                    self.row_lower[m + k] = l;
                    self.row_upper[m + k] = u;
                }
                _ if l.is_finite() || u.is_finite() => return false,
                _ => {}
            }
        }
        true
    }

    /// Makes the working set consistent with the bounds: equalities held,
    /// infinite sides released.
    fn sanitise_state(&mut self) -> bool {
        let mut changed = false;
        for r in 0..self.state.len() {
            let (l, u) = (self.row_lower[r], self.row_upper[r]);
            let new = if l == u {
                RowState::Lower
            } else {
                match self.state[r] {
                    RowState::Lower if !l.is_finite() => RowState::Inactive,
                    RowState::Upper if !u.is_finite() => RowState::Inactive,
                    s => s,
                }
            };
            changed |= new != self.state[r];
            self.state[r] = new;
        }
        changed
    }

    fn run(&mut self, v: &QpValues<'_>) -> ActiveSetStatus {
        self.iterations = 0;
        self.factorizations = 0;
        if !self.load_bounds(v) {
            self.factor_valid = false;
            return ActiveSetStatus::InvalidData;
        }
        if self.sanitise_state() {
            self.factor_valid = false;
        }
        if !self.factor_valid {
            self.shift = 0.0;
        }
        let q_scale = 1.0 + v.gradient.iter().fold(0.0_f64, |a, g| a.max(g.abs()));
        while self.iterations < self.settings.max_iter {
            self.iterations += 1;
            if !self.factor_valid && !self.factorise(v) {
                return ActiveSetStatus::NumericalFailure;
            }
            if !self.solve_kkt(v) {
                return ActiveSetStatus::NumericalFailure;
            }
            self.compute_row_values(v);
            if self.iterations == DUAL_FALLBACK_AFTER {
                return self.dual_fallback(v, q_scale);
            }
            if !self.update_working_set(q_scale) {
                return if self.verify(v, q_scale) {
                    self.last_shift = self.shift;
                    ActiveSetStatus::Solved
                } else {
                    ActiveSetStatus::NumericalFailure
                };
            }
            self.factor_valid = false;
        }
        ActiveSetStatus::IterationLimit
    }

    /// Goldfarb–Idnani's dual active-set method, for when the primal-dual updates
    /// cycle: from the equality-constrained minimum, add the most violated row; along
    /// the segment to the minimum with it held at its side, the first working row whose
    /// multiplier would change sign leaves the working set (partial step) until the row
    /// is reached (full step). Each step raises the dual objective, so no working set
    /// repeats and the method ends for a strictly convex QP. Slower than the
    /// primal-dual updates (one row per factorisation), hence only a fallback.
    fn dual_fallback(&mut self, v: &QpValues<'_>, q_scale: f64) -> ActiveSetStatus {
        for r in 0..self.state.len() {
            self.state[r] = if self.row_lower[r] == self.row_upper[r] {
                RowState::Lower
            } else {
                RowState::Inactive
            };
        }
        let n = self.layout.n;
        let budget = self.settings.max_iter.max(4 * self.state.len());
        let mut steps = 0;
        self.factor_valid = false;
        if !self.factorise(v) || !self.solve_kkt(v) {
            return ActiveSetStatus::NumericalFailure;
        }
        let mut point = self.solution.clone();
        loop {
            self.solution.copy_from_slice(&point);
            self.compute_row_values(v);
            let mut pick: Option<(usize, RowState, f64)> = None;
            for r in 0..self.state.len() {
                if self.state[r] != RowState::Inactive {
                    continue;
                }
                let (l, u, value) = (self.row_lower[r], self.row_upper[r], self.row_value[r]);
                let tol = |b: f64| self.settings.primal_tol * (1.0 + b.abs());
                let candidate = if u.is_finite() && value > u + tol(u) {
                    Some((RowState::Upper, (value - u) / (1.0 + u.abs())))
                } else if l.is_finite() && value < l - tol(l) {
                    Some((RowState::Lower, (l - value) / (1.0 + l.abs())))
                } else {
                    None
                };
                if let Some((side, measure)) = candidate {
                    if pick.is_none_or(|(_, _, m)| measure > m) {
                        pick = Some((r, side, measure));
                    }
                }
            }
            let Some((added, side, _)) = pick else {
                return if self.verify(v, q_scale) {
                    self.last_shift = self.shift;
                    ActiveSetStatus::Solved
                } else {
                    ActiveSetStatus::NumericalFailure
                };
            };
            self.state[added] = side;
            loop {
                steps += 1;
                self.iterations += 1;
                if steps > budget {
                    return ActiveSetStatus::IterationLimit;
                }
                self.factor_valid = false;
                if !self.factorise(v) || !self.solve_kkt(v) {
                    return ActiveSetStatus::NumericalFailure;
                }
                // Multipliers move linearly from `point` to the full step.
                let mut t = 1.0;
                let mut blocking = None;
                for r in 0..self.state.len() {
                    if r == added || self.row_lower[r] == self.row_upper[r] {
                        continue;
                    }
                    let (from, to) = (point[n + r], self.solution[n + r]);
                    let wrong = match self.state[r] {
                        RowState::Upper => to < 0.0,
                        RowState::Lower => to > 0.0,
                        RowState::Inactive => false,
                    };
                    if wrong {
                        let at = if from == to {
                            0.0
                        } else {
                            (from / (from - to)).clamp(0.0, 1.0)
                        };
                        if at < t {
                            t = at;
                            blocking = Some(r);
                        }
                    }
                }
                for (c, &s) in point.iter_mut().zip(&self.solution) {
                    *c += t * (s - *c);
                }
                match blocking {
                    None => break,
                    Some(r) => {
                        self.state[r] = RowState::Inactive;
                        point[n + r] = 0.0;
                    }
                }
            }
        }
    }

    /// Factorises for the current working set, shifting the Hessian until
    /// the inertia is `(n, rows)`; a zero pivot on a row (dependent working
    /// rows) raises that row regularisation instead.
    fn factorise(&mut self, v: &QpValues<'_>) -> bool {
        for (a, s) in self.active.iter_mut().zip(&self.state) {
            *a = *s != RowState::Inactive;
        }
        let (n, rows) = (self.layout.n, self.layout.rows());
        let mut shift = self.shift;
        let mut row_regularization = self.settings.constraint_regularization;
        loop {
            self.layout.fill(
                &FillInput {
                    hessian: v.hessian,
                    jacobian: v.constraints,
                    active: &self.active,
                    hessian_shift: shift,
                    constraint_regularization: row_regularization,
                    static_regularization: self.settings.hessian_static_regularization,
                },
                &mut self.values,
                &mut self.exact,
            );
            self.factorizations += 1;
            let inertia = self.factor.factor(&self.values);
            if matches!(inertia, Ok(i) if i.is(n, rows)) {
                self.shift = shift;
                self.factor_valid = true;
                return true;
            }
            let zero_on_row = matches!(inertia, Ok(i) if i.zero > 0)
                && self.factor.zero_pivot_node().is_some_and(|k| k >= n);
            if zero_on_row && row_regularization < MAX_ROW_REGULARIZATION {
                row_regularization *= 100.0;
                continue;
            }
            shift = if shift == 0.0 {
                if self.last_shift == 0.0 {
                    self.settings.hessian_regularization_initial
                } else {
                    (SHRINK * self.last_shift).max(SHIFT_MIN)
                }
            } else if self.last_shift == 0.0 {
                GROW_FIRST * shift
            } else {
                GROW * shift
            };
            if shift.is_nan() || shift > self.settings.hessian_regularization_max {
                self.factor_valid = false;
                return false;
            }
        }
    }

    /// Solves the KKT system for the working set, with iterative refinement
    /// against the unregularised matrix.
    fn solve_kkt(&mut self, v: &QpValues<'_>) -> bool {
        let n = self.layout.n;
        for (r, g) in self.rhs[..n].iter_mut().zip(v.gradient) {
            *r = -g;
        }
        for (r, (state, (&l, &u))) in self.rhs[n..].iter_mut().zip(
            self.state
                .iter()
                .zip(self.row_lower.iter().zip(&self.row_upper)),
        ) {
            *r = match state {
                RowState::Inactive => 0.0,
                RowState::Lower => l,
                RowState::Upper => u,
            };
        }
        self.solution.copy_from_slice(&self.rhs);
        if self.factor.solve_in_place(&mut self.solution).is_err() {
            return false;
        }
        let rhs_norm = 1.0 + self.rhs.iter().fold(0.0_f64, |a, r| a.max(r.abs()));
        let mut previous = f64::INFINITY;
        for _ in 0..self.settings.refinement_steps {
            self.layout
                .pattern
                .symmetric_matvec(&self.exact, &self.solution, &mut self.work);
            let mut norm = 0.0_f64;
            for ((r, &b), &k) in self.residual.iter_mut().zip(&self.rhs).zip(&self.work) {
                *r = b - k;
                norm = norm.max(r.abs());
            }
            self.residual_norm = norm;
            if norm <= 1e-11 * rhs_norm || norm > 0.9 * previous {
                break;
            }
            previous = norm;
            if self.factor.solve_in_place(&mut self.residual).is_err() {
                return false;
            }
            for (s, &c) in self.solution.iter_mut().zip(&self.residual) {
                *s += c;
            }
        }
        self.solution.iter().all(|s| s.is_finite())
    }

    /// `A d` for the constraint rows and `d_j` for the bound rows.
    fn compute_row_values(&mut self, v: &QpValues<'_>) {
        let m = self.layout.m;
        self.row_value[..m].iter_mut().for_each(|r| *r = 0.0);
        for ((&r, &c), &a) in self
            .layout
            .jacobian_row
            .iter()
            .zip(&self.layout.jacobian_col)
            .zip(v.constraints)
        {
            self.row_value[r] += a * self.solution[c];
        }
        for (k, &j) in self.layout.bounded.iter().enumerate() {
            self.row_value[m + k] = self.solution[j];
        }
    }

    /// One primal-dual active-set update; returns whether anything changed.
    /// After [`CYCLE_GUARD`] iterations only the single worst row changes
    /// (the full update can cycle on QPs whose KKT matrix is not an
    /// M-matrix).
    fn update_working_set(&mut self, q_scale: f64) -> bool {
        let base = self.layout.n;
        let dual_tol = self.settings.dual_tol * q_scale;
        let single = self.iterations > CYCLE_GUARD;
        let mut worst: Option<(usize, RowState, f64)> = None;
        let mut changed = false;
        for r in 0..self.state.len() {
            let (l, u, value) = (self.row_lower[r], self.row_upper[r], self.row_value[r]);
            if l == u {
                continue;
            }
            let y = self.solution[base + r];
            let primal_tol = |b: f64| self.settings.primal_tol * (1.0 + b.abs());
            let (new, measure) = match self.state[r] {
                RowState::Inactive if u.is_finite() && value > u + primal_tol(u) => {
                    (RowState::Upper, (value - u) / (1.0 + u.abs()))
                }
                RowState::Inactive if l.is_finite() && value < l - primal_tol(l) => {
                    (RowState::Lower, (l - value) / (1.0 + l.abs()))
                }
                RowState::Upper if y < -dual_tol => (RowState::Inactive, -y / q_scale),
                RowState::Lower if y > dual_tol => (RowState::Inactive, y / q_scale),
                s => (s, 0.0),
            };
            if new == self.state[r] {
                continue;
            }
            if single {
                if worst.is_none_or(|(_, _, m)| measure > m) {
                    worst = Some((r, new, measure));
                }
            } else {
                changed = true;
                self.state[r] = new;
            }
        }
        if let Some((r, new, _)) = worst {
            self.state[r] = new;
            changed = true;
        }
        changed
    }

    /// Feasibility, stationarity (of the shifted QP) and multiplier signs.
    fn verify(&mut self, v: &QpValues<'_>, q_scale: f64) -> bool {
        let (n, m) = (self.layout.n, self.layout.m);
        for r in 0..self.state.len() {
            let (l, u, value) = (self.row_lower[r], self.row_upper[r], self.row_value[r]);
            let tol_l = 10.0 * self.settings.primal_tol * (1.0 + l.abs());
            let tol_u = 10.0 * self.settings.primal_tol * (1.0 + u.abs());
            if value < l - tol_l || value > u + tol_u {
                return false;
            }
            let y = self.solution[n + r];
            let sign_ok = match self.state[r] {
                _ if l == u => true,
                RowState::Upper => y >= -self.settings.dual_tol * q_scale,
                RowState::Lower => y <= self.settings.dual_tol * q_scale,
                RowState::Inactive => y == 0.0,
            };
            if !sign_ok {
                return false;
            }
        }
        // r = (H + δI) d + q + Aᵀλ + bound multipliers.
        let d = &self.solution[..n];
        let grad = &mut self.work[..n];
        for ((g, &q), &dj) in grad.iter_mut().zip(v.gradient).zip(d) {
            *g = q + self.shift * dj;
        }
        let h_rows = &self.layout.pattern.rows;
        let h_cols = &self.layout.pattern.cols;
        for (&slot, &h) in self.layout.hessian_slot.iter().zip(v.hessian) {
            let (r, c) = (h_rows[slot], h_cols[slot]);
            grad[r] += h * d[c];
            if r != c {
                grad[c] += h * d[r];
            }
        }
        for ((&r, &c), &a) in self
            .layout
            .jacobian_row
            .iter()
            .zip(&self.layout.jacobian_col)
            .zip(v.constraints)
        {
            grad[c] += a * self.solution[n + r];
        }
        for (k, &j) in self.layout.bounded.iter().enumerate() {
            grad[j] += self.solution[n + m + k];
        }
        let y_scale = 1.0
            + self.solution[n..]
                .iter()
                .fold(0.0_f64, |a, y| a.max(y.abs()));
        let stationarity = grad.iter().fold(0.0_f64, |a, g| a.max(g.abs()));
        stationarity <= self.settings.dual_tol * q_scale.max(y_scale) * 10.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diagonal(n: usize) -> SparsityPattern {
        SparsityPattern {
            nrows: n,
            ncols: n,
            rows: (0..n).collect(),
            cols: (0..n).collect(),
        }
    }

    /// A solver for 2 variables (diagonal `H`) and one row on `cols`.
    fn two_variables_one_row(cols: Vec<usize>, bounded: Vec<bool>) -> ActiveSetQp {
        let structure = QpStructure {
            n: 2,
            m: 1,
            hessian: diagonal(2),
            constraints: SparsityPattern {
                nrows: 1,
                ncols: 2,
                rows: vec![0; cols.len()],
                cols,
            },
            bounded,
        };
        ActiveSetQp::new(&structure, ActiveSetSettings::default()).expect("set-up")
    }

    /// min ½(d₀² + d₁²) − 2 d₀ − d₁ s.t. d₀ + d₁ = 1, 0 ≤ d ≤ 0.8.
    #[test]
    fn bounds_and_an_equality_are_found_and_warm_start_needs_one_factorisation() {
        let mut qp = two_variables_one_row(vec![0, 1], vec![true, true]);
        let values = QpValues {
            hessian: &[1.0, 1.0],
            gradient: &[-2.0, -1.0],
            constraints: &[1.0, 1.0],
            lower: &[1.0],
            upper: &[1.0],
            x_lower: &[0.0, 0.0],
            x_upper: &[0.8, 0.8],
        };
        assert_eq!(qp.solve(&values), ActiveSetStatus::Solved);
        // Unbounded optimum on the line: d = (1, 0); the bound d₀ ≤ 0.8 cuts it.
        assert!((qp.x()[0] - 0.8).abs() < 1e-10 && (qp.x()[1] - 0.2).abs() < 1e-10);
        let (mut lambda, mut zl, mut zu) = (vec![0.0], vec![0.0; 2], vec![0.0; 2]);
        qp.multipliers_into(&mut lambda, &mut zl, &mut zu);
        // Stationarity: d₁ − 1 + λ = 0 → λ = 0.8; d₀ − 2 + λ + z_u = 0 → z_u = 0.4.
        assert!((lambda[0] - 0.8).abs() < 1e-9, "{lambda:?}");
        assert!((zu[0] - 0.4).abs() < 1e-9 && zl == vec![0.0, 0.0]);
        assert_eq!(qp.working_set()[1], RowState::Upper);
        assert!(qp.iterations() >= 2);
        // Same QP again: the stored working set is right, one factorisation.
        assert_eq!(qp.solve(&values), ActiveSetStatus::Solved);
        assert_eq!((qp.iterations(), qp.factorizations()), (1, 1));
    }

    /// A nonconvex objective, convex on the constraint's null space, needs
    /// no shift once the constraint is in the working set.
    #[test]
    fn indefinite_hessian_is_shifted_only_when_needed() {
        let mut qp = two_variables_one_row(vec![1], vec![false, false]);
        let inf = f64::INFINITY;
        // min ½(d₀² − d₁²) s.t. d₁ = 0.5: the working set makes it convex.
        let values = QpValues {
            hessian: &[1.0, -1.0],
            gradient: &[1.0, 0.0],
            constraints: &[1.0],
            lower: &[0.5],
            upper: &[0.5],
            x_lower: &[-inf, -inf],
            x_upper: &[inf, inf],
        };
        assert_eq!(qp.solve(&values), ActiveSetStatus::Solved);
        assert_eq!(qp.hessian_shift(), 0.0);
        assert!((qp.x()[0] + 1.0).abs() < 1e-10 && (qp.x()[1] - 0.5).abs() < 1e-10);
        // As an inequality d₁ ≤ 0.5 starting inactive, the shift is needed.
        let free = QpValues {
            lower: &[-inf],
            ..values
        };
        qp.reset_working_set();
        let status = qp.solve(&free);
        assert!(status == ActiveSetStatus::Solved && qp.hessian_shift() > 0.0);
    }

    #[test]
    fn bad_data_is_reported_not_panicked_on() {
        let structure = QpStructure {
            n: 1,
            m: 0,
            hessian: diagonal(1),
            constraints: SparsityPattern::empty(0, 1),
            bounded: vec![false],
        };
        let mut qp = ActiveSetQp::new(&structure, ActiveSetSettings::default()).expect("set-up");
        let inf = f64::INFINITY;
        let good = QpValues {
            hessian: &[1.0],
            gradient: &[1.0],
            constraints: &[],
            lower: &[],
            upper: &[],
            x_lower: &[-inf],
            x_upper: &[inf],
        };
        assert_eq!(qp.solve(&good), ActiveSetStatus::Solved);
        let nan = QpValues {
            gradient: &[f64::NAN],
            ..good
        };
        assert_eq!(qp.solve(&nan), ActiveSetStatus::InvalidData);
        let bounded = QpValues {
            x_lower: &[0.0],
            ..good
        };
        assert_eq!(qp.solve(&bounded), ActiveSetStatus::InvalidData);
        let short = QpValues {
            gradient: &[],
            ..good
        };
        assert_eq!(qp.solve(&short), ActiveSetStatus::InvalidData);
        let bad = QpStructure {
            hessian: SparsityPattern {
                nrows: 1,
                ncols: 1,
                rows: vec![0],
                cols: vec![1],
            },
            ..structure
        };
        assert!(ActiveSetQp::new(&bad, ActiveSetSettings::default()).is_err());
    }
}
