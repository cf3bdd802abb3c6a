//! Capture: after first contact, the pads brake the measured object instead of
//! following the open-loop contact plan.
//!
//! The contact plan assumes the pads move with the object from the planned contact
//! time. On a fast object (the flying box) the pads cannot: they touch early, the
//! object loses much of its speed in the first milliseconds, and the plan's set points
//! then keep following the predicted, much faster path and drag the slowed object
//! along.
//!
//! With capture enabled, `delay_s` after the first touch the system replaces the plan
//! by a reference that brakes the measured object and holds its CoM:
//!
//! ```text
//! v_b  ← v_b + a_b(v_b) h,  a_b(v) = −v min(1/τ, a_max/|v|);  v_b ← v̂ when |v̂| < |v_b|
//! c_b  ← c_b + v_b h                            (CoM reference, from ĉ at the switch)
//! v_p  = v_b − ω̂ × R(ω̂ λ) (ĉ − p̄)_⊥ − k (ĉ − c_b)      (capped; p̄ the pads' mean)
//! p_k,ref ← p_k,ref + v_p h, within `max_lead_m` of pad k tangentially; along the
//!           face normal n_k on the measured face, `r` outside it
//! F_k  = N_k n_k + ½ m (a_b − g)_⊥n_k,   N_k = max(N_min, β |·|/μ)
//! ```
//!
//! `ĉ`, `R`, `v̂`, `ω̂` are the newest measured pose and the velocities fitted to the
//! motion-capture poses of the last `window_s`; `(·)_⊥` is the part across the line
//! through both pads. The braking velocity `v_b` never exceeds the object's own, so the
//! pads never push it ahead. Spherical pads cannot resist a rotation about the line
//! through the two contacts, and the grips end a few centimetres off the CoM after the
//! object has slid through the pads, so the object keeps swinging or spinning about
//! that line; the pads therefore carry the line around the CoM (`ω̂ × (ĉ − p̄)`, taken
//! `λ = swing_lead_s` ahead to make up for the fit's lag) so that the CoM stays on its
//! braking reference. The squeeze `N_k` is large enough that friction carries each
//! pad's share of the braking force and the weight with a margin `β`. The samples go
//! through the same indirect force-control set point as a plan sample
//! ([`super::setpoint_from_sample`]).

use std::collections::VecDeque;

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::error::{PipelineError, Result};
use crate::plan::{ContactMode, PlanSample};

/// Settings of the post-contact capture (see the module docs); in JSON, missing
/// fields keep their defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct CaptureSettings {
    /// Switch from the contact plan to the braking reference. Default false.
    pub enabled: bool,
    /// Time after the first touch at which the switch happens (s, > 0), so that the
    /// object's velocity is fitted to poses after the touch. Default 0.02.
    pub delay_s: f64,
    /// Braking deceleration `a_b` of the reference (m/s², > 0). Default 6: about what
    /// the iiwa's joint-acceleration limits give at the pads.
    pub deceleration_m_s2: f64,
    /// Smallest squeeze per pad `N_min` (N, ≥ 0). Default 150.
    pub min_squeeze_n: f64,
    /// Friction margin `β` (≥ 1): each pad squeezes at least `β` times the normal
    /// force its tangential share needs at the planner's friction coefficient.
    /// Default 2.
    pub friction_margin: f64,
    /// Commanded stiffness on every axis (N/m, > 0; clamped by the controller).
    /// Default 5000.
    pub stiffness_n_m: f64,
    /// Time constant `τ` of the braking once slower than `a_b τ` (s, > 0). Default 0.05.
    pub time_constant_s: f64,
    /// Span of the motion-capture poses the velocities are fitted to (s, > 0).
    /// Default 0.03.
    pub window_s: f64,
    /// Largest start speed of the reference (m/s, > 0): a faster fit is scaled down
    /// to it. Default 3.
    pub max_start_speed_m_s: f64,
    /// Whether the reference velocity drops to the object's measured one whenever that
    /// is slower, so that the pads never push the object ahead of its own motion
    /// (the object loses speed to friction faster than the reference brakes).
    /// Default true.
    pub follow_slower_object: bool,
    /// Hold the CoM on the braking reference while the object swings about the grip
    /// line: the pads' reference velocity is the braking one minus the object's velocity
    /// across the grip line relative to the pads (capped at `hold_com_max_m_s`), so that
    /// the pads carry the grip line around the CoM. Default true.
    pub hold_com: bool,
    /// Cap of that correction (m/s, > 0). Default 0.5.
    pub hold_com_max_m_s: f64,
    /// Gain of the CoM position hold of [`Self::hold_com`] (1/s, ≥ 0): the pads'
    /// reference velocity also gets minus this times the CoM's distance from its
    /// reference (the braking velocity integrated from the switch). Default 8.
    pub com_position_gain: f64,
    /// Cap of that correction (m/s, ≥ 0). Default 0.5.
    pub com_position_max_m_s: f64,
    /// Take the swing of [`Self::hold_com`] from the object's measured rotation,
    /// `ω × (c − p̄)`, instead of its differenced positions. Default true.
    pub swing_from_attitude: bool,
    /// How far ahead (s) that swing is taken (the lever rotated on by `ω lead`), to make
    /// up for the fit's lag (half the window) and the pads' (≥ 0). Default 0.03.
    pub swing_lead_s: f64,
    /// Largest tangential distance of a pad's reference from its grip point on the
    /// measured object (m, > 0), so that the reference cannot run off the object.
    /// Default 0.02.
    pub max_lead_m: f64,
}

impl Default for CaptureSettings {
    fn default() -> Self {
        Self {
            enabled: false,
            delay_s: 0.02,
            deceleration_m_s2: 6.0,
            min_squeeze_n: 150.0,
            friction_margin: 2.0,
            stiffness_n_m: 5000.0,
            time_constant_s: 0.05,
            window_s: 0.03,
            max_start_speed_m_s: 3.0,
            max_lead_m: 0.02,
            follow_slower_object: true,
            hold_com: true,
            hold_com_max_m_s: 0.5,
            com_position_gain: 8.0,
            com_position_max_m_s: 0.5,
            swing_from_attitude: true,
            swing_lead_s: 0.03,
        }
    }
}

impl CaptureSettings {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`PipelineError::InvalidSetting`] naming the bad field.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("capture.delay_s", self.delay_s),
            ("capture.deceleration_m_s2", self.deceleration_m_s2),
            ("capture.stiffness_n_m", self.stiffness_n_m),
            ("capture.time_constant_s", self.time_constant_s),
            ("capture.window_s", self.window_s),
            ("capture.max_start_speed_m_s", self.max_start_speed_m_s),
            ("capture.max_lead_m", self.max_lead_m),
            ("capture.hold_com_max_m_s", self.hold_com_max_m_s),
        ];
        for (name, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(PipelineError::setting(name, format!("{x} is not positive")));
            }
        }
        for (name, x) in [
            ("capture.swing_lead_s", self.swing_lead_s),
            ("capture.com_position_gain", self.com_position_gain),
            ("capture.com_position_max_m_s", self.com_position_max_m_s),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(PipelineError::setting(name, format!("{x} is not >= 0")));
            }
        }
        if !(self.min_squeeze_n.is_finite() && self.min_squeeze_n >= 0.0) {
            return Err(PipelineError::setting(
                "capture.min_squeeze_n",
                "must be >= 0",
            ));
        }
        if !(self.friction_margin.is_finite() && self.friction_margin >= 1.0) {
            return Err(PipelineError::setting(
                "capture.friction_margin",
                "must be >= 1",
            ));
        }
        Ok(())
    }
}

/// Least-squares velocity of timed positions (m/s); `None` for fewer than two
/// distinct times.
#[must_use]
pub fn fitted_velocity(samples: &[(f64, Vector3<f64>)]) -> Option<Vector3<f64>> {
    if samples.len() < 2 {
        return None;
    }
    let n = samples.len() as f64;
    let t_mean = samples.iter().map(|(t, _)| t).sum::<f64>() / n;
    let p_mean = samples.iter().fold(Vector3::zeros(), |a, (_, p)| a + p) / n;
    let (mut stt, mut stp) = (0.0, Vector3::zeros());
    for (t, p) in samples {
        let dt = t - t_mean;
        stt += dt * dt;
        stp += (p - p_mean) * dt;
    }
    (stt > 1e-12)
        .then(|| stp / stt)
        .filter(|v| v.iter().all(|x| x.is_finite()))
}

/// One arm's face: contact point and inward normal in the object's body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptureFace {
    /// Contact point, body frame from the CoM (m).
    pub point_body: Vector3<f64>,
    /// Inward face normal, body frame (unit).
    pub normal_body: Vector3<f64>,
}

/// The braking reference after the switch (see the module docs).
#[derive(Debug, Clone)]
pub struct Capture {
    settings: CaptureSettings,
    start_t: f64,
    last_t: f64,
    faces: [CaptureFace; 2],
    model: CaptureModel,
    reference: [Vector3<f64>; 2],
    /// The braking reference of the object's velocity.
    velocity: Vector3<f64>,
    /// The pads' reference velocity.
    pivot_velocity: Vector3<f64>,
    /// The CoM's reference position (the braking velocity integrated).
    com: Vector3<f64>,
}

/// Inputs of [`Capture::start`] that describe the object and the contact.
#[derive(Debug, Clone, Copy)]
pub struct CaptureModel {
    /// Object mass (kg).
    pub mass: f64,
    /// Friction coefficient pad/object the squeeze is sized for.
    pub friction: f64,
    /// Pad radius (m).
    pub pad_radius: f64,
    /// Gravity, world (m/s²).
    pub gravity: Vector3<f64>,
}

/// A measured object state the reference is locked to.
#[derive(Debug, Clone, Copy)]
pub struct MeasuredObject {
    /// CoM position (m, world).
    pub position: Vector3<f64>,
    /// Orientation.
    pub orientation: UnitQuaternion<f64>,
    /// CoM velocity (m/s, world).
    pub velocity: Vector3<f64>,
    /// Angular velocity (rad/s, world), if known.
    pub angular_velocity: Option<Vector3<f64>>,
}

impl Capture {
    /// Starts the reference at `t` with the pads' measured positions `pads` on the
    /// object measured as `object`.
    ///
    /// # Errors
    /// [`PipelineError::InvalidInput`] for non-finite data or a non-positive mass or
    /// friction.
    pub fn start(
        settings: CaptureSettings,
        t: f64,
        pads: [Vector3<f64>; 2],
        object: &MeasuredObject,
        faces: [CaptureFace; 2],
        model: CaptureModel,
    ) -> Result<Self> {
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !t.is_finite() || !pads.iter().all(finite) || !finite(&object.position) {
            return Err(PipelineError::input("capture", "non-finite start"));
        }
        if !(model.mass > 0.0 && model.friction > 0.0 && finite(&model.gravity)) {
            return Err(PipelineError::input("capture", "bad object model"));
        }
        let faces = faces.map(|f| CaptureFace {
            point_body: f.point_body,
            normal_body: f
                .normal_body
                .try_normalize(1e-12)
                .unwrap_or_else(Vector3::x),
        });
        let v0 = if finite(&object.velocity) {
            object.velocity
        } else {
            Vector3::zeros()
        };
        let speed = v0.norm();
        let velocity = if speed > settings.max_start_speed_m_s {
            v0 * (settings.max_start_speed_m_s / speed)
        } else {
            v0
        };
        Ok(Self {
            settings,
            start_t: t,
            last_t: t,
            faces,
            model,
            reference: pads,
            velocity,
            pivot_velocity: velocity,
            com: object.position,
        })
    }

    /// Start time of the reference (s).
    #[must_use]
    pub fn start_time(&self) -> f64 {
        self.start_t
    }

    /// The braking acceleration of the reference at object velocity `v`.
    fn braking(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let speed = v.norm();
        let s = &self.settings;
        if !speed.is_finite() || speed < 1e-12 {
            return Vector3::zeros();
        }
        -v * (1.0 / s.time_constant_s).min(s.deceleration_m_s2 / speed)
    }

    /// Advances the reference to `t` (integrating the braking velocity and keeping
    /// each pad's reference within `max_lead_m` of the pad's measured position
    /// `pads`, tangentially) and returns the plan-like samples of both pads at `t`
    /// and one step `dt` later.
    pub fn advance(
        &mut self,
        t: f64,
        dt: f64,
        object: &MeasuredObject,
        pads: &[Vector3<f64>; 2],
        pad_velocities: &[Vector3<f64>; 2],
    ) -> ([PlanSample; 2], [PlanSample; 2]) {
        let h = (t - self.last_t).max(0.0);
        if h > 0.0 && t.is_finite() {
            let a = self.braking(&self.velocity);
            let v_next = self.velocity + a * h;
            // Braking never reverses the motion.
            let braked = if v_next.dot(&self.velocity) > 0.0 {
                v_next
            } else {
                Vector3::zeros()
            };
            let braked = if self.settings.follow_slower_object
                && object.velocity.iter().all(|x| x.is_finite())
                && object.velocity.norm() < braked.norm()
            {
                object.velocity
            } else {
                braked
            };
            self.velocity = braked;
            let across = Self::across_grip(object, pads, pad_velocities);
            // The swing from the attitude (less noisy than differenced positions).
            let across = match (self.settings.swing_from_attitude, object.angular_velocity) {
                (true, Some(w)) => {
                    Self::rotation_across_grip(object, pads, &w, self.settings.swing_lead_s)
                }
                _ => across,
            };
            self.com += self.velocity * h;
            self.pivot_velocity = if self.settings.hold_com {
                let norm = across.norm();
                let cap = self.settings.hold_com_max_m_s;
                let across = if norm > cap {
                    across * (cap / norm)
                } else {
                    across
                };
                let drift = (object.position - self.com) * self.settings.com_position_gain;
                let norm = drift.norm();
                let cap = self.settings.com_position_max_m_s;
                let drift = if norm > cap {
                    drift * (cap / norm)
                } else {
                    drift
                };
                self.velocity - across - drift
            } else {
                self.velocity
            };
            for r in &mut self.reference {
                *r += self.pivot_velocity * h;
            }
            self.last_t = t;
        }
        let q = &object.orientation;
        for (k, r) in self.reference.iter_mut().enumerate() {
            let grip = pads[k];
            let n = q * self.faces[k].normal_body;
            let d = *r - grip;
            let d = d - n * n.dot(&d);
            let lead = d.norm();
            if lead > self.settings.max_lead_m {
                *r = grip + d * (self.settings.max_lead_m / lead);
            }
        }
        let now = self.samples_at(t, object, &self.reference);
        let ahead = self.reference.map(|r| r + self.pivot_velocity * dt);
        let moved = MeasuredObject {
            position: object.position + object.velocity * dt,
            ..*object
        };
        let next = self.samples_at(t + dt, &moved, &ahead);
        (now, next)
    }

    /// The object's velocity relative to the pads' mean, across the line through
    /// both pads (m/s): on a held object, its swing about that line.
    fn across_grip(
        object: &MeasuredObject,
        pads: &[Vector3<f64>; 2],
        pad_velocities: &[Vector3<f64>; 2],
    ) -> Vector3<f64> {
        let relative = object.velocity - (pad_velocities[0] + pad_velocities[1]) * 0.5;
        Self::across_line(pads, &relative)
    }

    /// The CoM's velocity relative to the grip line from a rotation `w` about it:
    /// `w × r`, `r = c − p̄` (`p̄` the pads' mean) rotated on by `w lead` to make up for
    /// the fit's and the pads' lag, across the line through both pads.
    fn rotation_across_grip(
        object: &MeasuredObject,
        pads: &[Vector3<f64>; 2],
        w: &Vector3<f64>,
        lead: f64,
    ) -> Vector3<f64> {
        let lever = object.position - (pads[0] + pads[1]) * 0.5;
        let lever = UnitQuaternion::from_scaled_axis(w * lead) * lever;
        Self::across_line(pads, &w.cross(&lever))
    }

    /// The part of `v` across the line through both pads; zero when the pads
    /// coincide or the result is not finite.
    fn across_line(pads: &[Vector3<f64>; 2], v: &Vector3<f64>) -> Vector3<f64> {
        let Some(axis) = (pads[1] - pads[0]).try_normalize(1e-6) else {
            return Vector3::zeros();
        };
        let across = v - axis * axis.dot(v);
        if across.iter().all(|x| x.is_finite()) {
            across
        } else {
            Vector3::zeros()
        }
    }

    /// The samples at `t` with tangential references `reference`.
    fn samples_at(
        &self,
        t: f64,
        object: &MeasuredObject,
        reference: &[Vector3<f64>; 2],
    ) -> [PlanSample; 2] {
        let v = self.pivot_velocity;
        let a = self.braking(&self.velocity);
        let m = &self.model;
        let total = (a - m.gravity) * m.mass;
        let q = &object.orientation;
        [0, 1].map(|k| {
            let face = &self.faces[k];
            let n = q * face.normal_body;
            let point = object.position + q * face.point_body;
            let tangential = reference[k];
            let along = n.dot(&point) - m.pad_radius;
            let pad = tangential + n * (along - n.dot(&tangential));
            let share = total * 0.5;
            let share_t = share - n * n.dot(&share);
            let squeeze = (self.settings.friction_margin * share_t.norm() / m.friction)
                .max(self.settings.min_squeeze_n);
            PlanSample {
                t,
                mode: ContactMode::Stiff,
                position: pad,
                velocity: v,
                acceleration: a,
                force: n * squeeze + share_t,
                stiffness: Vector3::repeat(self.settings.stiffness_n_m),
            }
        })
    }
}

/// The newest motion-capture positions, for the velocity fit at the switch.
#[derive(Debug, Clone, Default)]
pub struct PoseHistory {
    samples: VecDeque<(f64, Vector3<f64>, UnitQuaternion<f64>)>,
}

impl PoseHistory {
    /// Most samples kept.
    const CAPACITY: usize = 64;

    /// Adds a sample (non-finite ones are ignored).
    pub fn push(&mut self, t: f64, position: Vector3<f64>, orientation: UnitQuaternion<f64>) {
        if !(t.is_finite() && position.iter().all(|x| x.is_finite())) {
            return;
        }
        if self.samples.len() == Self::CAPACITY {
            self.samples.pop_front();
        }
        self.samples.push_back((t, position, orientation));
    }

    /// The newest sample.
    #[must_use]
    pub fn latest(&self) -> Option<(f64, Vector3<f64>, UnitQuaternion<f64>)> {
        self.samples.back().copied()
    }

    /// Angular velocity (rad/s, world) fitted to the orientations taken after `since`
    /// (s) and within `window` (s) of the newest: the slope of their rotation vectors
    /// relative to the newest.
    #[must_use]
    pub fn angular_velocity_since(&self, since: f64, window: f64) -> Option<Vector3<f64>> {
        let (newest, _, q_new) = self.latest()?;
        let since = since.max(newest - window);
        let inv = q_new.inverse();
        let recent: Vec<_> = self
            .samples
            .iter()
            .filter(|(t, _, _)| *t > since - 1e-9)
            .map(|(t, _, q)| (*t, (q * inv).scaled_axis()))
            .collect();
        fitted_velocity(&recent)
    }

    /// Velocity fitted to the samples taken after `since` (s) and within `window`
    /// (s) of the newest.
    #[must_use]
    pub fn velocity_since(&self, since: f64, window: f64) -> Option<Vector3<f64>> {
        let newest = self.latest()?.0;
        let since = since.max(newest - window);
        let recent: Vec<_> = self
            .samples
            .iter()
            .filter(|(t, _, _)| *t > since - 1e-9)
            .map(|(t, p, _)| (*t, *p))
            .collect();
        fitted_velocity(&recent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> CaptureModel {
        CaptureModel {
            mass: 4.2,
            friction: 0.5,
            pad_radius: 0.04,
            gravity: Vector3::new(0.0, 0.0, -9.81),
        }
    }

    fn faces() -> [CaptureFace; 2] {
        [
            CaptureFace {
                point_body: Vector3::new(0.2, 0.0, 0.0),
                normal_body: Vector3::new(-1.0, 0.0, 0.0),
            },
            CaptureFace {
                point_body: Vector3::new(-0.2, 0.0, 0.0),
                normal_body: Vector3::new(1.0, 0.0, 0.0),
            },
        ]
    }

    #[test]
    fn fit_recovers_a_line() {
        let v = Vector3::new(0.5, -3.0, -2.0);
        let samples: Vec<_> = (0..5)
            .map(|i| {
                let t = 0.004 * f64::from(i);
                (t, Vector3::new(1.0, 2.0, 3.0) + v * t)
            })
            .collect();
        let fit = fitted_velocity(&samples).unwrap_or_else(|| panic!("no fit"));
        assert!((fit - v).norm() < 1e-9);
        assert!(fitted_velocity(&samples[..1]).is_none());
    }

    #[test]
    fn reference_brakes_to_rest_near_the_object() {
        // The braking alone (the CoM hold is off: no swing here).
        let settings = CaptureSettings {
            hold_com: false,
            ..CaptureSettings::default()
        };
        let pads = [Vector3::new(0.24, 0.0, 0.0), Vector3::new(-0.24, 0.0, 0.0)];
        let object = MeasuredObject {
            position: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
            velocity: Vector3::new(0.0, -2.4, 0.0),
            angular_velocity: None,
        };
        let mut c = Capture::start(settings, 1.0, pads, &object, faces(), model())
            .unwrap_or_else(|e| panic!("{e}"));
        let (s, next) = c.advance(1.0, 0.001, &object, &pads, &[object.velocity; 2]);
        // At the start: the pads where they are, moving at the object's speed, and
        // one step on.
        assert!((s[0].position - pads[0]).norm() < 1e-12);
        assert!((s[0].velocity - object.velocity).norm() < 1e-12);
        assert!((next[0].position - (pads[0] + object.velocity * 0.001)).norm() < 1e-12);
        // Braking at a_b; the two forces carry it and the weight, within friction.
        let total = s[0].force + s[1].force;
        let needed = (Vector3::new(0.0, 6.0, 0.0) - model().gravity) * 4.2;
        assert!((total - needed).norm() < 1e-9, "{total}");
        for s in &s {
            let tangential = Vector3::new(0.0, s.force.y, s.force.z).norm();
            assert!(tangential <= 0.5 * s.force.x.abs() / 2.0 + 1e-9);
            assert!(s.force.x.abs() >= settings.min_squeeze_n - 1e-9);
        }
        // The object follows the reference exactly: at rest after braking at a_b down
        // to a_b τ and the exponential tail, which adds (a_b τ) τ.
        let (a_b, tau) = (settings.deceleration_m_s2, settings.time_constant_s);
        let travel = (2.4_f64.powi(2) - (a_b * tau).powi(2)) / (2.0 * a_b) + a_b * tau * tau;
        let mut last = s;
        for i in 1..=2000 {
            let t = 1.0 + 0.001 * f64::from(i);
            let moving = MeasuredObject {
                position: last[0].position - pads[0],
                velocity: last[0].velocity,
                ..object
            };
            let on = [last[0].position, last[1].position];
            last = c.advance(t, 0.001, &moving, &on, &[moving.velocity; 2]).0;
        }
        assert!(last[0].velocity.norm() < 1e-6, "{}", last[0].velocity);
        assert!(
            (last[0].position.y + travel).abs() < 5e-3,
            "{}",
            last[0].position
        );
        // A reference that runs ahead of pads that do not move is held at the lead cap
        // (without following the stopped object's speed, it keeps braking from 2.4 m/s).
        let settings = CaptureSettings {
            follow_slower_object: false,
            ..settings
        };
        let mut c = Capture::start(settings, 0.0, pads, &object, faces(), model())
            .unwrap_or_else(|e| panic!("{e}"));
        let stopped = MeasuredObject {
            velocity: Vector3::zeros(),
            ..object
        };
        let s = (1..=100)
            .map(|i| {
                c.advance(
                    0.001 * f64::from(i),
                    0.001,
                    &stopped,
                    &pads,
                    &[Vector3::zeros(); 2],
                )
                .0
            })
            .last()
            .unwrap_or_else(|| panic!("no samples"));
        assert!((s[0].position - pads[0]).norm() <= settings.max_lead_m + 1e-12);
        assert!((s[0].position - pads[0]).norm() > 0.5 * settings.max_lead_m);
    }

    #[test]
    fn history_fits_the_recent_window_and_rejects_bad_input() {
        let mut h = PoseHistory::default();
        let q = UnitQuaternion::identity();
        for i in 0..20 {
            let t = 0.004 * f64::from(i);
            // Slope 1 m/s before 0.04 s, 2 m/s after.
            let x = if t < 0.04 { t } else { 0.04 + 2.0 * (t - 0.04) };
            h.push(t, Vector3::new(x, 0.0, 0.0), q);
        }
        h.push(f64::NAN, Vector3::zeros(), q);
        let v = h
            .velocity_since(0.0, 0.02)
            .unwrap_or_else(|| panic!("no fit"));
        assert!((v.x - 2.0).abs() < 1e-9, "{v}");
        assert!(h.velocity_since(1.0, 0.02).is_none());
        let bad = Capture::start(
            CaptureSettings::default(),
            f64::NAN,
            [Vector3::zeros(); 2],
            &MeasuredObject {
                position: Vector3::zeros(),
                orientation: q,
                velocity: Vector3::zeros(),
                angular_velocity: None,
            },
            faces(),
            model(),
        );
        assert!(bad.is_err());
        let s = CaptureSettings {
            friction_margin: 0.5,
            ..CaptureSettings::default()
        };
        assert!(s.validate().is_err());
        assert!(CaptureSettings::default().validate().is_ok());
    }
}
