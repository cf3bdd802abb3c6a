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
//! * Tether: the constraint `c(x) = (|a - anchor| - L, n . da/dt) = 0` is imposed exactly.
//!   The covariance lives on its 10-dimensional tangent space `C dx = 0` (`P = T Sigma T^T`,
//!   `Sigma` 10 x 10): propagation `F_r Sigma F_r^T` plus the process noise conditioned on
//!   the constraint, the pose update on `Sigma`, the state projected onto the constraint
//!   (module `tether`); no pseudo-measurements. The filter keeps `Sigma` between updates
//!   and forms the 12 x 12 `T Sigma T^T` when [`Ekf::estimate`] is first called after an
//!   update. The initial fit's covariance is conditioned
//!   on the constraint once (a noiseless measurement). The model is a rigid rod: a slack
//!   rope is a model mismatch, seen as gated outliers and re-initialisations.
//! * Split fast path: while the covariance has exactly zero blocks between `(p, v)` and
//!   `(theta, omega)` and the model does not couple them (free flight, drag, the conveyor
//!   above the belt), the propagation and the update run on the two 6 x 6 halves; the
//!   result is the full 12 x 12 computation's up to round-off (the zero blocks stay zero).

mod correction;
mod init;
pub mod settings;
mod tether;

use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use crate::body::BodyModel;
use crate::dynamics::{Dynamics, Matrix6, ROTATIONAL, TRANSLATIONAL};
use crate::environment::Environment;
use crate::error::{EstimationError, Result};
use crate::measurement::{PoseMeasurement, ValidPose};
use crate::sparse::{congruence, congruence_dense};
use crate::state::{block, rotation_vector, Covariance, ErrorVector, RigidBodyState};

use correction::Innovation;
use settings::EkfSettings;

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
#[derive(Debug)]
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
    /// The tether's tangent basis and covariance at a state (the last tether update's),
    /// the start of the next update when it starts from that state.
    tangent: Option<tether::TangentCovariance>,
    /// True when `estimate`'s covariance is stale and `tangent` holds it (after a tether
    /// update, which does not form the 12 x 12 matrix).
    covariance_pending: bool,
    /// `estimate` with the 12 x 12 covariance formed from `tangent`, on the first read
    /// while `covariance_pending`.
    expanded: OnceLock<Estimate>,
}

impl Clone for Ekf {
    /// A field-wise copy, except that the lazily formed covariance view is not copied (the
    /// clone forms its own on its first read): copying the empty cell would cost a 1.2 kB
    /// move per clone.
    fn clone(&self) -> Self {
        Self {
            dynamics: self.dynamics.clone(),
            settings: self.settings,
            buffer: self.buffer.clone(),
            window: self.window.clone(),
            window_start: self.window_start,
            initial_outliers: self.initial_outliers.clone(),
            rejected_run: self.rejected_run.clone(),
            estimate: self.estimate,
            last_t: self.last_t,
            stats: self.stats,
            tangent: self.tangent,
            covariance_pending: self.covariance_pending,
            expanded: OnceLock::new(),
        }
    }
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
            tangent: None,
            covariance_pending: false,
            expanded: OnceLock::new(),
        })
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &EkfSettings {
        &self.settings
    }

    /// The current estimate (at the last measurement's time), once initialised.
    ///
    /// After a tether update the covariance is formed here from the filter's tangent
    /// covariance (`T Sigma T^T`, once per update, on the first call).
    #[must_use]
    pub fn estimate(&self) -> Option<&Estimate> {
        let est = self.estimate.as_ref()?;
        match &self.tangent {
            Some(tangent) if self.covariance_pending => {
                Some(self.expanded.get_or_init(|| Estimate {
                    covariance: tangent.expand(),
                    ..*est
                }))
            }
            _ => Some(est),
        }
    }

    /// Replaces the estimate by one with its full covariance (the tangent cache, which
    /// belonged to the previous one, is dropped). Off the per-sample path (start, batch
    /// window, re-initialisation, gaps), so kept out of line.
    #[inline(never)]
    fn set_estimate(&mut self, estimate: Option<Estimate>) {
        self.estimate = estimate;
        self.tangent = None;
        self.covariance_pending = false;
        self.expanded = OnceLock::new();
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
        let est = *self.estimate().ok_or(EstimationError::NotInitialised {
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
        if let Some(est) = &self.estimate {
            if pose.t - est.t > self.settings.max_gap {
                tracing::info!(gap = pose.t - est.t, "long gap: starting a new track");
                self.set_estimate(None);
                self.window.clear();
                self.window_start = None;
                self.rejected_run.clear();
            }
        }
        let Some(est) = self.estimate.as_ref() else {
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
            self.set_estimate(Some(initial));
            self.last_t = Some(pose.t);
            return Ok(UpdateOutcome::Initialised);
        };
        // The estimate becomes the update (or, gated out, the prediction) in place.
        let (accepted, d2) = match self.dynamics.environment() {
            Environment::Tether(_) => {
                let step = tether::TetherStep {
                    dynamics: &self.dynamics,
                    settings: &self.settings,
                };
                let Some(est) = self.estimate.as_mut() else {
                    return Err(EstimationError::NotInitialised {
                        have: 0,
                        need: self.settings.init_samples,
                    });
                };
                let (accepted, d2) = step.update(est, &mut self.tangent, &pose)?;
                self.covariance_pending = true;
                self.expanded = OnceLock::new();
                (accepted, d2)
            }
            _ => {
                let mut work = self.propagate(est, pose.t);
                let (accepted, d2) = self.fuse(&mut work, &pose)?;
                // Without a tether there is no tangent cache to drop.
                self.estimate = Some(work);
                (accepted, d2)
            }
        };
        self.last_t = Some(pose.t);
        match accepted {
            true => {
                if let Some(refit) = self.refit_window(&pose) {
                    self.set_estimate(Some(refit));
                }
                self.rejected_run.clear();
                self.stats.samples_used += 1;
                Ok(UpdateOutcome::Accepted {
                    mahalanobis_squared: d2,
                })
            }
            false => {
                self.stats.outliers_rejected += 1;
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
            self.set_estimate(Some(e));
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
        let mut start = Estimate {
            t: t1,
            state,
            covariance,
        };
        // The tether: condition the fit's covariance on the constraint once; propagation
        // keeps it there.
        self.apply_constraints(&mut start);
        let t_last = samples.last().map_or(t1, |s| s.t);
        Ok((state, self.propagate(&start, t_last)))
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
    ///
    /// When the covariance has no translation-rotation correlation and the model does not
    /// couple them over `dt` (free flight, the conveyor above the belt), the propagation
    /// runs on the two 6 x 6 halves (the same products, without the zero blocks).
    fn propagate(&self, est: &Estimate, t: f64) -> Estimate {
        let dt = t - est.t;
        if dt <= 0.0 {
            return *est;
        }
        let step = tether::TetherStep {
            dynamics: &self.dynamics,
            settings: &self.settings,
        };
        if let Some(tethered) = step.propagate(est, self.tangent.as_ref(), t) {
            return tethered;
        }
        let split = if is_split(&est.covariance) {
            self.dynamics.flow_with_split_jacobian(&est.state, dt)
        } else {
            None
        };
        let (state, mut covariance) = match split {
            Some((x, f)) => {
                let mut p = Covariance::zeros();
                let pt = gather(&est.covariance, &TRANSLATIONAL);
                let pt = match f.ballistic {
                    Some(tau) => ballistic_congruence(&pt, tau),
                    None => congruence_dense(&f.translational, &pt),
                };
                scatter(&mut p, &TRANSLATIONAL, &pt);
                let pr = congruence_dense(&f.rotational, &gather(&est.covariance, &ROTATIONAL));
                scatter(&mut p, &ROTATIONAL, &pr);
                (x, p)
            }
            None => {
                let (x, f) = self.dynamics.flow_with_jacobian(&est.state, dt);
                (x, congruence(&f, &est.covariance))
            }
        };
        self.add_process_noise(&mut covariance, dt);
        Estimate {
            t,
            state,
            covariance,
        }
    }

    /// White acceleration noise over `dt`: per axis `q [[dt^3/3, dt^2/2], [dt^2/2, dt]]` on
    /// `(dp, dv)` and on `(dtheta, domega)` (exactly symmetric).
    fn add_process_noise(&self, p: &mut Covariance, dt: f64) {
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
    }

    /// Gated measurement update of `est` in place: `true` when fused, `false` when gated
    /// out (then `est` is unchanged), with the squared Mahalanobis distance. On an error
    /// `est` may be partly updated and must be discarded.
    ///
    /// Without translation-rotation correlation in the covariance the innovation
    /// covariance is block diagonal and the update splits exactly into a position update
    /// of `(p, v)` and an attitude update of `(theta, omega)`.
    fn fuse(&self, est: &mut Estimate, pose: &ValidPose) -> Result<(bool, f64)> {
        let (r, variances) = pose_residual(&self.settings, &est.state, pose);
        let [vp, _, _, vr, _, _] = variances;
        let (dp, dtheta) = (
            nalgebra::Vector3::new(r[0], r[1], r[2]),
            nalgebra::Vector3::new(r[3], r[4], r[5]),
        );
        let failure = || EstimationError::NumericalFailure {
            step: "innovation covariance factorisation".to_owned(),
        };
        let mut dx = ErrorVector::zeros();
        let d2 = if is_split(&est.covariance) {
            let mut pt = gather(&est.covariance, &TRANSLATIONAL);
            let mut pr = gather(&est.covariance, &ROTATIONAL);
            let it = Innovation::<6, 3>::new(&pt, &dp.into(), &[vp; 3]).ok_or_else(failure)?;
            let ir = Innovation::<6, 3>::new(&pr, &dtheta.into(), &[vr; 3]).ok_or_else(failure)?;
            let d2 = it.d2 + ir.d2;
            if d2 > self.settings.gate_threshold {
                return Ok((false, d2));
            }
            for (half, p_half, innovation) in
                [(&TRANSLATIONAL, &mut pt, &it), (&ROTATIONAL, &mut pr, &ir)]
            {
                let dx_half = innovation.apply(p_half);
                scatter(&mut est.covariance, half, p_half);
                for (&i, d) in half.iter().zip(dx_half) {
                    dx[i] = d;
                }
            }
            d2
        } else {
            let innovation =
                Innovation::<12, 6>::new(&est.covariance, &r, &variances).ok_or_else(failure)?;
            if innovation.d2 > self.settings.gate_threshold {
                return Ok((false, innovation.d2));
            }
            dx = ErrorVector::from(innovation.apply(&mut est.covariance));
            innovation.d2
        };
        est.t = pose.t;
        est.state = est.state.retract(&dx);
        if !est.state.is_finite() {
            return Err(EstimationError::NumericalFailure {
                step: "state update".to_owned(),
            });
        }
        Ok((true, d2))
    }

    /// The tether: conditions the estimate on its constraint `c(x) = 0` (a measurement
    /// without noise: the state corrected by `-K c(x)` and projected, `P - K C P`); the
    /// filter then keeps the covariance on the constraint's tangent space. Identity
    /// without a tether; only the projection when `C P C^T` is singular (the covariance
    /// already on the constraint).
    fn apply_constraints(&self, est: &mut Estimate) {
        let Some(c0) = self.dynamics.constraint_residual(&est.state) else {
            return;
        };
        let Some(c) = self.dynamics.constraint_jacobian(&est.state) else {
            return;
        };
        // Square-root form, as the pose update: C P C^T = L L^T, W^T = L^-1 C P,
        // K r = W L^-1 r, P - K C P = P - W W^T (a rank-2 downdate, exactly symmetric).
        let cp = c * est.covariance;
        let s = cp * c.transpose();
        let Some(chol) = s.cholesky() else {
            est.state = self.dynamics.project(&est.state);
            return;
        };
        let l = chol.l();
        let (Some(wt), Some(y)) = (
            l.solve_lower_triangular(&cp),
            l.solve_lower_triangular(&-c0),
        ) else {
            return;
        };
        est.state = self.dynamics.project(&est.state.retract(&wt.tr_mul(&y)));
        let (w0, w1) = (wt.row(0), wt.row(1));
        for j in 0..RigidBodyState::NDX {
            for i in 0..RigidBodyState::NDX {
                est.covariance[(i, j)] -= w0[i] * w0[j] + w1[i] * w1[j];
            }
        }
    }
}

/// Pose residual `(p_m - p, log(q_m q^-1))` (the sign of `q_m` is irrelevant) and the
/// measurement variances.
fn pose_residual(
    settings: &EkfSettings,
    state: &RigidBodyState,
    pose: &ValidPose,
) -> ([f64; 6], [f64; 6]) {
    let dp = pose.position - state.position;
    let dtheta = rotation_vector(&(pose.orientation * state.orientation.inverse()));
    let (vp, vr) = (
        settings.position_noise.powi(2),
        settings.orientation_noise.powi(2),
    );
    (
        [dp.x, dp.y, dp.z, dtheta.x, dtheta.y, dtheta.z],
        [vp, vp, vp, vr, vr, vr],
    )
}

/// True when `p` has no correlation between translation `(p, v)` and rotation
/// `(theta, omega)` (exact zeros, as the decoupled models and measurements keep them).
fn is_split(p: &Covariance) -> bool {
    TRANSLATIONAL
        .iter()
        .all(|&i| ROTATIONAL.iter().all(|&j| p[(i, j)] == 0.0))
}

/// The 6 x 6 sub-matrix of `p` on the coordinates `half`.
fn gather(p: &Covariance, half: &[usize; 6]) -> Matrix6 {
    Matrix6::from_fn(|i, j| p[(half[i], half[j])])
}

/// Writes `block` into the coordinates `half` of `p`.
fn scatter(p: &mut Covariance, half: &[usize; 6], block: &Matrix6) {
    for (j, &cj) in half.iter().enumerate() {
        for (i, &ci) in half.iter().enumerate() {
            p[(ci, cj)] = block[(i, j)];
        }
    }
}

/// `F P F^T` for `F = [[I, tau I], [0, I]]` on `(dp, dv)`: with `P = [[A, B], [B^T, C]]`,
/// `A' = A + tau (B + B^T) + tau^2 C`, `B' = B + tau C`, `C' = C` (exactly symmetric).
fn ballistic_congruence(p: &Matrix6, tau: f64) -> Matrix6 {
    let mut out = *p;
    for i in 0..3 {
        for j in 0..3 {
            let (b, bt, c) = (p[(i, j + 3)], p[(j, i + 3)], p[(i + 3, j + 3)]);
            let cross = b + tau * c;
            out[(i, j + 3)] = cross;
            out[(j + 3, i)] = cross;
            out[(i, j)] = p[(i, j)] + tau * (b + bt) + tau * tau * c;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::midpoint;
    use crate::environment::Tether;
    use crate::predictor::{Predictor, PredictorSettings};
    use nalgebra::{SMatrix, UnitQuaternion, Vector3};

    /// One EKF update written the straightforward way: dense 12 x 12 products throughout,
    /// `F = I + hA + (hA)^2 / 2` at the step's midpoint (the tether: the same on its
    /// tangent coordinates, [`tangent_step_jacobian`]), `P = F P F^T + Q`, the textbook
    /// gain `K = P H^T S^-1` and the Joseph form.
    /// The tether: the prediction conditioned on the constraint `C(x) dx = 0` (a noiseless
    /// measurement, `P - P C^T (C P C^T)^-1 C P`), and after the pose update the state
    /// projected and the covariance carried to the tangent space there (below).
    fn reference_update(ekf: &Ekf, est: &Estimate, pose: &ValidPose) -> Estimate {
        let d = &ekf.dynamics;
        let dt = pose.t - est.t;
        let (n, h) = d.steps(dt);
        assert_eq!(n, 1);
        let raw = d.rk4(&est.state, h);
        let a = d.rate_jacobian(&midpoint(&est.state, &raw)) * h;
        let x = d.flow(&est.state, dt);
        let f = match (d.constraint_jacobian(&est.state), d.constraint_jacobian(&x)) {
            (Some(c0), Some(c1)) => tangent_step_jacobian(&c0, &c1, &a),
            _ => Covariance::identity() + a + a * a * 0.5,
        };
        let mut p = f * est.covariance * f.transpose();
        ekf.add_process_noise(&mut p, dt);
        if let Some(c) = d.constraint_jacobian(&x) {
            let s = c * p * c.transpose();
            p -= p * c.transpose() * s.try_inverse().unwrap_or_else(SMatrix::zeros) * c * p;
        }
        let mut hm = SMatrix::<f64, 6, 12>::zeros();
        for i in 0..6 {
            hm[(i, i)] = 1.0;
        }
        let (vp, vr) = (
            ekf.settings.position_noise.powi(2),
            ekf.settings.orientation_noise.powi(2),
        );
        let rm = SMatrix::<f64, 6, 6>::from_diagonal(&nalgebra::SVector::<f64, 6>::from([
            vp, vp, vp, vr, vr, vr,
        ]));
        let s = hm * p * hm.transpose() + rm;
        let k = p * hm.transpose() * s.try_inverse().unwrap_or_else(SMatrix::zeros);
        let mut r = nalgebra::SVector::<f64, 6>::zeros();
        r.fixed_rows_mut::<3>(0)
            .copy_from(&(pose.position - x.position));
        r.fixed_rows_mut::<3>(3).copy_from(&rotation_vector(
            &(pose.orientation * x.orientation.inverse()),
        ));
        let ikh = Covariance::identity() - k * hm;
        let mut out = Estimate {
            t: pose.t,
            state: x.retract(&(k * r)),
            covariance: ikh * p * ikh.transpose() + k * rm * k.transpose(),
        };
        // The tether: the state projected onto the constraint, the covariance carried to
        // its tangent space there by the oblique projection that keeps all error
        // coordinates but `dp_k`, `dv_k` (k: the axis of the largest tether component
        // before the update), `Pi = I - E (C E)^-1 C` with `E` selecting those two.
        if let Some(c_prior) = d.constraint_jacobian(&x) {
            let k = (0..3)
                .max_by(|&a, &b| c_prior[(0, a)].abs().total_cmp(&c_prior[(0, b)].abs()))
                .unwrap_or(2);
            out.state = d.project(&out.state);
            let c = d
                .constraint_jacobian(&out.state)
                .unwrap_or_else(SMatrix::zeros);
            let mut e = SMatrix::<f64, 12, 2>::zeros();
            e[(k, 0)] = 1.0;
            e[(6 + k, 1)] = 1.0;
            let ce_inv = (c * e).try_inverse().unwrap_or_else(SMatrix::zeros);
            let pi = Covariance::identity() - e * ce_inv * c;
            out.covariance = pi * out.covariance * pi.transpose();
        }
        out
    }

    /// The tether's step Jacobian written densely: with `K` selecting the ten kept error
    /// coordinates (all but `dp_k`, `dv_k`, `k` the axis of the largest tether component),
    /// `T(C) = K - E (C E)^-1 C K` the tangent basis, `T_mid = (T(c0) + T(c1)) / 2`,
    /// `hA_r = K^T (hA) T_mid` and `F = T(c1) (I + hA_r + (hA_r)^2 / 2) K^T`.
    fn tangent_step_jacobian(
        c0: &SMatrix<f64, 2, 12>,
        c1: &SMatrix<f64, 2, 12>,
        ha: &Covariance,
    ) -> Covariance {
        let k = (0..3)
            .max_by(|&a, &b| c0[(0, a)].abs().total_cmp(&c0[(0, b)].abs()))
            .unwrap_or(2);
        let mut e = SMatrix::<f64, 12, 2>::zeros();
        e[(k, 0)] = 1.0;
        e[(6 + k, 1)] = 1.0;
        let kept: Vec<usize> = (0..12).filter(|&i| i != k && i != 6 + k).collect();
        let mut sel = SMatrix::<f64, 12, 10>::zeros();
        for (j, &i) in kept.iter().enumerate() {
            sel[(i, j)] = 1.0;
        }
        let basis = |c: &SMatrix<f64, 2, 12>| {
            let ce_inv = (c * e).try_inverse().unwrap_or_else(SMatrix::zeros);
            sel - e * ce_inv * c * sel
        };
        let (t0, t1) = (basis(c0), basis(c1));
        let har = sel.transpose() * ha * (t0 + t1) * 0.5;
        let phi = SMatrix::<f64, 10, 10>::identity() + har + har * har * 0.5;
        t1 * phi * sel.transpose()
    }

    /// A filter past its batch window on a noisy throw or swing, and the next samples.
    fn running(env: Environment, start: RigidBodyState) -> (Ekf, Vec<PoseMeasurement>) {
        let body = BodyModel::default();
        let path = Predictor::new(&body, &env, &PredictorSettings::default())
            .and_then(|p| p.predict_uniform(0.0, &start, 130, 0.004))
            .unwrap_or_else(|e| panic!("{e}"));
        // Deterministic millimetre / half-degree scale perturbations.
        let meas: Vec<PoseMeasurement> = path
            .iter()
            .enumerate()
            .map(|(k, knot)| {
                let u = k as f64;
                let dp = Vector3::new((u * 1.3).sin(), (u * 2.1).cos(), (u * 0.7).sin()) * 1e-3;
                let dq = UnitQuaternion::from_scaled_axis(
                    Vector3::new((u * 0.9).cos(), (u * 1.7).sin(), (u * 2.9).cos()) * 8e-3,
                );
                let pose = knot.state.pose();
                PoseMeasurement::new(
                    knot.t,
                    pose.translation.vector + dp,
                    *(dq * pose.rotation).quaternion(),
                )
            })
            .collect();
        let mut ekf =
            Ekf::new(&body, &env, &EkfSettings::default()).unwrap_or_else(|e| panic!("{e}"));
        for m in meas.iter().take(100) {
            ekf.update(m).unwrap_or_else(|e| panic!("{e}"));
        }
        (ekf, meas)
    }

    fn assert_matches_reference(mut ekf: Ekf, meas: &[PoseMeasurement], split: bool) {
        for m in meas.iter().skip(100) {
            let before = *ekf.estimate().unwrap_or_else(|| panic!("not initialised"));
            assert_eq!(is_split(&before.covariance), split);
            let pose = m.validated(0.01).unwrap_or_else(|e| panic!("{e}"));
            let expected = reference_update(&ekf, &before, &pose);
            let outcome = ekf.update(m).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                matches!(outcome, UpdateOutcome::Accepted { .. }),
                "{outcome:?}"
            );
            // A clone forms the same covariance on its own first read.
            let copy = ekf.clone();
            let got = *ekf.estimate().unwrap_or_else(|| panic!("lost"));
            assert_eq!(copy.estimate(), Some(&got));
            let dx = got.state.difference(&expected.state).norm();
            let dp = (got.covariance - expected.covariance).abs().max();
            let scale = expected.covariance.abs().max();
            assert!(dx <= 1e-9, "state differs by {dx:e}");
            // The tether: the covariance lies on the constraint's tangent space.
            if let Some(c) = ekf.dynamics.constraint_jacobian(&got.state) {
                let off = (c * got.covariance).abs().max();
                assert!(off <= 1e-9 * scale, "C P = {off:e}");
            }
            assert!(
                dp <= 1e-9 * scale,
                "covariance differs by {dp:e} (scale {scale:e})"
            );
        }
    }

    #[test]
    fn fast_update_equals_the_dense_reference() {
        let throw = RigidBodyState {
            position: Vector3::new(0.05, -2.75, 1.1),
            orientation: UnitQuaternion::from_euler_angles(0.3, -0.8, 1.9),
            linear_velocity: Vector3::new(-0.1, 4.1, 3.6),
            angular_velocity: Vector3::new(0.9, -1.4, 2.0),
        };
        // Free flight: the covariance stays split, the 6 x 6 path runs.
        let (ekf, meas) = running(Environment::default(), throw);
        assert_matches_reference(ekf.clone(), &meas, true);
        // The same filter with a translation-rotation correlation: the full 12 x 12 path.
        let mut coupled = ekf;
        if let Some(est) = coupled.estimate.as_mut() {
            let c = 0.3 * (est.covariance[(0, 0)] * est.covariance[(3, 3)]).sqrt();
            est.covariance[(0, 3)] = c;
            est.covariance[(3, 0)] = c;
        }
        assert_matches_reference(coupled, &meas, false);
        // With drag: split, general translational block.
        let (ekf, meas) = running(
            Environment::FreeFlight(crate::FreeFlight::with_drag(0.2)),
            throw,
        );
        assert_matches_reference(ekf, &meas, true);
        // The tether: coupled, on the constraint's tangent space, plus the projection.
        let tether = Tether::default();
        // Hanging 20 deg off the vertical, tether along the body's -z axis.
        let orientation = UnitQuaternion::from_euler_angles(-(20.0f64).to_radians(), 0.0, 0.0);
        let n = orientation * -Vector3::z();
        let swing = RigidBodyState {
            position: tether.anchor + n * tether.length - orientation * tether.attachment,
            orientation,
            linear_velocity: Vector3::zeros(),
            angular_velocity: orientation * Vector3::new(0.2, 0.1, 2.5),
        };
        let (ekf, meas) = running(Environment::Tether(tether), swing);
        assert_matches_reference(ekf, &meas, false);
    }
}
