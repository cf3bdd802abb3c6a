//! Equations of motion of each environment model and their fixed-step integration.
//!
//! Free flight and the tether integrate with classical RK4 on `(p, q, v, omega)` with the
//! quaternion renormalised after each step (global error `O(h^4)`); the tether's position
//! and velocity constraints are then restored exactly by projection, so the tether length
//! holds to rounding error. The conveyor's contact phase has a closed-form flow per step.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector2, Vector3};

use crate::body::{BodyModel, PreparedBody};
use crate::environment::{Conveyor, Environment, FreeFlight, Tether};
use crate::error::{EstimationError, Result};
use crate::state::RigidBodyState;

mod jacobian;

pub(crate) use jacobian::{midpoint, Matrix6, TetherRates, ROTATIONAL, SHORT_STEP, TRANSLATIONAL};

/// Raw integration variables; the quaternion may leave the unit sphere inside a step.
#[derive(Clone, Copy)]
struct Raw {
    p: Vector3<f64>,
    q: Quaternion<f64>,
    v: Vector3<f64>,
    w: Vector3<f64>,
}

impl Raw {
    fn from_state(s: &RigidBodyState) -> Self {
        Self {
            p: s.position,
            q: *s.orientation.quaternion(),
            v: s.linear_velocity,
            w: s.angular_velocity,
        }
    }

    fn to_state(self) -> RigidBodyState {
        RigidBodyState {
            position: self.p,
            orientation: UnitQuaternion::from_quaternion(self.q),
            linear_velocity: self.v,
            angular_velocity: self.w,
        }
    }

    /// `self + h * d`.
    fn axpy(&self, h: f64, d: &Self) -> Self {
        Self {
            p: self.p + d.p * h,
            q: self.q + d.q * h,
            v: self.v + d.v * h,
            w: self.w + d.w * h,
        }
    }
}

/// The rotation matrix of the normalised `q` (inside an RK4 step `q` leaves the unit
/// sphere): the unit-quaternion formula with `2 / |q|^2` in place of 2, which saves the
/// square root of normalising first.
fn rotation_of(q: &Quaternion<f64>) -> Matrix3<f64> {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let s = 2.0 / (w * w + x * x + y * y + z * z);
    let (xx, yy, zz) = (s * x * x, s * y * y, s * z * z);
    let (xy, xz, yz) = (s * x * y, s * x * z, s * y * z);
    let (wx, wy, wz) = (s * w * x, s * w * y, s * w * z);
    Matrix3::new(
        1.0 - yy - zz,
        xy - wz,
        xz + wy,
        xy + wz,
        1.0 - xx - zz,
        yz - wx,
        xz - wy,
        yz + wx,
        1.0 - xx - yy,
    )
}

/// Largest step of the conveyor model (s): one measurement period at 250 Hz.
const CONVEYOR_MAX_STEP: f64 = 0.004;

/// Downward speed (m/s) above which a body in contact counts as landing (its extra
/// normal force produces friction); below it, e.g. for a resting box's noisy velocity, the
/// normal force is the weight.
const LANDING_SPEED: f64 = 0.05;

/// A validated body in a validated environment, ready to integrate.
#[derive(Debug, Clone)]
pub(crate) struct Dynamics {
    body: PreparedBody,
    environment: Environment,
    max_step: f64,
}

/// Depth of the lowest point of a box with `half_extents` below its centre.
fn support_depth(r: &Matrix3<f64>, half_extents: &Vector3<f64>) -> f64 {
    (0..3).map(|i| r[(2, i)].abs() * half_extents[i]).sum()
}

/// Mean distance from the centre of a rectangle with half sides `a`, `b` (m).
pub(crate) fn mean_distance_in_rectangle(a: f64, b: f64) -> f64 {
    let d = (a * a + b * b).sqrt();
    let integral =
        (2.0 * a * b * d + a.powi(3) * ((b + d) / a).ln() + b.powi(3) * ((a + d) / b).ln()) / 6.0;
    integral / (a * b)
}

/// Position and speed after Coulomb deceleration `decel` of a scalar speed over `h`.
/// Returns (distance travelled as a fraction-free scalar along the initial direction,
/// remaining speed).
fn coulomb_decay(speed: f64, decel: f64, h: f64) -> (f64, f64) {
    if speed <= 0.0 {
        return (0.0, 0.0);
    }
    if decel <= 0.0 {
        return (speed * h, speed);
    }
    let stop = speed / decel;
    if h >= stop {
        (0.5 * speed * stop, 0.0)
    } else {
        (speed * h - 0.5 * decel * h * h, speed - decel * h)
    }
}

impl Dynamics {
    /// Validates the body and environment. `max_step` (s) bounds the integration step.
    pub fn new(body: &BodyModel, environment: &Environment, max_step: f64) -> Result<Self> {
        environment.validate()?;
        let prepared = PreparedBody::new(body)?;
        if !(max_step.is_finite() && max_step > 0.0) {
            return Err(EstimationError::invalid("max_step", "must be positive"));
        }
        match environment {
            Environment::Tether(t) if prepared.inertia.is_none() && t.attachment.norm() > 0.0 => {
                return Err(EstimationError::invalid(
                    "inertia",
                    "a tether attached away from the COM needs the inertia",
                ));
            }
            Environment::Conveyor(_) if prepared.inertia.is_none() => {
                return Err(EstimationError::invalid(
                    "inertia",
                    "the conveyor model needs the inertia",
                ));
            }
            _ => {}
        }
        // A flight step must not overshoot far into the belt before contact is seen.
        let max_step = match environment {
            Environment::Conveyor(_) => max_step.min(CONVEYOR_MAX_STEP),
            _ => max_step,
        };
        Ok(Self {
            body: prepared,
            environment: *environment,
            max_step,
        })
    }

    pub fn max_step(&self) -> f64 {
        self.max_step
    }

    pub fn environment(&self) -> &Environment {
        &self.environment
    }

    #[cfg(test)]
    pub fn gravity(&self) -> Vector3<f64> {
        self.body.gravity
    }

    /// Number and size of the equal steps covering `dt > 0`: `h <= max_step`, allowing a
    /// relative 1e-9 so that a sample interval of `max_step` plus rounding (e.g.
    /// `0.404 - 0.400`) takes one step, not two.
    pub fn steps(&self, dt: f64) -> (usize, f64) {
        let n = (dt / self.max_step * (1.0 - 1e-9)).ceil().max(1.0) as usize;
        (n, dt / n as f64)
    }

    /// The state after `dt` seconds (identity for `dt <= 0`), in equal steps `<= max_step`.
    pub fn flow(&self, s: &RigidBodyState, dt: f64) -> RigidBodyState {
        if dt <= 0.0 {
            return *s;
        }
        let (n, h) = self.steps(dt);
        let mut x = *s;
        for _ in 0..n {
            x = self.step(&x, h);
        }
        x
    }

    fn step(&self, s: &RigidBodyState, h: f64) -> RigidBodyState {
        match &self.environment {
            Environment::Conveyor(c) if self.in_contact(c, s) => self.contact_step(c, s, h),
            _ => self.project(&self.rk4(s, h)),
        }
    }

    pub(crate) fn rk4(&self, s: &RigidBodyState, h: f64) -> RigidBodyState {
        let x = Raw::from_state(s);
        let k1 = self.derivative(&x);
        let k2 = self.derivative(&x.axpy(0.5 * h, &k1));
        let k3 = self.derivative(&x.axpy(0.5 * h, &k2));
        let k4 = self.derivative(&x.axpy(h, &k3));
        let sum = Raw {
            p: k1.p + (k2.p + k3.p) * 2.0 + k4.p,
            q: k1.q + (k2.q + k3.q) * 2.0 + k4.q,
            v: k1.v + (k2.v + k3.v) * 2.0 + k4.v,
            w: k1.w + (k2.w + k3.w) * 2.0 + k4.w,
        };
        x.axpy(h / 6.0, &sum).to_state()
    }

    /// Torque-free world angular acceleration (Euler's equations in the body frame); zero
    /// when the inertia is unknown.
    #[inline]
    fn angular_acceleration(&self, r: &Matrix3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
        match &self.body.inertia {
            None => Vector3::zeros(),
            Some(inertia) => {
                let wb = r.transpose() * w;
                r * inertia.inv_mul(&inertia.mul(&wb).cross(&wb))
            }
        }
    }

    fn derivative(&self, x: &Raw) -> Raw {
        let r = rotation_of(&x.q);
        let dq = Quaternion::from_parts(0.0, x.w) * x.q * 0.5;
        let (acc, alpha) = match &self.environment {
            Environment::FreeFlight(f) => self.free_flight_accelerations(f, &r, x),
            Environment::Conveyor(_) => {
                self.free_flight_accelerations(&FreeFlight::default(), &r, x)
            }
            Environment::Tether(t) => self.tether_accelerations(t, &r, x),
        };
        Raw {
            p: x.v,
            q: dq,
            v: acc,
            w: alpha,
        }
    }

    fn free_flight_accelerations(
        &self,
        f: &FreeFlight,
        r: &Matrix3<f64>,
        x: &Raw,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let alpha = self.angular_acceleration(r, &x.w);
        if f.drag_coefficient == 0.0 {
            return (self.body.gravity, alpha);
        }
        let drag = x.v * (-f.drag_coefficient * x.v.norm() / self.body.mass);
        (self.body.gravity + drag, alpha)
    }

    /// Tether tension from `d^2/dt^2 |a - anchor|^2 = 0`, `a = p + R r`.
    ///
    /// The rotational terms in the body frame (`R^T omega`, `R^T n`, the inverse inertia
    /// applied there), so that only the lever and the final angular acceleration are
    /// rotated to the world: `n . (alpha_0 x r) = alpha_0 . (r x n)` is a body-frame dot
    /// product.
    fn tether_accelerations(
        &self,
        t: &Tether,
        r: &Matrix3<f64>,
        x: &Raw,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let rw = r * t.attachment;
        let d = x.p + rw - t.anchor;
        let len = d.norm().max(1e-12);
        let n = d / len;
        let c = x.w.cross(&rw);
        let a_dot = x.v + c;
        let inv_mass = self.body.inv_mass;
        let (k, alpha0, alpha_per_lambda, n_alpha0_r) = match &self.body.inertia {
            Some(inertia) => {
                let wb = r.tr_mul(&x.w);
                let alpha0_b = inertia.inv_mul(&inertia.mul(&wb).cross(&wb));
                let rxn_b = t.attachment.cross(&r.tr_mul(&n));
                let y_b = inertia.inv_mul(&rxn_b);
                (
                    inv_mass + rxn_b.dot(&y_b),
                    alpha0_b,
                    y_b,
                    alpha0_b.dot(&rxn_b),
                )
            }
            None => (inv_mass, Vector3::zeros(), Vector3::zeros(), 0.0),
        };
        let b = n.dot(&self.body.gravity)
            + n_alpha0_r
            + n.dot(&x.w.cross(&c))
            + a_dot.norm_squared() / len;
        let lambda = b / k;
        (
            self.body.gravity - n * (lambda * inv_mass),
            r * (alpha0 - alpha_per_lambda * lambda),
        )
    }

    /// Restores the tether constraints exactly (moves the COM along the tether, removes the
    /// attachment point's velocity along it); identity for other environments.
    pub fn project(&self, s: &RigidBodyState) -> RigidBodyState {
        let Environment::Tether(t) = &self.environment else {
            return *s;
        };
        let rw = s.orientation * t.attachment;
        let d = s.position + rw - t.anchor;
        let len = d.norm();
        if len < 1e-12 {
            return *s;
        }
        let n = d / len;
        let mut out = *s;
        out.position += n * (t.length - len);
        let a_dot = out.linear_velocity + out.angular_velocity.cross(&rw);
        out.linear_velocity -= n * n.dot(&a_dot);
        out
    }

    /// Tether residuals `(|a - anchor| - L, n . da/dt)` (m, m/s); `None` without a tether.
    pub fn constraint_residual(&self, s: &RigidBodyState) -> Option<Vector2<f64>> {
        let Environment::Tether(t) = &self.environment else {
            return None;
        };
        let rw = s.orientation * t.attachment;
        let d = s.position + rw - t.anchor;
        let len = d.norm().max(1e-12);
        let a_dot = s.linear_velocity + s.angular_velocity.cross(&rw);
        Some(Vector2::new(len - t.length, d.dot(&a_dot) / len))
    }

    /// Linear acceleration of the model at `s` (m/s^2), used to seed the initial fit.
    pub fn linear_acceleration(&self, s: &RigidBodyState) -> Vector3<f64> {
        if let Environment::Conveyor(c) = &self.environment {
            if self.in_contact(c, s) {
                return Vector3::zeros();
            }
        }
        self.derivative(&Raw::from_state(s)).v
    }

    fn in_contact(&self, c: &Conveyor, s: &RigidBodyState) -> bool {
        let r = *s.orientation.to_rotation_matrix().matrix();
        s.position.z - c.belt_height - support_depth(&r, &self.body.half_extents)
            <= c.contact_margin
    }

    /// Closed-form contact flow over `h` (see [`Conveyor`]).
    fn contact_step(&self, c: &Conveyor, s: &RigidBodyState, h: f64) -> RigidBodyState {
        let he = &self.body.half_extents;
        let r = *s.orientation.to_rotation_matrix().matrix();
        // The body axis closest to vertical is the resting face's normal.
        let k = (0..3)
            .max_by(|&a, &b| r[(2, a)].abs().total_cmp(&r[(2, b)].abs()))
            .unwrap_or(2);
        let sign = if r[(2, k)] > 0.0 { -1.0 } else { 1.0 };
        let down = r.column(k) * sign;
        let minus_z = -Vector3::z();
        // Tilt: rotation vector taking straight down onto the body's down axis.
        let tilt = UnitQuaternion::rotation_between(&minus_z, &down)
            .map(|q| crate::state::rotation_vector(&q))
            .unwrap_or_else(Vector3::zeros);
        let flat = UnitQuaternion::from_scaled_axis(-tilt) * s.orientation;

        let tau = c.contact_time_constant;
        let decay = (-h / tau).exp();
        let relax = |x0: f64, v0: f64| {
            let c1 = v0 + x0 / tau;
            ((x0 + c1 * h) * decay, (v0 - c1 * h / tau) * decay)
        };
        let (tilt_x, wx) = relax(tilt.x, s.angular_velocity.x);
        let (tilt_y, wy) = relax(tilt.y, s.angular_velocity.y);

        let g = self.body.gravity.norm();
        let mu = c.friction_coefficient;
        // Yaw: Coulomb friction torque over the resting face.
        let (a, b) = match k {
            0 => (he.y, he.z),
            1 => (he.x, he.z),
            _ => (he.x, he.y),
        };
        let izz = match &self.body.inertia {
            Some(inertia) => (r * inertia.matrix * r.transpose())[(2, 2)],
            None => self.body.mass * (a * a + b * b) / 3.0,
        };
        // Friction follows the normal force: the weight plus (a fraction of) the vertical
        // contact's deceleration of a landing body, `dvz / h` over the step.
        let gap0 = s.position.z - c.belt_height - support_depth(&r, he);
        let (gap, vz) = relax(gap0, s.linear_velocity.z);
        let landing = s.linear_velocity.z < -LANDING_SPEED;
        let normal_accel = if landing {
            g + c.landing_friction_fraction * ((vz - s.linear_velocity.z) / h).max(0.0)
        } else {
            g
        };
        let yaw_decel = mu * normal_accel * self.body.mass * mean_distance_in_rectangle(a, b) / izz;
        let wz0 = s.angular_velocity.z;
        let (yaw, wz_abs) = coulomb_decay(wz0.abs(), yaw_decel, h);
        let (yaw, wz) = (yaw * wz0.signum(), wz_abs * wz0.signum());

        // Horizontal: Coulomb friction along the velocity relative to the belt.
        let belt = Vector3::new(c.belt_velocity.x, c.belt_velocity.y, 0.0);
        let rel = Vector3::new(s.linear_velocity.x, s.linear_velocity.y, 0.0) - belt;
        let speed = rel.norm();
        let (dist, speed_after) = coulomb_decay(speed, mu * normal_accel, h);
        let dir = if speed > 0.0 {
            rel / speed
        } else {
            Vector3::zeros()
        };

        let orientation = UnitQuaternion::from_scaled_axis(Vector3::new(tilt_x, tilt_y, 0.0))
            * UnitQuaternion::from_scaled_axis(Vector3::z() * yaw)
            * flat;
        let r_new = *orientation.to_rotation_matrix().matrix();
        let horizontal = s.position + belt * h + dir * dist;
        RigidBodyState {
            position: Vector3::new(
                horizontal.x,
                horizontal.y,
                c.belt_height + support_depth(&r_new, he) + gap,
            ),
            orientation,
            linear_velocity: belt + dir * speed_after + Vector3::z() * vz,
            angular_velocity: Vector3::new(wx, wy, wz),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn rotation_of_a_scaled_quaternion_is_that_of_the_unit_one() {
        let u = UnitQuaternion::from_euler_angles(0.3, -1.2, 2.9);
        let r = rotation_of(&(u.into_inner() * 1.07));
        assert_relative_eq!(r, *u.to_rotation_matrix().matrix(), epsilon = 1e-15);
    }

    fn spinning() -> RigidBodyState {
        RigidBodyState {
            position: Vector3::new(0.0, -2.7, 1.1),
            orientation: UnitQuaternion::from_euler_angles(0.4, 0.2, -0.7),
            linear_velocity: Vector3::new(0.1, 4.0, 3.5),
            angular_velocity: Vector3::new(1.0, -2.0, 2.5),
        }
    }

    #[test]
    fn ballistic_translation_is_exact() {
        let d = Dynamics::new(&BodyModel::default(), &Environment::default(), 0.01)
            .unwrap_or_else(|e| panic!("{e}"));
        let s = spinning();
        let t = 0.8;
        let out = d.flow(&s, t);
        let expect = s.position + s.linear_velocity * t + d.gravity() * (0.5 * t * t);
        assert_relative_eq!(out.position, expect, epsilon = 1e-12);
    }

    #[test]
    fn torque_free_rotation_conserves_momentum_and_energy() {
        let body = BodyModel::default();
        let d =
            Dynamics::new(&body, &Environment::default(), 0.01).unwrap_or_else(|e| panic!("{e}"));
        let i = body.inertia.unwrap_or_else(Matrix3::identity);
        let momentum = |s: &RigidBodyState| {
            let r = s.orientation.to_rotation_matrix();
            r * (i * (r.inverse() * s.angular_velocity))
        };
        let s = spinning();
        let out = d.flow(&s, 2.0);
        assert!((momentum(&out) - momentum(&s)).norm() < 1e-8 * momentum(&s).norm());
    }

    #[test]
    fn rectangle_mean_distance_of_unit_square() {
        // Mean distance from the corner of a unit square: 0.7652 (known value).
        let m = mean_distance_in_rectangle(1.0, 1.0);
        assert!((m - 0.765_196).abs() < 1e-5, "{m}");
    }

    #[test]
    fn conveyor_box_ends_carried_by_the_belt() {
        let belt = Vector3::new(0.0, 0.8, 0.0);
        let env = Environment::Conveyor(Conveyor::new(0.8, belt));
        let d = Dynamics::new(&BodyModel::default(), &env, 0.004).unwrap_or_else(|e| panic!("{e}"));
        let s = RigidBodyState {
            position: Vector3::new(0.0, -1.5, 1.04),
            orientation: UnitQuaternion::from_euler_angles(0.02, -0.01, 0.5),
            linear_velocity: Vector3::new(0.3, 0.1, -0.3),
            angular_velocity: Vector3::new(0.0, 0.0, 1.0),
        };
        let out = d.flow(&s, 1.0);
        assert_relative_eq!(out.linear_velocity, belt, epsilon = 1e-6);
        assert!(out.angular_velocity.norm() < 1e-6);
        assert!((out.position.z - 1.01).abs() < 1e-6, "{}", out.position.z);
    }

    #[test]
    fn landing_adds_friction_in_proportion_to_the_normal_force() {
        let belt = Vector3::new(0.0, 0.8, 0.0);
        let landing = RigidBodyState {
            position: Vector3::new(0.0, -1.5, 1.012),
            orientation: UnitQuaternion::identity(),
            linear_velocity: Vector3::new(0.3, 0.1, -0.6),
            angular_velocity: Vector3::zeros(),
        };
        let slip_after = |fraction: f64, s: &RigidBodyState| {
            let mut c = Conveyor::new(0.8, belt);
            c.landing_friction_fraction = fraction;
            let d = Dynamics::new(&BodyModel::default(), &Environment::Conveyor(c), 0.004)
                .unwrap_or_else(|e| panic!("{e}"));
            let out = d.flow(s, 0.02);
            (out.linear_velocity - belt).xy().norm()
        };
        let slip0 = (landing.linear_velocity - belt).xy().norm();
        // Without the landing term: Coulomb at mu g over the contact time (<= 0.02 s).
        let coulomb = slip_after(0.0, &landing);
        assert!(coulomb >= slip0 - 0.5 * 9.81 * 0.02 - 1e-9, "{coulomb}");
        let with_landing = slip_after(0.5, &landing);
        assert!(with_landing < coulomb - 0.05, "{with_landing} vs {coulomb}");
        // A box resting on the belt (no landing) is unaffected by the fraction.
        let resting = RigidBodyState {
            position: Vector3::new(0.0, -1.5, 1.01),
            linear_velocity: Vector3::new(0.3, 0.1, -0.01),
            ..landing
        };
        assert!((slip_after(0.0, &resting) - slip_after(1.0, &resting)).abs() < 1e-12);
        let mut bad = Conveyor::new(0.8, belt);
        bad.landing_friction_fraction = 1.5;
        assert!(Environment::Conveyor(bad).validate().is_err());
    }
}
