//! The square-system path: Newton's method on `g(x) = g_target`.
//!
//! A problem whose free variables are unbounded, whose constraints are all
//! equalities and whose number of constraints equals the number of free
//! variables (a transcribed initial value problem: every knot after the
//! fixed first one is determined by the dynamics) has, where its Jacobian
//! `J` is non-singular, an isolated feasible point, and that point is the
//! local solution whatever the objective. The KKT conditions reduce to
//!
//! ```text
//! g(x) = g_target,      Jᵀ y = −∇f        (no bound multipliers)
//! ```
//!
//! The interior-point iteration on such a problem is Newton's method on the
//! first equation (the KKT step's `Δx = −J⁻¹ c` does not depend on the
//! Hessian) plus barrier and filter bookkeeping that has nothing to act on.
//! This path runs that Newton method directly: `J` in block-triangular form
//! ([`super::block_triangular`], one small dense block per time step), a
//! backtracking line search with the Armijo condition on `θ = ‖c‖₁` behind
//! a watchdog (a rejected full step is taken anyway, with up to two more
//! full steps, before the path returns to that point and backtracks), and
//! the multipliers `y = −J⁻ᵀ ∇f` at every iterate, so that the dual
//! infeasibility is zero to rounding. Scaling and termination are the
//! interior-point method's (scaled KKT error ≤ `tol`, unscaled violation ≤
//! `constr_viol_tol`).
//!
//! Whenever the path cannot finish — a singular block, a failed line search,
//! an evaluation error, [`MAX_ITERATIONS`] without convergence — the caller
//! runs the full interior-point method from the original start, so the path
//! only ever saves time.

use super::algorithm::eval_timed;
use super::block_triangular::BlockTriangular;
use super::filter::KAPPA_SOC;
use super::log::IterationRecord;
use super::problem::{IpmProblem, ScaledNlp};
use super::settings::IpmSettings;
use crate::linalg::max_abs;
use crate::nlp::{EvalOutput, EvalRequest, Iterate, Nlp, NlpBounds, NlpDims};
use crate::solution::{KktErrors, Solution, SolveStatus, Timings};
use std::time::{Duration, Instant};

/// Newton iterations before handing over to the interior-point method.
pub(crate) const MAX_ITERATIONS: usize = 50;
/// Sufficient decrease of `θ` per unit step (Ipopt's `η_φ`).
const ARMIJO: f64 = 1e-4;
/// Smallest step length tried by the line search.
const ALPHA_MIN: f64 = 1e-6;
/// Ipopt's `s_max` of the scaled dual infeasibility.
const S_MAX: f64 = 100.0;
/// Full steps the watchdog takes before it gives up and backtracks
/// (Ipopt's `watchdog_trial_iter_max`).
const WATCHDOG_STEPS: usize = 3;

/// True when the problem has the square shape this path needs: every row an
/// equality with a finite target, every variable fixed or free of bounds,
/// and as many rows as free variables.
pub(crate) fn is_square(dims: &NlpDims, bounds: &NlpBounds) -> bool {
    let rows_equal = bounds
        .g_lower
        .iter()
        .zip(&bounds.g_upper)
        .all(|(l, u)| l == u && l.is_finite());
    let mut free = 0;
    for (l, u) in bounds.x_lower.iter().zip(&bounds.x_upper) {
        if l == u {
            continue;
        }
        if l.is_finite() || u.is_finite() {
            return false;
        }
        free += 1;
    }
    dims.m > 0 && rows_equal && free == dims.m
}

/// Buffers and the Jacobian's block-triangular analysis for one structure.
pub(crate) struct SquareWorkspace {
    dims: NlpDims,
    /// The [`Nlp::structure_id`] of the last problem solved with it.
    pub structure_id: Option<u64>,
    fixed: Vec<bool>,
    /// `None`: the structure has no usable block-triangular form.
    factor: Option<BlockTriangular>,
    /// Global column of each local (free) column.
    free_cols: Vec<usize>,
    x: Vec<f64>,
    x_trial: Vec<f64>,
    cur: EvalOutput,
    trial: EvalOutput,
    c: Vec<f64>,
    c_trial: Vec<f64>,
    dx: Vec<f64>,
    /// The Newton step while second-order corrections are tried.
    dx_full: Vec<f64>,
    c_soc: Vec<f64>,
    q: Vec<f64>,
    y: Vec<f64>,
    aty: Vec<f64>,
    /// The watchdog's checkpoint: the iterate where it started.
    checkpoint: Checkpoint,
    /// Iteration table of the last run.
    pub log: Vec<IterationRecord>,
    /// The analysis was made during the current solve.
    pub fresh: bool,
}

impl SquareWorkspace {
    /// Analyses a square problem (remembering when its Jacobian has no
    /// suitable block-triangular form, so that the analysis is not redone).
    pub fn new(dims: &NlpDims, id: Option<u64>, bounds: &NlpBounds) -> Self {
        let fixed: Vec<bool> = bounds
            .x_lower
            .iter()
            .zip(&bounds.x_upper)
            .map(|(l, u)| l == u)
            .collect();
        let factor =
            BlockTriangular::analyse(dims.m, &dims.jacobian.rows, &dims.jacobian.cols, &fixed);
        let free_cols = (0..dims.n).filter(|&i| !fixed[i]).collect();
        let (n, m) = (dims.n, dims.m);
        Self {
            dims: dims.clone(),
            structure_id: id,
            fixed,
            factor,
            free_cols,
            x: vec![0.0; n],
            x_trial: vec![0.0; n],
            cur: EvalOutput::new(dims),
            trial: EvalOutput::new(dims),
            c: vec![0.0; m],
            c_trial: vec![0.0; m],
            dx: vec![0.0; m],
            dx_full: vec![0.0; m],
            c_soc: vec![0.0; m],
            q: vec![0.0; m],
            y: vec![0.0; m],
            aty: vec![0.0; n],
            checkpoint: Checkpoint {
                x: vec![0.0; n],
                c: vec![0.0; m],
                out: EvalOutput::new(dims),
                theta: 0.0,
            },
            log: Vec::new(),
            fresh: true,
        }
    }

    /// False when the Jacobian has no usable block-triangular form.
    pub fn usable(&self) -> bool {
        self.factor.is_some()
    }

    /// True when this workspace was built for `dims` (known by its
    /// structure identifier `id` when both have one) with the same fixed
    /// variables.
    pub fn fits(&self, dims: &NlpDims, id: Option<u64>, bounds: &NlpBounds) -> bool {
        let same = match (id, self.structure_id) {
            (Some(a), Some(b)) if a == b => true,
            _ => &self.dims == dims,
        };
        same && self
            .fixed
            .iter()
            .zip(bounds.x_lower.iter().zip(&bounds.x_upper))
            .all(|(&f, (l, u))| f == (l == u))
    }

    /// The linear-algebra counters of the last run.
    pub fn stats(&self) -> super::LinearAlgebraStats {
        let f = self.factor.as_ref();
        super::LinearAlgebraStats {
            dim: f.map_or(0, BlockTriangular::dim),
            factor_nnz: f.map_or(0, BlockTriangular::factor_nnz),
            factorizations: f.map_or(0, |f| f.factorizations),
            solves: f.map_or(0, |f| f.solves),
            analyses: usize::from(self.fresh),
            square_newton: true,
        }
    }
}

/// An iterate kept while the watchdog takes full steps from it.
struct Checkpoint {
    x: Vec<f64>,
    c: Vec<f64>,
    out: EvalOutput,
    /// `θ = ‖c‖₁` there.
    theta: f64,
}

/// The watchdog (Chamberlain et al.'s, as in Ipopt): when the full Newton
/// step fails the sufficient-decrease test, take it anyway and up to
/// [`WATCHDOG_STEPS`] full steps after it; if none of them decreases `θ`
/// sufficiently below the checkpoint's, return to the checkpoint and
/// backtrack from there. From a poor start (an IVP's constant guess) the
/// full steps converge where short steps crawl.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Watchdog {
    /// Not running; may start.
    Ready,
    /// Running with this many full steps left.
    Active(usize),
    /// Failed once in this solve; plain backtracking from now on.
    Spent,
}

/// How the square path ended.
pub(crate) enum SquareOutcome {
    /// A final answer (solved, or an iteration or time limit).
    Done(Box<Solution>),
    /// The path gave up after `iterations`; run the full method.
    Fallback {
        /// Newton iterations spent.
        iterations: usize,
        /// Why (for the debug log).
        reason: &'static str,
    },
}

/// What one run needs besides the workspace.
pub(crate) struct SquareRun<'a> {
    pub settings: &'a IpmSettings,
    pub bounds: &'a NlpBounds,
    pub start: &'a Iterate,
    pub t0: Instant,
}

/// Measures of the current iterate.
#[derive(Debug, Clone, Copy)]
struct Measures {
    /// Scaled `‖c‖∞`.
    primal: f64,
    /// Scaled `‖∇f + Jᵀ y‖∞` over the free variables.
    dual: f64,
    /// Unscaled constraint violation.
    violation: f64,
    overall: f64,
}

/// Runs Newton's method on the square problem `nlp`.
pub(crate) fn solve(
    ws: &mut SquareWorkspace,
    nlp: &mut dyn Nlp,
    run: &SquareRun<'_>,
) -> SquareOutcome {
    let Some(mut factor) = ws.factor.take() else {
        return SquareOutcome::Fallback {
            iterations: 0,
            reason: "no block-triangular form",
        };
    };
    factor.factorizations = 0;
    factor.solves = 0;
    // The scaled problem borrows the workspace's structure for the run
    // (a copy would move every Jacobian and Hessian index once per solve).
    let mut scaled = ScaledNlp::new(nlp, std::mem::take(&mut ws.dims), run.bounds.clone());
    let outcome = newton(ws, &mut factor, &mut scaled, run);
    ws.dims = scaled.into_dims();
    ws.factor = Some(factor);
    outcome
}

fn newton(
    ws: &mut SquareWorkspace,
    factor: &mut BlockTriangular,
    scaled: &mut ScaledNlp<'_>,
    run: &SquareRun<'_>,
) -> SquareOutcome {
    let s = run.settings;
    let deadline = s.max_wall_time.map(|d| run.t0 + d);
    ws.log.clear();
    let mut eval_time = Duration::ZERO;
    let mut linear_time = Duration::ZERO;
    for (i, xi) in ws.x.iter_mut().enumerate() {
        *xi = if ws.fixed[i] {
            run.bounds.x_lower[i]
        } else {
            run.start.x[i]
        };
    }
    let first = EvalRequest::first_order();
    let values = EvalRequest::values();
    let mut full_steps = false;
    let t = Instant::now();
    let evaluated = match s.nlp_scaling_max_gradient {
        Some(max_gradient) => scaled
            .set_gradient_scaling(&ws.x, max_gradient, &mut ws.cur)
            .map(|()| scaled.scale_output(&first, &mut ws.cur)),
        None => scaled.eval(&ws.x, &first, &mut ws.cur),
    };
    eval_time += t.elapsed();
    if evaluated.is_err() {
        return SquareOutcome::Fallback {
            iterations: 0,
            reason: "evaluation error at the start",
        };
    }
    let target = scaled.bounds().g_lower.clone();
    residual(&ws.cur.constraints, &target, &mut ws.c);
    let mut iter = 0;
    let mut record = IterationRecord::default();
    let mut watchdog = Watchdog::Ready;
    let mut restored = false;
    let constant_objective = scaled.objective_is_constant();
    // Scaled `‖c‖∞` of the previous iterate (the convergence prediction).
    let mut previous_primal = f64::INFINITY;
    // The current iterate came from a values-only evaluation: its
    // derivatives are evaluated only if it has not converged.
    let mut derivatives_pending = false;
    loop {
        if derivatives_pending {
            derivatives_pending = false;
            let measures = multipliers_and_measures(ws, factor, scaled);
            if !converged(&measures, s, scaled.objective_scale)
                && eval_timed(scaled, &ws.x, &first, &mut ws.cur, &mut eval_time).is_err()
            {
                return SquareOutcome::Fallback {
                    iterations: iter,
                    reason: "evaluation error",
                };
            }
        }
        // With a constant objective `y = 0` needs no factor, and the
        // converged iterate none at all.
        let t = Instant::now();
        let mut factored = false;
        if ws.cur.gradient.iter().any(|&g| g != 0.0) {
            if !factor.factor(&ws.cur.jacobian) {
                return SquareOutcome::Fallback {
                    iterations: iter,
                    reason: "singular Jacobian block",
                };
            }
            factored = true;
        }
        let measures = multipliers_and_measures(ws, factor, scaled);
        linear_time += t.elapsed();
        record.iter = iter;
        record.objective = ws.cur.objective / scaled.objective_scale;
        record.inf_pr = measures.primal;
        record.inf_du = measures.dual;
        ws.log.push(record);
        let status = if converged(&measures, s, scaled.objective_scale) {
            Some(SolveStatus::Solved)
        } else if iter >= s.max_iter {
            Some(SolveStatus::MaxIterations)
        } else if deadline.is_some_and(|d| Instant::now() >= d) {
            Some(SolveStatus::TimeLimit)
        } else {
            None
        };
        if let Some(status) = status {
            let timings = Timings {
                total: run.t0.elapsed(),
                evaluation: eval_time,
                linear_solve: linear_time,
            };
            return SquareOutcome::Done(Box::new(solution(
                ws, scaled, status, iter, measures, timings,
            )));
        }
        if iter >= MAX_ITERATIONS {
            return SquareOutcome::Fallback {
                iterations: iter,
                reason: "no convergence",
            };
        }
        // Newton step J dx = −c.
        let t = Instant::now();
        if !factored && !factor.factor(&ws.cur.jacobian) {
            return SquareOutcome::Fallback {
                iterations: iter,
                reason: "singular Jacobian block",
            };
        }
        factor.solve(&ws.c, &mut ws.dx);
        ws.dx.iter_mut().for_each(|d| *d = -*d);
        linear_time += t.elapsed();
        let theta: f64 = ws.c.iter().map(|v| v.abs()).sum();
        let mut alpha = 1.0;
        let mut trials = 0;
        // After a full step was accepted, the next one likely is too: its
        // trial evaluation then brings the derivatives for the next iterate.
        let mut with_derivatives = full_steps || matches!(watchdog, Watchdog::Active(_));
        // With a constant objective the converged iterate needs only its
        // values: when Newton's quadratic rate (`‖c⁺‖ ≈ ‖c‖³ / ‖c⁻‖²` from
        // the last two iterates) predicts `‖c⁺‖ ≤ 10 tol`, the full step's
        // trial evaluates values only, and the derivatives follow only if
        // the iterate has not converged. Optimistic by 10 because a wrong
        // guess costs one value evaluation and a right one saves the
        // derivatives (about twice that); the model is rough after a
        // corrected step (the warm swing: 6e-8 predicted, 9e-10 reached).
        let lazy = constant_objective
            && with_derivatives
            && measures.primal < previous_primal
            && measures.primal.powi(3) <= 10.0 * s.tol * previous_primal.powi(2);
        if lazy {
            with_derivatives = false;
        }
        previous_primal = measures.primal;
        loop {
            trials += 1;
            let request = if with_derivatives { first } else { values };
            let theta_trial = try_step(ws, scaled, (&target, &request), alpha, &mut eval_time);
            if let Watchdog::Active(left) = watchdog {
                if theta_trial <= (1.0 - ARMIJO) * ws.checkpoint.theta {
                    watchdog = Watchdog::Ready;
                } else if left == 0 || !theta_trial.is_finite() {
                    // Back to the checkpoint; the next iteration backtracks.
                    restore_checkpoint(ws);
                    watchdog = Watchdog::Spent;
                    restored = true;
                } else {
                    watchdog = Watchdog::Active(left - 1);
                }
                break;
            }
            if theta_trial <= (1.0 - ARMIJO * alpha) * theta {
                break;
            }
            let try_soc = trials == 1 && theta_trial >= theta && s.max_soc > 0;
            if try_soc {
                let t = Instant::now();
                let corrected = second_order_correction(
                    ws,
                    factor,
                    scaled,
                    (&target, theta, theta_trial),
                    s.max_soc,
                    &mut eval_time,
                );
                linear_time += t.elapsed();
                if let Some(derivatives) = corrected {
                    with_derivatives = derivatives;
                    break;
                }
            }
            if trials == 1 && watchdog == Watchdog::Ready && theta_trial.is_finite() {
                // The corrections moved the trial point: retake the full step.
                with_derivatives = try_soc;
                let full = if try_soc {
                    let request = (&target[..], &first);
                    try_step(ws, scaled, request, 1.0, &mut eval_time)
                } else {
                    theta_trial
                };
                if full.is_finite() {
                    save_checkpoint(ws, theta);
                    watchdog = Watchdog::Active(WATCHDOG_STEPS - 1);
                    break;
                }
            }
            with_derivatives = false;
            alpha *= 0.5;
            if alpha < ALPHA_MIN {
                return SquareOutcome::Fallback {
                    iterations: iter,
                    reason: "line search failed",
                };
            }
        }
        record.alpha_pr = alpha;
        record.alpha_du = 1.0;
        record.ls = trials;
        record.step_norm = ws.dx.iter().fold(0.0f64, |a, &d| max_abs(a, d));
        full_steps = trials == 1 && alpha == 1.0;
        iter += 1;
        if restored {
            restored = false;
            full_steps = false;
            continue;
        }
        std::mem::swap(&mut ws.x, &mut ws.x_trial);
        std::mem::swap(&mut ws.c, &mut ws.c_trial);
        if with_derivatives {
            std::mem::swap(&mut ws.cur, &mut ws.trial);
        } else if lazy && trials == 1 && alpha == 1.0 && watchdog == Watchdog::Ready {
            // The trial's values; a constant objective's gradient is zero
            // in every buffer, and the Jacobian waits for the test above.
            std::mem::swap(&mut ws.cur, &mut ws.trial);
            derivatives_pending = true;
        } else if eval_timed(scaled, &ws.x, &first, &mut ws.cur, &mut eval_time).is_err() {
            return SquareOutcome::Fallback {
                iterations: iter,
                reason: "evaluation error",
            };
        }
    }
}

/// The termination test (scaled KKT error, dual infeasibility and unscaled
/// violation).
fn converged(measures: &Measures, s: &IpmSettings, objective_scale: f64) -> bool {
    measures.overall <= s.tol
        && measures.dual / objective_scale <= s.dual_inf_tol
        && measures.violation <= s.constr_viol_tol
}

/// Keeps the current iterate (with `θ`) as the watchdog's checkpoint.
fn save_checkpoint(ws: &mut SquareWorkspace, theta: f64) {
    let cp = &mut ws.checkpoint;
    cp.x.copy_from_slice(&ws.x);
    cp.c.copy_from_slice(&ws.c);
    cp.out.objective = ws.cur.objective;
    cp.out.gradient.copy_from_slice(&ws.cur.gradient);
    cp.out.constraints.copy_from_slice(&ws.cur.constraints);
    cp.out.jacobian.copy_from_slice(&ws.cur.jacobian);
    cp.theta = theta;
}

/// Makes the checkpoint the current iterate again.
fn restore_checkpoint(ws: &mut SquareWorkspace) {
    let cp = &mut ws.checkpoint;
    std::mem::swap(&mut ws.x, &mut cp.x);
    std::mem::swap(&mut ws.c, &mut cp.c);
    std::mem::swap(&mut ws.cur, &mut cp.out);
}

/// Evaluates `request` at `x + α dx` into `x_trial`, `trial`, `c_trial`;
/// returns its `θ` (infinite when the evaluation fails).
fn try_step(
    ws: &mut SquareWorkspace,
    scaled: &mut ScaledNlp<'_>,
    (target, request): (&[f64], &EvalRequest<'_>),
    alpha: f64,
    eval_time: &mut Duration,
) -> f64 {
    ws.x_trial.copy_from_slice(&ws.x);
    for (&i, d) in ws.free_cols.iter().zip(&ws.dx) {
        ws.x_trial[i] += alpha * d;
    }
    let evaluated = eval_timed(scaled, &ws.x_trial, request, &mut ws.trial, eval_time);
    if evaluated.is_err() {
        return f64::INFINITY;
    }
    residual(&ws.trial.constraints, target, &mut ws.c_trial);
    ws.c_trial.iter().map(|v| v.abs()).sum()
}

/// Second-order corrections of a rejected full step, as the
/// interior-point method's (`J d = −c_soc`, `c_soc ← c_soc + c(x + d)`),
/// with the same factor. On success `dx` holds the corrected step and
/// `x_trial`, `c_trial` its point, and the result says whether `trial` holds
/// the derivatives there too: the first correction, which is usually
/// accepted, evaluates them with the values (a warm start's first step
/// then needs no separate evaluation of the corrected point).
fn second_order_correction(
    ws: &mut SquareWorkspace,
    factor: &mut BlockTriangular,
    scaled: &mut ScaledNlp<'_>,
    (target, theta, theta_trial): (&[f64], f64, f64),
    max_soc: usize,
    eval_time: &mut Duration,
) -> Option<bool> {
    ws.dx_full.copy_from_slice(&ws.dx);
    for ((soc, c), ct) in ws.c_soc.iter_mut().zip(&ws.c).zip(&ws.c_trial) {
        *soc = c + ct;
    }
    let mut theta_old = theta_trial;
    for k in 0..max_soc {
        factor.solve(&ws.c_soc, &mut ws.dx);
        ws.dx.iter_mut().for_each(|d| *d = -*d);
        let with_derivatives = k == 0;
        let request = if with_derivatives {
            EvalRequest::first_order()
        } else {
            EvalRequest::values()
        };
        let theta_soc = try_step(ws, scaled, (target, &request), 1.0, eval_time);
        if theta_soc <= (1.0 - ARMIJO) * theta {
            return Some(with_derivatives);
        }
        if theta_soc > KAPPA_SOC * theta_old {
            break;
        }
        theta_old = theta_soc;
        for (soc, ct) in ws.c_soc.iter_mut().zip(&ws.c_trial) {
            *soc += ct;
        }
    }
    ws.dx.copy_from_slice(&ws.dx_full);
    None
}

/// `c = g − target`.
fn residual(g: &[f64], target: &[f64], c: &mut [f64]) {
    for ((ci, gi), ti) in c.iter_mut().zip(g).zip(target) {
        *ci = gi - ti;
    }
}

/// Solves `Jᵀ y = −∇f` with the current factor (not used when `∇f = 0`)
/// and measures the iterate.
fn multipliers_and_measures(
    ws: &mut SquareWorkspace,
    factor: &mut BlockTriangular,
    scaled: &ScaledNlp<'_>,
) -> Measures {
    let gradient = &ws.cur.gradient;
    let constant_objective = gradient.iter().all(|&g| g == 0.0);
    if constant_objective {
        ws.y.iter_mut().for_each(|v| *v = 0.0);
    } else {
        for (q, &i) in ws.q.iter_mut().zip(&ws.free_cols) {
            *q = -gradient[i];
        }
        factor.solve_transposed(&mut ws.q, &mut ws.y);
    }
    // ∇f + Jᵀ y over all columns (fixed ones give their bound multipliers).
    ws.aty.copy_from_slice(gradient);
    if !constant_objective {
        let jac = &scaled.dims().jacobian;
        for ((&r, &c), &v) in jac.rows.iter().zip(&jac.cols).zip(&ws.cur.jacobian) {
            ws.aty[c] += v * ws.y[r];
        }
    }
    let dual = ws
        .free_cols
        .iter()
        .fold(0.0f64, |a, &i| max_abs(a, ws.aty[i]));
    let primal = ws.c.iter().fold(0.0f64, |a, &v| max_abs(a, v));
    let violation =
        ws.c.iter()
            .zip(&scaled.constraint_scale)
            .fold(0.0f64, |a, (c, s)| max_abs(a, c / s));
    let count = (ws.y.len() + 2 * scaled.dims().n).max(1) as f64;
    let y_sum: f64 = ws.y.iter().map(|v| v.abs()).sum();
    let s_d = (y_sum / count).max(S_MAX) / S_MAX;
    Measures {
        primal,
        dual,
        violation,
        overall: (dual / s_d).max(primal),
    }
}

/// Unscales the final iterate.
fn solution(
    ws: &SquareWorkspace,
    scaled: &ScaledNlp<'_>,
    status: SolveStatus,
    iterations: usize,
    measures: Measures,
    timings: Timings,
) -> Solution {
    let sf = scaled.objective_scale;
    let scales = &scaled.constraint_scale;
    let n = ws.x.len();
    let mut z_lower = vec![0.0; n];
    let mut z_upper = vec![0.0; n];
    for i in 0..n {
        if ws.fixed[i] {
            let g = ws.aty[i] / sf;
            z_lower[i] = g.max(0.0);
            z_upper[i] = (-g).max(0.0);
        }
    }
    Solution {
        status,
        x: ws.x.clone(),
        lambda: ws.y.iter().zip(scales).map(|(y, s)| y * s / sf).collect(),
        z_lower,
        z_upper,
        constraints: ws
            .cur
            .constraints
            .iter()
            .zip(scales)
            .map(|(g, s)| g / s)
            .collect(),
        objective: ws.cur.objective / sf,
        iterations,
        kkt: KktErrors {
            primal_infeasibility: measures.violation,
            dual_infeasibility: measures.dual / sf,
            complementarity: 0.0,
            overall: measures.overall,
        },
        timings,
        error: None,
    }
}
