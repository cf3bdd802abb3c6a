//! Perception: estimation → prediction → knot selection → contact selection.
//!
//! Pose measurements (250 Hz, noisy) feed an [`Ekf`] whose process model is the
//! scenario's environment (tether-aware for the swing). Once the measurements span
//! [`PerceptionSettings::min_data_s`] (0.1 s), [`Perception::perceive`] predicts the
//! motion [`PerceptionSettings::horizon_s`] ahead with the [`Predictor`] (same
//! environment model), picks the knot whose CoM is nearest the catch target
//! ([`RobotLayout::catch_target`]: in front of the midpoint between the two arms'
//! workspace spheres, paper VII-A, where the arms are mid-reach), and runs the CD-SQP contact search (paper Sec. IV, K = 2)
//! on the box mesh at that knot's pose and velocity. The result is a
//! [`PlanningInput`] for the planner, with each module timed.

use std::time::Instant;

use contact::{
    ContactQuery, ContactSelector, MeshResolution, SearchStatus, SelectorSettings, Shape,
    TriangleMesh,
};
use estimation::{
    BodyModel, Ekf, EkfSettings, Environment, Estimate, PoseMeasurement, Predictor,
    PredictorSettings, RigidBodyState, TrajectoryKnot, UpdateOutcome,
};
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::error::{PipelineError, Result};
use super::layout::RobotLayout;
use crate::plan::{ArmStart, ContactChoice, PlanningInput};

/// Settings of [`Perception`]; in JSON, missing fields keep their defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct PerceptionSettings {
    /// Span of measurements needed before the first plan (s). Default 0.1 (the
    /// issue's "after 0.1 s of data").
    pub min_data_s: f64,
    /// Prediction horizon after the estimate (s). Default 1.2.
    pub horizon_s: f64,
    /// Spacing of the predicted knots (s). Default 0.01.
    pub knot_dt_s: f64,
    /// Earliest contact after the estimate (s): knots closer in time are not
    /// candidates, so that the arms have time to move. Default 0.15.
    pub min_lead_s: f64,
    /// Filter settings. Default [`EkfSettings::default`] (1 mm / 0.5° noise).
    pub ekf: EkfSettings,
    /// Predictor settings. Default 5 ms RK4 steps.
    pub predictor: PredictorSettings,
    /// CD-SQP settings. Default the paper's weights (2, 2, 1), τ = 10 mm, steps of
    /// ±5 cm, iterates not recorded.
    pub selector: SelectorSettings,
    /// Re-run knot selection and the contact search (warm from the previous contacts)
    /// on every re-plan. Default false: the contact time and contacts stay those of the
    /// first plan, so that warm re-plans solve the same problem from a new estimate
    /// (the planner anchors its contact phase at the contact time).
    pub refresh_on_replan: bool,
}

impl Default for PerceptionSettings {
    fn default() -> Self {
        let mut predictor = PredictorSettings::default();
        predictor.max_step = 0.005;
        let mut selector = SelectorSettings::default();
        selector.record_iterates = false;
        Self {
            min_data_s: 0.1,
            horizon_s: 1.2,
            knot_dt_s: 0.01,
            min_lead_s: 0.15,
            ekf: EkfSettings::default(),
            predictor,
            selector,
            refresh_on_replan: false,
        }
    }
}

impl PerceptionSettings {
    /// Checks the ranges (the nested settings are validated by their crates).
    ///
    /// # Errors
    /// [`PipelineError::InvalidSetting`] naming the bad field.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("min_data_s", self.min_data_s),
            ("horizon_s", self.horizon_s),
            ("knot_dt_s", self.knot_dt_s),
        ];
        for (name, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(PipelineError::setting(name, format!("{x} is not positive")));
            }
        }
        if !(self.min_lead_s.is_finite()
            && self.min_lead_s >= 0.0
            && self.min_lead_s < self.horizon_s)
        {
            return Err(PipelineError::setting(
                "min_lead_s",
                "must be in [0, horizon_s)",
            ));
        }
        if self.horizon_s / self.knot_dt_s > 1e5 {
            return Err(PipelineError::setting("knot_dt_s", "more than 1e5 knots"));
        }
        Ok(())
    }
}

/// Wall-clock time of the perception modules (ms).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PerceptionTimings {
    /// The last EKF update (the one that made the estimate used).
    pub estimation_ms: f64,
    /// Prediction over the horizon plus knot selection.
    pub prediction_ms: f64,
    /// CD-SQP contact search (0 when the contacts were reused).
    pub contact_selection_ms: f64,
}

/// What perception hands to the planner, plus what it saw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Perceived {
    /// The planner's input.
    pub input: PlanningInput,
    /// The selected knot (predicted state at the guessed contact time).
    pub knot: TrajectoryKnot,
    /// The predicted trajectory (knots from the estimate on).
    pub trajectory: Vec<TrajectoryKnot>,
    /// Contact points (world, m) at the selected knot, arm 0 then arm 1.
    pub contact_points_world: Vec<Vector3<f64>>,
    /// How the contact search ended (`None` when contacts were reused).
    pub search_status: Option<SearchStatus>,
    /// Module timings.
    pub timings: PerceptionTimings,
}

/// What prediction, knot and contact selection found for one input.
struct Found {
    knot: TrajectoryKnot,
    trajectory: Vec<TrajectoryKnot>,
    contacts: Vec<ContactChoice>,
    search_status: Option<SearchStatus>,
}

/// Two arms with finite states.
fn check_arms(arms: &[ArmStart]) -> Result<()> {
    if arms.len() != 2 {
        return Err(PipelineError::input(
            "arms",
            format!("need 2, got {}", arms.len()),
        ));
    }
    let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
    if !arms
        .iter()
        .all(|a| finite(&a.position) && finite(&a.velocity))
    {
        return Err(PipelineError::input("arms", "non-finite arm state"));
    }
    Ok(())
}

/// The index of the knot whose position is nearest `centre`, among those at or after
/// `earliest` (s). `None` when no knot qualifies or a position is not finite.
#[must_use]
pub fn nearest_knot(
    knots: &[TrajectoryKnot],
    centre: &Vector3<f64>,
    earliest: f64,
) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, knot) in knots.iter().enumerate() {
        if knot.t < earliest {
            continue;
        }
        let d = (knot.state.position - centre).norm_squared();
        if !d.is_finite() {
            return None;
        }
        if best.is_none_or(|(_, b)| d < b) {
            best = Some((i, d));
        }
    }
    best.map(|(i, _)| i)
}

/// The initial points of the contact search: the centres of the two opposite box faces
/// that face the arms. Arm 0 takes the face whose outward normal is most aligned with
/// `axis` (from arm 1 to arm 0), arm 1 the opposite face. Returned in the body frame.
#[must_use]
pub fn facing_face_centres(
    orientation: &nalgebra::UnitQuaternion<f64>,
    half_extents: &Vector3<f64>,
    axis: &Vector3<f64>,
) -> [Vector3<f64>; 2] {
    let axis_body = orientation.inverse() * axis;
    let i = axis_body.iamax();
    let sign = if axis_body[i] >= 0.0 { 1.0 } else { -1.0 };
    let mut face = Vector3::zeros();
    face[i] = sign * half_extents[i];
    [face, -face]
}

/// Estimation, prediction and contact selection for one object.
#[derive(Debug, Clone)]
pub struct Perception {
    settings: PerceptionSettings,
    body: BodyModel,
    environment: Environment,
    layout: RobotLayout,
    ekf: Ekf,
    predictor: Predictor,
    selector: ContactSelector,
    first_t: Option<f64>,
    last_update_ms: f64,
    contacts: Option<Vec<ContactChoice>>,
    contact_time: Option<f64>,
    times: Vec<f64>,
}

impl Perception {
    /// Perception for `body` moving in `environment`, caught by the robots of `layout`.
    ///
    /// # Errors
    /// Invalid settings, body, environment or layout.
    pub fn new(
        body: &BodyModel,
        environment: &Environment,
        layout: &RobotLayout,
        settings: PerceptionSettings,
    ) -> Result<Self> {
        settings.validate()?;
        layout.validate()?;
        let ekf = Ekf::new(body, environment, &settings.ekf)?;
        let predictor = Predictor::new(body, environment, &settings.predictor)?;
        let mesh = TriangleMesh::from_shape(
            Shape::Box {
                size: body.dimensions,
            },
            MeshResolution::default(),
        )?;
        let selector = ContactSelector::new(mesh, settings.selector)?;
        Ok(Self {
            settings,
            body: body.clone(),
            environment: *environment,
            layout: layout.clone(),
            ekf,
            predictor,
            selector,
            first_t: None,
            last_update_ms: 0.0,
            contacts: None,
            contact_time: None,
            times: Vec::new(),
        })
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &PerceptionSettings {
        &self.settings
    }

    /// The current estimate, once the filter is initialised.
    #[must_use]
    pub fn estimate(&self) -> Option<&Estimate> {
        self.ekf.estimate()
    }

    /// Span of the measurements fed so far (s).
    #[must_use]
    pub fn data_span_s(&self) -> f64 {
        match (self.first_t, self.ekf.estimate()) {
            (Some(first), Some(est)) => est.t - first,
            _ => 0.0,
        }
    }

    /// True once the filter has an estimate and the data span the required time.
    #[must_use]
    pub fn is_ready(&self) -> bool {
        self.ekf.estimate().is_some() && self.data_span_s() >= self.settings.min_data_s - 1e-9
    }

    /// Feeds one measurement to the filter (timed).
    ///
    /// # Errors
    /// The filter's typed errors (non-finite, non-unit quaternion, time not increasing).
    pub fn observe(&mut self, measurement: &PoseMeasurement) -> Result<UpdateOutcome> {
        let start = Instant::now();
        let outcome = self.ekf.update(measurement)?;
        self.last_update_ms = start.elapsed().as_secs_f64() * 1e3;
        self.first_t.get_or_insert(measurement.t);
        Ok(outcome)
    }

    /// Wall-clock time of the last [`Perception::observe`] (ms).
    #[must_use]
    pub fn last_update_ms(&self) -> f64 {
        self.last_update_ms
    }

    /// The contacts chosen so far (body frame), if any.
    #[must_use]
    pub fn contacts(&self) -> Option<&[ContactChoice]> {
        self.contacts.as_deref()
    }

    /// Predicts from the current estimate, selects the knot nearest the catch
    /// target and the contacts there, and assembles the planner's input for arms now at
    /// `arms` (arm 0, arm 1).
    ///
    /// # Errors
    /// [`PipelineError::NotReady`] before [`PerceptionSettings::min_data_s`] of data,
    /// [`PipelineError::InvalidInput`] for other than two arms or non-finite arm
    /// states, prediction and contact-search errors.
    pub fn perceive(&mut self, arms: &[ArmStart]) -> Result<Perceived> {
        check_arms(arms)?;
        let estimate = match self.ekf.estimate() {
            Some(e) if self.is_ready() => *e,
            _ => {
                return Err(PipelineError::NotReady {
                    have_s: self.data_span_s(),
                    need_s: self.settings.min_data_s,
                })
            }
        };
        let start = Instant::now();
        let reuse = match (&self.contacts, self.contact_time) {
            (Some(c), Some(t)) if !self.settings.refresh_on_replan => Some((c.clone(), t)),
            _ => None,
        };
        let (knot, trajectory) = match &reuse {
            Some((_, t_c)) => {
                let t = t_c.max(estimate.t);
                let knots = self.predictor.predict(estimate.t, &estimate.state, &[t])?;
                let knot = *knots
                    .first()
                    .ok_or_else(|| PipelineError::input("trajectory", "no predicted knot"))?;
                (knot, knots)
            }
            None => {
                let mut times = std::mem::take(&mut self.times);
                let found = self.catch_knot(estimate.t, &estimate.state, &mut times);
                self.times = times;
                found?
            }
        };
        let prediction_ms = start.elapsed().as_secs_f64() * 1e3;

        let start = Instant::now();
        let mut search_status = None;
        let contacts = match reuse {
            Some((c, _)) => c,
            None => {
                let (c, status) = self.select_contacts(&knot, self.contacts.as_deref())?;
                search_status = Some(status);
                c
            }
        };
        let contact_selection_ms = if search_status.is_some() {
            start.elapsed().as_secs_f64() * 1e3
        } else {
            0.0
        };
        self.contact_time = Some(knot.t);
        self.contacts = Some(contacts.clone());
        let timings = PerceptionTimings {
            estimation_ms: self.last_update_ms,
            prediction_ms,
            contact_selection_ms,
        };
        let found = Found {
            knot,
            trajectory,
            contacts,
            search_status,
        };
        Ok(self.assemble(estimate.t, &estimate.state, arms, found, timings))
    }

    /// The planner's input for an object known to be at `state` at time `t` (s), for
    /// arms at `arms`: prediction, knot selection and contact selection as in
    /// [`Self::perceive`], but from the given state instead of the filter's estimate,
    /// and without changing what `perceive` keeps between re-plans. Used before any
    /// data arrives, e.g. to solve a nominal throw whose plan becomes the stored initial
    /// guess of the first real plan (the paper's stored guesses).
    ///
    /// # Errors
    /// As [`Self::perceive`], except that no data is needed.
    pub fn perceive_state(
        &self,
        t: f64,
        state: &RigidBodyState,
        arms: &[ArmStart],
    ) -> Result<Perceived> {
        check_arms(arms)?;
        let start = Instant::now();
        let (knot, trajectory) = self.catch_knot(t, state, &mut Vec::new())?;
        let prediction_ms = start.elapsed().as_secs_f64() * 1e3;
        let start = Instant::now();
        let (contacts, status) = self.select_contacts(&knot, None)?;
        let timings = PerceptionTimings {
            estimation_ms: 0.0,
            prediction_ms,
            contact_selection_ms: start.elapsed().as_secs_f64() * 1e3,
        };
        let found = Found {
            knot,
            trajectory,
            contacts,
            search_status: Some(status),
        };
        Ok(self.assemble(t, state, arms, found, timings))
    }

    /// The object's predicted state at time `t` (s) from `state` at `t0`, with the
    /// environment model: where a nominal throw is when the first plan is due.
    ///
    /// # Errors
    /// Prediction errors; `t` before `t0`.
    pub fn predict_state(&self, t0: f64, state: &RigidBodyState, t: f64) -> Result<RigidBodyState> {
        if t.is_nan() || t0.is_nan() || t < t0 {
            return Err(PipelineError::input("t", "must not precede t0"));
        }
        let knots = self.predictor.predict(t0, state, &[t])?;
        knots
            .first()
            .map(|k| k.state)
            .ok_or_else(|| PipelineError::input("trajectory", "no predicted knot"))
    }

    /// Predicts from `state` at `t` over the horizon (knots into `times`) and picks
    /// the knot nearest the catch target.
    fn catch_knot(
        &self,
        t: f64,
        state: &RigidBodyState,
        times: &mut Vec<f64>,
    ) -> Result<(TrajectoryKnot, Vec<TrajectoryKnot>)> {
        let steps = (self.settings.horizon_s / self.settings.knot_dt_s).ceil() as usize;
        times.clear();
        times.extend((0..=steps).map(|k| t + k as f64 * self.settings.knot_dt_s));
        let trajectory = self.predictor.predict(t, state, times)?;
        let centre = self.layout.catch_target();
        let index = nearest_knot(&trajectory, &centre, t + self.settings.min_lead_s)
            .ok_or_else(|| PipelineError::input("trajectory", "no finite predicted knot"))?;
        let knot = *trajectory
            .get(index)
            .ok_or_else(|| PipelineError::input("trajectory", "knot out of range"))?;
        Ok((knot, trajectory))
    }

    /// The planner's input and the perception record for the object at `state` at `t`.
    fn assemble(
        &self,
        t: f64,
        state: &RigidBodyState,
        arms: &[ArmStart],
        found: Found,
        timings: PerceptionTimings,
    ) -> Perceived {
        let pose = found.knot.state.pose();
        let contact_points_world = found
            .contacts
            .iter()
            .map(|c| pose.transform_point(&Point3::from(c.point_body)).coords)
            .collect();
        Perceived {
            input: PlanningInput {
                t0: t,
                object_state: *state,
                body: self.body.clone(),
                environment: self.environment,
                contacts: found.contacts,
                arms: arms.to_vec(),
                contact_time_guess: found.knot.t,
            },
            knot: found.knot,
            trajectory: found.trajectory,
            contact_points_world,
            search_status: found.search_status,
            timings,
        }
    }

    /// CD-SQP at the knot's pose and velocity; initial points on the faces facing the
    /// arms (or the previous contacts).
    fn select_contacts(
        &self,
        knot: &TrajectoryKnot,
        previous: Option<&[ContactChoice]>,
    ) -> Result<(Vec<ContactChoice>, SearchStatus)> {
        let pose = knot.state.pose();
        let initial_body: Vec<Vector3<f64>> = match previous {
            Some(p) => p.iter().map(|c| c.point_body).collect(),
            None => facing_face_centres(
                &knot.state.orientation,
                &(self.body.dimensions * 0.5),
                &self.layout.squeeze_axis(),
            )
            .to_vec(),
        };
        let initial = initial_body
            .iter()
            .map(|p| pose.transform_point(&Point3::from(*p)))
            .collect();
        let query = ContactQuery::new(pose, knot.state.linear_velocity, initial);
        let selection = self.selector.select(&query)?;
        let inverse = pose.inverse();
        let contacts = selection
            .points
            .iter()
            .zip(&selection.normals)
            .map(|(p, n)| ContactChoice {
                point_body: inverse.transform_point(p).coords,
                // The selector's normals point out of the surface; the plan's into it.
                normal_body: -(inverse.rotation * n),
            })
            .collect();
        Ok((contacts, selection.status))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimation::RigidBodyState;
    use nalgebra::UnitQuaternion;

    fn knot(t: f64, p: Vector3<f64>) -> TrajectoryKnot {
        TrajectoryKnot {
            t,
            state: RigidBodyState {
                position: p,
                ..RigidBodyState::default()
            },
        }
    }

    #[test]
    fn nearest_knot_picks_the_closest_admissible_one() {
        let knots: Vec<_> = (0..10)
            .map(|i| knot(i as f64 * 0.1, Vector3::new(0.0, 1.0 - 0.2 * i as f64, 0.5)))
            .collect();
        let centre = Vector3::new(0.0, 0.0, 0.36);
        assert_eq!(nearest_knot(&knots, &centre, 0.0), Some(5));
        // Knots before `earliest` are skipped even if nearer.
        assert_eq!(nearest_knot(&knots, &centre, 0.75), Some(8));
        assert_eq!(nearest_knot(&knots, &centre, 5.0), None);
        let mut bad = knots.clone();
        bad[3].state.position.x = f64::NAN;
        assert_eq!(nearest_knot(&bad, &centre, 0.0), None);
    }

    #[test]
    fn facing_faces_follow_the_rotation() {
        let half = Vector3::new(0.275, 0.2, 0.21);
        let identity = UnitQuaternion::identity();
        let [a, b] = facing_face_centres(&identity, &half, &Vector3::x());
        assert_eq!(a, Vector3::new(0.275, 0.0, 0.0));
        assert_eq!(b, -a);
        // Yawed by 90°: the body -y face now looks along world +x.
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
        let [a, _] = facing_face_centres(&yaw, &half, &Vector3::x());
        assert!((a - Vector3::new(0.0, -0.2, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn not_ready_before_the_data_span() {
        let mut perception = Perception::new(
            &BodyModel::default(),
            &Environment::default(),
            &RobotLayout::default(),
            PerceptionSettings::default(),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let arms = [ArmStart {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
        }; 2];
        assert!(matches!(
            perception.perceive(&arms),
            Err(PipelineError::NotReady { .. })
        ));
        assert!(matches!(
            perception.perceive(&arms[..1]),
            Err(PipelineError::InvalidInput { .. })
        ));
    }

    #[test]
    fn rejects_bad_settings() {
        let s = PerceptionSettings {
            horizon_s: 0.0,
            ..PerceptionSettings::default()
        };
        assert!(s.validate().is_err());
        let s = PerceptionSettings {
            min_lead_s: 5.0,
            ..PerceptionSettings::default()
        };
        assert!(s.validate().is_err());
    }
}
