//! The object: a rigid cuboid under gravity and applied wrenches.
//!
//! State: CoM position `p` and velocity `v` (world), body-to-world rotation `q` and the
//! world-frame angular momentum `L` about the CoM. One step of length `h` under a constant
//! applied force `f` and torque `tau` (about the CoM, world frame):
//!
//! ```text
//! v+ = v + h (g + f/m)
//! p+ = p + h v+ - h^2 g / 2            (symplectic Euler; exact for gravity alone)
//! L+ = L + h tau                      (exact angular-momentum balance)
//! q+ = Exp(h w(q_mid)) q,  q_mid = Exp(h/2 w(q)) q,  w(q) = R(q) I^-1 R(q)^T L+
//! ```
//! The rotation is the explicit midpoint rule on SO(3) with the quaternion renormalised
//! every step; torque-free motion keeps `L` exactly and the rotational energy to second order.

use estimation::{BodyModel, RigidBodyState};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use super::error::WorldError;

/// `Exp(v)`, the unit quaternion of the rotation vector `v`. Below 1e-3 rad (every step at
/// the usual spin rates) a Taylor series accurate to ~1e-16 replaces the trigonometry.
fn rotation_exp(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    let t2 = v.norm_squared();
    if t2 < 1e-6 {
        let w = 1.0 - t2 / 8.0 + t2 * t2 / 384.0;
        let s = 0.5 - t2 / 48.0;
        UnitQuaternion::new_unchecked(Quaternion::new(w, v.x * s, v.y * s, v.z * s))
    } else {
        UnitQuaternion::from_scaled_axis(*v)
    }
}

/// A validated body and its current state.
#[derive(Debug, Clone)]
pub(crate) struct RigidBox {
    pub mass: f64,
    pub half_extents: Vector3<f64>,
    pub gravity: Vector3<f64>,
    inertia_body: Matrix3<f64>,
    inverse_inertia_body: Matrix3<f64>,
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
    pub angular_momentum: Vector3<f64>,
    /// Cached `R I^-1 R^T` at the current orientation.
    inverse_inertia_world: Matrix3<f64>,
}

fn finite_state(s: &RigidBodyState) -> bool {
    s.is_finite()
        && s.orientation
            .quaternion()
            .coords
            .iter()
            .all(|x| x.is_finite())
}

impl RigidBox {
    /// A body in `state`. The inertia defaults to the uniform cuboid of the body's size.
    pub fn new(body: &BodyModel, state: &RigidBodyState) -> Result<Self, WorldError> {
        body.validate()?;
        if !finite_state(state) {
            return Err(WorldError::non_finite("object state"));
        }
        let inertia_body = body.inertia.unwrap_or_else(|| {
            let d = body.dimensions.component_mul(&body.dimensions);
            Matrix3::from_diagonal(&Vector3::new(d.y + d.z, d.x + d.z, d.x + d.y))
                * (body.mass / 12.0)
        });
        let inverse_inertia_body = inertia_body
            .try_inverse()
            .ok_or_else(|| WorldError::invalid("inertia", "singular"))?;
        let r = state.orientation.to_rotation_matrix().into_inner();
        let angular_momentum = r * inertia_body * r.transpose() * state.angular_velocity;
        Ok(Self {
            mass: body.mass,
            half_extents: body.dimensions * 0.5,
            gravity: body.gravity,
            inertia_body,
            inverse_inertia_body,
            position: state.position,
            velocity: state.linear_velocity,
            orientation: state.orientation,
            angular_momentum,
            inverse_inertia_world: r * inverse_inertia_body * r.transpose(),
        })
    }

    /// Body-frame inertia about the CoM (kg m^2).
    pub fn inertia_body(&self) -> Matrix3<f64> {
        self.inertia_body
    }

    /// World-frame angular velocity (rad/s).
    pub fn angular_velocity(&self) -> Vector3<f64> {
        self.inverse_inertia_world * self.angular_momentum
    }

    /// Velocity of the body point at world offset `r` from the CoM (m/s).
    pub fn point_velocity(&self, r: &Vector3<f64>) -> Vector3<f64> {
        self.velocity + self.angular_velocity().cross(r)
    }

    /// Inverse effective mass of the body at world offset `r` along unit direction `t`:
    /// `1/m + (r x t)^T I_w^-1 (r x t)` (1/kg).
    pub fn inverse_mass_along(&self, r: &Vector3<f64>, t: &Vector3<f64>) -> f64 {
        let rt = r.cross(t);
        1.0 / self.mass + rt.dot(&(self.inverse_inertia_world * rt))
    }

    /// The state in the shared vocabulary.
    pub fn state(&self) -> RigidBodyState {
        RigidBodyState {
            position: self.position,
            orientation: self.orientation,
            linear_velocity: self.velocity,
            angular_velocity: self.angular_velocity(),
        }
    }

    /// Kinetic energy (J).
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.mass * self.velocity.norm_squared()
            + 0.5 * self.angular_momentum.dot(&self.angular_velocity())
    }

    fn inverse_inertia_at(&self, q: &UnitQuaternion<f64>) -> Matrix3<f64> {
        let r = q.to_rotation_matrix().into_inner();
        r * self.inverse_inertia_body * r.transpose()
    }

    /// Advances by `h` under the applied `force` and `torque` (world frame, about the CoM).
    pub fn step(&mut self, h: f64, force: &Vector3<f64>, torque: &Vector3<f64>) {
        self.velocity += (self.gravity + force / self.mass) * h;
        self.position += self.velocity * h - self.gravity * (0.5 * h * h);
        self.angular_momentum += torque * h;
        let w0 = self.inverse_inertia_world * self.angular_momentum;
        let q_mid = rotation_exp(&(w0 * (0.5 * h))) * self.orientation;
        let w_mid = self.inverse_inertia_at(&q_mid) * self.angular_momentum;
        let mut q = rotation_exp(&(w_mid * h)) * self.orientation;
        q.renormalize_fast();
        self.orientation = q;
        self.inverse_inertia_world = self.inverse_inertia_at(&q);
    }

    /// Whether every state entry is finite.
    pub fn is_finite(&self) -> bool {
        self.position.iter().all(|x| x.is_finite())
            && self.velocity.iter().all(|x| x.is_finite())
            && self.angular_momentum.iter().all(|x| x.is_finite())
            && self.orientation.coords.iter().all(|x| x.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_angle_exponential_matches_the_exact_one() {
        for v in [
            Vector3::new(1e-4, -2e-4, 3e-4),
            Vector3::new(5e-4, 5e-4, -5e-4),
            Vector3::new(0.3, 0.1, -0.2),
        ] {
            let exact = UnitQuaternion::from_scaled_axis(v);
            assert!((rotation_exp(&v).coords - exact.coords).norm() < 1e-15);
        }
    }

    #[test]
    fn ballistic_flight_is_exact() {
        let state = RigidBodyState {
            linear_velocity: Vector3::new(0.0, -3.5, 2.5),
            ..RigidBodyState::default()
        };
        let mut b = RigidBox::new(&BodyModel::default(), &state).unwrap();
        for _ in 0..10_000 {
            b.step(1e-4, &Vector3::zeros(), &Vector3::zeros());
        }
        let t: f64 = 1.0;
        let expected = Vector3::new(0.0, -3.5 * t, 2.5 * t - 0.5 * 9.81 * t * t);
        assert!((b.position - expected).norm() < 1e-9, "{}", b.position);
    }

    #[test]
    fn torque_free_spin_keeps_momentum_and_energy() {
        let state = RigidBodyState {
            angular_velocity: Vector3::new(0.3, 0.2, 2.0),
            ..RigidBodyState::default()
        };
        let mut body = BodyModel::default();
        body.gravity = Vector3::zeros();
        let mut b = RigidBox::new(&body, &state).unwrap();
        let (l0, e0) = (b.angular_momentum, b.kinetic_energy());
        for _ in 0..20_000 {
            b.step(1e-4, &Vector3::zeros(), &Vector3::zeros());
        }
        assert!((b.angular_momentum - l0).norm() < 1e-12);
        assert!(
            (b.kinetic_energy() - e0).abs() < 1e-6 * e0,
            "{} vs {e0}",
            b.kinetic_energy()
        );
        assert!((b.orientation.quaternion().norm() - 1.0).abs() < 1e-12);
    }
}
