//! Checks a [`PlanningInput`] and turns it into the NLP's structure and
//! parameters: the predicted approach, the state at contact, the contact
//! geometry and the arm starts.

use super::config::PlannerConfig;
use super::formulation::{ContactEnvironment, Structure};
use super::layout::{param, Layout};
use super::{PlannerError, PlannerVariant};
use crate::plan::PlanningInput;
use estimation::{Environment, Predictor, PredictorSettings, RigidBodyState};
use nalgebra::{Matrix3, Vector3};

/// One arm's contact, normalised, with its tangent basis (body frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ArmContact {
    pub point: Vector3<f64>,
    pub normal: Vector3<f64>,
    pub t1: Vector3<f64>,
    pub t2: Vector3<f64>,
    /// Pad centre `r − ρν` (body).
    pub pad: Vector3<f64>,
}

/// A checked input with everything the NLP needs.
#[derive(Debug, Clone)]
pub(crate) struct Prepared {
    pub structure: Structure,
    pub t0: f64,
    pub contact_time: f64,
    /// Mean approach step `(t_c − t0) / nf` (s); step `n` is this times
    /// [`PlannerConfig::approach_step_scales`]`[n]`.
    pub dt_free: f64,
    /// Approach knots `0..=nf` in units of `dt_free` from `t0` (`0, 1, …, nf` with
    /// equal steps).
    pub approach_offsets: Vec<f64>,
    /// Predicted object states at the approach knots `0..=nf` (the last at contact).
    pub approach: Vec<RigidBodyState>,
    /// `R_c`.
    pub rotation: Matrix3<f64>,
    /// Body angular velocity at contact.
    pub omega_body: Vector3<f64>,
    pub contacts: [ArmContact; 2],
    pub tension: f64,
    /// Object velocity at the end of the catch (world, m/s).
    pub final_velocity: Vector3<f64>,
    /// Half-extents of the object's box grown by the pad radius (body, m).
    pub clearance_box: Vector3<f64>,
}

fn finite3(v: &Vector3<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn tangents(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    // The reference axis must not depend on round-off: the friction-force variables
    // are components in (t1, t2), so a basis that turned by 90° between two plans (as
    // "the axis least aligned with n" does when n ≈ ±x and n.y, n.z are both noise)
    // would make the previous plan's forces a poor warm start. Body z unless the
    // normal is within 26° of it; the switch is far from every face normal of a box.
    let axis = if n.z.abs() <= 0.9 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    let t1 = n.cross(&axis).normalize();
    (t1, n.cross(&t1))
}

fn contact_environment(env: &Environment) -> ContactEnvironment {
    match env {
        Environment::FreeFlight(f) => ContactEnvironment::Free {
            drag: f.drag_coefficient,
        },
        Environment::Tether(t) => ContactEnvironment::Tether {
            anchor: t.anchor.into(),
            length: t.length,
            attachment: t.attachment.into(),
        },
        // The belt's support and friction are not modelled during contact:
        // the pads hold the object as if lifted (documented limitation).
        _ => ContactEnvironment::Free { drag: 0.0 },
    }
}

/// Tension that keeps the tether's length constant to second order at
/// `state` (the predictor's index-reduced tether force).
fn consistent_tension(
    state: &RigidBodyState,
    mass: f64,
    gravity: &Vector3<f64>,
    inertia: &Matrix3<f64>,
    anchor: &Vector3<f64>,
    attachment: &Vector3<f64>,
) -> f64 {
    let r = state.orientation.to_rotation_matrix().into_inner();
    let rho = r * attachment;
    let d = state.position + rho - anchor;
    let len = d.norm();
    if len <= 0.0 {
        return 0.0;
    }
    let n = d / len;
    let w = state.angular_velocity;
    let iw = r * inertia * r.transpose();
    let Some(iw_inv) = iw.try_inverse() else {
        return 0.0;
    };
    let a_dot = state.linear_velocity + w.cross(&rho);
    let acc0 = gravity + (iw_inv * (-w.cross(&(iw * w)))).cross(&rho) + w.cross(&w.cross(&rho));
    let acc1 = -n / mass + (iw_inv * (-rho.cross(&n))).cross(&rho);
    let den = d.dot(&acc1);
    if den.abs() < 1e-12 {
        return 0.0;
    }
    (-(d.dot(&acc0) + a_dot.dot(&a_dot)) / den).max(0.0)
}

/// Checks `input` and prepares the NLP data.
///
/// # Errors
/// The [`PlannerError`] naming what is wrong with the input.
pub(crate) fn prepare(
    config: &PlannerConfig,
    variant: PlannerVariant,
    input: &PlanningInput,
) -> Result<Prepared, PlannerError> {
    if !input.t0.is_finite() || !input.contact_time_guess.is_finite() {
        return Err(PlannerError::NonFiniteInput { field: "time" });
    }
    if !input.object_state.is_finite() {
        return Err(PlannerError::NonFiniteInput {
            field: "object_state",
        });
    }
    for (what, got) in [
        ("contacts", input.contacts.len()),
        ("arms", input.arms.len()),
    ] {
        if got != 2 {
            return Err(PlannerError::WrongArmCount { what, got });
        }
    }
    input
        .body
        .validate()
        .map_err(|e| PlannerError::InvalidBody(e.to_string()))?;
    input
        .environment
        .validate()
        .map_err(|e| PlannerError::InvalidEnvironment(e.to_string()))?;
    let approach_time = input.contact_time_guess - input.t0;
    if approach_time < config.min_approach_time {
        return Err(PlannerError::ContactTooSoon {
            approach: approach_time,
            min: config.min_approach_time,
        });
    }
    let mut contacts = [ArmContact {
        point: Vector3::zeros(),
        normal: Vector3::x(),
        t1: Vector3::y(),
        t2: Vector3::z(),
        pad: Vector3::zeros(),
    }; 2];
    for (arm, (choice, start)) in input.contacts.iter().zip(&input.arms).enumerate() {
        if !finite3(&choice.point_body) || !finite3(&choice.normal_body) {
            return Err(PlannerError::NonFiniteInput { field: "contacts" });
        }
        if !finite3(&start.position) || !finite3(&start.velocity) {
            return Err(PlannerError::NonFiniteInput { field: "arms" });
        }
        let len = choice.normal_body.norm();
        if len < 1e-9 {
            return Err(PlannerError::InvalidContact {
                arm,
                reason: "zero normal",
            });
        }
        let normal = choice.normal_body / len;
        let (t1, t2) = tangents(&normal);
        if let Some(slot) = contacts.get_mut(arm) {
            *slot = ArmContact {
                point: choice.point_body,
                normal,
                t1,
                t2,
                pad: choice.point_body - normal * config.pad_radius,
            };
        }
    }
    let body = &input.body;
    let inertia = body.inertia.unwrap_or_else(|| {
        let d = body.dimensions.component_mul(&body.dimensions);
        Matrix3::from_diagonal(&Vector3::new(d.y + d.z, d.x + d.z, d.x + d.y)) * (body.mass / 12.0)
    });
    let inverse = inertia
        .try_inverse()
        .ok_or_else(|| PlannerError::InvalidBody("singular inertia".to_owned()))?;
    let m3 = |m: &Matrix3<f64>| -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
    };
    let environment = contact_environment(&input.environment);
    let structure = Structure {
        variant,
        environment,
        mass: body.mass,
        gravity: body.gravity.into(),
        inertia: m3(&inertia),
        inverse_inertia: m3(&inverse),
    };
    let nf = config.free_intervals;
    let dt_free = approach_time / nf as f64;
    let predictor = Predictor::new(body, &input.environment, &PredictorSettings::default())
        .map_err(|e| PlannerError::Prediction(e.to_string()))?;
    let approach_offsets = knot_offsets(&config.approach_step_scales());
    let times: Vec<f64> = approach_offsets
        .iter()
        .skip(1)
        .map(|o| input.t0 + o * dt_free)
        .collect();
    let knots = predictor
        .predict(input.t0, &input.object_state, &times)
        .map_err(|e| PlannerError::Prediction(e.to_string()))?;
    let mut approach = vec![input.object_state];
    approach.extend(knots.iter().map(|k| k.state));
    let at_contact = approach.last().copied().unwrap_or(input.object_state);
    if !at_contact.is_finite() {
        return Err(PlannerError::Prediction("non-finite prediction".to_owned()));
    }
    let rotation = at_contact.orientation.to_rotation_matrix().into_inner();
    let omega_body = rotation.transpose() * at_contact.angular_velocity;
    // On the conveyor the catch ends moving with the belt (issue #9 judges the
    // speed relative to the belt); elsewhere at rest.
    let final_velocity = match input.environment {
        Environment::Conveyor(c) => c.belt_velocity,
        _ => Vector3::zeros(),
    };
    let tension = match input.environment {
        Environment::Tether(t) => consistent_tension(
            &at_contact,
            body.mass,
            &body.gravity,
            &inertia,
            &t.anchor,
            &t.attachment,
        ),
        _ => 0.0,
    };
    Ok(Prepared {
        structure,
        t0: input.t0,
        contact_time: input.contact_time_guess,
        dt_free,
        approach_offsets,
        approach,
        rotation,
        omega_body,
        contacts,
        tension,
        final_velocity,
        clearance_box: body.dimensions * 0.5 + Vector3::repeat(config.pad_radius),
    })
}

/// Cumulative sums `0, s₀, s₀ + s₁, …` of the step `scales` (exact integers for
/// equal steps).
fn knot_offsets(scales: &[f64]) -> Vec<f64> {
    let mut offsets = Vec::with_capacity(scales.len() + 1);
    let mut sum = 0.0;
    offsets.push(sum);
    for s in scales {
        sum += s;
        offsets.push(sum);
    }
    offsets
}

/// How far inside the object an inactive approach plane is moved (m).
const INACTIVE_PLANE_DEPTH: f64 = 10.0;

/// Clearance offset of an approach knot where the object is no obstacle: the
/// constraint `‖b/h‖₁₀ − 1 + offset ≥ 0` cannot bind.
const OPEN_CLEARANCE: f64 = 10.0;

/// Closing-speed cap where the landing does not apply (m/s): never binds.
const OPEN_CLOSING_SPEED: f64 = 100.0;

impl Prepared {
    /// Approach knot `n` in units of `dt_free` from `t0`.
    pub fn approach_offset(&self, n: usize) -> f64 {
        let last = self.approach_offsets.last().copied().unwrap_or(0.0);
        self.approach_offsets.get(n).copied().unwrap_or(last)
    }

    /// Time of approach knot `n` (s).
    pub fn approach_time(&self, n: usize) -> f64 {
        self.t0 + self.approach_offset(n) * self.dt_free
    }

    /// Length of approach step `n`, from knot `n` to `n + 1` (s).
    pub fn approach_step(&self, n: usize) -> f64 {
        (self.approach_offset(n + 1) - self.approach_offset(n)) * self.dt_free
    }

    /// The parameter block of `layout` for this input; `landing`: whether the landing
    /// cap applies (warm solves only, see [`PlannerConfig::landing_speed_margin`]).
    pub fn parameters(
        &self,
        config: &PlannerConfig,
        layout: &Layout,
        input: &PlanningInput,
        landing: bool,
    ) -> Vec<f64> {
        let mut p = vec![0.0; layout.param_len];
        let mut put = |at: usize, v: &[f64]| {
            for (i, x) in v.iter().enumerate() {
                if let Some(slot) = p.get_mut(at + i) {
                    *slot = *x;
                }
            }
        };
        let contact = self.approach.last().copied().unwrap_or(input.object_state);
        put(param::POS, contact.position.as_slice());
        // Row-major: the transpose's column-major storage.
        put(param::ROT, self.rotation.transpose().as_slice());
        put(param::VEL, contact.linear_velocity.as_slice());
        put(param::OMEGA, self.omega_body.as_slice());
        for (k, (c, start)) in self.contacts.iter().zip(&input.arms).enumerate() {
            let base = param::ARM + k * param::ARM_LEN;
            put(base + param::R, c.point.as_slice());
            put(base + param::NU, c.normal.as_slice());
            put(base + param::T1, c.t1.as_slice());
            put(base + param::T2, c.t2.as_slice());
            put(base + param::RPAD, c.pad.as_slice());
            put(base + param::XE0, start.position.as_slice());
            put(base + param::VE0, start.velocity.as_slice());
            for n in 1..layout.nf {
                let Some(s) = self.approach.get(n) else {
                    continue;
                };
                let r = s.orientation.to_rotation_matrix().into_inner();
                let at = layout.plane(k, n) - layout.params;
                let normal = r * c.normal;
                let lead =
                    (self.approach_offset(layout.nf) - self.approach_offset(n)) * self.dt_free;
                let near = (s.position - contact.position).norm() <= config.approach_guard_distance;
                let aware = self.structure.variant == PlannerVariant::Aware;
                // Landing cap `v² <= 2 a (g + standoff) + m²` on the closing speed `v`
                // at plane gap `g`: stored as `(2 a, 2 a standoff + m²)`.
                let (cap_slope, cap_offset) = if landing && near && aware {
                    let a = config.approach_deceleration;
                    let m = config.landing_speed_margin;
                    let standoff = config.approach_standoff.min(0.5 * a * lead * lead);
                    (2.0 * a, 2.0 * a * standoff + m * m)
                } else {
                    (0.0, OPEN_CLOSING_SPEED * OPEN_CLOSING_SPEED)
                };
                let standoff = if near && aware {
                    config
                        .approach_standoff
                        .min(0.5 * config.approach_deceleration * lead * lead)
                } else if near {
                    // The agnostic baseline only stays outside the face.
                    0.0
                } else {
                    // Far from contact the face's infinite plane is no obstacle
                    // (a yawed box's plane can cross the pad's start while the
                    // box is a metre away): the plane moves deep inside.
                    -INACTIVE_PLANE_DEPTH
                };
                // The inward normal: the plane moves out by the standoff.
                put(at, (s.position + r * c.pad - normal * standoff).as_slice());
                put(at + 3, normal.as_slice());
                let face_velocity = s.linear_velocity + s.angular_velocity.cross(&(r * c.pad));
                put(at + 6, face_velocity.as_slice());
                put(at + 9, &[cap_slope, cap_offset]);
            }
        }
        put(param::FINAL_VEL, self.final_velocity.as_slice());
        put(param::HALF_EXTENTS, self.clearance_box.as_slice());
        for n in 1..layout.nf {
            let Some(s) = self.approach.get(n) else {
                continue;
            };
            let at = layout.obstacle(n) - layout.params;
            put(at, s.position.as_slice());
            let r = s.orientation.to_rotation_matrix().into_inner();
            put(at + 3, r.transpose().as_slice());
            let offset = if config.avoid_object {
                0.0
            } else {
                OPEN_CLEARANCE
            };
            put(at + 12, &[offset]);
        }
        if let Some(slot) = p.get_mut(param::DT_FREE) {
            *slot = self.dt_free;
        }
        if let Some(slot) = p.get_mut(param::TENSION) {
            *slot = self.tension;
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimation::Tether;
    use nalgebra::UnitQuaternion;

    #[test]
    fn tangent_basis_is_orthonormal() {
        for n in [
            Vector3::x(),
            -Vector3::y(),
            Vector3::new(0.3, -0.5, 0.8).normalize(),
            Vector3::z(),
            -Vector3::z(),
        ] {
            let (t1, t2) = tangents(&n);
            assert!(t1.dot(&n).abs() < 1e-14 && t2.dot(&n).abs() < 1e-14);
            assert!((t1.norm() - 1.0).abs() < 1e-14 && t1.dot(&t2).abs() < 1e-14);
            assert!((t1.cross(&t2) - n).norm() < 1e-14);
        }
    }

    #[test]
    fn tangent_basis_does_not_jump_with_noise_on_a_face_normal() {
        // n ≈ −x with noise in y and z of either order of magnitude.
        let base = tangents(&-Vector3::x());
        for (dy, dz) in [(1e-6, 2e-6), (2e-6, 1e-6), (-3e-3, 1e-4), (1e-4, -3e-3)] {
            let n = Vector3::new(-1.0, dy, dz).normalize();
            let (t1, t2) = tangents(&n);
            assert!((t1 - base.0).norm() < 1e-2, "{t1:?} vs {:?}", base.0);
            assert!((t2 - base.1).norm() < 1e-2);
        }
    }

    #[test]
    fn tension_of_a_hanging_box_at_rest_is_its_weight() {
        let tether = Tether::default();
        let state = RigidBodyState {
            position: tether.anchor - Vector3::new(0.0, 0.0, tether.length + 0.21),
            orientation: UnitQuaternion::identity(),
            linear_velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
        };
        let body = estimation::BodyModel::default();
        let i = body.inertia.unwrap_or_else(Matrix3::identity);
        let t = consistent_tension(
            &state,
            4.2,
            &body.gravity,
            &i,
            &tether.anchor,
            &tether.attachment,
        );
        assert!((t - 4.2 * 9.81).abs() < 1e-9, "{t}");
    }
}
