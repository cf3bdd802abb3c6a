//! Every returned point lies on the surface, for every shape, pose and start (proptest).

mod common;

use contact::prelude::*;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use std::sync::OnceLock;

fn selectors() -> &'static Vec<(&'static str, ContactSelector)> {
    static SELECTORS: OnceLock<Vec<(&'static str, ContactSelector)>> = OnceLock::new();
    SELECTORS.get_or_init(|| {
        common::all_meshes()
            .into_iter()
            .map(|(name, mesh)| {
                let selector = ContactSelector::new(mesh, SelectorSettings::default());
                (name, selector.expect("selector"))
            })
            .collect()
    })
}

fn point() -> impl Strategy<Value = Point3<f64>> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64).prop_map(|(x, y, z)| Point3::new(x, y, z))
}

fn vector(scale: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-scale..scale, -scale..scale, -scale..scale).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

proptest! {
    #[test]
    fn returned_points_lie_on_the_surface(
        shape in 0usize..5,
        initial in proptest::collection::vec(point(), 1..4),
        velocity in vector(3.0),
        omega in proptest::option::of(vector(2.0)),
        translation in vector(2.0),
        angles in (-3.0..3.0f64, -1.5..1.5f64, -3.0..3.0f64),
    ) {
        let (name, selector) = &selectors()[shape];
        let pose = Isometry3::from_parts(
            Translation3::from(translation),
            UnitQuaternion::from_euler_angles(angles.0, angles.1, angles.2),
        );
        let initial: Vec<_> = initial.iter().map(|p| pose * p).collect();
        let mut query = ContactQuery::new(pose, velocity, initial.clone());
        if let Some(w) = omega {
            query = query.with_angular_velocity(w);
        }
        let result = selector.select(&query).unwrap();
        prop_assert_eq!(result.points.len(), initial.len());
        for (k, p) in result.points.iter().enumerate() {
            let distance = selector.mesh().project(&pose, p).unwrap().distance;
            prop_assert!(distance < 1e-9, "{}: contact {} is {} m off the surface", name, k, distance);
            prop_assert!((result.normals[k].norm() - 1.0).abs() < 1e-12);
            prop_assert!((result.face_normals[k].norm() - 1.0).abs() < 1e-12);
        }
        for w in result.cost_history.windows(2) {
            prop_assert!(w[1] <= w[0] + 1e-9 * (1.0 + w[0]));
        }
    }
}
