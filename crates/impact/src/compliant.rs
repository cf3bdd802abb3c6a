//! Energy-based 3D impact model with tangential compliance (Jia 2013;
//! paper Sec. III-B and Appendix A, eqs. 30–46).
//!
//! # Model
//! The contact is three virtual springs: a normal one (stiffness `K_n`) and two
//! tangential ones along `x̂ = t₁`, `ŷ = t₂` (stiffness `K_t`), with
//! `η₀² = K_n / K_t`. Their energies are `E_z` and `E_x`, `E_y` (eq. 34). The
//! relative contact velocity is linear in the accumulated impulse,
//! `v(Λ) = v⁻ + K Λ` (collision matrix `K`, contact frame). With the normal
//! impulse `Λ_z` as the independent variable (eqs. 35–38):
//!
//! ```text
//! dE_z/dΛ_z = −v_z                                  (38)
//! dΛ_x/dΛ_z = −σ_x/η · √(E_x/E_z)   (and y alike)     (36–37)
//! ```
//!
//! and the tangential spring deformation rate `ḋ = (u̇, ẇ)` is
//! * stick (`E_x + E_y < μ²η²E_z`, eq. 40): `ḋ = v_t`;
//! * slip (on the cone): `ḋ = μη² E_z' d̂ + (E₂ − d̂d̂ᵀ) v_t`, the vector form of
//!   eqs. 41–42 (the deformation grows with the cone and turns with the
//!   tangential velocity's component across it).
//!
//! Stick switches to slip when `E_x + E_y` reaches `μ²η²E_z`; slip switches to
//! stick when the sliding velocity `v_t − ḋ = (d̂·v_t − μη²E_z') d̂` reaches
//! zero. Compression ends when `v_z = 0`; there the normal stiffness becomes
//! `K_n/e²`, so `E_z ← e²E_z`, `η = η₀/e` (energetic restitution), and the
//! impact ends when `E_z` returns to zero. Energy left in the tangential
//! springs at that instant is lost. Post-impact velocities follow eq. 46.
//!
//! # Numerical scheme
//! The right-hand sides in `Λ_z` carry a factor `1/√E_z`, singular at the
//! first and last instant of the impact. We therefore advance `Λ_z` with steps
//! proportional to `√E_z`: with `y = √E_z` and `a = (√E_x σ_x, √E_y σ_y)`
//! (so `|a|² = E_x + E_y`) and a parameter `θ` with `dΛ_z = y dθ`
//! (a Sundman reparametrisation, proportional to time) the equations become
//!
//! ```text
//! dΛ_z/dθ = y         dy/dθ = −v_z / 2
//! dΛ_t/dθ = −a / η    da/dθ = ḋ / (2η)
//! ```
//!
//! which are regular everywhere (and linear while sticking).
//!
//! *Sticking*: the six equations are integrated by classical fourth-order
//! Runge–Kutta with a fixed step `h = (π/2)/(ω N)`, where
//! `ω = √(λ_max(K)/2) · max(1, 1/η₀)` is the fastest spring frequency in `θ`
//! and `N` = [`CompliantSettings::steps_per_quarter_period`]; a quarter period
//! is the length of a decoupled compression, so `N` is about the number of
//! steps per compression.
//!
//! *Slipping*: `a` is algebraic, `a = μηy d̂`. Its direction obeys
//! `dd̂/dθ = (I − d̂d̂ᵀ) v_t / (2η|a|)`, i.e. `dδ/dθ = −k sin δ − ψ'` for
//! the angle `δ` between `d̂` and `v_t` (direction `ψ`), with relaxation rate
//! `k = |v_t|/(2η|a|)`. Where `k h ≤ 2` (at the step start) `d̂` is a
//! fifth Runge–Kutta state (renormalised at each stage), so the step stays
//! fourth order while the slip direction turns. Where `k h > 2` the equation
//! is stiff (small deformation, fast sliding; explicit integration explodes),
//! and each stage takes `d̂` from the closed-form relaxation
//! `δ = 2 atan(tan(δ₀/2) e^{−x}) − Δψ (1 − e^{−x})/x`, `x = ∫k dθ`
//! (trapezoid), `Δψ` the turn of `v_t` since the step start, which is exact
//! without turning and for small `δ` under uniform turning, and tends to the
//! frozen direction (`k → 0`) and the quasi-steady lag `δ = −ψ'/k`
//! (`k → ∞`); `Λ_z`, `y`, `Λ_t` advance by the same Runge–Kutta step.
//! The stiff steps occur only near the ends of the impact (`y → 0`) and for
//! very fast sliding, where the lag `ψ'/k` itself is small.
//!
//! *Switches* (stick↔slip, compression→restitution, end of impact) are
//! located to round-off: when a step crosses an event function, the crossing
//! sub-step is found by the Illinois (modified regula falsi) method on the
//! one-step map and the integration restarts there in the new regime.
//!
//! Accuracy (relative change of the impulse when `h` is halved, measured):
//! for the Fig. 8 cases ≤ 1e-7 at `N = 16` and ≤ 1e-8 at `N = 32` (fourth
//! order). Over 5000 random 3D collisions (turning slip directions included)
//! at the default `N = 32`: 5e-9 (median), 5.8e-7 (99th percentile), 4.9e-6
//! (worst); at `N = 16`: 7e-8, 3.6e-6, 2.4e-5, median observed order 3.9.
//! See the `convergence` integration test.

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::ImpactError;
use crate::kinematics::CollisionKinematics;
use crate::material::ContactMaterial;
use crate::outcome::{ImpactOutcome, ImpactPhase, ImpactTrace, ModelKind, SlipMode, TracePoint};

/// Numerical settings of the compliant model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct CompliantSettings {
    /// Runge–Kutta steps per quarter period of the fastest virtual spring
    /// (≈ steps per compression phase). ≥ 4. Default 32, at which halving the
    /// step changes the impulse by 5e-9 relative (median over random 3D
    /// impacts; worst seen 4.9e-6). 16 halves the cost and still meets the
    /// 1e-4 criterion (median 7e-8, worst 2.4e-5).
    pub steps_per_quarter_period: usize,
    /// Upper bound on the number of steps (including event sub-steps) before
    /// [`ImpactError::StepLimit`]. Default 100 000.
    pub max_steps: usize,
    /// Record an [`ImpactTrace`] (one sample per step). Default `true`.
    pub record_trace: bool,
}

impl Default for CompliantSettings {
    fn default() -> Self {
        Self {
            steps_per_quarter_period: 32,
            max_steps: 100_000,
            record_trace: true,
        }
    }
}

impl CompliantSettings {
    /// The same settings with another step count per quarter period.
    #[must_use]
    pub fn with_steps_per_quarter_period(mut self, n: usize) -> Self {
        self.steps_per_quarter_period = n;
        self
    }

    /// The same settings with tracing switched on or off.
    #[must_use]
    pub fn with_trace(mut self, record: bool) -> Self {
        self.record_trace = record;
        self
    }

    /// Checks the ranges.
    ///
    /// # Errors
    /// [`ImpactError::ParameterOutOfRange`] for fewer than 4 steps per
    /// quarter period or a zero step budget.
    pub fn validate(&self) -> Result<(), ImpactError> {
        if self.steps_per_quarter_period < 4 {
            return Err(ImpactError::ParameterOutOfRange {
                name: "steps_per_quarter_period",
                value: self.steps_per_quarter_period as f64,
                range: ">= 4",
            });
        }
        if self.max_steps == 0 {
            return Err(ImpactError::ParameterOutOfRange {
                name: "max_steps",
                value: 0.0,
                range: ">= 1",
            });
        }
        Ok(())
    }
}

/// Integration state in the regularised variables.
#[derive(Debug, Clone, Copy, PartialEq)]
struct State {
    /// Accumulated impulse, contact frame `(x, y, z)`.
    lambda: Vector3<f64>,
    /// `√E_z`.
    y: f64,
    /// Signed square roots of the tangential spring energies.
    a: Vector2<f64>,
    /// Unit direction of `a` while slipping (there `a = μηy · dir`).
    dir: Vector2<f64>,
}

impl State {
    fn axpy(&self, h: f64, d: &State) -> State {
        State {
            lambda: self.lambda + d.lambda * h,
            y: self.y + d.y * h,
            a: self.a + d.a * h,
            dir: self.dir + d.dir * h,
        }
    }
}

/// How one step advances the slip direction.
#[derive(Debug, Clone, Copy)]
enum DirectionScheme {
    /// Not slipping (or frictionless): the direction is not a state.
    Frozen,
    /// Slipping with `k h ≤` [`EXPLICIT_RELAXATION_LIMIT`]: the direction is a
    /// Runge–Kutta state, `dd̂/dθ = (I − d̂d̂ᵀ) v_t / (2η|a|)`.
    Explicit,
    /// Slipping with a stiff direction: closed-form relaxation from the step start.
    Relaxed(SlipStart),
}

/// Largest `k h` (relaxation rate times step) at which the slip direction is
/// integrated explicitly; stiffer steps use the closed-form relaxation.
const EXPLICIT_RELAXATION_LIMIT: f64 = 2.0;

/// Slip-direction data at the start of a step (see `relaxed_direction`).
#[derive(Debug, Clone, Copy, Default)]
struct SlipStart {
    /// Relaxation rate at the step start.
    k0: f64,
    /// Unit tangential velocity at the step start, if non-zero.
    vhat0: Option<Vector2<f64>>,
    /// Angle from that velocity to the deformation direction.
    delta0: f64,
    /// Deformation direction at the step start.
    dir: Vector2<f64>,
}

/// The fixed data of one impact.
struct Problem {
    k: Matrix3<f64>,
    v0: Vector3<f64>,
    mu: f64,
    eta0: f64,
    e: f64,
}

/// Which regime the integration is in.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Regime {
    phase: ImpactPhase,
    mode: SlipMode,
}

/// The switches the integrator watches for.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Event {
    CompressionEnds,
    ImpactEnds,
    StartsSlipping,
    StartsSticking,
}

impl Problem {
    fn eta(&self, phase: ImpactPhase) -> f64 {
        match phase {
            ImpactPhase::Compression => self.eta0,
            ImpactPhase::Restitution => self.eta0 / self.e,
        }
    }

    fn velocity(&self, s: &State) -> Vector3<f64> {
        self.v0 + self.k * s.lambda
    }

    fn derivative(&self, s: &State, regime: Regime, scheme: &DirectionScheme) -> State {
        let v = self.velocity(s);
        let vt = Vector2::new(v.x, v.y);
        let eta = self.eta(regime.phase);
        let (a_dot, dir_dot) = match (regime.mode, scheme) {
            // Sticking: the springs absorb the whole tangential velocity.
            (SlipMode::Stick, _) => (vt / (2.0 * eta), Vector2::zeros()),
            // Slipping, non-stiff: the deformation turns with the across-cone
            // part of the tangential velocity; `a` itself is algebraic.
            (SlipMode::Slip, DirectionScheme::Explicit) => {
                let radius = self.cone_radius(s.y, regime.phase);
                let d = s.dir.try_normalize(1e-300).unwrap_or(s.dir);
                let across = vt - d * d.dot(&vt);
                let rate = if radius > 0.0 {
                    across / (2.0 * eta * radius)
                } else {
                    Vector2::zeros()
                };
                (Vector2::zeros(), rate)
            }
            // Slipping, stiff: `a` is algebraic (see `rk4`).
            (SlipMode::Slip, _) => (Vector2::zeros(), Vector2::zeros()),
        };
        let lt_dot = -s.a / eta;
        State {
            lambda: Vector3::new(lt_dot.x, lt_dot.y, s.y),
            y: -0.5 * v.z,
            a: a_dot,
            dir: dir_dot,
        }
    }

    /// The direction scheme of a step of length `h` from `s`.
    fn scheme(&self, s: &State, regime: Regime, h: f64) -> DirectionScheme {
        if regime.mode != SlipMode::Slip || self.mu <= 0.0 {
            return DirectionScheme::Frozen;
        }
        if self.relaxation_rate(s, regime.phase) * h <= EXPLICIT_RELAXATION_LIMIT {
            DirectionScheme::Explicit
        } else {
            DirectionScheme::Relaxed(self.slip_start(s, regime.phase))
        }
    }

    /// One classical Runge–Kutta step of length `h` with the direction scheme
    /// chosen for the full step (so that event location sees a smooth map).
    fn rk4(&self, s: &State, regime: Regime, scheme: &DirectionScheme, h: f64) -> State {
        // While slipping, `a` lies on the cone with the stage's direction.
        let on_cone = |st: &mut State, t: f64| match scheme {
            DirectionScheme::Frozen => {}
            DirectionScheme::Explicit => {
                st.dir = st.dir.try_normalize(1e-300).unwrap_or(s.dir);
                st.a = st.dir * self.cone_radius(st.y, regime.phase);
            }
            DirectionScheme::Relaxed(start) => {
                st.dir = self.relaxed_direction(start, st, t, regime.phase);
                st.a = st.dir * self.cone_radius(st.y, regime.phase);
            }
        };
        let stage = |t: f64, d: &State| {
            let mut st = s.axpy(t, d);
            on_cone(&mut st, t);
            st
        };
        let k1 = self.derivative(s, regime, scheme);
        let k2 = self.derivative(&stage(0.5 * h, &k1), regime, scheme);
        let k3 = self.derivative(&stage(0.5 * h, &k2), regime, scheme);
        let k4 = self.derivative(&stage(h, &k3), regime, scheme);
        let mut out = State {
            lambda: s.lambda
                + (k1.lambda + k2.lambda * 2.0 + k3.lambda * 2.0 + k4.lambda) * (h / 6.0),
            y: s.y + (k1.y + 2.0 * k2.y + 2.0 * k3.y + k4.y) * (h / 6.0),
            a: s.a + (k1.a + k2.a * 2.0 + k3.a * 2.0 + k4.a) * (h / 6.0),
            dir: s.dir + (k1.dir + k2.dir * 2.0 + k3.dir * 2.0 + k4.dir) * (h / 6.0),
        };
        on_cone(&mut out, h);
        if regime.mode == SlipMode::Slip && self.mu <= 0.0 {
            out.a = Vector2::zeros();
        }
        out
    }

    /// Cone radius `μηy` of `|a|`.
    fn cone_radius(&self, y: f64, phase: ImpactPhase) -> f64 {
        self.mu * self.eta(phase) * y.max(0.0)
    }

    /// Rate `k = |v_t| / (2η|a|)` at which the slip direction turns towards
    /// the tangential velocity (`dδ/dθ = −k sin δ` for the angle `δ` between
    /// them, the across-cone part of the slip law). Infinite at zero cone.
    fn relaxation_rate(&self, s: &State, phase: ImpactPhase) -> f64 {
        let v = self.velocity(s);
        let radius = 2.0 * self.eta(phase) * self.cone_radius(s.y, phase);
        if radius > 0.0 {
            Vector2::new(v.x, v.y).norm() / radius
        } else {
            f64::INFINITY
        }
    }

    /// Step-start quantities of the slip-direction relaxation.
    fn slip_start(&self, s: &State, phase: ImpactPhase) -> SlipStart {
        let v = self.velocity(s);
        let vt = Vector2::new(v.x, v.y);
        let speed = vt.norm();
        let vhat0 = (speed > 0.0).then(|| vt / speed);
        SlipStart {
            k0: self.relaxation_rate(s, phase),
            vhat0,
            delta0: vhat0.map_or(0.0, |u| signed_angle(&u, &s.dir)),
            dir: s.dir,
        }
    }

    /// Slip direction at `stage`, `t` after `start`. The angle `δ = φ − ψ`
    /// between the deformation direction `φ` and the tangential velocity
    /// direction `ψ` obeys `δ' = −k sin δ − ψ'`; over the (sub-)step we use
    /// `δ(t) = 2 atan(tan(δ₀/2) e^{−x}) − Δψ (1 − e^{−x'})/x'` with
    /// `x = ∫k dθ` (trapezoid), `x' = k(t) t` and `Δψ` the turn of the
    /// velocity: exact for a
    /// non-turning velocity, and for small `δ` with a uniformly turning one;
    /// it gives the frozen direction as `k → 0` and the quasi-steady lag
    /// `−ψ'/k` as `k → ∞`. (Explicit integration of this equation is unstable
    /// when `k h ≫ 1`: small deformation, fast sliding.)
    fn relaxed_direction(
        &self,
        start: &SlipStart,
        stage: &State,
        t: f64,
        phase: ImpactPhase,
    ) -> Vector2<f64> {
        let v = self.velocity(stage);
        let vt = Vector2::new(v.x, v.y);
        if vt.norm() == 0.0 || t <= 0.0 {
            return start.dir;
        }
        let vhat = vt / vt.norm();
        let (turn, delta0) = match start.vhat0 {
            Some(u) => (signed_angle(&u, &vhat), start.delta0),
            None => (0.0, signed_angle(&vhat, &start.dir)),
        };
        let k_stage = self.relaxation_rate(stage, phase);
        let x = 0.5 * t * (start.k0 + k_stage);
        // e^{−40} ≈ 4e−18: below that the memory of δ₀ is gone.
        let decay = if x < 40.0 { (-x).exp() } else { 0.0 };
        // The lag term uses the local rate, so that it tends to the local
        // quasi-steady lag −ψ'/k(t) in the stiff limit.
        let xl = t * k_stage;
        let phi1 = if !xl.is_finite() {
            0.0
        } else if xl > 40.0 {
            1.0 / xl
        } else if xl > 1e-12 {
            -(-xl).exp_m1() / xl
        } else {
            1.0
        };
        let delta = if turn.abs() <= std::f64::consts::FRAC_PI_2 {
            let relaxed = if decay == 0.0 {
                0.0
            } else {
                2.0 * ((0.5 * delta0).tan() * decay).atan()
            };
            relaxed - turn * phi1
        } else {
            // The velocity reversed through zero within the step: no steady
            // turning to lag behind, relax towards the new direction.
            2.0 * ((0.5 * wrap_angle(delta0 - turn)).tan() * decay).atan()
        };
        let (sn, cs) = delta.sin_cos();
        Vector2::new(cs * vhat.x - sn * vhat.y, sn * vhat.x + cs * vhat.y)
    }

    /// Puts `a` on the cone `|a| = μηy` keeping its direction (when
    /// slipping starts).
    fn project_on_cone(&self, s: &mut State, phase: ImpactPhase) {
        let norm = s.a.norm();
        if norm > 1e-300 {
            s.dir = s.a / norm;
        }
        s.a = s.dir * self.cone_radius(s.y, phase);
    }

    /// Sliding-speed indicator `d̂·v_t − μη²E_z'` (> 0 while slipping).
    fn slip_indicator(&self, s: &State, phase: ImpactPhase) -> f64 {
        let v = self.velocity(s);
        let eta = self.eta(phase);
        s.dir.dot(&Vector2::new(v.x, v.y)) + self.mu * eta * eta * v.z
    }

    /// Event functions, each positive while the current regime holds.
    fn event_value(&self, event: Event, s: &State, phase: ImpactPhase) -> f64 {
        match event {
            Event::CompressionEnds => -self.velocity(s).z,
            Event::ImpactEnds => s.y,
            Event::StartsSlipping => self.mu * self.eta(phase) * s.y - s.a.norm(),
            Event::StartsSticking => self.slip_indicator(s, phase),
        }
    }

    fn active_events(&self, regime: Regime) -> [Option<Event>; 2] {
        let phase_event = match regime.phase {
            ImpactPhase::Compression => Event::CompressionEnds,
            ImpactPhase::Restitution => Event::ImpactEnds,
        };
        let mode_event = if self.mu == 0.0 {
            None
        } else {
            Some(match regime.mode {
                SlipMode::Stick => Event::StartsSlipping,
                SlipMode::Slip => Event::StartsSticking,
            })
        };
        [Some(phase_event), mode_event]
    }

    /// Initial tangential mode: with both springs starting at zero, the
    /// contact sticks iff `|v_t| < μη₀²|v_z|` (the limit of eq. 40 as
    /// `Λ_z → 0`).
    fn initial_mode(&self) -> SlipMode {
        let vt = Vector2::new(self.v0.x, self.v0.y).norm();
        if self.mu > 0.0 && vt < self.mu * self.eta0 * self.eta0 * (-self.v0.z) {
            SlipMode::Stick
        } else {
            SlipMode::Slip
        }
    }

    /// Finds `τ ∈ (0, h]` with `g(rk4(s, τ)) = 0` given `g(s) > 0 ≥ g(rk4(s, h))`
    /// by the Illinois method.
    fn locate(&self, s: &State, regime: Regime, event: Event, h: f64, g0: f64, g1: f64) -> f64 {
        let scheme = self.scheme(s, regime, h);
        let (mut lo, mut hi) = (0.0_f64, h);
        let (mut glo, mut ghi) = (g0, g1);
        let mut side = 0_i8;
        let mut best = hi;
        for _ in 0..60 {
            let denom = glo - ghi;
            let mut t = if denom.abs() > 0.0 {
                lo + (hi - lo) * glo / denom
            } else {
                0.5 * (lo + hi)
            };
            if !(t > lo && t < hi) {
                t = 0.5 * (lo + hi);
            }
            let g = self.event_value(event, &self.rk4(s, regime, &scheme, t), regime.phase);
            if g > 0.0 {
                lo = t;
                glo = g;
                if side == -1 {
                    ghi *= 0.5;
                }
                side = -1;
            } else {
                hi = t;
                ghi = g;
                best = t;
                if side == 1 {
                    glo *= 0.5;
                }
                side = 1;
            }
            if hi - lo <= 1e-13 * h || g == 0.0 {
                break;
            }
        }
        best
    }
}

/// Solves one impact with the energy-based compliant model.
///
/// Returns the explicit no-impact outcome when `v_n ≥ 0`.
///
/// # Errors
/// Invalid `material` or `settings`, or [`ImpactError::StepLimit`] when the
/// impact does not finish within the step budget (e.g. a frictional jam).
pub fn solve_compliant(
    kin: &CollisionKinematics,
    material: &ContactMaterial,
    settings: &CompliantSettings,
) -> Result<ImpactOutcome, ImpactError> {
    material.validate()?;
    settings.validate()?;
    let v0 = kin.relative_contact_velocity();
    if v0.z >= 0.0 {
        return Ok(ImpactOutcome::no_impact(kin, ModelKind::Compliant));
    }
    let problem = Problem {
        k: kin.collision_matrix(),
        v0,
        mu: material.friction,
        eta0: material.stiffness_ratio,
        e: material.restitution,
    };
    let (lambda, trace) = integrate(&problem, settings)?;
    Ok(ImpactOutcome::from_contact_impulse(
        kin,
        lambda,
        ModelKind::Compliant,
        trace,
    ))
}

/// Signed angle from unit vector `from` to unit vector `to`, in (−π, π].
fn signed_angle(from: &Vector2<f64>, to: &Vector2<f64>) -> f64 {
    (from.x * to.y - from.y * to.x).atan2(from.dot(to))
}

/// Wraps an angle to (−π, π].
fn wrap_angle(a: f64) -> f64 {
    let w = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if w <= -std::f64::consts::PI {
        w + std::f64::consts::TAU
    } else {
        w
    }
}

/// Runs the integration; returns the final impulse (contact frame) and the trace.
fn integrate(
    p: &Problem,
    settings: &CompliantSettings,
) -> Result<(Vector3<f64>, Option<ImpactTrace>), ImpactError> {
    let lambda_max = p.k.symmetric_eigenvalues().max().max(f64::MIN_POSITIVE);
    let omega = (0.5 * lambda_max).sqrt() * (1.0 / p.eta0).max(1.0);
    let h = std::f64::consts::FRAC_PI_2 / omega / settings.steps_per_quarter_period as f64;

    let vt0 = Vector2::new(p.v0.x, p.v0.y);
    let mut s = State {
        lambda: Vector3::zeros(),
        y: 0.0,
        a: Vector2::zeros(),
        dir: if vt0.norm() > 0.0 {
            vt0.normalize()
        } else {
            Vector2::x()
        },
    };
    let mut regime = Regime {
        phase: ImpactPhase::Compression,
        mode: p.initial_mode(),
    };
    let mut trace = settings.record_trace.then(ImpactTrace::default);
    record(&mut trace, p, &s, regime);
    let mut zero_length_switches = 0_u32;

    for _ in 0..settings.max_steps {
        let scheme = p.scheme(&s, regime, h);
        let trial = p.rk4(&s, regime, &scheme, h);
        // Earliest event crossed within this step, if any.
        let mut earliest: Option<(f64, Event)> = None;
        for event in p.active_events(regime).into_iter().flatten() {
            let g1 = p.event_value(event, &trial, regime.phase);
            if g1 > 0.0 {
                continue;
            }
            let g0 = p.event_value(event, &s, regime.phase);
            let tau = if g0 > 0.0 {
                p.locate(&s, regime, event, h, g0, g1)
            } else if zero_length_switches < 2 {
                0.0
            } else {
                // Degenerate boundary (switching back and forth on the spot):
                // stay in the regime for this step.
                continue;
            };
            if earliest.is_none_or(|(t, _)| tau < t) {
                earliest = Some((tau, event));
            }
        }
        let Some((tau, event)) = earliest else {
            s = trial;
            zero_length_switches = 0;
            record(&mut trace, p, &s, regime);
            continue;
        };
        if tau > 0.0 {
            s = p.rk4(&s, regime, &scheme, tau);
            zero_length_switches = 0;
        } else {
            zero_length_switches += 1;
        }
        match event {
            Event::ImpactEnds => {
                tracing::trace!(lambda_z = s.lambda.z, "compliant impact finished");
                s.y = 0.0;
                record(&mut trace, p, &s, regime);
                return Ok((s.lambda, trace));
            }
            Event::CompressionEnds => {
                record(&mut trace, p, &s, regime);
                if p.e == 0.0 {
                    s.y = 0.0;
                    return Ok((s.lambda, trace));
                }
                regime.phase = ImpactPhase::Restitution;
                s.y *= p.e;
            }
            Event::StartsSlipping => {
                regime.mode = SlipMode::Slip;
                p.project_on_cone(&mut s, regime.phase);
            }
            Event::StartsSticking => regime.mode = SlipMode::Stick,
        }
        record(&mut trace, p, &s, regime);
    }
    tracing::debug!(
        max_steps = settings.max_steps,
        lambda_z = s.lambda.z,
        "compliant impact hit its step limit"
    );
    Err(ImpactError::StepLimit {
        max_steps: settings.max_steps,
    })
}

fn record(trace: &mut Option<ImpactTrace>, p: &Problem, s: &State, regime: Regime) {
    if let Some(t) = trace {
        let v = p.velocity(s);
        t.points.push(TracePoint {
            lambda_z: s.lambda.z,
            lambda_x: s.lambda.x,
            lambda_y: s.lambda.y,
            energy_z: s.y * s.y,
            energy_x: s.a.x * s.a.x,
            energy_y: s.a.y * s.a.y,
            contact_velocity: [v.x, v.y, v.z],
            mode: regime.mode,
            phase: regime.phase,
        });
    }
}
