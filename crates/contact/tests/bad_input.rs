//! Bad input gets a typed error or documented behaviour, never a panic.

mod common;

use common::{at_origin, selector};
use contact::prelude::*;
use contact::InputKind;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

#[test]
fn zero_contacts_is_an_error() {
    let sel = selector(Shape::cube());
    let result = sel.select(&at_origin(Vector3::x(), vec![]));
    assert!(matches!(result, Err(ContactError::NoContacts)));
}

#[test]
fn non_finite_inputs_are_named() {
    let sel = selector(Shape::cube());
    let p = Point3::new(0.0, 1.0, 0.0);
    let nan = f64::NAN;
    let err = |q: ContactQuery| match sel.select(&q) {
        Err(ContactError::NonFiniteInput { what }) => what,
        other => panic!("expected NonFiniteInput, got {other:?}"),
    };
    assert_eq!(
        err(at_origin(Vector3::new(nan, 0.0, 0.0), vec![p])),
        InputKind::LinearVelocity
    );
    assert_eq!(
        err(at_origin(Vector3::x(), vec![p, Point3::new(0.0, nan, 0.0)])),
        InputKind::InitialPoint(1)
    );
    assert_eq!(
        err(
            at_origin(Vector3::x(), vec![p]).with_angular_velocity(Vector3::new(
                0.0,
                f64::INFINITY,
                0.0
            ))
        ),
        InputKind::AngularVelocity
    );
    assert_eq!(
        err(at_origin(Vector3::x(), vec![p]).with_center_of_mass(Point3::new(nan, 0.0, 0.0))),
        InputKind::CenterOfMass
    );
    let bad_pose = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::new_unchecked(Quaternion::new(nan, 0.0, 0.0, 0.0)),
    );
    assert_eq!(
        err(ContactQuery::new(bad_pose, Vector3::x(), vec![p])),
        InputKind::Pose
    );
    assert!(sel
        .mesh()
        .project_local(&Point3::new(nan, 0.0, 0.0))
        .is_err());
}

#[test]
fn zero_velocity_keeps_the_com_and_coordination_terms() {
    // Documented behaviour: the impulse term vanishes; contacts still go to the face
    // centres nearest to them, with opposite normals.
    let sel = selector(Shape::cube());
    let result = sel
        .select(&at_origin(
            Vector3::zeros(),
            vec![Point3::new(0.1, 0.9, 0.2), Point3::new(-0.1, -0.9, 0.1)],
        ))
        .unwrap();
    assert!(result.status.is_converged());
    assert!(result.normals[0].dot(&result.normals[1]) < -0.95);
    for p in &result.points {
        assert!((p.coords.norm() - 0.5).abs() < 0.02, "{p}");
    }
}

#[test]
fn empty_and_degenerate_meshes_are_rejected_with_the_bad_triangle() {
    let v = vec![
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(1.0, 0.0, 0.0),
        Point3::new(0.0, 1.0, 0.0),
        Point3::new(0.0, 0.0, 1.0),
    ];
    assert!(matches!(
        TriangleMesh::new(vec![], vec![]),
        Err(ContactError::EmptyMesh { .. })
    ));
    assert!(matches!(
        TriangleMesh::new(v.clone(), vec![]),
        Err(ContactError::EmptyMesh { .. })
    ));
    assert!(matches!(
        TriangleMesh::new(v.clone(), vec![[0, 2, 1], [0, 1, 1]]),
        Err(ContactError::DegenerateTriangle { triangle: 1, .. })
    ));
    assert!(matches!(
        TriangleMesh::new(v.clone(), vec![[0, 2, 1], [0, 1, 7]]),
        Err(ContactError::IndexOutOfRange {
            triangle: 1,
            index: 7,
            vertices: 4
        })
    ));
    let mut nan = v.clone();
    nan[2].y = f64::NAN;
    assert!(matches!(
        TriangleMesh::new(nan, vec![[0, 2, 1]]),
        Err(ContactError::NonFiniteVertex { vertex: 2 })
    ));
    let collinear = vec![
        Point3::origin(),
        Point3::new(1.0, 1.0, 1.0),
        Point3::new(2.0, 2.0, 2.0),
    ];
    let err = TriangleMesh::new(collinear, vec![[0, 1, 2]]).unwrap_err();
    assert!(err.to_string().contains("triangle 0"), "{err}");
}

#[test]
fn inside_out_meshes_are_flipped() {
    let cube = common::mesh(Shape::cube());
    let flipped: Vec<[usize; 3]> = cube
        .triangles()
        .iter()
        .map(|t| [t[0], t[2], t[1]])
        .collect();
    let mesh = TriangleMesh::new(cube.vertices().to_vec(), flipped).unwrap();
    for t in 0..mesh.num_triangles() {
        assert_eq!(mesh.face_normal(t), cube.face_normal(t));
    }
}

#[test]
fn invalid_settings_are_rejected_before_any_search() {
    let mut settings = SelectorSettings::default();
    settings.weights = CostWeights::new(f64::NAN, 2.0, 1.0);
    assert!(matches!(
        ContactSelector::new(common::mesh(Shape::cube()), settings),
        Err(ContactError::InvalidSetting { name: "w1", .. })
    ));
}

#[test]
fn open_mesh_single_triangle_works() {
    let mesh = TriangleMesh::new(
        vec![
            Point3::new(-1.0, -1.0, 0.0),
            Point3::new(1.0, -1.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let sel = ContactSelector::new(mesh, SelectorSettings::default()).unwrap();
    let result = sel
        .select(&at_origin(Vector3::x(), vec![Point3::new(0.3, 0.2, 1.0)]))
        .unwrap();
    assert!(result.status.is_converged());
    assert!(result.points[0].z.abs() < 1e-12);
}
