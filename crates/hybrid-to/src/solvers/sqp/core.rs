//! The state of an SQP run and one SQP iteration (evaluate, check the KKT
//! conditions, build and solve the QP, globalise the step).

use super::active_set_step::{ActiveSetStep, StepInput};
use super::error::SqpError;
use super::hessian::{Convexifier, DampedBfgs, RegularizationLimits};
use super::kkt::{kkt_errors, l1_violation, max_violation, KktInput};
use super::problem::{validate_bounds, validate_dims, BoundKind, Scaling};
use super::qp::{HessianPattern, QpData, QpInstance, QpSolution, QpStatus, QpStructure};
use super::settings::{HessianMode, QpSolverKind, SqpSettings};
use crate::nlp::{
    EvalError, EvalOutput, EvalRequest, HessianRequest, Iterate, Nlp, NlpBounds, NlpDims,
};
use crate::solution::{KktErrors, Solution, SolveStatus, Timings};
use std::time::{Duration, Instant};

/// Relative decrease of the linearised l1 infeasibility below which an
/// elastic step counts as "no progress possible" (local infeasibility).
const INFEASIBILITY_STALL: f64 = 1e-6;

/// Name used in errors about the problem as a whole.
const PROBLEM_TERM: &str = "<nlp>";

/// Fraction `σ` of the predicted infeasibility decrease the penalty must
/// leave for the merit's decrease (Nocedal & Wright's `ρ` in 18.36).
const PENALTY_MODEL_FRACTION: f64 = 0.1;

/// Smallest and largest weight of the active-set convexification.
const RHO_MIN: f64 = 1e-2;
const RHO_MAX: f64 = 1e6;
/// Multipliers above this (relative to the largest) predict an active inequality.
const ACTIVE_MULTIPLIER: f64 = 1e-8;

/// One entry `P[pos] += ρ J[k1] J[k2]` of `ρ Jᵢᵀ Jᵢ` (constraint `row`).
#[derive(Debug, Clone, Copy)]
struct GaussNewtonTerm {
    pos: usize,
    row: usize,
    k1: usize,
    k2: usize,
}

/// What [`Core::take_step`] ended with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum StepOutcome {
    /// A step was taken.
    Stepped,
    /// The QP multipliers prove the current point optimal.
    Converged,
    /// The linearised constraints cannot reduce the infeasibility.
    LocallyInfeasible,
    /// Regularisation, QP or line search failed.
    NumericalFailure,
    /// Every trial point failed to evaluate (error kept).
    EvaluationFailed,
}

/// Counters and clocks of a run.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Stats {
    pub(crate) iterations: usize,
    pub(crate) evaluation: Duration,
    pub(crate) linear_solve: Duration,
    pub(crate) qp_iterations: u64,
    pub(crate) elastic_steps: usize,
    pub(crate) soc_steps: usize,
}

/// The buffers and the primal-dual point of an SQP run, allocated once.
pub(crate) struct Core {
    pub(crate) settings: SqpSettings,
    pub(crate) n: usize,
    pub(crate) m: usize,
    jac_rows: Vec<usize>,
    jac_cols: Vec<usize>,
    hess_positions: Vec<usize>,
    pattern: HessianPattern,
    pub(crate) bounds: NlpBounds,
    g_lower_s: Vec<f64>,
    g_upper_s: Vec<f64>,
    x_kinds: Vec<BoundKind>,
    g_kinds: Vec<BoundKind>,
    pub(crate) scaling: Scaling,
    /// Primal point.
    pub(crate) x: Vec<f64>,
    /// Multipliers of the scaled problem.
    pub(crate) lambda: Vec<f64>,
    pub(crate) z_lower: Vec<f64>,
    pub(crate) z_upper: Vec<f64>,
    /// Raw evaluation at `x` (valid after [`Core::evaluate_point`]).
    pub(crate) eval: EvalOutput,
    trial: EvalOutput,
    grad_s: Vec<f64>,
    g_s: Vec<f64>,
    jac_s: Vec<f64>,
    p_values: Vec<f64>,
    lambda_request: Vec<f64>,
    work_n: Vec<f64>,
    work_m: Vec<f64>,
    qp: QpInstance,
    elastic: QpInstance,
    qp_sol: QpSolution,
    soc_sol: QpSolution,
    step: QpSolution,
    x_trial: Vec<f64>,
    convexifier: Option<Convexifier>,
    /// `ρ Jᵢᵀ Jᵢ` entries: position in the QP Hessian and the Jacobian entries.
    gn_terms: Vec<GaussNewtonTerm>,
    /// Per constraint: the target `r_i` of `J_i d` if predicted active, else NaN.
    active_rows: Vec<f64>,
    /// Per variable: the target of `d_j` if its bound is predicted active, else NaN.
    active_bounds: Vec<f64>,
    /// QP linear term (gradient plus the convexification's linear part).
    q_values: Vec<f64>,
    /// QP Hessian before convexification.
    base_values: Vec<f64>,
    /// Last active-set convexification weight (0: none needed).
    pub(crate) rho: f64,
    bfgs: Option<DampedBfgs>,
    bfgs_pending: bool,
    /// The active-set prediction holds inequalities or non-fixed bounds
    /// (whose term can change the QP's solution).
    inequalities_predicted: bool,
    /// The last normal QP was infeasible (or failed).
    normal_qp_infeasible: bool,
    bfgs_s: Vec<f64>,
    bfgs_lag_old: Vec<f64>,
    pub(crate) penalty: f64,
    pub(crate) kkt: KktErrors,
    pub(crate) acceptable_count: usize,
    pub(crate) stats: Stats,
    pub(crate) last_error: Option<EvalError>,
    /// Last regularisation added to the Hessian.
    pub(crate) last_delta: f64,
    /// The problem's structure (to rebuild the QP layouts).
    dims: NlpDims,
    /// The active-set QP path ([`QpSolverKind::ActiveSet`] with the exact Hessian).
    active_set: Option<ActiveSetStep>,
    /// The last step QP was solved by the active-set path.
    active_set_used: bool,
}

impl Core {
    /// Allocates everything for `dims` and `bounds`.
    pub(crate) fn new(
        dims: &NlpDims,
        bounds: NlpBounds,
        settings: SqpSettings,
    ) -> Result<Self, SqpError> {
        settings.validate()?;
        validate_dims(dims).map_err(SqpError::InvalidProblem)?;
        let (n, m) = (dims.n, dims.m);
        validate_bounds(&bounds, n, m).map_err(SqpError::InvalidProblem)?;
        let (pattern, hess_positions, convexifier, bfgs): (
            _,
            _,
            Option<(Convexifier, Vec<GaussNewtonTerm>)>,
            _,
        ) = match settings.hessian {
            HessianMode::Exact => {
                let pairs: Vec<(usize, usize)> = dims
                    .hessian
                    .rows
                    .iter()
                    .zip(&dims.hessian.cols)
                    .map(|(&r, &c)| (c, r))
                    .collect();
                // Room for ρ Jᵢᵀ Jᵢ of every constraint (active-set convexification).
                let mut by_row: Vec<Vec<usize>> = vec![Vec::new(); m];
                for (k, &r) in dims.jacobian.rows.iter().enumerate() {
                    by_row[r].push(k);
                }
                let mut all_pairs = pairs;
                let mut gn_pairs = Vec::new();
                for (r, entries) in by_row.iter().enumerate() {
                    for &k1 in entries {
                        for &k2 in entries {
                            let (c1, c2) = (dims.jacobian.cols[k1], dims.jacobian.cols[k2]);
                            if c1 <= c2 {
                                all_pairs.push((c1, c2));
                                gn_pairs.push((r, k1, k2));
                            }
                        }
                    }
                }
                let (pattern, positions) = HessianPattern::from_upper_pairs(n, &all_pairs);
                let n_hess = dims.hessian.nnz();
                let gn_terms = gn_pairs
                    .iter()
                    .zip(&positions[n_hess..])
                    .map(|(&(r, k1, k2), &pos)| GaussNewtonTerm {
                        pos,
                        row: r,
                        k1,
                        k2,
                    })
                    .collect();
                let positions = positions[..n_hess].to_vec();
                let convexifier = Convexifier::new(&pattern).map_err(SqpError::QpSetup)?;
                (pattern, positions, Some((convexifier, gn_terms)), None)
            }
            HessianMode::DampedBfgs => {
                let (pattern, _) = HessianPattern::from_upper_pairs(n, &DampedBfgs::upper_pairs(n));
                (pattern, Vec::new(), None, Some(DampedBfgs::new(n)))
            }
        };
        let x_kinds: Vec<BoundKind> = bounds
            .x_lower
            .iter()
            .zip(&bounds.x_upper)
            .map(|(&l, &u)| BoundKind::of(l, u))
            .collect();
        let g_kinds: Vec<BoundKind> = bounds
            .g_lower
            .iter()
            .zip(&bounds.g_upper)
            .map(|(&l, &u)| BoundKind::of(l, u))
            .collect();
        let jac_rows = dims.jacobian.rows.clone();
        let jac_cols = dims.jacobian.cols.clone();
        let build = |elastic: bool| {
            QpInstance::new(
                &QpStructure {
                    n,
                    m,
                    jac_rows: &jac_rows,
                    jac_cols: &jac_cols,
                    hessian: &pattern,
                    x_kinds: &x_kinds,
                    g_kinds: &g_kinds,
                    elastic,
                },
                settings.qp_tol,
                settings.qp_max_iter,
            )
        };
        let active_set = Self::build_active_set(dims, &x_kinds, &settings)?;
        let mut qp = build(false);
        let mut elastic = build(true);
        qp.set_rebuild_each_solve(!settings.qp_reuse);
        elastic.set_rebuild_each_solve(!settings.qp_reuse);
        let nnz_p = pattern.nnz();
        let (convexifier, gn_terms) = match convexifier {
            Some((c, t)) => (Some(c), t),
            None => (None, Vec::new()),
        };
        Ok(Self {
            gn_terms,
            active_rows: vec![0.0; m],
            active_bounds: vec![0.0; n],
            q_values: vec![0.0; n],
            base_values: vec![0.0; nnz_p],
            rho: 0.0,
            n,
            m,
            hess_positions,
            p_values: vec![0.0; nnz_p],
            pattern,
            g_lower_s: bounds.g_lower.clone(),
            g_upper_s: bounds.g_upper.clone(),
            bounds,
            x_kinds,
            g_kinds,
            scaling: Scaling::identity(m),
            x: vec![0.0; n],
            lambda: vec![0.0; m],
            z_lower: vec![0.0; n],
            z_upper: vec![0.0; n],
            eval: EvalOutput::new(dims),
            trial: EvalOutput::new(dims),
            grad_s: vec![0.0; n],
            g_s: vec![0.0; m],
            jac_s: vec![0.0; jac_rows.len()],
            lambda_request: vec![0.0; m],
            work_n: vec![0.0; n],
            work_m: vec![0.0; m],
            jac_rows,
            jac_cols,
            qp,
            elastic,
            qp_sol: QpSolution::new(n, m),
            soc_sol: QpSolution::new(n, m),
            step: QpSolution::new(n, m),
            x_trial: vec![0.0; n],
            convexifier,
            bfgs,
            bfgs_pending: false,
            normal_qp_infeasible: false,
            inequalities_predicted: false,
            bfgs_s: vec![0.0; n],
            bfgs_lag_old: vec![0.0; n],
            penalty: 0.0,
            kkt: KktErrors::default(),
            acceptable_count: 0,
            stats: Stats::default(),
            last_error: None,
            last_delta: 0.0,
            dims: dims.clone(),
            active_set,
            active_set_used: false,
            settings,
        })
    }

    /// The active-set QP path if the settings ask for it.
    fn build_active_set(
        dims: &NlpDims,
        x_kinds: &[BoundKind],
        settings: &SqpSettings,
    ) -> Result<Option<ActiveSetStep>, SqpError> {
        if settings.qp_solver != QpSolverKind::ActiveSet || settings.hessian != HessianMode::Exact {
            return Ok(None);
        }
        ActiveSetStep::new(dims, x_kinds)
            .map(Some)
            .map_err(SqpError::QpSetup)
    }

    /// Re-reads the bounds from `nlp`; rebuilds the QP layout (allocating)
    /// only if the pattern of finite and equal bounds changed.
    pub(crate) fn refresh_bounds<N: Nlp + ?Sized>(&mut self, nlp: &N) -> Result<(), String> {
        nlp.bounds(&mut self.bounds);
        validate_bounds(&self.bounds, self.n, self.m)?;
        let b = &self.bounds;
        let same = self
            .x_kinds
            .iter()
            .zip(b.x_lower.iter().zip(&b.x_upper))
            .all(|(k, (&l, &u))| *k == BoundKind::of(l, u))
            && self
                .g_kinds
                .iter()
                .zip(b.g_lower.iter().zip(&b.g_upper))
                .all(|(k, (&l, &u))| *k == BoundKind::of(l, u));
        if !same {
            tracing::debug!("SQP: bound pattern changed, rebuilding the QP layout");
            for (k, (&l, &u)) in self
                .x_kinds
                .iter_mut()
                .zip(b.x_lower.iter().zip(&b.x_upper))
            {
                *k = BoundKind::of(l, u);
            }
            for (k, (&l, &u)) in self
                .g_kinds
                .iter_mut()
                .zip(b.g_lower.iter().zip(&b.g_upper))
            {
                *k = BoundKind::of(l, u);
            }
            for elastic in [false, true] {
                let instance = QpInstance::new(
                    &QpStructure {
                        n: self.n,
                        m: self.m,
                        jac_rows: &self.jac_rows,
                        jac_cols: &self.jac_cols,
                        hessian: &self.pattern,
                        x_kinds: &self.x_kinds,
                        g_kinds: &self.g_kinds,
                        elastic,
                    },
                    self.settings.qp_tol,
                    self.settings.qp_max_iter,
                );
                let mut instance = instance;
                instance.set_rebuild_each_solve(!self.settings.qp_reuse);
                if elastic {
                    self.elastic = instance;
                } else {
                    self.qp = instance;
                }
            }
            self.active_set = Self::build_active_set(&self.dims, &self.x_kinds, &self.settings)
                .map_err(|e| e.to_string())?;
            self.seed_active_set();
        }
        self.rescale_bounds();
        Ok(())
    }

    fn rescale_bounds(&mut self) {
        for i in 0..self.m {
            let s = self.scaling.constraints[i];
            self.g_lower_s[i] = s * self.bounds.g_lower[i];
            self.g_upper_s[i] = s * self.bounds.g_upper[i];
        }
    }

    /// Takes the primal-dual start point (`push` into the bounds as in
    /// Ipopt, `0` projects) and sets the gradient-based scaling from an
    /// evaluation there; multipliers are converted to the scaled problem.
    pub(crate) fn start<N: Nlp + ?Sized>(
        &mut self,
        nlp: &mut N,
        start: &Iterate,
        push: f64,
    ) -> Result<(), EvalError> {
        let n = self.n;
        if start.x.len() != n {
            return Err(EvalError::WrongLength {
                expected: n,
                got: start.x.len(),
            });
        }
        self.x.copy_from_slice(&start.x);
        super::problem::push_into_bounds(
            &mut self.x,
            &self.bounds.x_lower,
            &self.bounds.x_upper,
            push,
        );
        let request = EvalRequest::first_order();
        evaluate(
            nlp,
            &self.x,
            &request,
            &mut self.eval,
            &mut self.stats.evaluation,
        )?;
        if self.settings.max_gradient.is_finite() {
            self.scaling.gradient_based(
                self.settings.max_gradient,
                &self.eval.gradient,
                &self.jac_rows,
                &self.eval.jacobian,
            );
        }
        self.rescale_bounds();
        self.set_multipliers(start)
    }

    /// Sets the multipliers from a (user-scale) iterate, zero where absent.
    pub(crate) fn set_multipliers(&mut self, start: &Iterate) -> Result<(), EvalError> {
        let sf = self.scaling.objective;
        let check = |v: &Option<Vec<f64>>, len: usize| -> Result<(), EvalError> {
            match v {
                Some(v) if v.len() != len => Err(EvalError::WrongLength {
                    expected: len,
                    got: v.len(),
                }),
                Some(v) if v.iter().any(|a| !a.is_finite()) => Err(EvalError::NonFinite {
                    term: "initial multipliers".to_string(),
                    quantity: "value".to_string(),
                    x: v.clone(),
                }),
                _ => Ok(()),
            }
        };
        check(&start.lambda, self.m)?;
        check(&start.z_lower, self.n)?;
        check(&start.z_upper, self.n)?;
        match &start.lambda {
            Some(l) => {
                for ((dst, &v), &sc) in self.lambda.iter_mut().zip(l).zip(&self.scaling.constraints)
                {
                    *dst = v * sf / sc;
                }
            }
            None => self.lambda.iter_mut().for_each(|v| *v = 0.0),
        }
        for (dst, src) in [
            (&mut self.z_lower, &start.z_lower),
            (&mut self.z_upper, &start.z_upper),
        ] {
            match src {
                Some(z) => dst
                    .iter_mut()
                    .zip(z)
                    .for_each(|(d, s)| *d = s.max(0.0) * sf),
                None => dst.iter_mut().for_each(|d| *d = 0.0),
            }
        }
        self.seed_active_set();
        Ok(())
    }

    /// Evaluates everything at `x` (Hessian with the current multipliers)
    /// and updates the KKT errors, the acceptable counter and BFGS.
    pub(crate) fn evaluate_point<N: Nlp + ?Sized>(&mut self, nlp: &mut N) -> Result<(), EvalError> {
        for i in 0..self.m {
            self.lambda_request[i] = self.lambda[i] * self.scaling.constraints[i];
        }
        let hessian = match self.settings.hessian {
            HessianMode::Exact => Some(HessianRequest {
                objective_factor: self.scaling.objective,
                lambda: &self.lambda_request,
            }),
            HessianMode::DampedBfgs => None,
        };
        let request = EvalRequest {
            hessian,
            ..EvalRequest::first_order()
        };
        if let Err(e) = evaluate(
            nlp,
            &self.x,
            &request,
            &mut self.eval,
            &mut self.stats.evaluation,
        ) {
            self.last_error = Some(e.clone());
            return Err(e);
        }
        let sf = self.scaling.objective;
        for (g, &v) in self.grad_s.iter_mut().zip(&self.eval.gradient) {
            *g = sf * v;
        }
        for ((g, &v), &s) in self
            .g_s
            .iter_mut()
            .zip(&self.eval.constraints)
            .zip(&self.scaling.constraints)
        {
            *g = s * v;
        }
        for ((j, &v), &r) in self
            .jac_s
            .iter_mut()
            .zip(&self.eval.jacobian)
            .zip(&self.jac_rows)
        {
            *j = self.scaling.constraints[r] * v;
        }
        if self.bfgs_pending {
            self.bfgs_pending = false;
            self.lagrangian_gradient_into_work();
            if let Some(bfgs) = self.bfgs.as_mut() {
                for (w, &old) in self.work_n.iter_mut().zip(&self.bfgs_lag_old) {
                    *w -= old;
                }
                bfgs.update(&self.bfgs_s, &self.work_n);
            }
        }
        self.kkt = self.kkt_with(false);
        if self.kkt.overall <= self.settings.acceptable_tol {
            self.acceptable_count += 1;
        } else {
            self.acceptable_count = 0;
        }
        Ok(())
    }

    /// `∇f + Jᵀλ` (scaled, bound multipliers excluded) into `work_n`.
    fn lagrangian_gradient_into_work(&mut self) {
        self.work_n.copy_from_slice(&self.grad_s);
        for ((&r, &c), &v) in self.jac_rows.iter().zip(&self.jac_cols).zip(&self.jac_s) {
            self.work_n[c] += v * self.lambda[r];
        }
    }

    /// KKT errors at `x` with the current multipliers or the QP's.
    fn kkt_with(&mut self, qp_multipliers: bool) -> KktErrors {
        let (lambda, z_lower, z_upper) = if qp_multipliers {
            (&self.step.lambda, &self.step.z_lower, &self.step.z_upper)
        } else {
            (&self.lambda, &self.z_lower, &self.z_upper)
        };
        kkt_errors(
            &KktInput {
                gradient: &self.grad_s,
                jacobian: &self.jac_s,
                jac_rows: &self.jac_rows,
                jac_cols: &self.jac_cols,
                constraints: &self.g_s,
                g_lower: &self.g_lower_s,
                g_upper: &self.g_upper_s,
                x: &self.x,
                x_lower: &self.bounds.x_lower,
                x_upper: &self.bounds.x_upper,
                lambda,
                z_lower,
                z_upper,
            },
            &mut self.work_n,
        )
    }

    /// Predicts the active set: equalities and fixed variables always,
    /// inequalities and bounds whose multiplier is non-negligible. Stores the
    /// target of `J_i d` (resp. `d_j`) on the active side, NaN elsewhere.
    fn predict_active_set(&mut self) {
        let lmax = self
            .lambda
            .iter()
            .chain(&self.z_lower)
            .chain(&self.z_upper)
            .fold(0.0_f64, |a, v| a.max(v.abs()));
        let threshold = ACTIVE_MULTIPLIER * lmax.max(1.0);
        for i in 0..self.m {
            let (l, u, c, lam) = (
                self.g_lower_s[i],
                self.g_upper_s[i],
                self.g_s[i],
                self.lambda[i],
            );
            self.active_rows[i] = if l == u {
                l - c
            } else if lam > threshold && u.is_finite() {
                u - c
            } else if lam < -threshold && l.is_finite() {
                l - c
            } else {
                f64::NAN
            };
        }
        self.inequalities_predicted = (0..self.m)
            .any(|i| self.g_lower_s[i] != self.g_upper_s[i] && !self.active_rows[i].is_nan());
        for j in 0..self.n {
            let (l, u, x) = (self.bounds.x_lower[j], self.bounds.x_upper[j], self.x[j]);
            self.active_bounds[j] = if l == u {
                l - x
            } else if self.z_upper[j] > threshold && u.is_finite() {
                u - x
            } else if self.z_lower[j] > threshold && l.is_finite() {
                l - x
            } else {
                f64::NAN
            };
            if l != u && !self.active_bounds[j].is_nan() {
                self.inequalities_predicted = true;
            }
        }
    }

    /// `p_values = base + ρ Σ_active Jᵢᵀ Jᵢ + ρ Σ_active eⱼ eⱼᵀ`.
    fn add_active_set_term(&mut self, rho: f64) {
        self.p_values.copy_from_slice(&self.base_values);
        for t in &self.gn_terms {
            if !self.active_rows[t.row].is_nan() {
                self.p_values[t.pos] += rho * self.jac_s[t.k1] * self.jac_s[t.k2];
            }
        }
        for (j, &target) in self.active_bounds.iter().enumerate() {
            if !target.is_nan() {
                self.p_values[self.pattern.diagonal[j]] += rho;
            }
        }
    }

    /// QP linear term: `∇f − ρ Σ_active rᵢ Jᵢᵀ − ρ Σ_active rⱼ eⱼ`, so that the
    /// added `½ ρ ‖J_A d − r‖²` vanishes with its gradient wherever the
    /// predicted active constraints hold: the QP's solution is unchanged
    /// when the prediction is right.
    fn build_linear_term(&mut self) {
        self.q_values.copy_from_slice(&self.grad_s);
        if self.rho == 0.0 {
            return;
        }
        let rho = self.rho;
        for ((&r, &c), &v) in self.jac_rows.iter().zip(&self.jac_cols).zip(&self.jac_s) {
            let target = self.active_rows[r];
            if !target.is_nan() {
                self.q_values[c] -= rho * target * v;
            }
        }
        for (q, &target) in self.q_values.iter_mut().zip(&self.active_bounds) {
            if !target.is_nan() {
                *q -= rho * target;
            }
        }
    }

    /// Builds the QP Hessian and linear term; `false` if no convexification worked.
    ///
    /// Order of attempts (each tested by one `LDLᵀ` factorisation): `H`
    /// itself; `H + ρ (J_Aᵀ J_A + I_A)` on the predicted active set `A` with
    /// `ρ` growing tenfold from the last successful value (an augmented
    /// Lagrangian term that leaves the QP's solution unchanged for a correct
    /// prediction, so that a Hessian positive definite only on the active
    /// constraints' null space keeps its Newton step); and last `H + δ I`
    /// on Ipopt's ladder.
    fn build_hessian(&mut self, shift_only: bool) -> bool {
        if let Some(bfgs) = self.bfgs.as_ref() {
            bfgs.write_upper(&mut self.p_values);
            self.last_delta = 0.0;
            self.rho = 0.0;
            self.q_values.copy_from_slice(&self.grad_s);
            return true;
        }
        self.base_values.iter_mut().for_each(|v| *v = 0.0);
        for (&pos, &h) in self.hess_positions.iter().zip(&self.eval.hessian) {
            self.base_values[pos] += h;
        }
        let Some(mut convexifier) = self.convexifier.take() else {
            self.p_values.copy_from_slice(&self.base_values);
            self.q_values.copy_from_slice(&self.grad_s);
            return true;
        };
        let ok = self.convexify_with(&mut convexifier, shift_only);
        self.convexifier = Some(convexifier);
        self.build_linear_term();
        ok
    }

    fn convexify_with(&mut self, convexifier: &mut Convexifier, shift_only: bool) -> bool {
        self.last_delta = 0.0;
        self.p_values.copy_from_slice(&self.base_values);
        if convexifier.is_positive_definite(&self.p_values) {
            self.rho = 0.0;
            return true;
        }
        self.predict_active_set();
        let any_active = self
            .active_rows
            .iter()
            .chain(&self.active_bounds)
            .any(|t| !t.is_nan());
        if any_active && !shift_only {
            let mut rho = if self.rho > 0.0 {
                (0.1 * self.rho).max(RHO_MIN)
            } else {
                1.0
            };
            while rho <= RHO_MAX {
                self.add_active_set_term(rho);
                if convexifier.is_positive_definite(&self.p_values) {
                    self.rho = rho;
                    return true;
                }
                rho *= 10.0;
            }
        }
        self.rho = 0.0;
        self.p_values.copy_from_slice(&self.base_values);
        let limits = RegularizationLimits {
            initial: self.settings.regularization_initial,
            min: self.settings.regularization_min,
            max: self.settings.regularization_max,
        };
        match convexifier.convexify(&mut self.p_values, &self.pattern.diagonal, limits) {
            Some(delta) => {
                self.last_delta = delta;
                true
            }
            None => false,
        }
    }

    /// Solves the step QP (normal, then elastic if that fails) into
    /// `self.step`; returns whether the elastic QP was used, or `None`.
    fn solve_step_qp(&mut self) -> Option<bool> {
        let t = Instant::now();
        let penalty = self.settings.elastic_penalty.max(self.penalty);
        let data = QpData {
            hessian: &self.p_values,
            gradient: &self.q_values,
            constraints: &self.g_s,
            jacobian: &self.jac_s,
            x: &self.x,
            x_lower: &self.bounds.x_lower,
            x_upper: &self.bounds.x_upper,
            g_lower: &self.g_lower_s,
            g_upper: &self.g_upper_s,
            elastic_penalty: penalty,
        };
        let normal = self.qp.solve(&data, false, &mut self.qp_sol);
        self.stats.qp_iterations += u64::from(self.qp_sol.iterations);
        let lambda_max = self
            .qp_sol
            .lambda
            .iter()
            .fold(0.0_f64, |a, v| a.max(v.abs()));
        self.normal_qp_infeasible = !matches!(normal, Ok(QpStatus::Solved));
        let result = match normal {
            // Multipliers beyond the elastic penalty mean the linearisation is
            // nearly inconsistent: the elastic QP caps them (as SNOPT does).
            Ok(QpStatus::Solved) if lambda_max <= self.settings.elastic_penalty => Some(false),
            other => {
                tracing::debug!(?other, "SQP: QP not solved, switching to elastic mode");
                let elastic = self.elastic.solve(&data, false, &mut self.qp_sol);
                self.stats.qp_iterations += u64::from(self.qp_sol.iterations);
                match elastic {
                    Ok(QpStatus::Solved) => Some(true),
                    other => {
                        tracing::debug!(?other, "SQP: elastic QP failed");
                        None
                    }
                }
            }
        };
        if result.is_some() {
            copy_solution(&self.qp_sol, &mut self.step);
        }
        self.stats.linear_solve += t.elapsed();
        result
    }

    /// Linearised constraint values `c + J d` into `work_m`.
    fn linearised_into_work(&mut self, d: &[f64]) {
        self.work_m.copy_from_slice(&self.g_s);
        for ((&r, &c), &v) in self.jac_rows.iter().zip(&self.jac_cols).zip(&self.jac_s) {
            self.work_m[r] += v * d[c];
        }
    }

    /// One SQP step from `x` (which [`Core::evaluate_point`] evaluated).
    pub(crate) fn take_step<N: Nlp + ?Sized>(
        &mut self,
        nlp: &mut N,
        line_search: bool,
    ) -> StepOutcome {
        let Some(mut elastic) = self.compute_step(false) else {
            return StepOutcome::NumericalFailure;
        };
        if self.rho > 0.0 && self.inequalities_predicted && !elastic {
            // The active-set term changes the QP when its prediction is wrong;
            // if the step then does not descend on the objective inside the
            // linearised feasible set, fall back to the δI shift.
            let theta = l1_violation(&self.g_s, &self.g_lower_s, &self.g_upper_s);
            let gd: f64 = self
                .grad_s
                .iter()
                .zip(&self.step.step)
                .map(|(g, d)| g * d)
                .sum();
            if theta <= self.settings.tol && gd >= 0.0 {
                let Some(e) = self.compute_step(true) else {
                    return StepOutcome::NumericalFailure;
                };
                elastic = e;
            }
        }
        let kkt_qp = self.kkt_with(true);
        if kkt_qp.overall <= self.settings.tol {
            self.adopt_multipliers(1.0);
            self.kkt = kkt_qp;
            return StepOutcome::Converged;
        }
        let theta = l1_violation(&self.g_s, &self.g_lower_s, &self.g_upper_s);
        let step = std::mem::take(&mut self.step.step);
        self.linearised_into_work(&step);
        self.step.step = step;
        let theta_lin = l1_violation(&self.work_m, &self.g_lower_s, &self.g_upper_s);
        if elastic {
            self.stats.elastic_steps += 1;
            let stalled = theta - theta_lin <= INFEASIBILITY_STALL * theta;
            // Only an inconsistent linearisation (not merely large
            // multipliers) can prove local infeasibility.
            if stalled
                && self.normal_qp_infeasible
                && self.kkt.primal_infeasibility > self.settings.tol
            {
                return StepOutcome::LocallyInfeasible;
            }
            self.penalty = self.penalty.max(self.settings.elastic_penalty);
        }
        let lambda_max = self.step.lambda.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        self.penalty = self
            .penalty
            .max(self.settings.penalty_margin * lambda_max + 1e-6);
        // When that does not make the step a descent direction of the merit
        // (possible where the QP Hessian was convexified), the penalty also
        // covers the quadratic model (Nocedal & Wright 18.36).
        let predicted = theta - theta_lin;
        let gd: f64 = self
            .grad_s
            .iter()
            .zip(&self.step.step)
            .map(|(g, d)| g * d)
            .sum();
        if predicted > 0.0 && gd - self.penalty * predicted >= 0.0 {
            let dhd = self.quadratic_form(&self.step.step).max(0.0);
            let needed = (gd + 0.5 * dhd) / ((1.0 - PENALTY_MODEL_FRACTION) * predicted);
            if needed.is_finite() {
                self.penalty = self.penalty.max(needed);
            }
        }
        let outcome = if line_search {
            self.line_search(nlp, theta, theta_lin, elastic)
        } else {
            for (x, d) in self.x.iter_mut().zip(&self.step.step) {
                *x += d;
            }
            self.adopt_multipliers(1.0);
            StepOutcome::Stepped
        };
        if outcome == StepOutcome::Stepped {
            self.stats.iterations += 1;
        }
        outcome
    }

    /// Seeds the active-set QP's working set from the current multipliers
    /// (those above the active-set prediction's threshold).
    fn seed_active_set(&mut self) {
        if let Some(active) = self.active_set.as_mut() {
            active.seed(
                &self.lambda,
                &self.z_lower,
                &self.z_upper,
                ACTIVE_MULTIPLIER,
            );
        }
    }

    /// The step QP on the active-set path (no convexification: the KKT
    /// inertia decides on a shift); `false` when it fails or its multipliers
    /// exceed the elastic penalty (the caller then takes the Clarabel path).
    fn active_set_step(&mut self) -> bool {
        let t = Instant::now();
        let Some(solved) = self.run_active_set(false) else {
            return false;
        };
        self.stats.linear_solve += t.elapsed();
        let lambda_max = self.step.lambda.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        if !solved || lambda_max > self.settings.elastic_penalty {
            return false;
        }
        self.last_delta = self.active_set.as_ref().map_or(0.0, ActiveSetStep::shift);
        self.rho = 0.0;
        self.normal_qp_infeasible = false;
        self.q_values.copy_from_slice(&self.grad_s);
        true
    }

    /// Solves the active-set QP linearised at `x` into `self.step`, or with
    /// `correction` the second-order correction (constraints re-centred in
    /// `work_m`, the step's factorisation reused) into `self.soc_sol`.
    /// `None` without an active-set path, else whether it solved.
    fn run_active_set(&mut self, correction: bool) -> Option<bool> {
        let mut active = self.active_set.take()?;
        let mut out = std::mem::take(if correction {
            &mut self.soc_sol
        } else {
            &mut self.step
        });
        let input = StepInput {
            hessian: &self.eval.hessian,
            gradient: &self.grad_s,
            jacobian: &self.jac_s,
            constraints: if correction { &self.work_m } else { &self.g_s },
            g_lower: &self.g_lower_s,
            g_upper: &self.g_upper_s,
            x: &self.x,
            x_lower: &self.bounds.x_lower,
            x_upper: &self.bounds.x_upper,
        };
        let solved = active.solve(&input, correction, &mut out);
        self.stats.qp_iterations += u64::from(out.iterations);
        if correction {
            self.soc_sol = out;
        } else {
            self.step = out;
        }
        self.active_set = Some(active);
        Some(solved)
    }

    /// Solves the step QP: on the active-set path if configured (unless
    /// `shift_only`), else (or when that fails) convexifies the Hessian
    /// (only by `δ I` if `shift_only`) for Clarabel; `Some(elastic used)`
    /// or `None` on failure.
    fn compute_step(&mut self, shift_only: bool) -> Option<bool> {
        self.active_set_used = !shift_only && self.active_set_step();
        if self.active_set_used {
            return Some(false);
        }
        let result = self.clarabel_step(shift_only);
        if result.is_some() {
            // The next active-set QP starts from Clarabel's active set.
            self.seed_from_step();
        }
        result
    }

    /// Seeds the active-set working set from the last step's multipliers.
    fn seed_from_step(&mut self) {
        if let Some(active) = self.active_set.as_mut() {
            let step = &self.step;
            active.seed(
                &step.lambda,
                &step.z_lower,
                &step.z_upper,
                ACTIVE_MULTIPLIER,
            );
        }
    }

    /// The Clarabel path of [`Self::compute_step`].
    fn clarabel_step(&mut self, shift_only: bool) -> Option<bool> {
        let t = Instant::now();
        let regularised = self.build_hessian(shift_only);
        self.stats.linear_solve += t.elapsed();
        if !regularised {
            tracing::debug!("SQP: Hessian regularisation failed");
            return None;
        }
        self.solve_step_qp()
    }

    /// `dᵀ P d` for the QP Hessian `P` of the last step.
    fn quadratic_form(&self, d: &[f64]) -> f64 {
        if let (true, Some(active)) = (self.active_set_used, self.active_set.as_ref()) {
            return active.quadratic_form(&self.eval.hessian, d);
        }
        let mut sum = 0.0;
        for c in 0..self.n {
            for p in self.pattern.colptr[c]..self.pattern.colptr[c + 1] {
                let r = self.pattern.rowval[p];
                let v = self.p_values[p] * d[r] * d[c];
                sum += if r == c { v } else { 2.0 * v };
            }
        }
        sum
    }

    /// `λ ← λ + α (λ_QP − λ)`, bound multipliers alike.
    fn adopt_multipliers(&mut self, alpha: f64) {
        let pairs = [
            (&mut self.lambda, &self.step.lambda),
            (&mut self.z_lower, &self.step.z_lower),
            (&mut self.z_upper, &self.step.z_upper),
        ];
        for (dst, src) in pairs {
            for (d, &s) in dst.iter_mut().zip(src) {
                *d += alpha * (s - *d);
            }
        }
    }

    /// l1 merit of a trial evaluation (scaled).
    fn trial_merit(&self) -> f64 {
        let mut theta = 0.0;
        for i in 0..self.m {
            let s = self.scaling.constraints[i];
            theta += super::kkt::violation(
                s * self.trial.constraints[i],
                self.g_lower_s[i],
                self.g_upper_s[i],
            );
        }
        self.scaling.objective * self.trial.objective + self.penalty * theta
    }

    /// Evaluates values at `x_trial`; `None` (error kept) if that fails.
    fn trial_evaluation<N: Nlp + ?Sized>(&mut self, nlp: &mut N) -> Option<f64> {
        let request = EvalRequest::values();
        match evaluate(
            nlp,
            &self.x_trial,
            &request,
            &mut self.trial,
            &mut self.stats.evaluation,
        ) {
            Ok(()) => Some(self.trial_merit()),
            Err(e) => {
                self.last_error = Some(e);
                None
            }
        }
    }

    /// Backtracking on the l1 merit function with one second-order correction.
    fn line_search<N: Nlp + ?Sized>(
        &mut self,
        nlp: &mut N,
        theta: f64,
        theta_lin: f64,
        elastic: bool,
    ) -> StepOutcome {
        let sf = self.scaling.objective;
        let phi0 = sf * self.eval.objective + self.penalty * theta;
        let slope: f64 = self
            .grad_s
            .iter()
            .zip(&self.step.step)
            .map(|(g, d)| g * d)
            .sum::<f64>()
            + self.penalty * (theta_lin - theta);
        let slope = slope.min(0.0);
        let slack = 10.0 * f64::EPSILON * phi0.abs();
        let eta = self.settings.armijo;
        let mut alpha = 1.0;
        let mut any_evaluated = false;
        while alpha >= self.settings.min_step {
            for ((t, &x), &d) in self.x_trial.iter_mut().zip(&self.x).zip(&self.step.step) {
                *t = x + alpha * d;
            }
            if let Some(phi) = self.trial_evaluation(nlp) {
                any_evaluated = true;
                if phi <= phi0 + eta * alpha * slope + slack {
                    self.x.copy_from_slice(&self.x_trial);
                    self.adopt_multipliers(alpha);
                    self.bfgs_remember(alpha);
                    return StepOutcome::Stepped;
                }
                if alpha == 1.0 && self.settings.second_order_correction && self.m > 0 {
                    if let Some(done) =
                        self.second_order_correction(nlp, phi0, slope, slack, elastic)
                    {
                        return done;
                    }
                }
            }
            alpha *= self.settings.backtrack;
        }
        if any_evaluated {
            tracing::debug!(
                phi0,
                slope,
                theta,
                theta_lin,
                elastic,
                "SQP: line search failed"
            );
            StepOutcome::NumericalFailure
        } else {
            StepOutcome::EvaluationFailed
        }
    }

    /// Tries `x + d̂` with `d̂` from the QP whose constraints are re-centred
    /// at the trial point: `c = g(x + d) − J d`. `Some(Stepped)` if accepted.
    fn second_order_correction<N: Nlp + ?Sized>(
        &mut self,
        nlp: &mut N,
        phi0: f64,
        slope: f64,
        slack: f64,
        elastic: bool,
    ) -> Option<StepOutcome> {
        for i in 0..self.m {
            self.work_m[i] = self.scaling.constraints[i] * self.trial.constraints[i];
        }
        for ((&r, &c), &v) in self.jac_rows.iter().zip(&self.jac_cols).zip(&self.jac_s) {
            self.work_m[r] -= v * self.step.step[c];
        }
        let t = Instant::now();
        if self.active_set_used {
            let solved = self.run_active_set(true).unwrap_or(false);
            self.stats.linear_solve += t.elapsed();
            if !solved {
                return None;
            }
            return self.try_corrected_step(nlp, phi0, slope, slack);
        }
        let data = QpData {
            hessian: &self.p_values,
            gradient: &self.q_values,
            constraints: &self.work_m,
            jacobian: &self.jac_s,
            x: &self.x,
            x_lower: &self.bounds.x_lower,
            x_upper: &self.bounds.x_upper,
            g_lower: &self.g_lower_s,
            g_upper: &self.g_upper_s,
            elastic_penalty: self.settings.elastic_penalty.max(self.penalty),
        };
        let instance = if elastic {
            &mut self.elastic
        } else {
            &mut self.qp
        };
        let status = instance.solve(&data, true, &mut self.soc_sol);
        self.stats.qp_iterations += u64::from(self.soc_sol.iterations);
        self.stats.linear_solve += t.elapsed();
        if status != Ok(QpStatus::Solved) {
            return None;
        }
        self.try_corrected_step(nlp, phi0, slope, slack)
    }

    /// Evaluates `x + d̂` (the corrected step in `soc_sol`) and takes it if
    /// the merit decreases enough.
    fn try_corrected_step<N: Nlp + ?Sized>(
        &mut self,
        nlp: &mut N,
        phi0: f64,
        slope: f64,
        slack: f64,
    ) -> Option<StepOutcome> {
        for ((t, &x), &d) in self.x_trial.iter_mut().zip(&self.x).zip(&self.soc_sol.step) {
            *t = x + d;
        }
        let phi = self.trial_evaluation(nlp)?;
        if phi <= phi0 + self.settings.armijo * slope + slack {
            self.stats.soc_steps += 1;
            // The corrected step is the one taken (for BFGS).
            self.step.step.copy_from_slice(&self.soc_sol.step);
            self.x.copy_from_slice(&self.x_trial);
            self.adopt_multipliers(1.0);
            self.bfgs_remember(1.0);
            return Some(StepOutcome::Stepped);
        }
        None
    }

    /// Stores what the BFGS update at the next point needs: `s = α d` and
    /// `∇L(x_old, λ_new)`. Must be called after `x` and `λ` were updated;
    /// the old gradient and Jacobian are still in the scaled buffers.
    fn bfgs_remember(&mut self, alpha: f64) {
        if self.bfgs.is_none() {
            return;
        }
        for (s, &d) in self.bfgs_s.iter_mut().zip(&self.step.step) {
            *s = alpha * d;
        }
        self.lagrangian_gradient_into_work();
        self.bfgs_lag_old.copy_from_slice(&self.work_n);
        self.bfgs_pending = true;
    }

    /// Sets up both Clarabel solvers now (so that later QPs do not allocate),
    /// from the current evaluation.
    pub(crate) fn warm_up_qps(&mut self) -> Result<(), SqpError> {
        if !self.build_hessian(false) {
            return Err(SqpError::QpSetup(
                "Hessian regularisation failed at the start point".into(),
            ));
        }
        let data = QpData {
            hessian: &self.p_values,
            gradient: &self.q_values,
            constraints: &self.g_s,
            jacobian: &self.jac_s,
            x: &self.x,
            x_lower: &self.bounds.x_lower,
            x_upper: &self.bounds.x_upper,
            g_lower: &self.g_lower_s,
            g_upper: &self.g_upper_s,
            elastic_penalty: self.settings.elastic_penalty,
        };
        for instance in [&mut self.qp, &mut self.elastic] {
            instance.prepare(&data).map_err(SqpError::QpSetup)?;
        }
        Ok(())
    }

    /// Max-norm of the last QP step.
    pub(crate) fn last_step_norm(&self) -> f64 {
        self.step.step.iter().fold(0.0, |a, v| a.max(v.abs()))
    }

    /// KKT errors in the user's (unscaled) units; `overall` stays scaled.
    pub(crate) fn unscaled_kkt(&self) -> KktErrors {
        let sf = self.scaling.objective;
        KktErrors {
            primal_infeasibility: max_violation(
                &self.eval.constraints,
                &self.bounds.g_lower,
                &self.bounds.g_upper,
            )
            .max(max_violation(
                &self.x,
                &self.bounds.x_lower,
                &self.bounds.x_upper,
            )),
            dual_infeasibility: self.kkt.dual_infeasibility / sf,
            complementarity: self.kkt.complementarity / sf,
            overall: self.kkt.overall,
        }
    }

    /// Writes the user-scale multipliers.
    pub(crate) fn user_multipliers(
        &self,
        lambda: &mut [f64],
        z_lower: &mut [f64],
        z_upper: &mut [f64],
    ) {
        let sf = self.scaling.objective;
        for ((dst, &v), &sc) in lambda
            .iter_mut()
            .zip(&self.lambda)
            .zip(&self.scaling.constraints)
        {
            *dst = v * sc / sf;
        }
        for (dst, &v) in z_lower.iter_mut().zip(&self.z_lower) {
            *dst = v / sf;
        }
        for (dst, &v) in z_upper.iter_mut().zip(&self.z_upper) {
            *dst = v / sf;
        }
    }

    /// The solution at the current point.
    pub(crate) fn solution(&self, status: SolveStatus, total: Duration) -> Solution {
        let mut lambda = vec![0.0; self.m];
        let mut z_lower = vec![0.0; self.n];
        let mut z_upper = vec![0.0; self.n];
        self.user_multipliers(&mut lambda, &mut z_lower, &mut z_upper);
        Solution {
            status,
            x: self.x.clone(),
            lambda,
            z_lower,
            z_upper,
            constraints: self.eval.constraints.clone(),
            objective: self.eval.objective,
            iterations: self.stats.iterations,
            kkt: self.unscaled_kkt(),
            timings: Timings {
                total,
                evaluation: self.stats.evaluation,
                linear_solve: self.stats.linear_solve,
            },
            error: if status == SolveStatus::InvalidProblem {
                self.last_error.clone()
            } else {
                None
            },
        }
    }
}

fn copy_solution(src: &QpSolution, dst: &mut QpSolution) {
    dst.step.copy_from_slice(&src.step);
    dst.lambda.copy_from_slice(&src.lambda);
    dst.z_lower.copy_from_slice(&src.z_lower);
    dst.z_upper.copy_from_slice(&src.z_upper);
    dst.iterations = src.iterations;
}

/// Calls [`Nlp::eval`], checks sizes and finiteness of what was requested.
pub(crate) fn evaluate<N: Nlp + ?Sized>(
    nlp: &mut N,
    x: &[f64],
    request: &EvalRequest<'_>,
    out: &mut EvalOutput,
    clock: &mut Duration,
) -> Result<(), EvalError> {
    let sizes = (
        out.gradient.len(),
        out.constraints.len(),
        out.jacobian.len(),
        out.hessian.len(),
    );
    let t = Instant::now();
    let result = nlp.eval(x, request, out);
    *clock += t.elapsed();
    result?;
    if sizes
        != (
            out.gradient.len(),
            out.constraints.len(),
            out.jacobian.len(),
            out.hessian.len(),
        )
    {
        return Err(EvalError::User {
            term: PROBLEM_TERM.to_string(),
            message: "eval resized its output buffers".to_string(),
        });
    }
    let non_finite = |quantity: &str| EvalError::NonFinite {
        term: PROBLEM_TERM.to_string(),
        quantity: quantity.to_string(),
        x: x.to_vec(),
    };
    let finite = |v: &[f64]| v.iter().all(|a| a.is_finite());
    if (request.objective && !out.objective.is_finite())
        || (request.constraints && !finite(&out.constraints))
    {
        return Err(non_finite("value"));
    }
    if request.gradient && !finite(&out.gradient) {
        return Err(non_finite("gradient"));
    }
    if request.jacobian && !finite(&out.jacobian) {
        return Err(non_finite("jacobian"));
    }
    if request.hessian.is_some() && !finite(&out.hessian) {
        return Err(non_finite("hessian"));
    }
    Ok(())
}
