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
    pub inertia: Option<(Matrix3<f64>, Matrix3<f64>)>,
}

impl PreparedBody {
    pub fn new(body: &BodyModel) -> Result<Self> {
        body.validate()?;
        let inertia = match body.inertia {
            Some(i) => {
                let inv = i
                    .try_inverse()
                    .ok_or_else(|| EstimationError::invalid("inertia", "singular"))?;
                Some((i, inv))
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
}
