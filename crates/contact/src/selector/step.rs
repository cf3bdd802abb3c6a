//! One single-contact update (Algorithm 2 followed by the projection of Algorithm 1).

use crate::cost::{adjacent, CostModel};
use crate::error::ContactError;
use crate::mesh::{SurfacePoint, TriangleMesh};
use crate::qp::BoxQp;
use crate::SelectorSettings;
use nalgebra::{Matrix3, Matrix3x2, Point3, SMatrix, Vector2, Vector3};

/// A relative cost rise smaller than this still counts as "not increasing" (round-off).
const COST_SLACK: f64 = 1e-12;

/// The contacts being optimised, in the mesh frame.
pub(crate) struct Contacts {
    pub(crate) surface: Vec<SurfacePoint>,
    pub(crate) points: Vec<Point3<f64>>,
    pub(crate) normals: Vec<Vector3<f64>>,
}

impl Contacts {
    pub(crate) fn new(surface: Vec<SurfacePoint>) -> Self {
        let points = surface.iter().map(|s| s.point).collect();
        let normals = surface.iter().map(|s| s.normal).collect();
        Self {
            surface,
            points,
            normals,
        }
    }

    fn set(&mut self, k: usize, s: SurfacePoint) {
        if let (Some(slot), Some(p), Some(n)) = (
            self.surface.get_mut(k),
            self.points.get_mut(k),
            self.normals.get_mut(k),
        ) {
            *slot = s;
            *p = s.point;
            *n = s.normal;
        }
    }
}

/// The QP of Algorithm 2 for one contact, with the data it came from.
pub(crate) struct SingleContactQp {
    /// `Q = JᵀJ`, `g = Jᵀe_k` and the step bounds.
    pub(crate) qp: BoxQp,
    /// The tangent basis `[t_x t_y]` the step is expressed in.
    pub(crate) basis: Matrix3x2<f64>,
    /// The Jacobian `J = ∂e_k/∂Δp` of eq. 14.
    pub(crate) jacobian: SMatrix<f64, 5, 2>,
}

/// The problem data one search shares between its contact updates.
pub(crate) struct StepContext<'a> {
    pub(crate) mesh: &'a TriangleMesh,
    pub(crate) settings: &'a SelectorSettings,
    pub(crate) model: CostModel,
}

impl StepContext<'_> {
    /// The tangent-plane QP of eqs. 13-16 for contact `k`.
    pub(crate) fn single_contact_qp(
        &self,
        k: usize,
        contacts: &Contacts,
    ) -> Option<SingleContactQp> {
        let s = contacts.surface.get(k)?;
        let n = s.normal;
        let [tx, ty] = TriangleMesh::tangent_basis(&n);
        let basis = Matrix3x2::from_columns(&[tx, ty]);
        let delta = self.settings.normal_difference_step;
        // `s.point` is on the surface, so `s.point ± δt` is within δ of it.
        let normal_at = |offset: Vector3<f64>| {
            self.mesh
                .project_near(&(s.point + offset), offset.norm())
                .normal
        };
        // Eq. 16: central differences of the smoothed normal field along t_x and t_y.
        let dn = Matrix3x2::from_columns(&[
            (normal_at(tx * delta) - normal_at(-tx * delta)) / (2.0 * delta),
            (normal_at(ty * delta) - normal_at(-ty * delta)) / (2.0 * delta),
        ]);
        let w = &self.model.weights;
        let velocity = self.model.point_velocity(&s.point);
        // Eq. 14, with the ω × r extension when an angular velocity is given.
        let mut impulse_row = velocity.transpose() * dn;
        if let Some(omega) = self.model.angular_velocity {
            impulse_row += n.transpose() * omega.cross_matrix() * basis;
        }
        let neighbour_sum: Vector3<f64> = adjacent(k, contacts.normals.len())
            .filter_map(|j| contacts.normals.get(j))
            .sum();
        let coordination_row = neighbour_sum.transpose() * dn;
        let position_rows: Matrix3x2<f64> = Matrix3::identity() * basis * w.w2;
        let mut jacobian = SMatrix::<f64, 5, 2>::zeros();
        jacobian.row_mut(0).copy_from(&(impulse_row * w.w1));
        jacobian.fixed_rows_mut::<3>(1).copy_from(&position_rows);
        jacobian.row_mut(4).copy_from(&(coordination_row * w.w3));
        let residual = self.model.residual(k, &contacts.points, &contacts.normals);
        let qp = BoxQp {
            hessian: jacobian.transpose() * jacobian,
            gradient: jacobian.transpose() * residual,
            lower: self.settings.step_min,
            upper: self.settings.step_max,
        };
        Some(SingleContactQp {
            qp,
            basis,
            jacobian,
        })
    }

    /// Updates contact `k` in place: solve the QP, project the step back onto the surface,
    /// halve the step while the total cost would rise. Returns the distance moved and the
    /// new total cost.
    pub(crate) fn update(
        &self,
        k: usize,
        contacts: &mut Contacts,
        cost: f64,
    ) -> Result<(f64, f64), ContactError> {
        let Some(SingleContactQp {
            qp,
            basis,
            jacobian,
        }) = self.single_contact_qp(k, contacts)
        else {
            return Ok((0.0, cost));
        };
        tracing::trace!(contact = k, ?jacobian, "single-contact QP");
        let step: Vector2<f64> = qp.solve(self.settings.qp_backend)?;
        let Some(old) = contacts.surface.get(k).copied() else {
            return Ok((0.0, cost));
        };
        let mut scale = 1.0;
        for _ in 0..=self.settings.max_step_halvings {
            // The old point is on the surface, so the moved one is within the step.
            let offset = basis * step * scale;
            let trial = self.mesh.project_near(&(old.point + offset), offset.norm());
            contacts.set(k, trial);
            let trial_cost = self.model.cost(&contacts.points, &contacts.normals);
            if trial_cost <= cost + COST_SLACK * (1.0 + cost.abs()) {
                return Ok(((trial.point - old.point).norm(), trial_cost));
            }
            scale *= 0.5;
        }
        contacts.set(k, old);
        Ok((0.0, cost))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cost::CostWeights;
    use crate::mesh::{MeshResolution, Shape};

    /// The Jacobian of eq. 14 (normal derivatives by eq. 16) matches central differences
    /// of the residual `e_k` at projected points, on a finely tessellated sphere with the
    /// ω × r extension on. The tolerance covers the faceting: a step in the smoothed
    /// tangent plane, projected onto a facet, is off by the facet's tilt (≈ 2°).
    #[test]
    fn jacobian_matches_finite_differences_of_the_residual() {
        let mesh = TriangleMesh::from_shape(Shape::sphere(), MeshResolution::new(96, 48)).unwrap();
        let settings = SelectorSettings::default();
        let context = StepContext {
            mesh: &mesh,
            settings: &settings,
            model: CostModel {
                weights: CostWeights::default(),
                center_of_mass: Point3::new(0.05, -0.02, 0.01),
                linear_velocity: Vector3::new(0.4, -1.0, 0.7),
                angular_velocity: Some(Vector3::new(0.3, 0.2, -0.5)),
            },
        };
        let start = [Point3::new(0.3, 0.2, 0.35), Point3::new(-0.2, 0.4, -0.1)];
        let contacts = Contacts::new(start.iter().map(|p| mesh.project_finite(p)).collect());
        let sub = context.single_contact_qp(0, &contacts).unwrap();
        let residual = |offset: Vector3<f64>| {
            let mut moved = Contacts::new(contacts.surface.clone());
            moved.set(0, mesh.project_finite(&(contacts.points[0] + offset)));
            context.model.residual(0, &moved.points, &moved.normals)
        };
        let h = settings.normal_difference_step;
        for i in 0..2 {
            let t = sub.basis.column(i).into_owned();
            let numeric = (residual(t * h) - residual(-t * h)) / (2.0 * h);
            let analytic = sub.jacobian.column(i).into_owned();
            assert!(
                (numeric - analytic).norm() < 0.03 * analytic.norm(),
                "direction {i}: numeric {numeric} vs analytic {analytic}"
            );
        }
        let e = context
            .model
            .residual(0, &contacts.points, &contacts.normals);
        approx::assert_relative_eq!(
            sub.qp.gradient,
            sub.jacobian.transpose() * e,
            epsilon = 1e-12
        );
    }
}
