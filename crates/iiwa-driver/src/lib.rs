//! KUKA LBR iiwa 14 R820 support for the bimanual catching system: the FRI
//! wire protocol, a client, a simulated controller, kinematics from URDF,
//! differential inverse kinematics and indirect force control set points.
//!
//! # Problems solved
//! - **FRI** ([`fri`]): exchange one monitoring message (controller → client)
//!   and at most one command message (client → controller) per FRI cycle of
//!   1–100 ms over UDP, byte-compatible with the vendor's protobuf encoding,
//!   following the session states IDLE → MONITORING_WAIT → MONITORING_READY →
//!   COMMANDING_WAIT → COMMANDING_ACTIVE, and never commanding a joint outside
//!   `[q_min, q_max]` or further than `v_max · sendPeriod · receiveMultiplier`
//!   in one cycle.
//! - **Kinematics** ([`kinematics`]): `T(q) = T_base · F_0 · Π_i Rz(q_i) F_i · T_tool`
//!   and the geometric Jacobian `[v; ω] = J(q) q̇` (6×7, linear rows first,
//!   world axes) from the shipped URDF ([`kinematics::IIWA14_URDF`]).
//! - **Differential IK** ([`ik`]): per control cycle, for all arms in one QP,
//!   `min Σ ‖J Δq − Δx‖²_W + λ²‖Δq‖² + w_n ‖Δq − Δq_rest‖²_N` subject to joint
//!   position, velocity and acceleration bounds (the paper's Sec. VIII-1).
//! - **Indirect force control** ([`force`]): eq. (49), `x_d = x + F/K` per
//!   axis, its inverse, and the dynamic feed-forward `(m ẍ + D ẋ)/K`.
//! - **Stiffness channel** ([`stiffness`]): FRI carries no impedance, so a
//!   small JSON-over-UDP protocol sets Cartesian or joint impedance at run time.
//!
//! # Features
//! - [`fri::client::FriClient`]: binds UDP (default port 30200), answers per
//!   `receiveMultiplier` with correct sequence counters, echoes positions
//!   outside COMMANDING_ACTIVE, runs the application's
//!   [`fri::client::ControlStep`] in COMMANDING_ACTIVE (joint positions plus
//!   optional wrench/torque overlays), clamps or refuses out-of-limit commands
//!   ([`fri::limiter`]), counts missed cycles and measures jitter; no
//!   allocation in the cycle path.
//! - [`fri::sim::SimController`] and the `fri-sim` binary: the controller side,
//!   with a joint-space impedance model of the robot, quality judged from
//!   answer age, state machine, stiffness-channel server and a JSON summary.
//! - [`kinematics::DualArmKinematics`]: two arms with base poses in one world.
//!
//! # Limitations
//! - The simulated robot is a diagonal-inertia joint-space model with gravity
//!   compensated: it shows impedance lag and compliance, not full rigid-body
//!   dynamics, and its inertias are test values.
//! - The client handles LBR messages only (7 joints); `Transformation` and
//!   I/O fields are carried but not interpreted (decoding them allocates).
//! - The stiffness channel is this crate's own protocol: on a real robot, the
//!   robot application must implement its server side (the format is in
//!   [`stiffness`] and the README).
//! - The IK is first-order (one linearised step per cycle); it avoids limits
//!   and damps singularities but does not plan around obstacles.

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

/// The most used types in one import.
pub mod prelude {
    pub use crate::force::{
        force_from_setpoint, impedance_feedforward_offset, indirect_force_setpoint,
    };
    pub use crate::fri::client::{ClientCommand, ClientSettings, ControlStep, FriClient};
    pub use crate::fri::codec::MonitoringSnapshot;
    pub use crate::fri::proto::{ConnectionQuality, SessionState};
    pub use crate::fri::sim::{SimController, SimSettings, SimSummary};
    pub use crate::ik::{
        ArmIkInput, ArmIkOutput, ArmTarget, DifferentialIk, IkReport, IkSettings, IkStatus,
    };
    pub use crate::kinematics::{
        ArmKinematics, DualArmKinematics, EndFrame, JointLimits, PoseJacobian,
    };
    pub use crate::stiffness::{ImpedanceRequest, StiffnessClient, StiffnessServer};
    pub use crate::{DriverError, JointVector, Matrix6x7};
}
