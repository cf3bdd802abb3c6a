//! The end-effectors: gravity-compensated spheres under Cartesian impedance.
//!
//! Each pad is a point mass `m` (isotropic effective mass of arm, sensor and pad) driven by
//! `m x'' = K (x_s - x) - D x' + F_c` per world axis, with `F_c` the force the object
//! exerts on the pad. The impedance terms are integrated implicitly (backward Euler in
//! `x'`), so any stiffness and damping is stable:
//! `x'+ = (x' + h/m (K (x_s - x) + F_c)) / (1 + h D/m + h^2 K/m)`, `x+ = x + h x'+`.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::error::WorldError;

/// Position and velocity of a pad centre, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct PadState {
    /// Pad-centre position (m).
    pub position: Vector3<f64>,
    /// Pad-centre velocity (m/s).
    pub velocity: Vector3<f64>,
}

impl PadState {
    /// A pad at rest at `position` (m).
    #[must_use]
    pub fn at_rest(position: Vector3<f64>) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
        }
    }
}

/// What the controller commands to one pad: the impedance set point and gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PadCommand {
    /// Set point `x_s`, world frame (m).
    pub setpoint: Vector3<f64>,
    /// Translational stiffness per world axis (N/m), >= 0; clamped to
    /// [`WorldConfig::max_stiffness_n_m`](super::WorldConfig::max_stiffness_n_m).
    pub stiffness: Vector3<f64>,
    /// Damping per world axis (N s/m), >= 0, on the pad's absolute velocity. `None`:
    /// `D = 2 zeta sqrt(K m)` with
    /// [`WorldConfig::default_damping_ratio`](super::WorldConfig::default_damping_ratio).
    pub damping: Option<Vector3<f64>>,
}

impl PadCommand {
    /// Hold `setpoint` with `stiffness` (N/m) on every axis and the default damping.
    #[must_use]
    pub fn hold(setpoint: Vector3<f64>, stiffness: f64) -> Self {
        Self {
            setpoint,
            stiffness: Vector3::repeat(stiffness),
            damping: None,
        }
    }

    /// Checks finiteness and signs.
    pub(crate) fn validate(&self) -> Result<(), WorldError> {
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !finite(&self.setpoint) || !finite(&self.stiffness) {
            return Err(WorldError::non_finite("pad command"));
        }
        if self.stiffness.iter().any(|k| *k < 0.0) {
            return Err(WorldError::invalid("stiffness", "must be >= 0"));
        }
        if let Some(d) = &self.damping {
            if !finite(d) {
                return Err(WorldError::non_finite("pad damping"));
            }
            if d.iter().any(|x| *x < 0.0) {
                return Err(WorldError::invalid("damping", "must be >= 0"));
            }
        }
        Ok(())
    }
}

/// One simulated pad.
#[derive(Debug, Clone)]
pub(crate) struct Pad {
    pub mass: f64,
    pub state: PadState,
    pub setpoint: Vector3<f64>,
    /// Effective (clamped) stiffness (N/m).
    pub stiffness: Vector3<f64>,
    /// Effective damping (N s/m).
    pub damping: Vector3<f64>,
}

impl Pad {
    /// A pad of `mass` in `state`, holding its position with zero stiffness until commanded.
    pub fn new(mass: f64, state: PadState) -> Result<Self, WorldError> {
        let finite = state
            .position
            .iter()
            .chain(state.velocity.iter())
            .all(|x| x.is_finite());
        if !finite {
            return Err(WorldError::non_finite("pad state"));
        }
        Ok(Self {
            mass,
            state,
            setpoint: state.position,
            stiffness: Vector3::zeros(),
            damping: Vector3::zeros(),
        })
    }

    /// Applies a validated command with the stiffness clamp and the default damping ratio.
    pub fn command(&mut self, cmd: &PadCommand, max_stiffness: f64, damping_ratio: f64) {
        self.setpoint = cmd.setpoint;
        self.stiffness = cmd.stiffness.map(|k| k.min(max_stiffness));
        self.damping = cmd.damping.unwrap_or_else(|| {
            self.stiffness
                .map(|k| 2.0 * damping_ratio * (k * self.mass).sqrt())
        });
    }

    /// Advances by `h` with `contact_force` (N, world) acting on the pad.
    pub fn step(&mut self, h: f64, contact_force: &Vector3<f64>) {
        let m = self.mass;
        for i in 0..3 {
            let (k, d) = (self.stiffness[i], self.damping[i]);
            let x = self.state.position[i];
            let rhs =
                self.state.velocity[i] + h / m * (k * (self.setpoint[i] - x) + contact_force[i]);
            let v = rhs / (1.0 + h * d / m + h * h * k / m);
            self.state.velocity[i] = v;
            self.state.position[i] = x + h * v;
        }
    }

    /// Kinetic energy (J).
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.mass * self.state.velocity.norm_squared()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn critically_damped_pad_settles_without_overshoot() {
        let mut pad = Pad::new(3.0, PadState::default()).unwrap();
        let target = Vector3::new(0.1, -0.2, 0.05);
        pad.command(&PadCommand::hold(target, 2000.0), 5000.0, 1.0);
        let mut overshoot: f64 = 0.0;
        for _ in 0..10_000 {
            pad.step(1e-4, &Vector3::zeros());
            overshoot = overshoot.max(pad.state.position.x - target.x);
        }
        assert!((pad.state.position - target).norm() < 1e-6);
        assert!(overshoot < 1e-9, "overshoot {overshoot}");
    }

    #[test]
    fn stiffness_is_clamped_and_default_damping_is_critical() {
        let mut pad = Pad::new(3.0, PadState::default()).unwrap();
        pad.command(&PadCommand::hold(Vector3::zeros(), 1e5), 5000.0, 1.0);
        assert_eq!(pad.stiffness, Vector3::repeat(5000.0));
        assert!((pad.damping.x - 2.0 * (5000.0_f64 * 3.0).sqrt()).abs() < 1e-9);
    }
}
