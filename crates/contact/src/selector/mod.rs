//! The CD-SQP multi-contact selector (Algorithms 1 and 2).

mod result;
mod settings;
mod step;

pub use result::{ContactQuery, ContactSelection, SearchStatus};
pub use settings::SelectorSettings;

use crate::convert::{point_is_finite, vector_is_finite};
use crate::cost::CostModel;
use crate::error::{ContactError, InputKind};
use crate::mesh::TriangleMesh;

use step::{Contacts, StepContext};

/// Selects K impact-aware contact points on one mesh; build once, query many times.
#[derive(Debug, Clone)]
pub struct ContactSelector {
    mesh: TriangleMesh,
    settings: SelectorSettings,
}

impl ContactSelector {
    /// A selector over `mesh`.
    ///
    /// # Errors
    /// [`ContactError::InvalidSetting`] when `settings` do not validate.
    pub fn new(mesh: TriangleMesh, settings: SelectorSettings) -> Result<Self, ContactError> {
        settings.validate()?;
        Ok(Self { mesh, settings })
    }

    /// The mesh.
    pub fn mesh(&self) -> &TriangleMesh {
        &self.mesh
    }

    /// The settings.
    pub fn settings(&self) -> &SelectorSettings {
        &self.settings
    }

    /// Runs Algorithm 1: project the initial points onto the surface, then sweep over the
    /// contacts, each sweep moving every contact by one single-contact QP step (Algorithm 2)
    /// projected back onto the surface, until every contact moves less than `τ` in a sweep
    /// or `max_iterations` sweeps are done. A step that would raise the total cost is halved
    /// (up to `max_step_halvings` times) and otherwise dropped, so the cost never rises.
    ///
    /// At least one sweep is always done (the paper's first test compares the projected
    /// point with the unprojected initial point). Convergence is read as "every contact
    /// moved less than τ", the evident intent of Algorithm 1's loop condition.
    ///
    /// # Errors
    /// [`ContactError::NoContacts`] for K = 0 and [`ContactError::NonFiniteInput`] for a NaN
    /// or infinite pose, velocity, centre of mass or initial point. Search outcomes are
    /// [`SearchStatus`] values.
    ///
    /// # Example
    /// ```
    /// use contact::{ContactQuery, ContactSelector, MeshResolution, SelectorSettings, Shape, TriangleMesh};
    /// use nalgebra::{Isometry3, Point3, Vector3};
    /// let cube = TriangleMesh::from_shape(Shape::cube(), MeshResolution::default()).unwrap();
    /// let selector = ContactSelector::new(cube, SelectorSettings::default()).unwrap();
    /// let query = ContactQuery::new(
    ///     Isometry3::identity(),
    ///     Vector3::new(1.0, 0.0, 0.0),
    ///     vec![Point3::new(0.2, 1.0, 0.1), Point3::new(0.3, -1.0, -0.2)],
    /// );
    /// let result = selector.select(&query).unwrap();
    /// assert!(result.status.is_converged());
    /// assert!(result.normals[0].dot(&result.normals[1]) < -0.95);
    /// ```
    pub fn select(&self, query: &ContactQuery) -> Result<ContactSelection, ContactError> {
        validate_query(query)?;
        let pose = &query.pose;
        let inverse = pose.rotation.inverse();
        let context = StepContext {
            mesh: &self.mesh,
            settings: &self.settings,
            model: CostModel {
                weights: self.settings.weights,
                center_of_mass: query.center_of_mass,
                linear_velocity: inverse * query.linear_velocity,
                angular_velocity: query.angular_velocity.map(|w| inverse * w),
            },
        };
        let initial = query
            .initial_points
            .iter()
            .map(|p| self.mesh.project_finite(&pose.inverse_transform_point(p)))
            .collect();
        let mut contacts = Contacts::new(initial);
        let mut cost = context.model.cost(&contacts.points, &contacts.normals);
        let mut cost_history = vec![cost];
        let mut iterates = Vec::new();
        let mut iterate_normals = Vec::new();
        let mut record = |contacts: &Contacts| {
            if self.settings.record_iterates {
                iterates.push(contacts.points.iter().map(|p| pose * p).collect());
                iterate_normals.push(contacts.normals.iter().map(|n| pose.rotation * n).collect());
            }
        };
        record(&contacts);
        let mut status = SearchStatus::IterationLimit;
        let mut iterations = 0;
        'sweeps: while iterations < self.settings.max_iterations {
            iterations += 1;
            let mut largest_move: f64 = 0.0;
            for k in 0..contacts.points.len() {
                match context.update(k, &mut contacts, cost) {
                    Ok((moved, new_cost)) => {
                        largest_move = largest_move.max(moved);
                        cost = new_cost;
                    }
                    Err(e) => {
                        status = SearchStatus::QpFailed {
                            reason: e.to_string(),
                        };
                        cost_history.push(cost);
                        record(&contacts);
                        break 'sweeps;
                    }
                }
            }
            cost_history.push(cost);
            record(&contacts);
            tracing::trace!(iterations, cost, largest_move, "CD-SQP sweep");
            if largest_move < self.settings.tolerance {
                status = SearchStatus::Converged;
                break;
            }
        }
        tracing::debug!(iterations, cost, ?status, "contact search finished");
        Ok(ContactSelection {
            points: contacts.points.iter().map(|p| pose * p).collect(),
            normals: contacts.normals.iter().map(|n| pose.rotation * n).collect(),
            face_normals: contacts
                .surface
                .iter()
                .map(|s| pose.rotation * s.face_normal)
                .collect(),
            triangles: contacts.surface.iter().map(|s| s.triangle).collect(),
            cost,
            cost_history,
            iterates,
            iterate_normals,
            iterations,
            status,
        })
    }
}

fn validate_query(query: &ContactQuery) -> Result<(), ContactError> {
    let fail = |what| Err(ContactError::NonFiniteInput { what });
    if query.initial_points.is_empty() {
        return Err(ContactError::NoContacts);
    }
    let pose_ok = vector_is_finite(&query.pose.translation.vector)
        && query.pose.rotation.coords.iter().all(|c| c.is_finite());
    if !pose_ok {
        return fail(InputKind::Pose);
    }
    if !vector_is_finite(&query.linear_velocity) {
        return fail(InputKind::LinearVelocity);
    }
    if let Some(w) = &query.angular_velocity {
        if !vector_is_finite(w) {
            return fail(InputKind::AngularVelocity);
        }
    }
    if !point_is_finite(&query.center_of_mass) {
        return fail(InputKind::CenterOfMass);
    }
    if let Some(k) = query
        .initial_points
        .iter()
        .position(|p| !point_is_finite(p))
    {
        return fail(InputKind::InitialPoint(k));
    }
    Ok(())
}
