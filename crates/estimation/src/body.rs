//! The rigid body being tracked: mass, inertia, size and gravity.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{EstimationError, Result};

/// Physical parameters of the tracked body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct BodyModel {
    /// Mass (kg). Default 4.2 (the paper's box).
    pub mass: f64,
    /// Inertia tensor about the COM in the body frame (kg m^2). `None`: unknown, and the
    /// free-flight model then keeps the world angular velocity constant instead of
    /// integrating Euler's equations. Default: the paper's box (uniform cuboid).
    pub inertia: Option<Matrix3<f64>>,
    /// Edge lengths along the body axes (m), used by the conveyor model to find the face
    /// resting on the belt. Default (0.55, 0.40, 0.42).
    pub dimensions: Vector3<f64>,
    /// Gravity, world frame (m/s^2). Default (0, 0, -9.81).
    pub gravity: Vector3<f64>,
}

impl Default for BodyModel {
    fn default() -> Self {
        Self::uniform_cuboid(4.2, Vector3::new(0.55, 0.40, 0.42))
    }
}

impl BodyModel {
    /// A uniform-density cuboid of `mass` (kg) and edge lengths `dimensions` (m) under
    /// standard gravity: `I = m/12 diag(b^2+c^2, a^2+c^2, a^2+b^2)`.
    #[must_use]
    pub fn uniform_cuboid(mass: f64, dimensions: Vector3<f64>) -> Self {
        let [a2, b2, c2] = [
            dimensions.x * dimensions.x,
            dimensions.y * dimensions.y,
            dimensions.z * dimensions.z,
        ];
        let inertia =
            Matrix3::from_diagonal(&Vector3::new(b2 + c2, a2 + c2, a2 + b2)) * (mass / 12.0);
        Self {
            mass,
            inertia: Some(inertia),
            dimensions,
            gravity: Vector3::new(0.0, 0.0, -9.81),
        }
    }

    /// Checks mass > 0, finite gravity, positive dimensions and a symmetric positive-definite
    /// inertia.
    ///
    /// # Errors
    /// [`EstimationError::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return Err(EstimationError::invalid(
                "mass",
                format!("{} is not a positive finite mass", self.mass),
            ));
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(EstimationError::invalid("gravity", "not finite"));
        }
        if !self.dimensions.iter().all(|d| d.is_finite() && *d > 0.0) {
            return Err(EstimationError::invalid(
                "dimensions",
                "every edge must be positive and finite",
            ));
        }
        if let Some(inertia) = &self.inertia {
            if !inertia.iter().all(|x| x.is_finite()) {
                return Err(EstimationError::invalid("inertia", "not finite"));
            }
            if (inertia - inertia.transpose()).abs().max() > 1e-9 * inertia.abs().max() {
                return Err(EstimationError::invalid("inertia", "not symmetric"));
            }
            let eig = inertia.symmetric_eigenvalues();
            if eig.iter().any(|e| *e <= 0.0) {
                return Err(EstimationError::invalid("inertia", "not positive definite"));
            }
        }
        Ok(())
    }
}

/// A validated body with the inverses the dynamics need.
#[derive(Debug, Clone)]
pub(crate) struct PreparedBody {
    pub mass: f64,
    /// `1 / mass`, so that the models multiply instead of dividing.
    pub inv_mass: f64,
    pub gravity: Vector3<f64>,
    pub half_extents: Vector3<f64>,
    /// Inertia and its inverse, body frame.
    pub inertia: Option<Inertia>,
}

/// A body-frame inertia tensor and its inverse, with the products the models take.
///
/// When both are diagonal (a body frame on the principal axes, e.g. the uniform cuboid) the
/// products skip the off-diagonal zeros. The values are the same as the full products':
/// a skipped term is an exact `0 * x` (only a non-finite `x` would differ, and the models'
/// callers reject non-finite states).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Inertia {
    /// `I` (kg m^2).
    pub matrix: Matrix3<f64>,
    /// `I^-1`.
    pub inverse: Matrix3<f64>,
    /// Both matrices have exactly zero off-diagonal entries.
    diagonal: bool,
}

impl Inertia {
    fn new(matrix: Matrix3<f64>, inverse: Matrix3<f64>) -> Self {
        let off_diagonal_zero =
            |m: &Matrix3<f64>| (0..3).all(|i| (0..3).all(|j| i == j || m[(i, j)] == 0.0));
        Self {
            matrix,
            inverse,
            diagonal: off_diagonal_zero(&matrix) && off_diagonal_zero(&inverse),
        }
    }

    /// `I v`.
    #[inline(always)]
    pub fn mul(&self, v: &Vector3<f64>) -> Vector3<f64> {
        diagonal_or_full(&self.matrix, self.diagonal, v)
    }

    /// `I^-1 v`.
    #[inline(always)]
    pub fn inv_mul(&self, v: &Vector3<f64>) -> Vector3<f64> {
        diagonal_or_full(&self.inverse, self.diagonal, v)
    }

    /// `I^-1 m`.
    #[inline(always)]
    pub fn inv_mul_matrix(&self, m: &Matrix3<f64>) -> Matrix3<f64> {
        if !self.diagonal {
            return self.inverse * m;
        }
        let mut out = *m;
        for i in 0..3 {
            let d = self.inverse[(i, i)];
            for j in 0..3 {
                out[(i, j)] *= d;
            }
        }
        out
    }

    /// `m I`.
    #[inline(always)]
    pub fn matrix_mul(&self, m: &Matrix3<f64>) -> Matrix3<f64> {
        if !self.diagonal {
            return m * self.matrix;
        }
        scale_columns(m, &self.matrix)
    }

    /// `R I^-1 R^T`, the world-frame inverse inertia.
    #[inline(always)]
    pub fn world_inverse(&self, r: &Matrix3<f64>) -> Matrix3<f64> {
        if !self.diagonal {
            return r * self.inverse * r.transpose();
        }
        scale_columns(r, &self.inverse) * r.transpose()
    }
}

/// `m D` for the diagonal of `d` (column `j` of `m` times `d[(j, j)]`).
#[inline(always)]
fn scale_columns(m: &Matrix3<f64>, d: &Matrix3<f64>) -> Matrix3<f64> {
    let mut out = *m;
    for j in 0..3 {
        let s = d[(j, j)];
        for i in 0..3 {
            out[(i, j)] *= s;
        }
    }
    out
}

/// `m v`, skipping the off-diagonal entries of `m` when it is `diagonal`.
#[inline(always)]
fn diagonal_or_full(m: &Matrix3<f64>, diagonal: bool, v: &Vector3<f64>) -> Vector3<f64> {
    if diagonal {
        Vector3::new(m[(0, 0)] * v.x, m[(1, 1)] * v.y, m[(2, 2)] * v.z)
    } else {
        m * v
    }
}

impl PreparedBody {
    pub fn new(body: &BodyModel) -> Result<Self> {
        body.validate()?;
        let inertia = match body.inertia {
            Some(i) => {
                let inv = i
                    .try_inverse()
                    .ok_or_else(|| EstimationError::invalid("inertia", "singular"))?;
                Some(Inertia::new(i, inv))
            }
            None => None,
        };
        Ok(Self {
            mass: body.mass,
            inv_mass: 1.0 / body.mass,
            gravity: body.gravity,
            half_extents: body.dimensions * 0.5,
            inertia,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_box_inertia_matches_the_data_set() {
        let b = BodyModel::default();
        let i = b.inertia.unwrap_or_else(Matrix3::zeros);
        assert!((i[(0, 0)] - 0.117740).abs() < 1e-9);
        assert!((i[(1, 1)] - 0.167615).abs() < 1e-9);
        assert!((i[(2, 2)] - 0.161875).abs() < 1e-9);
        assert!(b.validate().is_ok());
    }

    #[test]
    fn rejects_bad_bodies() {
        let mut b = BodyModel {
            mass: -1.0,
            ..BodyModel::default()
        };
        assert!(b.validate().is_err());
        b.mass = 1.0;
        b.inertia = Some(Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0)));
        assert!(b.validate().is_err());
        b.inertia = None;
        b.dimensions.x = f64::NAN;
        assert!(b.validate().is_err());
    }

    /// The diagonal shortcuts of [`Inertia`] give exactly the full products (the skipped
    /// terms are zeros); a rotated (non-diagonal) inertia takes the full products.
    #[test]
    fn inertia_products_skip_only_zeros() {
        let Ok(p) = PreparedBody::new(&BodyModel::default()) else {
            panic!("invalid body");
        };
        let Some(inertia) = p.inertia else {
            panic!("no inertia");
        };
        assert!(inertia.diagonal);
        let (i, inv) = (inertia.matrix, inertia.inverse);
        let v = Vector3::new(0.3, -1.7, 2.9);
        let m = Matrix3::new(0.5, -1.0, 2.0, 0.25, 3.0, -0.75, 1.5, 0.1, -2.2);
        let r = *nalgebra::Rotation3::from_euler_angles(0.4, -0.9, 2.1).matrix();
        assert_eq!(inertia.mul(&v), i * v);
        assert_eq!(inertia.inv_mul(&v), inv * v);
        assert_eq!(inertia.inv_mul_matrix(&m), inv * m);
        assert_eq!(inertia.matrix_mul(&m), m * i);
        assert_eq!(inertia.world_inverse(&r), r * inv * r.transpose());
        let rotated = BodyModel {
            inertia: Some(r * i * r.transpose()),
            ..BodyModel::default()
        };
        let Some(full) = PreparedBody::new(&rotated).ok().and_then(|p| p.inertia) else {
            panic!("invalid body");
        };
        assert!(!full.diagonal);
        assert_eq!(full.mul(&v), full.matrix * v);
        assert_eq!(full.inv_mul_matrix(&m), full.inverse * m);
        assert_eq!(full.world_inverse(&r), r * full.inverse * r.transpose());
    }
}
