//! Impact physics for rigid bodies hitting a (kinematic) end-effector.
//!
//! # Problem
//! A rigid body of mass `m`, inertia `I` (world frame, about the centre of
//! mass), linear velocity `v⁻` and angular velocity `ω⁻` touches another body
//! at the point `r` (from the centre of mass) with contact normal `n` (into the
//! object). The impulse `Λ` exchanged during the impact changes the velocities
//! by (paper eqs. 3–4, 46)
//!
//! ```text
//! Δv = Λ / m,        Δω = I⁻¹ (r × Λ),
//! ```
//!
//! and the relative contact velocity `v_c = v + ω × r − v_other` by `K Λ` with
//! the collision matrix `K = E₃/m − [r]ₓ I⁻¹ [r]ₓ`. The crate answers: given the
//! state before the impact and the contact parameters (`e`, `μ`, `η₀`), what
//! are `Λ`, the post-impact velocities and the energy lost, and how does the
//! impact evolve?
//!
//! # Features
//! * [`kinematics`]: validated [`RigidBody`], [`ContactFrame`] and
//!   [`CollisionKinematics`] (collision matrix, relative contact velocity,
//!   angle of incidence).
//! * [`compliant`]: the energy-based 3D impact model with tangential
//!   compliance (Jia 2013; paper Appendix A), with stick/slip and
//!   compression/restitution switches located exactly and a full trace.
//! * [`baselines`]: frictionless closed form and algebraic Newton–Coulomb,
//!   behind the same [`ImpactModel`] enum.
//! * [`msd`]: the mass-spring-damper contact (eqs. 6–8): duration, dissipated
//!   energy, restitution as a function of the damping ratio.
//! * [`transmission`]: the critically damped contact-force transmission model
//!   (cd-DS, eqs. 25–27) as pure functions, for planners.
//! * [`analysis`]: the impulse analysis of the paper's Fig. 8.
//!
//! Outcomes and settings serialise with serde. Invalid input gives an
//! [`ImpactError`]; a zero or separating normal velocity gives an explicit
//! [`ImpactStatus::NoImpact`] outcome.
//!
//! # Limitations
//! * One point contact; the other body is kinematic (infinite mass) and
//!   translates with a given velocity.
//! * The compliant model is an impulse-level model: it predicts impulses and
//!   post-impact velocities, not the physical duration (`K_n` is not needed,
//!   only `η₀² = K_n/K_t`). Energy left in the tangential springs when the
//!   normal spring relaxes is counted as dissipated.
//! * The Newton–Coulomb baseline can gain energy at strongly coupled
//!   off-centre contacts (Kane's paradox) and reports a jam as an error.
//! * Strongly coupled contacts with large friction can jam the compliant model
//!   as well (the normal velocity stops increasing); it then returns
//!   [`ImpactError::StepLimit`].
//!
//! # Example
//! ```
//! use impact::prelude::*;
//! use nalgebra::{Isometry3, Vector3};
//!
//! let body = RigidBody::cuboid(4.2, Vector3::new(0.55, 0.40, 0.42), Isometry3::identity())?;
//! let frame = ContactFrame::from_normal(Vector3::z())?;
//! // Bottom-face centre, hitting the floor at 2 m/s with a 45° inclination.
//! let v = Vector3::new(2.0_f64.sqrt(), 0.0, -(2.0_f64.sqrt()));
//! let kin = CollisionKinematics::new(body, Vector3::new(0.0, 0.0, -0.21), frame, v, Vector3::zeros())?;
//! let out = ImpactModel::default().solve(&kin, &ContactMaterial::default())?;
//! assert!(out.is_impact());
//! assert!(out.tangential_impulse_norm() <= 0.3 * out.normal_impulse * (1.0 + 1e-9));
//! assert!(out.energy_dissipated >= 0.0);
//! # Ok::<(), impact::ImpactError>(())
//! ```

pub mod analysis;
pub mod baselines;
pub mod compliant;
mod error;
pub mod kinematics;
pub mod material;
pub mod model;
pub mod msd;
pub mod outcome;
pub mod transmission;

pub use analysis::{run_impulse_analysis, ImpulseAnalysis, ImpulseAnalysisSetup};
pub use baselines::{solve_frictionless, solve_newton_coulomb};
pub use compliant::{solve_compliant, CompliantSettings};
pub use error::ImpactError;
pub use kinematics::{CollisionKinematics, ContactFrame, RigidBody};
pub use material::{mindlin_stiffness_ratio, ContactMaterial};
pub use model::ImpactModel;
pub use msd::{MassSpringDamper, MsdImpact};
pub use outcome::{
    ImpactOutcome, ImpactPhase, ImpactStatus, ImpactTrace, ModelKind, SlipMode, TracePoint,
};
pub use transmission::{CddsState, ForceMode, TwoModeProfile};

/// The items most programs need.
pub mod prelude {
    pub use crate::{
        CollisionKinematics, CompliantSettings, ContactFrame, ContactMaterial, ImpactError,
        ImpactModel, ImpactOutcome, ImpactStatus, RigidBody,
    };
}
