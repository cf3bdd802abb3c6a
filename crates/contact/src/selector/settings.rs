//! Settings of the CD-SQP search.

use crate::cost::CostWeights;
use crate::error::{require_positive, ContactError};
use crate::qp::QpBackend;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Settings of [`ContactSelector`](crate::ContactSelector).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct SelectorSettings {
    /// Weights of eq. 12. Default `w1 = 2, w2 = 2, w3 = 1` (the paper's).
    pub weights: CostWeights,
    /// Convergence threshold `τ` (m): the search stops after a sweep in which every contact
    /// moved less than this. Default 0.01 m (the paper's 10 mm).
    pub tolerance: f64,
    /// Maximum number of sweeps over all contacts. Default 100.
    pub max_iterations: usize,
    /// Lower bound `Δp_min` of the tangent-plane step (m), both components ≤ 0.
    /// Default (−0.05, −0.05).
    pub step_min: Vector2<f64>,
    /// Upper bound `Δp_max` of the tangent-plane step (m), both components ≥ 0.
    /// Default (0.05, 0.05).
    pub step_max: Vector2<f64>,
    /// Central-difference step `δ` for the normal derivatives of eq. 16 (m). Default 0.005.
    pub normal_difference_step: f64,
    /// Halvings of a step whose projection would raise the cost before the contact is left
    /// where it is for this sweep. Default 8.
    pub max_step_halvings: usize,
    /// Solver of the single-contact QP. Default [`QpBackend::ClosedForm`].
    pub qp_backend: QpBackend,
    /// Whether to keep every iterate in the result (for plots). Default true.
    pub record_iterates: bool,
}

impl Default for SelectorSettings {
    fn default() -> Self {
        Self {
            weights: CostWeights::default(),
            tolerance: 0.01,
            max_iterations: 100,
            step_min: Vector2::repeat(-0.05),
            step_max: Vector2::repeat(0.05),
            normal_difference_step: 0.005,
            max_step_halvings: 8,
            qp_backend: QpBackend::ClosedForm,
            record_iterates: true,
        }
    }
}

impl SelectorSettings {
    /// These settings with another QP backend.
    #[must_use]
    pub fn with_qp_backend(mut self, backend: QpBackend) -> Self {
        self.qp_backend = backend;
        self
    }

    /// These settings with other weights.
    #[must_use]
    pub fn with_weights(mut self, weights: CostWeights) -> Self {
        self.weights = weights;
        self
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`ContactError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), ContactError> {
        self.weights.validate()?;
        let bad = |name, value, requirement| {
            Err(ContactError::InvalidSetting {
                name,
                value,
                requirement,
            })
        };
        require_positive("tolerance", self.tolerance)?;
        if self.max_iterations == 0 {
            return bad("max_iterations", 0.0, "must be at least 1");
        }
        for i in 0..2 {
            if !(self.step_min[i].is_finite() && self.step_min[i] <= 0.0) {
                return bad("step_min", self.step_min[i], "must be finite and <= 0");
            }
            if !(self.step_max[i].is_finite() && self.step_max[i] >= 0.0) {
                return bad("step_max", self.step_max[i], "must be finite and >= 0");
            }
            if self.step_max[i] - self.step_min[i] <= 0.0 {
                return bad("step_max", self.step_max[i], "must exceed step_min");
            }
        }
        require_positive("normal_difference_step", self.normal_difference_step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        let base = SelectorSettings::default();
        assert!(base.validate().is_ok());
        let nan_tolerance = SelectorSettings {
            tolerance: f64::NAN,
            ..base
        };
        assert!(matches!(
            nan_tolerance.validate(),
            Err(ContactError::InvalidSetting {
                name: "tolerance",
                ..
            })
        ));
        let positive_min = SelectorSettings {
            step_min: Vector2::new(0.1, -0.1),
            ..base
        };
        assert!(positive_min.validate().is_err());
        let empty_box = SelectorSettings {
            step_min: Vector2::zeros(),
            step_max: Vector2::zeros(),
            ..base
        };
        assert!(empty_box.validate().is_err());
        let no_iterations = SelectorSettings {
            max_iterations: 0,
            ..base
        };
        assert!(no_iterations.validate().is_err());
    }
}
