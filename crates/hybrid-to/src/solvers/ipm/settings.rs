//! Settings of the interior-point solver (defaults are Ipopt's).

use std::time::Duration;
use thiserror::Error;

/// How the barrier parameter `μ` is driven to zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum BarrierStrategy {
    /// Fiacco-McCormick: solve each barrier problem to `κ_ε μ`, then
    /// `μ ← max(tol/10, min(κ_μ μ, μ^θ_μ))` (Ipopt's default `monotone`).
    #[default]
    Monotone,
    /// Mehrotra probing (`μ = σ · avg complementarity`, `σ = (μ_aff/μ)³`)
    /// every iteration, safeguarded by the KKT-error globalisation: when
    /// the error stops decreasing the solver falls back to monotone mode
    /// until the barrier problem is solved (Ipopt's `adaptive` +
    /// `probing` + `kkt-error`).
    Adaptive,
}

/// Which sparse `L D Lᵀ` factorises the KKT matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum KktFactorisation {
    /// [`crate::linalg::SimplicialLdlt`]: 1×1 pivots on a fill-reducing
    /// order; fastest per factorisation on trajectory problems, exact inertia
    /// only with the static regularisation's help.
    #[default]
    Simplicial,
    /// [`crate::linalg::SupernodalLdlt`]: 1×1 and 2×2 (Bunch–Kaufman) pivots
    /// inside supernodes, so the inertia is exact without static
    /// regularisation; use it with `kkt_static_regularisation = 0` on
    /// problems with many linear-only variables (the hanging chain N = 800:
    /// 13 instead of 32 iterations), at a higher cost per factorisation.
    Supernodal,
}

/// A setting is out of its valid range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("invalid IPM setting `{name}`: {reason}")]
pub struct SettingsError {
    /// Field name.
    pub name: &'static str,
    /// Why it is invalid.
    pub reason: &'static str,
}

/// Settings of [`super::IpmSolver`]. Construct with `IpmSettings::default()`
/// and change fields; [`IpmSettings::validate`] is called by the solver.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct IpmSettings {
    /// Scaled overall KKT tolerance `tol` (default 1e-8).
    pub tol: f64,
    /// Unscaled dual infeasibility bound for convergence (default 1).
    pub dual_inf_tol: f64,
    /// Unscaled constraint violation bound for convergence (default 1e-4).
    pub constr_viol_tol: f64,
    /// Unscaled complementarity bound for convergence (default 1e-4).
    pub compl_inf_tol: f64,
    /// Acceptable overall tolerance (default 1e-6).
    pub acceptable_tol: f64,
    /// Consecutive acceptable iterations needed to stop there (default 15;
    /// 0 disables acceptable termination).
    pub acceptable_iter: usize,
    /// Acceptable constraint violation (default 1e-2).
    pub acceptable_constr_viol_tol: f64,
    /// Acceptable dual infeasibility (default 1e10).
    pub acceptable_dual_inf_tol: f64,
    /// Acceptable complementarity (default 1e-2).
    pub acceptable_compl_inf_tol: f64,
    /// Iteration limit, restoration iterations included (default 3000).
    pub max_iter: usize,
    /// Wall-time limit (default: none).
    pub max_wall_time: Option<Duration>,
    /// Barrier update rule (default monotone, as Ipopt).
    pub barrier_strategy: BarrierStrategy,
    /// Initial barrier parameter (default 0.1).
    pub mu_init: f64,
    /// Lower bound on `μ`; 0 means Ipopt's automatic floor
    /// `max(1e-11, min(tol, compl_inf_tol·s_f)/(κ_ε + 1))` (default 0).
    pub mu_min: f64,
    /// Barrier-problem tolerance factor `κ_ε` (default 10).
    pub barrier_tol_factor: f64,
    /// Linear decrease factor `κ_μ` (default 0.2).
    pub mu_linear_decrease_factor: f64,
    /// Superlinear decrease exponent `θ_μ` (default 1.5).
    pub mu_superlinear_decrease_power: f64,
    /// Minimum fraction-to-the-boundary parameter `τ_min` (default 0.99).
    pub tau_min: f64,
    /// Relative push of the start into the box, `κ₁` (default 1e-2).
    pub bound_push: f64,
    /// Push as a fraction of the box width, `κ₂` (default 1e-2).
    pub bound_frac: f64,
    /// Initial bound multipliers (default 1).
    pub bound_mult_init_val: f64,
    /// Least-squares constraint multipliers larger than this are discarded
    /// (set to 0) at the start (default 1000).
    pub constr_mult_init_max: f64,
    /// Bounds are relaxed by this relative amount (default 1e-8).
    pub bound_relax_factor: f64,
    /// Bound-multiplier safeguard `κ_Σ` (default 1e10).
    pub kappa_sigma: f64,
    /// Damping of one-sided bounds `κ_d` (default 1e-5).
    pub kappa_d: f64,
    /// Maximum second-order corrections per line search (default 4).
    pub max_soc: usize,
    /// Gradient-based scaling of objective and constraints so that the
    /// largest gradient entry at the start is at most this (default 100;
    /// `None` disables scaling).
    pub nlp_scaling_max_gradient: Option<f64>,
    /// Warm start: relative push of the start into the box (default 1e-3).
    pub warm_start_bound_push: f64,
    /// Warm start: push as a fraction of the box width (default 1e-3).
    pub warm_start_bound_frac: f64,
    /// Warm start: smallest initial bound multiplier (default 1e-3).
    pub warm_start_mult_bound_push: f64,
    /// Static regularisation of the KKT matrix (`+ε` primal, `−ε` dual
    /// diagonal, removed by iterative refinement; default 1e-9). It lets the
    /// factorisation use a plain AMD order, much sparser on trajectory
    /// problems. 0 switches it off and eliminates each constraint row after
    /// its variables instead: slower, but the solves are exact without
    /// refinement, which some badly scaled problems need.
    pub kkt_static_regularisation: f64,
    /// Warm start: initial `μ` (default 1e-4); the solver uses the smaller
    /// of this and the average complementarity of the pushed start.
    pub warm_start_mu_init: f64,
    /// Largest primal regularisation before giving up (default 1e40).
    pub max_hessian_perturbation: f64,
    /// Log one line per iteration at `tracing` level INFO (default false:
    /// lines are then at DEBUG).
    pub print_iterations: bool,
    /// Square problems (all constraints equalities, as many as the free
    /// variables, no bounds on those: a transcribed initial value problem)
    /// are solved by Newton's method on the constraints with a
    /// block-triangular factorisation of the Jacobian, falling back to the
    /// full method if that fails (default true; see the module docs).
    #[serde(default = "default_true")]
    pub square_newton: bool,
    /// Ipopt's degenerate-Hessian rule in the inertia correction: once the
    /// first 3 iterations all needed `δ_w > 0`, every iteration starts from
    /// `κ_w⁻ δ_w^last` instead of trying `δ_w = 0` first (default false).
    /// It saves factorisations on problems whose Hessian block is
    /// structurally singular (reference MMTO aware A, cold: 118 instead of
    /// 210 factorisations, 77 instead of 84 iterations) but keeps
    /// regularising where `δ_w = 0` would do, which made warm starts of the
    /// reference MMTO fail more often (54 instead of 62 of 80 solved).
    #[serde(default)]
    pub degenerate_hessian_start: bool,
    /// The KKT factorisation (default [`KktFactorisation::Simplicial`]).
    #[serde(default)]
    pub kkt_factorisation: KktFactorisation,
    /// Warm re-solves of one structure ([`super::IpmSolver::solve_from`] in a
    /// loop, as a re-planner does) remember how the first iteration's
    /// unperturbed KKT factorisation went: once it had the wrong inertia, the
    /// first iteration of the next warm re-solve starts at the first primal
    /// regularisation the correction would try next (`δ_w = 1e-4`, with
    /// `δ_c` if a zero pivot brought it in), re-trying `δ_w = 0` every 8th
    /// re-solve (default true). The iterates only change where the skipped
    /// trial would have ended otherwise; on the catching planner's re-plans
    /// it saved about one factorisation per re-plan.
    #[serde(default = "default_true")]
    pub warm_start_inertia_memory: bool,
}

fn default_true() -> bool {
    true
}

impl Default for IpmSettings {
    fn default() -> Self {
        Self {
            tol: 1e-8,
            dual_inf_tol: 1.0,
            constr_viol_tol: 1e-4,
            compl_inf_tol: 1e-4,
            acceptable_tol: 1e-6,
            acceptable_iter: 15,
            acceptable_constr_viol_tol: 1e-2,
            acceptable_dual_inf_tol: 1e10,
            acceptable_compl_inf_tol: 1e-2,
            max_iter: 3000,
            max_wall_time: None,
            barrier_strategy: BarrierStrategy::Monotone,
            mu_init: 0.1,
            mu_min: 0.0,
            barrier_tol_factor: 10.0,
            mu_linear_decrease_factor: 0.2,
            mu_superlinear_decrease_power: 1.5,
            tau_min: 0.99,
            bound_push: 1e-2,
            bound_frac: 1e-2,
            bound_mult_init_val: 1.0,
            constr_mult_init_max: 1000.0,
            bound_relax_factor: 1e-8,
            kappa_sigma: 1e10,
            kappa_d: 1e-5,
            max_soc: 4,
            nlp_scaling_max_gradient: Some(100.0),
            warm_start_bound_push: 1e-3,
            warm_start_bound_frac: 1e-3,
            warm_start_mult_bound_push: 1e-3,
            kkt_static_regularisation: super::kkt::STATIC_REGULARISATION,
            warm_start_mu_init: 1e-4,
            max_hessian_perturbation: 1e40,
            print_iterations: false,
            square_newton: true,
            kkt_factorisation: KktFactorisation::Simplicial,
            degenerate_hessian_start: false,
            warm_start_inertia_memory: true,
        }
    }
}

impl IpmSettings {
    /// Checks every field's range.
    ///
    /// # Errors
    /// The first invalid field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let positive = [
            ("tol", self.tol),
            ("dual_inf_tol", self.dual_inf_tol),
            ("constr_viol_tol", self.constr_viol_tol),
            ("compl_inf_tol", self.compl_inf_tol),
            ("acceptable_tol", self.acceptable_tol),
            (
                "acceptable_constr_viol_tol",
                self.acceptable_constr_viol_tol,
            ),
            ("acceptable_dual_inf_tol", self.acceptable_dual_inf_tol),
            ("acceptable_compl_inf_tol", self.acceptable_compl_inf_tol),
            ("mu_init", self.mu_init),
            ("barrier_tol_factor", self.barrier_tol_factor),
            ("bound_mult_init_val", self.bound_mult_init_val),
            ("kappa_sigma", self.kappa_sigma),
            ("warm_start_mu_init", self.warm_start_mu_init),
            (
                "warm_start_mult_bound_push",
                self.warm_start_mult_bound_push,
            ),
            ("max_hessian_perturbation", self.max_hessian_perturbation),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(SettingsError {
                    name,
                    reason: "must be finite and > 0",
                });
            }
        }
        let reg = self.kkt_static_regularisation;
        if !(reg.is_finite() && (0.0..1.0).contains(&reg)) {
            return Err(SettingsError {
                name: "kkt_static_regularisation",
                reason: "must be finite and in [0, 1)",
            });
        }
        let unit_open = [
            ("bound_push", self.bound_push),
            ("warm_start_bound_push", self.warm_start_bound_push),
            ("mu_linear_decrease_factor", self.mu_linear_decrease_factor),
        ];
        for (name, v) in unit_open {
            if !(v > 0.0 && v < 1.0) {
                return Err(SettingsError {
                    name,
                    reason: "must lie in (0, 1)",
                });
            }
        }
        for (name, v) in [
            ("bound_frac", self.bound_frac),
            ("warm_start_bound_frac", self.warm_start_bound_frac),
        ] {
            if !(v > 0.0 && v <= 0.5) {
                return Err(SettingsError {
                    name,
                    reason: "must lie in (0, 0.5]",
                });
            }
        }
        if !(self.tau_min > 0.0 && self.tau_min < 1.0) {
            return Err(SettingsError {
                name: "tau_min",
                reason: "must lie in (0, 1)",
            });
        }
        if !(self.mu_superlinear_decrease_power > 1.0 && self.mu_superlinear_decrease_power < 2.0) {
            return Err(SettingsError {
                name: "mu_superlinear_decrease_power",
                reason: "must lie in (1, 2)",
            });
        }
        for (name, v) in [
            ("mu_min", self.mu_min),
            ("bound_relax_factor", self.bound_relax_factor),
            ("kappa_d", self.kappa_d),
            ("constr_mult_init_max", self.constr_mult_init_max),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SettingsError {
                    name,
                    reason: "must be finite and >= 0",
                });
            }
        }
        if let Some(g) = self.nlp_scaling_max_gradient {
            if !(g.is_finite() && g > 0.0) {
                return Err(SettingsError {
                    name: "nlp_scaling_max_gradient",
                    reason: "must be finite and > 0",
                });
            }
        }
        if self.max_iter == 0 {
            return Err(SettingsError {
                name: "max_iter",
                reason: "must be >= 1",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        assert!(IpmSettings::default().validate().is_ok());
        let s = IpmSettings {
            tol: -1.0,
            ..IpmSettings::default()
        };
        assert_eq!(s.validate().unwrap_err().name, "tol");
        let s = IpmSettings {
            tau_min: 1.0,
            ..IpmSettings::default()
        };
        assert_eq!(s.validate().unwrap_err().name, "tau_min");
    }
}
