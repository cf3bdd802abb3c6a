//! Impulse analysis of the paper's Sec. VI-A / Fig. 8: how the impulse of a
//! moving box on a static end-effector depends on the contact direction and
//! the contact location.
//!
//! # Set-up (body frame = world frame at the instant of impact)
//! The box (default 4.2 kg, 0.55 × 0.40 × 0.42 m, uniform density) touches the
//! static end-effector with its bottom face `z = −0.21 m`; the contact normal
//! is `n = +z` (into the box), `t₁ = x`, `t₂ = y`.
//!
//! * **(a) contact direction**: contact at the face centre
//!   `r = (0, 0, −0.21)`, no spin, speed 2 m/s with inclination `θ` between the
//!   velocity and `n`: `v = 2 (sin θ x̂ + cos θ ẑ)`. `θ = 180°` is head-on,
//!   `θ → 90°` grazing.
//! * **(b) contact location**: seven points `r = (s, 0, −0.21)`,
//!   `s ∈ {0, ±0.08, ±0.16, ±0.24} m`, spin `ω = ±0.2 rad/s` about `ŷ`, and a
//!   velocity of 2 m/s that is perpendicular to the contact normal up to the
//!   approach inclination `θ_b` (default 91°): `v = 2 (sin θ_b ŷ + cos θ_b ẑ)`.
//!   The normal approach speed at a location is then
//!   `−v_n = 2 |cos θ_b| + ω s`, so a spin makes one side of the face hit
//!   harder and the other softer (or not at all).
//!
//! Why `θ_b = 91°` rather than exactly 90°: with the normal exactly
//! perpendicular to the velocity the normal contact velocity is
//! `ω · (r × n)`, which vanishes at the face centre, so the location nearest
//! the centre of mass would see no impact at all; 91° is the most oblique
//! contact of sweep (a), i.e. Hypothesis 1 up to the 1° that an impact needs.
//! (Head-on, `θ_b = 180°`, the central location has the *largest* impulse
//! because it has the largest effective mass; Hypothesis 2 is a statement
//! about near-tangential contacts.)
//!
//! # Parameters (chosen here; the paper does not state them)
//! `μ = 0.3`, `e = 0.5` (energetic), `η₀ = √((2 − ν)/(2(1 − ν))) ≈ 1.102` for
//! `ν = 0.3` (Mindlin), the [`ContactMaterial`] defaults. The absolute values
//! differ from the paper's (3.969 N s head-on): a central head-on impact of a
//! 4.2 kg box at 2 m/s has at least `m v = 8.4 N s` for any `e ≥ 0`; the
//! trends are what the analysis reproduces.

use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

use crate::compliant::CompliantSettings;
use crate::error::{ensure_all_finite, ensure_positive, ImpactError};
use crate::kinematics::{CollisionKinematics, ContactFrame, RigidBody};
use crate::material::ContactMaterial;
use crate::model::ImpactModel;
use crate::outcome::ImpactOutcome;

/// Everything the impulse analysis depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ImpulseAnalysisSetup {
    /// Box mass, kg. Default 4.2.
    pub mass: f64,
    /// Box edge lengths along x, y, z, m. Default (0.55, 0.40, 0.42).
    pub size: Vector3<f64>,
    /// Speed of the box's centre of mass, m/s. Default 2.
    pub speed: f64,
    /// Contact material. Default [`ContactMaterial::default`]
    /// (`e = 0.5`, `μ = 0.3`, `η₀ ≈ 1.102`).
    pub material: ContactMaterial,
    /// Impact model. Default the compliant model at default accuracy.
    pub model: ImpactModel,
    /// Sweep (a): inclinations in degrees, each in (90, 180]. Default the
    /// paper's 180, 175, 160, 150, 140, 130, 120, 100, 95, 91.
    pub inclinations_deg: Vec<f64>,
    /// Sweep (b): contact offsets along x from the face centre, m, within the
    /// face. Default −0.24 … 0.24 in steps of 0.08.
    pub location_offsets_m: Vec<f64>,
    /// Sweep (b): spins about y, rad/s. Default +0.2 and −0.2.
    pub angular_velocities_rad_s: Vec<f64>,
    /// Sweep (b): inclination of the linear velocity to the normal, degrees,
    /// in (90, 180]. Default 91.
    pub location_inclination_deg: f64,
}

impl Default for ImpulseAnalysisSetup {
    fn default() -> Self {
        Self {
            mass: 4.2,
            size: Vector3::new(0.55, 0.40, 0.42),
            speed: 2.0,
            material: ContactMaterial::default(),
            model: ImpactModel::Compliant(CompliantSettings::default().with_trace(false)),
            inclinations_deg: vec![
                180.0, 175.0, 160.0, 150.0, 140.0, 130.0, 120.0, 100.0, 95.0, 91.0,
            ],
            location_offsets_m: (-3..=3).map(|k| 0.08 * f64::from(k)).collect(),
            angular_velocities_rad_s: vec![0.2, -0.2],
            location_inclination_deg: 91.0,
        }
    }
}

impl ImpulseAnalysisSetup {
    /// Checks the ranges.
    ///
    /// # Errors
    /// Bad mass/size/speed/material, an inclination outside (90°, 180°] or an
    /// offset outside the face.
    pub fn validate(&self) -> Result<(), ImpactError> {
        ensure_positive("speed", self.speed)?;
        self.material.validate()?;
        self.body()?;
        ensure_all_finite("angular velocities", self.angular_velocities_rad_s.iter())?;
        for &deg in self
            .inclinations_deg
            .iter()
            .chain(std::iter::once(&self.location_inclination_deg))
        {
            if !(deg > 90.0 && deg <= 180.0) {
                return Err(ImpactError::ParameterOutOfRange {
                    name: "inclination (deg)",
                    value: deg,
                    range: "(90, 180]",
                });
            }
        }
        let half = 0.5 * self.size.x;
        for &s in &self.location_offsets_m {
            if s.is_nan() || s.abs() > half {
                return Err(ImpactError::ParameterOutOfRange {
                    name: "location offset (m)",
                    value: s,
                    range: "within the face, |s| <= size.x / 2",
                });
            }
        }
        Ok(())
    }

    /// The box as a rigid body at the origin.
    ///
    /// # Errors
    /// Invalid mass or size.
    pub fn body(&self) -> Result<RigidBody, ImpactError> {
        RigidBody::cuboid(self.mass, self.size, Isometry3::identity())
    }

    fn frame() -> Result<ContactFrame, ImpactError> {
        ContactFrame::from_normal_and_tangent(Vector3::z(), Vector3::x())
    }

    /// Kinematics of sweep (a) at inclination `angle_deg`.
    ///
    /// # Errors
    /// Invalid setup.
    pub fn inclination_case(&self, angle_deg: f64) -> Result<CollisionKinematics, ImpactError> {
        let theta = angle_deg.to_radians();
        let velocity = Vector3::new(theta.sin(), 0.0, theta.cos()) * self.speed;
        CollisionKinematics::new(
            self.body()?,
            Vector3::new(0.0, 0.0, -0.5 * self.size.z),
            Self::frame()?,
            velocity,
            Vector3::zeros(),
        )
    }

    /// Kinematics of sweep (b) at offset `offset_m` with spin `omega_rad_s`.
    ///
    /// # Errors
    /// Invalid setup.
    pub fn location_case(
        &self,
        offset_m: f64,
        omega_rad_s: f64,
    ) -> Result<CollisionKinematics, ImpactError> {
        let theta = self.location_inclination_deg.to_radians();
        let velocity = Vector3::new(0.0, theta.sin(), theta.cos()) * self.speed;
        CollisionKinematics::new(
            self.body()?,
            Vector3::new(offset_m, 0.0, -0.5 * self.size.z),
            Self::frame()?,
            velocity,
            Vector3::new(0.0, omega_rad_s, 0.0),
        )
    }
}

/// One row of sweep (a).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InclinationRow {
    /// Inclination between velocity and contact normal, degrees.
    pub angle_deg: f64,
    /// Normal impulse, N s.
    pub normal_ns: f64,
    /// Magnitude of the tangential impulse, N s.
    pub tangential_ns: f64,
    /// Magnitude of the total impulse, N s.
    pub total_ns: f64,
    /// Energy dissipated, J.
    pub energy_dissipated_j: f64,
}

/// One row of sweep (b).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LocationRow {
    /// Offset of the contact point from the face centre along x, m.
    pub offset_m: f64,
    /// Spin about y, rad/s.
    pub omega_rad_s: f64,
    /// Normal approach speed at the contact point, m/s (≤ 0: no impact).
    pub approach_speed_m_s: f64,
    /// Whether the contact point approached at all.
    pub impact: bool,
    /// Normal impulse, N s.
    pub normal_ns: f64,
    /// Magnitude of the tangential impulse, N s.
    pub tangential_ns: f64,
    /// Magnitude of the total impulse, N s.
    pub total_ns: f64,
}

/// Summary of the parameters used, for the JSON output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisParameters {
    /// Box mass, kg.
    pub mass_kg: f64,
    /// Box edge lengths, m.
    pub size_m: [f64; 3],
    /// Speed of the centre of mass, m/s.
    pub speed_m_s: f64,
    /// Friction coefficient μ.
    pub friction: f64,
    /// Energetic coefficient of restitution e.
    pub restitution: f64,
    /// Stiffness ratio η₀ = √(K_n/K_t).
    pub stiffness_ratio: f64,
    /// Inclination of the linear velocity in sweep (b), degrees.
    pub location_inclination_deg: f64,
    /// Model description.
    pub model: String,
}

/// Both sweeps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImpulseAnalysis {
    /// Sweep (a), in the order of the setup's inclinations.
    pub inclination: Vec<InclinationRow>,
    /// Sweep (b): for each spin, the offsets in order.
    pub location: Vec<LocationRow>,
    /// The parameters used.
    pub parameters: AnalysisParameters,
}

/// Runs sweep (a).
///
/// # Errors
/// Invalid setup or a model failure.
pub fn inclination_sweep(setup: &ImpulseAnalysisSetup) -> Result<Vec<InclinationRow>, ImpactError> {
    setup.validate()?;
    setup
        .inclinations_deg
        .iter()
        .map(|&angle_deg| {
            let out = setup
                .model
                .solve(&setup.inclination_case(angle_deg)?, &setup.material)?;
            Ok(InclinationRow {
                angle_deg,
                normal_ns: out.normal_impulse,
                tangential_ns: out.tangential_impulse_norm(),
                total_ns: out.total_impulse_norm(),
                energy_dissipated_j: out.energy_dissipated,
            })
        })
        .collect()
}

/// Runs sweep (b).
///
/// # Errors
/// Invalid setup or a model failure.
pub fn location_sweep(setup: &ImpulseAnalysisSetup) -> Result<Vec<LocationRow>, ImpactError> {
    setup.validate()?;
    let mut rows =
        Vec::with_capacity(setup.angular_velocities_rad_s.len() * setup.location_offsets_m.len());
    for &omega in &setup.angular_velocities_rad_s {
        for &offset in &setup.location_offsets_m {
            let kin = setup.location_case(offset, omega)?;
            let out: ImpactOutcome = setup.model.solve(&kin, &setup.material)?;
            rows.push(LocationRow {
                offset_m: offset,
                omega_rad_s: omega,
                approach_speed_m_s: -kin.normal_velocity(),
                impact: out.is_impact(),
                normal_ns: out.normal_impulse,
                tangential_ns: out.tangential_impulse_norm(),
                total_ns: out.total_impulse_norm(),
            });
        }
    }
    Ok(rows)
}

/// Runs both sweeps.
///
/// # Errors
/// Invalid setup or a model failure.
pub fn run_impulse_analysis(setup: &ImpulseAnalysisSetup) -> Result<ImpulseAnalysis, ImpactError> {
    Ok(ImpulseAnalysis {
        inclination: inclination_sweep(setup)?,
        location: location_sweep(setup)?,
        parameters: AnalysisParameters {
            mass_kg: setup.mass,
            size_m: [setup.size.x, setup.size.y, setup.size.z],
            speed_m_s: setup.speed,
            friction: setup.material.friction,
            restitution: setup.material.restitution,
            stiffness_ratio: setup.material.stiffness_ratio,
            location_inclination_deg: setup.location_inclination_deg,
            model: format!("{:?}", setup.model),
        },
    })
}
