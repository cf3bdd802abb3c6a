//! The time series a run leaves behind, for plots and post-mortems.

use estimation::RigidBodyState;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::pad::PadState;

/// One logged instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LogSample {
    /// Time (s).
    pub t: f64,
    /// Object state.
    pub object: RigidBodyState,
    /// Pad states (arm 0, arm 1).
    pub pads: [PadState; 2],
    /// Contact force each pad exerts on the object, normal plus friction, world (N).
    pub contact_force_n: [Vector3<f64>; 2],
    /// Normal contact force per arm (N).
    pub normal_force_n: [f64; 2],
    /// Impedance set point per arm, world (m).
    pub setpoint: [Vector3<f64>; 2],
    /// Effective (clamped) stiffness per arm and axis (N/m).
    pub stiffness_n_m: [Vector3<f64>; 2],
}

/// Samples at the configured log interval, oldest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct WorldLog {
    /// The samples.
    pub samples: Vec<LogSample>,
}
