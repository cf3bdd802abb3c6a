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

use crate::error::ContactError;
use nalgebra::Vector3;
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
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(ContactError::InvalidSetting {
                name,
                value,
                requirement: "must be finite and > 0",
            })
        }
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
