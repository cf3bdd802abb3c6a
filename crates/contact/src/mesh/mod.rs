//! Triangle meshes with a smoothed normal field and closest-point projection.
//!
//! A [`TriangleMesh`] is built once (validated, oriented, indexed by parry's BVH) and then
//! answers queries in its own frame (`*_local`) or, given the object pose, in the world.

mod generators;
mod io;
mod smoothing;

pub use generators::{MeshResolution, Shape};
pub use smoothing::{SmoothingRadius, OPPOSING_FACE_COS};

use crate::convert::{point_from_glam, point_is_finite, to_glam};
use crate::error::{ContactError, InputKind};
use nalgebra::{Isometry3, Point3, Vector3};
use parry3d_f64::math::Vector as GVector;
use parry3d_f64::query::PointQueryWithLocation;
use parry3d_f64::shape::TriMesh;
use serde::{Deserialize, Serialize};

/// Triangles with an area below this fraction of the squared bounding-box diagonal are
/// rejected as degenerate.
pub const DEGENERATE_AREA_FRACTION: f64 = 1e-12;

/// Largest total length of the per-triangle smoothing candidate lists (entries of 4
/// bytes, so at most 32 MiB); beyond it the smoothed normal queries the BVH instead.
pub const SMOOTHING_CANDIDATE_BUDGET: usize = 8 << 20;

/// Compressed per-triangle index lists: the faces of triangle `t` are
/// `faces[offsets[t]..offsets[t + 1]]`.
#[derive(Debug, Clone)]
struct CandidateLists {
    offsets: Vec<usize>,
    faces: Vec<u32>,
}

impl CandidateLists {
    fn of(&self, triangle: usize) -> &[u32] {
        match (self.offsets.get(triangle), self.offsets.get(triangle + 1)) {
            (Some(&start), Some(&end)) => self.faces.get(start..end).unwrap_or(&[]),
            _ => &[],
        }
    }
}

/// One face as the smoothing loop reads it: normal, bounding sphere and the corner `a`
/// with the edges `ab`, `ac` (for the exact distance), in one cache-friendly record.
#[derive(Debug, Clone, Copy)]
struct SmoothingFace {
    normal: Vector3<f64>,
    centre: Point3<f64>,
    radius: f64,
    a: Point3<f64>,
    ab: Vector3<f64>,
    ac: Vector3<f64>,
}

/// How a mesh is built.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct MeshSettings {
    /// Width of the band over which face normals are blended into the smoothed normal
    /// field. Default: [`SmoothingRadius::RelativeToDiagonal`]`(0.05)`, i.e. 5 % of the
    /// bounding-box diagonal.
    pub smoothing: SmoothingRadius,
}

impl Default for MeshSettings {
    fn default() -> Self {
        Self {
            smoothing: SmoothingRadius::RelativeToDiagonal(0.05),
        }
    }
}

impl MeshSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`ContactError::InvalidSetting`] when the smoothing radius is not finite and positive.
    pub fn validate(&self) -> Result<(), ContactError> {
        self.smoothing.validate()
    }
}

/// A point on the mesh surface, with both normals there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SurfacePoint {
    /// The point on the surface (m).
    pub point: Point3<f64>,
    /// Index of the triangle the point lies on.
    pub triangle: usize,
    /// Unit outward normal of that triangle (discontinuous across edges).
    pub face_normal: Vector3<f64>,
    /// Unit smoothed normal (continuous across edges, see [`SmoothingRadius`]).
    pub normal: Vector3<f64>,
    /// Distance from the queried point to `point` (m).
    pub distance: f64,
}

impl SurfacePoint {
    /// The same surface point expressed in the world, for a mesh at `pose`.
    #[must_use]
    pub fn transformed(&self, pose: &Isometry3<f64>) -> Self {
        Self {
            point: pose * self.point,
            face_normal: pose.rotation * self.face_normal,
            normal: pose.rotation * self.normal,
            ..*self
        }
    }
}

/// A closed (or open) triangle mesh with outward face normals, a BVH and a smoothed
/// normal field.
///
/// Invariants established by the constructor: at least one triangle, finite vertices,
/// valid indices, no degenerate triangle, and a non-negative signed volume (an inside-out
/// closed mesh is flipped so that face normals point outward).
#[derive(Debug, Clone)]
pub struct TriangleMesh {
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[usize; 3]>,
    face_normals: Vec<Vector3<f64>>,
    /// What the smoothing loop reads per face, packed together.
    smoothing_faces: Vec<SmoothingFace>,
    /// For each triangle, every face that can lie within the smoothing band of one of
    /// its points (`None` when the lists would exceed [`SMOOTHING_CANDIDATE_BUDGET`]; the
    /// smoothed normal then queries the BVH).
    smoothing_candidates: Option<CandidateLists>,
    trimesh: TriMesh,
    diagonal: f64,
    smoothing_radius: f64,
}

/// # Construction
impl TriangleMesh {
    /// Builds a mesh with the default [`MeshSettings`].
    ///
    /// # Errors
    /// See [`TriangleMesh::with_settings`].
    pub fn new(
        vertices: Vec<Point3<f64>>,
        triangles: Vec<[usize; 3]>,
    ) -> Result<Self, ContactError> {
        Self::with_settings(vertices, triangles, MeshSettings::default())
    }

    /// Builds and validates a mesh. Triangles are counter-clockwise seen from outside; a
    /// mesh whose signed volume is negative is taken to be inside-out and flipped.
    ///
    /// # Errors
    /// [`ContactError::EmptyMesh`], [`ContactError::NonFiniteVertex`],
    /// [`ContactError::IndexOutOfRange`], [`ContactError::DegenerateTriangle`] (each naming
    /// the bad vertex or triangle), [`ContactError::InvalidSetting`] or
    /// [`ContactError::Backend`].
    ///
    /// # Example
    /// ```
    /// use contact::TriangleMesh;
    /// use nalgebra::Point3;
    /// let vertices = vec![Point3::origin(), Point3::new(1.0, 0.0, 0.0), Point3::new(2.0, 0.0, 0.0)];
    /// let err = TriangleMesh::new(vertices, vec![[0, 1, 2]]).unwrap_err();
    /// assert!(err.to_string().contains("triangle 0"));
    /// ```
    pub fn with_settings(
        vertices: Vec<Point3<f64>>,
        mut triangles: Vec<[usize; 3]>,
        settings: MeshSettings,
    ) -> Result<Self, ContactError> {
        settings.validate()?;
        if vertices.is_empty() || triangles.is_empty() {
            return Err(ContactError::EmptyMesh {
                vertices: vertices.len(),
                triangles: triangles.len(),
            });
        }
        if let Some(vertex) = vertices.iter().position(|v| !point_is_finite(v)) {
            return Err(ContactError::NonFiniteVertex { vertex });
        }
        for (triangle, tri) in triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i >= vertices.len()) {
                return Err(ContactError::IndexOutOfRange {
                    triangle,
                    index,
                    vertices: vertices.len(),
                });
            }
        }
        if vertices.len() > u32::MAX as usize {
            return Err(ContactError::Backend {
                reason: format!("{} vertices exceed the u32 index range", vertices.len()),
            });
        }
        let diagonal = bounding_diagonal(&vertices);
        let min_area = DEGENERATE_AREA_FRACTION * diagonal * diagonal;
        let mut signed_volume = 0.0;
        for (triangle, tri) in triangles.iter().enumerate() {
            let [a, b, c] = corners(&vertices, tri);
            let area = 0.5 * (b - a).cross(&(c - a)).norm();
            if area.is_nan() || area <= min_area {
                return Err(ContactError::DegenerateTriangle { triangle, area });
            }
            signed_volume += a.coords.dot(&b.coords.cross(&c.coords)) / 6.0;
        }
        if signed_volume < 0.0 {
            tracing::debug!(signed_volume, "mesh is inside-out: flipping every triangle");
            for tri in &mut triangles {
                tri.swap(1, 2);
            }
        }
        let face_normals: Vec<Vector3<f64>> = triangles
            .iter()
            .map(|tri| {
                let [a, b, c] = corners(&vertices, tri);
                (b - a).cross(&(c - a)).normalize()
            })
            .collect();
        let bounding_spheres: Vec<(Point3<f64>, f64)> = triangles
            .iter()
            .map(|tri| {
                let [a, b, c] = corners(&vertices, tri);
                let centre = Point3::from((a.coords + b.coords + c.coords) / 3.0);
                let radius = [a, b, c]
                    .iter()
                    .map(|v| (v - centre).norm())
                    .fold(0.0, f64::max);
                (centre, radius)
            })
            .collect();
        let glam_vertices: Vec<GVector> = vertices.iter().map(to_glam).collect();
        // Indices were checked against the vertex count, which fits in u32.
        let indices: Vec<[u32; 3]> = triangles
            .iter()
            .map(|t| [t[0] as u32, t[1] as u32, t[2] as u32])
            .collect();
        let trimesh = TriMesh::new(glam_vertices, indices).map_err(|e| ContactError::Backend {
            reason: e.to_string(),
        })?;
        let smoothing_radius = settings.smoothing.radius(diagonal);
        let smoothing_faces: Vec<SmoothingFace> = triangles
            .iter()
            .zip(face_normals.iter().zip(&bounding_spheres))
            .map(|(tri, (normal, (centre, radius)))| {
                let [a, b, c] = corners(&vertices, tri);
                SmoothingFace {
                    normal: *normal,
                    centre: *centre,
                    radius: *radius,
                    a,
                    ab: b - a,
                    ac: c - a,
                }
            })
            .collect();
        let smoothing_candidates = candidate_lists(
            &trimesh,
            &smoothing_faces,
            smoothing_radius,
            SMOOTHING_CANDIDATE_BUDGET,
        );
        Ok(Self {
            vertices,
            triangles,
            face_normals,
            smoothing_faces,
            smoothing_candidates,
            trimesh,
            diagonal,
            smoothing_radius,
        })
    }

    /// Builds one of the generator shapes (see [`Shape`]) at the given resolution.
    ///
    /// # Errors
    /// [`ContactError::InvalidSetting`] for non-positive dimensions or too coarse a
    /// resolution.
    pub fn from_shape(shape: Shape, resolution: MeshResolution) -> Result<Self, ContactError> {
        let (vertices, triangles) = generators::build(shape, resolution)?;
        Self::new(vertices, triangles)
    }
}

/// # Inspection
impl TriangleMesh {
    /// The vertices (m, mesh frame).
    pub fn vertices(&self) -> &[Point3<f64>] {
        &self.vertices
    }

    /// The triangles as vertex-index triples, counter-clockwise seen from outside.
    pub fn triangles(&self) -> &[[usize; 3]] {
        &self.triangles
    }

    /// Number of triangles.
    pub fn num_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// Unit outward normal of triangle `triangle`, `None` when out of range.
    pub fn face_normal(&self, triangle: usize) -> Option<Vector3<f64>> {
        self.face_normals.get(triangle).copied()
    }

    /// Length of the diagonal of the axis-aligned bounding box (m).
    pub fn bounding_diagonal(&self) -> f64 {
        self.diagonal
    }

    /// The smoothing band width in metres (resolved from [`MeshSettings::smoothing`]).
    pub fn smoothing_radius(&self) -> f64 {
        self.smoothing_radius
    }
}

/// # Queries
impl TriangleMesh {
    /// Projects `point` (mesh frame) onto the surface: the closest surface point, its
    /// triangle, face normal and smoothed normal.
    ///
    /// # Errors
    /// [`ContactError::NonFiniteInput`] when `point` is not finite.
    ///
    /// # Example
    /// ```
    /// use contact::{MeshResolution, Shape, TriangleMesh};
    /// use nalgebra::Point3;
    /// let cube = TriangleMesh::from_shape(Shape::cube(), MeshResolution::default()).unwrap();
    /// let s = cube.project_local(&Point3::new(0.1, 0.2, 3.0)).unwrap();
    /// approx::assert_relative_eq!(s.point, Point3::new(0.1, 0.2, 0.5), epsilon = 1e-12);
    /// approx::assert_relative_eq!(s.normal.z, 1.0, epsilon = 1e-12);
    /// ```
    pub fn project_local(&self, point: &Point3<f64>) -> Result<SurfacePoint, ContactError> {
        if !point_is_finite(point) {
            return Err(ContactError::NonFiniteInput {
                what: InputKind::Point,
            });
        }
        Ok(self.project_finite(point))
    }

    /// Projects a world point onto the surface of the mesh placed at `pose`; the result is
    /// in the world frame.
    ///
    /// # Errors
    /// [`ContactError::NonFiniteInput`] when `point` is not finite.
    pub fn project(
        &self,
        pose: &Isometry3<f64>,
        point: &Point3<f64>,
    ) -> Result<SurfacePoint, ContactError> {
        let local = pose.inverse_transform_point(point);
        Ok(self.project_local(&local)?.transformed(pose))
    }

    /// Projection of a point already known to be finite.
    pub(crate) fn project_finite(&self, point: &Point3<f64>) -> SurfacePoint {
        let (projection, (triangle, _)) = self
            .trimesh
            .project_local_point_and_get_location(to_glam(point), false);
        self.surface_point(point, point_from_glam(projection.point), triangle as usize)
    }

    /// Projection of a finite point known to lie within `reach` of the surface (for
    /// instance a point moved by `reach` from a surface point): the same result as
    /// [`Self::project_finite`], found faster because the BVH search is bounded.
    pub(crate) fn project_near(&self, point: &Point3<f64>, reach: f64) -> SurfacePoint {
        // A little slack so that round-off in `reach` cannot lose the closest point.
        let bound = reach * (1.0 + 1e-9) + 1e-12 * self.diagonal;
        match self
            .trimesh
            .project_local_point_and_get_location_with_max_dist(to_glam(point), false, bound)
        {
            Some((projection, (triangle, _))) => {
                self.surface_point(point, point_from_glam(projection.point), triangle as usize)
            }
            None => self.project_finite(point),
        }
    }

    fn surface_point(
        &self,
        point: &Point3<f64>,
        surface: Point3<f64>,
        triangle: usize,
    ) -> SurfacePoint {
        let face_normal = self
            .face_normals
            .get(triangle)
            .copied()
            .unwrap_or_else(Vector3::z);
        let normal = self.smoothed_normal(&surface, triangle, &face_normal);
        SurfacePoint {
            point: surface,
            triangle,
            face_normal,
            normal,
            distance: (point - surface).norm(),
        }
    }

    /// The smoothed normal at `surface` on `triangle`, from the triangle's precomputed
    /// candidate faces (or the BVH when there are no lists).
    fn smoothed_normal(
        &self,
        surface: &Point3<f64>,
        triangle: usize,
        face_normal: &Vector3<f64>,
    ) -> Vector3<f64> {
        match &self.smoothing_candidates {
            Some(lists) => self.blend_faces(
                surface,
                triangle,
                face_normal,
                lists.of(triangle).iter().copied(),
            ),
            None => self.smoothed_normal_by_bvh(surface, triangle, face_normal),
        }
    }

    /// The reference evaluation: the faces near `surface` found by a BVH box query.
    fn smoothed_normal_by_bvh(
        &self,
        surface: &Point3<f64>,
        triangle: usize,
        face_normal: &Vector3<f64>,
    ) -> Vector3<f64> {
        let p = to_glam(surface);
        let h = self.smoothing_radius;
        let aabb =
            parry3d_f64::bounding_volume::Aabb::new(p - GVector::splat(h), p + GVector::splat(h));
        self.blend_faces(
            surface,
            triangle,
            face_normal,
            self.trimesh.bvh().intersect_aabb(&aabb),
        )
    }

    /// Blends the normals of the candidate faces within the band of `surface`.
    fn blend_faces(
        &self,
        surface: &Point3<f64>,
        triangle: usize,
        face_normal: &Vector3<f64>,
        candidates: impl Iterator<Item = u32>,
    ) -> Vector3<f64> {
        let h = self.smoothing_radius;
        let neighbours = candidates.filter_map(|f| {
            let f = f as usize;
            let face = self.smoothing_faces.get(f)?;
            if f == triangle {
                return Some((face.normal, 0.0));
            }
            // Cheap rejection by the triangle's bounding sphere before the exact distance.
            if (surface - face.centre).norm() - face.radius >= h {
                return None;
            }
            Some((
                face.normal,
                smoothing::squared_distance_to_edges(surface, &face.a, &face.ab, &face.ac).sqrt(),
            ))
        });
        smoothing::blend(face_normal, h, neighbours)
    }

    /// An orthonormal tangent basis `[t_x, t_y]` of the plane with unit normal `normal`,
    /// right-handed: `t_x × t_y = normal`. The basis depends continuously on the normal
    /// except where the normal crosses the ±x axis switch-over.
    pub fn tangent_basis(normal: &Vector3<f64>) -> [Vector3<f64>; 2] {
        // Seed with the world axis least aligned with the normal.
        let seed = if normal.x.abs() < 0.6 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let tx = (seed - normal * normal.dot(&seed)).normalize();
        let ty = normal.cross(&tx);
        [tx, ty]
    }
}

/// For each triangle `t` the faces `f` whose bounding spheres come within `h` of each
/// other, `|c_t − c_f| < r_t + r_f + h`: a superset of the faces within `h` of any point
/// of `t`, so blending over the list gives the same field as the BVH query. `None` when
/// the lists would exceed `budget` entries.
fn candidate_lists(
    trimesh: &TriMesh,
    spheres: &[SmoothingFace],
    h: f64,
    budget: usize,
) -> Option<CandidateLists> {
    // Covers round-off in the projected point (which lies on `t` to ~1e-16 m).
    let slack = 1e-9 * (1.0 + h);
    let mut offsets = Vec::with_capacity(spheres.len() + 1);
    let mut faces = Vec::new();
    offsets.push(0);
    for SmoothingFace { centre, radius, .. } in spheres {
        let reach = radius + h + slack;
        let c = to_glam(centre);
        let aabb = parry3d_f64::bounding_volume::Aabb::new(
            c - GVector::splat(reach),
            c + GVector::splat(reach),
        );
        faces.extend(trimesh.bvh().intersect_aabb(&aabb).filter(|&f| {
            spheres
                .get(f as usize)
                .is_some_and(|other| (centre - other.centre).norm() < reach + other.radius)
        }));
        if faces.len() > budget {
            tracing::debug!(
                triangles = spheres.len(),
                "smoothing candidate lists over budget: using BVH queries"
            );
            return None;
        }
        offsets.push(faces.len());
    }
    Some(CandidateLists { offsets, faces })
}

/// Helper for generators and loaders that produce glam-free point lists.
pub(crate) fn corners(vertices: &[Point3<f64>], tri: &[usize; 3]) -> [Point3<f64>; 3] {
    tri.map(|i| vertices.get(i).copied().unwrap_or_else(Point3::origin))
}

fn bounding_diagonal(vertices: &[Point3<f64>]) -> f64 {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for v in vertices {
        lo = lo.inf(&v.coords);
        hi = hi.sup(&v.coords);
    }
    (hi - lo).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Every generator at a coarse resolution, a thin wall, and the default torus (built
    /// once for all proptest cases).
    fn meshes() -> &'static [TriangleMesh] {
        static MESHES: std::sync::OnceLock<Vec<TriangleMesh>> = std::sync::OnceLock::new();
        MESHES.get_or_init(build_meshes)
    }

    fn build_meshes() -> Vec<TriangleMesh> {
        let thin_wall = Shape::Box {
            size: Vector3::new(0.5, 0.4, 0.01),
        };
        [
            Shape::cube(),
            Shape::paper_box(),
            Shape::sphere(),
            Shape::dodecahedron(),
            Shape::torus(),
            thin_wall,
        ]
        .into_iter()
        .map(|shape| TriangleMesh::from_shape(shape, MeshResolution::new(24, 12)).unwrap())
        .chain(std::iter::once(
            TriangleMesh::from_shape(Shape::torus(), MeshResolution::default()).unwrap(),
        ))
        .collect()
    }

    fn point() -> impl Strategy<Value = Point3<f64>> {
        (-0.7..0.7f64, -0.7..0.7f64, -0.7..0.7f64).prop_map(|(x, y, z)| Point3::new(x, y, z))
    }

    proptest! {
        /// The per-triangle candidate lists give the BVH query's smoothed normal.
        #[test]
        fn candidate_lists_match_the_bvh_query(p in point()) {
            for mesh in meshes() {
                prop_assert!(mesh.smoothing_candidates.is_some());
                let s = mesh.project_finite(&p);
                let reference = mesh.smoothed_normal_by_bvh(&s.point, s.triangle, &s.face_normal);
                prop_assert!((s.normal - reference).norm() < 1e-12, "{} vs {}", s.normal, reference);
            }
        }

        /// The bounded projection of a point moved off the surface is the full projection.
        #[test]
        fn bounded_projection_matches_the_full_one(
            p in point(),
            (dx, dy, dz) in (-0.05..0.05f64, -0.05..0.05f64, -0.05..0.05f64),
        ) {
            for mesh in meshes() {
                let on = mesh.project_finite(&p);
                let offset = Vector3::new(dx, dy, dz);
                let moved = on.point + offset;
                let fast = mesh.project_near(&moved, offset.norm());
                let full = mesh.project_finite(&moved);
                prop_assert!((fast.point - full.point).norm() < 1e-12);
                prop_assert!((fast.normal - full.normal).norm() < 1e-9);
                prop_assert!((fast.distance - full.distance).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn candidate_lists_respect_their_budget() {
        let mesh = TriangleMesh::from_shape(Shape::torus(), MeshResolution::default()).unwrap();
        let lists = mesh.smoothing_candidates.as_ref().unwrap();
        assert!(lists.of(0).contains(&0));
        let total = lists.faces.len();
        let h = mesh.smoothing_radius();
        assert!(candidate_lists(&mesh.trimesh, &mesh.smoothing_faces, h, total).is_some());
        assert!(candidate_lists(&mesh.trimesh, &mesh.smoothing_faces, h, total - 1).is_none());
    }
}
