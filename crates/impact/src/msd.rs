//! Mass-spring-damper contact model (paper eqs. 6–8, Fig. 5).
//!
//! The interaction along the contact normal is `M Δẍ + B Δẋ + K Δx = F`
//! (eq. 6), here hit at `t = 0` with penetration velocity `Δẋ(0) = v₀ > 0`
//! from `Δx(0) = 0`. With `ω_n = √(K/M)` and `ζ = B/(2√(MK))`:
//!
//! * under-damped (`ζ < 1`, `ω_d = ω_n √(1 − ζ²)`):
//!   `Δx = (v₀/ω_d) e^{−ζω_n t} sin ω_d t`;
//! * critically damped (`ζ = 1`, `B = 2√(MK)`, the paper's choice, eq. 7):
//!   `Δx = v₀ t e^{−ω_n t}`;
//! * over-damped (`ζ > 1`, `r₁,₂ = −ω_n(ζ ∓ √(ζ² − 1))`):
//!   `Δx = v₀ (e^{r₁t} − e^{r₂t}) / (r₁ − r₂)`.
//!
//! The contact is unilateral: it can only push, so the impact ends when the
//! contact force `F = K Δx + B Δẋ` returns to zero, at
//!
//! * `t_c = 2 acos(ζ)/ω_d = (π − 2 asin ζ)/ω_d` (`ζ < 1`), `t_c = 2/ω_n` (`ζ = 1`),
//!   `t_c = ln((ζ + s)/(ζ − s))/(ω_n s)` with `s = √(ζ² − 1)` (`ζ > 1`).
//!
//! The kinematic coefficient of restitution `e = −Δẋ(t_c)/v₀` depends on `ζ`
//! only: `e = exp(−ζ(π − 2 asin ζ)/√(1 − ζ²))` for `ζ < 1` and `e = e⁻² ≈ 0.135`
//! at critical damping; it decreases monotonically from 1 (`ζ = 0`) towards 0.
//! `K` and `M` set only the time scale: `t_c ∝ 1/ω_n`. The energy dissipated
//! by the damper (eq. 8), `E_d = ∫₀^{t_c} B Δẋ² dt`, equals
//! `½Mv₀² − ½MΔẋ(t_c)² − ½KΔx(t_c)²`; the last term is the energy still in the
//! spring when the bodies separate.

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, ensure_positive, ImpactError};

/// `|ζ − 1|` below which the critically damped formulas are used.
const CRITICAL_BAND: f64 = 1e-8;

/// A mass-spring-damper along the contact normal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MassSpringDamper {
    mass: f64,
    stiffness: f64,
    damping: f64,
}

/// Summary of one impact of a [`MassSpringDamper`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct MsdImpact {
    /// Time from first contact until the contact force returns to zero, s.
    pub duration: f64,
    /// Kinematic coefficient of restitution `−Δẋ(t_c)/v₀`.
    pub restitution: f64,
    /// Largest contact force during the impact, N.
    pub max_force: f64,
    /// Largest penetration `Δx`, m.
    pub max_compression: f64,
    /// Energy dissipated by the damper until separation (eq. 8), J.
    pub dissipated_energy: f64,
    /// Energy left in the spring at separation, J.
    pub spring_energy_at_separation: f64,
}

impl MassSpringDamper {
    /// A system with mass `mass` (kg, > 0), stiffness `stiffness` (N/m, > 0)
    /// and damping `damping` (N s/m, ≥ 0).
    ///
    /// # Errors
    /// [`ImpactError::NonPositiveParameter`], [`ImpactError::NotFinite`] or
    /// [`ImpactError::ParameterOutOfRange`] (negative damping).
    pub fn new(mass: f64, stiffness: f64, damping: f64) -> Result<Self, ImpactError> {
        ensure_positive("mass", mass)?;
        ensure_positive("stiffness", stiffness)?;
        ensure_finite("damping", damping)?;
        if damping < 0.0 {
            return Err(ImpactError::ParameterOutOfRange {
                name: "damping",
                value: damping,
                range: ">= 0",
            });
        }
        Ok(Self {
            mass,
            stiffness,
            damping,
        })
    }

    /// The critically damped system of the paper, `B = 2√(MK)`.
    ///
    /// # Errors
    /// As [`MassSpringDamper::new`].
    pub fn critically_damped(mass: f64, stiffness: f64) -> Result<Self, ImpactError> {
        ensure_positive("mass", mass)?;
        ensure_positive("stiffness", stiffness)?;
        Self::new(mass, stiffness, critical_damping(mass, stiffness))
    }

    /// The system with mass `mass`, stiffness `stiffness` and the damping that
    /// gives coefficient of restitution `e ∈ (0, 1]`.
    ///
    /// # Errors
    /// As [`MassSpringDamper::new`], plus [`ImpactError::ParameterOutOfRange`]
    /// for `e` outside `(0, 1]`.
    pub fn with_restitution(mass: f64, stiffness: f64, e: f64) -> Result<Self, ImpactError> {
        let zeta = damping_ratio_for_restitution(e)?;
        ensure_positive("mass", mass)?;
        ensure_positive("stiffness", stiffness)?;
        Self::new(mass, stiffness, zeta * critical_damping(mass, stiffness))
    }

    /// Mass `M`, kg.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Stiffness `K`, N/m.
    pub fn stiffness(&self) -> f64 {
        self.stiffness
    }

    /// Damping `B`, N s/m.
    pub fn damping(&self) -> f64 {
        self.damping
    }

    /// Natural frequency `ω_n = √(K/M)`, rad/s (the cd-DS `α`).
    pub fn natural_frequency(&self) -> f64 {
        (self.stiffness / self.mass).sqrt()
    }

    /// Damping ratio `ζ = B / (2√(MK))`.
    pub fn damping_ratio(&self) -> f64 {
        self.damping / critical_damping(self.mass, self.stiffness)
    }

    /// Penetration `Δx(t)` and its rate `Δẋ(t)` (m, m/s) for an impact with
    /// penetration velocity `v0` (m/s) at `t = 0`, ignoring separation.
    pub fn response(&self, v0: f64, t: f64) -> (f64, f64) {
        let wn = self.natural_frequency();
        let zeta = self.damping_ratio();
        if (zeta - 1.0).abs() < CRITICAL_BAND {
            let decay = (-wn * t).exp();
            (v0 * t * decay, v0 * (1.0 - wn * t) * decay)
        } else if zeta < 1.0 {
            let wd = wn * ((1.0 - zeta) * (1.0 + zeta)).sqrt();
            let decay = (-zeta * wn * t).exp();
            let (s, c) = (wd * t).sin_cos();
            (v0 / wd * decay * s, v0 * decay * (c - zeta * wn / wd * s))
        } else {
            let s = ((zeta - 1.0) * (zeta + 1.0)).sqrt();
            let (r1, r2) = (-wn * (zeta - s), -wn * (zeta + s));
            let (e1, e2) = ((r1 * t).exp(), (r2 * t).exp());
            let scale = v0 / (r1 - r2);
            (scale * (e1 - e2), scale * (r1 * e1 - r2 * e2))
        }
    }

    /// Contact force `K Δx + B Δẋ` (N) at time `t` (no separation).
    pub fn force(&self, v0: f64, t: f64) -> f64 {
        let (x, xd) = self.response(v0, t);
        self.stiffness * x + self.damping * xd
    }

    /// Impact duration `t_c` (s): first time after contact at which the
    /// contact force returns to zero. Independent of the impact velocity.
    pub fn impact_duration(&self) -> f64 {
        let wn = self.natural_frequency();
        let zeta = self.damping_ratio();
        if (zeta - 1.0).abs() < CRITICAL_BAND {
            2.0 / wn
        } else if zeta < 1.0 {
            // π − 2 asin ζ = 2 acos ζ; (1 − ζ)(1 + ζ) keeps precision near ζ = 1.
            2.0 * zeta.acos() / (wn * ((1.0 - zeta) * (1.0 + zeta)).sqrt())
        } else {
            let s = ((zeta - 1.0) * (zeta + 1.0)).sqrt();
            ((zeta + s) / (zeta - s)).ln() / (wn * s)
        }
    }

    /// The impact with penetration velocity `v0` (m/s, > 0).
    ///
    /// # Errors
    /// [`ImpactError::NonPositiveParameter`] for `v0 ≤ 0` or not finite.
    pub fn impact(&self, v0: f64) -> Result<MsdImpact, ImpactError> {
        ensure_positive("impact velocity", v0)?;
        let tc = self.impact_duration();
        let (xc, xdc) = self.response(v0, tc);
        // The force peaks where its rate vanishes; sample then refine by
        // golden-section search on the unimodal force pulse.
        let max_force = maximise(|t| self.force(v0, t), 0.0, tc);
        // Compression peaks where Δẋ = 0, i.e. at the maximum of Δx.
        let max_compression = maximise(|t| self.response(v0, t).0, 0.0, tc);
        let spring = 0.5 * self.stiffness * xc * xc;
        Ok(MsdImpact {
            duration: tc,
            restitution: -xdc / v0,
            max_force,
            max_compression,
            dissipated_energy: 0.5 * self.mass * (v0 * v0 - xdc * xdc) - spring,
            spring_energy_at_separation: spring,
        })
    }
}

/// Critical damping `B = 2√(MK)` (N s/m).
pub fn critical_damping(mass: f64, stiffness: f64) -> f64 {
    2.0 * (mass * stiffness).sqrt()
}

/// Coefficient of restitution of a unilateral mass-spring-damper contact with
/// damping ratio `zeta ≥ 0` (see the module docs).
pub fn restitution_for_damping_ratio(zeta: f64) -> f64 {
    if !zeta.is_finite() || zeta < 0.0 {
        return f64::NAN;
    }
    if zeta < 1.0 - CRITICAL_BAND {
        return (-2.0 * zeta * zeta.acos() / ((1.0 - zeta) * (1.0 + zeta)).sqrt()).exp();
    }
    // Unit system: only ζ matters.
    let m = MassSpringDamper {
        mass: 1.0,
        stiffness: 1.0,
        damping: 2.0 * zeta,
    };
    let (_, xd) = m.response(1.0, m.impact_duration());
    -xd
}

/// The damping ratio `ζ` whose unilateral impact has restitution `e ∈ (0, 1]`
/// (inverse of [`restitution_for_damping_ratio`], by bisection to 1e-12).
///
/// # Errors
/// [`ImpactError::ParameterOutOfRange`] for `e ∉ (0, 1]`.
pub fn damping_ratio_for_restitution(e: f64) -> Result<f64, ImpactError> {
    if !(e > 0.0 && e <= 1.0) {
        return Err(ImpactError::ParameterOutOfRange {
            name: "restitution",
            value: e,
            range: "(0, 1]",
        });
    }
    if e == 1.0 {
        return Ok(0.0);
    }
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    while restitution_for_damping_ratio(hi) > e {
        hi *= 2.0;
        if hi > 1e12 {
            return Ok(hi);
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if restitution_for_damping_ratio(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 * hi.max(1.0) {
            break;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// Golden-section maximisation of a unimodal `f` on `[a, b]`.
fn maximise(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let g = 0.5 * (5.0_f64.sqrt() - 1.0);
    let (mut a, mut b) = (a, b);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..100 {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
        if (b - a).abs() < 1e-13 * b.abs().max(1e-300) {
            break;
        }
    }
    fc.max(fd)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn critical_damping_closed_forms() {
        let m = MassSpringDamper::critically_damped(2.0, 800.0).unwrap();
        let wn = 20.0;
        assert_relative_eq!(m.damping(), 2.0 * (1600.0_f64).sqrt());
        assert_relative_eq!(m.impact_duration(), 2.0 / wn, epsilon = 1e-15);
        let imp = m.impact(1.5).unwrap();
        assert_relative_eq!(imp.restitution, (-2.0_f64).exp(), epsilon = 1e-12);
        // E_d = M v0² (1/2 − 2.5 e⁻⁴) for the critically damped contact.
        assert_relative_eq!(
            imp.dissipated_energy,
            2.0 * 2.25 * (0.5 - 2.5 * (-4.0_f64).exp()),
            epsilon = 1e-12
        );
        // Peak compression at t = 1/ω_n: v0/(ω_n e).
        assert_relative_eq!(
            imp.max_compression,
            1.5 / (wn * 1.0_f64.exp()),
            epsilon = 1e-9
        );
    }

    #[test]
    fn dissipated_energy_is_the_damper_integral() {
        for zeta in [0.1, 0.5, 1.0, 2.0] {
            let m = MassSpringDamper::new(1.5, 400.0, zeta * critical_damping(1.5, 400.0)).unwrap();
            let imp = m.impact(0.8).unwrap();
            // Composite Simpson of ∫ B ẋ² dt (eq. 8).
            let n = 4000;
            let h = imp.duration / n as f64;
            let mut sum = 0.0;
            for i in 0..=n {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let xd = m.response(0.8, i as f64 * h).1;
                sum += w * m.damping() * xd * xd;
            }
            assert_relative_eq!(imp.dissipated_energy, sum * h / 3.0, max_relative = 1e-9);
            // The force really vanishes at the end of the impact.
            assert!(m.force(0.8, imp.duration).abs() < 1e-9 * imp.max_force);
        }
    }

    #[test]
    fn restitution_falls_with_damping_and_inverts() {
        let mut last = 1.0 + 1e-12;
        for i in 0..60 {
            let zeta = 0.05 * i as f64;
            let e = restitution_for_damping_ratio(zeta);
            assert!(e < last, "e({zeta}) = {e} not below {last}");
            last = e;
        }
        for e in [0.9, 0.5, 0.2, 0.1, 0.05] {
            let zeta = damping_ratio_for_restitution(e).unwrap();
            assert_relative_eq!(restitution_for_damping_ratio(zeta), e, max_relative = 1e-9);
            let m = MassSpringDamper::with_restitution(3.0, 1000.0, e).unwrap();
            assert_relative_eq!(m.impact(2.0).unwrap().restitution, e, max_relative = 1e-9);
        }
        assert_relative_eq!(
            damping_ratio_for_restitution((-2.0_f64).exp()).unwrap(),
            1.0,
            max_relative = 1e-6
        );
        assert!(damping_ratio_for_restitution(0.0).is_err());
        assert!(damping_ratio_for_restitution(1.5).is_err());
    }

    #[test]
    fn regimes_join_continuously_at_critical_damping() {
        let below = MassSpringDamper::new(1.0, 100.0, (1.0 - 1e-6) * 20.0).unwrap();
        let at = MassSpringDamper::critically_damped(1.0, 100.0).unwrap();
        let above = MassSpringDamper::new(1.0, 100.0, (1.0 + 1e-6) * 20.0).unwrap();
        for m in [below, above] {
            assert_relative_eq!(
                m.impact_duration(),
                at.impact_duration(),
                max_relative = 1e-5
            );
            assert_relative_eq!(
                m.impact(1.0).unwrap().restitution,
                (-2.0_f64).exp(),
                max_relative = 1e-5
            );
        }
    }

    #[test]
    fn bad_parameters_are_errors() {
        assert!(MassSpringDamper::new(0.0, 1.0, 1.0).is_err());
        assert!(MassSpringDamper::new(1.0, -1.0, 1.0).is_err());
        assert!(MassSpringDamper::new(1.0, 1.0, -1.0).is_err());
        assert!(MassSpringDamper::new(1.0, 1.0, f64::NAN).is_err());
        let m = MassSpringDamper::critically_damped(1.0, 1.0).unwrap();
        assert!(m.impact(0.0).is_err());
    }
}
