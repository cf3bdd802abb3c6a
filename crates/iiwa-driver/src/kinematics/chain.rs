//! A 7-revolute-joint serial chain read once from URDF and evaluated fast.
//!
//! Loading folds every fixed joint and every joint axis into eight constant
//! rigid transforms `F_0 … F_7`, so that
//! `T_flange(q) = F_0 · Rz(q1) · F_1 · Rz(q2) · … · Rz(q7) · F_7`.
//! Each evaluation is then seven sine/cosine pairs and small 3×3 products;
//! `urdf-rs` is never touched per call.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use super::limits::JointLimits;
use crate::error::{DriverError, Result};
use crate::JointVector;

/// The iiwa 14 R820 URDF shipped with this crate (see `urdf/iiwa14.urdf`).
pub const IIWA14_URDF: &str = include_str!("../../urdf/iiwa14.urdf");
/// Root link of the shipped URDF (the mounting face).
pub const IIWA14_BASE_LINK: &str = "base";
/// KUKA's flange frame in the shipped URDF.
pub const IIWA14_FLANGE_LINK: &str = "iiwa_link_ee_kuka";

/// A rotation matrix and translation: `x ↦ r·x + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Rigid {
    pub(crate) r: Matrix3<f64>,
    pub(crate) t: Vector3<f64>,
}

impl Rigid {
    pub(crate) fn identity() -> Self {
        Self {
            r: Matrix3::identity(),
            t: Vector3::zeros(),
        }
    }

    pub(crate) fn rotation(r: Matrix3<f64>) -> Self {
        Self {
            r,
            t: Vector3::zeros(),
        }
    }

    pub(crate) fn then(&self, other: &Rigid) -> Rigid {
        Rigid {
            r: self.r * other.r,
            t: self.r * other.t + self.t,
        }
    }

    fn inverse(&self) -> Rigid {
        let rt = self.r.transpose();
        Rigid {
            r: rt,
            t: -(rt * self.t),
        }
    }

    pub(crate) fn from_isometry(iso: &nalgebra::Isometry3<f64>) -> Self {
        Self {
            r: *iso.rotation.to_rotation_matrix().matrix(),
            t: iso.translation.vector,
        }
    }
}

/// URDF origin → rigid transform (`rpy`: R = Rz(yaw)·Ry(pitch)·Rx(roll)).
fn origin(pose: &urdf_rs::Pose) -> Rigid {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    Rigid {
        r: *Rotation3::from_euler_angles(roll, pitch, yaw).matrix(),
        t: Vector3::new(x, y, z),
    }
}

/// A rotation taking +z onto `axis`.
fn z_to_axis(axis: &Unit<Vector3<f64>>) -> Matrix3<f64> {
    let z = Vector3::z();
    match Rotation3::rotation_between(&z, axis) {
        Some(r) => *r.matrix(),
        // Antiparallel: half a turn about x.
        None => *Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI).matrix(),
    }
}

/// Seven revolute joints between a root and a tip link, with their limits.
#[derive(Clone, Debug, PartialEq)]
pub struct SerialChain {
    pub(crate) fixed: [Rigid; 8],
    limits: JointLimits,
    joint_names: Vec<String>,
}

impl SerialChain {
    /// The iiwa 14 R820 chain from the shipped URDF, base → flange.
    ///
    /// # Errors
    /// Only if the embedded URDF were broken (covered by tests).
    pub fn iiwa14() -> Result<Self> {
        Self::from_urdf_str(IIWA14_URDF, IIWA14_BASE_LINK, IIWA14_FLANGE_LINK)
    }

    /// Reads the chain from `root_link` to `tip_link` out of URDF text.
    ///
    /// Revolute joints must be exactly seven; fixed joints are folded in.
    /// Acceleration limits come from the URDF (1.2 `acceleration` attribute)
    /// when finite, else the iiwa 14 defaults of [`JointLimits::default`].
    ///
    /// # Errors
    /// `Urdf` for unparsable text, missing links, a broken path, prismatic or
    /// other non-revolute movable joints, or a joint count other than 7.
    pub fn from_urdf_str(urdf: &str, root_link: &str, tip_link: &str) -> Result<Self> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| DriverError::Urdf {
            reason: e.to_string(),
        })?;
        // Walk from the tip up to the root.
        let mut path = Vec::new();
        let mut link = tip_link.to_string();
        while link != root_link {
            let joint = robot
                .joints
                .iter()
                .find(|j| j.child.link == link)
                .ok_or_else(|| DriverError::Urdf {
                    reason: format!("no joint leads to link `{link}` on the way to `{root_link}`"),
                })?;
            if path.len() > robot.joints.len() {
                return Err(DriverError::Urdf {
                    reason: "the joint graph has a cycle".into(),
                });
            }
            path.push(joint);
            link = joint.parent.link.clone();
        }
        path.reverse();

        let defaults = JointLimits::default();
        let mut limits = defaults;
        let mut names = Vec::new();
        let mut fixed = [Rigid::identity(); 8];
        let mut acc = Rigid::identity();
        let mut prev_axis_inv = Rigid::identity();
        for joint in path {
            let o = origin(&joint.origin);
            match &joint.joint_type {
                urdf_rs::JointType::Fixed => acc = acc.then(&o),
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    let k = names.len();
                    if k >= 7 {
                        return Err(DriverError::Urdf {
                            reason: "more than 7 revolute joints between root and tip".into(),
                        });
                    }
                    let [ax, ay, az] = joint.axis.xyz.0;
                    let axis = Unit::try_new(Vector3::new(ax, ay, az), 1e-9).ok_or_else(|| {
                        DriverError::Urdf {
                            reason: format!("joint `{}` has a zero axis", joint.name),
                        }
                    })?;
                    let a = Rigid::rotation(z_to_axis(&axis));
                    fixed[k] = prev_axis_inv.then(&acc).then(&o).then(&a);
                    prev_axis_inv = a.inverse();
                    acc = Rigid::identity();
                    if matches!(joint.joint_type, urdf_rs::JointType::Revolute) {
                        limits.lower[k] = joint.limit.lower;
                        limits.upper[k] = joint.limit.upper;
                    } else {
                        limits.lower[k] = f64::NEG_INFINITY;
                        limits.upper[k] = f64::INFINITY;
                    }
                    if joint.limit.velocity > 0.0 {
                        limits.max_velocity[k] = joint.limit.velocity;
                    }
                    if joint.limit.effort > 0.0 {
                        limits.max_torque[k] = joint.limit.effort;
                    }
                    if joint.limit.acceleration.is_finite() && joint.limit.acceleration > 0.0 {
                        limits.max_acceleration[k] = joint.limit.acceleration;
                    }
                    names.push(joint.name.clone());
                }
                other => {
                    return Err(DriverError::Urdf {
                        reason: format!("joint `{}` has unsupported type {other:?}", joint.name),
                    })
                }
            }
        }
        if names.len() != 7 {
            return Err(DriverError::Urdf {
                reason: format!(
                    "found {} revolute joints between `{root_link}` and `{tip_link}`, expected 7",
                    names.len()
                ),
            });
        }
        fixed[7] = prev_axis_inv.then(&acc);
        Ok(Self {
            fixed,
            limits,
            joint_names: names,
        })
    }

    /// Joint limits read from the URDF.
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }

    /// Replaces the joint limits (e.g. tighter software limits).
    ///
    /// # Errors
    /// `InvalidSetting` when the limits fail [`JointLimits::validate`].
    pub fn set_limits(&mut self, limits: JointLimits) -> Result<()> {
        limits.validate()?;
        self.limits = limits;
        Ok(())
    }

    /// Names of the seven joints, root to tip.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// Walks the chain: calls `visit(i, axis_world, origin_world)` for every
    /// joint and returns the tip frame, starting from `start`.
    #[inline]
    pub(crate) fn walk(
        &self,
        start: &Rigid,
        q: &JointVector,
        mut visit: impl FnMut(usize, Vector3<f64>, Vector3<f64>),
    ) -> Rigid {
        let mut cur = start.then(&self.fixed[0]);
        for i in 0..7 {
            visit(i, cur.r.column(2).into_owned(), cur.t);
            let (s, c) = q[i].sin_cos();
            let c0 = cur.r.column(0).into_owned();
            let c1 = cur.r.column(1).into_owned();
            cur.r.set_column(0, &(c0 * c + c1 * s));
            cur.r.set_column(1, &(c1 * c - c0 * s));
            let f = &self.fixed[i + 1];
            cur.t += cur.r * f.t;
            cur.r *= f.r;
        }
        cur
    }
}
