//! Physical invariants of the compliant impact model over random collisions.

mod common;

use approx::assert_relative_eq;
use common::*;
use impact::prelude::*;
use impact::{ImpactPhase, SlipMode};
use nalgebra::{Isometry3, Matrix3, Vector3};
use proptest::prelude::*;

proptest! {
    #[test]
    fn energy_friction_cone_and_separation(kin in approaching_collision(), mat in material()) {
        let out = compliant().solve(&kin, &mat).expect("compliant solve");
        prop_assert!(out.is_impact());
        // Kinetic energy never grows.
        prop_assert!(out.kinetic_energy_after <= out.kinetic_energy_before * (1.0 + 1e-9),
            "KE {} -> {}", out.kinetic_energy_before, out.kinetic_energy_after);
        // Coulomb: the tangential impulse stays inside the cone.
        prop_assert!(out.tangential_impulse_norm() <= mat.friction * out.normal_impulse * (1.0 + 1e-7) + 1e-12,
            "|Λt| = {} > μ Λn = {}", out.tangential_impulse_norm(), mat.friction * out.normal_impulse);
        // The bodies separate (or at least stop approaching).
        let tol = 1e-7 * kin.relative_contact_velocity().norm();
        prop_assert!(out.contact_velocity_after.z >= -tol, "v_n+ = {}", out.contact_velocity_after.z);
        prop_assert!(out.normal_impulse > 0.0);
        // Post-impact velocities are the impulse's (eq. 46).
        let (v, w) = kin.velocities_after(&out.impulse);
        prop_assert!((v - out.velocity_after).norm() <= 1e-12 * (1.0 + v.norm()));
        prop_assert!((w - out.angular_velocity_after).norm() <= 1e-12 * (1.0 + w.norm()));
    }

    #[test]
    fn frictionless_compliant_matches_closed_form(kin in approaching_collision(), mat in material()) {
        let mat = mat.with_friction(0.0);
        let compliant = compliant().solve(&kin, &mat).expect("compliant solve");
        let closed = ImpactModel::Frictionless.solve(&kin, &mat).expect("closed form");
        let expected = kin.normal_effective_mass() * (1.0 + mat.restitution) * (-kin.normal_velocity());
        prop_assert!((closed.normal_impulse - expected).abs() <= 1e-12 * expected);
        prop_assert!((compliant.normal_impulse - expected).abs() <= 1e-6 * expected,
            "{} vs {}", compliant.normal_impulse, expected);
        prop_assert!(compliant.tangential_impulse_norm() <= 1e-12 * expected);
        prop_assert!((compliant.impulse - closed.impulse).norm() <= 1e-6 * expected);
    }

    #[test]
    fn mirrored_tangential_velocity_mirrors_the_impulse(
        mass in 0.5..10.0_f64,
        moments in (0.01..1.0_f64, 0.01..1.0_f64, 0.01..1.0_f64),
        (rx, rz) in (-0.4..0.4_f64, -0.4..0.0_f64),
        v in vector(3.0),
        w in vector(3.0),
        mat in material(),
    ) {
        // Body symmetric under y → −y; contact in the x-z plane; frame = world.
        let body = RigidBody::new(mass, Matrix3::from_diagonal(&Vector3::new(moments.0, moments.1, moments.2)),
            Isometry3::identity()).expect("valid body");
        let frame = ContactFrame::from_axes(Vector3::x(), Vector3::y(), Vector3::z()).expect("frame");
        let r = Vector3::new(rx, 0.0, rz);
        let kin = CollisionKinematics::new(body, r, frame, v, w).expect("kinematics");
        prop_assume!(kin.normal_velocity() < -0.01);
        // Mirror: polar vectors flip y, axial vectors flip x and z.
        let mirrored = CollisionKinematics::new(body, r, frame, Vector3::new(v.x, -v.y, v.z),
            Vector3::new(-w.x, w.y, -w.z)).expect("kinematics");
        let cv = kin.relative_contact_velocity();
        let cm = mirrored.relative_contact_velocity();
        prop_assert!((cm - Vector3::new(cv.x, -cv.y, cv.z)).norm() < 1e-12 * (1.0 + cv.norm()));
        let a = compliant().solve(&kin, &mat).expect("solve");
        let b = compliant().solve(&mirrored, &mat).expect("solve mirrored");
        let scale = a.total_impulse_norm();
        prop_assert!((b.normal_impulse - a.normal_impulse).abs() <= 1e-9 * scale);
        prop_assert!((b.tangential_impulse.x - a.tangential_impulse.x).abs() <= 1e-9 * scale);
        prop_assert!((b.tangential_impulse.y + a.tangential_impulse.y).abs() <= 1e-9 * scale);
    }

    #[test]
    fn plastic_sticking_central_contact_stops_the_contact_point(
        b in body(), n in unit_vector(), v in vector(3.0), approach in 0.05..3.0_f64, w in vector(3.0),
    ) {
        // Contact at the centre of mass: K = E/m, tangential and normal
        // springs oscillate in step for η₀ = 1, so with e = 0 and μ large
        // the contact point ends at rest.
        let frame = ContactFrame::from_normal(n).expect("frame");
        let v = v - n * (n.dot(&v) + approach);
        let kin = CollisionKinematics::new(b, Vector3::zeros(), frame, v, w).expect("kinematics");
        // Sticking from the start: |v_t| < μη₀²|v_n| (here with margin).
        let c = kin.relative_contact_velocity();
        prop_assume!(c.x.hypot(c.y) < 25.0 * -c.z);
        let mat = ContactMaterial::new(0.0, 50.0, 1.0).expect("material");
        let out = compliant().solve(&kin, &mat).expect("solve");
        let speed = kin.relative_contact_velocity().norm();
        prop_assert!(out.contact_velocity_after.norm() <= 1e-6 * speed, "v+ = {:?}", out.contact_velocity_after);
        // The algebraic baseline stops it too, at any central (r ∥ n) contact.
        let r = -0.3 * frame.normal();
        let kin = CollisionKinematics::new(b, r, frame, v, w).expect("kinematics");
        if kin.normal_velocity() < 0.0 {
            let out = ImpactModel::NewtonCoulomb.solve(&kin, &mat).expect("newton");
            prop_assert!(out.contact_velocity_after.norm() <= 1e-9 * (1.0 + kin.relative_contact_velocity().norm()));
        }
    }

    #[test]
    fn trace_is_consistent(kin in approaching_collision(), mat in material()) {
        let out = compliant().solve(&kin, &mat).expect("solve");
        let trace = out.trace.as_ref().expect("trace on by default");
        let first = trace.points.first().expect("points");
        let last = trace.points.last().expect("points");
        prop_assert_eq!(first.lambda_z, 0.0);
        prop_assert!(last.energy_z == 0.0);
        prop_assert!((last.lambda_z - out.normal_impulse).abs() <= 1e-12 * out.normal_impulse);
        let mut seen_restitution = false;
        for pair in trace.points.windows(2) {
            prop_assert!(pair[1].lambda_z >= pair[0].lambda_z - 1e-15);
            if pair[0].phase == ImpactPhase::Restitution {
                prop_assert_eq!(pair[1].phase, ImpactPhase::Restitution);
                seen_restitution = true;
            }
        }
        prop_assert!(seen_restitution || mat.restitution == 0.0);
        for p in &trace.points {
            let eta = match p.phase {
                ImpactPhase::Compression => mat.stiffness_ratio,
                ImpactPhase::Restitution => mat.stiffness_ratio / mat.restitution,
            };
            let cone = mat.friction * mat.friction * eta * eta * p.energy_z;
            prop_assert!(p.energy_x + p.energy_y <= cone * (1.0 + 1e-6) + 1e-15);
            if p.mode == SlipMode::Slip && mat.friction > 0.0 {
                prop_assert!((p.energy_x + p.energy_y - cone).abs() <= 1e-6 * cone.max(1e-300) + 1e-15);
            }
        }
    }

    #[test]
    fn separating_contacts_are_no_impact(b in body(), r in vector(0.5), n in unit_vector(), v in vector(3.0), w in vector(3.0)) {
        let frame = ContactFrame::from_normal(n).expect("frame");
        let kin = CollisionKinematics::new(b, r, frame, v, w).expect("kinematics");
        prop_assume!(kin.normal_velocity() >= 0.0);
        for model in [compliant(), ImpactModel::Frictionless, ImpactModel::NewtonCoulomb] {
            let out = model.solve(&kin, &ContactMaterial::default()).expect("solve");
            prop_assert_eq!(out.status, ImpactStatus::NoImpact);
            prop_assert_eq!(out.total_impulse_norm(), 0.0);
            prop_assert_eq!(out.velocity_after, kin.velocity());
        }
    }

    #[test]
    fn garbage_input_is_an_error_not_a_panic(
        m in prop::num::f64::ANY,
        d in prop::num::f64::ANY,
        x in prop::num::f64::ANY,
        e in prop::num::f64::ANY,
        mu in prop::num::f64::ANY,
    ) {
        let _ = RigidBody::new(m, Matrix3::from_diagonal(&Vector3::new(d, 1.0, 1.0)), Isometry3::identity());
        let _ = ContactFrame::from_normal(Vector3::new(x, 0.0, 0.0));
        let _ = ContactMaterial::new(e, mu, d);
        if let Ok(body) = RigidBody::new(1.0, Matrix3::identity(), Isometry3::identity()) {
            let frame = ContactFrame::from_normal(Vector3::z()).expect("frame");
            let kin = CollisionKinematics::new(body, Vector3::new(0.0, 0.0, -0.1), frame,
                Vector3::new(x, 0.0, -1.0), Vector3::zeros());
            if let Ok(kin) = kin {
                let mut mat = ContactMaterial::default();
                mat.restitution = e;
                mat.friction = mu;
                for model in [compliant(), ImpactModel::Frictionless, ImpactModel::NewtonCoulomb] {
                    let _ = model.solve(&kin, &mat);
                }
            }
        }
    }
}

#[test]
fn invalid_inputs_give_typed_errors() {
    let body = RigidBody::cuboid(1.0, Vector3::new(0.2, 0.2, 0.2), Isometry3::identity()).unwrap();
    let frame = ContactFrame::from_normal(Vector3::z()).unwrap();
    assert!(matches!(
        CollisionKinematics::new(
            body,
            Vector3::zeros(),
            frame,
            Vector3::new(f64::NAN, 0.0, 0.0),
            Vector3::zeros()
        ),
        Err(ImpactError::NotFinite { .. })
    ));
    assert!(matches!(
        CollisionKinematics::new(
            body,
            Vector3::zeros(),
            frame,
            Vector3::zeros(),
            Vector3::new(0.0, f64::INFINITY, 0.0)
        ),
        Err(ImpactError::NotFinite { .. })
    ));
    let kin = CollisionKinematics::new(
        body,
        Vector3::new(0.0, 0.0, -0.1),
        frame,
        Vector3::new(0.0, 0.0, -1.0),
        Vector3::zeros(),
    )
    .unwrap();
    let mut mat = ContactMaterial::default();
    mat.friction = -0.1;
    for model in [
        compliant(),
        ImpactModel::Frictionless,
        ImpactModel::NewtonCoulomb,
    ] {
        assert!(matches!(
            model.solve(&kin, &mat),
            Err(ImpactError::NegativeFriction { .. })
        ));
    }
    let mut mat = ContactMaterial::default();
    mat.restitution = 1.5;
    assert!(matches!(
        compliant().solve(&kin, &mat),
        Err(ImpactError::RestitutionOutOfRange { .. })
    ));
    let bad = ImpactModel::Compliant(CompliantSettings::default().with_steps_per_quarter_period(1));
    assert!(matches!(
        bad.solve(&kin, &ContactMaterial::default()),
        Err(ImpactError::ParameterOutOfRange { .. })
    ));
    assert!(matches!(
        RigidBody::new(-1.0, Matrix3::identity(), Isometry3::identity()),
        Err(ImpactError::NonPositiveMass { .. })
    ));
}

#[test]
fn elastic_frictionless_impact_conserves_energy() {
    let body = RigidBody::cuboid(3.0, Vector3::new(0.3, 0.2, 0.5), Isometry3::identity()).unwrap();
    let frame = ContactFrame::from_normal(Vector3::new(0.1, 0.2, 1.0)).unwrap();
    let kin = CollisionKinematics::new(
        body,
        Vector3::new(0.1, -0.05, -0.25),
        frame,
        Vector3::new(0.5, 0.2, -1.5),
        Vector3::new(0.3, -1.0, 0.2),
    )
    .unwrap();
    let out = compliant()
        .solve(&kin, &ContactMaterial::new(1.0, 0.0, 1.0).unwrap())
        .unwrap();
    assert_relative_eq!(
        out.kinetic_energy_after,
        out.kinetic_energy_before,
        max_relative = 1e-9
    );
    assert_relative_eq!(
        out.contact_velocity_after.z,
        -out.contact_velocity_before.z,
        max_relative = 1e-7
    );
}
