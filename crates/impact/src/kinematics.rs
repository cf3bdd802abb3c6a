//! Rigid-body collision kinematics: the body, the contact frame, the
//! collision matrix and the relative contact velocity.
//!
//! For a body of mass `m` and world-frame inertia `I` hit at the point `r`
//! (measured from its centre of mass), an impulse `Λ` applied at that point
//! changes the velocity of the contact point by `K Λ`, where
//!
//! ```text
//! K = (1/m) E₃ − [r]ₓ I⁻¹ [r]ₓ          (the collision matrix)
//! ```
//!
//! is symmetric positive definite (paper eqs. 3–4 combined). `K` is the
//! inverse effective inertia at the contact point; along a unit direction `d`
//! the effective mass is `1 / (dᵀ K d)`.

use nalgebra::{Isometry3, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{ensure_all_finite, ensure_finite, ImpactError};

/// Relative tolerance for the symmetry of the inertia and the orthonormality
/// of user-supplied contact frames.
const FRAME_TOLERANCE: f64 = 1e-9;

/// A rigid body: mass, body-frame inertia about the centre of mass, and pose.
///
/// Construct with [`RigidBody::new`], which validates the data.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RigidBodyData", into = "RigidBodyData")]
pub struct RigidBody {
    mass: f64,
    inertia_body: Matrix3<f64>,
    inverse_inertia_body: Matrix3<f64>,
    pose: Isometry3<f64>,
}

/// Serialised form of [`RigidBody`]; deserialising re-validates it.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct RigidBodyData {
    mass: f64,
    inertia_body: Matrix3<f64>,
    pose: Isometry3<f64>,
}

impl TryFrom<RigidBodyData> for RigidBody {
    type Error = ImpactError;
    fn try_from(d: RigidBodyData) -> Result<Self, ImpactError> {
        RigidBody::new(d.mass, d.inertia_body, d.pose)
    }
}

impl From<RigidBody> for RigidBodyData {
    fn from(b: RigidBody) -> Self {
        Self {
            mass: b.mass,
            inertia_body: b.inertia_body,
            pose: b.pose,
        }
    }
}

impl RigidBody {
    /// A body with `mass` (kg), symmetric positive-definite `inertia_body`
    /// (kg m², body frame, about the centre of mass) and `pose` (the body
    /// frame in the world; its translation is the centre of mass).
    ///
    /// # Errors
    /// [`ImpactError::NonPositiveMass`], [`ImpactError::InertiaNotSpd`] or
    /// [`ImpactError::NotFinite`] for invalid data.
    pub fn new(
        mass: f64,
        inertia_body: Matrix3<f64>,
        pose: Isometry3<f64>,
    ) -> Result<Self, ImpactError> {
        ensure_finite("mass", mass)?;
        if mass <= 0.0 {
            return Err(ImpactError::NonPositiveMass { mass });
        }
        ensure_all_finite("inertia", inertia_body.iter())?;
        ensure_all_finite(
            "pose",
            pose.translation
                .vector
                .iter()
                .chain(pose.rotation.coords.iter()),
        )?;
        let inverse_inertia_body = spd_inverse(&inertia_body)?;
        Ok(Self {
            mass,
            inertia_body: 0.5 * (inertia_body + inertia_body.transpose()),
            inverse_inertia_body,
            pose,
        })
    }

    /// A homogeneous cuboid with edge lengths `size` (m, along the body x, y,
    /// z axes) and `mass` (kg).
    ///
    /// # Errors
    /// As [`RigidBody::new`], plus [`ImpactError::NonPositiveParameter`] for
    /// a non-positive edge.
    pub fn cuboid(
        mass: f64,
        size: Vector3<f64>,
        pose: Isometry3<f64>,
    ) -> Result<Self, ImpactError> {
        for (name, edge) in [("size.x", size.x), ("size.y", size.y), ("size.z", size.z)] {
            crate::error::ensure_positive(name, edge)?;
        }
        let (a2, b2, c2) = (size.x * size.x, size.y * size.y, size.z * size.z);
        let k = mass / 12.0;
        let inertia =
            Matrix3::from_diagonal(&Vector3::new(k * (b2 + c2), k * (a2 + c2), k * (a2 + b2)));
        Self::new(mass, inertia, pose)
    }

    /// Mass in kg.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Inertia about the centre of mass in the body frame, kg m².
    pub fn inertia_body(&self) -> &Matrix3<f64> {
        &self.inertia_body
    }

    /// Pose of the body frame in the world.
    pub fn pose(&self) -> &Isometry3<f64> {
        &self.pose
    }

    /// Inertia about the centre of mass expressed in the world frame,
    /// `R I_body Rᵀ`, kg m².
    pub fn inertia_world(&self) -> Matrix3<f64> {
        let rot = self.pose.rotation.to_rotation_matrix();
        rot.matrix() * self.inertia_body * rot.matrix().transpose()
    }

    /// Inverse of [`RigidBody::inertia_world`] (exists: the inertia is SPD).
    pub fn inverse_inertia_world(&self) -> Matrix3<f64> {
        let rot = self.pose.rotation.to_rotation_matrix();
        rot.matrix() * self.inverse_inertia_body * rot.matrix().transpose()
    }
}

/// Checks that `m` is symmetric (to a relative tolerance) and positive
/// definite, and returns the inverse of its symmetric part.
fn spd_inverse(m: &Matrix3<f64>) -> Result<Matrix3<f64>, ImpactError> {
    let scale = m.abs().max().max(f64::MIN_POSITIVE);
    let asymmetry = (m - m.transpose()).abs().max();
    let sym = 0.5 * (m + m.transpose());
    let min_eigenvalue = sym.symmetric_eigenvalues().min();
    if asymmetry > FRAME_TOLERANCE * scale
        || min_eigenvalue <= 1e-12 * scale
        || !min_eigenvalue.is_finite()
    {
        return Err(ImpactError::InertiaNotSpd {
            asymmetry,
            min_eigenvalue,
        });
    }
    sym.cholesky()
        .map(|c| c.inverse())
        .ok_or(ImpactError::InertiaNotSpd {
            asymmetry,
            min_eigenvalue,
        })
}

/// Right-handed orthonormal contact frame `(t₁, t₂, n)` with `t₁ × t₂ = n`.
///
/// The normal `n` points *into the object* (from the other body towards the
/// object), so a positive normal impulse pushes the object away. In the
/// paper's Appendix A notation `x̂ = t₁`, `ŷ = t₂`, `ẑ = n`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactFrame {
    normal: Vector3<f64>,
    tangent1: Vector3<f64>,
    tangent2: Vector3<f64>,
}

impl ContactFrame {
    /// A frame around `normal` (normalised here) with an arbitrary but
    /// deterministic choice of tangents.
    ///
    /// # Errors
    /// [`ImpactError::NotFinite`] or [`ImpactError::ZeroDirection`].
    pub fn from_normal(normal: Vector3<f64>) -> Result<Self, ImpactError> {
        let n = unit("normal", normal)?;
        // Pick the world axis least aligned with n as the tangent hint.
        let hint = if n.x.abs() <= n.y.abs() && n.x.abs() <= n.z.abs() {
            Vector3::x()
        } else if n.y.abs() <= n.z.abs() {
            Vector3::y()
        } else {
            Vector3::z()
        };
        Self::from_normal_and_tangent(n, hint)
    }

    /// A frame around `normal` whose first tangent is `tangent_hint` with its
    /// normal component removed.
    ///
    /// # Errors
    /// [`ImpactError::NotFinite`], or [`ImpactError::ZeroDirection`] when the
    /// normal is zero or the hint is parallel to it.
    pub fn from_normal_and_tangent(
        normal: Vector3<f64>,
        tangent_hint: Vector3<f64>,
    ) -> Result<Self, ImpactError> {
        let n = unit("normal", normal)?;
        ensure_all_finite("tangent hint", tangent_hint.iter())?;
        let t1 = unit("tangent hint", tangent_hint - n * n.dot(&tangent_hint))?;
        let t2 = n.cross(&t1);
        Ok(Self {
            normal: n,
            tangent1: t1,
            tangent2: t2,
        })
    }

    /// A frame from explicit axes, which must already be orthonormal and
    /// right-handed (`t₁ × t₂ = n`) to 1e-9.
    ///
    /// # Errors
    /// [`ImpactError::NotFinite`] or [`ImpactError::FrameNotOrthonormal`].
    pub fn from_axes(
        tangent1: Vector3<f64>,
        tangent2: Vector3<f64>,
        normal: Vector3<f64>,
    ) -> Result<Self, ImpactError> {
        ensure_all_finite(
            "contact frame",
            tangent1.iter().chain(tangent2.iter()).chain(normal.iter()),
        )?;
        let r = Matrix3::from_columns(&[tangent1, tangent2, normal]);
        let gram_dev = (r.transpose() * r - Matrix3::identity()).abs().max();
        let hand_dev = (tangent1.cross(&tangent2) - normal).abs().max();
        let deviation = gram_dev.max(hand_dev);
        if deviation > FRAME_TOLERANCE {
            return Err(ImpactError::FrameNotOrthonormal { deviation });
        }
        Ok(Self {
            normal,
            tangent1,
            tangent2,
        })
    }

    /// Unit normal, pointing into the object.
    pub fn normal(&self) -> Vector3<f64> {
        self.normal
    }

    /// First unit tangent.
    pub fn tangent1(&self) -> Vector3<f64> {
        self.tangent1
    }

    /// Second unit tangent, `n × t₁`.
    pub fn tangent2(&self) -> Vector3<f64> {
        self.tangent2
    }

    /// Rotation whose columns are `(t₁, t₂, n)`: maps contact-frame
    /// coordinates to world coordinates.
    pub fn to_world(&self) -> Matrix3<f64> {
        Matrix3::from_columns(&[self.tangent1, self.tangent2, self.normal])
    }

    /// World vector → contact-frame components `(t₁, t₂, n)`.
    pub fn world_to_contact(&self, v: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(
            self.tangent1.dot(v),
            self.tangent2.dot(v),
            self.normal.dot(v),
        )
    }

    /// Contact-frame components `(t₁, t₂, n)` → world vector.
    pub fn contact_to_world(&self, c: &Vector3<f64>) -> Vector3<f64> {
        self.tangent1 * c.x + self.tangent2 * c.y + self.normal * c.z
    }
}

/// Normalises `v`, rejecting non-finite or (numerically) zero vectors.
pub(crate) fn unit(name: &'static str, v: Vector3<f64>) -> Result<Vector3<f64>, ImpactError> {
    ensure_all_finite(name, v.iter())?;
    let norm = v.norm();
    if norm <= 1e-12 || !norm.is_finite() {
        return Err(ImpactError::ZeroDirection { name });
    }
    Ok(v / norm)
}

/// The state of a collision at the instant of first contact: which body,
/// where, in which frame and how fast.
///
/// The other body (usually the robot end-effector) is kinematic: its contact
/// point moves with [`CollisionKinematics::other_velocity`] (zero by default:
/// a static end-effector, as in the paper) and is not affected by the impulse.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CollisionKinematics {
    body: RigidBody,
    contact_point: Vector3<f64>,
    frame: ContactFrame,
    velocity: Vector3<f64>,
    angular_velocity: Vector3<f64>,
    other_velocity: Vector3<f64>,
}

impl CollisionKinematics {
    /// A collision of `body` at `contact_point` (world frame, m, measured from
    /// the centre of mass: the paper's `r`), with contact `frame`, pre-impact
    /// linear `velocity` of the centre of mass (m/s, world) and
    /// `angular_velocity` (rad/s, world). The other body is static.
    ///
    /// # Errors
    /// [`ImpactError::NotFinite`] for a NaN or infinite vector.
    pub fn new(
        body: RigidBody,
        contact_point: Vector3<f64>,
        frame: ContactFrame,
        velocity: Vector3<f64>,
        angular_velocity: Vector3<f64>,
    ) -> Result<Self, ImpactError> {
        ensure_all_finite("contact point", contact_point.iter())?;
        ensure_all_finite("velocity", velocity.iter())?;
        ensure_all_finite("angular velocity", angular_velocity.iter())?;
        Ok(Self {
            body,
            contact_point,
            frame,
            velocity,
            angular_velocity,
            other_velocity: Vector3::zeros(),
        })
    }

    /// The same collision with the other body's contact point moving at
    /// `other_velocity` (m/s, world; a translating end-effector).
    ///
    /// # Errors
    /// [`ImpactError::NotFinite`] for a NaN or infinite vector.
    pub fn with_other_velocity(
        mut self,
        other_velocity: Vector3<f64>,
    ) -> Result<Self, ImpactError> {
        ensure_all_finite("other velocity", other_velocity.iter())?;
        self.other_velocity = other_velocity;
        Ok(self)
    }

    /// The colliding body.
    pub fn body(&self) -> &RigidBody {
        &self.body
    }

    /// Contact point relative to the centre of mass, world frame, m.
    pub fn contact_point(&self) -> Vector3<f64> {
        self.contact_point
    }

    /// The contact frame.
    pub fn frame(&self) -> &ContactFrame {
        &self.frame
    }

    /// Pre-impact linear velocity of the centre of mass, m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.velocity
    }

    /// Pre-impact angular velocity, rad/s.
    pub fn angular_velocity(&self) -> Vector3<f64> {
        self.angular_velocity
    }

    /// Velocity of the other body's contact point, m/s (zero: static).
    pub fn other_velocity(&self) -> Vector3<f64> {
        self.other_velocity
    }

    /// Collision matrix `K = (1/m) E₃ − [r]ₓ I⁻¹ [r]ₓ` in world coordinates,
    /// 1/kg: the change of contact-point velocity per unit impulse.
    pub fn collision_matrix_world(&self) -> Matrix3<f64> {
        let rx = self.contact_point.cross_matrix();
        let k = Matrix3::identity() / self.body.mass - rx * self.body.inverse_inertia_world() * rx;
        0.5 * (k + k.transpose())
    }

    /// Collision matrix in contact-frame coordinates `(t₁, t₂, n)`.
    pub fn collision_matrix(&self) -> Matrix3<f64> {
        let r = self.frame.to_world();
        let k = r.transpose() * self.collision_matrix_world() * r;
        0.5 * (k + k.transpose())
    }

    /// Effective mass along the contact normal, `1 / (nᵀ K n)`, kg.
    pub fn normal_effective_mass(&self) -> f64 {
        let n = self.frame.normal;
        1.0 / n.dot(&(self.collision_matrix_world() * n))
    }

    /// Velocity of the object's contact point relative to the other body,
    /// `v + ω × r − v_other`, world frame, m/s.
    pub fn relative_contact_velocity_world(&self) -> Vector3<f64> {
        self.velocity + self.angular_velocity.cross(&self.contact_point) - self.other_velocity
    }

    /// [`Self::relative_contact_velocity_world`] in contact-frame components
    /// `(t₁, t₂, n)`. A negative normal component means approach.
    pub fn relative_contact_velocity(&self) -> Vector3<f64> {
        self.frame
            .world_to_contact(&self.relative_contact_velocity_world())
    }

    /// Normal component of the relative contact velocity, m/s (negative:
    /// approaching).
    pub fn normal_velocity(&self) -> f64 {
        self.frame
            .normal
            .dot(&self.relative_contact_velocity_world())
    }

    /// Angle of incidence in radians: the angle between the relative contact
    /// velocity and the normal. π (180°) is a head-on approach, π/2 (90°) a
    /// grazing one (no impact). Zero relative velocity gives π/2.
    pub fn angle_of_incidence(&self) -> f64 {
        let v = self.relative_contact_velocity_world();
        let speed = v.norm();
        if speed <= 0.0 {
            return std::f64::consts::FRAC_PI_2;
        }
        (self.frame.normal.dot(&v) / speed).clamp(-1.0, 1.0).acos()
    }

    /// Post-impact linear and angular velocity for an impulse `impulse_world`
    /// (N s, world) applied at the contact point (paper eq. 46):
    /// `Δv = Λ/m`, `Δω = I⁻¹ (r × Λ)`.
    pub fn velocities_after(&self, impulse_world: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let dv = impulse_world / self.body.mass;
        let dw = self.body.inverse_inertia_world() * self.contact_point.cross(impulse_world);
        (self.velocity + dv, self.angular_velocity + dw)
    }

    /// Kinetic energy (J) of the object in the frame translating with the
    /// other body: `½ m |v − v_other|² + ½ ωᵀ I ω`.
    pub fn kinetic_energy_of(
        &self,
        velocity: &Vector3<f64>,
        angular_velocity: &Vector3<f64>,
    ) -> f64 {
        let v = velocity - self.other_velocity;
        0.5 * self.body.mass * v.norm_squared()
            + 0.5 * angular_velocity.dot(&(self.body.inertia_world() * angular_velocity))
    }

    /// Pre-impact kinetic energy, see [`Self::kinetic_energy_of`].
    pub fn kinetic_energy(&self) -> f64 {
        self.kinetic_energy_of(&self.velocity, &self.angular_velocity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Translation3, UnitQuaternion};

    fn box_body() -> RigidBody {
        RigidBody::cuboid(4.2, Vector3::new(0.55, 0.40, 0.42), Isometry3::identity()).unwrap()
    }

    #[test]
    fn collision_matrix_matches_velocity_change_of_an_impulse() {
        let pose = Isometry3::from_parts(
            Translation3::new(1.0, -2.0, 0.5),
            UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1),
        );
        let body = RigidBody::new(
            2.0,
            Matrix3::new(0.3, 0.01, 0.0, 0.01, 0.2, 0.02, 0.0, 0.02, 0.4),
            pose,
        )
        .unwrap();
        let frame = ContactFrame::from_normal(Vector3::new(0.2, 0.1, 1.0)).unwrap();
        let kin = CollisionKinematics::new(
            body,
            Vector3::new(0.1, -0.2, 0.3),
            frame,
            Vector3::new(0.3, 0.1, -1.0),
            Vector3::new(0.5, -0.4, 0.2),
        )
        .unwrap();
        let impulse = Vector3::new(0.7, -0.3, 1.2);
        let (v, w) = kin.velocities_after(&impulse);
        let after = CollisionKinematics::new(body, kin.contact_point(), frame, v, w).unwrap();
        let dv = after.relative_contact_velocity_world() - kin.relative_contact_velocity_world();
        assert_relative_eq!(dv, kin.collision_matrix_world() * impulse, epsilon = 1e-12);
        // Contact-frame version is the same operator in other coordinates.
        let kc = kin.collision_matrix();
        let ic = frame.world_to_contact(&impulse);
        assert_relative_eq!(frame.world_to_contact(&dv), kc * ic, epsilon = 1e-12);
    }

    #[test]
    fn central_contact_has_full_normal_mass() {
        let frame = ContactFrame::from_normal(Vector3::z()).unwrap();
        let kin = CollisionKinematics::new(
            box_body(),
            Vector3::new(0.0, 0.0, -0.21),
            frame,
            Vector3::new(0.0, 0.0, -2.0),
            Vector3::zeros(),
        )
        .unwrap();
        assert_relative_eq!(kin.normal_effective_mass(), 4.2, epsilon = 1e-12);
        assert_relative_eq!(
            kin.angle_of_incidence(),
            std::f64::consts::PI,
            epsilon = 1e-12
        );
        assert!(kin.normal_velocity() < 0.0);
    }

    #[test]
    fn bad_bodies_are_rejected() {
        let id = Isometry3::identity();
        assert!(matches!(
            RigidBody::new(0.0, Matrix3::identity(), id),
            Err(ImpactError::NonPositiveMass { .. })
        ));
        assert!(matches!(
            RigidBody::new(
                1.0,
                Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0)),
                id
            ),
            Err(ImpactError::InertiaNotSpd { .. })
        ));
        let mut asym = Matrix3::identity();
        asym[(0, 1)] = 0.5;
        assert!(matches!(
            RigidBody::new(1.0, asym, id),
            Err(ImpactError::InertiaNotSpd { .. })
        ));
        assert!(matches!(
            RigidBody::new(f64::NAN, Matrix3::identity(), id),
            Err(ImpactError::NotFinite { .. })
        ));
        assert!(matches!(
            ContactFrame::from_normal(Vector3::zeros()),
            Err(ImpactError::ZeroDirection { .. })
        ));
        assert!(matches!(
            ContactFrame::from_axes(Vector3::x(), Vector3::x(), Vector3::z()),
            Err(ImpactError::FrameNotOrthonormal { .. })
        ));
    }

    #[test]
    fn frames_are_right_handed() {
        for n in [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            Vector3::new(-1.0, 2.0, 0.3),
        ] {
            let f = ContactFrame::from_normal(n).unwrap();
            assert_relative_eq!(
                f.tangent1().cross(&f.tangent2()),
                f.normal(),
                epsilon = 1e-12
            );
            assert!(ContactFrame::from_axes(f.tangent1(), f.tangent2(), f.normal()).is_ok());
        }
    }
}
