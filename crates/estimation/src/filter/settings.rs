//! Tuning of the [`Ekf`](crate::Ekf).

use serde::{Deserialize, Serialize};

use crate::error::{EstimationError, Result};

/// Chi-square quantile for 6 degrees of freedom at probability 0.999: a correct
/// measurement is gated out once in a thousand.
pub const CHI2_6DOF_999: f64 = 22.457_744_484_825_32;

/// Noise, gating and initialisation settings of the [`Ekf`](crate::Ekf).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct EkfSettings {
    /// Standard deviation of the measured position, per axis (m). Default 0.001.
    pub position_noise: f64,
    /// Standard deviation of the measured orientation, per axis of the rotation-vector
    /// error `q_meas = Exp(n) q_true` (rad). Default 0.5 deg.
    pub orientation_noise: f64,
    /// Spectral density of the white linear-acceleration process noise
    /// (m/s^2/sqrt(Hz)). It covers model errors; keep it small when the environment model
    /// is right. Default 0.001.
    pub linear_acceleration_noise: f64,
    /// Spectral density of the white angular-acceleration process noise
    /// (rad/s^2/sqrt(Hz)). Default 0.01.
    pub angular_acceleration_noise: f64,
    /// Squared Mahalanobis distance of the 6-dimensional innovation above which a
    /// measurement is an outlier. Default [`CHI2_6DOF_999`].
    pub gate_threshold: f64,
    /// A measured quaternion whose norm is within this of 1 is renormalised; farther ones
    /// are rejected. Default 0.01.
    pub quaternion_norm_tolerance: f64,
    /// Number of first samples fitted to initialise the state (a linear fit refined by a
    /// Gauss-Newton fit of the environment model), >= 2. Default 10 (36 ms at 250 Hz).
    pub init_samples: usize,
    /// Length of the batch window after the first sample (s). While a measurement falls
    /// inside it, the environment model is refitted (Gauss-Newton, warm-started) to every
    /// accepted sample so far, which makes the early estimates the maximum-likelihood ones
    /// for a deterministic model; afterwards the EKF runs alone. 0 disables it.
    /// Default 0.25 s (63 samples at 250 Hz).
    pub batch_window: f64,
    /// Factor on the fitted initial covariance (>= 1 makes the start more cautious).
    /// Default 1.
    pub init_covariance_scale: f64,
    /// Largest integration step of the process model (s). Default 0.004.
    pub max_step: f64,
    /// Standard deviation of the tether residuals (m and m/s) in the initial Gauss-Newton
    /// fit. Default 1e-5. (The EKF itself imposes the constraint exactly.)
    pub constraint_noise: f64,
    /// A gap between measurements longer than this (s) starts a new track: the estimate is
    /// dropped and the measurement begins a new initial fit (the object was out of view).
    /// Default 1.0.
    pub max_gap: f64,
    /// After this many consecutive outliers the filter re-initialises from them (the track
    /// was lost, not the measurements). Default 8.
    pub max_consecutive_outliers: usize,
}

impl Default for EkfSettings {
    fn default() -> Self {
        Self {
            position_noise: 1e-3,
            orientation_noise: 0.5_f64.to_radians(),
            linear_acceleration_noise: 1e-3,
            angular_acceleration_noise: 1e-2,
            gate_threshold: CHI2_6DOF_999,
            quaternion_norm_tolerance: 0.01,
            init_samples: 10,
            batch_window: 0.25,
            init_covariance_scale: 1.0,
            max_step: 0.004,
            constraint_noise: 1e-5,
            max_gap: 1.0,
            max_consecutive_outliers: 8,
        }
    }
}

impl EkfSettings {
    /// Default settings with measurement noise `position_noise` (m) and
    /// `orientation_noise` (rad).
    #[must_use]
    pub fn with_measurement_noise(mut self, position_noise: f64, orientation_noise: f64) -> Self {
        self.position_noise = position_noise;
        self.orientation_noise = orientation_noise;
        self
    }

    /// Checks every field's range.
    ///
    /// # Errors
    /// [`EstimationError::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("position_noise", self.position_noise),
            ("orientation_noise", self.orientation_noise),
            ("gate_threshold", self.gate_threshold),
            ("max_step", self.max_step),
            ("constraint_noise", self.constraint_noise),
            ("max_gap", self.max_gap),
        ];
        for (name, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(EstimationError::invalid(
                    name,
                    format!("{x} is not positive"),
                ));
            }
        }
        let non_negative = [
            ("linear_acceleration_noise", self.linear_acceleration_noise),
            (
                "angular_acceleration_noise",
                self.angular_acceleration_noise,
            ),
            ("quaternion_norm_tolerance", self.quaternion_norm_tolerance),
            ("batch_window", self.batch_window),
        ];
        for (name, x) in non_negative {
            if !(x.is_finite() && x >= 0.0) {
                return Err(EstimationError::invalid(name, format!("{x} is negative")));
            }
        }
        if !(self.init_covariance_scale.is_finite() && self.init_covariance_scale >= 1.0) {
            return Err(EstimationError::invalid(
                "init_covariance_scale",
                "must be >= 1",
            ));
        }
        if self.init_samples < 2 {
            return Err(EstimationError::invalid(
                "init_samples",
                "at least 2 samples are needed",
            ));
        }
        if self.max_consecutive_outliers == 0 {
            return Err(EstimationError::invalid(
                "max_consecutive_outliers",
                "must be >= 1",
            ));
        }
        Ok(())
    }
}
