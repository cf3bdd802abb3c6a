//! Compliant contact: sphere-versus-oriented-box geometry, the normal law and
//! regularised Coulomb friction.
//!
//! Normal law (Kelvin-Voigt penalty, no adhesion): `F_n = max(0, k delta + c delta')`
//! with penetration `delta` and its rate `delta'`. Friction opposes the tangential slip
//! `v_t` with `|F_t| = min(mu F_n, c_t |v_t| / (1 + c_t h w))`, `c_t = mu F_n / v_eps`:
//! the regularised (viscous below `v_eps`) Coulomb law, made linearly implicit with the
//! contact's inverse effective mass `w` along the slip so that a stiff regularisation
//! cannot overshoot within one step `h`. With `n` frictional contacts acting on one body,
//! each uses `n w` (they share the body's inertia), which keeps the sum from overshooting.

use nalgebra::{UnitQuaternion, Vector3};

/// Where a sphere touches a box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SphereBoxContact {
    /// Penetration depth (m), > 0.
    pub depth: f64,
    /// Unit normal, world frame, from the box towards the sphere.
    pub normal: Vector3<f64>,
    /// Contact point on the box surface relative to the box centre, world frame (m).
    pub lever: Vector3<f64>,
}

/// Contact of a sphere (centre `centre`, radius `radius`) with a box (centre `box_centre`,
/// rotation `box_rotation` body to world, half extents `half`), if they overlap.
pub(crate) fn sphere_box(
    centre: &Vector3<f64>,
    radius: f64,
    box_centre: &Vector3<f64>,
    box_rotation: &UnitQuaternion<f64>,
    half: &Vector3<f64>,
) -> Option<SphereBoxContact> {
    let local = box_rotation.inverse_transform_vector(&(centre - box_centre));
    let clamped = Vector3::new(
        local.x.clamp(-half.x, half.x),
        local.y.clamp(-half.y, half.y),
        local.z.clamp(-half.z, half.z),
    );
    let outside = local - clamped;
    let distance = outside.norm();
    if distance >= radius {
        return None;
    }
    if distance > 1e-12 {
        let normal_local = outside / distance;
        return Some(SphereBoxContact {
            depth: radius - distance,
            normal: box_rotation * normal_local,
            lever: box_rotation * clamped,
        });
    }
    // Centre inside (or on) the box: push out through the nearest face.
    let gaps = half - local.abs();
    let axis = if gaps.x <= gaps.y && gaps.x <= gaps.z {
        0
    } else if gaps.y <= gaps.z {
        1
    } else {
        2
    };
    let sign = if local[axis] >= 0.0 { 1.0 } else { -1.0 };
    let mut normal_local = Vector3::zeros();
    normal_local[axis] = sign;
    let mut surface = local;
    surface[axis] = sign * half[axis];
    Some(SphereBoxContact {
        depth: radius + gaps[axis],
        normal: box_rotation * normal_local,
        lever: box_rotation * surface,
    })
}

/// Normal force of the penalty law (N): `max(0, k depth + c rate)`.
pub(crate) fn normal_force(stiffness: f64, damping: f64, depth: f64, rate: f64) -> f64 {
    (stiffness * depth + damping * rate).max(0.0)
}

/// Parameters of regularised Coulomb friction at one contact.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Friction {
    /// Coefficient.
    pub mu: f64,
    /// Regularisation speed (m/s).
    pub v_eps: f64,
    /// Time step (s).
    pub h: f64,
}

impl Friction {
    /// Friction force on the body whose tangential slip *relative to the other surface* is
    /// `slip` (m/s, tangential), under normal force `f_n`; `inverse_mass` is the contact's
    /// inverse effective mass along the slip (1/kg, both bodies, already shared).
    pub fn force(
        &self,
        slip: &Vector3<f64>,
        f_n: f64,
        inverse_mass: impl Fn(&Vector3<f64>) -> f64,
    ) -> Vector3<f64> {
        let speed = slip.norm();
        if f_n <= 0.0 || speed < 1e-15 || self.mu <= 0.0 {
            return Vector3::zeros();
        }
        let direction = slip / speed;
        let cap = self.mu * f_n;
        let c_t = cap / self.v_eps;
        let w = inverse_mass(&direction);
        let magnitude = (c_t * speed / (1.0 + c_t * self.h * w)).min(cap);
        -direction * magnitude
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_edge_and_inside_contacts() {
        let half = Vector3::new(0.275, 0.2, 0.21);
        let q = UnitQuaternion::identity();
        let c = sphere_box(
            &Vector3::new(0.3, 0.0, 0.0),
            0.04,
            &Vector3::zeros(),
            &q,
            &half,
        )
        .unwrap();
        assert!((c.depth - 0.015).abs() < 1e-12);
        assert!((c.normal - Vector3::x()).norm() < 1e-12);
        assert!((c.lever - Vector3::new(0.275, 0.0, 0.0)).norm() < 1e-12);
        assert!(sphere_box(
            &Vector3::new(0.32, 0.0, 0.0),
            0.04,
            &Vector3::zeros(),
            &q,
            &half
        )
        .is_none());
        let edge = sphere_box(
            &Vector3::new(0.29, 0.21, 0.0),
            0.04,
            &Vector3::zeros(),
            &q,
            &half,
        )
        .unwrap();
        assert!((edge.normal - Vector3::new(0.015, 0.01, 0.0).normalize()).norm() < 1e-12);
        assert!((edge.depth - (0.04 - 0.015_f64.hypot(0.01))).abs() < 1e-12);
        let inside = sphere_box(
            &Vector3::new(0.26, 0.0, 0.0),
            0.04,
            &Vector3::zeros(),
            &q,
            &half,
        )
        .unwrap();
        assert!((inside.depth - 0.055).abs() < 1e-12);
        assert!((inside.normal - Vector3::x()).norm() < 1e-12);
        let rotated = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let r = sphere_box(
            &Vector3::new(0.0, 0.3, 0.0),
            0.04,
            &Vector3::zeros(),
            &rotated,
            &half,
        )
        .unwrap();
        assert!((r.normal - Vector3::y()).norm() < 1e-12);
        assert!((r.depth - 0.015).abs() < 1e-12);
    }

    #[test]
    fn friction_is_capped_and_opposes_slip() {
        let f = Friction {
            mu: 0.5,
            v_eps: 0.005,
            h: 1e-4,
        };
        let slip = Vector3::new(1.0, 0.0, 0.0);
        let force = f.force(&slip, 100.0, |_| 0.5);
        assert!((force + Vector3::new(50.0, 0.0, 0.0)).norm() < 1e-9);
        let slow = f.force(&Vector3::new(1e-4, 0.0, 0.0), 100.0, |_| 0.5);
        assert!(slow.x < 0.0 && slow.x > -50.0);
        // The implicit form never reverses the slip within a step: h w |F| <= |v|.
        assert!(1e-4 * 0.5 * slow.norm() <= 1e-4);
        assert_eq!(normal_force(1e6, 100.0, 0.001, -100.0), 0.0);
    }
}
