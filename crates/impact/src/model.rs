//! One entry point for every impact model, so callers can switch models.

use serde::{Deserialize, Serialize};

use crate::baselines::{solve_frictionless, solve_newton_coulomb};
use crate::compliant::{solve_compliant, CompliantSettings};
use crate::error::ImpactError;
use crate::kinematics::CollisionKinematics;
use crate::material::ContactMaterial;
use crate::outcome::{ImpactOutcome, ModelKind};

/// An impact model and its numerical settings.
///
/// # Example
/// ```
/// use impact::prelude::*;
/// use nalgebra::{Isometry3, Vector3};
///
/// let body = RigidBody::cuboid(4.2, Vector3::new(0.55, 0.40, 0.42), Isometry3::identity())?;
/// let frame = ContactFrame::from_normal(Vector3::z())?;
/// let kin = CollisionKinematics::new(
///     body, Vector3::new(0.0, 0.0, -0.21), frame, Vector3::new(0.0, 0.0, -2.0), Vector3::zeros())?;
/// let material = ContactMaterial::default();
/// let compliant = ImpactModel::default().solve(&kin, &material)?;
/// let closed_form = ImpactModel::Frictionless.solve(&kin, &material)?;
/// // Head-on through the centre of mass: both give m (1 + e) v_n.
/// approx::assert_relative_eq!(compliant.normal_impulse, 4.2 * 1.5 * 2.0, max_relative = 1e-6);
/// approx::assert_relative_eq!(closed_form.normal_impulse, 4.2 * 1.5 * 2.0, max_relative = 1e-12);
/// # Ok::<(), impact::ImpactError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ImpactModel {
    /// Energy-based 3D compliant model (Jia 2013), the reference model.
    Compliant(CompliantSettings),
    /// Frictionless closed form `Λ = m_eff (1 + e)(−v_n) n`.
    Frictionless,
    /// Algebraic Newton restitution with Coulomb friction.
    NewtonCoulomb,
}

impl Default for ImpactModel {
    fn default() -> Self {
        Self::Compliant(CompliantSettings::default())
    }
}

impl ImpactModel {
    /// Solves the impact described by `kin` with contact `material`.
    ///
    /// A zero or separating normal contact velocity gives the explicit
    /// no-impact outcome ([`crate::ImpactStatus::NoImpact`]).
    ///
    /// # Errors
    /// Invalid material or settings, or a model-specific failure
    /// ([`ImpactError::StepLimit`], [`ImpactError::NewtonJam`]).
    pub fn solve(
        &self,
        kin: &CollisionKinematics,
        material: &ContactMaterial,
    ) -> Result<ImpactOutcome, ImpactError> {
        match self {
            Self::Compliant(settings) => solve_compliant(kin, material, settings),
            Self::Frictionless => solve_frictionless(kin, material),
            Self::NewtonCoulomb => solve_newton_coulomb(kin, material),
        }
    }

    /// Which model this is.
    pub fn kind(&self) -> ModelKind {
        match self {
            Self::Compliant(_) => ModelKind::Compliant,
            Self::Frictionless => ModelKind::Frictionless,
            Self::NewtonCoulomb => ModelKind::NewtonCoulomb,
        }
    }
}
