//! Contact-force transmission model: the second-order critically damped
//! dynamical system (cd-DS) of paper Sec. V-C (eqs. 25–27, Remarks 3–4).
//!
//! # Equations (for re-implementation in a planner)
//! With `α = √(K/M)` (Remark 3; `K = α² M`, damping `B = 2√(MK) = 2αM`) the
//! normal contact force `F(t)` tracks a target `F*` through
//!
//! ```text
//! F̈ + 2α Ḟ + α² F = α² F*                                          (26)
//! d/dt [F, Ḟ]ᵀ = [[0, 1], [−α², −2α]] [F, Ḟ]ᵀ + [0, α²]ᵀ F*         (27)
//! ```
//!
//! Closed form from `(F₀, Ḟ₀)` at `t = 0` with constant `F*`:
//!
//! ```text
//! F(t) = F* + (c₁ + c₂ t) e^{−αt},   c₁ = F₀ − F*,   c₂ = Ḟ₀ + α c₁
//! Ḟ(t) = (c₂ − α c₁ − α c₂ t) e^{−αt}
//! ```
//!
//! Exact discrete step over `Δt` (zero-order hold on `F*`), usable as a
//! collocation equality `x_{k+1} = A x_k + b F*` with `x = [F, Ḟ]ᵀ`:
//!
//! ```text
//! A = e^{−αΔt} [[1 + αΔt, Δt], [−α²Δt, 1 − αΔt]]
//! b = [1 − (1 + αΔt) e^{−αΔt},  α²Δt e^{−αΔt}]ᵀ
//! ```
//!
//! From rest (`F₀ = Ḟ₀ = 0`) the response `F(t) = F*(1 − (1 + αt)e^{−αt})` rises
//! monotonically and never exceeds `F*`. Settling (Remark 4): the error
//! envelope `e^{−αt}` is below 5 % at `t_s ≈ 3/α` (the paper's
//! `3/(ζω)` rule); at that time the response itself is at
//! `1 − 4e^{−3} ≈ 80.1 %` of `F*`, and it stays within 5 % of `F*` from
//! `t ≈ 4.744/α` on ([`settling_time`]).
//!
//! Two modes (eq. 27 with `α_{M^c}`, `F_{M^c}`): a soft compression mode
//! (`α_s`, target `F_s`) from contact onset until the switch time `T_s`, then
//! a stiff restitution mode (`α_r`, target `F_r`) starting from the state
//! reached at `T_s` (force and rate continuous), see [`TwoModeProfile`].
//! The stiff mode overshoots `F_r` iff `Ḟ(T_s) > α_r (F_r − F(T_s))`.

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, ensure_positive, ImpactError};

/// Force and force rate of the cd-DS, `(N, N/s)`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct CddsState {
    /// Normal contact force `F`, N.
    pub force: f64,
    /// Its rate `Ḟ`, N/s.
    pub force_rate: f64,
}

impl CddsState {
    /// A state with force `force` (N) and rate `force_rate` (N/s).
    pub fn new(force: f64, force_rate: f64) -> Self {
        Self { force, force_rate }
    }
}

/// `α = √(K/M)` (1/s) from stiffness `K` (N/m) and mass `M` (kg) (Remark 3).
///
/// # Errors
/// [`ImpactError::NonPositiveParameter`] or [`ImpactError::NotFinite`].
pub fn alpha_from_stiffness(stiffness: f64, mass: f64) -> Result<f64, ImpactError> {
    ensure_positive("stiffness", stiffness)?;
    ensure_positive("mass", mass)?;
    Ok((stiffness / mass).sqrt())
}

/// `K = α² M` (N/m) from `α` (1/s) and mass `M` (kg) (Remark 3).
///
/// # Errors
/// [`ImpactError::NonPositiveParameter`] or [`ImpactError::NotFinite`].
pub fn stiffness_from_alpha(alpha: f64, mass: f64) -> Result<f64, ImpactError> {
    ensure_positive("alpha", alpha)?;
    ensure_positive("mass", mass)?;
    Ok(alpha * alpha * mass)
}

/// Critical damping `B = 2αM = 2√(MK)` (N s/m) for `α` (1/s), mass `M` (kg).
///
/// # Errors
/// [`ImpactError::NonPositiveParameter`] or [`ImpactError::NotFinite`].
pub fn damping_from_alpha(alpha: f64, mass: f64) -> Result<f64, ImpactError> {
    ensure_positive("alpha", alpha)?;
    ensure_positive("mass", mass)?;
    Ok(2.0 * alpha * mass)
}

/// Right-hand side of eq. 27: `(Ḟ, F̈)` for state `x`, parameter `alpha`
/// and target `target` (N).
pub fn derivative(x: &CddsState, alpha: f64, target: f64) -> CddsState {
    CddsState {
        force: x.force_rate,
        force_rate: alpha * alpha * (target - x.force) - 2.0 * alpha * x.force_rate,
    }
}

/// Closed-form state at time `t ≥ 0` (s) from `initial`, tracking `target`
/// (N) with parameter `alpha` (1/s).
pub fn response(initial: &CddsState, alpha: f64, target: f64, t: f64) -> CddsState {
    let c1 = initial.force - target;
    let c2 = initial.force_rate + alpha * c1;
    let decay = (-alpha * t).exp();
    CddsState {
        force: target + (c1 + c2 * t) * decay,
        force_rate: (c2 - alpha * c1 - alpha * c2 * t) * decay,
    }
}

/// Exact discrete-time matrices `(A, b)` over `dt` (s): `x⁺ = A x + b F*`.
pub fn discrete_matrices(alpha: f64, dt: f64) -> (Matrix2<f64>, Vector2<f64>) {
    let decay = (-alpha * dt).exp();
    let a = Matrix2::new(
        (1.0 + alpha * dt) * decay,
        dt * decay,
        -alpha * alpha * dt * decay,
        (1.0 - alpha * dt) * decay,
    );
    let b = Vector2::new(1.0 - (1.0 + alpha * dt) * decay, alpha * alpha * dt * decay);
    (a, b)
}

/// One exact step of length `dt` (s) from `x` (same as [`response`]).
pub fn step(x: &CddsState, alpha: f64, target: f64, dt: f64) -> CddsState {
    let (a, b) = discrete_matrices(alpha, dt);
    let next = a * Vector2::new(x.force, x.force_rate) + b * target;
    CddsState::new(next.x, next.y)
}

/// Settling time of the paper's Remark 4, `3/α` (s): the error envelope
/// `e^{−αt}` falls below 5 % (`e^{−3} ≈ 0.0498`).
pub fn settling_time_envelope(alpha: f64) -> f64 {
    3.0 / alpha
}

/// Exact settling time (s) of the response from rest: the time after which
/// `|F − F*| ≤ tolerance · |F*|`, i.e. the root `u > 1` of
/// `(1 + u) e^{−u} = tolerance`, divided by `α`. 4.744/α for 5 %.
///
/// # Errors
/// [`ImpactError::ParameterOutOfRange`] for `tolerance ∉ (0, 1)`, or a
/// non-positive `alpha`.
pub fn settling_time(alpha: f64, tolerance: f64) -> Result<f64, ImpactError> {
    ensure_positive("alpha", alpha)?;
    if !(tolerance > 0.0 && tolerance < 1.0) {
        return Err(ImpactError::ParameterOutOfRange {
            name: "tolerance",
            value: tolerance,
            range: "(0, 1)",
        });
    }
    // (1 + u) e^{−u} decreases on u > 0 from 1; Newton from the right of the root.
    let mut u = 1.0 - tolerance.ln() + 2.0;
    for _ in 0..100 {
        let g = (1.0 + u) * (-u).exp() - tolerance;
        let dg = -u * (-u).exp();
        let next = u - g / dg;
        if (next - u).abs() < 1e-14 * u {
            u = next;
            break;
        }
        u = next.max(1e-6);
    }
    Ok(u / alpha)
}

/// One control mode of the two-mode force profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ForceMode {
    /// cd-DS parameter `α`, 1/s (> 0).
    pub alpha: f64,
    /// Target force `F_{M^c}` of the mode, N.
    pub target: f64,
}

/// Contact force through an impact: soft compression mode (`M^c = −1`) from
/// rest at contact onset until `switch_time`, then stiff restitution mode
/// (`M^c = +1`) continuing from the reached state (eq. 27).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwoModeProfile {
    soft: ForceMode,
    stiff: ForceMode,
    switch_time: f64,
    at_switch: CddsState,
}

impl TwoModeProfile {
    /// A profile with soft mode `soft`, stiff mode `stiff` and the switch
    /// after `switch_time` seconds (≥ 0).
    ///
    /// # Errors
    /// Non-positive `α`, non-finite targets or a negative switch time.
    pub fn new(soft: ForceMode, stiff: ForceMode, switch_time: f64) -> Result<Self, ImpactError> {
        ensure_positive("soft alpha", soft.alpha)?;
        ensure_positive("stiff alpha", stiff.alpha)?;
        ensure_finite("soft target", soft.target)?;
        ensure_finite("stiff target", stiff.target)?;
        ensure_finite("switch time", switch_time)?;
        if switch_time < 0.0 {
            return Err(ImpactError::ParameterOutOfRange {
                name: "switch time",
                value: switch_time,
                range: ">= 0",
            });
        }
        let at_switch = response(&CddsState::default(), soft.alpha, soft.target, switch_time);
        Ok(Self {
            soft,
            stiff,
            switch_time,
            at_switch,
        })
    }

    /// The soft (compression) mode.
    pub fn soft(&self) -> ForceMode {
        self.soft
    }

    /// The stiff (restitution) mode.
    pub fn stiff(&self) -> ForceMode {
        self.stiff
    }

    /// Time of the mode switch after contact onset, s.
    pub fn switch_time(&self) -> f64 {
        self.switch_time
    }

    /// State at time `t` (s) after contact onset; `t < 0` gives rest.
    pub fn state(&self, t: f64) -> CddsState {
        if t <= 0.0 {
            CddsState::default()
        } else if t <= self.switch_time {
            response(&CddsState::default(), self.soft.alpha, self.soft.target, t)
        } else {
            response(
                &self.at_switch,
                self.stiff.alpha,
                self.stiff.target,
                t - self.switch_time,
            )
        }
    }

    /// True when the stiff mode overshoots its target:
    /// `Ḟ(T_s) > α_r (F_r − F(T_s))` with `F(T_s) < F_r` (or undershoots the
    /// mirrored way when `F(T_s) > F_r`).
    pub fn overshoots(&self) -> bool {
        let c1 = self.at_switch.force - self.stiff.target;
        let c2 = self.at_switch.force_rate + self.stiff.alpha * c1;
        // F − F* = (c₁ + c₂ t) e^{−αt} changes sign for some t > 0 iff c₁c₂ < 0.
        c1 * c2 < 0.0
    }

    /// Normal impulse transmitted up to time `t` (N s), `∫₀ᵗ F dt`.
    pub fn impulse(&self, t: f64) -> f64 {
        let soft_end = t.clamp(0.0, self.switch_time);
        let mut total = mode_impulse(&CddsState::default(), self.soft, soft_end);
        if t > self.switch_time {
            total += mode_impulse(&self.at_switch, self.stiff, t - self.switch_time);
        }
        total
    }
}

/// `∫₀ᵗ F dt` of the closed-form response from `initial`.
fn mode_impulse(initial: &CddsState, mode: ForceMode, t: f64) -> f64 {
    // ∫ (c₁ + c₂ s) e^{−αs} ds = c₁(1 − e^{−αt})/α + c₂(1 − (1 + αt)e^{−αt})/α².
    let a = mode.alpha;
    let c1 = initial.force - mode.target;
    let c2 = initial.force_rate + a * c1;
    let decay = (-a * t).exp();
    mode.target * t + c1 * (1.0 - decay) / a + c2 * (1.0 - (1.0 + a * t) * decay) / (a * a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn closed_form_solves_the_ode() {
        let x0 = CddsState::new(3.0, -20.0);
        let (alpha, target) = (7.0, 40.0);
        for t in [0.01, 0.05, 0.3, 1.0] {
            let x = response(&x0, alpha, target, t);
            let h = 1e-6;
            let xp = response(&x0, alpha, target, t + h);
            let xm = response(&x0, alpha, target, t - h);
            let dt = 2.0 * h;
            let d = derivative(&x, alpha, target);
            assert_relative_eq!(
                (xp.force - xm.force) / dt,
                d.force,
                max_relative = 1e-5,
                epsilon = 1e-6
            );
            assert_relative_eq!(
                (xp.force_rate - xm.force_rate) / dt,
                d.force_rate,
                max_relative = 1e-4,
                epsilon = 1e-4
            );
        }
        assert_relative_eq!(response(&x0, alpha, target, 0.0).force, 3.0);
        assert_relative_eq!(response(&x0, alpha, target, 0.0).force_rate, -20.0);
    }

    #[test]
    fn discrete_steps_compose_to_the_closed_form() {
        let x0 = CddsState::new(1.0, 5.0);
        let (alpha, target, dt) = (12.0, 25.0, 0.01);
        let mut x = x0;
        for _ in 0..50 {
            x = step(&x, alpha, target, dt);
        }
        let exact = response(&x0, alpha, target, 0.5);
        assert_relative_eq!(x.force, exact.force, max_relative = 1e-12);
        assert_relative_eq!(
            x.force_rate,
            exact.force_rate,
            max_relative = 1e-9,
            epsilon = 1e-9
        );
    }

    #[test]
    fn stiffness_alpha_conversion_round_trips() {
        let alpha = alpha_from_stiffness(2500.0, 4.0).unwrap();
        assert_relative_eq!(alpha, 25.0);
        assert_relative_eq!(stiffness_from_alpha(alpha, 4.0).unwrap(), 2500.0);
        assert_relative_eq!(
            damping_from_alpha(alpha, 4.0).unwrap(),
            2.0 * (4.0_f64 * 2500.0).sqrt()
        );
        assert!(alpha_from_stiffness(-1.0, 1.0).is_err());
        assert!(stiffness_from_alpha(1.0, 0.0).is_err());
    }

    #[test]
    fn settling_times() {
        assert_relative_eq!(
            settling_time(1.0, 0.05).unwrap(),
            4.743_864_518_2,
            max_relative = 1e-9
        );
        assert_relative_eq!(settling_time_envelope(10.0), 0.3);
        assert!(settling_time(1.0, 1.5).is_err());
    }

    #[test]
    fn two_mode_profile_is_continuous_and_integrates() {
        let p = TwoModeProfile::new(
            ForceMode {
                alpha: 8.0,
                target: 10.0,
            },
            ForceMode {
                alpha: 30.0,
                target: 60.0,
            },
            0.2,
        )
        .unwrap();
        let before = p.state(0.2 - 1e-12);
        let after = p.state(0.2 + 1e-12);
        assert_relative_eq!(before.force, after.force, epsilon = 1e-9);
        assert_relative_eq!(before.force_rate, after.force_rate, epsilon = 1e-7);
        // Trapezoid check of the impulse integral.
        let n = 20_000;
        let t_end = 0.6;
        let h = t_end / n as f64;
        let trap: f64 = (0..n)
            .map(|i| 0.5 * h * (p.state(i as f64 * h).force + p.state((i + 1) as f64 * h).force))
            .sum();
        assert_relative_eq!(p.impulse(t_end), trap, max_relative = 1e-7);
        assert!(!p.overshoots());
        let fast_soft = TwoModeProfile::new(
            ForceMode {
                alpha: 50.0,
                target: 100.0,
            },
            ForceMode {
                alpha: 1.0,
                target: 110.0,
            },
            0.03,
        )
        .unwrap();
        assert!(fast_soft.overshoots());
        assert!(TwoModeProfile::new(
            ForceMode {
                alpha: 0.0,
                target: 1.0
            },
            ForceMode {
                alpha: 1.0,
                target: 1.0
            },
            0.1
        )
        .is_err());
    }
}
