//! The catching planner: impact-aware multi-mode trajectory optimisation of
//! the pads' motion, contact forces and stiffness (paper Sec. V, issue #9 §2).
//!
//! # The problem
//! Approach knots `n = 0..=nf` span `[t0, t_c]` with a fixed step
//! `(t_c − t0)/nf` (`t_c` = the input's contact time: the predicted knot
//! nearest the workspace centre, where the contacts were selected). Before
//! contact the object's motion does not depend on the arms, so it is taken
//! from [`estimation::Predictor`] under the input's environment (free
//! flight, tether, conveyor) — exactly the predictor's model, and no object
//! variables before contact. Contact knots `j = 0..=nc` (aware: `ns` soft,
//! then stiff; agnostic: one phase) carry the object state
//! `s = (p, Θ, v, ω)` (`R = R_c R(Θ)`, `Θ` ZYX Euler angles relative to
//! the predicted attitude at contact, `ω` body), with `s_0` the prediction
//! at `t_c` and `v_nc` = the final velocity substituted (zero; the belt's on
//! the conveyor) (`ω_nc` penalised, see
//! [`PlannerConfig::w_final_spin`]). Per arm `k`, the pad centre is
//! `x_k` (variables on the approach, the object's material point
//! `p + R(r_k − ρ ν_k)` in contact) and the contact force is
//! `F_k = R (F_N ν_k + f₁ t₁ + f₂ t₂)` (body basis of the contact face).
//! ```text
//! min  Σ_approach dT_f/2 w_v(‖ẋ_n‖²+‖ẋ_n+1‖²) + Σ_contact dT_j/2 (ℓ_j + ℓ_j+1)
//!      + w_a Σ ‖Δẋ‖²/dT  [+ Σ_mode w_K,mode (M_d α²)² T_mode
//!      + Σ_k w_n (n·(ẋ⁻_k − ċ_k))² + w_t ‖(ẋ⁻_k − ċ_k)_t‖²]     ℓ = Σ_k w_v‖ẋ_k‖² + w_F‖F_k‖²
//! s.t. trapezoidal pad approach ending at the contact point (velocity jump
//!      ẋ⁻ → ċ at t_c), pads outside the predicted contact faces and the
//!      predicted box (rounded, at the knots) and inside the workspace
//!      spheres, |ẋ| ≤ v_max; trapezoidal object dynamics
//!      in contact with gravity, the pads' forces and the environment
//!      (tether tension T ≥ 0 with the length held, or drag); F_N ≥ 0,
//!      |f₁|, |f₂| ≤ μ/√2 F_N (the pyramid inside the cone: linear, no
//!      degenerate apex); dT ∈ [dT_l, dT_u] constant per phase;
//!      [aware: exact cd-DS steps of F_N from (0, 0) at first contact with
//!      α_{k,mode}, targets F̄ met within ±5 % at each mode's end,
//!      α ∈ [α_l, α_u] (K = M_d α² ≤ 5000 N/m), α_soft ≤ α_stiff]
//! ```
//! The impact term prices the normal approach speed `v_n` by the impact
//! crate's pad impact: `impact_mass` on `pad_stiffness` (restitution
//! `impact_restitution`) peaks at `c v_n` (≈ 0.9 kN per m/s with the
//! defaults, far above the ~100 N the catch needs), charged as that force
//! held for `impact_weight_time` in the `w_F` integral.
//!
//! # Features
//! - [`Planner::plan`]: cold the first time, then warm-started from the
//!   previous solution shifted to the new `t0` (the contact part is anchored
//!   at `t_c` and kept; approach knots re-sampled); the model is compiled once
//!   per structure (variant, environment kind, body) and every input enters
//!   as fixed variables (parameters);
//! - [`PlannerVariant::Agnostic`], the paper's ablation on the same grid and
//!   object model: one contact phase, forces free in the cone from the first
//!   contact knot, no cd-DS, no impact term, constant commanded stiffness;
//! - typed [`PlannerError`]s for bad input; a solver failure is a plan with
//!   `stats.converged = false`.
//!
//! # Limitations
//! - the contact time is the input's (no timing optimisation before contact);
//! - on the conveyor the belt's support and friction are not modelled during
//!   contact: the pads carry the object as if lifted off the belt, and the
//!   catch ends moving with the belt (issue #9 judges the speed relative to
//!   it), so the real belt only helps;
//! - contact points are fixed on the body for the whole contact.

mod config;
mod formulation;
mod guess;
mod input;
mod kinematics;
mod layout;
mod output;

pub use config::{PlannerConfig, ReplanStrategy, MAX_STIFFNESS};
pub use output::PlanDetails;

use crate::plan::{Plan, PlanStats, PlanningInput};
use formulation::Structure;
use hybrid_to::model::{ModelError, Problem};
use hybrid_to::{
    EvalError, EvalOutput, EvalRequest, IpmSettings, IpmSolver, Iterate, Nlp, NlpBounds, NlpDims,
    Solution,
};
use layout::Layout;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Which formulation the planner solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlannerVariant {
    /// Soft and stiff modes, cd-DS force model, impact term (ours).
    Aware,
    /// The paper's impact-agnostic baseline.
    Agnostic,
}

impl PlannerVariant {
    /// `aware` or `agnostic`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Aware => "aware",
            Self::Agnostic => "agnostic",
        }
    }
}

/// What can go wrong planning.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlannerError {
    /// A configuration field is out of range.
    #[error("invalid planner setting `{name}`: {reason}")]
    InvalidConfig {
        /// Field name.
        name: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// A time, state or vector of the input is not finite.
    #[error("non-finite planning input: {field}")]
    NonFiniteInput {
        /// Which part.
        field: &'static str,
    },
    /// The input does not have exactly two arms or contacts.
    #[error("expected 2 {what}, got {got}")]
    WrongArmCount {
        /// `contacts` or `arms`.
        what: &'static str,
        /// How many were given.
        got: usize,
    },
    /// The body model is invalid (e.g. non-positive mass).
    #[error("invalid body: {0}")]
    InvalidBody(String),
    /// The environment model is invalid.
    #[error("invalid environment: {0}")]
    InvalidEnvironment(String),
    /// A contact is unusable.
    #[error("invalid contact of arm {arm}: {reason}")]
    InvalidContact {
        /// Arm index.
        arm: usize,
        /// Why.
        reason: &'static str,
    },
    /// Contact is closer than the configured minimum approach time.
    #[error("contact in {approach} s, less than the minimum approach {min} s")]
    ContactTooSoon {
        /// `contact_time_guess − t0` (s).
        approach: f64,
        /// Configured minimum (s).
        min: f64,
    },
    /// The predictor rejected the input.
    #[error("prediction failed: {0}")]
    Prediction(String),
    /// Building the NLP failed.
    #[error("building the NLP failed: {0}")]
    Model(String),
}

impl From<ModelError> for PlannerError {
    fn from(e: ModelError) -> Self {
        Self::Model(e.to_string())
    }
}

/// The compiled NLP with its current bounds and start.
struct PlannerNlp {
    problem: Problem,
    bounds: NlpBounds,
    start: Vec<f64>,
}

impl Nlp for PlannerNlp {
    fn dims(&self) -> NlpDims {
        self.problem.dims()
    }
    fn structure_id(&self) -> Option<u64> {
        self.problem.structure_id()
    }
    fn bounds(&self, out: &mut NlpBounds) {
        out.clone_from(&self.bounds);
    }
    fn initial_point(&self, out: &mut Iterate) {
        *out = Iterate::primal(self.start.clone());
    }
    fn eval(
        &mut self,
        x: &[f64],
        request: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        self.problem.eval(x, request, out)
    }
}

/// A compiled model for one structure.
struct Compiled {
    structure: Structure,
    layout: Layout,
    constraint_terms: Vec<(String, std::ops::Range<usize>)>,
    /// Evaluation buffers of the post-solve constraint diagnosis (reused).
    diagnostic: EvalOutput,
    nlp: PlannerNlp,
    solver: IpmSolver,
}

/// The constraint term with the largest bound violation at `x` and that
/// violation (`None` when evaluation fails).
fn worst_constraint(compiled: &mut Compiled, x: &[f64]) -> Option<(String, f64)> {
    let request = EvalRequest {
        constraints: true,
        ..EvalRequest::default()
    };
    let out = &mut compiled.diagnostic;
    compiled.nlp.problem.eval(x, &request, out).ok()?;
    let bounds = &compiled.nlp.bounds;
    let violation = |i: usize| {
        let g = out.constraints.get(i).copied().unwrap_or(0.0);
        let lo = bounds.g_lower.get(i).copied().unwrap_or(f64::NEG_INFINITY);
        let hi = bounds.g_upper.get(i).copied().unwrap_or(f64::INFINITY);
        (lo - g).max(g - hi).max(0.0)
    };
    compiled
        .constraint_terms
        .iter()
        .map(|(name, rows)| (name, rows.clone().map(violation).fold(0.0, f64::max)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(name, v)| (name.clone(), v))
}

/// A cold solve from the cold guess, with a fresh solver: state kept from an
/// earlier solve (e.g. its last regularisation) must not steer a cold start.
fn cold_solve(
    compiled: &mut Compiled,
    config: &PlannerConfig,
    prep: &input::Prepared,
    input: &PlanningInput,
    params: &[f64],
    settings: IpmSettings,
) -> Result<Solution, PlannerError> {
    fix_parameters(compiled, params);
    compiled.nlp.start = guess::cold_guess(config, &compiled.layout, prep, input, params);
    compiled.solver = IpmSolver::new(settings).map_err(|e| PlannerError::Model(e.to_string()))?;
    Ok(compiled.solver.solve(&mut compiled.nlp))
}

/// Fixes the parameter variables at `params` (their bounds).
fn fix_parameters(compiled: &mut Compiled, params: &[f64]) {
    for (i, p) in params.iter().enumerate() {
        let j = compiled.layout.params + i;
        if let (Some(lo), Some(hi)) = (
            compiled.nlp.bounds.x_lower.get_mut(j),
            compiled.nlp.bounds.x_upper.get_mut(j),
        ) {
            *lo = *p;
            *hi = *p;
        }
    }
}

/// Barrier settings of a cold solve; [`Planner::prime`] retries with the others.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ColdStart {
    /// The IPM's defaults (monotone barrier from μ₀ = 0.1).
    Default,
    /// Adaptive (Mehrotra probing) barrier.
    Adaptive,
    /// Monotone barrier from μ₀ = 1e-3.
    LowBarrier,
}

impl ColdStart {
    fn apply(self, s: &mut IpmSettings) {
        match self {
            Self::Default => {}
            Self::Adaptive => {
                s.barrier_strategy = hybrid_to::solvers::ipm::BarrierStrategy::Adaptive
            }
            Self::LowBarrier => s.mu_init = 1e-3,
        }
    }
}

/// The previous solve, for warm starts.
struct Previous {
    solution: Solution,
    t0: f64,
    dt_free: f64,
    /// Its approach knots in units of `dt_free` from `t0`.
    approach_offsets: Vec<f64>,
    /// Solved by [`Planner::prime`] for a nominal input, not for this run's data.
    stored: bool,
}

/// The catching planner (see the module docs).
pub struct Planner {
    config: PlannerConfig,
    variant: PlannerVariant,
    compiled: Option<Compiled>,
    previous: Option<Previous>,
    details: Option<PlanDetails>,
    cold_start: ColdStart,
}

impl std::fmt::Debug for Planner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Planner")
            .field("variant", &self.variant)
            .field("compiled", &self.compiled.is_some())
            .field("warm", &self.previous.is_some())
            .finish()
    }
}

impl Planner {
    /// A planner with a validated configuration.
    ///
    /// # Errors
    /// [`PlannerError::InvalidConfig`].
    pub fn new(config: PlannerConfig, variant: PlannerVariant) -> Result<Self, PlannerError> {
        config.validate()?;
        Ok(Self {
            config,
            variant,
            compiled: None,
            previous: None,
            details: None,
            cold_start: ColdStart::Default,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    /// The variant.
    pub fn variant(&self) -> PlannerVariant {
        self.variant
    }

    /// Forgets the previous solution: the next plan is cold.
    pub fn reset(&mut self) {
        self.previous = None;
    }

    /// Solves `input` (typically a nominal throw, before any data) and keeps its
    /// solution as the stored initial guess of the next plan, which then starts warm
    /// (as the paper's stored guesses): the model is compiled and the first real plan
    /// needs a few warm iterations instead of a cold solve. When the warm solve from a
    /// stored guess fails, that plan falls back to a cold solve. A different model
    /// structure (environment, sizes) discards the guess, and a priming solve that
    /// does not converge leaves none (the next plan is then cold).
    ///
    /// # Errors
    /// As [`Self::plan`].
    pub fn prime(&mut self, input: &PlanningInput) -> Result<PlanStats, PlannerError> {
        // Offline, so robustness is worth a retry: the cold IPM is sensitive to its
        // barrier schedule on some exact (noise-free) nominal inputs.
        let mut stats = None;
        for start in [
            ColdStart::Default,
            ColdStart::Adaptive,
            ColdStart::LowBarrier,
        ] {
            self.previous = None;
            self.cold_start = start;
            let result = self.plan(input);
            self.cold_start = ColdStart::Default;
            let s = result?.stats;
            stats = Some(s);
            if s.converged {
                break;
            }
        }
        if let Some(previous) = self.previous.as_mut() {
            previous.stored = true;
        }
        self.details = None;
        stats.ok_or_else(|| PlannerError::Model("no priming attempt".to_owned()))
    }

    /// Whether the next plan starts from a stored guess of [`Self::prime`].
    pub fn has_stored_guess(&self) -> bool {
        self.previous.as_ref().is_some_and(|p| p.stored)
    }

    /// Figures of the last plan (impact speeds, peaks, stiffness, sizes).
    pub fn last_details(&self) -> Option<&PlanDetails> {
        self.details.as_ref()
    }

    fn solver_settings(&self, warm: bool) -> IpmSettings {
        let mut s = IpmSettings::default();
        if !warm {
            self.cold_start.apply(&mut s);
        }
        if warm {
            s.warm_start_mu_init = self.config.warm_barrier_init;
            s.warm_start_bound_push = self.config.warm_bound_push;
            s.warm_start_bound_frac = self.config.warm_bound_push;
            s.warm_start_mult_bound_push = self.config.warm_bound_push;
            s.acceptable_tol = self.config.replan_acceptable_tol.max(self.config.tol);
            s.acceptable_constr_viol_tol = self.config.replan_constraint_tol;
            s.acceptable_iter = 1;
        }
        s.tol = self.config.tol;
        s.max_iter = self.config.max_iter;
        s.kkt_static_regularisation = self.config.kkt_static_regularisation;
        s
    }

    /// Plans (or re-plans) a catch.
    ///
    /// # Errors
    /// A [`PlannerError`] for invalid input; solver failures are reported
    /// in `stats.converged`.
    pub fn plan(&mut self, input: &PlanningInput) -> Result<Plan, PlannerError> {
        let started = Instant::now();
        let prep = input::prepare(&self.config, self.variant, input)?;
        let rebuild = self
            .compiled
            .as_ref()
            .is_none_or(|c| c.structure != prep.structure);
        if rebuild {
            let tether = matches!(
                prep.structure.environment,
                formulation::ContactEnvironment::Tether { .. }
            );
            let layout = Layout::new(&self.config, self.variant, tether);
            let params = prep.parameters(&self.config, &layout, input, false);
            let x0 = guess::cold_guess(&self.config, &layout, &prep, input, &params);
            let built = formulation::build(&self.config, &prep.structure, &layout, &x0)?;
            let problem = built.problem;
            let mut bounds = NlpBounds::default();
            problem.bounds(&mut bounds);
            let solver = IpmSolver::new(self.solver_settings(false))
                .map_err(|e| PlannerError::Model(e.to_string()))?;
            self.compiled = Some(Compiled {
                structure: prep.structure.clone(),
                layout,
                constraint_terms: built.constraint_terms,
                diagnostic: EvalOutput::new(&problem.dims()),
                nlp: PlannerNlp {
                    problem,
                    bounds,
                    start: x0,
                },
                solver,
            });
            self.previous = None;
        }
        let warm_allowed = self.config.replan == ReplanStrategy::WarmIpm;
        let warm_settings = self.solver_settings(true);
        let cold_settings = self.solver_settings(false);
        let config = &self.config;
        let Some(compiled) = self.compiled.as_mut() else {
            return Err(PlannerError::Model("no compiled model".to_owned()));
        };
        let previous = self.previous.as_ref().filter(|_| warm_allowed);
        let (solution, warm) = match previous {
            Some(prev) => {
                let params = prep.parameters(config, &compiled.layout, input, true);
                fix_parameters(compiled, &params);
                let x = guess::shifted_guess(
                    &compiled.layout,
                    &prev.solution.x,
                    &guess::PreviousApproach {
                        t0: prev.t0,
                        dt_free: prev.dt_free,
                        offsets: &prev.approach_offsets,
                    },
                    &prep,
                    &params,
                );
                let start = Iterate {
                    x,
                    lambda: Some(prev.solution.lambda.clone()),
                    z_lower: Some(prev.solution.z_lower.clone()),
                    z_upper: Some(prev.solution.z_upper.clone()),
                };
                let mut settings = warm_settings;
                if !prev.stored {
                    settings.max_iter = config.replan_max_iter.min(config.max_iter);
                }
                let _ = compiled.solver.set_settings(settings);
                let warm = compiled.solver.solve_from(&mut compiled.nlp, &start);
                if prev.stored && !warm.status.is_success() {
                    let params = prep.parameters(config, &compiled.layout, input, false);
                    let cold = cold_solve(compiled, config, &prep, input, &params, cold_settings)?;
                    (cold, false)
                } else {
                    (warm, true)
                }
            }
            None => {
                // Cold solves plan without the landing cap (see
                // `PlannerConfig::landing_speed_margin`).
                let params = prep.parameters(config, &compiled.layout, input, false);
                let cold = cold_solve(compiled, config, &prep, input, &params, cold_settings)?;
                (cold, false)
            }
        };
        let converged = solution.status.is_success();
        let stats = PlanStats {
            iterations: solution.iterations,
            solve_ms: started.elapsed().as_secs_f64() * 1e3,
            objective: solution.objective,
            violation: solution.kkt.primal_infeasibility,
            converged,
            warm,
        };
        let ctx = output::OutputContext {
            config,
            layout: &compiled.layout,
            prep: &prep,
            constraints: compiled.nlp.problem.m(),
        };
        let (plan, mut details) = output::assemble(&ctx, &solution.x, stats);
        if let Some((name, violation)) = worst_constraint(compiled, &solution.x) {
            details.worst_constraint = name;
            details.worst_violation = violation;
        }
        tracing::debug!(
            target: "impact_catching::planner",
            variant = self.variant.name(),
            iterations = solution.iterations,
            status = ?solution.status,
            solve_ms = stats.solve_ms,
            ipm_ms = solution.timings.total.as_secs_f64() * 1e3,
            eval_ms = solution.timings.evaluation.as_secs_f64() * 1e3,
            linear_solve_ms = solution.timings.linear_solve.as_secs_f64() * 1e3,
            objective = stats.objective,
            warm = stats.warm,
            t0 = prep.t0,
            contact_time = prep.contact_time,
            normal_speed = ?details.contact_normal_speed,
            tangential_speed = ?details.contact_tangential_speed,
            stiffness = ?details.stiffness,
            worst_constraint = %details.worst_constraint,
            worst_violation = details.worst_violation,
            "plan"
        );
        // A re-plan that failed keeps the last converged plan as the warm start of
        // the next one: starting the next re-plan cold (~1 s on the flying box) would
        // stall the loop, and the last good plan is still close.
        if converged {
            self.previous = Some(Previous {
                solution,
                t0: prep.t0,
                dt_free: prep.dt_free,
                approach_offsets: prep.approach_offsets.clone(),
                stored: false,
            });
        } else if self.previous.as_ref().is_some_and(|p| p.stored) {
            self.previous = None;
        }
        self.details = Some(details);
        Ok(plan)
    }
}
