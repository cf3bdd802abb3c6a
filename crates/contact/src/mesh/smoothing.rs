//! The smoothed normal field (paper Fig. 6).
//!
//! At a surface point `p` on triangle `t` the smoothed normal is
//!
//! ```text
//! n(p) = normalize( Σ_f φ(d_f(p) / h) n_f ),   φ(s) = (1 - s²)²  for s < 1, else 0,
//! ```
//!
//! summed over the triangles `f` whose distance `d_f(p)` to `p` is below the band width `h`
//! (found through the BVH). Far (more than `h`) from every edge the field equals the face
//! normal; on an edge shared by two faces it is their average, from either side, so the field
//! is continuous across edges and corners, and sharp edges (cube, box, dodecahedron) are
//! rounded over a band of width `h` on each side.
//!
//! Sharp-edge treatment: faces whose normal makes more than 120° with `n_t`
//! (`n_f · n_t <` [`OPPOSING_FACE_COS`]) are left out, so that the two sides of a wall
//! thinner than `2h` do not cancel each other. The field can jump only at edges sharper
//! than that (knife edges with an interior angle below 60°).

use crate::error::{require_positive, ContactError};
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Faces whose normal has a dot product below this with the normal of the face under the
/// point do not contribute to the smoothed normal there (120°).
pub const OPPOSING_FACE_COS: f64 = -0.5;

/// Width `h` of the smoothing band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum SmoothingRadius {
    /// An absolute width (m).
    Absolute(f64),
    /// A fraction of the bounding-box diagonal (dimensionless).
    RelativeToDiagonal(f64),
}

impl SmoothingRadius {
    pub(crate) fn validate(&self) -> Result<(), ContactError> {
        let (name, value) = match *self {
            SmoothingRadius::Absolute(v) => ("smoothing (absolute)", v),
            SmoothingRadius::RelativeToDiagonal(v) => ("smoothing (relative)", v),
        };
        require_positive(name, value)
    }

    pub(crate) fn radius(&self, diagonal: f64) -> f64 {
        match *self {
            SmoothingRadius::Absolute(h) => h,
            SmoothingRadius::RelativeToDiagonal(f) => f * diagonal,
        }
    }
}

/// Blends the normals of the faces near a surface point; `own` is the normal of the face
/// under the point, `faces` yields (normal, distance) of the candidates (the own face too).
pub(crate) fn blend(
    own: &Vector3<f64>,
    h: f64,
    faces: impl Iterator<Item = (Vector3<f64>, f64)>,
) -> Vector3<f64> {
    let mut sum = Vector3::zeros();
    for (normal, distance) in faces {
        if normal.dot(own) < OPPOSING_FACE_COS {
            continue;
        }
        let s = distance / h;
        if s < 1.0 {
            let w = 1.0 - s * s;
            sum += (w * w) * normal;
        }
    }
    sum.try_normalize(1e-12).unwrap_or(*own)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn far_from_edges_the_face_normal_is_kept() {
        let own = Vector3::z();
        let n = blend(&own, 0.1, [(own, 0.0), (Vector3::x(), 0.2)].into_iter());
        assert_relative_eq!(n, own, epsilon = 1e-15);
    }

    #[test]
    fn on_an_edge_the_two_faces_are_averaged() {
        let own = Vector3::z();
        let n = blend(&own, 0.1, [(own, 0.0), (Vector3::x(), 0.0)].into_iter());
        assert_relative_eq!(n, Vector3::new(1.0, 0.0, 1.0).normalize(), epsilon = 1e-15);
    }

    #[test]
    fn opposing_faces_are_ignored() {
        let own = Vector3::z();
        let n = blend(&own, 0.1, [(own, 0.0), (-own, 0.01)].into_iter());
        assert_relative_eq!(n, own, epsilon = 1e-15);
    }

    #[test]
    fn bad_radius_is_rejected() {
        assert!(SmoothingRadius::Absolute(0.0).validate().is_err());
        assert!(SmoothingRadius::RelativeToDiagonal(f64::NAN)
            .validate()
            .is_err());
        assert!(SmoothingRadius::Absolute(0.01).validate().is_ok());
    }
}

/// Squared distance from `p` to the triangle `abc` (test form of the one below).
#[cfg(test)]
pub(crate) fn squared_distance_to_triangle(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> f64 {
    squared_distance_to_edges(p, a, &(b - a), &(c - a))
}

/// Squared distance from `p` to the triangle with corner `a` and edges `ab`, `ac`
/// (precomputed per face): closest point by Voronoi regions, Ericson, *Real-Time
/// Collision Detection*, 5.1.5.
pub(crate) fn squared_distance_to_edges(
    p: &Point3<f64>,
    a: &Point3<f64>,
    ab: &Vector3<f64>,
    ac: &Vector3<f64>,
) -> f64 {
    let (ab, ac, ap) = (*ab, *ac, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.norm_squared();
    }
    let bp = ap - ab;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return bp.norm_squared();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (ap - ab * v).norm_squared();
    }
    let cp = ap - ac;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return cp.norm_squared();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (ap - ac * w).norm_squared();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (bp - (ac - ab) * w).norm_squared();
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (ap - ab * v - ac * w).norm_squared()
}

#[cfg(test)]
mod distance_tests {
    use super::*;
    use parry3d_f64::math::Vector as GVector;
    use parry3d_f64::query::PointQuery;
    use parry3d_f64::shape::Triangle;
    use proptest::prelude::*;

    fn pt() -> impl Strategy<Value = Point3<f64>> {
        (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64).prop_map(|(x, y, z)| Point3::new(x, y, z))
    }

    proptest! {
        #[test]
        fn matches_parry(a in pt(), b in pt(), c in pt(), p in pt()) {
            let g = |q: &Point3<f64>| GVector::new(q.x, q.y, q.z);
            let reference = Triangle::new(g(&a), g(&b), g(&c)).distance_to_local_point(g(&p), false);
            let ours = squared_distance_to_triangle(&p, &a, &b, &c).sqrt();
            prop_assert!((ours - reference).abs() < 1e-9, "{} vs {}", ours, reference);
        }
    }
}
