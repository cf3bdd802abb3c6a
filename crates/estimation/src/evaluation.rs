//! Runs the filter over a measurement record and scores it against ground truth: the
//! velocity errors at given times and the error of a prediction made from one of them.
//! Shared by the `estimate_and_predict` example and the data-driven tests.

use serde::{Deserialize, Serialize};

use crate::body::BodyModel;
use crate::dataset::{truth_at, TruthSample};
use crate::environment::Environment;
use crate::error::{EstimationError, Result};
use crate::filter::settings::EkfSettings;
use crate::filter::{Ekf, Estimate, UpdateOutcome};
use crate::measurement::PoseMeasurement;
use crate::predictor::{Predictor, PredictorSettings, TrajectoryKnot};

/// When to score the filter, in seconds after the first measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct EvaluationSettings {
    /// Times of the velocity-error checks (s after the first sample). Default 0.04, 0.1, 0.2.
    pub check_times: Vec<f64>,
    /// Time of the estimate the prediction starts from (s after the first sample). Default 0.1.
    pub prediction_from: f64,
    /// Prediction horizon (s). Default 0.5.
    pub prediction_horizon: f64,
    /// Spacing of the predicted knots written to the report (s). Default 0.01.
    pub knot_spacing: f64,
}

impl Default for EvaluationSettings {
    fn default() -> Self {
        Self {
            check_times: vec![0.04, 0.1, 0.2],
            prediction_from: 0.1,
            prediction_horizon: 0.5,
            knot_spacing: 0.01,
        }
    }
}

/// Velocity errors at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VelocityError {
    /// Time after the first sample (s).
    pub t_s: f64,
    /// `|v_est - v_true|` (m/s).
    pub linear_m_s: f64,
    /// `|omega_est - omega_true|` (rad/s).
    pub angular_rad_s: f64,
}

/// The scores of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluationReport {
    /// Velocity errors at the check times (those inside the record).
    pub velocity_errors: Vec<VelocityError>,
    /// Position error of the prediction at `prediction_from + prediction_horizon` (m).
    pub prediction_error_m: f64,
    /// Measurements gated out.
    pub outliers_rejected: usize,
    /// Measurements used.
    pub samples_used: usize,
    /// Times of the measurements gated out (s, absolute).
    pub rejected_times: Vec<f64>,
    /// The estimate after every measurement (times absolute).
    pub estimates: Vec<Estimate>,
    /// The predicted knots (times absolute).
    pub prediction: Vec<TrajectoryKnot>,
}

/// Median of the norm of a 3-vector of independent standard normal components: the square
/// root of the chi-square(3) median 2.365974.
pub const MEDIAN_NORM_3D: f64 = 1.538_172;

/// The Cramer-Rao bound of the free-flight COM estimate from position samples alone.
///
/// Model per axis: `p_i = p + v tau_i + g tau_i^2 / 2 + e_i`, `tau_i = t_i - t_last`,
/// gravity known, `e_i ~ N(0, sigma^2)` independent. The Fisher information of `(p, v)`
/// at the last sample is `sigma^-2 [[n, S1], [S1, S2]]` (`S1 = sum tau_i`,
/// `S2 = sum tau_i^2`), so any unbiased estimator has `var v >= sigma^2 n / (n S2 - S1^2)`
/// and, for the position predicted `h` ahead, `sigma^2 (S2 - 2 h S1 + n h^2) / (n S2 - S1^2)`.
/// The model is linear and Gaussian, so the least-squares fit attains the bound. In free
/// flight the orientation and its torque-free dynamics carry no information about the COM
/// (the likelihood factorises into a translational and a rotational part), so the bound
/// holds for the full rigid-body fit as well; a smoother cannot lower it at the last sample
/// either (the smoothed and the filtered estimate coincide there).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BallisticBound {
    /// Number of samples.
    pub samples: usize,
    /// Standard deviation per axis of the velocity at the last sample (m/s).
    pub velocity_sd: f64,
    /// Standard deviation per axis of the position predicted `horizon` after the last
    /// sample (m).
    pub prediction_sd: f64,
    /// Median of the velocity error's norm, `MEDIAN_NORM_3D * velocity_sd` (m/s).
    pub velocity_median: f64,
    /// Median of the prediction error's norm (m).
    pub prediction_median: f64,
}

impl BallisticBound {
    /// The bound for samples at `sample_times` (s, any order) with position noise
    /// `position_noise` (m, per axis) and a prediction `horizon` (s) after the last sample.
    ///
    /// # Errors
    /// [`EstimationError::InvalidParameter`] for fewer than two distinct finite times, a
    /// non-positive noise or a non-finite horizon.
    pub fn new(sample_times: &[f64], position_noise: f64, horizon: f64) -> Result<Self> {
        if !(position_noise.is_finite() && position_noise > 0.0) {
            return Err(EstimationError::invalid(
                "position_noise",
                "must be positive",
            ));
        }
        if !horizon.is_finite() {
            return Err(EstimationError::invalid("horizon", "must be finite"));
        }
        let last = sample_times
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let n = sample_times.len() as f64;
        let s1: f64 = sample_times.iter().map(|t| t - last).sum();
        let s2: f64 = sample_times.iter().map(|t| (t - last).powi(2)).sum();
        let det = n * s2 - s1 * s1;
        if !(last.is_finite() && det.is_finite() && det > 1e-12 * n * s2.max(f64::MIN_POSITIVE)) {
            return Err(EstimationError::invalid(
                "sample_times",
                "need at least two distinct finite times",
            ));
        }
        let var = position_noise * position_noise;
        let velocity_sd = (var * n / det).sqrt();
        let prediction_sd = (var * (s2 - 2.0 * horizon * s1 + n * horizon * horizon) / det).sqrt();
        Ok(Self {
            samples: sample_times.len(),
            velocity_sd,
            prediction_sd,
            velocity_median: MEDIAN_NORM_3D * velocity_sd,
            prediction_median: MEDIAN_NORM_3D * prediction_sd,
        })
    }
}

fn missing_truth(t: f64) -> EstimationError {
    EstimationError::TimeBeforeStart { t, start: f64::NAN }
}

/// Filters `measurements` with `body` in `environment` and scores the result against `truth`.
///
/// # Errors
/// Propagates the filter's errors on bad measurements; [`EstimationError::NotInitialised`]
/// if the record is shorter than the initial fit or the prediction time;
/// [`EstimationError::TimeBeforeStart`] if the truth does not cover a check time.
pub fn evaluate(
    body: &BodyModel,
    environment: &Environment,
    ekf_settings: &EkfSettings,
    evaluation: &EvaluationSettings,
    measurements: &[PoseMeasurement],
    truth: &[TruthSample],
) -> Result<EvaluationReport> {
    let mut ekf = Ekf::new(body, environment, ekf_settings)?;
    let first = measurements
        .first()
        .map(|m| m.t)
        .ok_or(EstimationError::NotInitialised {
            have: 0,
            need: ekf_settings.init_samples,
        })?;
    let mut wanted: Vec<f64> = evaluation.check_times.clone();
    wanted.push(evaluation.prediction_from);
    let mut snapshots: Vec<(f64, Option<Estimate>)> =
        wanted.iter().map(|t| (first + t, None)).collect();
    let mut estimates = Vec::with_capacity(measurements.len());
    let mut rejected_times = Vec::new();
    for (i, m) in measurements.iter().enumerate() {
        match ekf.update(m)? {
            UpdateOutcome::RejectedOutlier { .. } => rejected_times.push(m.t),
            UpdateOutcome::Initialised => rejected_times.extend_from_slice(ekf.initial_outliers()),
            _ => {}
        }
        let next_t = measurements.get(i + 1).map_or(f64::INFINITY, |n| n.t);
        for (t, slot) in snapshots.iter_mut() {
            if slot.is_none() && m.t <= *t + 1e-9 && next_t > *t + 1e-9 && ekf.estimate().is_some()
            {
                *slot = Some(ekf.predict_to(t.max(m.t))?);
            }
        }
        if let Some(e) = ekf.estimate() {
            estimates.push(*e);
        }
    }
    let velocity_errors = evaluation
        .check_times
        .iter()
        .zip(&snapshots)
        .filter_map(|(rel, (_, est))| est.map(|e| (rel, e)))
        .map(|(rel, e)| {
            let tr = truth_at(truth, e.t).ok_or_else(|| missing_truth(e.t))?;
            Ok(VelocityError {
                t_s: *rel,
                linear_m_s: (e.state.linear_velocity - tr.state.linear_velocity).norm(),
                angular_rad_s: (e.state.angular_velocity - tr.state.angular_velocity).norm(),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let start = snapshots
        .last()
        .and_then(|(_, e)| *e)
        .ok_or(EstimationError::NotInitialised {
            have: measurements.len(),
            need: ekf_settings.init_samples,
        })?;
    let predictor = Predictor::new(body, environment, &PredictorSettings::default())?;
    let knots = (evaluation.prediction_horizon / evaluation.knot_spacing)
        .round()
        .max(1.0) as usize;
    let dt = evaluation.prediction_horizon / knots as f64;
    let prediction = predictor.predict_uniform(start.t, &start.state, knots, dt)?;
    let end = prediction.last().ok_or_else(|| missing_truth(start.t))?;
    let true_end = truth_at(truth, end.t).ok_or_else(|| missing_truth(end.t))?;
    if (true_end.t - end.t).abs() > 1e-6 {
        return Err(missing_truth(end.t));
    }
    let stats = ekf.stats();
    Ok(EvaluationReport {
        velocity_errors,
        prediction_error_m: (end.state.position - true_end.state.position).norm(),
        outliers_rejected: stats.outliers_rejected,
        samples_used: stats.samples_used,
        rejected_times,
        estimates,
        prediction,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ballistic_bound_of_the_first_tenth_of_a_second() {
        // 26 samples at 250 Hz, 1 mm: sigma_v = 1 mm / sqrt(sum (t - mean)^2).
        let times: Vec<f64> = (0..26).map(|k| f64::from(k) * 0.004).collect();
        let b = BallisticBound::new(&times, 1e-3, 0.5).unwrap_or_else(|e| panic!("{e}"));
        let sxx = 0.004f64.powi(2) * 26.0 * (26.0 * 26.0 - 1.0) / 12.0;
        assert!((b.velocity_sd - 1e-3 / sxx.sqrt()).abs() < 1e-12);
        // Prediction at t = 0.6 s: sigma^2 (1/n + (0.6 - 0.05)^2 / Sxx).
        let pred = 1e-3 * (1.0 / 26.0 + 0.55f64.powi(2) / sxx).sqrt();
        assert!((b.prediction_sd - pred).abs() < 1e-12);
        assert!((b.velocity_median - 0.010_06).abs() < 1e-4, "{b:?}");
        assert!((b.prediction_median - 0.005_54).abs() < 1e-4, "{b:?}");
        assert!(BallisticBound::new(&[0.1, 0.1], 1e-3, 0.5).is_err());
        assert!(BallisticBound::new(&times, 0.0, 0.5).is_err());
        assert!(BallisticBound::new(&[], 1e-3, 0.5).is_err());
        assert!(BallisticBound::new(&times, 1e-3, f64::NAN).is_err());
    }
}
