//! KUKA LBR iiwa 14 support (docs written below).

pub mod error;
pub mod force;
pub mod fri;
pub mod ik;
pub mod kinematics;
pub mod stiffness;

/// Joint-space vector of a 7-joint arm (rad, rad/s or N·m by context).
pub type JointVector = nalgebra::SVector<f64, 7>;
/// 6×7 matrix: a geometric Jacobian (linear rows first).
pub type Matrix6x7 = nalgebra::SMatrix<f64, 6, 7>;

pub use error::{DriverError, Result};
