//! What an impact model returns: impulse, post-impact state, energy and trace.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::kinematics::CollisionKinematics;

/// Whether an impact happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ImpactStatus {
    /// The bodies approached (`v_n < 0`) and exchanged an impulse.
    Impact,
    /// The relative normal contact velocity was zero or separating
    /// (`v_n ≥ 0`): no impulse, velocities unchanged.
    NoImpact,
}

/// Which model produced an outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ModelKind {
    /// Energy-based 3D compliant model (Jia 2013).
    Compliant,
    /// Frictionless closed form.
    Frictionless,
    /// Algebraic Newton restitution with Coulomb friction.
    NewtonCoulomb,
}

/// Stage of the normal compliance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ImpactPhase {
    /// Normal spring compressing (`v_n < 0`).
    Compression,
    /// Normal spring releasing (`v_n ≥ 0`).
    Restitution,
}

/// Tangential contact mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SlipMode {
    /// The tangential springs' contact end sticks: `E_x + E_y < μ²η²E_z`.
    Stick,
    /// The contact end slides on the friction cone: `E_x + E_y = μ²η²E_z`.
    Slip,
}

/// One sample of the compliant impact's evolution.
///
/// Impulses in N s, energies in J, components in the contact frame
/// (`x = t₁`, `y = t₂`, `z = n`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TracePoint {
    /// Accumulated normal impulse `Λ_z` (the independent variable).
    pub lambda_z: f64,
    /// Accumulated tangential impulse `Λ_x` along `t₁`.
    pub lambda_x: f64,
    /// Accumulated tangential impulse `Λ_y` along `t₂`.
    pub lambda_y: f64,
    /// Energy of the normal spring `E_z`.
    pub energy_z: f64,
    /// Energy of the tangential spring along `t₁`, `E_x`.
    pub energy_x: f64,
    /// Energy of the tangential spring along `t₂`, `E_y`.
    pub energy_y: f64,
    /// Relative contact velocity (contact frame) at this sample, m/s.
    pub contact_velocity: [f64; 3],
    /// Stick or slip.
    pub mode: SlipMode,
    /// Compression or restitution.
    pub phase: ImpactPhase,
}

/// The evolution of a compliant impact, sampled at every integration step
/// and at every switch (stick/slip, compression/restitution, end).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ImpactTrace {
    /// Samples in order of increasing `Λ_z`.
    pub points: Vec<TracePoint>,
}

/// Result of an impact model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ImpactOutcome {
    /// Whether an impulse was exchanged.
    pub status: ImpactStatus,
    /// Which model produced this outcome.
    pub model: ModelKind,
    /// Impulse on the object at the contact point, world frame, N s.
    pub impulse: Vector3<f64>,
    /// Normal component `Λ_z = Λ · n` (≥ 0), N s.
    pub normal_impulse: f64,
    /// Tangential components `(Λ · t₁, Λ · t₂)`, N s.
    pub tangential_impulse: Vector2<f64>,
    /// Post-impact linear velocity of the centre of mass, m/s (eq. 46).
    pub velocity_after: Vector3<f64>,
    /// Post-impact angular velocity, rad/s (eq. 46).
    pub angular_velocity_after: Vector3<f64>,
    /// Relative contact velocity before the impact, contact frame, m/s.
    pub contact_velocity_before: Vector3<f64>,
    /// Relative contact velocity after the impact, contact frame, m/s.
    pub contact_velocity_after: Vector3<f64>,
    /// Kinetic energy before the impact (frame of the other body), J.
    pub kinetic_energy_before: f64,
    /// Kinetic energy after the impact, J.
    pub kinetic_energy_after: f64,
    /// `kinetic_energy_before − kinetic_energy_after`, J.
    pub energy_dissipated: f64,
    /// Evolution of the impact (compliant model with tracing on), else `None`.
    pub trace: Option<ImpactTrace>,
}

impl ImpactOutcome {
    /// Outcome for an impulse given in contact-frame components
    /// `(t₁, t₂, n)`.
    pub(crate) fn from_contact_impulse(
        kin: &CollisionKinematics,
        impulse_contact: Vector3<f64>,
        model: ModelKind,
        trace: Option<ImpactTrace>,
    ) -> Self {
        let impulse = kin.frame().contact_to_world(&impulse_contact);
        let (velocity_after, angular_velocity_after) = kin.velocities_after(&impulse);
        let contact_velocity_before = kin.relative_contact_velocity();
        let contact_velocity_after =
            contact_velocity_before + kin.collision_matrix() * impulse_contact;
        let kinetic_energy_before = kin.kinetic_energy();
        let kinetic_energy_after = kin.kinetic_energy_of(&velocity_after, &angular_velocity_after);
        Self {
            status: ImpactStatus::Impact,
            model,
            impulse,
            normal_impulse: impulse_contact.z,
            tangential_impulse: Vector2::new(impulse_contact.x, impulse_contact.y),
            velocity_after,
            angular_velocity_after,
            contact_velocity_before,
            contact_velocity_after,
            kinetic_energy_before,
            kinetic_energy_after,
            energy_dissipated: kinetic_energy_before - kinetic_energy_after,
            trace,
        }
    }

    /// The explicit "no impact" outcome for a separating or resting contact.
    pub(crate) fn no_impact(kin: &CollisionKinematics, model: ModelKind) -> Self {
        let mut out = Self::from_contact_impulse(kin, Vector3::zeros(), model, None);
        out.status = ImpactStatus::NoImpact;
        out.energy_dissipated = 0.0;
        out
    }

    /// True when an impulse was exchanged.
    pub fn is_impact(&self) -> bool {
        self.status == ImpactStatus::Impact
    }

    /// Magnitude of the tangential impulse, N s.
    pub fn tangential_impulse_norm(&self) -> f64 {
        self.tangential_impulse.norm()
    }

    /// Magnitude of the whole impulse, N s.
    pub fn total_impulse_norm(&self) -> f64 {
        self.impulse.norm()
    }
}
