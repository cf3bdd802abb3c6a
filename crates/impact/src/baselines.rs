//! Algebraic baseline impact models, for comparison with the compliant one.
//!
//! * **Frictionless closed form**: `Λ = m_eff (1 + e) (−v_n) n` with
//!   `m_eff = 1/(nᵀ K n)`; it restores `v_n⁺ = −e v_n⁻` and exchanges no
//!   tangential impulse.
//! * **Newton restitution with Coulomb friction**: the impulse that makes
//!   `v_n⁺ = −e v_n⁻`. It first tries sticking (`v_t⁺ = 0`,
//!   `Λ = K⁻¹ Δv`); when that impulse leaves the friction cone
//!   `|Λ_t| ≤ μ Λ_n`, the contact slides against the pre-impact sliding
//!   direction `ŝ`: `Λ = Λ_n (n − μ ŝ)` with
//!   `Λ_n = −(1 + e) v_n⁻ / (nᵀ K (n − μ ŝ))`.
//!
//! Limitation: like every algebraic Newton–Coulomb law, the second baseline
//! can *gain* energy for strongly coupled off-centre contacts (Kane's
//! paradox), and it cannot follow a sliding direction that changes during the
//! impact; the compliant model has neither defect.

use nalgebra::{Vector2, Vector3};

use crate::error::ImpactError;
use crate::kinematics::CollisionKinematics;
use crate::material::ContactMaterial;
use crate::outcome::{ImpactOutcome, ModelKind};

/// Frictionless closed form `Λ = m_eff (1 + e) (−v_n) n`.
///
/// # Errors
/// An invalid `material` (only `restitution` is used).
pub fn solve_frictionless(
    kin: &CollisionKinematics,
    material: &ContactMaterial,
) -> Result<ImpactOutcome, ImpactError> {
    material.validate()?;
    let vn = kin.normal_velocity();
    if vn >= 0.0 {
        return Ok(ImpactOutcome::no_impact(kin, ModelKind::Frictionless));
    }
    let lambda_n = kin.normal_effective_mass() * (1.0 + material.restitution) * (-vn);
    Ok(ImpactOutcome::from_contact_impulse(
        kin,
        Vector3::new(0.0, 0.0, lambda_n),
        ModelKind::Frictionless,
        None,
    ))
}

/// Algebraic Newton restitution with Coulomb friction (stick, else slide).
///
/// # Errors
/// An invalid `material`, or [`ImpactError::NewtonJam`] when the sliding
/// solution would need a non-positive normal impulse.
pub fn solve_newton_coulomb(
    kin: &CollisionKinematics,
    material: &ContactMaterial,
) -> Result<ImpactOutcome, ImpactError> {
    material.validate()?;
    let v0 = kin.relative_contact_velocity();
    if v0.z >= 0.0 {
        return Ok(ImpactOutcome::no_impact(kin, ModelKind::NewtonCoulomb));
    }
    let e = material.restitution;
    let mu = material.friction;
    let k = kin.collision_matrix();
    let target_change = Vector3::new(-v0.x, -v0.y, -(1.0 + e) * v0.z);
    // K is SPD (validated inertia, positive mass); Cholesky cannot fail for
    // valid input, but a failure is reported as a jam rather than a panic.
    let stick = k.cholesky().map(|c| c.solve(&target_change));
    if let Some(stick) = stick {
        let lt = Vector2::new(stick.x, stick.y).norm();
        if stick.z > 0.0 && lt <= mu * stick.z * (1.0 + 1e-12) {
            return Ok(ImpactOutcome::from_contact_impulse(
                kin,
                stick,
                ModelKind::NewtonCoulomb,
                None,
            ));
        }
    }
    // Sliding against the pre-impact sliding direction (or, when there is
    // none, against the tangential impulse sticking would need).
    let vt = Vector2::new(v0.x, v0.y);
    let slide = if vt.norm() > 1e-14 * v0.norm() {
        vt.normalize()
    } else if let Some(stick) = stick {
        let st = Vector2::new(-stick.x, -stick.y);
        if st.norm() > 0.0 {
            st.normalize()
        } else {
            Vector2::zeros()
        }
    } else {
        Vector2::zeros()
    };
    let direction = Vector3::new(-mu * slide.x, -mu * slide.y, 1.0);
    let denominator = (k * direction).z;
    if denominator <= 1e-12 * k.norm() {
        return Err(ImpactError::NewtonJam { denominator });
    }
    let lambda_n = -(1.0 + e) * v0.z / denominator;
    Ok(ImpactOutcome::from_contact_impulse(
        kin,
        direction * lambda_n,
        ModelKind::NewtonCoulomb,
        None,
    ))
}
