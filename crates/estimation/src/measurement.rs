//! Timestamped pose measurements and their validation.

use nalgebra::{Isometry3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{EstimationError, Result};

/// A timestamped pose from motion capture: COM position (world, m) and body-to-world
/// orientation as a raw quaternion (validated by the filter, see
/// [`EkfSettings::quaternion_norm_tolerance`](crate::EkfSettings::quaternion_norm_tolerance)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseMeasurement {
    /// Timestamp (s).
    pub t: f64,
    /// Measured COM position, world frame (m).
    pub position: Vector3<f64>,
    /// Measured orientation; either sign, ideally unit norm.
    pub orientation: Quaternion<f64>,
}

impl PoseMeasurement {
    /// A measurement at `t` (s) of `position` (m) and `orientation`.
    #[must_use]
    pub fn new(t: f64, position: Vector3<f64>, orientation: Quaternion<f64>) -> Self {
        Self {
            t,
            position,
            orientation,
        }
    }

    /// A measurement at `t` (s) of the pose `pose` (body to world).
    #[must_use]
    pub fn from_pose(t: f64, pose: &Isometry3<f64>) -> Self {
        Self::new(t, pose.translation.vector, *pose.rotation.quaternion())
    }

    /// Checks finiteness and renormalises the quaternion when its norm is within
    /// `tolerance` of 1.
    pub(crate) fn validated(&self, tolerance: f64) -> Result<ValidPose> {
        let finite = self.t.is_finite()
            && self.position.iter().all(|x| x.is_finite())
            && self.orientation.coords.iter().all(|x| x.is_finite());
        if !finite {
            return Err(EstimationError::NonFiniteMeasurement { t: self.t });
        }
        let norm = self.orientation.norm();
        if (norm - 1.0).abs() > tolerance {
            return Err(EstimationError::NonUnitQuaternion {
                t: self.t,
                norm,
                tolerance,
            });
        }
        Ok(ValidPose {
            t: self.t,
            position: self.position,
            orientation: UnitQuaternion::from_quaternion(self.orientation),
        })
    }
}

/// A measurement that passed validation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ValidPose {
    pub t: f64,
    pub position: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renormalises_close_quaternions_and_rejects_far_ones() {
        let q = Quaternion::new(1.001, 0.0, 0.0, 0.0);
        let m = PoseMeasurement::new(0.0, Vector3::zeros(), q);
        let v = m.validated(0.01).unwrap_or_else(|e| panic!("{e}"));
        assert!((v.orientation.quaternion().norm() - 1.0).abs() < 1e-15);
        let far = PoseMeasurement::new(0.0, Vector3::zeros(), Quaternion::new(0.5, 0.0, 0.0, 0.0));
        assert!(matches!(
            far.validated(0.01),
            Err(EstimationError::NonUnitQuaternion { .. })
        ));
        let nan = PoseMeasurement::new(0.0, Vector3::new(f64::NAN, 0.0, 0.0), q);
        assert!(matches!(
            nan.validated(0.01),
            Err(EstimationError::NonFiniteMeasurement { .. })
        ));
    }
}
