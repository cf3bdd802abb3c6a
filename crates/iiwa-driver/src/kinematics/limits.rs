//! Joint limits of a 7-joint arm.

use serde::{Deserialize, Serialize};

use crate::error::{DriverError, Result};
use crate::JointVector;

/// Position, velocity, acceleration and torque limits per joint.
///
/// Defaults are the iiwa 14 R820 figures of `iiwa14.md` (positions ±170/120/170/
/// 120/170/120/175°, speeds 85/85/100/75/130/135/135 °/s, Drake's acceleration
/// limits, torques 320/320/176/176/110/40/40 N·m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    /// Lower position limits, rad.
    pub lower: JointVector,
    /// Upper position limits, rad.
    pub upper: JointVector,
    /// Maximum joint speeds, rad/s (positive).
    pub max_velocity: JointVector,
    /// Maximum joint accelerations, rad/s² (positive).
    pub max_acceleration: JointVector,
    /// Maximum joint torques, N·m (positive).
    pub max_torque: JointVector,
}

impl Default for JointLimits {
    fn default() -> Self {
        let pos = JointVector::from([
            2.96705972839,
            2.09439510239,
            2.96705972839,
            2.09439510239,
            2.96705972839,
            2.09439510239,
            3.05432619099,
        ]);
        Self {
            lower: -pos,
            upper: pos,
            max_velocity: JointVector::from([
                1.4835298642,
                1.4835298642,
                1.7453292520,
                1.3089969390,
                2.2689280276,
                2.3561944902,
                2.3561944902,
            ]),
            max_acceleration: JointVector::from([8.57, 8.57, 8.74, 11.36, 12.23, 15.72, 15.72]),
            max_torque: JointVector::from([320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0]),
        }
    }
}

impl JointLimits {
    /// Checks ordering (lower < upper), positivity and that nothing is NaN.
    ///
    /// # Errors
    /// `InvalidSetting` naming the first offending entry.
    pub fn validate(&self) -> Result<()> {
        for i in 0..7 {
            if self.lower[i].is_nan() || self.upper[i].is_nan() || self.lower[i] >= self.upper[i] {
                return Err(DriverError::setting(
                    "JointLimits.lower/upper",
                    format!("joint {} needs lower < upper", i + 1),
                ));
            }
            for (v, name) in [
                (self.max_velocity[i], "JointLimits.max_velocity"),
                (self.max_acceleration[i], "JointLimits.max_acceleration"),
                (self.max_torque[i], "JointLimits.max_torque"),
            ] {
                if v.is_nan() || v <= 0.0 {
                    return Err(DriverError::setting(
                        name,
                        format!("joint {} needs a positive value", i + 1),
                    ));
                }
            }
        }
        Ok(())
    }

    /// True when every joint is inside `[lower, upper]`.
    pub fn contains(&self, q: &JointVector) -> bool {
        (0..7).all(|i| q[i] >= self.lower[i] && q[i] <= self.upper[i])
    }
}
