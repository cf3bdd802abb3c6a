//! The query handed to the selector and the result it returns.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// What the selector needs to know about the object (all world frame unless noted).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ContactQuery {
    /// Pose of the mesh frame in the world (e.g. the predicted pose at the catch).
    pub pose: Isometry3<f64>,
    /// Linear velocity of the centre of mass `v_o` (m/s). A zero velocity is accepted: the
    /// impulse term of eq. 12 then vanishes and the search only trades the CoM distance
    /// against the coordination term.
    pub linear_velocity: Vector3<f64>,
    /// Angular velocity `ω` (rad/s). `None` (the default, the paper's form) evaluates the
    /// impulse term with `v_o` for every contact; `Some(ω)` uses the rigid-body velocity of
    /// the contact point, `v_o + ω × (p − p_o)`.
    pub angular_velocity: Option<Vector3<f64>>,
    /// Centre of mass `p_o` in the mesh frame (m). Default: the mesh origin.
    pub center_of_mass: Point3<f64>,
    /// Initial points `x^{e,k}` (e.g. end-effector positions), one per contact; their
    /// number sets K.
    pub initial_points: Vec<Point3<f64>>,
}

impl ContactQuery {
    /// A query with the CoM at the mesh origin and no angular velocity.
    pub fn new(
        pose: Isometry3<f64>,
        linear_velocity: Vector3<f64>,
        initial_points: Vec<Point3<f64>>,
    ) -> Self {
        Self {
            pose,
            linear_velocity,
            angular_velocity: None,
            center_of_mass: Point3::origin(),
            initial_points,
        }
    }

    /// This query with contact velocities `v_o + ω × r`.
    #[must_use]
    pub fn with_angular_velocity(mut self, angular_velocity: Vector3<f64>) -> Self {
        self.angular_velocity = Some(angular_velocity);
        self
    }

    /// This query with the centre of mass at `center_of_mass` (mesh frame).
    #[must_use]
    pub fn with_center_of_mass(mut self, center_of_mass: Point3<f64>) -> Self {
        self.center_of_mass = center_of_mass;
        self
    }
}

/// How the search ended.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum SearchStatus {
    /// Every contact moved less than `τ` in the last sweep.
    Converged,
    /// `max_iterations` sweeps were done without convergence; the result is the last iterate.
    IterationLimit,
    /// A single-contact QP failed; the result is the last accepted iterate.
    QpFailed {
        /// The QP solver's report.
        reason: String,
    },
}

impl SearchStatus {
    /// Whether the search converged.
    pub fn is_converged(&self) -> bool {
        matches!(self, SearchStatus::Converged)
    }
}

/// The selected contacts (world frame).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactSelection {
    /// Contact points on the surface (m), one per initial point, in order.
    pub points: Vec<Point3<f64>>,
    /// Smoothed unit outward normals at the points.
    pub normals: Vec<Vector3<f64>>,
    /// Unit outward normals of the triangles under the points.
    pub face_normals: Vec<Vector3<f64>>,
    /// Indices of the triangles under the points.
    pub triangles: Vec<usize>,
    /// Final cost of eq. 12.
    pub cost: f64,
    /// Cost after the initial projection (entry 0) and after each sweep.
    pub cost_history: Vec<f64>,
    /// Points after the initial projection (entry 0) and after each sweep; empty when
    /// [`SelectorSettings::record_iterates`](crate::SelectorSettings) is off.
    pub iterates: Vec<Vec<Point3<f64>>>,
    /// Smoothed normals matching `iterates`.
    pub iterate_normals: Vec<Vec<Vector3<f64>>>,
    /// Number of sweeps performed.
    pub iterations: usize,
    /// How the search ended.
    pub status: SearchStatus,
}
