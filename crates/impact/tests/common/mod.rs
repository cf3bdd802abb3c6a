//! Shared proptest strategies and fixtures for the integration tests.
#![allow(dead_code)]

use impact::prelude::*;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

/// A vector with entries in `[-r, r]`.
pub fn vector(r: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A unit vector (rejecting near-zero draws).
pub fn unit_vector() -> impl Strategy<Value = Vector3<f64>> {
    vector(1.0)
        .prop_filter("non-degenerate", |v| v.norm() > 0.1)
        .prop_map(|v| v.normalize())
}

/// A random rigid body: mass 0.1–20 kg, principal moments 0.005–2 kg m²
/// (a valid SPD inertia), random principal axes and pose.
pub fn body() -> impl Strategy<Value = RigidBody> {
    (
        0.1..20.0_f64,
        (0.005..2.0_f64, 0.005..2.0_f64, 0.005..2.0_f64),
        (-3.1..3.1_f64, -1.5..1.5_f64, -3.1..3.1_f64),
        (-3.1..3.1_f64, -1.5..1.5_f64, -3.1..3.1_f64),
        vector(5.0),
    )
        .prop_map(|(m, (a, b, c), (r1, p1, y1), (r2, p2, y2), t)| {
            let axes = Rotation3::from_euler_angles(r1, p1, y1);
            let inertia = axes.matrix()
                * Matrix3::from_diagonal(&Vector3::new(a, b, c))
                * axes.matrix().transpose();
            let pose = Isometry3::from_parts(
                Translation3::from(t),
                UnitQuaternion::from_euler_angles(r2, p2, y2),
            );
            RigidBody::new(m, inertia, pose).expect("valid random body")
        })
}

/// A contact material with `e ∈ [0, 1]`, `μ ∈ [0, 1.2]`, `η₀ ∈ [0.6, 2]`.
pub fn material() -> impl Strategy<Value = ContactMaterial> {
    (0.0..=1.0_f64, 0.0..1.2_f64, 0.6..2.0_f64)
        .prop_map(|(e, mu, eta)| ContactMaterial::new(e, mu, eta).expect("valid random material"))
}

/// A random approaching collision: random body, contact point within 0.5 m of
/// the centre of mass, random normal, velocities with `v_n < −0.01 m/s`.
pub fn approaching_collision() -> impl Strategy<Value = CollisionKinematics> {
    (body(), vector(0.5), unit_vector(), vector(3.0), vector(3.0))
        .prop_map(|(b, r, n, v, w)| {
            let frame = ContactFrame::from_normal(n).expect("unit normal");
            CollisionKinematics::new(b, r, frame, v, w).expect("finite data")
        })
        .prop_filter("approaching", |k| k.normal_velocity() < -0.01)
}

/// Compliant model at default accuracy.
pub fn compliant() -> ImpactModel {
    ImpactModel::default()
}
