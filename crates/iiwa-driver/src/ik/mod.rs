//! Differential inverse kinematics as one QP per control cycle (Clarabel).
//!
//! For each arm `a` with tool-frame Jacobian `J_a`, the step `Δq_a` (rad per
//! cycle of length `dt`) solves, jointly for all arms,
//!
//! ```text
//! min  Σ_a ‖J_a Δq_a − Δx_a‖²_W  +  λ_a² ‖Δq_a‖²  +  w_n (Δq_a − Δq_rest)ᵀ N_a (Δq_a − Δq_rest)
//! s.t. max(q_min + m − q, −s·v_max·dt, Δq_prev − a_max·dt², …) ≤ Δq_a ≤ min(q_max − m − q, s·v_max·dt, Δq_prev + a_max·dt², √(2 a_max (q_max − m − q))·dt)
//! ```
//!
//! - Task: `Δx = (ξ_ff + k ⊙ e)·dt`, with `e = [p_d − p; log(R_d Rᵀ)]`, the
//!   feed-forward twist `ξ_ff`, gains `k`, and the result clipped to the
//!   maximum linear and angular speeds; `W` are the target's weights.
//! - Singularity damping: `λ² = λ₀² + λ_max² (1 − (σ_min/ε)²)` when the
//!   smallest singular value `σ_min` of `J` falls below `ε` (else `λ₀²`).
//! - Null space: `N = I − Jᵀ(JJᵀ + λ_N² I)⁻¹J` (damped projector), pulling
//!   towards the rest posture with `Δq_rest = k_rest (q_rest − q) dt` without
//!   disturbing the task to first order.
//! - Limits: joint positions (with margin `m`), velocities (scaled by `s`),
//!   accelerations, and a braking bound that keeps every joint able to stop
//!   before its position limit. If the acceleration bound cannot be met
//!   together with position and velocity bounds, it is relaxed (reported).
//!   The solution is clipped to the bounds, so commands never exceed them.
//!
//! Numerically the QP is posed in joint velocities `u = Δq/dt` (rad/s), which
//! keeps its data of order one at 1 ms cycles. The solver is set up once
//! (fixed sparsity) and only its data are updated per cycle. When Clarabel fails, the step falls back to the bound-clipped
//! zero step (hold) and the status says so.

mod qp;

use std::time::Instant;

use nalgebra::{Isometry3, Matrix6, SMatrix, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::{DriverError, Result};
use crate::kinematics::{rotation_error, ArmKinematics, EndFrame};
use crate::JointVector;
use qp::BoxQp;

type Matrix7 = SMatrix<f64, 7, 7>;

/// Settings of the differential IK.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct IkSettings {
    /// Feedback gain on the position error, 1/s. Default 20.
    pub position_gain: f64,
    /// Feedback gain on the orientation error, 1/s. Default 20.
    pub orientation_gain: f64,
    /// Cap on the commanded linear speed, m/s. Default 2.5.
    pub max_linear_speed: f64,
    /// Cap on the commanded angular speed, rad/s. Default 5.
    pub max_angular_speed: f64,
    /// Always-on damping λ₀ (m/rad). Default 1e-3.
    pub base_damping: f64,
    /// Maximum extra damping λ_max near singularities (m/rad). Default 0.05.
    pub max_damping: f64,
    /// σ_min below which damping grows, ε. Default 0.05.
    pub singular_threshold: f64,
    /// Weight of the null-space rest-posture term w_n. Default 0.05.
    pub rest_weight: f64,
    /// Gain towards the rest posture, 1/s. Default 2.
    pub rest_gain: f64,
    /// Distance kept from position limits, rad. Default 0.02.
    pub position_margin: f64,
    /// Fraction of the velocity limits used, (0, 1]. Default 0.9.
    pub velocity_scale: f64,
    /// Enforce the acceleration limits. Default true.
    pub use_acceleration_limits: bool,
    /// Clarabel iteration limit. Default 50.
    pub max_iterations: u32,
}

impl Default for IkSettings {
    fn default() -> Self {
        Self {
            position_gain: 20.0,
            orientation_gain: 20.0,
            max_linear_speed: 2.5,
            max_angular_speed: 5.0,
            base_damping: 1e-3,
            max_damping: 0.05,
            singular_threshold: 0.05,
            rest_weight: 0.05,
            rest_gain: 2.0,
            position_margin: 0.02,
            velocity_scale: 0.9,
            use_acceleration_limits: true,
            max_iterations: 50,
        }
    }
}

impl IkSettings {
    /// Checks signs and ranges.
    ///
    /// # Errors
    /// `InvalidSetting` naming the bad field.
    pub fn validate(&self) -> Result<()> {
        let nonneg = [
            (self.position_gain, "position_gain"),
            (self.orientation_gain, "orientation_gain"),
            (self.base_damping, "base_damping"),
            (self.max_damping, "max_damping"),
            (self.rest_weight, "rest_weight"),
            (self.rest_gain, "rest_gain"),
            (self.position_margin, "position_margin"),
        ];
        for (v, name) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DriverError::setting(name, "must be finite and ≥ 0"));
            }
        }
        for (v, name) in [
            (self.max_linear_speed, "max_linear_speed"),
            (self.max_angular_speed, "max_angular_speed"),
            (self.singular_threshold, "singular_threshold"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(DriverError::setting(name, "must be positive"));
            }
        }
        if !(self.velocity_scale > 0.0 && self.velocity_scale <= 1.0) {
            return Err(DriverError::setting("velocity_scale", "must be in (0, 1]"));
        }
        if self.max_iterations == 0 {
            return Err(DriverError::setting("max_iterations", "must be ≥ 1"));
        }
        Ok(())
    }
}

/// A Cartesian target for one arm's tool frame, in world coordinates.
///
/// `pose` is the desired pose at the current time and `twist` its velocity;
/// the step aims at where the target will be one cycle later.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmTarget {
    /// Desired tool pose.
    pub pose: Isometry3<f64>,
    /// Feed-forward twist `[v (m/s); ω (rad/s)]`, world axes. Default zero.
    pub twist: Vector6<f64>,
    /// Task weights `[x, y, z, rx, ry, rz]` (≥ 0); 0 frees an axis.
    /// Default `[1, 1, 1, 0.3, 0.3, 0.3]`.
    pub weights: Vector6<f64>,
}

impl ArmTarget {
    /// A pose target with zero feed-forward and the default weights.
    pub fn pose(pose: Isometry3<f64>) -> Self {
        Self {
            pose,
            twist: Vector6::zeros(),
            weights: Vector6::new(1.0, 1.0, 1.0, 0.3, 0.3, 0.3),
        }
    }

    /// Position-only target (orientation free).
    pub fn position(pose: Isometry3<f64>) -> Self {
        Self {
            weights: Vector6::new(1.0, 1.0, 1.0, 0.0, 0.0, 0.0),
            ..Self::pose(pose)
        }
    }
}

/// One arm's input to an IK cycle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmIkInput {
    /// Current joint positions, rad (inside the limits).
    pub q: JointVector,
    /// Joint velocities of the previous cycle, rad/s (for acceleration limits).
    pub previous_velocity: JointVector,
    /// Rest posture for the null-space objective, rad.
    pub rest: JointVector,
    /// The Cartesian target.
    pub target: ArmTarget,
}

/// One arm's result of an IK cycle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmIkOutput {
    /// Joint position command `q + Δq`, rad.
    pub q_command: JointVector,
    /// Joint velocity `Δq / dt`, rad/s.
    pub velocity: JointVector,
    /// |p_d − p| before the step, m.
    pub position_error: f64,
    /// Rotation angle between current and desired orientation, rad.
    pub orientation_error: f64,
    /// Smallest singular value of the Jacobian.
    pub min_singular_value: f64,
    /// Damping λ used.
    pub damping: f64,
    /// Joints whose step ended on a bound.
    pub active_bounds: u8,
    /// The task velocity was clipped to the speed caps.
    pub task_clipped: bool,
    /// The acceleration bound was relaxed for some joint.
    pub acceleration_relaxed: bool,
}

impl Default for ArmIkOutput {
    fn default() -> Self {
        Self {
            q_command: JointVector::zeros(),
            velocity: JointVector::zeros(),
            position_error: 0.0,
            orientation_error: 0.0,
            min_singular_value: 0.0,
            damping: 0.0,
            active_bounds: 0,
            task_clipped: false,
            acceleration_relaxed: false,
        }
    }
}

/// Outcome of the QP.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum IkStatus {
    /// Clarabel converged.
    Solved,
    /// Clarabel converged to reduced accuracy (result still clipped to bounds).
    ReducedAccuracy,
    /// Clarabel failed; every arm holds (bound-clipped zero step).
    Fallback,
}

impl IkStatus {
    /// True for `Solved` and `ReducedAccuracy`.
    pub fn is_ok(self) -> bool {
        matches!(self, Self::Solved | Self::ReducedAccuracy)
    }
}

/// Diagnostics of one IK cycle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IkReport {
    /// QP outcome.
    pub status: IkStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall time of assembly plus solve, s.
    pub solve_time_s: f64,
}

/// Differential IK for one or more arms, solved as one QP.
#[derive(Debug)]
pub struct DifferentialIk {
    arms: Vec<ArmKinematics>,
    settings: IkSettings,
    qp: BoxQp,
    lower: Vec<f64>,
    upper: Vec<f64>,
    relaxed: Vec<bool>,
}

impl DifferentialIk {
    /// Sets up the solver for these arms (typically two).
    ///
    /// # Errors
    /// `InvalidSetting` for bad settings or no arms; `QpSetup` if Clarabel rejects the set-up.
    pub fn new(arms: Vec<ArmKinematics>, settings: IkSettings) -> Result<Self> {
        settings.validate()?;
        if arms.is_empty() {
            return Err(DriverError::setting("arms", "need at least one arm"));
        }
        for arm in &arms {
            arm.limits().validate()?;
        }
        let n = 7 * arms.len();
        Ok(Self {
            qp: BoxQp::new(arms.len(), settings.max_iterations)?,
            arms,
            settings,
            lower: vec![0.0; n],
            upper: vec![0.0; n],
            relaxed: vec![false; n],
        })
    }

    /// The arms, in input order.
    pub fn arms(&self) -> &[ArmKinematics] {
        &self.arms
    }

    /// The settings.
    pub fn settings(&self) -> &IkSettings {
        &self.settings
    }

    /// One IK cycle of length `dt` (s) for all arms; results go to `out`.
    ///
    /// # Errors
    /// `InvalidArgument` when `inputs`/`out` do not have one entry per arm,
    /// `dt` is not positive, or any input is NaN/∞.
    pub fn solve_into(
        &mut self,
        inputs: &[ArmIkInput],
        dt: f64,
        out: &mut [ArmIkOutput],
    ) -> Result<IkReport> {
        let start = Instant::now();
        let n_arms = self.arms.len();
        if inputs.len() != n_arms || out.len() != n_arms {
            return Err(DriverError::argument(
                "inputs",
                format!(
                    "expected {n_arms} arms, got {} inputs and {} outputs",
                    inputs.len(),
                    out.len()
                ),
            ));
        }
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(DriverError::argument("dt", "must be positive"));
        }
        for input in inputs {
            check_input(input)?;
        }
        for (a, input) in inputs.iter().enumerate() {
            let o = self.assemble_arm(a, input, dt);
            if let Some(slot) = out.get_mut(a) {
                *slot = o;
            }
        }
        let (status, iterations) = self.qp.solve(&self.lower, &self.upper);
        for (a, input) in inputs.iter().enumerate() {
            let Some(o) = out.get_mut(a) else { continue };
            // The QP variables are joint velocities (rad/s).
            let mut velocity = JointVector::zeros();
            let mut active = 0u8;
            for i in 0..7 {
                let k = 7 * a + i;
                let (lo, hi) = (self.lower[k], self.upper[k]);
                let x = if status.is_ok() {
                    self.qp.solution(k)
                } else {
                    0.0
                };
                let x = x.clamp(lo, hi);
                if (x - lo).abs() < 1e-6 || (hi - x).abs() < 1e-6 {
                    active += 1;
                }
                velocity[i] = x;
            }
            o.q_command = input.q + velocity * dt;
            o.velocity = velocity;
            o.active_bounds = active;
            o.acceleration_relaxed = self.relaxed[7 * a..7 * a + 7].iter().any(|&r| r);
        }
        Ok(IkReport {
            status,
            iterations,
            solve_time_s: start.elapsed().as_secs_f64(),
        })
    }

    /// [`Self::solve_into`] for exactly two arms, returning the outputs.
    ///
    /// # Errors
    /// As [`Self::solve_into`] (including when the solver was built for another arm count).
    pub fn solve_dual(
        &mut self,
        inputs: &[ArmIkInput; 2],
        dt: f64,
    ) -> Result<([ArmIkOutput; 2], IkReport)> {
        let mut out = [ArmIkOutput::default(); 2];
        let report = self.solve_into(inputs, dt, &mut out)?;
        Ok((out, report))
    }

    /// Builds arm `a`'s Hessian block, gradient and bounds; returns its diagnostics.
    fn assemble_arm(&mut self, a: usize, input: &ArmIkInput, dt: f64) -> ArmIkOutput {
        let s = self.settings;
        let Some(arm) = self.arms.get(a) else {
            return ArmIkOutput::default();
        };
        let pj = arm.pose_jacobian(&input.q, EndFrame::Tool);
        let j = pj.jacobian;
        let target = &input.target;
        let p_d = target.pose.translation.vector;
        let r_d = *target.pose.rotation.to_rotation_matrix().matrix();
        let e_pos = p_d - pj.position;
        let e_rot = rotation_error(&pj.rotation, &r_d);
        let mut v_lin: Vector3<f64> = target.twist.fixed_rows::<3>(0) + e_pos * s.position_gain;
        let mut v_ang: Vector3<f64> = target.twist.fixed_rows::<3>(3) + e_rot * s.orientation_gain;
        let mut clipped = false;
        if v_lin.norm() > s.max_linear_speed {
            v_lin *= s.max_linear_speed / v_lin.norm();
            clipped = true;
        }
        if v_ang.norm() > s.max_angular_speed {
            v_ang *= s.max_angular_speed / v_ang.norm();
            clipped = true;
        }
        let mut dx = Vector6::zeros();
        dx.fixed_rows_mut::<3>(0).copy_from(&(v_lin * dt));
        dx.fixed_rows_mut::<3>(3).copy_from(&(v_ang * dt));

        let jjt: Matrix6<f64> = j * j.transpose();
        let sigma_min = jjt
            .symmetric_eigenvalues()
            .iter()
            .fold(f64::INFINITY, |m, &x| m.min(x))
            .max(0.0)
            .sqrt();
        let mut lambda2 = s.base_damping * s.base_damping;
        if sigma_min < s.singular_threshold {
            let r = sigma_min / s.singular_threshold;
            lambda2 += s.max_damping * s.max_damping * (1.0 - r * r);
        }
        // Damped null-space projector.
        let lambda_n2 = lambda2;
        let inner = jjt + Matrix6::identity() * lambda_n2;
        let null = match inner.cholesky() {
            Some(ch) => Matrix7::identity() - j.transpose() * ch.solve(&j),
            None => Matrix7::zeros(),
        };
        let w = Matrix6::from_diagonal(&target.weights);
        let dq_rest = (input.rest - input.q) * (s.rest_gain * dt);
        let hessian = j.transpose() * w * j + Matrix7::identity() * lambda2 + null * s.rest_weight;
        // The QP is posed in joint velocities (rad/s) rather than per-cycle
        // steps: at 1 ms the steps are ~1e-4 rad and the objective ~1e-8,
        // below Clarabel's absolute tolerances.
        let gradient = -(j.transpose() * w * dx + null * dq_rest * s.rest_weight) / dt;
        self.qp.set_block(a, &hessian, &gradient);

        let limits = arm.limits();
        let d0 = input.previous_velocity * dt;
        for i in 0..7 {
            let k = 7 * a + i;
            let vmax = s.velocity_scale * limits.max_velocity[i] * dt;
            let amax = limits.max_acceleration[i] * dt * dt;
            let room_up = limits.upper[i] - s.position_margin - input.q[i];
            let room_down = input.q[i] - (limits.lower[i] + s.position_margin);
            let mut hi = room_up.min(vmax);
            let mut lo = (-room_down).max(-vmax);
            if s.use_acceleration_limits {
                // Keep the ability to stop before the limit: v ≤ √(2 a d).
                let brake =
                    |room: f64| (2.0 * limits.max_acceleration[i] * room.max(0.0)).sqrt() * dt;
                hi = hi.min(brake(room_up).max(room_up.min(0.0)));
                lo = lo.max(-brake(room_down).max(room_down.min(0.0)));
            }
            if lo > hi {
                // Outside the band: move back at full speed, never further out.
                let x = if room_up < 0.0 {
                    (-vmax).max(room_up)
                } else {
                    vmax.min(-room_down)
                };
                lo = x;
                hi = x;
            }
            let mut relaxed = false;
            if s.use_acceleration_limits {
                let (alo, ahi) = (d0[i] - amax, d0[i] + amax);
                let (nlo, nhi) = (lo.max(alo), hi.min(ahi));
                if nlo <= nhi {
                    lo = nlo;
                    hi = nhi;
                } else {
                    relaxed = true;
                    let x = if ahi < lo { lo } else { hi };
                    lo = x;
                    hi = x;
                }
            }
            self.lower[k] = lo / dt;
            self.upper[k] = hi / dt;
            self.relaxed[k] = relaxed;
        }
        ArmIkOutput {
            position_error: e_pos.norm(),
            orientation_error: e_rot.norm(),
            min_singular_value: sigma_min,
            damping: lambda2.sqrt(),
            task_clipped: clipped,
            ..ArmIkOutput::default()
        }
    }
}

fn check_input(input: &ArmIkInput) -> Result<()> {
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !finite(input.q.as_slice()) {
        return Err(DriverError::argument("q", "must be finite"));
    }
    if !finite(input.previous_velocity.as_slice()) {
        return Err(DriverError::argument("previous_velocity", "must be finite"));
    }
    if !finite(input.rest.as_slice()) {
        return Err(DriverError::argument("rest", "must be finite"));
    }
    let t = &input.target;
    if !finite(t.pose.translation.vector.as_slice())
        || !finite(t.pose.rotation.coords.as_slice())
        || !finite(t.twist.as_slice())
    {
        return Err(DriverError::argument(
            "target",
            "pose and twist must be finite",
        ));
    }
    if t.weights.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
        return Err(DriverError::argument(
            "target.weights",
            "must be finite and ≥ 0",
        ));
    }
    Ok(())
}
