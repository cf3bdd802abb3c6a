//! Fixtures shared by the integration tests.
#![allow(dead_code)]

use contact::prelude::*;
use nalgebra::{Isometry3, Point3, Vector3};

/// Every generator shape at its default resolution, with its name.
pub fn all_meshes() -> Vec<(&'static str, TriangleMesh)> {
    [
        Shape::cube(),
        Shape::paper_box(),
        Shape::sphere(),
        Shape::dodecahedron(),
        Shape::torus(),
    ]
    .into_iter()
    .map(|s| {
        let mesh = TriangleMesh::from_shape(s, MeshResolution::default()).expect("generator mesh");
        (s.name(), mesh)
    })
    .collect()
}

pub fn mesh(shape: Shape) -> TriangleMesh {
    TriangleMesh::from_shape(shape, MeshResolution::default()).expect("generator mesh")
}

pub fn selector(shape: Shape) -> ContactSelector {
    ContactSelector::new(mesh(shape), SelectorSettings::default()).expect("selector")
}

pub fn at_origin(velocity: Vector3<f64>, initial: Vec<Point3<f64>>) -> ContactQuery {
    ContactQuery::new(Isometry3::identity(), velocity, initial)
}

/// Radial distance from the z axis and the radial component of a normal.
pub fn radial(p: &Point3<f64>, n: &Vector3<f64>) -> (f64, f64) {
    let r = Vector3::new(p.x, p.y, 0.0);
    (r.norm(), n.dot(&r.normalize()))
}
