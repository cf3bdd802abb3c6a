//! The simulated robot: a joint-space model under joint or Cartesian impedance.
//!
//! Per joint, with diagonal inertia `M` (a test model: link plus reflected
//! rotor inertia, gravity assumed compensated as on the real controller):
//!
//! ```text
//! M q̈ = τ_imp + τ_ext + τ_overlay − b q̇
//! joint mode:      τ_imp = K (q_cmd − q) − D q̇,  D = 2ζ √(K M)
//! Cartesian mode:  τ_imp = Jᵀ (K_x e − D_x J q̇) − D_n q̇,  e = [p_cmd − p; log(R_cmd Rᵀ)]
//! ```
//!
//! with `D_x,i = 2ζ_i √(K_x,i Λ_i)`, `Λ_i = 1 / (J M⁻¹ Jᵀ)_ii` the apparent
//! mass per axis, and a small joint damping `D_n` so that the null space
//! settles. Integration: semi-implicit Euler with sub-steps of at most 0.25 ms;
//! joints stop at their position limits.

use nalgebra::{Matrix6, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::{DriverError, Result};
use crate::kinematics::{rotation_error, ArmKinematics, EndFrame};
use crate::stiffness::ImpedanceRequest;
use crate::JointVector;

/// Parameters of the simulated robot.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct RobotModelParams {
    /// Diagonal joint inertia, kg·m². Default [2, 2, 1, 1, 0.5, 0.3, 0.2].
    pub inertia: JointVector,
    /// Viscous friction, N·m·s/rad. Default 0.5 per joint (Drake's value).
    pub viscous_friction: JointVector,
    /// Initial joint positions, rad. Default (0, 30, 0, −60, 0, 90, 0)°.
    pub initial_position: JointVector,
    /// Constant external joint torque, N·m. Default zero.
    pub external_torque: JointVector,
    /// Initial impedance. Default joint impedance 2000 N·m/rad, ζ = 0.7.
    pub impedance: ImpedanceRequest,
}

impl Default for RobotModelParams {
    fn default() -> Self {
        Self {
            inertia: JointVector::from([2.0, 2.0, 1.0, 1.0, 0.5, 0.3, 0.2]),
            viscous_friction: JointVector::repeat(0.5),
            initial_position: JointVector::from(
                [0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0].map(f64::to_radians),
            ),
            external_torque: JointVector::zeros(),
            impedance: ImpedanceRequest::Joint {
                stiffness: [2000.0; 7],
                damping: [0.7; 7],
            },
        }
    }
}

impl RobotModelParams {
    /// Checks positivity and finiteness.
    ///
    /// # Errors
    /// `InvalidSetting` naming the bad field.
    pub fn validate(&self) -> Result<()> {
        if self.inertia.iter().any(|m| !(m.is_finite() && *m > 0.0)) {
            return Err(DriverError::setting("inertia", "must be positive"));
        }
        if self
            .viscous_friction
            .iter()
            .any(|b| !(b.is_finite() && *b >= 0.0))
        {
            return Err(DriverError::setting("viscous_friction", "must be ≥ 0"));
        }
        if self
            .initial_position
            .iter()
            .chain(self.external_torque.iter())
            .any(|x| !x.is_finite())
        {
            return Err(DriverError::setting(
                "initial_position/external_torque",
                "must be finite",
            ));
        }
        self.impedance
            .validate()
            .map_err(|e| DriverError::setting("impedance", e.to_string()))
    }
}

/// State of the simulated robot.
#[derive(Clone, Debug)]
pub struct RobotModel {
    params: RobotModelParams,
    arm: ArmKinematics,
    /// Joint positions, rad.
    pub q: JointVector,
    /// Joint velocities, rad/s.
    pub qd: JointVector,
    /// Last impedance torque, N·m (reported as measured/commanded torque).
    pub tau: JointVector,
}

impl RobotModel {
    /// A robot at rest at `params.initial_position` (clamped into the limits).
    ///
    /// # Errors
    /// `InvalidSetting` from [`RobotModelParams::validate`].
    pub fn new(params: RobotModelParams, arm: ArmKinematics) -> Result<Self> {
        params.validate()?;
        let l = arm.limits();
        let q = params
            .initial_position
            .zip_zip_map(&l.lower, &l.upper, |q, lo, hi| q.clamp(lo, hi));
        Ok(Self {
            params,
            arm,
            q,
            qd: JointVector::zeros(),
            tau: JointVector::zeros(),
        })
    }

    /// Current impedance setting.
    pub fn impedance(&self) -> &ImpedanceRequest {
        &self.params.impedance
    }

    /// Replaces the impedance setting (e.g. from the stiffness channel).
    ///
    /// # Errors
    /// `StiffnessChannel` if it fails validation.
    pub fn set_impedance(&mut self, impedance: ImpedanceRequest) -> Result<()> {
        impedance.validate()?;
        self.params.impedance = impedance;
        Ok(())
    }

    /// Constant external torque, N·m.
    pub fn external_torque(&self) -> &JointVector {
        &self.params.external_torque
    }

    fn impedance_torque(&self, q_cmd: &JointVector) -> JointVector {
        let m = &self.params.inertia;
        match &self.params.impedance {
            ImpedanceRequest::Joint { stiffness, damping } => JointVector::from_fn(|i, _| {
                let k = stiffness[i];
                let d = 2.0 * damping[i] * (k * m[i]).sqrt();
                k * (q_cmd[i] - self.q[i]) - d * self.qd[i]
            }),
            ImpedanceRequest::Cartesian { stiffness, damping } => {
                let now = self.arm.pose_jacobian(&self.q, EndFrame::Flange);
                let goal = self.arm.pose_jacobian(q_cmd, EndFrame::Flange);
                let mut e = Vector6::zeros();
                e.fixed_rows_mut::<3>(0)
                    .copy_from(&(goal.position - now.position));
                e.fixed_rows_mut::<3>(3)
                    .copy_from(&rotation_error(&now.rotation, &goal.rotation));
                let j = &now.jacobian;
                let minv = JointVector::from_fn(|i, _| 1.0 / m[i]);
                let jmj: Matrix6<f64> =
                    j * nalgebra::SMatrix::<f64, 7, 7>::from_diagonal(&minv) * j.transpose();
                let v = j * self.qd;
                let f = Vector6::from_fn(|i, _| {
                    let lambda = 1.0 / jmj[(i, i)].max(1e-6);
                    let d = 2.0 * damping[i] * (stiffness[i] * lambda).sqrt();
                    stiffness[i] * e[i] - d * v[i]
                });
                let null_damping = m.component_mul(&JointVector::repeat(2.0));
                j.transpose() * f - null_damping.component_mul(&self.qd)
            }
        }
    }

    /// Advances the model by `dt` seconds towards `q_cmd`, with an additional
    /// joint torque overlay `tau_overlay` (N·m).
    pub fn step(&mut self, q_cmd: &JointVector, tau_overlay: &JointVector, dt: f64) {
        let substeps = (dt / 2.5e-4).ceil().max(1.0) as usize;
        let h = dt / substeps as f64;
        let limits = *self.arm.limits();
        for _ in 0..substeps {
            let tau = self.impedance_torque(q_cmd);
            let total = tau + self.params.external_torque + tau_overlay
                - self.params.viscous_friction.component_mul(&self.qd);
            self.qd += total.component_div(&self.params.inertia) * h;
            self.q += self.qd * h;
            for i in 0..7 {
                if self.q[i] < limits.lower[i] || self.q[i] > limits.upper[i] {
                    self.q[i] = self.q[i].clamp(limits.lower[i], limits.upper[i]);
                    self.qd[i] = 0.0;
                }
            }
            self.tau = tau;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_impedance_settles_on_the_command() {
        let arm = ArmKinematics::iiwa14().unwrap();
        let mut m = RobotModel::new(RobotModelParams::default(), arm).unwrap();
        let target = m.q + JointVector::repeat(0.1);
        for _ in 0..2000 {
            m.step(&target, &JointVector::zeros(), 0.001);
        }
        assert!((m.q - target).amax() < 1e-4);
    }

    #[test]
    fn cartesian_impedance_settles_on_the_command_pose() {
        let arm = ArmKinematics::iiwa14().unwrap();
        let mut m = RobotModel::new(RobotModelParams::default(), arm.clone()).unwrap();
        m.set_impedance(ImpedanceRequest::Cartesian {
            stiffness: [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0],
            damping: [0.7; 6],
        })
        .unwrap();
        let mut target = m.q;
        target[0] += 0.1;
        target[3] += 0.1;
        for _ in 0..4000 {
            m.step(&target, &JointVector::zeros(), 0.001);
        }
        let a = arm.pose(&m.q, EndFrame::Flange);
        let b = arm.pose(&target, EndFrame::Flange);
        let d = (a.translation.vector - b.translation.vector).norm();
        assert!(d < 1e-3, "distance {d}, q {:?}", m.q);
    }

    #[test]
    fn external_torque_deflects_by_tau_over_k() {
        let arm = ArmKinematics::iiwa14().unwrap();
        let mut p = RobotModelParams::default();
        p.external_torque[1] = 20.0;
        let mut m = RobotModel::new(p, arm).unwrap();
        let q0 = m.q;
        for _ in 0..3000 {
            m.step(&q0, &JointVector::zeros(), 0.001);
        }
        assert!((m.q[1] - q0[1] - 20.0 / 2000.0).abs() < 1e-5);
    }
}
