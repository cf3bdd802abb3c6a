//! One arm (chain + base pose + tool) and the dual-arm set-up.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::chain::{Rigid, SerialChain};
use super::limits::JointLimits;
use crate::error::Result;
use crate::{JointVector, Matrix6x7};

/// Which end frame a query refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum EndFrame {
    /// KUKA's flange frame (`iiwa_link_ee_kuka`).
    Flange,
    /// The configured tool frame (flange pose × tool offset).
    Tool,
}

/// Pose and geometric Jacobian of an end frame, in world axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseJacobian {
    /// Frame origin in the world, m.
    pub position: Vector3<f64>,
    /// Frame axes in the world (columns are the frame's x, y, z).
    pub rotation: Matrix3<f64>,
    /// Geometric Jacobian `[v; ω] = J q̇`: linear rows 0–2 (m/rad), angular
    /// rows 3–5 (rad/rad), all in world axes.
    pub jacobian: Matrix6x7,
}

impl PoseJacobian {
    /// The pose as an isometry.
    pub fn pose(&self) -> Isometry3<f64> {
        rigid_to_isometry(&self.position, &self.rotation)
    }
}

pub(crate) fn rigid_to_isometry(p: &Vector3<f64>, r: &Matrix3<f64>) -> Isometry3<f64> {
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    Isometry3::from_parts(Translation3::from(*p), rot)
}

/// One iiwa arm: its kinematic chain, where its base stands in the world and
/// which tool it carries.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmKinematics {
    chain: SerialChain,
    base: Isometry3<f64>,
    tool: Isometry3<f64>,
    base_rigid: Rigid,
    tool_rigid: Rigid,
}

impl ArmKinematics {
    /// An arm from a chain, a base pose (base frame in world) and a tool pose
    /// (tool frame in flange frame).
    pub fn new(chain: SerialChain, base: Isometry3<f64>, tool: Isometry3<f64>) -> Self {
        Self {
            chain,
            base_rigid: Rigid::from_isometry(&base),
            tool_rigid: Rigid::from_isometry(&tool),
            base,
            tool,
        }
    }

    /// The iiwa 14 from the shipped URDF, base at the world origin, no tool.
    ///
    /// # Errors
    /// Only if the embedded URDF were broken.
    pub fn iiwa14() -> Result<Self> {
        Ok(Self::new(
            SerialChain::iiwa14()?,
            Isometry3::identity(),
            Isometry3::identity(),
        ))
    }

    /// Same arm with another base pose.
    #[must_use]
    pub fn with_base(self, base: Isometry3<f64>) -> Self {
        Self::new(self.chain, base, self.tool)
    }

    /// Same arm with another tool frame (in flange coordinates).
    #[must_use]
    pub fn with_tool(self, tool: Isometry3<f64>) -> Self {
        Self::new(self.chain, self.base, tool)
    }

    /// Base pose in the world.
    pub fn base(&self) -> &Isometry3<f64> {
        &self.base
    }

    /// Tool pose in the flange frame.
    pub fn tool(&self) -> &Isometry3<f64> {
        &self.tool
    }

    /// The kinematic chain.
    pub fn chain(&self) -> &SerialChain {
        &self.chain
    }

    /// Joint limits of the chain.
    pub fn limits(&self) -> &JointLimits {
        self.chain.limits()
    }

    /// Pose of `frame` in the world. NaN joints give NaN poses.
    pub fn pose(&self, q: &JointVector, frame: EndFrame) -> Isometry3<f64> {
        let end = self.end_rigid(q, frame);
        rigid_to_isometry(&end.t, &end.r)
    }

    fn end_rigid(&self, q: &JointVector, frame: EndFrame) -> Rigid {
        let flange = self.chain.walk(&self.base_rigid, q, |_, _, _| {});
        match frame {
            EndFrame::Flange => flange,
            EndFrame::Tool => flange.then(&self.tool_rigid),
        }
    }

    /// Pose and geometric Jacobian of `frame`, in world axes.
    /// NaN joints give NaN results.
    pub fn pose_jacobian(&self, q: &JointVector, frame: EndFrame) -> PoseJacobian {
        let mut axes = [Vector3::zeros(); 7];
        let mut origins = [Vector3::zeros(); 7];
        let flange = self.chain.walk(&self.base_rigid, q, |i, z, o| {
            axes[i] = z;
            origins[i] = o;
        });
        let end = match frame {
            EndFrame::Flange => flange,
            EndFrame::Tool => flange.then(&self.tool_rigid),
        };
        let mut jacobian = Matrix6x7::zeros();
        for i in 0..7 {
            let z = axes[i];
            let lin = z.cross(&(end.t - origins[i]));
            jacobian.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jacobian.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        PoseJacobian {
            position: end.t,
            rotation: end.r,
            jacobian,
        }
    }
}

/// Two arms sharing one world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct DualArmKinematics {
    /// Left arm (index 0 in dual-arm calls).
    pub left: ArmKinematics,
    /// Right arm (index 1 in dual-arm calls).
    pub right: ArmKinematics,
}

impl DualArmKinematics {
    /// Two arms from explicit base poses (world ← base), no tools.
    ///
    /// # Errors
    /// Only if the embedded URDF were broken.
    pub fn iiwa14_pair(left_base: Isometry3<f64>, right_base: Isometry3<f64>) -> Result<Self> {
        let arm = ArmKinematics::iiwa14()?;
        Ok(Self {
            left: arm.clone().with_base(left_base),
            right: arm.with_base(right_base),
        })
    }

    /// The default bimanual layout: both bases upright, side by side on the
    /// world y axis at y = ±0.45 m (0.9 m apart), so that the shared workspace
    /// lies in front of them along +x. This spacing is an assumption, not a
    /// figure from the paper.
    ///
    /// # Errors
    /// Only if the embedded URDF were broken.
    pub fn side_by_side() -> Result<Self> {
        Self::iiwa14_pair(
            Isometry3::translation(0.0, 0.45, 0.0),
            Isometry3::translation(0.0, -0.45, 0.0),
        )
    }

    /// The arms as an array, left first.
    pub fn arms(&self) -> [&ArmKinematics; 2] {
        [&self.left, &self.right]
    }
}
