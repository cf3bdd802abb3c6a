//! The fixed data of the reference MMTO (reference README §3.1–§3.2).

use hybrid_to::transcription::rigid_body::RigidBodyParams;

/// Number of intervals (knots `0..=12`).
pub const N_INTERVALS: usize = 12;
/// First contact knot.
pub const FIRST_CONTACT: usize = 4;
/// Last knot of the soft (compression) control mode.
pub const SOFT_END: usize = 8;
/// Box mass, kg.
pub const MASS: f64 = 4.2;
/// Box dimensions a × b × c along the body axes, m.
pub const BOX_SIZE: [f64; 3] = [0.55, 0.40, 0.42];
/// Magnitude of gravity, m/s².
pub const G: f64 = 9.81;
/// Friction coefficient.
pub const MU: f64 = 0.5;
/// Desired (impedance) mass, kg: `K = M_d α²`.
pub const M_D: f64 = 2.0;
/// Bounds of the cd-DS rate `α`, 1/s.
pub const ALPHA_BOUNDS: (f64, f64) = (1.0, 50.0);
/// Tolerance of `F̄` at the end of each control mode.
pub const SETTLE: f64 = 0.05;
/// Workspace sphere radius, m.
pub const R_W: f64 = 0.8;
/// Weight of `‖F‖²`, N⁻² s⁻¹.
pub const W_F: f64 = 1e-3;
/// Weight of `‖ẋᵉ‖²`.
pub const W_V: f64 = 1.0;
/// Weight of `K²`, (N/m)⁻² s⁻¹.
pub const W_K: f64 = 1e-7;
/// Weight of the EE acceleration regulariser.
pub const W_A: f64 = 1e-3;
/// Duration bounds of the free intervals 0…3, s.
pub const DT_FREE: (f64, f64) = (0.05, 0.4);
/// Duration bounds of the contact intervals 4…11, s.
pub const DT_CONTACT: (f64, f64) = (0.01, 0.1);
/// Contact points in the body frame, m (centres of the two 0.40 × 0.42 faces).
pub const CONTACT_POINTS: [[f64; 3]; 2] = [[0.275, 0.0, 0.0], [-0.275, 0.0, 0.0]];
/// Inward contact normals in the body frame.
pub const CONTACT_NORMALS: [[f64; 3]; 2] = [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
/// Workspace centres (joint 2 of each iiwa), m.
pub const WORKSPACE_CENTRES: [[f64; 3]; 2] = [[0.5, 0.0, 0.36], [-0.5, 0.0, 0.36]];
/// End-effector start positions, m (start velocities are zero).
pub const EE_START: [[f64; 3]; 2] = [[0.42, 0.60, 0.55], [-0.42, 0.60, 0.55]];

/// The box's mass properties and gravity.
pub fn body() -> RigidBodyParams {
    RigidBodyParams::uniform_box(MASS, BOX_SIZE)
}

/// Duration bounds of interval `n`.
pub fn dt_bounds(n: usize) -> (f64, f64) {
    if n < FIRST_CONTACT {
        DT_FREE
    } else {
        DT_CONTACT
    }
}
