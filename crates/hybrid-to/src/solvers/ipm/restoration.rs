//! The feasibility restoration phase (Wächter & Biegler 2006, §3.3): the
//! same IPM applied to
//!
//! ```text
//! min  ρ Σ (p + n) + ζ/2 ‖D_R (x − x_R)‖²
//! s.t. g_l ≤ g(x) − p + n ≤ g_u,   x_l ≤ x ≤ x_u,   p, n ≥ 0
//! ```
//!
//! with `ρ = 1000`, `ζ = √μ`, `D_R = diag(min(1, 1/|x_R|))`. It ends as
//! soon as the restored problem's iterate reduces `θ` by the factor
//! `κ_resto` and is acceptable to its filter; if instead it converges, the
//! point is a stationary point of the infeasibility and the problem is
//! reported locally infeasible.

use super::algorithm::{run, CoreConfig, CoreOutcome, RestoContext};
use super::layout::Layout;
use super::problem::IpmProblem;
use super::steps::{
    a_transpose_y, barrier_objective, least_squares_multipliers, norm_inf, residual, theta, Errors,
};
use super::workspace::Workspace;
use crate::nlp::{EvalError, EvalOutput, EvalRequest, HessianRequest, Iterate, NlpBounds, NlpDims};
use crate::solution::SolveStatus;

const NONE: usize = usize::MAX;
const RHO: f64 = 1000.0;
const BOUND_MULT_RESET_THRESHOLD: f64 = 1000.0;

/// The restoration problem built on the problem being restored.
pub(crate) struct RestorationNlp<'a> {
    inner: &'a mut dyn IpmProblem,
    dims: NlpDims,
    bounds: NlpBounds,
    n: usize,
    m: usize,
    inner_jac_nnz: usize,
    inner_hess_nnz: usize,
    x_ref: Vec<f64>,
    weight: Vec<f64>,
    zeta: f64,
    diag_slot: Vec<usize>,
    inner_out: EvalOutput,
    last_objective: Option<f64>,
}

impl<'a> RestorationNlp<'a> {
    /// Restoration problem around the reference point `x_ref`.
    pub fn new(inner: &'a mut dyn IpmProblem, x_ref: &[f64], mu: f64) -> Self {
        let d = inner.dims().clone();
        let b = inner.bounds().clone();
        let (n, m) = (d.n, d.m);
        let mut jac = d.jacobian.clone();
        jac.ncols = n + 2 * m;
        for r in 0..m {
            jac.rows.push(r);
            jac.cols.push(n + r);
            jac.rows.push(r);
            jac.cols.push(n + m + r);
        }
        let mut hess = d.hessian.clone();
        hess.nrows = n + 2 * m;
        hess.ncols = n + 2 * m;
        let mut diag_slot = vec![NONE; n];
        for (k, (&r, &c)) in d.hessian.rows.iter().zip(&d.hessian.cols).enumerate() {
            if r == c && r < n {
                diag_slot[r] = k;
            }
        }
        for (i, slot) in diag_slot.iter_mut().enumerate() {
            if *slot == NONE {
                hess.rows.push(i);
                hess.cols.push(i);
                *slot = hess.rows.len() - 1;
            }
        }
        let dims = NlpDims {
            n: n + 2 * m,
            m,
            jacobian: jac,
            hessian: hess,
        };
        let mut bounds = NlpBounds {
            x_lower: b.x_lower.clone(),
            x_upper: b.x_upper.clone(),
            g_lower: b.g_lower.clone(),
            g_upper: b.g_upper.clone(),
        };
        bounds.x_lower.extend(std::iter::repeat_n(0.0, 2 * m));
        bounds
            .x_upper
            .extend(std::iter::repeat_n(f64::INFINITY, 2 * m));
        let weight = x_ref
            .iter()
            .map(|x| (1.0 / x.abs()).min(1.0).powi(2))
            .collect();
        Self {
            inner_out: EvalOutput::new(&d),
            inner_jac_nnz: d.jacobian.nnz(),
            inner_hess_nnz: d.hessian.nnz(),
            inner,
            dims,
            bounds,
            n,
            m,
            x_ref: x_ref.to_vec(),
            weight,
            zeta: mu.sqrt(),
            diag_slot,
            last_objective: None,
        }
    }
}

impl IpmProblem for RestorationNlp<'_> {
    fn dims(&self) -> &NlpDims {
        &self.dims
    }

    fn bounds(&self) -> &NlpBounds {
        &self.bounds
    }

    fn eval(
        &mut self,
        x: &[f64],
        request: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        let (n, m) = (self.n, self.m);
        let (xs, pn) = x.split_at(n);
        let (p, nn) = pn.split_at(m);
        let inner_request = EvalRequest {
            objective: request.objective,
            gradient: false,
            constraints: request.constraints,
            jacobian: request.jacobian,
            hessian: request.hessian.map(|h| HessianRequest {
                objective_factor: 0.0,
                lambda: h.lambda,
            }),
        };
        self.inner.eval(xs, &inner_request, &mut self.inner_out)?;
        if request.objective {
            self.last_objective = Some(self.inner_out.objective);
            let penalty: f64 = p.iter().chain(nn).sum();
            let proximity: f64 = xs
                .iter()
                .zip(&self.x_ref)
                .zip(&self.weight)
                .map(|((x, r), w)| w * (x - r) * (x - r))
                .sum();
            out.objective = RHO * penalty + 0.5 * self.zeta * proximity;
        }
        if request.gradient {
            for i in 0..n {
                out.gradient[i] = self.zeta * self.weight[i] * (xs[i] - self.x_ref[i]);
            }
            out.gradient[n..].iter_mut().for_each(|g| *g = RHO);
        }
        if request.constraints {
            for r in 0..m {
                out.constraints[r] = self.inner_out.constraints[r] - p[r] + nn[r];
            }
        }
        if request.jacobian {
            let k = self.inner_jac_nnz;
            out.jacobian[..k].copy_from_slice(&self.inner_out.jacobian);
            for r in 0..m {
                out.jacobian[k + 2 * r] = -1.0;
                out.jacobian[k + 2 * r + 1] = 1.0;
            }
        }
        if let Some(h) = request.hessian {
            let k = self.inner_hess_nnz;
            out.hessian[..k].copy_from_slice(&self.inner_out.hessian);
            out.hessian[k..].iter_mut().for_each(|v| *v = 0.0);
            for i in 0..n {
                out.hessian[self.diag_slot[i]] += h.objective_factor * self.zeta * self.weight[i];
            }
        }
        Ok(())
    }

    fn restored_objective(&self) -> Option<f64> {
        self.last_objective
    }
}

/// Writes the restored problem's `w = (x, s)` into `w_buf`; returns its `θ`.
fn restored_measures(ws: &Workspace, layout: &Layout, w_buf: &mut [f64]) -> f64 {
    let (n, m) = (layout.n, ws.dims.m);
    w_buf[..n].copy_from_slice(&ws.w[..n]);
    w_buf[n..].copy_from_slice(&ws.w[n + 2 * m..n + 2 * m + layout.ns]);
    (0..m)
        .map(|r| (ws.c[r] + ws.w[n + r] - ws.w[n + m + r]).abs())
        .sum()
}

/// The early-termination test of the restoration phase.
pub(crate) fn restored_problem_acceptable(
    problem: &mut dyn IpmProblem,
    ws: &Workspace,
    ctx: &RestoContext<'_>,
    kappa_d: f64,
    kappa_resto: f64,
) -> bool {
    let Some(f) = problem.restored_objective() else {
        return false;
    };
    let mut w = vec![0.0; ctx.layout.nw];
    let theta_o = restored_measures(ws, ctx.layout, &mut w);
    if theta_o > kappa_resto * ctx.theta_start {
        return false;
    }
    let phi_o = barrier_objective(ctx.layout, f, &w, ctx.mu, kappa_d);
    phi_o.is_finite() && ctx.filter.acceptable(theta_o, phi_o)
}

/// What the caller does after a restoration phase.
pub(crate) enum Restored {
    /// Continue the main loop; the restoration took this many iterations.
    Continue(usize),
    /// Stop with this outcome.
    Stop(CoreOutcome),
}

/// Runs the restoration phase from the current iterate of `ws`.
pub(crate) fn restore(
    problem: &mut dyn IpmProblem,
    ws: &mut Workspace,
    cfg: &CoreConfig<'_>,
    mu: f64,
    iter: usize,
) -> Restored {
    let s = cfg.settings;
    let (n, m, nw) = (ws.layout.n, ws.dims.m, ws.layout.nw);
    let theta_start = theta(&ws.c);
    let phi_start = barrier_objective(&ws.layout, ws.cur.objective, &ws.w, mu, s.kappa_d);
    ws.filter.augment(theta_start, phi_start);
    let stop = |status, taken: usize, error| {
        Restored::Stop(CoreOutcome {
            status,
            iterations: iter + taken,
            error,
            restored: false,
            errors: Errors::default(),
        })
    };
    if m == 0 || cfg.max_iter <= iter {
        return stop(SolveStatus::NumericalFailure, 0, None);
    }
    // Start: x as is, p and n in closed form (Ipopt's eq. (33)).
    let bounds = problem.bounds().clone();
    let mu_r = mu.max(norm_inf(&ws.c));
    let mut x0 = ws.w[..n].to_vec();
    let mut zl0 = vec![0.0; n + 2 * m];
    let mut zu0 = vec![0.0; n + 2 * m];
    x0.resize(n + 2 * m, 0.0);
    for r in 0..m {
        let g = ws.cur.constraints[r];
        let viol = g - g.clamp(bounds.g_lower[r], bounds.g_upper[r].max(bounds.g_lower[r]));
        let a = (mu_r - RHO * viol) / (2.0 * RHO);
        let nv = a + (a * a + mu_r * viol / (2.0 * RHO)).max(0.0).sqrt();
        let pv = viol + nv;
        x0[n + r] = pv.max(1e-12);
        x0[n + m + r] = nv.max(1e-12);
        zl0[n + r] = mu_r / x0[n + r];
        zl0[n + m + r] = mu_r / x0[n + m + r];
    }
    for i in 0..n {
        zl0[i] = ws.zl[i].min(RHO);
        zu0[i] = ws.zu[i].min(RHO);
    }
    let start = Iterate {
        x: x0,
        lambda: Some(vec![0.0; m]),
        z_lower: Some(zl0),
        z_upper: Some(zu0),
    };
    let mut resto_nlp = RestorationNlp::new(&mut *problem, &ws.w[..n], mu);
    let mut resto_ws = match ws.resto.take() {
        Some(r)
            if r.fits(
                &resto_nlp.dims,
                None,
                &resto_nlp.bounds,
                s.bound_relax_factor,
            ) =>
        {
            r
        }
        _ => match Workspace::new(
            &resto_nlp.dims,
            None,
            &resto_nlp.bounds,
            s.bound_relax_factor,
        ) {
            Ok(r) => Box::new(r),
            Err(_) => return stop(SolveStatus::NumericalFailure, 0, None),
        },
    };
    resto_ws.set_bounds(&resto_nlp.bounds, s.bound_relax_factor);
    if resto_ws
        .kkt
        .configure(s.kkt_static_regularisation, s.kkt_factorisation)
        .is_err()
    {
        return stop(SolveStatus::NumericalFailure, 0, None);
    }
    resto_ws.log.clear();
    let ctx = RestoContext {
        layout: &ws.layout,
        filter: &ws.filter,
        theta_start,
        mu,
    };
    let resto_cfg = CoreConfig {
        settings: s,
        max_iter: cfg.max_iter - iter,
        deadline: cfg.deadline,
        warm: true,
        mu_init: Some(mu_r),
        resto: Some(ctx),
        iter_offset: cfg.iter_offset + iter,
    };
    let out = run(&mut resto_nlp, &mut resto_ws, &resto_cfg, &start);
    drop(resto_nlp);
    let taken = out.iterations;
    let rw = &resto_ws.w;
    let viol: f64 = (0..m)
        .map(|r| (resto_ws.c[r] + rw[n + r] - rw[n + m + r]).abs() / ws.constraint_scale[r])
        .fold(0.0, f64::max);
    let resume = out.restored
        || (matches!(
            out.status,
            SolveStatus::Solved | SolveStatus::SolvedToAcceptableLevel
        ) && viol <= s.constr_viol_tol);
    let result = if resume {
        ws.w[..n].copy_from_slice(&rw[..n]);
        ws.w[n..nw].copy_from_slice(&rw[n + 2 * m..n + 2 * m + ws.layout.ns]);
        ws.zl[..n].copy_from_slice(&resto_ws.zl[..n]);
        ws.zu[..n].copy_from_slice(&resto_ws.zu[..n]);
        ws.zl[n..nw].copy_from_slice(&resto_ws.zl[n + 2 * m..n + 2 * m + ws.layout.ns]);
        ws.zu[n..nw].copy_from_slice(&resto_ws.zu[n + 2 * m..n + 2 * m + ws.layout.ns]);
        let z_max = ws.zl.iter().chain(&ws.zu).fold(0.0f64, |a, z| a.max(*z));
        if z_max > BOUND_MULT_RESET_THRESHOLD {
            for i in 0..nw {
                ws.zl[i] = if ws.layout.has_lower[i] { 1.0 } else { 0.0 };
                ws.zu[i] = if ws.layout.has_upper[i] { 1.0 } else { 0.0 };
            }
        }
        match reevaluate(problem, ws, s.constr_mult_init_max) {
            Ok(()) => Restored::Continue(taken.max(1)),
            Err(e) => stop(SolveStatus::InvalidProblem, taken, Some(e)),
        }
    } else {
        let status = match out.status {
            SolveStatus::Solved | SolveStatus::SolvedToAcceptableLevel => {
                SolveStatus::LocallyInfeasible
            }
            SolveStatus::MaxIterations => SolveStatus::MaxIterations,
            SolveStatus::TimeLimit => SolveStatus::TimeLimit,
            SolveStatus::InvalidProblem => SolveStatus::InvalidProblem,
            _ => SolveStatus::NumericalFailure,
        };
        // Report the restoration's point: the least infeasible one found.
        ws.w[..n].copy_from_slice(&rw[..n]);
        let _ = reevaluate(problem, ws, s.constr_mult_init_max);
        stop(status, taken, out.error)
    };
    ws.resto = Some(resto_ws);
    result
}

/// Evaluates everything at the current `w` after a restoration.
fn reevaluate(
    problem: &mut dyn IpmProblem,
    ws: &mut Workspace,
    max_y: f64,
) -> Result<(), EvalError> {
    let n = ws.layout.n;
    problem.eval(&ws.w[..n], &EvalRequest::first_order(), &mut ws.cur)?;
    ws.trial.constraints.copy_from_slice(&ws.cur.constraints);
    residual(&ws.layout, &ws.cur.constraints, &ws.w, &mut ws.c);
    if least_squares_multipliers(ws, max_y).is_err() {
        ws.y.iter_mut().for_each(|v| *v = 0.0);
    }
    if ws.dims.hessian.nnz() > 0 {
        let request = EvalRequest {
            hessian: Some(HessianRequest {
                objective_factor: 1.0,
                lambda: &ws.y,
            }),
            ..EvalRequest::default()
        };
        problem.eval(&ws.w[..n], &request, &mut ws.cur)?;
    }
    ws.hessian_stale = false;
    a_transpose_y(&ws.dims, &ws.layout, &ws.cur.jacobian, &ws.y, &mut ws.aty);
    Ok(())
}
