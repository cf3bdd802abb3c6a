//! Initialisation from the first `n` samples in two stages.
//!
//! 1. Linear fit: with `tau_i = t_i - t_1`, per axis `p_i - a0 tau_i^2 / 2 = p + v tau_i` and
//!    `log(q_i q_1^-1) = theta + omega tau_i`, with `a0` the model's acceleration at rest at
//!    the first pose (gravity in free flight).
//! 2. Model fit: Gauss-Newton on the state `x1` at `t_1` minimising
//!    `sum_i |p_i - p(t_i; x1)|^2 / sigma_p^2 + |log(q_i q(t_i; x1)^-1)|^2 / sigma_r^2`
//!    (+ the tether residuals over `constraint_noise^2`), where `x(t; x1)` is the
//!    environment model's flow; this is the maximum-likelihood start for a deterministic
//!    model and removes the linearisation errors a poor first guess causes in coupled
//!    models (the swing).
//!
//! The documented initial covariance is the Gauss-Newton one, `(J^T W J)^-1` at `t_1`,
//! propagated to `t_n` through the flow's Jacobian, times `init_covariance_scale`.

use nalgebra::{UnitQuaternion, Vector3};

use crate::dynamics::Dynamics;
use crate::error::{EstimationError, Result};
use crate::measurement::ValidPose;
use crate::state::{block, rotation_vector, Covariance, ErrorVector, RigidBodyState};

use super::settings::EkfSettings;

/// Slope/intercept fit with a shared design; returns (intercept, slope).
struct LineFit {
    s0: f64,
    s1: f64,
    s2: f64,
    det: f64,
}

impl LineFit {
    fn new(taus: &[f64]) -> Option<Self> {
        let s0 = taus.len() as f64;
        let s1: f64 = taus.iter().sum();
        let s2: f64 = taus.iter().map(|t| t * t).sum();
        let det = s0 * s2 - s1 * s1;
        (det > 0.0 && det.is_finite()).then_some(Self { s0, s1, s2, det })
    }

    fn solve(&self, taus: &[f64], ys: &[Vector3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
        let sy: Vector3<f64> = ys.iter().sum();
        let sty: Vector3<f64> = taus.iter().zip(ys).map(|(t, y)| y * *t).sum();
        (
            (sy * self.s2 - sty * self.s1) / self.det,
            (sty * self.s0 - sy * self.s1) / self.det,
        )
    }

    /// (var intercept, cov, var slope) per unit measurement variance.
    fn covariance(&self) -> (f64, f64, f64) {
        (self.s2 / self.det, -self.s1 / self.det, self.s0 / self.det)
    }
}

/// Linear fit of the first samples, referred to the time of the first one.
pub(crate) fn linear_fit(
    dynamics: &Dynamics,
    settings: &EkfSettings,
    samples: &[ValidPose],
) -> Result<(f64, RigidBodyState, Covariance)> {
    let last = samples.first().ok_or(EstimationError::NotInitialised {
        have: 0,
        need: settings.init_samples,
    })?;
    let taus: Vec<f64> = samples.iter().map(|s| s.t - last.t).collect();
    let fit = LineFit::new(&taus).ok_or_else(|| EstimationError::NumericalFailure {
        step: "initial fit (sample times coincide)".to_owned(),
    })?;
    let at_rest = RigidBodyState {
        position: last.position,
        orientation: last.orientation,
        ..RigidBodyState::default()
    };
    let a0 = dynamics.linear_acceleration(&at_rest);
    let ys: Vec<Vector3<f64>> = samples
        .iter()
        .zip(&taus)
        .map(|(s, t)| s.position - a0 * (0.5 * t * t))
        .collect();
    let (position, linear_velocity) = fit.solve(&taus, &ys);
    let inv_last = last.orientation.inverse();
    let thetas: Vec<Vector3<f64>> = samples
        .iter()
        .map(|s| rotation_vector(&(s.orientation * inv_last)))
        .collect();
    let (theta0, angular_velocity) = fit.solve(&taus, &thetas);
    let state = RigidBodyState {
        position,
        orientation: UnitQuaternion::from_scaled_axis(theta0) * last.orientation,
        linear_velocity,
        angular_velocity,
    };
    let (c00, c01, c11) = fit.covariance();
    let scale = settings.init_covariance_scale;
    let sp2 = settings.position_noise.powi(2) * scale;
    let sr2 = settings.orientation_noise.powi(2) * scale;
    let mut p = Covariance::zeros();
    for i in 0..3 {
        let (pp, vv) = (block::POSITION + i, block::LINEAR_VELOCITY + i);
        p[(pp, pp)] = sp2 * c00;
        p[(pp, vv)] = sp2 * c01;
        p[(vv, pp)] = sp2 * c01;
        p[(vv, vv)] = sp2 * c11;
        let (rr, ww) = (block::ORIENTATION + i, block::ANGULAR_VELOCITY + i);
        p[(rr, rr)] = sr2 * c00;
        p[(rr, ww)] = sr2 * c01;
        p[(ww, rr)] = sr2 * c01;
        p[(ww, ww)] = sr2 * c11;
    }
    Ok((last.t, state, p))
}

type Matrix6x12 = nalgebra::SMatrix<f64, 6, 12>;

/// Measurement residual `(p_model - p_meas, log(q_model q_meas^-1))`, whitened.
fn whitened_residual(
    settings: &EkfSettings,
    x: &RigidBodyState,
    z: &ValidPose,
) -> nalgebra::SVector<f64, 6> {
    let mut r = nalgebra::SVector::<f64, 6>::zeros();
    r.fixed_rows_mut::<3>(0)
        .copy_from(&((x.position - z.position) / settings.position_noise));
    r.fixed_rows_mut::<3>(3).copy_from(
        &(rotation_vector(&(x.orientation * z.orientation.inverse())) / settings.orientation_noise),
    );
    r
}

/// Model states at every sample time, starting from `x1` at the first sample.
fn trajectory(
    dynamics: &Dynamics,
    x1: &RigidBodyState,
    samples: &[ValidPose],
    out: &mut Vec<RigidBodyState>,
) {
    out.clear();
    let mut x = *x1;
    let mut t = samples.first().map_or(0.0, |s| s.t);
    for s in samples {
        x = dynamics.flow(&x, s.t - t);
        t = s.t;
        out.push(x);
    }
}

/// Gauss-Newton model fit (stage 2). Returns the state at the first sample and its
/// covariance.
pub(crate) fn model_fit(
    dynamics: &Dynamics,
    settings: &EkfSettings,
    samples: &[ValidPose],
    guess: &RigidBodyState,
) -> Result<(RigidBodyState, Covariance)> {
    const ITERATIONS: usize = 12;
    const EPS: f64 = 1e-6;
    let mut x1 = *guess;
    let mut base = Vec::with_capacity(samples.len());
    let mut perturbed: Vec<Vec<RigidBodyState>> =
        (0..12).map(|_| Vec::with_capacity(samples.len())).collect();
    let mut info = Covariance::identity();
    let wc = 1.0 / settings.constraint_noise;
    for iteration in 0..=ITERATIONS {
        trajectory(dynamics, &x1, samples, &mut base);
        for (j, traj) in perturbed.iter_mut().enumerate() {
            let mut dx = ErrorVector::zeros();
            dx[j] = EPS;
            trajectory(dynamics, &x1.retract(&dx), samples, traj);
        }
        let mut jtj = Covariance::zeros();
        let mut jte = ErrorVector::zeros();
        for (i, z) in samples.iter().enumerate() {
            let Some(xb) = base.get(i) else { break };
            let e = whitened_residual(settings, xb, z);
            let mut jac = Matrix6x12::zeros();
            for (j, traj) in perturbed.iter().enumerate() {
                if let Some(xj) = traj.get(i) {
                    jac.set_column(j, &((whitened_residual(settings, xj, z) - e) / EPS));
                }
            }
            jtj += jac.transpose() * jac;
            jte += jac.transpose() * e;
        }
        if let Some(c0) = dynamics.constraint_residual(&x1) {
            let mut cj = nalgebra::SMatrix::<f64, 2, 12>::zeros();
            for j in 0..12 {
                let mut dx = ErrorVector::zeros();
                dx[j] = EPS;
                if let Some(c) = dynamics.constraint_residual(&x1.retract(&dx)) {
                    cj.set_column(j, &((c - c0) * (wc / EPS)));
                }
            }
            jtj += cj.transpose() * cj;
            jte += cj.transpose() * (c0 * wc);
        }
        // A negligible damping keeps directions the flow cannot see solvable.
        let damping = 1e-9 * jtj.trace().max(1.0) / 12.0;
        info = jtj + Covariance::identity() * damping;
        if iteration == ITERATIONS {
            break;
        }
        let Some(chol) = info.cholesky() else {
            return Err(EstimationError::NumericalFailure {
                step: "initial model fit".to_owned(),
            });
        };
        let step = -chol.solve(&jte);
        if !step.iter().all(|s| s.is_finite()) {
            return Err(EstimationError::NumericalFailure {
                step: "initial model fit".to_owned(),
            });
        }
        x1 = x1.retract(&step);
        if step.norm() < 1e-10 {
            break;
        }
    }
    let covariance = info
        .try_inverse()
        .ok_or_else(|| EstimationError::NumericalFailure {
            step: "initial covariance".to_owned(),
        })?
        * settings.init_covariance_scale;
    Ok((x1, covariance))
}

/// Index and squared whitened residual of the sample fitting `x1` worst.
pub(crate) fn worst_residual(
    dynamics: &Dynamics,
    settings: &EkfSettings,
    samples: &[ValidPose],
    x1: &RigidBodyState,
) -> Option<(usize, f64)> {
    let mut traj = Vec::with_capacity(samples.len());
    trajectory(dynamics, x1, samples, &mut traj);
    traj.iter()
        .zip(samples)
        .map(|(x, z)| whitened_residual(settings, x, z).norm_squared())
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))
}
