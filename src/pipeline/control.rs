//! Control: plan samples → indirect force-control set points → dual-arm IK.
//!
//! Per control tick of length `dt` and per arm, the newest plan's sample at `t`
//! (position `x`, velocity `ẋ`, acceleration `ẍ`, force `F` on the object, stiffness
//! `K`) becomes the Cartesian impedance set point (paper Appendix B, eq. 49, plus the
//! feed-forward the impedance needs to track a moving plan):
//!
//! ```text
//! x_d = x + F/K + (m ẍ + D ẋ)/K,     D = 2 ζ √(m K)     (per axis)
//! ```
//!
//! so that a pad of effective mass `m` driven by `K (x_d − x) − D ẋ` and pushed back by
//! the contact (`−F`) follows `x` exactly. `K` is clamped to
//! `[min_stiffness_n_m, max_stiffness_n_m]` (the iiwa's limit is 5000 N/m) and the
//! offset `x_d − x` to `max_setpoint_offset_m`. Both arms' set points then go to one
//! differential-IK QP ([`DifferentialIk`]) with the iiwa 14's joint position, velocity
//! and acceleration limits, aiming at `x_d(t)` with the feed-forward twist
//! `(x_d(t + dt) − x_d(t))/dt`; the commanded joints and the commanded stiffness and
//! damping are the output. The Cartesian set point the robot actually receives is the
//! forward kinematics of the commanded joints ([`ArmCommand::reached`]), which is what
//! the simulated world drives the pads towards, so IK limits show up in the catch.

use std::time::Instant;

use iiwa_driver::force::{impedance_feedforward_offset, indirect_force_setpoint};
use iiwa_driver::ik::{ArmIkInput, ArmIkOutput, ArmTarget, DifferentialIk, IkSettings};
use iiwa_driver::kinematics::{ArmKinematics, EndFrame};
use iiwa_driver::JointVector;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use super::error::{PipelineError, Result};
use super::layout::RobotLayout;
use crate::plan::{ArmStart, ContactMode, Plan, PlanSample};

/// Settings of the [`DualArmController`]; in JSON, missing fields keep their defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct ControlSettings {
    /// Control period (s). Default 0.001 (1 kHz; FRI allows 1–5 ms).
    pub dt_s: f64,
    /// Effective pad mass `m` of the impedance model (kg), used by the feed-forward.
    /// Default 2.0 (the reference's desired impedance mass `M_d`).
    pub effective_mass_kg: f64,
    /// Damping ratio `ζ` of the commanded impedance, `D = 2 ζ √(m K)`. Default 0.7.
    pub damping_ratio: f64,
    /// Lower clamp of the commanded stiffness (N/m). Default 10.
    pub min_stiffness_n_m: f64,
    /// Upper clamp of the commanded stiffness (N/m). Default 5000 (iiwa limit).
    pub max_stiffness_n_m: f64,
    /// Largest set-point offset `|x_d − x|` (m). Default 0.25.
    pub max_setpoint_offset_m: f64,
    /// Add the dynamic feed-forward `(m ẍ + D ẋ)/K`. Default true.
    pub feedforward: bool,
    /// Weight of the pad-orientation task (keeps the wrist near its start
    /// orientation; the pads are spheres, so this only regularises). Default 0.01: at
    /// 0.1 the wrist's orientation task costs a third of the pads' speed toward the
    /// bases (0.75 instead of 1.1 m/s).
    pub orientation_weight: f64,
    /// Differential-IK settings. Default as `IkSettings::default()` with the linear
    /// speed cap raised to 3 m/s (the flying catch needs > 2 m/s).
    pub ik: IkSettings,
    /// Rest posture of the null-space term and start of the initial IK (rad), the
    /// same for both arms (their bases face the same way). Default
    /// `(0, 0.6, 0, −1.5, 0, 0.9, 0)`.
    pub rest: JointVector,
}

impl Default for ControlSettings {
    fn default() -> Self {
        let mut ik = IkSettings::default();
        ik.max_linear_speed = 3.0;
        Self {
            dt_s: 0.001,
            effective_mass_kg: 2.0,
            damping_ratio: 0.7,
            min_stiffness_n_m: 10.0,
            max_stiffness_n_m: 5000.0,
            max_setpoint_offset_m: 0.25,
            feedforward: true,
            orientation_weight: 0.01,
            ik,
            rest: JointVector::from([0.0, 0.6, 0.0, -1.5, 0.0, 0.9, 0.0]),
        }
    }
}

impl ControlSettings {
    /// Checks the ranges (the IK settings are validated by the driver).
    ///
    /// # Errors
    /// [`PipelineError::InvalidSetting`] naming the bad field.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("dt_s", self.dt_s),
            ("effective_mass_kg", self.effective_mass_kg),
            ("min_stiffness_n_m", self.min_stiffness_n_m),
            ("max_setpoint_offset_m", self.max_setpoint_offset_m),
        ];
        for (name, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(PipelineError::setting(name, format!("{x} is not positive")));
            }
        }
        if !(self.damping_ratio.is_finite() && self.damping_ratio >= 0.0) {
            return Err(PipelineError::setting("damping_ratio", "must be >= 0"));
        }
        if !(self.orientation_weight.is_finite() && self.orientation_weight >= 0.0) {
            return Err(PipelineError::setting("orientation_weight", "must be >= 0"));
        }
        if !(self.max_stiffness_n_m.is_finite() && self.max_stiffness_n_m >= self.min_stiffness_n_m)
        {
            return Err(PipelineError::setting(
                "max_stiffness_n_m",
                "must be finite and >= min_stiffness_n_m",
            ));
        }
        if !self.rest.iter().all(|x| x.is_finite()) {
            return Err(PipelineError::setting("rest", "not finite"));
        }
        self.ik.validate()?;
        Ok(())
    }
}

/// A Cartesian impedance set point for one arm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CartesianSetpoint {
    /// Time (s).
    pub t: f64,
    /// Contact mode of the plan sample.
    pub mode: ContactMode,
    /// Set point `x_d` (m, world).
    pub position: Vector3<f64>,
    /// Commanded stiffness per axis (N/m), clamped.
    pub stiffness: Vector3<f64>,
    /// Commanded damping per axis (N s/m).
    pub damping: Vector3<f64>,
    /// Planned pad position `x` (m).
    pub planned_position: Vector3<f64>,
    /// Planned pad velocity (m/s).
    pub planned_velocity: Vector3<f64>,
    /// Planned force on the object `F` (N).
    pub planned_force: Vector3<f64>,
    /// Whether the offset `x_d − x` was clipped to `max_setpoint_offset_m`.
    pub offset_clipped: bool,
}

/// The indirect force-control set point of one plan sample (see the module docs).
///
/// # Errors
/// [`PipelineError::Driver`] for non-finite sample data.
pub fn setpoint_from_sample(
    sample: &PlanSample,
    settings: &ControlSettings,
) -> Result<CartesianSetpoint> {
    let stiffness = sample.stiffness.map(|k| {
        if k.is_finite() {
            k.clamp(settings.min_stiffness_n_m, settings.max_stiffness_n_m)
        } else {
            settings.min_stiffness_n_m
        }
    });
    let m = settings.effective_mass_kg;
    let damping = stiffness.map(|k| 2.0 * settings.damping_ratio * (m * k).sqrt());
    let static_setpoint = indirect_force_setpoint(&sample.position, &sample.force, &stiffness)?;
    let mut offset = static_setpoint - sample.position;
    if settings.feedforward {
        offset += impedance_feedforward_offset(
            &Vector3::repeat(m),
            &damping,
            &stiffness,
            &sample.velocity,
            &sample.acceleration,
        )?;
    }
    let norm = offset.norm();
    let offset_clipped = norm > settings.max_setpoint_offset_m;
    if offset_clipped {
        offset *= settings.max_setpoint_offset_m / norm;
    }
    Ok(CartesianSetpoint {
        t: sample.t,
        mode: sample.mode,
        position: sample.position + offset,
        stiffness,
        damping,
        planned_position: sample.position,
        planned_velocity: sample.velocity,
        planned_force: sample.force,
        offset_clipped,
    })
}

/// How the controller changes one arm's in-contact plan samples
/// ([`DualArmController::tick_following`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ContactAdjustment {
    /// Added to the planned pad position (world, m): e.g. the normal part of the
    /// object's deviation from its planned pose at the contact point.
    pub offset: Vector3<f64>,
    /// Added to the planned force on the object (world, N): e.g. extra squeeze.
    pub extra_force: Vector3<f64>,
    /// Lower bound on the commanded stiffness per world axis (N/m), so that extra
    /// force does not need a set point far inside the object.
    pub min_stiffness: Vector3<f64>,
}

/// One arm's command of a tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmCommand {
    /// The desired Cartesian set point.
    pub setpoint: CartesianSetpoint,
    /// Commanded joint positions (rad).
    pub q_command: JointVector,
    /// Commanded joint velocities (rad/s).
    pub joint_velocity: JointVector,
    /// The Cartesian set point the commanded joints reach: FK of `q_command` (m).
    pub reached: Vector3<f64>,
    /// Largest `|q̇_i| / q̇_max,i` of this command.
    pub velocity_ratio: f64,
}

/// The output of one control tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControlTick {
    /// Tick time (s).
    pub t: f64,
    /// Arm 0, arm 1.
    pub arms: [ArmCommand; 2],
    /// Wall-clock time of the IK QP (ms).
    pub ik_ms: f64,
    /// Whether the IK QP reported success (otherwise the arms held).
    pub ik_ok: bool,
}

/// Both arms' kinematics, IK and joint state.
#[derive(Debug)]
pub struct DualArmController {
    settings: ControlSettings,
    arms: [ArmKinematics; 2],
    ik: DifferentialIk,
    q: [JointVector; 2],
    velocity: [JointVector; 2],
    orientation: [UnitQuaternion<f64>; 2],
    max_velocity_ratio: f64,
}

impl DualArmController {
    /// Two iiwa 14 at the layout's bases, with joints solved so that the pads sit at
    /// [`RobotLayout::pad_start`].
    ///
    /// # Errors
    /// Invalid settings or layout, or [`PipelineError::InvalidInput`] when a start pad
    /// position cannot be reached within 1 mm.
    pub fn new(layout: &RobotLayout, settings: ControlSettings) -> Result<Self> {
        settings.validate()?;
        layout.validate()?;
        let tool = Isometry3::from_parts(
            Translation3::from(layout.tool_offset),
            UnitQuaternion::identity(),
        );
        let base_arm = ArmKinematics::iiwa14()?.with_tool(tool);
        let arms = layout.bases.map(|b| base_arm.clone().with_base(b));
        let mut q = [settings.rest; 2];
        for (k, (qk, arm)) in q.iter_mut().zip(&arms).enumerate() {
            *qk = settle(arm, &settings, layout.pad_start[k])?;
        }
        let orientation = [0, 1].map(|k| arms[k].pose(&q[k], EndFrame::Tool).rotation);
        let ik = DifferentialIk::new(arms.to_vec(), settings.ik)?;
        Ok(Self {
            settings,
            arms,
            ik,
            q,
            velocity: [JointVector::zeros(); 2],
            orientation,
            max_velocity_ratio: 0.0,
        })
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &ControlSettings {
        &self.settings
    }

    /// The arms' kinematics.
    #[must_use]
    pub fn arms(&self) -> &[ArmKinematics; 2] {
        &self.arms
    }

    /// Current joint positions (the last command, or what was set).
    #[must_use]
    pub fn joints(&self) -> [JointVector; 2] {
        self.q
    }

    /// Overrides the joint state (e.g. with the positions a robot controller reports).
    ///
    /// # Errors
    /// [`PipelineError::InvalidInput`] for non-finite joints.
    pub fn set_joints(&mut self, q: [JointVector; 2]) -> Result<()> {
        if !q.iter().all(|v| v.iter().all(|x| x.is_finite())) {
            return Err(PipelineError::input("q", "not finite"));
        }
        self.q = q;
        Ok(())
    }

    /// Pad positions of the current joints (FK, m).
    #[must_use]
    pub fn pad_positions(&self) -> [Vector3<f64>; 2] {
        [0, 1].map(|k| {
            self.arms[k]
                .pose(&self.q[k], EndFrame::Tool)
                .translation
                .vector
        })
    }

    /// Pad positions and velocities (`J q̇`) for the planner.
    #[must_use]
    pub fn arm_starts(&self) -> Vec<ArmStart> {
        (0..2)
            .map(|k| {
                let pj = self.arms[k].pose_jacobian(&self.q[k], EndFrame::Tool);
                let v = pj.jacobian * self.velocity[k];
                ArmStart {
                    position: pj.position,
                    velocity: v.fixed_rows::<3>(0).into_owned(),
                }
            })
            .collect()
    }

    /// Largest joint-velocity ratio to the limits over all ticks so far.
    #[must_use]
    pub fn max_velocity_ratio(&self) -> f64 {
        self.max_velocity_ratio
    }

    /// One tick at time `t` following `plan` (see the module docs).
    ///
    /// # Errors
    /// [`PipelineError::InvalidInput`] for a plan without two non-empty arms or a
    /// non-finite `t`; set-point and IK errors.
    pub fn tick(&mut self, plan: &Plan, t: f64) -> Result<ControlTick> {
        self.tick_following(plan, t, None)
    }

    /// As [`Self::tick`], with each arm's in-contact samples (soft and stiff modes)
    /// changed by `adjust[k]` (see [`ContactAdjustment`]), so that the pads keep
    /// squeezing where the contact faces really are and press harder while the object
    /// slides.
    ///
    /// # Errors
    /// As [`Self::tick`].
    pub fn tick_following(
        &mut self,
        plan: &Plan,
        t: f64,
        adjust: Option<&[ContactAdjustment; 2]>,
    ) -> Result<ControlTick> {
        let dt = self.settings.dt_s;
        let follow = |mut s: PlanSample, k: usize| {
            if let (Some(a), true) = (adjust, s.mode != ContactMode::Free) {
                let a = &a[k];
                s.position += a.offset;
                s.force += a.extra_force;
                s.stiffness = s.stiffness.sup(&a.min_stiffness);
            }
            s
        };
        let mut now = [None; 2];
        let mut next = [None; 2];
        for k in 0..2 {
            let arm = plan
                .arms
                .get(k)
                .ok_or_else(|| PipelineError::input("plan", "needs two arms"))?;
            let (Some(a), Some(b)) = (arm.sample_at(t), arm.sample_at(t + dt)) else {
                return Err(PipelineError::input(
                    "plan",
                    "empty arm plan or non-finite time",
                ));
            };
            now[k] = Some(setpoint_from_sample(&follow(a, k), &self.settings)?);
            next[k] = Some(setpoint_from_sample(&follow(b, k), &self.settings)?);
        }
        match (now, next) {
            ([Some(a0), Some(a1)], [Some(b0), Some(b1)]) => {
                self.track(t, [a0, a1], [b0.position, b1.position])
            }
            _ => Err(PipelineError::input("plan", "missing set point")),
        }
    }

    /// One tick towards explicit set points `now` with positions `next` one tick later
    /// (used for holding still without a plan, and by [`Self::tick`]).
    ///
    /// # Errors
    /// IK errors for non-finite set points.
    pub fn track(
        &mut self,
        t: f64,
        now: [CartesianSetpoint; 2],
        next: [Vector3<f64>; 2],
    ) -> Result<ControlTick> {
        let dt = self.settings.dt_s;
        let w = self.settings.orientation_weight;
        let inputs = [0, 1].map(|k| {
            let mut target = ArmTarget::pose(Isometry3::from_parts(
                Translation3::from(now[k].position),
                self.orientation[k],
            ));
            target.weights = Vector6::new(1.0, 1.0, 1.0, w, w, w);
            let v = (next[k] - now[k].position) / dt;
            target.twist = Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0);
            ArmIkInput {
                q: self.q[k],
                previous_velocity: self.velocity[k],
                rest: self.settings.rest,
                target,
            }
        });
        let start = Instant::now();
        let mut out = [ArmIkOutput::default(); 2];
        let report = self.ik.solve_into(&inputs, dt, &mut out)?;
        let ik_ms = start.elapsed().as_secs_f64() * 1e3;
        let mut arms = [ArmCommand {
            setpoint: now[0],
            q_command: self.q[0],
            joint_velocity: JointVector::zeros(),
            reached: Vector3::zeros(),
            velocity_ratio: 0.0,
        }; 2];
        for k in 0..2 {
            let o = &out[k];
            let limits = self.arms[k].limits();
            let ratio = o
                .velocity
                .iter()
                .zip(limits.max_velocity.iter())
                .map(|(v, m)| v.abs() / m)
                .fold(0.0, f64::max);
            self.max_velocity_ratio = self.max_velocity_ratio.max(ratio);
            self.q[k] = o.q_command;
            self.velocity[k] = o.velocity;
            arms[k] = ArmCommand {
                setpoint: now[k],
                q_command: o.q_command,
                joint_velocity: o.velocity,
                reached: self.arms[k]
                    .pose(&o.q_command, EndFrame::Tool)
                    .translation
                    .vector,
                velocity_ratio: ratio,
            };
        }
        Ok(ControlTick {
            t,
            arms,
            ik_ms,
            ik_ok: report.status.is_ok(),
        })
    }

    /// Set points that hold the pads where they are, at the clamp's top stiffness.
    #[must_use]
    pub fn hold_setpoints(&self, t: f64) -> [CartesianSetpoint; 2] {
        let k = Vector3::repeat(self.settings.max_stiffness_n_m);
        let d = k.map(|k| {
            2.0 * self.settings.damping_ratio * (self.settings.effective_mass_kg * k).sqrt()
        });
        self.pad_positions().map(|p| CartesianSetpoint {
            t,
            mode: ContactMode::Free,
            position: p,
            stiffness: k,
            damping: d,
            planned_position: p,
            planned_velocity: Vector3::zeros(),
            planned_force: Vector3::zeros(),
            offset_clipped: false,
        })
    }
}

/// Joints that put the arm's pad at `target`: the differential IK iterated from the
/// rest posture with 10 ms steps (at most 4 s of motion).
fn settle(
    arm: &ArmKinematics,
    settings: &ControlSettings,
    target: Vector3<f64>,
) -> Result<JointVector> {
    let mut ik_settings = settings.ik;
    ik_settings.use_acceleration_limits = false;
    let mut ik = DifferentialIk::new(vec![arm.clone()], ik_settings)?;
    let mut q = settings.rest;
    let orientation = arm.pose(&q, EndFrame::Tool).rotation;
    let dt = 0.01;
    for _ in 0..400 {
        let mut target_pose = ArmTarget::position(Isometry3::from_parts(
            Translation3::from(target),
            orientation,
        ));
        target_pose.weights = Vector6::new(1.0, 1.0, 1.0, 0.0, 0.0, 0.0);
        let input = ArmIkInput {
            q,
            previous_velocity: JointVector::zeros(),
            rest: settings.rest,
            target: target_pose,
        };
        let mut out = [ArmIkOutput::default()];
        ik.solve_into(&[input], dt, &mut out)?;
        q = out[0].q_command;
        if (arm.pose(&q, EndFrame::Tool).translation.vector - target).norm() < 1e-6 {
            return Ok(q);
        }
    }
    let error = (arm.pose(&q, EndFrame::Tool).translation.vector - target).norm();
    if error < 1e-3 {
        Ok(q)
    } else {
        Err(PipelineError::input(
            "pad_start",
            format!("not reachable: {error:.3} m away after the initial IK"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::ArmPlan;

    fn sample(t: f64) -> PlanSample {
        PlanSample {
            t,
            mode: ContactMode::Soft,
            position: Vector3::new(0.3, 0.4, 0.6),
            velocity: Vector3::new(0.0, -1.0, 0.0),
            acceleration: Vector3::new(0.0, 2.0, 0.0),
            force: Vector3::new(-20.0, 0.0, 10.0),
            stiffness: Vector3::repeat(1000.0),
        }
    }

    #[test]
    fn setpoint_balances_the_pad_model() {
        let settings = ControlSettings::default();
        let s = sample(0.0);
        let sp = setpoint_from_sample(&s, &settings).unwrap_or_else(|e| panic!("{e}"));
        // m ẍ = K (x_d − x) − D ẋ − F must hold for the planned motion.
        let m = settings.effective_mass_kg;
        let residual = (sp.position - s.position).component_mul(&sp.stiffness)
            - sp.damping.component_mul(&s.velocity)
            - s.force
            - s.acceleration * m;
        assert!(residual.norm() < 1e-9, "{residual}");
        assert!(!sp.offset_clipped);
        // Static case: eq. 49 exactly.
        let mut settings = settings;
        settings.feedforward = false;
        let sp = setpoint_from_sample(&s, &settings).unwrap_or_else(|e| panic!("{e}"));
        assert!((sp.position - (s.position + s.force / 1000.0)).norm() < 1e-12);
    }

    #[test]
    fn setpoint_clamps_stiffness_and_offset() {
        let settings = ControlSettings::default();
        let mut s = sample(0.0);
        s.stiffness = Vector3::new(1.0, 1e6, f64::NAN);
        let sp = setpoint_from_sample(&s, &settings).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(sp.stiffness, Vector3::new(10.0, 5000.0, 10.0));
        assert!(sp.offset_clipped);
        assert!((sp.position - s.position).norm() <= settings.max_setpoint_offset_m + 1e-12);
        s.force.x = f64::NAN;
        assert!(setpoint_from_sample(&s, &settings).is_err());
    }

    #[test]
    fn settings_validate() {
        let mut s = ControlSettings::default();
        assert!(s.validate().is_ok());
        s.dt_s = 0.0;
        assert!(s.validate().is_err());
        let s = ControlSettings {
            max_stiffness_n_m: 1.0,
            ..ControlSettings::default()
        };
        assert!(s.validate().is_err());
    }

    #[test]
    fn starts_at_the_layout_pads_and_rejects_bad_plans() {
        let layout = RobotLayout::default();
        let mut controller = DualArmController::new(&layout, ControlSettings::default())
            .unwrap_or_else(|e| panic!("{e}"));
        for (p, start) in controller.pad_positions().iter().zip(&layout.pad_start) {
            assert!((p - start).norm() < 1e-3);
        }
        let plan = Plan {
            contact_time: 0.5,
            arms: vec![ArmPlan {
                contact_point_body: Vector3::zeros(),
                contact_normal_body: Vector3::x(),
                samples: vec![sample(0.0)],
            }],
            object: Vec::new(),
            stats: Default::default(),
        };
        assert!(controller.tick(&plan, 0.0).is_err());
        assert!(controller
            .set_joints([JointVector::repeat(f64::NAN); 2])
            .is_err());
    }

    #[test]
    fn contact_adjustment_adds_force_and_stiffness_in_contact_only() {
        let layout = RobotLayout::default();
        let at_rest = |mode: ContactMode, p: Vector3<f64>| PlanSample {
            mode,
            position: p,
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            ..sample(0.0)
        };
        let plan_in = |mode: ContactMode| Plan {
            contact_time: 0.0,
            arms: layout
                .pad_start
                .iter()
                .map(|p| ArmPlan {
                    contact_point_body: Vector3::zeros(),
                    contact_normal_body: Vector3::x(),
                    samples: vec![at_rest(mode, *p)],
                })
                .collect(),
            object: Vec::new(),
            stats: Default::default(),
        };
        let adjust = [ContactAdjustment {
            offset: Vector3::new(0.0, 0.0, 0.01),
            extra_force: Vector3::new(-100.0, 0.0, 0.0),
            min_stiffness: Vector3::new(2000.0, 0.0, 0.0),
        }; 2];
        let setpoint = |plan: &Plan, adjust: Option<&[ContactAdjustment; 2]>| {
            let mut c = DualArmController::new(&layout, ControlSettings::default())
                .unwrap_or_else(|e| panic!("{e}"));
            let tick = c
                .tick_following(plan, 0.0, adjust)
                .unwrap_or_else(|e| panic!("{e}"));
            tick.arms[0].setpoint
        };
        let soft = plan_in(ContactMode::Soft);
        let plain = setpoint(&soft, None);
        let pressed = setpoint(&soft, Some(&adjust));
        // Plan: K 1000, F (−20, 0, 10) → x_d − x = (−0.02, 0, 0.01).
        let p = layout.pad_start[0];
        assert!((plain.position - (p + Vector3::new(-0.02, 0.0, 0.01))).norm() < 1e-9);
        // Adjusted: K_x 2000, F_x −120 → −0.06; z moved by the offset.
        assert_eq!(pressed.stiffness, Vector3::new(2000.0, 1000.0, 1000.0));
        let expected = p + Vector3::new(0.0, 0.0, 0.01) + Vector3::new(-0.06, 0.0, 0.01);
        assert!(
            (pressed.position - expected).norm() < 1e-9,
            "{}",
            pressed.position
        );
        // Free-mode samples are left alone.
        let free = plan_in(ContactMode::Free);
        assert_eq!(setpoint(&free, Some(&adjust)), setpoint(&free, None));
    }
}
