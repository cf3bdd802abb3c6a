//! The rigid-body state on `R^3 x SO(3) x R^3 x R^3` and its 12-dimensional error space.
//!
//! Sizes: `nx = 13` (position 3, unit quaternion 4, linear velocity 3, angular velocity 3)
//! and `ndx = 12` (the quaternion's tangent is a rotation vector).

use nalgebra::{Isometry3, Quaternion, SMatrix, SVector, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Error-state vector `[dp, dtheta, dv, domega]` (m, rad, m/s, rad/s), all in the world frame.
pub type ErrorVector = SVector<f64, 12>;
/// Covariance of the error state, ordered as [`ErrorVector`].
pub type Covariance = SMatrix<f64, 12, 12>;

/// Offsets of the blocks of the error state.
pub mod block {
    /// Position error (m).
    pub const POSITION: usize = 0;
    /// Orientation error: world-frame rotation vector, `q = Exp(dtheta) * q_hat` (rad).
    pub const ORIENTATION: usize = 3;
    /// Linear-velocity error (m/s).
    pub const LINEAR_VELOCITY: usize = 6;
    /// Angular-velocity error, world frame (rad/s).
    pub const ANGULAR_VELOCITY: usize = 9;
}

/// Pose and twist of a rigid body.
///
/// `position` is the centre of mass in the world frame (m), `orientation` maps body to world
/// (Hamilton, `v_world = R(q) v_body`), `linear_velocity` is the COM velocity (m/s) and
/// `angular_velocity` is expressed in the **world** frame (rad/s):
/// `dq/dt = 1/2 (0, omega) (x) q`. Serialised with the quaternion as `[w, x, y, z]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(into = "StateRecord", from = "StateRecord")]
pub struct RigidBodyState {
    /// COM position, world frame (m).
    pub position: Vector3<f64>,
    /// Body-to-world rotation.
    pub orientation: UnitQuaternion<f64>,
    /// COM velocity, world frame (m/s).
    pub linear_velocity: Vector3<f64>,
    /// Angular velocity, world frame (rad/s).
    pub angular_velocity: Vector3<f64>,
}

#[derive(Serialize, Deserialize)]
struct StateRecord {
    position: [f64; 3],
    orientation_wxyz: [f64; 4],
    linear_velocity: [f64; 3],
    angular_velocity: [f64; 3],
}

impl From<RigidBodyState> for StateRecord {
    fn from(s: RigidBodyState) -> Self {
        let q = s.orientation.quaternion();
        Self {
            position: s.position.into(),
            orientation_wxyz: [q.w, q.i, q.j, q.k],
            linear_velocity: s.linear_velocity.into(),
            angular_velocity: s.angular_velocity.into(),
        }
    }
}

impl From<StateRecord> for RigidBodyState {
    fn from(r: StateRecord) -> Self {
        let [w, x, y, z] = r.orientation_wxyz;
        Self {
            position: r.position.into(),
            orientation: UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
            linear_velocity: r.linear_velocity.into(),
            angular_velocity: r.angular_velocity.into(),
        }
    }
}

impl Default for RigidBodyState {
    fn default() -> Self {
        Self {
            position: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
            linear_velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
        }
    }
}

/// Rotation vector of a unit quaternion, taking the shorter way (`q` and `-q` agree).
pub(crate) fn rotation_vector(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let raw = q.quaternion();
    let (w, v) = if raw.w < 0.0 {
        (-raw.w, -raw.imag())
    } else {
        (raw.w, raw.imag())
    };
    let s = v.norm();
    if s < 1e-12 {
        return v * 2.0;
    }
    let angle = 2.0 * s.atan2(w);
    v * (angle / s)
}

impl RigidBodyState {
    /// Number of error-state coordinates.
    pub const NDX: usize = 12;

    /// The pose as an isometry (body to world).
    #[must_use]
    pub fn pose(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.position), self.orientation)
    }

    /// True if every coordinate is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.position.iter().all(|x| x.is_finite())
            && self.orientation.coords.iter().all(|x| x.is_finite())
            && self.linear_velocity.iter().all(|x| x.is_finite())
            && self.angular_velocity.iter().all(|x| x.is_finite())
    }

    /// `self (+) dx`: adds the error `dx`, rotating on the left (`q = Exp(dtheta) q`).
    #[must_use]
    pub fn retract(&self, dx: &ErrorVector) -> Self {
        let dp = dx.fixed_rows::<3>(block::POSITION).into_owned();
        let dtheta = dx.fixed_rows::<3>(block::ORIENTATION).into_owned();
        let dv = dx.fixed_rows::<3>(block::LINEAR_VELOCITY).into_owned();
        let dw = dx.fixed_rows::<3>(block::ANGULAR_VELOCITY).into_owned();
        Self {
            position: self.position + dp,
            orientation: UnitQuaternion::from_scaled_axis(dtheta) * self.orientation,
            linear_velocity: self.linear_velocity + dv,
            angular_velocity: self.angular_velocity + dw,
        }
    }

    /// `self (-) other`: the error `dx` with `other (+) dx = self`.
    #[must_use]
    pub fn difference(&self, other: &Self) -> ErrorVector {
        let mut dx = ErrorVector::zeros();
        dx.fixed_rows_mut::<3>(block::POSITION)
            .copy_from(&(self.position - other.position));
        dx.fixed_rows_mut::<3>(block::ORIENTATION)
            .copy_from(&rotation_vector(
                &(self.orientation * other.orientation.inverse()),
            ));
        dx.fixed_rows_mut::<3>(block::LINEAR_VELOCITY)
            .copy_from(&(self.linear_velocity - other.linear_velocity));
        dx.fixed_rows_mut::<3>(block::ANGULAR_VELOCITY)
            .copy_from(&(self.angular_velocity - other.angular_velocity));
        dx
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn retract_and_difference_are_inverse() {
        let s = RigidBodyState {
            position: Vector3::new(1.0, 2.0, 3.0),
            orientation: UnitQuaternion::from_euler_angles(0.3, -1.2, 2.9),
            linear_velocity: Vector3::new(0.1, 4.0, 3.0),
            angular_velocity: Vector3::new(1.0, -2.0, 0.5),
        };
        let dx = ErrorVector::from_fn(|i, _| 0.01 * (i as f64 - 5.0));
        let t = s.retract(&dx);
        assert_relative_eq!(t.difference(&s), dx, epsilon = 1e-12);
    }

    #[test]
    fn rotation_vector_ignores_sign() {
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(0.2, -0.1, 0.3));
        let neg = UnitQuaternion::new_unchecked(-q.into_inner());
        assert_relative_eq!(rotation_vector(&q), rotation_vector(&neg), epsilon = 1e-14);
        assert_relative_eq!(
            rotation_vector(&q),
            Vector3::new(0.2, -0.1, 0.3),
            epsilon = 1e-14
        );
    }

    #[test]
    fn serialises_w_first() {
        let s = RigidBodyState::default();
        let json = serde_json::to_string(&s).unwrap_or_default();
        assert!(
            json.contains("\"orientation_wxyz\":[1.0,0.0,0.0,0.0]"),
            "{json}"
        );
        let back: RigidBodyState = serde_json::from_str(&json).unwrap_or_default();
        assert_eq!(back, s);
    }
}
