//! Error-state (multiplicative) EKF on `R^3 x SO(3) x R^3 x R^3` fed with pose measurements.
//!
//! Call order: [`Ekf::new`], then [`Ekf::update`] once per measurement in time order; read
//! [`Ekf::estimate`] (current state and covariance) or [`Ekf::predict_to`] at any time.
//!
//! * Process: the nominal state follows the environment model exactly (same integrator
//!   as the [`Predictor`](crate::Predictor)); the covariance follows
//!   `P <- F P F^T + Q(dt)` with `F` the flow's analytic Jacobian in error coordinates
//!   (see `dynamics::jacobian`; forward differences only for the conveyor's contact) and `Q` white acceleration noise: per axis
//!   `q [[dt^3/3, dt^2/2], [dt^2/2, dt]]` on `(dp, dv)` and on `(dtheta, domega)`.
//! * Measurement: `z = (p, q)`, residual `r = (p_m - p, log(q_m q^-1))` (sign of `q_m`
//!   irrelevant), `H = [I6 0]`, noise `diag(sigma_p^2 I3, sigma_r^2 I3)`; gated by
//!   `r^T S^-1 r <= gate_threshold`.
//! * Start and batch window: the first `init_samples` are fitted by Gauss-Newton on the
//!   model's flow; while a sample lies within `batch_window` of the first one, the fit is
//!   redone (warm-started) over every accepted sample and replaces the EKF update.
//! * Tether: after each update the pseudo-measurements `|a - anchor| - L = 0` and
//!   `n . da/dt = 0` (noise `constraint_noise`, Joseph form), then an exact projection.

mod init;
pub mod settings;

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::body::BodyModel;
use crate::dynamics::Dynamics;
use crate::environment::Environment;
use crate::error::{EstimationError, Result};
use crate::measurement::{PoseMeasurement, ValidPose};
use crate::sparse::congruence;
use crate::state::{block, rotation_vector, Covariance, RigidBodyState};

use settings::EkfSettings;

type Matrix6 = SMatrix<f64, 6, 6>;
type Vector6 = SVector<f64, 6>;

/// A state estimate with its covariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Time of the estimate (s).
    pub t: f64,
    /// Estimated state.
    pub state: RigidBodyState,
    /// Covariance of the error state (ordering of [`ErrorVector`]).
    pub covariance: Covariance,
}

/// What [`Ekf::update`] did with a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum UpdateOutcome {
    /// Stored for the initial fit.
    Buffered {
        /// Samples stored.
        have: usize,
        /// Samples needed.
        need: usize,
    },
    /// The initial fit ran; the filter now has an estimate.
    Initialised,
    /// Fused.
    Accepted {
        /// Squared Mahalanobis distance of the innovation.
        mahalanobis_squared: f64,
    },
    /// Gated out as an outlier; the estimate was predicted to its time.
    RejectedOutlier {
        /// Squared Mahalanobis distance of the innovation.
        mahalanobis_squared: f64,
    },
}

/// Counters of the filter's life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FilterStats {
    /// Measurements used (initial fit included).
    pub samples_used: usize,
    /// Measurements gated out as outliers.
    pub outliers_rejected: usize,
    /// Re-initialisations after `max_consecutive_outliers` outliers in a row.
    pub reinitialisations: usize,
}

/// The rigid-body EKF. See the module documentation for the equations.
///
/// # Example
/// ```
/// use estimation::prelude::*;
/// use nalgebra::{Quaternion, Vector3};
/// let mut ekf = Ekf::new(&BodyModel::default(), &Environment::default(), &EkfSettings::default())?;
/// for k in 0..30 {
///     let t = k as f64 * 0.004;
///     let p = Vector3::new(0.0, 4.0 * t, 3.0 * t - 4.905 * t * t);
///     ekf.update(&PoseMeasurement::new(t, p, Quaternion::identity()))?;
/// }
/// let est = ekf.estimate().ok_or(EstimationError::NotInitialised { have: 0, need: 3 })?;
/// approx::assert_relative_eq!(est.state.linear_velocity.y, 4.0, epsilon = 1e-6);
/// # Ok::<(), estimation::EstimationError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Ekf {
    dynamics: Dynamics,
    settings: EkfSettings,
    buffer: Vec<ValidPose>,
    /// Accepted samples of the batch window and the fitted state at its first sample.
    window: Vec<ValidPose>,
    window_start: Option<RigidBodyState>,
    initial_outliers: Vec<f64>,
    rejected_run: Vec<ValidPose>,
    estimate: Option<Estimate>,
    last_t: Option<f64>,
    stats: FilterStats,
}

impl Ekf {
    /// A filter for `body` moving in `environment`.
    ///
    /// # Errors
    /// [`EstimationError::InvalidParameter`] for invalid settings, body or environment.
    pub fn new(
        body: &BodyModel,
        environment: &Environment,
        settings: &EkfSettings,
    ) -> Result<Self> {
        settings.validate()?;
        Ok(Self {
            dynamics: Dynamics::new(body, environment, settings.max_step)?,
            settings: *settings,
            buffer: Vec::with_capacity(settings.init_samples),
            window: Vec::new(),
            window_start: None,
            initial_outliers: Vec::new(),
            rejected_run: Vec::new(),
            estimate: None,
            last_t: None,
            stats: FilterStats::default(),
        })
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &EkfSettings {
        &self.settings
    }

    /// The current estimate (at the last measurement's time), once initialised.
    #[must_use]
    pub fn estimate(&self) -> Option<&Estimate> {
        self.estimate.as_ref()
    }

    /// Times (s) of the samples the initial fit dropped as outliers.
    #[must_use]
    pub fn initial_outliers(&self) -> &[f64] {
        &self.initial_outliers
    }

    /// Counters.
    #[must_use]
    pub fn stats(&self) -> FilterStats {
        self.stats
    }

    /// The estimate propagated to `t` by the process model (the filter is not changed).
    ///
    /// # Errors
    /// [`EstimationError::NotInitialised`] before the initial fit;
    /// [`EstimationError::TimeBeforeStart`] for `t` before the estimate;
    /// [`EstimationError::InvalidParameter`] for `t` more than 1e7 steps ahead.
    pub fn predict_to(&self, t: f64) -> Result<Estimate> {
        let est = self.estimate.ok_or(EstimationError::NotInitialised {
            have: self.buffer.len(),
            need: self.settings.init_samples,
        })?;
        if !t.is_finite() || t < est.t {
            return Err(EstimationError::TimeBeforeStart { t, start: est.t });
        }
        if (t - est.t) / self.settings.max_step > 1e7 {
            return Err(EstimationError::invalid(
                "t",
                "more than 1e7 integration steps ahead",
            ));
        }
        Ok(self.propagate(&est, t))
    }

    /// Feeds one measurement.
    ///
    /// # Errors
    /// [`EstimationError::NonFiniteMeasurement`], [`EstimationError::NonUnitQuaternion`],
    /// [`EstimationError::NonIncreasingTime`] (duplicate or out-of-order timestamp) and
    /// [`EstimationError::NumericalFailure`]; in every error case the filter is unchanged.
    pub fn update(&mut self, measurement: &PoseMeasurement) -> Result<UpdateOutcome> {
        let pose = measurement.validated(self.settings.quaternion_norm_tolerance)?;
        if let Some(last) = self.last_t {
            if pose.t <= last {
                return Err(EstimationError::NonIncreasingTime { t: pose.t, last });
            }
        }
        if let Some(est) = self.estimate {
            if pose.t - est.t > self.settings.max_gap {
                tracing::info!(gap = pose.t - est.t, "long gap: starting a new track");
                self.estimate = None;
                self.window.clear();
                self.window_start = None;
                self.rejected_run.clear();
            }
        }
        let Some(est) = self.estimate else {
            self.buffer.push(pose);
            if self.buffer.len() < self.settings.init_samples {
                self.last_t = Some(pose.t);
                return Ok(UpdateOutcome::Buffered {
                    have: self.buffer.len(),
                    need: self.settings.init_samples,
                });
            }
            let initial = self.initial_estimate(&self.buffer);
            let (start, initial, kept) = match initial {
                Ok(e) => e,
                Err(e) => {
                    self.buffer.pop();
                    return Err(e);
                }
            };
            self.initial_outliers = self
                .buffer
                .iter()
                .filter(|b| !kept.iter().any(|k| k.t == b.t))
                .map(|b| b.t)
                .collect();
            self.stats.outliers_rejected += self.initial_outliers.len();
            self.stats.samples_used += kept.len();
            self.buffer.clear();
            self.window = kept;
            self.window_start = Some(start);
            self.estimate = Some(initial);
            self.last_t = Some(pose.t);
            return Ok(UpdateOutcome::Initialised);
        };
        let predicted = self.propagate(&est, pose.t);
        let (updated, d2) = self.fuse(&predicted, &pose)?;
        self.last_t = Some(pose.t);
        match updated {
            Some(e) => {
                let refit = self.refit_window(&pose);
                self.estimate = Some(refit.unwrap_or(e));
                self.rejected_run.clear();
                self.stats.samples_used += 1;
                Ok(UpdateOutcome::Accepted {
                    mahalanobis_squared: d2,
                })
            }
            None => {
                self.stats.outliers_rejected += 1;
                self.estimate = Some(predicted);
                self.rejected_run.push(pose);
                if self.rejected_run.len() >= self.settings.max_consecutive_outliers {
                    self.reinitialise_from_rejected();
                }
                Ok(UpdateOutcome::RejectedOutlier {
                    mahalanobis_squared: d2,
                })
            }
        }
    }

    fn reinitialise_from_rejected(&mut self) {
        let n = self.settings.init_samples.min(self.rejected_run.len());
        let start = self.rejected_run.len() - n;
        let recent: Vec<ValidPose> = self
            .rejected_run
            .get(start..)
            .map(<[_]>::to_vec)
            .unwrap_or_default();
        self.window.clear();
        self.window_start = None;
        if let Ok((_, e, _)) = self.initial_estimate(&recent) {
            tracing::warn!(
                t = e.t,
                "re-initialising the EKF after consecutive outliers"
            );
            self.estimate = Some(e);
            self.stats.reinitialisations += 1;
            self.stats.outliers_rejected -= n.min(self.stats.outliers_rejected);
            self.stats.samples_used += n;
        }
        self.rejected_run.clear();
    }

    /// The fitted state at the first sample, the estimate at the last one and the samples
    /// kept. Samples whose residual after the fit exceeds the gate are dropped one at a time
    /// (worst first) and the fit repeated, while at least 3 samples remain.
    fn initial_estimate(
        &self,
        samples: &[ValidPose],
    ) -> Result<(RigidBodyState, Estimate, Vec<ValidPose>)> {
        let mut kept = samples.to_vec();
        loop {
            let (_, guess, _) = init::linear_fit(&self.dynamics, &self.settings, &kept)?;
            let (x1, est) = self.fit_samples(&kept, &guess)?;
            let worst = init::worst_residual(&self.dynamics, &self.settings, &kept, &x1);
            match worst {
                Some((i, d2)) if d2 > self.settings.gate_threshold && kept.len() > 3 => {
                    kept.remove(i);
                }
                _ => return Ok((x1, est, kept)),
            }
        }
    }

    fn fit_samples(
        &self,
        samples: &[ValidPose],
        guess: &RigidBodyState,
    ) -> Result<(RigidBodyState, Estimate)> {
        let t1 = samples.first().map_or(0.0, |s| s.t);
        let (state, covariance) = init::model_fit(&self.dynamics, &self.settings, samples, guess)?;
        let start = Estimate {
            t: t1,
            state,
            covariance,
        };
        let t_last = samples.last().map_or(t1, |s| s.t);
        Ok((
            state,
            self.apply_constraints(self.propagate(&start, t_last)),
        ))
    }

    /// Inside the batch window: adds `pose` to the window and refits the model to all of
    /// it (warm-started); `None` once the window has closed or if the fit fails.
    fn refit_window(&mut self, pose: &ValidPose) -> Option<Estimate> {
        let start = self.window_start?;
        let t1 = self.window.first()?.t;
        if pose.t - t1 > self.settings.batch_window {
            self.window.clear();
            self.window_start = None;
            return None;
        }
        self.window.push(*pose);
        match self.fit_samples(&self.window, &start) {
            Ok((x1, est)) => {
                self.window_start = Some(x1);
                Some(est)
            }
            Err(e) => {
                tracing::debug!(error = %e, "batch refit failed; keeping the EKF update");
                None
            }
        }
    }

    /// Nominal state by the model, covariance by the linearised flow plus process noise.
    fn propagate(&self, est: &Estimate, t: f64) -> Estimate {
        let dt = t - est.t;
        if dt <= 0.0 {
            return *est;
        }
        let (x, f) = self.dynamics.flow_with_jacobian(&est.state, dt);
        let mut p = congruence(&f, &est.covariance);
        let qa = self.settings.linear_acceleration_noise.powi(2);
        let qw = self.settings.angular_acceleration_noise.powi(2);
        let (d1, d2, d3) = (dt, dt * dt / 2.0, dt * dt * dt / 3.0);
        for i in 0..3 {
            for (x0, v0, q) in [
                (block::POSITION, block::LINEAR_VELOCITY, qa),
                (block::ORIENTATION, block::ANGULAR_VELOCITY, qw),
            ] {
                let (a, b) = (x0 + i, v0 + i);
                p[(a, a)] += q * d3;
                p[(a, b)] += q * d2;
                p[(b, a)] += q * d2;
                p[(b, b)] += q * d1;
            }
        }
        // Both terms are exactly symmetric.
        Estimate {
            t,
            state: x,
            covariance: p,
        }
    }

    /// Gated measurement update; `None` when gated out.
    fn fuse(&self, pred: &Estimate, pose: &ValidPose) -> Result<(Option<Estimate>, f64)> {
        let mut r = Vector6::zeros();
        r.fixed_rows_mut::<3>(0)
            .copy_from(&(pose.position - pred.state.position));
        r.fixed_rows_mut::<3>(3).copy_from(&rotation_vector(
            &(pose.orientation * pred.state.orientation.inverse()),
        ));
        let mut s: Matrix6 = pred.covariance.fixed_view::<6, 6>(0, 0).into_owned();
        let (vp, vr) = (
            self.settings.position_noise.powi(2),
            self.settings.orientation_noise.powi(2),
        );
        for i in 0..3 {
            s[(i, i)] += vp;
            s[(i + 3, i + 3)] += vr;
        }
        let chol = s
            .cholesky()
            .ok_or_else(|| EstimationError::NumericalFailure {
                step: "innovation covariance factorisation".to_owned(),
            })?;
        // With S = L L^T: y = L^-1 r, W^T = L^-1 H P, so d^2 = |y|^2, K r = W y and
        // P - K H P = P - W W^T (exactly symmetric).
        let l = chol.l();
        let hp: SMatrix<f64, 6, 12> = pred.covariance.fixed_rows::<6>(0).into_owned();
        let (Some(y), Some(wt)) = (l.solve_lower_triangular(&r), l.solve_lower_triangular(&hp))
        else {
            return Err(EstimationError::NumericalFailure {
                step: "innovation covariance solve".to_owned(),
            });
        };
        let d2 = y.norm_squared();
        if !d2.is_finite() {
            return Err(EstimationError::NumericalFailure {
                step: "innovation distance".to_owned(),
            });
        }
        if d2 > self.settings.gate_threshold {
            return Ok((None, d2));
        }
        let est = Estimate {
            t: pose.t,
            state: pred.state.retract(&wt.tr_mul(&y)),
            covariance: pred.covariance - wt.tr_mul(&wt),
        };
        let est = self.apply_constraints(est);
        if !est.state.is_finite() {
            return Err(EstimationError::NumericalFailure {
                step: "state update".to_owned(),
            });
        }
        Ok((Some(est), d2))
    }

    /// Tether pseudo-measurements and exact projection; identity otherwise.
    fn apply_constraints(&self, est: Estimate) -> Estimate {
        let Some(c0) = self.dynamics.constraint_residual(&est.state) else {
            return est;
        };
        let Some(c) = self.dynamics.constraint_jacobian(&est.state) else {
            return est;
        };
        let rc = self.settings.constraint_noise.powi(2);
        let pct = est.covariance * c.transpose();
        let s = c * pct + SMatrix::<f64, 2, 2>::identity() * rc;
        let Some(s_inv) = s.try_inverse() else {
            return est;
        };
        let k = pct * s_inv;
        let state = self.dynamics.project(&est.state.retract(&(k * (-c0))));
        // Joseph form (I - K C) P (I - K C)^T + K R K^T, expanded into rank-2 terms:
        // P - K (P C^T)^T - (P C^T) K^T + K S K^T.
        let k_pct = k * pct.transpose();
        let p = est.covariance - k_pct - k_pct.transpose() + k * s * k.transpose();
        Estimate {
            t: est.t,
            state,
            covariance: symmetrise(&p),
        }
    }
}

fn symmetrise(p: &Covariance) -> Covariance {
    (p + p.transpose()) * 0.5
}
