//! The planner's settings: grid, bounds, physical parameters, cost weights
//! and solver options, each with its unit and default.

use super::PlannerError;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Largest translational Cartesian stiffness of the iiwa (N/m).
pub const MAX_STIFFNESS: f64 = 5000.0;

/// How a re-plan (every call after the first) is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ReplanStrategy {
    /// Interior point from the shifted previous primal-dual solution
    /// (warm-start barrier and pushes), run to convergence.
    #[default]
    WarmIpm,
    /// Full interior-point solve from the cold guess every time (for
    /// comparison; no warm start).
    Cold,
}

/// Settings of the [`super::Planner`].
///
/// The defaults follow the reference MMTO (`mmto-reference/README.md` §3.2)
/// where it defines a value, and are documented otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct PlannerConfig {
    /// Intervals of the approach (free) phase, `≥ 1`. Default 6. The free
    /// phase spans `[t0, t_c]` with fixed steps (equal unless
    /// [`Self::approach_step_ratio`] is below 1).
    pub free_intervals: usize,
    /// Ratio of consecutive approach steps, in `(0, 1]`. Default 1 (equal steps).
    /// Below 1 the steps shrink geometrically toward contact, so that the face
    /// constraints (standoff, landing cap, clearance) have knots in the last tens of
    /// milliseconds, where a fast object sweeps its face past the pad.
    pub approach_step_ratio: f64,
    /// Intervals of the soft (compression) phase, `≥ 1`. Default 4.
    pub soft_intervals: usize,
    /// Intervals of the stiff (restitution) phase, `≥ 1`. Default 4. The
    /// agnostic variant has one contact phase of `soft + stiff` intervals.
    pub stiff_intervals: usize,
    /// Bounds of each contact-phase time step `dT` (s). Default `[0.01, 0.1]`
    /// (paper VII-A).
    pub contact_dt_bounds: [f64; 2],
    /// Shortest approach `t_c − t0` the planner accepts (s). Default 0.02;
    /// closer to contact, [`PlannerError::ContactTooSoon`].
    pub min_approach_time: f64,
    /// Desired (impedance) mass `M_d` of `K = M_d α²` (kg). Default 2.0.
    pub desired_mass: f64,
    /// Bounds of the cd-DS parameter `α` (1/s). Default `[1, 50]`, i.e.
    /// `K ∈ [2, 5000]` N/m; `M_d α_max²` must not exceed 5000 N/m.
    pub alpha_bounds: [f64; 2],
    /// Friction coefficient pad/object `μ`. Default 0.5.
    pub friction: f64,
    /// Tolerance of "the force at the end of each control mode" `F̄`: the
    /// normal force at a mode's last knot lies within `±settle` of `F̄`.
    /// Default 0.05 (the paper's 5 % settling).
    pub settle_tolerance: f64,
    /// Robot base positions, world (m). Default `(±0.5, 0, 0)` (arm 0 at +x).
    pub robot_bases: [Vector3<f64>; 2],
    /// Height of joint 2 above the base: the workspace centre (m). Default
    /// 0.36 (iiwa 14 R820).
    pub joint2_height: f64,
    /// Workspace sphere radius around joint 2 (m). Default 0.8.
    pub workspace_radius: f64,
    /// Pad radius: the planned pad centre sits this far outside the contact
    /// point along the normal (m). Default 0.02.
    pub pad_radius: f64,
    /// Bound on every component of the pad velocity in the approach (m/s).
    /// Default 1.0: what the iiwa 14's joint-speed limits (A2 and A4 at 90 %) give
    /// at the pads mid-reach when they retract toward the bases, the direction the
    /// objects come from; a faster plan is one the IK cannot follow.
    pub max_pad_speed: f64,
    /// Before contact (aware variant; the agnostic one only stays outside the face),
    /// each pad stays outside its predicted contact face by
    /// `min(approach_standoff, a (t_c − t)²/2)` with `a` =
    /// [`Self::approach_deceleration`] (m). Default 0.03: the pad closes the last
    /// gap along the normal on a profile it can track, arriving at rest relative to
    /// the face; a contact-time error `δt` means touching at about `a δt`.
    pub approach_standoff: f64,
    /// Normal deceleration of the final approach (m/s²). Default 0.5 (the 3 cm
    /// standoff is closed in the last 0.35 s; a pad that touches `e` early arrives at
    /// about `√(2 a e)`, 0.07 m/s for 5 mm).
    pub approach_deceleration: f64,
    /// Landing speed margin `m` (aware; m/s): at the guarded approach knots the pad's
    /// normal closing speed `v` on its predicted face obeys `v² <= 2 a g + m²`, with
    /// `g` the gap to the face and `a` = [`Self::approach_deceleration`]. The standoff
    /// alone bounds the gap, not the speed at it, so a plan could brake late; with the
    /// cap, a pad that meets the face at a gap error `e` touches at most at
    /// `√(2 a e + m²)`. The cap applies to warm solves (re-plans, and the first plan
    /// from a stored guess): from a cold guess it often led the IPM to a local optimum
    /// that holds the pads back and slams them into the face at the contact knot.
    /// Default 0.12.
    pub landing_speed_margin: f64,
    /// Weight of the landing cap's slack (per (m/s)² of closing speed² above the cap).
    /// Default 1e3: the cap holds wherever it can and gives way where it cannot, e.g. a
    /// plan started 0.25 s ahead with the pads 12 cm out, or a fast-spinning face
    /// sweeping toward the pad.
    pub w_landing: f64,
    /// The standoff applies at approach knots where the predicted CoM is within this
    /// distance of its position at contact (m). Default 0.3; farther away the
    /// object cannot reach the pads, and the infinite plane of a yawed or tumbling
    /// face would wrongly exclude them.
    pub approach_guard_distance: f64,
    /// Whether the pads keep out of the object during the approach (both variants):
    /// at every approach knot before contact the pad centre lies outside the
    /// predicted box grown by the pad radius (a smooth rounded box, `‖b/h‖₁₀ ≥ 1`).
    /// Default true: without it, re-plans toward the flying box (5 m/s) routed a pad
    /// through the box's path. Checked at the knots only (2.6 % more instructions per
    /// re-plan; the interval midpoints as well cost 17 % more): between two knots a
    /// fast object can still sweep over a pad.
    pub avoid_object: bool,
    /// Stiffness commanded in the approach (N/m). Default 3000: the pads must track a
    /// fast approach (tracking errors scale with 1/K), and the impact peak is set by
    /// the pad's own stiffness (`pad_stiffness`), not by this. The aware variant
    /// switches to its soft-mode stiffness at the planned contact.
    pub approach_stiffness: f64,
    /// Stiffness the pads ramp up to after the last contact knot, when the object
    /// is at rest (N/m), on each world axis weighted by `1 − n_axis²` (`n` the contact
    /// normal): stiff across the normal to hold the object still, unchanged along it
    /// so that the squeeze stays tolerant of position errors. Default 3000; the plan's
    /// last stiffness is kept if higher.
    pub hold_stiffness: f64,
    /// Duration of that ramp (s). Default 0.1.
    pub hold_ramp_time: f64,
    /// Smallest force target `F̄` of each contact mode (N, aware). Default 30: a
    /// squeeze margin so that model and tracking errors do not open the contact. The
    /// pads cannot follow a 1.9 m/s swing (see `max_pad_speed`), so the object slides
    /// after contact for longer than the plan (which assumes the pads move with it)
    /// expects; with 10 N it was often still sliding when the planned squeeze relaxed
    /// (10 of the first 70 randomised swings of `ablation` lost), with 30 N friction
    /// stops it first.
    pub min_squeeze_force: f64,
    /// Weight of the pad speed² integral `w_v` (s/m² per s). Default 1.0.
    pub w_velocity: f64,
    /// Weight of the contact force² integral `w_F` (N⁻² s⁻¹). Default 1e-3.
    pub w_force: f64,
    /// Weight of the soft-mode stiffness² integral (`(N/m)⁻² s⁻¹`). Default 1e-6:
    /// compliance during compression is worth more than during restitution.
    pub w_stiffness_soft: f64,
    /// Weight of the stiff-mode stiffness² integral (`(N/m)⁻² s⁻¹`). Default 1e-7.
    pub w_stiffness_stiff: f64,
    /// Weight of the pad acceleration regulariser `w_a Σ ‖Δẋ‖²/dT`. Default 1e-3.
    pub w_acceleration: f64,
    /// Weight of the squared body angular velocity left at the last knot
    /// ((rad/s)⁻²). Default 100. The final linear velocity is held at 0;
    /// the spin is penalised rather than constrained because point contacts
    /// cannot exert torque about the axis through both contact points
    /// (e.g. a swinging box rotating about that axis).
    pub w_final_spin: f64,
    /// Pad (sensor + pad) contact stiffness used to price the impact (N/m).
    /// Default 1e6.
    pub pad_stiffness: f64,
    /// Effective mass of the impact along the normal (kg): roughly the pad's
    /// effective mass in series with the object's share. Default 1.0.
    pub impact_mass: f64,
    /// Coefficient of restitution of the pad impact (sets the pad's damping).
    /// Default 0.5.
    pub impact_restitution: f64,
    /// The impact peak `F̂ = c v_n` (with `c` from the impact crate's
    /// mass-spring-damper, ≈ 0.9 kN per m/s with the defaults) is charged as
    /// a force held for this long in the `w_F` integral:
    /// `J_imp = w_F τ (c v_n)²` (s). Default 0.1 (about one contact phase),
    /// i.e. ≈ 80 per (m/s)² with the defaults.
    pub impact_weight_time: f64,
    /// Weight of the tangential relative velocity at contact as a fraction of
    /// the normal one (friction bounds the tangential impulse). Default 0.1.
    pub tangential_impact_fraction: f64,
    /// Stiffness commanded by the agnostic variant throughout (N/m). Default
    /// 5000 (the iiwa's stiffest translational setting).
    pub agnostic_stiffness: f64,
    /// Smoothing speed of the drag and belt-friction magnitudes (m/s).
    /// Default 0.01.
    pub speed_smoothing: f64,
    /// Solver tolerance (scaled KKT error). Default 1e-6.
    pub tol: f64,
    /// Iteration limit per solve. Default 300.
    pub max_iter: usize,
    /// The IPM's static KKT regularisation (see
    /// `hybrid_to::IpmSettings::kkt_static_regularisation`). Default 1e-9 (the
    /// solver's default, plain AMD order with refined solves): every plan of the
    /// nominal swing converges with it, about 4x faster than with 0 (exact solves on
    /// the block-respecting order).
    pub kkt_static_regularisation: f64,
    /// How re-plans are solved. Default [`ReplanStrategy::WarmIpm`].
    pub replan: ReplanStrategy,
    /// Initial barrier parameter of a warm re-plan. Default 1e-7, a tenth of
    /// `tol`: the shifted previous plan is already close to optimal, so the
    /// barrier starts near its final value instead of climbing down from
    /// Ipopt's warm-start 1e-3 (nominal swing: median 4 instead of 20
    /// iterations per re-plan, every re-plan converged).
    pub warm_barrier_init: f64,
    /// Iteration limit of a warm re-plan. Default 30: re-plans take 1–9 iterations
    /// (nominal swing), and one that has not converged by then is abandoned (the
    /// pipeline keeps following the previous plan, and the next re-plan starts warm
    /// from it) instead of running to [`Self::max_iter`] and stalling the loop for up
    /// to a second. An iteration count rather than a wall-time limit keeps simulated
    /// runs deterministic whatever the machine's load.
    pub replan_max_iter: usize,
    /// Overall (scaled) KKT error at which a warm solve (every re-plan, and the first
    /// plan from a stored guess) may stop early, provided its constraints already hold
    /// to [`Self::replan_constraint_tol`]. Default 1e-3: what a plan executes is its
    /// primal trajectory, and once that is feasible the last digits of optimality
    /// change the objective by ~1e-5 relative (nominal swing: the first re-plan stops
    /// after 7 instead of 14 iterations). Set it to [`Self::tol`] to run every warm
    /// solve to full convergence.
    pub replan_acceptable_tol: f64,
    /// Largest constraint violation (unscaled) of such an early stop. Default 1e-6.
    pub replan_constraint_tol: f64,
    /// How far a warm re-plan pushes the previous solution and its bound
    /// multipliers into the interior (absolute and relative push, and the
    /// multipliers' push, of the IPM's warm start). Default 1e-6.
    pub warm_bound_push: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            free_intervals: 6,
            approach_step_ratio: 1.0,
            soft_intervals: 4,
            stiff_intervals: 4,
            contact_dt_bounds: [0.01, 0.1],
            min_approach_time: 0.02,
            desired_mass: 2.0,
            alpha_bounds: [1.0, 50.0],
            friction: 0.5,
            settle_tolerance: 0.05,
            robot_bases: [Vector3::new(0.5, 0.0, 0.0), Vector3::new(-0.5, 0.0, 0.0)],
            joint2_height: 0.36,
            workspace_radius: 0.8,
            pad_radius: 0.02,
            max_pad_speed: 1.0,
            approach_standoff: 0.03,
            approach_deceleration: 0.5,
            landing_speed_margin: 0.12,
            w_landing: 1e3,
            approach_guard_distance: 0.3,
            avoid_object: true,
            approach_stiffness: 3000.0,
            hold_stiffness: 3000.0,
            hold_ramp_time: 0.1,
            min_squeeze_force: 30.0,
            w_velocity: 1.0,
            w_force: 1e-3,
            w_stiffness_soft: 1e-6,
            w_stiffness_stiff: 1e-7,
            w_acceleration: 1e-3,
            w_final_spin: 100.0,
            pad_stiffness: 1e6,
            impact_mass: 1.0,
            impact_restitution: 0.5,
            impact_weight_time: 0.1,
            tangential_impact_fraction: 0.1,
            agnostic_stiffness: MAX_STIFFNESS,
            speed_smoothing: 0.01,
            tol: 1e-6,
            max_iter: 300,
            kkt_static_regularisation: 1e-9,
            replan: ReplanStrategy::WarmIpm,
            warm_barrier_init: 1e-7,
            replan_max_iter: 30,
            replan_acceptable_tol: 1e-3,
            replan_constraint_tol: 1e-6,
            warm_bound_push: 1e-6,
        }
    }
}

fn bad(name: &'static str, reason: &'static str) -> PlannerError {
    PlannerError::InvalidConfig { name, reason }
}

fn positive(name: &'static str, v: f64) -> Result<(), PlannerError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(name, "must be finite and > 0"))
    }
}

fn non_negative(name: &'static str, v: f64) -> Result<(), PlannerError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(bad(name, "must be finite and >= 0"))
    }
}

impl PlannerConfig {
    /// Workspace centres (joint 2 of each arm), world (m).
    pub fn workspace_centres(&self) -> [Vector3<f64>; 2] {
        self.robot_bases
            .map(|b| b + Vector3::new(0.0, 0.0, self.joint2_height))
    }

    /// Length of each approach step relative to the mean step `(t_c − t0) / nf`: a
    /// geometric series of ratio [`Self::approach_step_ratio`] with mean 1.
    pub fn approach_step_scales(&self) -> Vec<f64> {
        let q = self.approach_step_ratio;
        let mut w = Vec::with_capacity(self.free_intervals);
        let mut x = 1.0;
        for _ in 0..self.free_intervals {
            w.push(x);
            x *= q;
        }
        let mean = w.iter().sum::<f64>() / w.len().max(1) as f64;
        w.iter().map(|x| x / mean).collect()
    }

    /// Total contact intervals (soft + stiff).
    pub fn contact_intervals(&self) -> usize {
        self.soft_intervals + self.stiff_intervals
    }

    /// Impact peak force per m/s of normal approach speed: `impact_mass` on
    /// `pad_stiffness` damped for `impact_restitution` (impact crate's
    /// `MassSpringDamper`) (N s/m).
    ///
    /// # Errors
    /// [`PlannerError::InvalidConfig`] if the impact parameters are invalid.
    pub fn impact_peak_per_speed(&self) -> Result<f64, PlannerError> {
        let invalid = |_| bad("pad_stiffness", "invalid impact parameters");
        let msd = impact::MassSpringDamper::with_restitution(
            self.impact_mass,
            self.pad_stiffness,
            self.impact_restitution,
        )
        .map_err(invalid)?;
        Ok(msd.impact(1.0).map_err(invalid)?.max_force)
    }

    /// Weight of the squared normal approach speed at contact, `w_F τ c²`
    /// with `c` = [`PlannerConfig::impact_peak_per_speed`] ((m/s)⁻²).
    ///
    /// # Errors
    /// As [`PlannerConfig::impact_peak_per_speed`].
    pub fn impact_weight(&self) -> Result<f64, PlannerError> {
        let c = self.impact_peak_per_speed()?;
        Ok(self.w_force * self.impact_weight_time * c * c)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`PlannerError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), PlannerError> {
        for (name, v) in [
            ("free_intervals", self.free_intervals),
            ("soft_intervals", self.soft_intervals),
            ("stiff_intervals", self.stiff_intervals),
        ] {
            if v == 0 || v > 64 {
                return Err(bad(name, "must lie in 1..=64"));
            }
        }
        let q = self.approach_step_ratio;
        if !(q.is_finite() && q > 0.0 && q <= 1.0) {
            return Err(bad("approach_step_ratio", "must lie in (0, 1]"));
        }
        if self.max_iter == 0 {
            return Err(bad("max_iter", "must be >= 1"));
        }
        let reg = self.kkt_static_regularisation;
        if !(reg.is_finite() && (0.0..1.0).contains(&reg)) {
            return Err(bad("kkt_static_regularisation", "must lie in [0, 1)"));
        }
        let [dl, du] = self.contact_dt_bounds;
        if !(dl.is_finite() && du.is_finite() && dl > 0.0 && dl <= du) {
            return Err(bad("contact_dt_bounds", "need 0 < lower <= upper"));
        }
        let [al, au] = self.alpha_bounds;
        if !(al.is_finite() && au.is_finite() && al > 0.0 && al <= au) {
            return Err(bad("alpha_bounds", "need 0 < lower <= upper"));
        }
        positive("desired_mass", self.desired_mass)?;
        if self.desired_mass * au * au > MAX_STIFFNESS * (1.0 + 1e-12) {
            return Err(bad("alpha_bounds", "M_d α_max² exceeds 5000 N/m"));
        }
        for (name, v) in [
            ("min_approach_time", self.min_approach_time),
            ("friction", self.friction),
            ("settle_tolerance", self.settle_tolerance),
            ("workspace_radius", self.workspace_radius),
            ("max_pad_speed", self.max_pad_speed),
            ("pad_stiffness", self.pad_stiffness),
            ("impact_mass", self.impact_mass),
            ("agnostic_stiffness", self.agnostic_stiffness),
            ("approach_deceleration", self.approach_deceleration),
            ("landing_speed_margin", self.landing_speed_margin),
            ("w_landing", self.w_landing),
            ("approach_stiffness", self.approach_stiffness),
            ("hold_stiffness", self.hold_stiffness),
            ("hold_ramp_time", self.hold_ramp_time),
            ("speed_smoothing", self.speed_smoothing),
            ("tol", self.tol),
            ("warm_barrier_init", self.warm_barrier_init),
            ("replan_acceptable_tol", self.replan_acceptable_tol),
            ("replan_constraint_tol", self.replan_constraint_tol),
            ("warm_bound_push", self.warm_bound_push),
        ] {
            positive(name, v)?;
        }
        if self.replan_max_iter == 0 {
            return Err(bad("replan_max_iter", "must be >= 1"));
        }
        if !(self.impact_restitution > 0.0 && self.impact_restitution <= 1.0) {
            return Err(bad("impact_restitution", "must lie in (0, 1]"));
        }
        if self.settle_tolerance >= 1.0 {
            return Err(bad("settle_tolerance", "must be < 1"));
        }
        if self.agnostic_stiffness > MAX_STIFFNESS {
            return Err(bad("agnostic_stiffness", "exceeds 5000 N/m"));
        }
        if self.hold_ramp_time >= 2.0 {
            return Err(bad("hold_ramp_time", "must be < 2 s (the hold's horizon)"));
        }
        if self.hold_stiffness > MAX_STIFFNESS {
            return Err(bad("hold_stiffness", "exceeds 5000 N/m"));
        }
        if self.approach_stiffness > MAX_STIFFNESS {
            return Err(bad("approach_stiffness", "exceeds 5000 N/m"));
        }
        for (name, v) in [
            ("joint2_height", self.joint2_height),
            ("pad_radius", self.pad_radius),
            ("w_velocity", self.w_velocity),
            ("w_force", self.w_force),
            ("w_stiffness_soft", self.w_stiffness_soft),
            ("w_stiffness_stiff", self.w_stiffness_stiff),
            ("w_acceleration", self.w_acceleration),
            ("w_final_spin", self.w_final_spin),
            ("approach_standoff", self.approach_standoff),
            ("approach_guard_distance", self.approach_guard_distance),
            ("min_squeeze_force", self.min_squeeze_force),
            ("impact_weight_time", self.impact_weight_time),
            (
                "tangential_impact_fraction",
                self.tangential_impact_fraction,
            ),
        ] {
            non_negative(name, v)?;
        }
        if !self
            .robot_bases
            .iter()
            .all(|b| b.iter().all(|x| x.is_finite()))
        {
            return Err(bad("robot_bases", "not finite"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approach_steps_shrink_geometrically_with_mean_one() {
        let equal = PlannerConfig::default().approach_step_scales();
        assert_eq!(equal, vec![1.0; 6]);
        let graded = PlannerConfig {
            approach_step_ratio: 0.6,
            ..PlannerConfig::default()
        };
        let s = graded.approach_step_scales();
        assert_eq!(s.len(), 6);
        assert!((s.iter().sum::<f64>() - 6.0).abs() < 1e-12);
        for w in s.windows(2) {
            assert!((w[1] / w[0] - 0.6).abs() < 1e-12);
        }
        for q in [0.0, -0.5, 1.5, f64::NAN] {
            let bad = PlannerConfig {
                approach_step_ratio: q,
                ..PlannerConfig::default()
            };
            assert!(bad.validate().is_err(), "{q}");
        }
    }

    #[test]
    fn default_is_valid_and_round_trips() {
        let c = PlannerConfig::default();
        assert!(c.validate().is_ok());
        let json = serde_json::to_string(&c).unwrap_or_default();
        let back: PlannerConfig = serde_json::from_str(&json).unwrap_or_default();
        assert_eq!(back, c);
    }

    #[test]
    fn rejects_stiffness_above_the_iiwa_limit() {
        let c = PlannerConfig {
            alpha_bounds: [1.0, 60.0],
            ..PlannerConfig::default()
        };
        assert!(matches!(
            c.validate(),
            Err(PlannerError::InvalidConfig {
                name: "alpha_bounds",
                ..
            })
        ));
        let c = PlannerConfig {
            soft_intervals: 0,
            ..PlannerConfig::default()
        };
        assert!(c.validate().is_err());
    }

    #[test]
    fn impact_weight_prices_about_a_kilonewton_per_metre_per_second() {
        let c = PlannerConfig::default();
        let w = c.impact_weight().unwrap_or(0.0);
        // 1 kg on 1e6 N/m with e = 0.5: about √(k m) = 1 kN per m/s.
        let peak = (w / (c.w_force * c.impact_weight_time)).sqrt();
        assert!(peak > 700.0 && peak < 1200.0, "{peak}");
    }
}
