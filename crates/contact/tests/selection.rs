//! Behaviour of the CD-SQP selector on the paper's shapes.

mod common;

use common::{at_origin, radial, selector};
use contact::prelude::*;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

fn assert_perpendicular_and_opposite(result: &ContactSelection, velocity: &Vector3<f64>) {
    let v = velocity.normalize();
    for (n, f) in result.normals.iter().zip(&result.face_normals) {
        assert!(n.dot(&v).abs() < 0.05, "smoothed n = {n}, v = {v}");
        assert!(f.dot(&v).abs() < 0.05, "face n = {f}, v = {v}");
    }
    let (n1, n2) = (result.normals[0], result.normals[1]);
    assert!(n1.dot(&n2) < -0.95, "n1 = {n1}, n2 = {n2}");
}

#[test]
fn cube_two_contacts_are_perpendicular_to_the_velocity_and_opposite() {
    let sel = selector(Shape::cube());
    for (velocity, initial) in [
        (
            Vector3::new(1.0, 0.0, 0.0),
            vec![Point3::new(0.2, 1.0, 0.1), Point3::new(0.3, -1.0, -0.2)],
        ),
        (
            Vector3::new(0.0, 0.0, -2.0),
            vec![Point3::new(0.9, 0.2, 0.3), Point3::new(-0.9, -0.1, 0.1)],
        ),
        // Starting on the face the velocity hits, near its edge: the search crosses the edge.
        (
            Vector3::new(1.0, 0.0, 0.0),
            vec![Point3::new(0.8, 0.47, 0.0), Point3::new(0.8, -0.47, 0.1)],
        ),
    ] {
        let result = sel.select(&at_origin(velocity, initial)).unwrap();
        assert!(result.status.is_converged(), "{:?}", result.status);
        assert_perpendicular_and_opposite(&result, &velocity);
    }
}

#[test]
fn paper_box_at_a_pose_gives_side_contacts() {
    let sel = selector(Shape::paper_box());
    let pose = Isometry3::from_parts(
        Translation3::new(0.6, -0.2, 1.1),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7),
    );
    // Velocity along the box's local x, expressed in the world.
    let velocity = pose.rotation * Vector3::new(-1.5, 0.0, 0.0);
    let initial = vec![
        pose * Point3::new(0.05, 0.5, 0.05),
        pose * Point3::new(-0.05, -0.5, 0.0),
    ];
    let result = sel
        .select(&ContactQuery::new(pose, velocity, initial))
        .unwrap();
    assert!(result.status.is_converged());
    assert_perpendicular_and_opposite(&result, &velocity);
    // Hypothesis 2: near the centres of the side faces.
    for p in &result.points {
        let local = pose.inverse_transform_point(p);
        assert!((local.y.abs() - 0.2).abs() < 1e-9);
        assert!(local.x.abs() < 0.02 && local.z.abs() < 0.02, "{local}");
    }
}

#[test]
fn cost_never_increases_across_iterations() {
    for (name, mesh) in common::all_meshes() {
        let sel = ContactSelector::new(mesh, SelectorSettings::default()).unwrap();
        for initial in [
            vec![Point3::new(0.7, 0.3, 0.2), Point3::new(-0.4, -0.6, 0.1)],
            vec![
                Point3::new(0.7, 0.3, 0.2),
                Point3::new(-0.4, -0.6, 0.1),
                Point3::new(0.0, 0.2, 0.9),
            ],
        ] {
            let query = at_origin(Vector3::new(0.3, -1.0, 0.5), initial)
                .with_angular_velocity(Vector3::new(0.0, 0.5, 1.0));
            let result = sel.select(&query).unwrap();
            for w in result.cost_history.windows(2) {
                assert!(w[1] <= w[0] + 1e-9 * (1.0 + w[0]), "{name}: {w:?}");
            }
            assert_eq!(result.cost_history.len(), result.iterations + 1);
            assert_eq!(result.iterates.len(), result.iterations + 1);
        }
    }
}

#[test]
fn torus_inner_and_outer_contacts() {
    let sel = selector(Shape::torus());
    let v = Vector3::new(0.0, 0.0, 1.0);
    let (major, minor) = (0.225, 0.075);
    // From inside the hole: the inner equator.
    let inner = sel
        .select(&at_origin(
            v,
            vec![
                Point3::new(0.05, 0.01, 0.04),
                Point3::new(-0.04, -0.02, -0.03),
            ],
        ))
        .unwrap();
    for (p, n) in inner.points.iter().zip(&inner.normals) {
        let (rho, n_radial) = radial(p, n);
        assert!(rho < major - 0.9 * minor, "inner rho = {rho}");
        assert!(n_radial < -0.95, "inner normal {n}");
    }
    // From outside: the outer equator.
    let outer = sel
        .select(&at_origin(
            v,
            vec![Point3::new(0.5, 0.1, 0.06), Point3::new(-0.5, 0.05, -0.05)],
        ))
        .unwrap();
    for (p, n) in outer.points.iter().zip(&outer.normals) {
        let (rho, n_radial) = radial(p, n);
        assert!(rho > major + 0.9 * minor, "outer rho = {rho}");
        assert!(n_radial > 0.95, "outer normal {n}");
    }
    assert!(inner.normals[0].dot(&inner.normals[1]) < -0.9);
    assert!(outer.normals[0].dot(&outer.normals[1]) < -0.9);
}

#[test]
fn clarabel_and_closed_form_give_the_same_search() {
    for shape in [
        Shape::cube(),
        Shape::paper_box(),
        Shape::torus(),
        Shape::dodecahedron(),
    ] {
        let mesh = common::mesh(shape);
        let exact = ContactSelector::new(mesh.clone(), SelectorSettings::default()).unwrap();
        let ipm = ContactSelector::new(
            mesh,
            SelectorSettings::default().with_qp_backend(QpBackend::Clarabel),
        )
        .unwrap();
        let query = at_origin(
            Vector3::new(1.0, 0.2, -0.3),
            vec![Point3::new(0.3, 0.8, 0.1), Point3::new(-0.2, -0.7, 0.3)],
        );
        let a = exact.select(&query).unwrap();
        let b = ipm.select(&query).unwrap();
        assert_eq!(a.iterations, b.iterations, "{}", shape.name());
        for (p, q) in a.points.iter().zip(&b.points) {
            assert!((p - q).norm() < 1e-6, "{}: {p} vs {q}", shape.name());
        }
    }
}

#[test]
fn three_and_four_contacts_spread_around_the_sphere() {
    let sel = selector(Shape::sphere());
    let v = Vector3::new(0.0, 0.0, 1.0);
    for k in [3usize, 4] {
        let initial = (0..k)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / k as f64 + 0.3;
                Point3::new(a.cos(), a.sin(), 0.3)
            })
            .collect();
        let result = sel.select(&at_origin(v, initial)).unwrap();
        let target = (std::f64::consts::TAU / k as f64).cos();
        for i in 0..k {
            let (n, m) = (result.normals[i], result.normals[(i + 1) % k]);
            assert!(n.z.abs() < 0.1, "K = {k}: n = {n}");
            assert!((n.dot(&m) - target).abs() < 0.15, "K = {k}: {}", n.dot(&m));
        }
    }
}
