//! Meshes written to OBJ and STL and read back give the generator's result.

mod common;

use common::at_origin;
use contact::prelude::*;
use nalgebra::{Point3, Vector3};
use std::path::PathBuf;

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("contact-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn search(mesh: TriangleMesh) -> ContactSelection {
    let selector = ContactSelector::new(mesh, SelectorSettings::default()).unwrap();
    selector
        .select(&at_origin(
            Vector3::new(0.8, -0.3, 0.4),
            vec![Point3::new(0.2, 0.9, 0.1), Point3::new(-0.3, -0.8, 0.05)],
        ))
        .unwrap()
}

#[test]
fn obj_and_stl_round_trips_give_the_same_contacts() {
    let dir = temp_dir("files");
    for shape in [
        Shape::cube(),
        Shape::dodecahedron(),
        Shape::torus(),
        Shape::sphere(),
    ] {
        let generated = common::mesh(shape);
        let obj = dir.join(format!("{}.obj", shape.name()));
        let stl = dir.join(format!("{}.STL", shape.name()));
        generated
            .write_obj(&mut std::fs::File::create(&obj).unwrap())
            .unwrap();
        generated
            .write_stl(&mut std::fs::File::create(&stl).unwrap())
            .unwrap();
        let from_obj = TriangleMesh::from_file(&obj).unwrap();
        let from_stl = TriangleMesh::from_file(&stl).unwrap();
        assert_eq!(from_obj.num_triangles(), generated.num_triangles());
        assert_eq!(from_stl.num_triangles(), generated.num_triangles());
        // STL merges vertices and stores single precision; OBJ keeps f64.
        assert_eq!(from_obj.vertices().len(), generated.vertices().len());
        let reference = search(generated);
        for (label, mesh, tol) in [("obj", from_obj, 1e-9), ("stl", from_stl, 1e-5)] {
            let result = search(mesh);
            assert_eq!(
                result.iterations,
                reference.iterations,
                "{} {label}",
                shape.name()
            );
            for (p, q) in result.points.iter().zip(&reference.points) {
                assert!((p - q).norm() < tol, "{} {label}: {p} vs {q}", shape.name());
            }
            for (n, m) in result.normals.iter().zip(&reference.normals) {
                assert!(
                    (n - m).norm() < 100.0 * tol,
                    "{} {label}: {n} vs {m}",
                    shape.name()
                );
            }
        }
    }
}
