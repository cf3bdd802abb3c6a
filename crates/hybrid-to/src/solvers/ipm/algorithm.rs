//! The main loop of the primal-dual interior-point method (Wächter &
//! Biegler 2006, Algorithm A with the restoration phase of §3.3).

use super::filter::{Filter, LineSearchPoint, KAPPA_SOC};
use super::layout::Layout;
use super::log::{emit_header, IterationRecord};
use super::problem::IpmProblem;
use super::restoration;
use super::settings::{BarrierStrategy, IpmSettings};
use super::steps::{
    a_transpose_y, average_complementarity, barrier_error, barrier_objective, direction, factorise,
    kkt_errors, least_squares_multipliers, max_step_dual, max_step_primal, norm_inf, residual,
    theta, Errors,
};
use super::workspace::Workspace;
use crate::nlp::{EvalError, EvalOutput, EvalRequest, HessianRequest, Iterate};
use crate::solution::SolveStatus;
use std::time::{Duration, Instant};

const NONE: usize = usize::MAX;
/// Restoration succeeds once `θ` drops below this fraction of its start.
const KAPPA_RESTO: f64 = 0.9;
/// Adaptive barrier: required KKT-error decrease and number of references.
const REFS_RED_FACT: f64 = 0.9999;
const NUM_REFS_MAX: usize = 4;
const ADAPTIVE_MONOTONE_INIT_FACTOR: f64 = 0.8;
const SIGMA_MAX: f64 = 100.0;
const MU_MAX: f64 = 1e5;

/// How the core is run.
pub(crate) struct CoreConfig<'a> {
    pub settings: &'a IpmSettings,
    pub max_iter: usize,
    pub deadline: Option<Instant>,
    /// Warm start (smaller bound push, given multipliers).
    pub warm: bool,
    /// Initial barrier parameter overriding the settings.
    pub mu_init: Option<f64>,
    /// Set when this run is a restoration phase.
    pub resto: Option<RestoContext<'a>>,
    /// Iterations already taken (for the log).
    pub iter_offset: usize,
}

/// What the restoration run checks against: the problem being restored.
pub(crate) struct RestoContext<'a> {
    pub layout: &'a Layout,
    pub filter: &'a Filter,
    pub theta_start: f64,
    pub mu: f64,
}

/// How a core run ended.
#[derive(Debug, Clone)]
pub(crate) struct CoreOutcome {
    pub status: SolveStatus,
    pub iterations: usize,
    pub error: Option<EvalError>,
    /// Restoration run only: the restored problem's iterate is acceptable.
    pub restored: bool,
    pub errors: Errors,
}

pub(crate) fn eval_timed(
    problem: &mut dyn IpmProblem,
    x: &[f64],
    request: &EvalRequest<'_>,
    out: &mut EvalOutput,
    time: &mut Duration,
) -> Result<(), EvalError> {
    let t = Instant::now();
    let r = problem.eval(x, request, out);
    *time += t.elapsed();
    r
}

/// Evaluates the Hessian of the Lagrangian at the current point and `y`.
fn eval_hessian(problem: &mut dyn IpmProblem, ws: &mut Workspace) -> Result<(), EvalError> {
    ws.hessian_stale = false;
    if ws.dims.hessian.nnz() == 0 {
        return Ok(());
    }
    let n = ws.layout.n;
    let request = EvalRequest {
        hessian: Some(HessianRequest {
            objective_factor: 1.0,
            lambda: &ws.y,
        }),
        ..EvalRequest::default()
    };
    eval_timed(
        problem,
        &ws.w[..n],
        &request,
        &mut ws.cur,
        &mut ws.eval_time,
    )
}

/// Starting point: push into the box, slacks, bound and constraint
/// multipliers, first evaluation. Returns the initial `μ`.
fn initialize(
    problem: &mut dyn IpmProblem,
    ws: &mut Workspace,
    cfg: &CoreConfig<'_>,
    start: &Iterate,
) -> Result<f64, EvalError> {
    let s = cfg.settings;
    let (n, nw) = (ws.layout.n, ws.layout.nw);
    for (wi, xi) in ws.w.iter_mut().zip(&start.x) {
        *wi = *xi;
    }
    let (push, frac) = if cfg.warm {
        (s.warm_start_bound_push, s.warm_start_bound_frac)
    } else {
        (s.bound_push, s.bound_frac)
    };
    ws.layout.push_inside(&mut ws.w[..n], push, frac);
    // A warm start with given multipliers knows `y` already: the Hessian
    // comes with the first evaluation (the second push below leaves `x` as
    // it is), saving the separate Hessian evaluation at the end.
    let given_y = cfg.warm && start.lambda.as_ref().is_some_and(|l| l.len() == ws.y.len());
    if given_y {
        if let Some(lambda) = &start.lambda {
            ws.y.copy_from_slice(lambda);
        }
    }
    let request = if given_y && ws.dims.hessian.nnz() > 0 {
        EvalRequest {
            hessian: Some(HessianRequest {
                objective_factor: 1.0,
                lambda: &ws.y,
            }),
            ..EvalRequest::first_order()
        }
    } else {
        EvalRequest::first_order()
    };
    eval_timed(
        problem,
        &ws.w[..n],
        &request,
        &mut ws.cur,
        &mut ws.eval_time,
    )?;
    ws.hessian_stale = !given_y;
    for (r, &k) in ws.layout.row_slack.iter().enumerate() {
        if k != NONE {
            ws.w[k] = ws.cur.constraints[r];
        }
    }
    ws.layout.push_inside(&mut ws.w, push, frac);
    residual(&ws.layout, &ws.cur.constraints, &ws.w, &mut ws.c);
    let mut mu = cfg.mu_init.unwrap_or(s.mu_init);
    ws.zl.iter_mut().for_each(|z| *z = 0.0);
    ws.zu.iter_mut().for_each(|z| *z = 0.0);
    if cfg.warm {
        if let Some(lambda) = &start.lambda {
            for (y, l) in ws.y.iter_mut().zip(lambda) {
                *y = *l;
            }
        }
        let z_push = s.warm_start_mult_bound_push;
        if cfg.mu_init.is_none() {
            mu = s.warm_start_mu_init;
        }
        // Row of each slack, for the slacks' multipliers below.
        let mut slack_row = vec![None; nw];
        for (r, &k) in ws.layout.row_slack.iter().enumerate() {
            if let Some(slot) = slack_row.get_mut(k) {
                *slot = Some(r);
            }
        }
        for i in 0..nw {
            let given = |v: &Option<Vec<f64>>| -> Option<f64> {
                if i < n {
                    v.as_ref().and_then(|z| z.get(i).copied())
                } else {
                    // Slack bounds: from the row multiplier, y = z_U − z_L.
                    let r = slack_row.get(i).copied().flatten()?;
                    start.lambda.as_ref()?;
                    Some(ws.y[r])
                }
            };
            if ws.layout.has_lower[i] {
                let d = ws.w[i] - ws.layout.lower[i];
                let z = if i < n {
                    given(&start.z_lower)
                } else {
                    given(&start.z_lower).map(|y| (-y).max(0.0))
                };
                ws.zl[i] = z.unwrap_or(mu / d).max(z_push);
            }
            if ws.layout.has_upper[i] {
                let d = ws.layout.upper[i] - ws.w[i];
                let z = if i < n {
                    given(&start.z_upper)
                } else {
                    given(&start.z_upper).map(|y| y.max(0.0))
                };
                ws.zu[i] = z.unwrap_or(mu / d).max(z_push);
            }
        }
        if start.lambda.is_none() {
            let t = Instant::now();
            let r = least_squares_multipliers(ws, s.constr_mult_init_max);
            ws.linear_time += t.elapsed();
            if r.is_err() {
                ws.y.iter_mut().for_each(|v| *v = 0.0);
            }
        }
    } else {
        for i in 0..nw {
            if ws.layout.has_lower[i] {
                ws.zl[i] = s.bound_mult_init_val;
            }
            if ws.layout.has_upper[i] {
                ws.zu[i] = s.bound_mult_init_val;
            }
        }
        let t = Instant::now();
        let r = least_squares_multipliers(ws, s.constr_mult_init_max);
        ws.linear_time += t.elapsed();
        if r.is_err() {
            ws.y.iter_mut().for_each(|v| *v = 0.0);
        }
    }
    if ws.hessian_stale {
        eval_hessian(problem, ws)?;
    }
    a_transpose_y(&ws.dims, &ws.layout, &ws.cur.jacobian, &ws.y, &mut ws.aty);
    Ok(mu)
}

/// Unscaled optimality measures (for the tolerances on the user's scale).
pub(crate) fn unscaled_measures(ws: &Workspace, errors: &Errors) -> (f64, f64, f64) {
    let sf = ws.objective_scale;
    let layout = &ws.layout;
    let mut viol = 0.0f64;
    for i in 0..layout.n {
        let x = ws.w[i];
        viol = viol
            .max(layout.lower_exact[i] - x)
            .max(x - layout.upper_exact[i]);
    }
    for (r, &g) in ws.cur.constraints.iter().enumerate() {
        let s = ws.constraint_scale[r];
        let k = layout.row_slack[r];
        let (lo, hi) = if k == NONE {
            (layout.row_target[r], layout.row_target[r])
        } else {
            (layout.lower_exact[k], layout.upper_exact[k])
        };
        viol = viol.max((lo - g) / s).max((g - hi) / s);
    }
    (errors.dual / sf, viol.max(0.0), errors.compl / sf)
}

/// The monotone update `μ ← max(μ_min, min(κ_μ μ, μ^θ_μ))`.
fn monotone_decrease(s: &IpmSettings, mu: f64, mu_min: f64) -> f64 {
    (s.mu_linear_decrease_factor * mu)
        .min(mu.powf(s.mu_superlinear_decrease_power))
        .max(mu_min)
}

/// Mehrotra probing: `μ = σ μ_avg` with `σ = (μ_aff / μ_avg)³`.
fn probe_mu(
    ws: &mut Workspace,
    mu_min: f64,
    mu_max: f64,
    kappa_d: f64,
) -> Result<f64, crate::linalg::LinSolveError> {
    let (avg, count) = average_complementarity(&ws.layout, &ws.w, &ws.zl, &ws.zu);
    if count == 0 {
        return Ok(mu_min);
    }
    direction(ws, 0.0, kappa_d, false)?;
    let ap = max_step_primal(&ws.layout, &ws.w, &ws.dir, 1.0);
    let ad = max_step_dual(&ws.layout, &ws.zl, &ws.zu, &ws.dzl, &ws.dzu, 1.0);
    let layout = &ws.layout;
    let mut sum = 0.0;
    for i in 0..layout.nw {
        if layout.has_lower[i] {
            sum += (ws.w[i] + ap * ws.dir[i] - layout.lower[i]) * (ws.zl[i] + ad * ws.dzl[i]);
        }
        if layout.has_upper[i] {
            sum += (layout.upper[i] - ws.w[i] - ap * ws.dir[i]) * (ws.zu[i] + ad * ws.dzu[i]);
        }
    }
    let mu_aff = (sum / count as f64).max(0.0);
    let sigma = (mu_aff / avg).powi(3).min(SIGMA_MAX);
    Ok((sigma * avg).clamp(mu_min, mu_max.max(mu_min)))
}

/// Result of a line search.
enum LineSearch {
    Accepted {
        alpha_pr: f64,
        alpha_du: f64,
        trials: usize,
        augment: bool,
    },
    Failed(Option<EvalError>),
}

/// Sets `ws.w_trial = w + α d` (d = `dir` or `dir_soc`).
fn set_trial(ws: &mut Workspace, alpha: f64, soc: bool) {
    let d = if soc { &ws.dir_soc } else { &ws.dir };
    for ((t, w), d) in ws.w_trial.iter_mut().zip(&ws.w).zip(d.iter()) {
        *t = w + alpha * d;
    }
    for i in 0..ws.layout.n {
        if ws.layout.is_fixed(i) {
            ws.w_trial[i] = ws.w[i];
        }
    }
}

/// Evaluates `f` and `g` at the trial point; returns `(θ, φ)`.
fn eval_trial(
    problem: &mut dyn IpmProblem,
    ws: &mut Workspace,
    mu: f64,
    kappa_d: f64,
) -> Result<(f64, f64), EvalError> {
    let n = ws.layout.n;
    eval_timed(
        problem,
        &ws.w_trial[..n],
        &EvalRequest::values(),
        &mut ws.trial,
        &mut ws.eval_time,
    )?;
    residual(
        &ws.layout,
        &ws.trial.constraints,
        &ws.w_trial,
        &mut ws.c_trial,
    );
    let phi = barrier_objective(&ws.layout, ws.trial.objective, &ws.w_trial, mu, kappa_d);
    Ok((theta(&ws.c_trial), phi))
}

/// Backtracking trials from which a step counts as heavily shortened (the step
/// is at most `2^-(n-1)` of the longest one).
const STALL_TRIALS: usize = 10;
/// Consecutive heavily shortened steps that trigger restoration.
const STALL_STEPS: usize = 10;
/// The streak only counts while `θ` stays above this fraction of its start.
const STALL_PROGRESS: f64 = 0.99;

/// Watches for a streak of heavily shortened steps without progress in `θ`.
#[derive(Debug, Default)]
struct Stall {
    steps: usize,
    theta_start: f64,
}

impl Stall {
    /// Records an accepted step after `trials` backtracking trials that left
    /// the infeasibility at `theta`; true once the streak is long enough.
    fn stuck(&mut self, trials: usize, theta: f64) -> bool {
        if trials < STALL_TRIALS {
            self.steps = 0;
            return false;
        }
        if self.steps == 0 {
            self.theta_start = theta;
        }
        if theta < STALL_PROGRESS * self.theta_start {
            self.steps = 0;
            return false;
        }
        self.steps += 1;
        self.steps >= STALL_STEPS
    }
}

/// The backtracking filter line search with second-order corrections.
fn line_search(
    problem: &mut dyn IpmProblem,
    ws: &mut Workspace,
    s: &IpmSettings,
    mu: f64,
    tau: f64,
    point: &LineSearchPoint,
) -> LineSearch {
    let kappa_d = s.kappa_d;
    let alpha_max = max_step_primal(&ws.layout, &ws.w, &ws.dir, tau);
    let alpha_min = point.alpha_min();
    let mut alpha = alpha_max;
    let mut trials = 0;
    let mut last_error = None;
    loop {
        trials += 1;
        set_trial(ws, alpha, false);
        match eval_trial(problem, ws, mu, kappa_d) {
            Err(e) => last_error = Some(e),
            Ok((theta_t, phi_t)) => {
                if let Some(augment) = point.accept(&ws.filter, alpha, theta_t, phi_t) {
                    let alpha_du = max_step_dual(&ws.layout, &ws.zl, &ws.zu, &ws.dzl, &ws.dzu, tau);
                    return LineSearch::Accepted {
                        alpha_pr: alpha,
                        alpha_du,
                        trials,
                        augment,
                    };
                }
                if trials == 1 && theta_t >= point.theta && s.max_soc > 0 {
                    if let Some(accepted) = second_order_correction(
                        problem,
                        ws,
                        &StepContext {
                            settings: s,
                            mu,
                            tau,
                            point,
                        },
                        alpha,
                        theta_t,
                    ) {
                        return accepted;
                    }
                }
            }
        }
        alpha *= 0.5;
        if alpha < alpha_min {
            return LineSearch::Failed(last_error);
        }
    }
}

/// The fixed data of one line search.
struct StepContext<'a> {
    settings: &'a IpmSettings,
    mu: f64,
    tau: f64,
    point: &'a LineSearchPoint,
}

/// Up to `max_soc` second-order corrections of a rejected full step
/// `alpha` whose trial violation was `theta_trial`.
fn second_order_correction(
    problem: &mut dyn IpmProblem,
    ws: &mut Workspace,
    step: &StepContext<'_>,
    alpha: f64,
    theta_trial: f64,
) -> Option<LineSearch> {
    let (s, mu, tau, point) = (step.settings, step.mu, step.tau, step.point);
    for ((soc, c), ct) in ws.c_soc.iter_mut().zip(&ws.c).zip(&ws.c_trial) {
        *soc = alpha * c + ct;
    }
    let mut theta_old = theta_trial;
    for _ in 0..s.max_soc {
        if direction(ws, mu, s.kappa_d, true).is_err() {
            return None;
        }
        let alpha_soc = max_step_primal(&ws.layout, &ws.w, &ws.dir_soc, tau);
        set_trial(ws, alpha_soc, true);
        let Ok((theta_s, phi_s)) = eval_trial(problem, ws, mu, s.kappa_d) else {
            return None;
        };
        if let Some(augment) = point.accept(&ws.filter, alpha_soc, theta_s, phi_s) {
            ws.dir.copy_from_slice(&ws.dir_soc);
            let alpha_du = max_step_dual(&ws.layout, &ws.zl, &ws.zu, &ws.dzl, &ws.dzu, tau);
            return Some(LineSearch::Accepted {
                alpha_pr: alpha_soc,
                alpha_du,
                trials: 1,
                augment,
            });
        }
        if theta_s > KAPPA_SOC * theta_old {
            break;
        }
        theta_old = theta_s;
        for ((soc, ct), _) in ws.c_soc.iter_mut().zip(&ws.c_trial).zip(0..) {
            *soc = alpha_soc * *soc + ct;
        }
    }
    // Restore the ordinary multiplier steps for the backtracking.
    super::steps::bound_multiplier_steps(ws, mu, false);
    None
}

/// Moves to the accepted trial point and updates the multipliers.
fn take_step(ws: &mut Workspace, alpha_pr: f64, alpha_du: f64, mu: f64, kappa_sigma: f64) {
    let (nw, layout) = (ws.layout.nw, &ws.layout);
    ws.w.copy_from_slice(&ws.w_trial);
    ws.cur.objective = ws.trial.objective;
    ws.cur.constraints.copy_from_slice(&ws.trial.constraints);
    ws.c.copy_from_slice(&ws.c_trial);
    for (y, dy) in ws.y.iter_mut().zip(&ws.dir[nw..]) {
        *y += alpha_pr * dy;
    }
    for i in 0..nw {
        if layout.has_lower[i] {
            let d = ws.w[i] - layout.lower[i];
            let z = ws.zl[i] + alpha_du * ws.dzl[i];
            ws.zl[i] = z.min(kappa_sigma * mu / d).max(mu / (kappa_sigma * d));
        }
        if layout.has_upper[i] {
            let d = layout.upper[i] - ws.w[i];
            let z = ws.zu[i] + alpha_du * ws.dzu[i];
            ws.zu[i] = z.min(kappa_sigma * mu / d).max(mu / (kappa_sigma * d));
        }
    }
}

/// Evaluates first derivatives at the (new) current point. The Hessian
/// waits until an iteration needs it ([`ensure_hessian`]): the last iterate
/// of a solve, often the only one of a warm re-plan, never does.
fn eval_derivatives(problem: &mut dyn IpmProblem, ws: &mut Workspace) -> Result<(), EvalError> {
    let n = ws.layout.n;
    ws.hessian_stale = true;
    let request = EvalRequest {
        gradient: true,
        jacobian: true,
        ..EvalRequest::default()
    };
    let (f, _) = (ws.cur.objective, ());
    eval_timed(
        problem,
        &ws.w[..n],
        &request,
        &mut ws.cur,
        &mut ws.eval_time,
    )?;
    ws.cur.objective = f;
    ws.cur.constraints.copy_from_slice(&ws.trial.constraints);
    a_transpose_y(&ws.dims, &ws.layout, &ws.cur.jacobian, &ws.y, &mut ws.aty);
    Ok(())
}

/// Evaluates the Hessian at the current point and `y` if it is not current.
fn ensure_hessian(problem: &mut dyn IpmProblem, ws: &mut Workspace) -> Result<(), EvalError> {
    if ws.hessian_stale {
        eval_hessian(problem, ws)?;
    }
    Ok(())
}

fn outcome(
    status: SolveStatus,
    iterations: usize,
    errors: Errors,
    error: Option<EvalError>,
) -> CoreOutcome {
    CoreOutcome {
        status,
        iterations,
        error,
        restored: false,
        errors,
    }
}

/// Runs the interior-point method on `problem` from `start`.
pub(crate) fn run(
    problem: &mut dyn IpmProblem,
    ws: &mut Workspace,
    cfg: &CoreConfig<'_>,
    start: &Iterate,
) -> CoreOutcome {
    let s = cfg.settings;
    let loud = s.print_iterations;
    let logging = tracing::enabled!(target: "hybrid_to::ipm", tracing::Level::DEBUG)
        || (loud && tracing::enabled!(target: "hybrid_to::ipm", tracing::Level::INFO));
    let in_resto = cfg.resto.is_some();
    // Ipopt's floor: the barrier problems need not be solved more
    // accurately than the termination test asks, on the scaled problem
    // (complementarity is tested unscaled, hence the objective scale).
    let mu_min = if s.mu_min > 0.0 {
        s.mu_min
    } else {
        let target = s.tol.min(s.compl_inf_tol * ws.objective_scale);
        (target / (s.barrier_tol_factor + 1.0)).max(1e-11)
    };
    // Only the outer problem's warm solves keep the structural knowledge.
    ws.kkt.reset(cfg.warm && !in_resto);
    ws.filter.clear();
    ws.kkt_refs.clear();
    let mut mu = match initialize(problem, ws, cfg, start) {
        Ok(mu) => mu,
        Err(e) => return outcome(SolveStatus::InvalidProblem, 0, Errors::default(), Some(e)),
    };
    let theta0 = theta(&ws.c);
    let theta_max = 1e4 * theta0.max(1.0);
    let theta_min = 1e-4 * theta0.max(1.0);
    let mu_max = MU_MAX.min(
        1e3 * average_complementarity(&ws.layout, &ws.w, &ws.zl, &ws.zu)
            .0
            .max(mu),
    );
    let mut free_mode = s.barrier_strategy == BarrierStrategy::Adaptive;
    let mut iter = 0usize;
    let mut acceptable_count = 0usize;
    let mut tiny_step = false;
    // Streak of heavily shortened steps that leave the infeasibility where it
    // was (Ipopt's watchdog trigger, here leading to restoration): the filter
    // keeps accepting tiny steps that only lower the objective, as on an
    // infeasible problem, and the solve would creep until its iteration limit.
    let mut stall = Stall::default();
    let mut record = IterationRecord {
        restoration: in_resto,
        ..IterationRecord::default()
    };
    if logging && !in_resto {
        emit_header(loud);
    }
    loop {
        let errors = kkt_errors(ws);
        record.iter = cfg.iter_offset + iter;
        record.objective = ws.cur.objective / ws.objective_scale;
        record.inf_pr = errors.primal;
        record.inf_du = errors.dual;
        record.mu = mu;
        if ws.log.len() < ws.log.capacity() {
            ws.log.push(record);
        }
        if logging {
            record.emit(loud);
        }
        if let Some(ctx) = &cfg.resto {
            if iter > 0
                && restoration::restored_problem_acceptable(
                    problem,
                    ws,
                    ctx,
                    s.kappa_d,
                    KAPPA_RESTO,
                )
            {
                let mut o = outcome(SolveStatus::Solved, iter, errors, None);
                o.restored = true;
                return o;
            }
        }
        let (dual_u, viol_u, compl_u) = unscaled_measures(ws, &errors);
        if errors.overall <= s.tol
            && dual_u <= s.dual_inf_tol
            && viol_u <= s.constr_viol_tol
            && compl_u <= s.compl_inf_tol
        {
            return outcome(SolveStatus::Solved, iter, errors, None);
        }
        if s.acceptable_iter > 0
            && errors.overall <= s.acceptable_tol
            && dual_u <= s.acceptable_dual_inf_tol
            && viol_u <= s.acceptable_constr_viol_tol
            && compl_u <= s.acceptable_compl_inf_tol
        {
            acceptable_count += 1;
            if acceptable_count >= s.acceptable_iter {
                return outcome(SolveStatus::SolvedToAcceptableLevel, iter, errors, None);
            }
        } else {
            acceptable_count = 0;
        }
        if iter >= cfg.max_iter {
            return outcome(SolveStatus::MaxIterations, iter, errors, None);
        }
        if cfg.deadline.is_some_and(|d| Instant::now() >= d) {
            return outcome(SolveStatus::TimeLimit, iter, errors, None);
        }
        // Barrier parameter: monotone mode (also the adaptive fallback).
        if free_mode {
            let reference = ws.kkt_refs.iter().fold(0.0f64, |a, &v| a.max(v));
            if !ws.kkt_refs.is_empty() && errors.overall > REFS_RED_FACT * reference {
                free_mode = false;
                let (avg, _) = average_complementarity(&ws.layout, &ws.w, &ws.zl, &ws.zu);
                mu = (ADAPTIVE_MONOTONE_INIT_FACTOR * avg).max(mu_min);
                ws.filter.clear();
            } else {
                if ws.kkt_refs.len() >= NUM_REFS_MAX {
                    ws.kkt_refs.remove(0);
                }
                ws.kkt_refs.push(errors.overall);
            }
        }
        if !free_mode {
            loop {
                let e_mu = barrier_error(ws, &errors, mu);
                if (e_mu <= s.barrier_tol_factor * mu || tiny_step) && mu > mu_min {
                    tiny_step = false;
                    if s.barrier_strategy == BarrierStrategy::Adaptive {
                        free_mode = true;
                        ws.kkt_refs.clear();
                        ws.kkt_refs.push(errors.overall);
                        break;
                    }
                    mu = monotone_decrease(s, mu, mu_min);
                    ws.filter.clear();
                } else {
                    break;
                }
            }
        }
        let tau = s.tau_min.max(1.0 - mu);
        if let Err(e) = ensure_hessian(problem, ws) {
            return outcome(SolveStatus::InvalidProblem, iter, errors, Some(e));
        }
        // Factorise with inertia correction.
        let t = Instant::now();
        let reg = factorise(ws, mu, s.max_hessian_perturbation);
        ws.linear_time += t.elapsed();
        let reg = match reg {
            Ok(Some(r)) => r,
            Ok(None) | Err(_) => {
                if in_resto {
                    return outcome(SolveStatus::NumericalFailure, iter, errors, None);
                }
                match restoration::restore(problem, ws, cfg, mu, iter) {
                    restoration::Restored::Continue(taken) => {
                        iter += taken;
                        continue;
                    }
                    restoration::Restored::Stop(o) => return o,
                }
            }
        };
        record.regularisation = reg.delta_w;
        if free_mode {
            let t = Instant::now();
            let probed = probe_mu(ws, mu_min, mu_max, s.kappa_d);
            ws.linear_time += t.elapsed();
            match probed {
                Ok(new_mu) => {
                    if new_mu != mu {
                        ws.filter.clear();
                    }
                    mu = new_mu;
                }
                Err(_) => return outcome(SolveStatus::NumericalFailure, iter, errors, None),
            }
        }
        let t = Instant::now();
        let solved = direction(ws, mu, s.kappa_d, false);
        ws.linear_time += t.elapsed();
        if solved.is_err() {
            return outcome(SolveStatus::NumericalFailure, iter, errors, None);
        }
        let nw = ws.layout.nw;
        record.step_norm = norm_inf(&ws.dir[..nw]);
        let relative_step = ws.dir[..nw]
            .iter()
            .zip(&ws.w)
            .fold(0.0f64, |a, (d, w)| a.max(d.abs() / (1.0 + w.abs())));
        let theta_cur = theta(&ws.c);
        let phi_cur = barrier_objective(&ws.layout, ws.cur.objective, &ws.w, mu, s.kappa_d);
        let grad_phi_d: f64 = ws
            .grad_phi
            .iter()
            .zip(&ws.dir[..nw])
            .map(|(g, d)| g * d)
            .sum();
        let point = LineSearchPoint {
            theta: theta_cur,
            phi: phi_cur,
            grad_phi_d,
            theta_max,
            theta_min,
        };
        let ls = if relative_step < 10.0 * f64::EPSILON && theta_cur < 1e-8 {
            // Tiny step (Ipopt): take it whole and force a barrier decrease.
            tiny_step = true;
            let alpha = max_step_primal(&ws.layout, &ws.w, &ws.dir, tau);
            set_trial(ws, alpha, false);
            match eval_trial(problem, ws, mu, s.kappa_d) {
                Ok(_) => LineSearch::Accepted {
                    alpha_pr: alpha,
                    alpha_du: max_step_dual(&ws.layout, &ws.zl, &ws.zu, &ws.dzl, &ws.dzu, tau),
                    trials: 1,
                    augment: false,
                },
                Err(e) => LineSearch::Failed(Some(e)),
            }
        } else {
            line_search(problem, ws, s, mu, tau, &point)
        };
        match ls {
            LineSearch::Accepted {
                alpha_pr,
                alpha_du,
                trials,
                augment,
            } => {
                if augment {
                    ws.filter.augment(theta_cur, phi_cur);
                }
                record.alpha_pr = alpha_pr;
                record.alpha_du = alpha_du;
                record.ls = trials;
                take_step(ws, alpha_pr, alpha_du, mu, s.kappa_sigma);
                if let Err(e) = eval_derivatives(problem, ws) {
                    return outcome(SolveStatus::InvalidProblem, iter + 1, errors, Some(e));
                }
                iter += 1;
                let infeasible = theta_cur > s.constr_viol_tol;
                if !in_resto && infeasible && stall.stuck(trials, theta(&ws.c)) {
                    stall = Stall::default();
                    match restoration::restore(problem, ws, cfg, mu, iter) {
                        restoration::Restored::Continue(taken) => iter += taken,
                        restoration::Restored::Stop(o) => return o,
                    }
                }
            }
            LineSearch::Failed(error) => {
                if let Some(e) = error {
                    // The step ran into points where the problem cannot be
                    // evaluated: report the failing term.
                    return outcome(SolveStatus::InvalidProblem, iter, errors, Some(e));
                }
                if in_resto {
                    return outcome(SolveStatus::NumericalFailure, iter, errors, None);
                }
                match restoration::restore(problem, ws, cfg, mu, iter) {
                    restoration::Restored::Continue(taken) => iter += taken,
                    restoration::Restored::Stop(o) => return o,
                }
            }
        }
    }
}
