//! Environment models: what acts on the body besides gravity.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{EstimationError, Result};

/// Free flight: gravity, torque-free rotation and optional quadratic air drag
/// `F = -K |v| v` at the COM (no aerodynamic torque).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[non_exhaustive]
pub struct FreeFlight {
    /// Quadratic drag coefficient `K` (kg/m). Default 0 (ballistic).
    pub drag_coefficient: f64,
}

impl FreeFlight {
    /// Free flight with drag coefficient `K` (kg/m).
    #[must_use]
    pub fn with_drag(drag_coefficient: f64) -> Self {
        Self { drag_coefficient }
    }
}

/// Tethered swing: the body point `attachment` (body frame, m) is held at distance `length`
/// from the fixed `anchor` (world, m) by a massless inextensible tether with spherical
/// joints at both ends. The tether force is `-lambda n` along the unit tether direction
/// `n = (a - anchor)/|a - anchor|`, with `lambda` chosen so that the constraint's second
/// derivative vanishes (a constrained rigid-body pendulum). The tension is not clamped at
/// zero: a slack rope is outside the model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct Tether {
    /// Fixed anchor, world frame (m). Default (0, 0, 4.2).
    pub anchor: Vector3<f64>,
    /// Tether length from anchor to attachment point (m). Default 3.0.
    pub length: f64,
    /// Attachment point, body frame (m). Default (0, 0, 0.21), the top-face centre of the
    /// paper's box.
    pub attachment: Vector3<f64>,
}

impl Default for Tether {
    fn default() -> Self {
        Self {
            anchor: Vector3::new(0.0, 0.0, 4.2),
            length: 3.0,
            attachment: Vector3::new(0.0, 0.0, 0.21),
        }
    }
}

impl Tether {
    /// A tether from `anchor` (world, m) of `length` (m) to `attachment` (body, m).
    #[must_use]
    pub fn new(anchor: Vector3<f64>, length: f64, attachment: Vector3<f64>) -> Self {
        Self {
            anchor,
            length,
            attachment,
        }
    }
}

/// Conveyor: a horizontal belt whose top surface is at height `belt_height` moving at the
/// constant `belt_velocity`. Above the belt the body flies freely; once its lowest corner
/// is within `contact_margin` of the surface it is in contact:
/// * vertical: the gap to the resting height and the tilt relax as a critically damped
///   spring-damper with time constant `contact_time_constant` (a soft belt);
/// * horizontal: Coulomb friction `-mu N / m` along the velocity relative to the belt until
///   the relative velocity vanishes (then the body is carried at the belt's velocity), with
///   the normal force per unit mass `N / m = g + c max(0, dvz/dt)` while the body lands
///   (descends faster than 0.05 m/s): the vertical contact's deceleration adds to the
///   weight, scaled by `landing_friction_fraction` `c`; otherwise `N / m = g`;
/// * yaw: Coulomb friction torque `mu N r_eff` with `r_eff` the mean distance of the
///   resting face from its centre (uniform pressure), until the yaw rate vanishes.
///
/// The contact flow is solved in closed form per step (translation and yaw decoupled).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct Conveyor {
    /// Height of the belt's top surface (m). Default 0.80.
    pub belt_height: f64,
    /// Belt velocity, world frame, horizontal (m/s; its z component is ignored).
    /// Default (0, 0.75, 0).
    pub belt_velocity: Vector3<f64>,
    /// Friction coefficient between body and belt. Default 0.5.
    pub friction_coefficient: f64,
    /// Time constant of the soft vertical contact (s). Default 0.02.
    pub contact_time_constant: f64,
    /// Gap below which the body counts as touching the belt (m). Default 0.003 (about the
    /// position noise, so that a resting box is not taken for a flying one).
    pub contact_margin: f64,
    /// Fraction `c` of the landing's extra normal force (beyond the weight) that produces
    /// friction, in [0, 1]. 1 is rigid Coulomb friction; soft contacts slip during the
    /// impact. Default 0.5, calibrated on the shared set's two drop records (MuJoCo soft
    /// contacts; 0.4-0.6 give similar errors); 0 ignores the landing impulse.
    pub landing_friction_fraction: f64,
}

impl Default for Conveyor {
    fn default() -> Self {
        Self {
            belt_height: 0.8,
            belt_velocity: Vector3::new(0.0, 0.75, 0.0),
            friction_coefficient: 0.5,
            contact_time_constant: 0.02,
            contact_margin: 0.003,
            landing_friction_fraction: 0.5,
        }
    }
}

impl Conveyor {
    /// A belt at height `belt_height` (m) moving at `belt_velocity` (m/s), other fields default.
    #[must_use]
    pub fn new(belt_height: f64, belt_velocity: Vector3<f64>) -> Self {
        Self {
            belt_height,
            belt_velocity,
            ..Self::default()
        }
    }
}

/// The environment model used by the predictor and, identically, by the filter's process.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Environment {
    /// Ballistic flight, optionally with drag.
    FreeFlight(FreeFlight),
    /// Tethered rigid-body pendulum.
    Tether(Tether),
    /// Conveyor belt (flight, landing, sliding, carried).
    Conveyor(Conveyor),
}

impl Default for Environment {
    fn default() -> Self {
        Self::FreeFlight(FreeFlight::default())
    }
}

fn finite_vec(name: &str, v: &Vector3<f64>) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(EstimationError::invalid(name, "not finite"))
    }
}

fn non_negative(name: &str, x: f64) -> Result<()> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(EstimationError::invalid(
            name,
            format!("{x} is not finite and >= 0"),
        ))
    }
}

impl Environment {
    /// Checks the parameters (finite, lengths and time constants positive, coefficients >= 0).
    ///
    /// # Errors
    /// [`EstimationError::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::FreeFlight(f) => non_negative("drag_coefficient", f.drag_coefficient),
            Self::Tether(t) => {
                finite_vec("anchor", &t.anchor)?;
                finite_vec("attachment", &t.attachment)?;
                if !(t.length.is_finite() && t.length > 0.0) {
                    return Err(EstimationError::invalid(
                        "length",
                        "tether length must be positive",
                    ));
                }
                Ok(())
            }
            Self::Conveyor(c) => {
                finite_vec("belt_velocity", &c.belt_velocity)?;
                if !c.belt_height.is_finite() {
                    return Err(EstimationError::invalid("belt_height", "not finite"));
                }
                non_negative("friction_coefficient", c.friction_coefficient)?;
                non_negative("contact_margin", c.contact_margin)?;
                if !(0.0..=1.0).contains(&c.landing_friction_fraction) {
                    return Err(EstimationError::invalid(
                        "landing_friction_fraction",
                        "must lie in [0, 1]",
                    ));
                }
                if !(c.contact_time_constant.is_finite() && c.contact_time_constant > 0.0) {
                    return Err(EstimationError::invalid(
                        "contact_time_constant",
                        "must be positive",
                    ));
                }
                Ok(())
            }
        }
    }
}
