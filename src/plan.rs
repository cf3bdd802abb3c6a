//! The plan: what the catching planner hands to the controller.
//!
//! A [`Plan`] is, per arm, a time-stamped sequence of end-effector (pad)
//! samples — position, velocity, acceleration, the force the pad exerts on
//! the object, the Cartesian stiffness and the contact mode — plus the
//! object's planned motion. The planner produces it, the force controller
//! and the IK consume it, and `commands.json` is written from it. Times are
//! absolute (the same clock as the measurements), in seconds.

use estimation::{BodyModel, Environment, RigidBodyState};
use nalgebra::{Isometry3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

/// The contact mode of an arm at a sample (paper Sec. V-E).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ContactMode {
    /// Approach, no contact.
    #[default]
    Free,
    /// Soft contact: compression, low stiffness to absorb the impact.
    Soft,
    /// Stiff contact: restitution, hold and stop the object.
    Stiff,
}

/// One sample of an arm's plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanSample {
    /// Time (s).
    pub t: f64,
    /// Contact mode at this sample.
    pub mode: ContactMode,
    /// Pad-centre position, world frame (m).
    pub position: Vector3<f64>,
    /// Pad velocity, world frame (m/s).
    pub velocity: Vector3<f64>,
    /// Pad acceleration, world frame (m/s²).
    pub acceleration: Vector3<f64>,
    /// Force the pad exerts on the object, world frame (N).
    pub force: Vector3<f64>,
    /// Cartesian translational stiffness per world axis (N/m).
    pub stiffness: Vector3<f64>,
}

/// The plan of one arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmPlan {
    /// Contact point on the object, body frame, from the CoM (m).
    pub contact_point_body: Vector3<f64>,
    /// Contact normal into the object, body frame (unit).
    pub contact_normal_body: Vector3<f64>,
    /// Samples in increasing time.
    pub samples: Vec<PlanSample>,
}

impl ArmPlan {
    /// The sample at time `t` (mode of the left neighbour), held before the
    /// first and after the last. Between neighbours whose positions and
    /// velocities satisfy the trapezoidal rule `x_b = x_a + h (v_a + v_b)/2`
    /// (the planner's transcription) the motion is the one the rule integrates:
    /// constant acceleration `(v_b − v_a)/h`, velocity linear, position
    /// quadratic; otherwise (e.g. replayed samples without velocities)
    /// everything is interpolated linearly. `None` for an empty plan or a
    /// non-finite `t`.
    pub fn sample_at(&self, t: f64) -> Option<PlanSample> {
        let (a, b, w) = match bracket(&self.samples, t, |s| s.t)? {
            Bracket::Held(s) => return Some(PlanSample { t, ..*s }),
            Bracket::Between(a, b, w) => (a, b, w),
        };
        let span = b.t - a.t;
        let lerp = |x: &Vector3<f64>, y: &Vector3<f64>| x + (y - x) * w;
        let step = b.position - a.position;
        let trapezoid_error = (step - (a.velocity + b.velocity) * (span * 0.5)).norm();
        let trapezoidal = span > 0.0 && trapezoid_error <= 1e-6 + 1e-3 * step.norm();
        let (position, acceleration) = if trapezoidal {
            let tau = t - a.t;
            let acc = (b.velocity - a.velocity) / span;
            (a.position + a.velocity * tau + acc * (0.5 * tau * tau), acc)
        } else {
            (
                lerp(&a.position, &b.position),
                lerp(&a.acceleration, &b.acceleration),
            )
        };
        Some(PlanSample {
            t,
            mode: a.mode,
            position,
            velocity: lerp(&a.velocity, &b.velocity),
            acceleration,
            force: lerp(&a.force, &b.force),
            stiffness: lerp(&a.stiffness, &b.stiffness),
        })
    }
}

/// Where `t` falls in a time-ordered sequence.
enum Bracket<'a, S> {
    /// Before the first or after the last sample: that sample, held.
    Held(&'a S),
    /// Between two neighbours, with the fraction `w ∈ [0, 1)` of the way.
    Between(&'a S, &'a S, f64),
}

/// Brackets `t` in `samples` (increasing `time`); `None` for no samples or a
/// non-finite `t`.
fn bracket<S>(samples: &[S], t: f64, time: impl Fn(&S) -> f64) -> Option<Bracket<'_, S>> {
    let first = samples.first()?;
    let last = samples.last()?;
    if !t.is_finite() {
        return None;
    }
    if t <= time(first) {
        return Some(Bracket::Held(first));
    }
    if t >= time(last) {
        return Some(Bracket::Held(last));
    }
    let right = samples.partition_point(|s| time(s) <= t);
    let (a, b) = (samples.get(right - 1)?, samples.get(right)?);
    let span = time(b) - time(a);
    let w = if span > 0.0 {
        (t - time(a)) / span
    } else {
        0.0
    };
    Some(Bracket::Between(a, b, w))
}

/// One sample of the object's planned motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectSample {
    /// Time (s).
    pub t: f64,
    /// Planned state.
    pub state: RigidBodyState,
}

/// Solver figures of the solve that produced a plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct PlanStats {
    /// Solver iterations.
    pub iterations: usize,
    /// Wall-clock time of the solve (ms).
    pub solve_ms: f64,
    /// Objective at the solution.
    pub objective: f64,
    /// Max constraint violation at the solution.
    pub violation: f64,
    /// Whether the solver reported convergence.
    pub converged: bool,
    /// Whether the solve was warm-started from a previous plan.
    pub warm: bool,
}

/// A complete catching plan for two arms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Planned time of first contact (s).
    pub contact_time: f64,
    /// Per-arm plans (arm 0, arm 1).
    pub arms: Vec<ArmPlan>,
    /// The object's planned motion.
    pub object: Vec<ObjectSample>,
    /// Solver figures.
    pub stats: PlanStats,
}

impl Plan {
    /// The object's planned pose at `t`: positions interpolated linearly and
    /// attitudes spherically between the object samples, held outside them.
    /// `None` without object samples or for a non-finite `t`.
    pub fn object_pose_at(&self, t: f64) -> Option<Isometry3<f64>> {
        let pose = |s: &ObjectSample| {
            Isometry3::from_parts(Translation3::from(s.state.position), s.state.orientation)
        };
        Some(match bracket(&self.object, t, |s| s.t)? {
            Bracket::Held(s) => pose(s),
            Bracket::Between(a, b, w) => Isometry3::from_parts(
                Translation3::from(a.state.position.lerp(&b.state.position, w)),
                a.state.orientation.slerp(&b.state.orientation, w),
            ),
        })
    }
}

/// One arm's state when planning starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmStart {
    /// Pad-centre position, world frame (m).
    pub position: Vector3<f64>,
    /// Pad velocity, world frame (m/s).
    pub velocity: Vector3<f64>,
}

/// A contact chosen on the object's surface (body frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactChoice {
    /// Contact point from the CoM, body frame (m).
    pub point_body: Vector3<f64>,
    /// Unit normal into the object, body frame.
    pub normal_body: Vector3<f64>,
}

/// Everything the planner needs for one (re-)plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanningInput {
    /// Time of `object_state` (s).
    pub t0: f64,
    /// Estimated object state at `t0`.
    pub object_state: RigidBodyState,
    /// Object mass, inertia and size.
    pub body: BodyModel,
    /// Environment acting on the object before contact.
    pub environment: Environment,
    /// Contact per arm (arm 0, arm 1).
    pub contacts: Vec<ContactChoice>,
    /// Arm states at `t0` (arm 0, arm 1).
    pub arms: Vec<ArmStart>,
    /// Predicted time of contact (s): the knot nearest the workspace centre.
    pub contact_time_guess: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, x: f64, mode: ContactMode) -> PlanSample {
        PlanSample {
            t,
            mode,
            position: Vector3::new(x, 0.0, 0.0),
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            force: Vector3::new(2.0 * x, 0.0, 0.0),
            stiffness: Vector3::repeat(100.0),
        }
    }

    #[test]
    fn sample_at_interpolates_and_holds() {
        let plan = ArmPlan {
            contact_point_body: Vector3::zeros(),
            contact_normal_body: Vector3::x(),
            samples: vec![
                sample(0.0, 0.0, ContactMode::Free),
                sample(1.0, 1.0, ContactMode::Soft),
            ],
        };
        let mid = plan.sample_at(0.25).unwrap();
        assert!((mid.position.x - 0.25).abs() < 1e-15);
        assert!((mid.force.x - 0.5).abs() < 1e-15);
        assert_eq!(mid.mode, ContactMode::Free);
        assert_eq!(plan.sample_at(-1.0).unwrap().position.x, 0.0);
        assert_eq!(plan.sample_at(5.0).unwrap().position.x, 1.0);
        assert_eq!(plan.sample_at(5.0).unwrap().mode, ContactMode::Soft);
        assert!(plan.sample_at(f64::NAN).is_none());
    }

    #[test]
    fn trapezoidal_samples_interpolate_with_constant_acceleration() {
        // From rest to 2 m/s over 1 s: x = t², exactly what the trapezoidal
        // rule integrates (x_b = 1 = (0 + 2)/2).
        let mut a = sample(0.0, 0.0, ContactMode::Free);
        let mut b = sample(1.0, 1.0, ContactMode::Free);
        a.velocity = Vector3::zeros();
        b.velocity = Vector3::new(2.0, 0.0, 0.0);
        let plan = ArmPlan {
            contact_point_body: Vector3::zeros(),
            contact_normal_body: Vector3::x(),
            samples: vec![a, b],
        };
        let mid = plan.sample_at(0.5).unwrap();
        assert!((mid.position.x - 0.25).abs() < 1e-15, "{}", mid.position.x);
        assert!((mid.velocity.x - 1.0).abs() < 1e-15);
        assert!((mid.acceleration.x - 2.0).abs() < 1e-15);
    }

    #[test]
    fn empty_plan_has_no_sample() {
        let plan = ArmPlan {
            contact_point_body: Vector3::zeros(),
            contact_normal_body: Vector3::x(),
            samples: Vec::new(),
        };
        assert!(plan.sample_at(0.0).is_none());
    }

    #[test]
    fn modes_serialise_lowercase() {
        let json = serde_json::to_string(&ContactMode::Stiff).unwrap();
        assert_eq!(json, "\"stiff\"");
    }
}
