//! The world's physical and numerical parameters, fixed before any comparison.

use serde::{Deserialize, Serialize};

use super::error::WorldError;

/// Parameters of the simulated world. Every field states its unit, default and the reason
/// for that default. The defaults are the judge's: both planners are evaluated with them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct WorldConfig {
    /// Integration step (s). Default 1e-4: the stiffest mode (pad contact, 1e6 N/m on a
    /// reduced mass of ~1.7 kg, about 760 rad/s) is resolved with ~80 steps per period.
    /// Peak contact forces converge at first order (the damper's share): for a 2 m/s
    /// impact on a held pad the 0.1 ms peak is 2.2 % above the dt -> 0 limit (2209 N vs
    /// ~2161 N), 1.1 % at 0.05 ms; without contact damping it is within 0.1 %.
    pub dt_s: f64,
    /// Pad (end-effector) sphere radius (m). Default 0.04: a rubber hemisphere of 80 mm
    /// diameter on the F/T sensor, the usual size of catching pads on an iiwa flange.
    pub pad_radius_m: f64,
    /// Isotropic effective mass of each pad (kg): the iiwa 14's Cartesian inertia seen at
    /// the flange plus the ATI sensor (0.3 kg) and the pad. Default 3.0: the translational
    /// operational-space mass of an iiwa 14 in mid-workspace postures is 2-4 kg.
    pub pad_mass_kg: f64,
    /// Upper clamp on the commanded translational stiffness per axis (N/m). Default 5000,
    /// the iiwa's Cartesian impedance limit. Larger commands are clamped, not rejected.
    pub max_stiffness_n_m: f64,
    /// Damping ratio used when a command gives no damping: `D = 2 zeta sqrt(K m)` per axis.
    /// Default 1.0 (critically damped), the usual Cartesian impedance setting.
    pub default_damping_ratio: f64,
    /// Normal stiffness of the pad-object contact (N/m). Default 1e6: a stiff rubber pad
    /// (~1 mm deflection at 1 kN); with the pad's 3 kg it gives ~1.3 kN of peak force per
    /// m/s of normal approach speed.
    pub pad_contact_stiffness_n_m: f64,
    /// Damping ratio of the pad-object contact, relative to the reduced mass of pad and
    /// object: `c = 2 zeta sqrt(k m_red)`. Default 0.3 (coefficient of restitution ~0.37,
    /// typical of rubber on a wooden or cardboard box).
    pub pad_contact_damping_ratio: f64,
    /// Coulomb friction coefficient between pad and object. Default 0.5: rubber on
    /// cardboard, and the value the reference planner assumes.
    pub friction: f64,
    /// Friction regularisation speed (m/s): below this slip speed friction is viscous,
    /// `|F_t| = mu F_n |v_t| / v_eps`. Default 0.001: a held box creeps at most 1 mm/s
    /// relative to the pads, one fiftieth of the success threshold.
    pub friction_regularisation_m_s: f64,
    /// Axial stiffness of the tether (N/m) when taut. Default 2e5: `EA/L` of a 3 m,
    /// 3-4 mm synthetic rope; stretch under the swing's ~60 N peak tension is ~0.3 mm.
    pub tether_stiffness_n_m: f64,
    /// Damping ratio of the taut tether's axial mode, relative to the object mass.
    /// Default 1.0: the stretch oscillation excited at release dies within ~10 ms.
    pub tether_damping_ratio: f64,
    /// Normal stiffness of the belt per box corner (N/m). Default 2e5: a resting box sinks
    /// ~0.05 mm into the belt.
    pub belt_stiffness_n_m: f64,
    /// Damping ratio of a corner on the belt, relative to a quarter of the object mass.
    /// Default 0.7: a landing box settles without bouncing (restitution ~0.05).
    pub belt_damping_ratio: f64,
    /// Motion-capture position noise, standard deviation per axis (m). Default 1e-3.
    pub noise_position_m: f64,
    /// Motion-capture orientation noise, standard deviation per axis of the rotation-vector
    /// error (rad). Default 0.5 deg.
    pub noise_orientation_rad: f64,
    /// Interval between log samples (s). Default 1e-3; the judge itself runs every step.
    pub log_interval_s: f64,
    /// Normal force above which a pad counts as touching the object (N). Default 0.5, the
    /// noise floor of the ATI F/T sensor.
    pub contact_force_threshold_n: f64,
    /// Success: the object's speed must stay below this (m/s). Default 0.05 (issue #9).
    pub stop_speed_m_s: f64,
    /// Success: the object must be stopped within this time after first contact (s).
    /// Default 1.0 (issue #9).
    pub stop_window_s: f64,
    /// Contact gaps are only judged after this time from first contact (s). Default 0.1.
    pub contact_grace_s: f64,
    /// Longest tolerated contact gap of a pad after the grace time (s). Default 0.02.
    pub max_contact_gap_s: f64,
    /// On the conveyor, judge the object's speed relative to the belt (issue #9's rule: a
    /// success moves with the belt) rather than in the world frame (a success holds the box
    /// still while the belt slides under it). Default true (the issue's rule). No effect in
    /// the other environments.
    pub judge_relative_to_belt: bool,
    /// A lost object counts as dropped when its CoM ends this far below its height at first
    /// contact (m); otherwise as bounced off. Default 0.1.
    pub drop_distance_m: f64,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            dt_s: 1e-4,
            pad_radius_m: 0.04,
            pad_mass_kg: 3.0,
            max_stiffness_n_m: 5000.0,
            default_damping_ratio: 1.0,
            pad_contact_stiffness_n_m: 1e6,
            pad_contact_damping_ratio: 0.3,
            friction: 0.5,
            friction_regularisation_m_s: 0.001,
            tether_stiffness_n_m: 2e5,
            tether_damping_ratio: 1.0,
            belt_stiffness_n_m: 2e5,
            belt_damping_ratio: 0.7,
            noise_position_m: 1e-3,
            noise_orientation_rad: 0.5_f64.to_radians(),
            log_interval_s: 1e-3,
            contact_force_threshold_n: 0.5,
            stop_speed_m_s: 0.05,
            stop_window_s: 1.0,
            contact_grace_s: 0.1,
            max_contact_gap_s: 0.02,
            judge_relative_to_belt: true,
            drop_distance_m: 0.1,
        }
    }
}

fn positive(name: &str, x: f64) -> Result<(), WorldError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(WorldError::invalid(
            name,
            format!("{x} is not positive and finite"),
        ))
    }
}

fn non_negative(name: &str, x: f64) -> Result<(), WorldError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(WorldError::invalid(
            name,
            format!("{x} is not >= 0 and finite"),
        ))
    }
}

impl WorldConfig {
    /// The default world with integration step `dt_s` (s).
    #[must_use]
    pub fn with_dt(dt_s: f64) -> Self {
        Self {
            dt_s,
            ..Self::default()
        }
    }

    /// Checks every field: steps, masses, stiffnesses, radii and thresholds positive and
    /// finite; ratios, coefficients and noise levels non-negative; `dt_s <= 1e-3` (coarser
    /// steps cannot resolve the pad contact).
    ///
    /// # Errors
    /// [`WorldError::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<(), WorldError> {
        positive("dt_s", self.dt_s)?;
        if self.dt_s > 1e-3 {
            return Err(WorldError::invalid(
                "dt_s",
                format!(
                    "{} s is too coarse for the contacts (max 1e-3 s)",
                    self.dt_s
                ),
            ));
        }
        positive("pad_radius_m", self.pad_radius_m)?;
        positive("pad_mass_kg", self.pad_mass_kg)?;
        positive("max_stiffness_n_m", self.max_stiffness_n_m)?;
        non_negative("default_damping_ratio", self.default_damping_ratio)?;
        positive("pad_contact_stiffness_n_m", self.pad_contact_stiffness_n_m)?;
        non_negative("pad_contact_damping_ratio", self.pad_contact_damping_ratio)?;
        non_negative("friction", self.friction)?;
        positive(
            "friction_regularisation_m_s",
            self.friction_regularisation_m_s,
        )?;
        positive("tether_stiffness_n_m", self.tether_stiffness_n_m)?;
        non_negative("tether_damping_ratio", self.tether_damping_ratio)?;
        positive("belt_stiffness_n_m", self.belt_stiffness_n_m)?;
        non_negative("belt_damping_ratio", self.belt_damping_ratio)?;
        non_negative("noise_position_m", self.noise_position_m)?;
        non_negative("noise_orientation_rad", self.noise_orientation_rad)?;
        positive("log_interval_s", self.log_interval_s)?;
        non_negative("contact_force_threshold_n", self.contact_force_threshold_n)?;
        positive("stop_speed_m_s", self.stop_speed_m_s)?;
        positive("stop_window_s", self.stop_window_s)?;
        non_negative("contact_grace_s", self.contact_grace_s)?;
        positive("max_contact_gap_s", self.max_contact_gap_s)?;
        positive("drop_distance_m", self.drop_distance_m)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_round_trips() {
        let c = WorldConfig::default();
        assert!(c.validate().is_ok());
        let json = serde_json::to_string(&c).unwrap();
        let back: WorldConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, c);
        let partial: WorldConfig = serde_json::from_str(r#"{"dt_s": 5e-5}"#).unwrap();
        assert_eq!(partial.dt_s, 5e-5);
        assert_eq!(partial.pad_mass_kg, c.pad_mass_kg);
    }

    #[test]
    fn rejects_bad_fields() {
        for bad in [0.0, -1e-4, f64::NAN, 2e-3] {
            assert!(WorldConfig::with_dt(bad).validate().is_err(), "dt {bad}");
        }
        let massless = WorldConfig {
            pad_mass_kg: 0.0,
            ..WorldConfig::default()
        };
        assert!(massless.validate().is_err());
        let sticky = WorldConfig {
            friction: -0.1,
            ..WorldConfig::default()
        };
        assert!(sticky.validate().is_err());
    }
}
