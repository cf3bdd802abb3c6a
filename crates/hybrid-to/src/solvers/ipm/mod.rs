//! Primal-dual interior-point method with a filter line search, after
//! Wächter & Biegler (2006), "On the implementation of an interior-point
//! filter line-search algorithm for large-scale nonlinear programming"
//! (Ipopt's algorithm, implemented from the paper).
//!
//! # Problem and reformulation
//! The solver takes any [`Nlp`] (`min f(x)` s.t. `g_l ≤ g(x) ≤ g_u`,
//! `x_l ≤ x ≤ x_u`) and, as Ipopt, gives each inequality row a slack `s`
//! with `g_l ≤ s ≤ g_u`, so that it solves
//!
//! ```text
//! min f(x)  s.t.  c(w) = 0,  w_l ≤ w ≤ w_u,     w = (x, s)
//! ```
//!
//! through the barrier problems `min φ_μ(w) = f − μ Σ ln(w − w_l) − μ Σ ln(w_u − w)`.
//! Variables with `x_l = x_u` are held fixed (Ipopt's `make_parameter`).
//!
//! # Features
//! - primal-dual Newton steps from the sparse KKT system (inertia
//!   corrected by `δ_w`, `δ_c` exactly as Ipopt's perturbation handler, on
//!   [`crate::linalg::SimplicialLdlt`]; the matrix keeps the problem's
//!   sparsity), iterative refinement;
//! - monotone (Fiacco-McCormick) and adaptive (Mehrotra probing with the
//!   KKT-error globalisation) barrier updates ([`BarrierStrategy`]);
//! - fraction-to-the-boundary rule, filter line search with the switching
//!   condition, Armijo test and second-order corrections;
//! - bound multipliers with the `κ_Σ` safeguard, Ipopt's start (bound push,
//!   least-squares multipliers), bound relaxation, gradient-based scaling;
//! - feasibility restoration: the ℓ₁ restoration NLP solved by the same
//!   IPM; converging there means [`SolveStatus::LocallyInfeasible`];
//! - termination on the scaled KKT error and the unscaled constraint
//!   violation, dual infeasibility and complementarity; acceptable-level
//!   termination; iteration and wall-time limits;
//! - warm start from a primal-dual point ([`IpmSolver::solve_from`]);
//! - square problems (only equality constraints, as many as the free
//!   variables, which are unbounded: transcribed initial value problems)
//!   take a Newton path on the constraints with a block-triangular
//!   factorisation of the Jacobian and the same scaling, second-order
//!   corrections and termination test; when it cannot finish, the full
//!   method runs from the original start ([`IpmSettings::square_newton`]);
//! - the workspace (KKT pattern, symbolic factorisation, all vectors) is
//!   built once and reused while the problem's structure is unchanged;
//! - a per-iteration table through `tracing` (target `hybrid_to::ipm`) and
//!   as data ([`IpmSolver::iteration_log`]).
//!
//! # Limitations
//! - no watchdog in the filter line search (the square-system path has
//!   one), no quasi-Newton Hessian, no second restoration level: a
//!   failure inside the restoration phase ends the solve;
//! - an evaluation error at a trial point is not retried with a shorter
//!   step once the line search gives up; the solve ends with
//!   [`SolveStatus::InvalidProblem`] and the error;
//! - the factorisation uses 1×1 pivots only (see [`crate::linalg`]).

// Index loops over several parallel arrays are the clearest form of
// the numerical kernels here.
#![allow(clippy::needless_range_loop)]

mod algorithm;
mod block_triangular;
mod filter;
mod kkt;
mod layout;
mod log;
mod problem;
mod restoration;
mod settings;
mod square;
mod steps;
mod workspace;

#[cfg(test)]
mod warm_memory_tests;

pub use log::IterationRecord;
pub use settings::{BarrierStrategy, IpmSettings, KktFactorisation, SettingsError};

use crate::nlp::{Iterate, Nlp, NlpBounds, NlpDims};
use crate::solution::{KktErrors, Solution, SolveStatus, Timings};
use algorithm::{run, unscaled_measures, CoreConfig};
use problem::{IpmProblem, ScaledNlp};
use std::time::Instant;
use workspace::Workspace;

/// Linear-algebra work of the last solve (the restoration phase's own
/// systems are not counted).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct LinearAlgebraStats {
    /// Dimension of the KKT matrix (`n + slacks + m`).
    pub dim: usize,
    /// Stored entries of the factor `L` below the diagonal.
    pub factor_nnz: usize,
    /// Numeric factorisations (inertia-correction retries included).
    pub factorizations: usize,
    /// Triangular solves (iterative-refinement steps included).
    pub solves: usize,
    /// Symbolic analyses (orderings) done during the solve.
    pub analyses: usize,
    /// The solve took the square-system Newton path (see
    /// [`IpmSettings::square_newton`]); `dim` and `factor_nnz` then describe
    /// the block-triangular Jacobian.
    #[serde(default)]
    pub square_newton: bool,
}

/// The interior-point solver; keeps its workspace between solves.
pub struct IpmSolver {
    settings: IpmSettings,
    workspace: Option<Workspace>,
    /// The square-system path's analysis and buffers.
    square: Option<square::SquareWorkspace>,
    /// The last solve ended on the square-system path.
    square_used: bool,
    log: Vec<IterationRecord>,
    /// The structure of the last problem that named it
    /// ([`Nlp::structure_id`]), kept so that its next solve skips `dims()`.
    structure: Option<(u64, NlpDims)>,
    /// The start on the scaled problem's scale, kept to reuse its buffers.
    scaled_start: Iterate,
}

impl std::fmt::Debug for IpmSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IpmSolver")
            .field("settings", &self.settings)
            .field("has_workspace", &self.workspace.is_some())
            .finish()
    }
}

impl IpmSolver {
    /// A solver with validated settings.
    ///
    /// # Errors
    /// The first invalid setting.
    pub fn new(settings: IpmSettings) -> Result<Self, SettingsError> {
        settings.validate()?;
        Ok(Self {
            settings,
            workspace: None,
            square: None,
            square_used: false,
            log: Vec::new(),
            structure: None,
            scaled_start: Iterate::default(),
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &IpmSettings {
        &self.settings
    }

    /// Replaces the settings (the workspace is kept).
    ///
    /// # Errors
    /// The first invalid setting; the old settings stay in place.
    pub fn set_settings(&mut self, settings: IpmSettings) -> Result<(), SettingsError> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// The iteration table of the last solve (restoration rows included).
    pub fn iteration_log(&self) -> &[IterationRecord] {
        &self.log
    }

    /// Linear-algebra counters of the last solve (`None` before the first
    /// solve or when the problem was rejected before its KKT analysis).
    pub fn linear_algebra_stats(&self) -> Option<LinearAlgebraStats> {
        if self.square_used {
            if let Some(sq) = &self.square {
                return Some(sq.stats());
            }
        }
        self.workspace.as_ref().map(|ws| LinearAlgebraStats {
            dim: ws.kkt.dim(),
            factor_nnz: ws.kkt.factor_nnz(),
            factorizations: ws.kkt.stats.factorizations,
            solves: ws.kkt.stats.solves,
            analyses: ws.kkt.stats.analyses,
            square_newton: false,
        })
    }

    /// Solves from the problem's [`Nlp::initial_point`] (a cold start:
    /// multipliers in it are ignored, as Ipopt does without warm start).
    pub fn solve(&mut self, nlp: &mut dyn Nlp) -> Solution {
        let mut start = Iterate::default();
        nlp.initial_point(&mut start);
        self.solve_impl(nlp, &start, false)
    }

    /// Warm start from a primal-dual point (e.g. the previous
    /// [`Solution`] as an [`Iterate`]): the smaller warm-start bound push,
    /// the given multipliers (least-squares `λ` if absent) and
    /// `warm_start_mu_init`.
    pub fn solve_from(&mut self, nlp: &mut dyn Nlp, start: &Iterate) -> Solution {
        self.solve_impl(nlp, start, true)
    }

    fn solve_impl(&mut self, nlp: &mut dyn Nlp, start: &Iterate, warm: bool) -> Solution {
        let t0 = Instant::now();
        // A problem that names its structure gets it from the cache: no
        // `dims()` copy and no pattern comparison per solve.
        let id = nlp.structure_id();
        let mut dims = match self.structure.take() {
            Some((cached, dims)) if id == Some(cached) => dims,
            _ => nlp.dims(),
        };
        let solution = self.solve_with(nlp, &mut dims, id, start, warm, t0);
        self.structure = id.map(|id| (id, dims));
        solution
    }

    /// Solves with the structure `dims`, which the scaled problem borrows
    /// during the run and gives back.
    fn solve_with(
        &mut self,
        nlp: &mut dyn Nlp,
        dims: &mut NlpDims,
        id: Option<u64>,
        start: &Iterate,
        warm: bool,
        t0: Instant,
    ) -> Solution {
        let settings = self.settings.clone();
        let mut bounds = NlpBounds::default();
        nlp.bounds(&mut bounds);
        self.log.clear();
        // The sparsity of a problem the workspace was built for has been
        // checked already (the duplicate-entry test is the costly part).
        let pattern_checked = self
            .workspace
            .as_ref()
            .is_some_and(|ws| ws.same_structure(dims, id))
            || self
                .square
                .as_ref()
                .is_some_and(|sq| sq.usable() && sq.fits(dims, id, &bounds));
        self.square_used = false;
        if let Err(reason) = validate_problem(dims, &bounds, start, pattern_checked) {
            tracing::warn!(target: "hybrid_to::ipm", "invalid problem: {reason}");
            return invalid_solution(dims, start, t0, None);
        }
        let mut square_iterations = 0;
        if settings.square_newton && square::is_square(dims, &bounds) {
            match self.square_path(nlp, dims, id, &bounds, start, t0) {
                Ok(solution) => return solution,
                Err(iterations) => square_iterations = iterations,
            }
        }
        let relax = settings.bound_relax_factor;
        let reused = self.workspace.take().and_then(|mut ws| {
            let layout = ws.fitting_layout(dims, id, &bounds, relax)?;
            ws.layout = layout;
            // Same structure: this problem's identifier names it now.
            ws.structure_id = id;
            Some(ws)
        });
        let mut ws = match reused {
            Some(ws) => ws,
            None => match Workspace::new(dims, id, &bounds, relax) {
                Ok(ws) => ws,
                Err(e) => {
                    tracing::warn!(target: "hybrid_to::ipm", "KKT analysis failed: {e}");
                    return invalid_solution(dims, start, t0, None);
                }
            },
        };
        ws.kkt.detect_degeneracy = settings.degenerate_hessian_start;
        ws.kkt.warm_memory = settings.warm_start_inertia_memory;
        if let Err(e) = ws.kkt.configure(
            settings.kkt_static_regularisation,
            settings.kkt_factorisation,
        ) {
            tracing::warn!(target: "hybrid_to::ipm", "KKT analysis failed: {e}");
            return invalid_solution(dims, start, t0, None);
        }
        ws.eval_time = std::time::Duration::ZERO;
        ws.linear_time = std::time::Duration::ZERO;
        ws.log.clear();
        let capacity = settings.max_iter.min(10_000) + 1;
        if ws.log.capacity() < capacity {
            ws.log.reserve(capacity - ws.log.len());
        }
        let mut scaled = ScaledNlp::new(nlp, std::mem::take(dims), bounds);
        // Scaling from the gradients at the start.
        let mut start_scaled = std::mem::take(&mut self.scaled_start);
        copy_iterate(&mut start_scaled, start);
        if let Some(max_gradient) = settings.nlp_scaling_max_gradient {
            // At the user's start, before the bound push (as Ipopt), into
            // the trial buffers (free until the first line search).
            let t = Instant::now();
            let r = scaled.set_gradient_scaling(&start.x, max_gradient, &mut ws.trial);
            ws.eval_time += t.elapsed();
            if let Err(e) = r {
                *dims = scaled.into_dims();
                self.scaled_start = start_scaled;
                self.workspace = Some(ws);
                return invalid_solution(dims, start, t0, Some(e));
            }
            ws.set_bounds(scaled.bounds(), relax);
        }
        ws.objective_scale = scaled.objective_scale;
        ws.constraint_scale
            .copy_from_slice(&scaled.constraint_scale);
        let sf = scaled.objective_scale;
        if let Some(l) = start_scaled.lambda.as_mut() {
            for (v, s) in l.iter_mut().zip(&scaled.constraint_scale) {
                *v *= sf / s;
            }
        }
        for z in [start_scaled.z_lower.as_mut(), start_scaled.z_upper.as_mut()]
            .into_iter()
            .flatten()
        {
            z.iter_mut().for_each(|v| *v *= sf);
        }
        let cfg = CoreConfig {
            settings: &settings,
            max_iter: settings.max_iter,
            deadline: settings.max_wall_time.map(|d| t0 + d),
            warm,
            mu_init: None,
            resto: None,
            iter_offset: 0,
        };
        let out = run(&mut scaled, &mut ws, &cfg, &start_scaled);
        honor_original_bounds(&mut scaled, &mut ws);
        *dims = scaled.into_dims();
        self.scaled_start = start_scaled;
        let mut solution = build_solution(&ws, &out, t0);
        solution.iterations += square_iterations;
        self.log.clear();
        self.log.extend_from_slice(&ws.log);
        if let Some(r) = &ws.resto {
            // Restoration rows are kept in their own log; merge by iteration.
            self.log.extend(r.log.iter().copied());
            self.log.sort_by_key(|r| r.iter);
        }
        self.workspace = Some(ws);
        solution
    }
}

impl IpmSolver {
    /// Tries the square-system Newton path ([`square`]); `Err` carries the
    /// iterations spent when the full method has to take over.
    fn square_path(
        &mut self,
        nlp: &mut dyn Nlp,
        dims: &NlpDims,
        id: Option<u64>,
        bounds: &NlpBounds,
        start: &Iterate,
        t0: Instant,
    ) -> Result<Solution, usize> {
        let sq = match &mut self.square {
            Some(sq) if sq.fits(dims, id, bounds) => {
                sq.fresh = false;
                // Same structure: this problem's identifier names it now.
                sq.structure_id = id;
                sq
            }
            slot => slot.insert(square::SquareWorkspace::new(dims, id, bounds)),
        };
        let run = square::SquareRun {
            settings: &self.settings,
            bounds,
            start,
            t0,
        };
        match square::solve(sq, nlp, &run) {
            square::SquareOutcome::Done(solution) => {
                self.log.clear();
                self.log.extend_from_slice(&sq.log);
                self.square_used = true;
                Ok(*solution)
            }
            square::SquareOutcome::Fallback { iterations, reason } => {
                tracing::debug!(
                    target: "hybrid_to::ipm",
                    "square Newton path handed over after {iterations} iterations: {reason}"
                );
                Err(iterations)
            }
        }
    }
}

/// Copies `from` into `to`, reusing `to`'s buffers.
fn copy_iterate(to: &mut Iterate, from: &Iterate) {
    to.x.clone_from(&from.x);
    to.lambda.clone_from(&from.lambda);
    to.z_lower.clone_from(&from.z_lower);
    to.z_upper.clone_from(&from.z_upper);
}

/// Ipopt's `honor_original_bounds`: moves `x` from the relaxed into the
/// original bounds and re-evaluates `f` and `g` there.
fn honor_original_bounds(problem: &mut ScaledNlp<'_>, ws: &mut Workspace) {
    let n = ws.layout.n;
    let mut moved = false;
    for i in 0..n {
        let (lo, hi) = (ws.layout.lower_exact[i], ws.layout.upper_exact[i]);
        let x = ws.w[i];
        if x < lo || x > hi {
            ws.w[i] = x.clamp(lo, hi);
            moved = true;
        }
    }
    if moved {
        ws.trial.objective = ws.cur.objective;
        ws.trial.constraints.copy_from_slice(&ws.cur.constraints);
        if problem
            .eval(
                &ws.w[..n],
                &crate::nlp::EvalRequest::values(),
                &mut ws.trial,
            )
            .is_ok()
        {
            ws.cur.objective = ws.trial.objective;
            ws.cur.constraints.copy_from_slice(&ws.trial.constraints);
        }
    }
}

/// Sizes, index ranges, bound consistency and the start.
fn validate_problem(
    dims: &NlpDims,
    bounds: &NlpBounds,
    start: &Iterate,
    pattern_checked: bool,
) -> Result<(), String> {
    let (n, m) = (dims.n, dims.m);
    if n == 0 {
        return Err("the problem has no variables".into());
    }
    if bounds.x_lower.len() != n || bounds.x_upper.len() != n {
        return Err("variable bounds have the wrong length".into());
    }
    if bounds.g_lower.len() != m || bounds.g_upper.len() != m {
        return Err("constraint bounds have the wrong length".into());
    }
    for (k, (l, u)) in bounds.x_lower.iter().zip(&bounds.x_upper).enumerate() {
        if l.is_nan() || u.is_nan() || l > u || *l == f64::INFINITY || *u == f64::NEG_INFINITY {
            return Err(format!("variable {k} has bounds [{l}, {u}]"));
        }
    }
    for (k, (l, u)) in bounds.g_lower.iter().zip(&bounds.g_upper).enumerate() {
        if l.is_nan() || u.is_nan() || l > u || *l == f64::INFINITY || *u == f64::NEG_INFINITY {
            return Err(format!("constraint {k} has bounds [{l}, {u}]"));
        }
    }
    if !pattern_checked {
        validate_patterns(dims)?;
    }
    if start.x.len() != n || start.x.iter().any(|v| !v.is_finite()) {
        return Err("the start point has the wrong length or non-finite entries".into());
    }
    let bad_len = |v: &Option<Vec<f64>>, len: usize| {
        v.as_ref()
            .is_some_and(|v| v.len() != len || v.iter().any(|x| !x.is_finite()))
    };
    if bad_len(&start.lambda, m) || bad_len(&start.z_lower, n) || bad_len(&start.z_upper, n) {
        return Err("start multipliers have the wrong length or non-finite entries".into());
    }
    Ok(())
}

/// Index ranges and duplicate entries of the Jacobian and Hessian patterns.
fn validate_patterns(dims: &NlpDims) -> Result<(), String> {
    let (n, m) = (dims.n, dims.m);
    let j = &dims.jacobian;
    if j.rows.len() != j.cols.len()
        || j.rows.iter().any(|&r| r >= m)
        || j.cols.iter().any(|&c| c >= n)
    {
        return Err("the Jacobian pattern has indices out of range".into());
    }
    let h = &dims.hessian;
    if h.rows.len() != h.cols.len()
        || h.rows.iter().any(|&r| r >= n)
        || h.cols.iter().any(|&c| c >= n)
    {
        return Err("the Hessian pattern has indices out of range".into());
    }
    let mut seen = std::collections::HashSet::new();
    if !j
        .rows
        .iter()
        .zip(&j.cols)
        .all(|(&r, &c)| seen.insert((r, c)))
    {
        return Err("the Jacobian pattern has a duplicate entry".into());
    }
    seen.clear();
    if !h
        .rows
        .iter()
        .zip(&h.cols)
        .all(|(&r, &c)| seen.insert((r.max(c), r.min(c))))
    {
        return Err("the Hessian pattern has a duplicate entry".into());
    }
    Ok(())
}

fn invalid_solution(
    dims: &NlpDims,
    start: &Iterate,
    t0: Instant,
    error: Option<crate::nlp::EvalError>,
) -> Solution {
    Solution {
        status: SolveStatus::InvalidProblem,
        x: start.x.clone(),
        lambda: vec![0.0; dims.m],
        z_lower: vec![0.0; dims.n],
        z_upper: vec![0.0; dims.n],
        constraints: vec![f64::NAN; dims.m],
        objective: f64::NAN,
        iterations: 0,
        kkt: KktErrors::default(),
        timings: Timings {
            total: t0.elapsed(),
            ..Timings::default()
        },
        error,
    }
}

/// Unscales the final iterate into a [`Solution`].
fn build_solution(ws: &Workspace, out: &algorithm::CoreOutcome, t0: Instant) -> Solution {
    let (n, m) = (ws.layout.n, ws.dims.m);
    let sf = ws.objective_scale;
    let x = ws.w[..n].to_vec();
    let lambda: Vec<f64> =
        ws.y.iter()
            .zip(&ws.constraint_scale)
            .map(|(y, s)| y * s / sf)
            .collect();
    let mut z_lower: Vec<f64> = ws.zl[..n].iter().map(|z| z / sf).collect();
    let mut z_upper: Vec<f64> = ws.zu[..n].iter().map(|z| z / sf).collect();
    // Fixed variables: the multiplier is the Lagrangian gradient.
    let aty = ws.aty_full();
    for i in 0..n {
        if ws.layout.is_fixed(i) {
            let g = (ws.cur.gradient[i] + aty.get(i).copied().unwrap_or(0.0)) / sf;
            z_lower[i] = g.max(0.0);
            z_upper[i] = (-g).max(0.0);
        }
    }
    let constraints: Vec<f64> = ws
        .cur
        .constraints
        .iter()
        .zip(&ws.constraint_scale)
        .map(|(g, s)| g / s)
        .collect();
    let (dual, viol, compl) = unscaled_measures(ws, &out.errors);
    let _ = m;
    Solution {
        status: out.status,
        x,
        lambda,
        z_lower,
        z_upper,
        constraints,
        objective: ws.cur.objective / sf,
        iterations: out.iterations,
        kkt: KktErrors {
            primal_infeasibility: viol,
            dual_infeasibility: dual,
            complementarity: compl,
            overall: out.errors.overall,
        },
        timings: Timings {
            total: t0.elapsed(),
            evaluation: ws.eval_time,
            linear_solve: ws.linear_time,
        },
        error: out.error.clone(),
    }
}
