//! Conversions between nalgebra (public) and parry's glam types (private).

use nalgebra::{Point3, Vector3};
use parry3d_f64::math::Vector as GVector;

pub(crate) fn to_glam(p: &Point3<f64>) -> GVector {
    GVector::new(p.x, p.y, p.z)
}

pub(crate) fn point_from_glam(v: GVector) -> Point3<f64> {
    Point3::new(v.x, v.y, v.z)
}

pub(crate) fn point_is_finite(p: &Point3<f64>) -> bool {
    p.coords.iter().all(|c| c.is_finite())
}

pub(crate) fn vector_is_finite(v: &Vector3<f64>) -> bool {
    v.iter().all(|c| c.is_finite())
}
