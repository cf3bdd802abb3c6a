//! Motion prediction: integrate an environment model from a state to requested knot times.

use serde::{Deserialize, Serialize};

use crate::body::BodyModel;
use crate::dynamics::Dynamics;
use crate::environment::Environment;
use crate::error::{EstimationError, Result};
use crate::state::RigidBodyState;

/// Longest horizon, in integration steps, a prediction may ask for.
const MAX_STEPS: f64 = 1e7;

/// Settings of the [`Predictor`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct PredictorSettings {
    /// Largest integration step (s). Each interval between knots is split into equal steps
    /// no longer than this. Default 0.03 s (the paper's knot spacing): RK4's position error
    /// is then below 2e-6 m over 2 s of free flight or swing (measured against 0.5 ms
    /// steps, see the crate README); smaller steps are more accurate (1e-7 m at 0.01 s). The conveyor caps it at 4 ms so that a landing is
    /// detected within one measurement period.
    pub max_step: f64,
}

impl Default for PredictorSettings {
    fn default() -> Self {
        Self { max_step: 0.03 }
    }
}

impl PredictorSettings {
    /// Checks `max_step > 0`.
    ///
    /// # Errors
    /// [`EstimationError::InvalidParameter`] when it is not.
    pub fn validate(&self) -> Result<()> {
        if self.max_step.is_finite() && self.max_step > 0.0 {
            Ok(())
        } else {
            Err(EstimationError::invalid("max_step", "must be positive"))
        }
    }
}

/// One sample of a predicted trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryKnot {
    /// Time (s), on the clock of the initial state.
    pub t: f64,
    /// Predicted state at `t`.
    pub state: RigidBodyState,
}

/// Predicts a body's future motion under an [`Environment`].
///
/// # Example
/// ```
/// use estimation::prelude::*;
/// use nalgebra::Vector3;
/// let predictor = Predictor::new(&BodyModel::default(), &Environment::default(),
///                                &PredictorSettings::default())?;
/// let start = RigidBodyState { linear_velocity: Vector3::new(0.0, 4.0, 3.0), ..Default::default() };
/// let knots = predictor.predict_uniform(0.0, &start, 60, 0.03)?;
/// assert_eq!(knots.len(), 61);
/// let t = 1.8;
/// approx::assert_relative_eq!(knots[60].state.position.z, 3.0 * t - 0.5 * 9.81 * t * t, epsilon = 1e-9);
/// # Ok::<(), estimation::EstimationError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Predictor {
    dynamics: Dynamics,
}

impl Predictor {
    /// A predictor for `body` in `environment`.
    ///
    /// # Errors
    /// [`EstimationError::InvalidParameter`] if the body, environment or settings are invalid
    /// (a tether attached away from the COM, or the conveyor, need the inertia).
    pub fn new(
        body: &BodyModel,
        environment: &Environment,
        settings: &PredictorSettings,
    ) -> Result<Self> {
        settings.validate()?;
        Ok(Self {
            dynamics: Dynamics::new(body, environment, settings.max_step)?,
        })
    }

    /// The environment model.
    #[must_use]
    pub fn environment(&self) -> &Environment {
        self.dynamics.environment()
    }

    /// States at the absolute `times` (s, finite, non-decreasing, none before `t0`), starting
    /// from `initial` at time `t0`. A tethered initial state is first projected onto the
    /// tether constraints.
    ///
    /// # Errors
    /// [`EstimationError::NonFiniteState`], [`EstimationError::TimeBeforeStart`],
    /// [`EstimationError::BadKnot`], or [`EstimationError::InvalidParameter`] for a horizon
    /// of more than 1e7 integration steps.
    pub fn predict(
        &self,
        t0: f64,
        initial: &RigidBodyState,
        times: &[f64],
    ) -> Result<Vec<TrajectoryKnot>> {
        let mut out = Vec::with_capacity(times.len());
        self.predict_into(t0, initial, times, &mut out)?;
        Ok(out)
    }

    /// As [`Predictor::predict`], writing into `out` (cleared first) to reuse its allocation.
    ///
    /// # Errors
    /// As [`Predictor::predict`].
    pub fn predict_into(
        &self,
        t0: f64,
        initial: &RigidBodyState,
        times: &[f64],
        out: &mut Vec<TrajectoryKnot>,
    ) -> Result<()> {
        out.clear();
        if !initial.is_finite() || !t0.is_finite() {
            return Err(EstimationError::NonFiniteState);
        }
        let mut previous = t0;
        for (index, &t) in times.iter().enumerate() {
            if !t.is_finite() || (index > 0 && t < previous) {
                return Err(EstimationError::BadKnot { index, t });
            }
            if t < t0 {
                return Err(EstimationError::TimeBeforeStart { t, start: t0 });
            }
            previous = t;
        }
        let steps = (previous - t0) / self.dynamics.max_step();
        if steps > MAX_STEPS {
            return Err(EstimationError::invalid(
                "times",
                format!("the horizon needs {steps:.0} steps, more than {MAX_STEPS:.0}"),
            ));
        }
        let mut state = self.dynamics.project(initial);
        let mut now = t0;
        for &t in times {
            state = self.dynamics.flow(&state, t - now);
            now = t;
            out.push(TrajectoryKnot { t, state });
        }
        Ok(())
    }

    /// `knots + 1` states at `t0 + k dt`, `k = 0..=knots` (the paper's IVP: 60 knots of 0.03 s).
    ///
    /// # Errors
    /// As [`Predictor::predict`]; also [`EstimationError::InvalidParameter`] for `dt <= 0`.
    pub fn predict_uniform(
        &self,
        t0: f64,
        initial: &RigidBodyState,
        knots: usize,
        dt: f64,
    ) -> Result<Vec<TrajectoryKnot>> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(EstimationError::invalid("dt", "must be positive"));
        }
        let times: Vec<f64> = (0..=knots).map(|k| t0 + k as f64 * dt).collect();
        self.predict(t0, initial, &times)
    }
}
