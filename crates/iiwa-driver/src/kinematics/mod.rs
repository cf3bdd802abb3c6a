//! iiwa 14 R820 kinematics: URDF loading, forward kinematics, geometric
//! Jacobians at the flange or a tool frame, and a dual-arm set-up.

mod arm;
mod chain;
mod limits;

pub use arm::{ArmKinematics, DualArmKinematics, EndFrame, PoseJacobian};
pub use chain::{SerialChain, IIWA14_BASE_LINK, IIWA14_FLANGE_LINK, IIWA14_URDF};
pub use limits::JointLimits;

/// Rotation error `log(R_target · Rᵀ)` as an axis·angle vector in world axes (rad).
///
/// Computed through the quaternion with `atan2`, so it stays accurate (and
/// finite) near zero and near half a turn, unlike `acos` of the trace.
pub fn rotation_error(
    current: &nalgebra::Matrix3<f64>,
    target: &nalgebra::Matrix3<f64>,
) -> nalgebra::Vector3<f64> {
    let r = nalgebra::Rotation3::from_matrix_unchecked(target * current.transpose());
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&r);
    let (mut w, mut v) = (q.w, q.imag());
    if w < 0.0 {
        w = -w;
        v = -v;
    }
    let n = v.norm();
    if n < 1e-12 {
        v * (2.0 / w.max(1e-300))
    } else {
        v * (2.0 * n.atan2(w) / n)
    }
}
