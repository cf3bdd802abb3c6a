//! Mesh generators for the paper's test objects, each centred at the origin.

use crate::error::{require_positive as positive, ContactError};
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// A generated shape; dimensions in metres, centred at the origin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Shape {
    /// A cube with edges along the axes.
    Cube {
        /// Edge length (m).
        side: f64,
    },
    /// A rectangular box with edges along the axes.
    Box {
        /// Edge lengths along x, y, z (m).
        size: Vector3<f64>,
    },
    /// A UV sphere (poles on the z axis).
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A regular dodecahedron (12 pentagons, each split into 3 triangles).
    Dodecahedron {
        /// Edge length (m).
        side: f64,
    },
    /// A torus around the z axis.
    Torus {
        /// Distance from the centre to the tube centre line (m).
        major_radius: f64,
        /// Tube radius (m).
        minor_radius: f64,
    },
}

impl Shape {
    /// The paper's cube: side 1.0 m.
    pub fn cube() -> Self {
        Shape::Cube { side: 1.0 }
    }

    /// The paper's sphere: radius 0.5 m.
    pub fn sphere() -> Self {
        Shape::Sphere { radius: 0.5 }
    }

    /// The paper's dodecahedron: side 0.3 m.
    pub fn dodecahedron() -> Self {
        Shape::Dodecahedron { side: 0.3 }
    }

    /// The paper's torus: R = 0.225 m, r = 0.075 m, around z.
    pub fn torus() -> Self {
        Shape::Torus {
            major_radius: 0.225,
            minor_radius: 0.075,
        }
    }

    /// The paper's catching box: 0.55 x 0.40 x 0.42 m.
    pub fn paper_box() -> Self {
        Shape::Box {
            size: Vector3::new(0.55, 0.40, 0.42),
        }
    }

    /// The shape's name: `cube`, `box`, `sphere`, `dodecahedron` or `torus`.
    pub fn name(&self) -> &'static str {
        match self {
            Shape::Cube { .. } => "cube",
            Shape::Box { .. } => "box",
            Shape::Sphere { .. } => "sphere",
            Shape::Dodecahedron { .. } => "dodecahedron",
            Shape::Torus { .. } => "torus",
        }
    }
}

/// Tessellation of the curved generators (sphere, torus); ignored by the polyhedra.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct MeshResolution {
    /// Divisions around the z axis (longitude for the sphere, along the tube's centre line
    /// for the torus); at least 3. Default 48.
    pub segments: usize,
    /// Divisions across (latitude bands of the sphere, around the tube of the torus); at
    /// least 3. Default 24. The default sphere has 2,208 triangles, the torus 2,304.
    pub rings: usize,
}

impl Default for MeshResolution {
    fn default() -> Self {
        Self {
            segments: 48,
            rings: 24,
        }
    }
}

impl MeshResolution {
    /// A resolution with the given divisions.
    pub fn new(segments: usize, rings: usize) -> Self {
        Self { segments, rings }
    }

    /// Checks that both divisions are at least 3.
    ///
    /// # Errors
    /// [`ContactError::InvalidSetting`] otherwise.
    pub fn validate(&self) -> Result<(), ContactError> {
        for (name, value) in [("segments", self.segments), ("rings", self.rings)] {
            if value < 3 {
                return Err(ContactError::InvalidSetting {
                    name,
                    value: value as f64,
                    requirement: "must be at least 3",
                });
            }
        }
        Ok(())
    }
}

type RawMesh = (Vec<Point3<f64>>, Vec<[usize; 3]>);

pub(crate) fn build(shape: Shape, resolution: MeshResolution) -> Result<RawMesh, ContactError> {
    match shape {
        Shape::Cube { side } => {
            positive("side", side)?;
            Ok(cuboid(Vector3::repeat(side)))
        }
        Shape::Box { size } => {
            for value in size.iter() {
                positive("size", *value)?;
            }
            Ok(cuboid(size))
        }
        Shape::Sphere { radius } => {
            positive("radius", radius)?;
            resolution.validate()?;
            Ok(uv_sphere(radius, resolution))
        }
        Shape::Dodecahedron { side } => {
            positive("side", side)?;
            Ok(dodecahedron(side))
        }
        Shape::Torus {
            major_radius,
            minor_radius,
        } => {
            positive("major_radius", major_radius)?;
            positive("minor_radius", minor_radius)?;
            if minor_radius >= major_radius {
                return Err(ContactError::InvalidSetting {
                    name: "minor_radius",
                    value: minor_radius,
                    requirement: "must be smaller than major_radius",
                });
            }
            resolution.validate()?;
            Ok(torus(major_radius, minor_radius, resolution))
        }
    }
}

/// Two counter-clockwise triangles for the quad a-b-c-d.
fn quad(triangles: &mut Vec<[usize; 3]>, a: usize, b: usize, c: usize, d: usize) {
    triangles.push([a, b, c]);
    triangles.push([a, c, d]);
}

fn cuboid(size: Vector3<f64>) -> RawMesh {
    let half = size / 2.0;
    let mut vertices = Vec::with_capacity(24);
    let mut triangles = Vec::with_capacity(12);
    for axis in 0..3 {
        let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
        for sign in [1.0, -1.0] {
            let mut corner = |su: f64, sw: f64| {
                let mut p = Vector3::zeros();
                p[axis] = sign * half[axis];
                p[u] = su * half[u];
                p[w] = sw * half[w];
                vertices.push(Point3::from(p));
                vertices.len() - 1
            };
            // e_u x e_w = e_axis, so (-,-),(+,-),(+,+),(-,+) is counter-clockwise about +axis.
            let ids = [
                corner(-1.0, -1.0),
                corner(1.0, -1.0),
                corner(1.0, 1.0),
                corner(-1.0, 1.0),
            ];
            if sign > 0.0 {
                quad(&mut triangles, ids[0], ids[1], ids[2], ids[3]);
            } else {
                quad(&mut triangles, ids[3], ids[2], ids[1], ids[0]);
            }
        }
    }
    (vertices, triangles)
}

fn uv_sphere(radius: f64, res: MeshResolution) -> RawMesh {
    let (n_u, n_v) = (res.segments, res.rings);
    let mut vertices = vec![
        Point3::new(0.0, 0.0, -radius),
        Point3::new(0.0, 0.0, radius),
    ];
    let (south, north) = (0, 1);
    // Ring j (1..n_v-1) at latitude -pi/2 + pi j / n_v.
    let ring = |j: usize, i: usize| 2 + (j - 1) * n_u + i % n_u;
    for j in 1..n_v {
        let lat = -FRAC_PI_2 + PI * j as f64 / n_v as f64;
        for i in 0..n_u {
            let lon = TAU * i as f64 / n_u as f64;
            vertices.push(Point3::new(
                radius * lat.cos() * lon.cos(),
                radius * lat.cos() * lon.sin(),
                radius * lat.sin(),
            ));
        }
    }
    let mut triangles = Vec::with_capacity(2 * n_u * (n_v - 1));
    for i in 0..n_u {
        triangles.push([south, ring(1, i + 1), ring(1, i)]);
        triangles.push([north, ring(n_v - 1, i), ring(n_v - 1, i + 1)]);
        for j in 1..n_v - 1 {
            quad(
                &mut triangles,
                ring(j, i),
                ring(j, i + 1),
                ring(j + 1, i + 1),
                ring(j + 1, i),
            );
        }
    }
    (vertices, triangles)
}

fn torus(major: f64, minor: f64, res: MeshResolution) -> RawMesh {
    let (n_u, n_v) = (res.segments, res.rings);
    let id = |i: usize, j: usize| (i % n_u) * n_v + j % n_v;
    let mut vertices = Vec::with_capacity(n_u * n_v);
    for i in 0..n_u {
        let u = TAU * i as f64 / n_u as f64;
        for j in 0..n_v {
            let v = TAU * j as f64 / n_v as f64;
            let rho = major + minor * v.cos();
            vertices.push(Point3::new(rho * u.cos(), rho * u.sin(), minor * v.sin()));
        }
    }
    let mut triangles = Vec::with_capacity(2 * n_u * n_v);
    for i in 0..n_u {
        for j in 0..n_v {
            // dp/du x dp/dv points outward, so (i,j),(i+1,j),(i+1,j+1),(i,j+1) is CCW.
            quad(
                &mut triangles,
                id(i, j),
                id(i + 1, j),
                id(i + 1, j + 1),
                id(i, j + 1),
            );
        }
    }
    (vertices, triangles)
}

fn dodecahedron(side: f64) -> RawMesh {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let inv = 1.0 / phi;
    // Unit-coordinate dodecahedron has edge length 2/phi.
    let scale = side * phi / 2.0;
    let mut unit = Vec::with_capacity(20);
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                unit.push(Vector3::new(sx, sy, sz));
            }
        }
    }
    for s1 in [-1.0, 1.0] {
        for s2 in [-1.0, 1.0] {
            unit.push(Vector3::new(0.0, s1 * inv, s2 * phi));
            unit.push(Vector3::new(s1 * inv, s2 * phi, 0.0));
            unit.push(Vector3::new(s1 * phi, 0.0, s2 * inv));
        }
    }
    let vertices: Vec<Point3<f64>> = unit.iter().map(|v| Point3::from(v * scale)).collect();
    let mut triangles = Vec::with_capacity(36);
    for s1 in [-1.0, 1.0] {
        for s2 in [-1.0, 1.0] {
            for normal in [
                Vector3::new(0.0, s1 * phi, s2),
                Vector3::new(s2, 0.0, s1 * phi),
                Vector3::new(s1 * phi, s2, 0.0),
            ] {
                pentagon_fan(&unit, &normal.normalize(), &mut triangles);
            }
        }
    }
    (vertices, triangles)
}

/// Triangulates the face whose outward normal is `normal`: the five vertices farthest along
/// it, ordered counter-clockwise about it, as a fan.
fn pentagon_fan(unit: &[Vector3<f64>], normal: &Vector3<f64>, triangles: &mut Vec<[usize; 3]>) {
    let top = unit
        .iter()
        .map(|v| v.dot(normal))
        .fold(f64::NEG_INFINITY, f64::max);
    let mut face: Vec<usize> = (0..unit.len())
        .filter(|&i| unit.get(i).is_some_and(|v| v.dot(normal) > top - 1e-9))
        .collect();
    let [tx, ty] = super::TriangleMesh::tangent_basis(normal);
    let angle = |i: &usize| {
        let v = unit.get(*i).copied().unwrap_or_else(Vector3::zeros);
        v.dot(&ty).atan2(v.dot(&tx))
    };
    face.sort_by(|a, b| angle(a).total_cmp(&angle(b)));
    for w in 1..face.len().saturating_sub(1) {
        if let (Some(&a), Some(&b), Some(&c)) = (face.first(), face.get(w), face.get(w + 1)) {
            triangles.push([a, b, c]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::TriangleMesh;

    fn all_shapes() -> Vec<Shape> {
        vec![
            Shape::cube(),
            Shape::paper_box(),
            Shape::sphere(),
            Shape::dodecahedron(),
            Shape::torus(),
        ]
    }

    #[test]
    fn triangle_counts() {
        let res = MeshResolution::default();
        let count = |s| {
            TriangleMesh::from_shape(s, res)
                .map(|m| m.num_triangles())
                .ok()
        };
        assert_eq!(count(Shape::cube()), Some(12));
        assert_eq!(count(Shape::dodecahedron()), Some(36));
        assert_eq!(count(Shape::sphere()), Some(2 * 48 * 23));
        assert_eq!(count(Shape::torus()), Some(2 * 48 * 24));
    }

    #[test]
    fn convex_shapes_have_outward_normals() {
        for shape in all_shapes() {
            if matches!(shape, Shape::Torus { .. }) {
                continue;
            }
            let mesh = TriangleMesh::from_shape(shape, MeshResolution::default()).unwrap();
            for (t, tri) in mesh.triangles().iter().enumerate() {
                let [a, b, c] = crate::mesh::corners(mesh.vertices(), tri);
                let centroid = (a.coords + b.coords + c.coords) / 3.0;
                let n = mesh.face_normal(t).unwrap();
                assert!(n.dot(&centroid) > 0.0, "{} triangle {t}", shape.name());
            }
        }
    }

    #[test]
    fn torus_normals_point_away_from_the_tube_axis() {
        let (major, minor) = (0.225, 0.075);
        let mesh = TriangleMesh::from_shape(Shape::torus(), MeshResolution::default()).unwrap();
        for (t, tri) in mesh.triangles().iter().enumerate() {
            let [a, b, c] = crate::mesh::corners(mesh.vertices(), tri);
            let centroid = (a.coords + b.coords + c.coords) / 3.0;
            let radial = Vector3::new(centroid.x, centroid.y, 0.0).normalize() * major;
            let from_tube = centroid - radial;
            assert!((from_tube.norm() - minor).abs() < 0.01);
            assert!(mesh.face_normal(t).unwrap().dot(&from_tube) > 0.0);
        }
    }

    #[test]
    fn dodecahedron_has_the_requested_edge_length() {
        let (vertices, _) = dodecahedron(0.3);
        let mut shortest = f64::INFINITY;
        for (i, a) in vertices.iter().enumerate() {
            for b in vertices.iter().skip(i + 1) {
                shortest = shortest.min((a - b).norm());
            }
        }
        approx::assert_relative_eq!(shortest, 0.3, epsilon = 1e-12);
    }

    #[test]
    fn bad_dimensions_are_rejected() {
        let res = MeshResolution::default();
        assert!(build(Shape::Cube { side: -1.0 }, res).is_err());
        assert!(build(Shape::Sphere { radius: f64::NAN }, res).is_err());
        let fat = Shape::Torus {
            major_radius: 0.1,
            minor_radius: 0.2,
        };
        assert!(build(fat, res).is_err());
        assert!(build(Shape::sphere(), MeshResolution::new(2, 8)).is_err());
    }
}
