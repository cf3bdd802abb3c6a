//! The closed loop: world → perception → planner → control → world.
//!
//! Per control tick (`ControlSettings::dt_s`, 1 ms by default):
//! 1. every `observe_period_s` (4 ms, 250 Hz) the world's motion capture gives a noisy
//!    pose, fed to the EKF; once 0.1 s of data are in, the first plan is made, and then
//!    every new estimate re-plans (warm-started by the planner) while the object
//!    approaches: until first contact and while the planned contact is more than
//!    `replan_cutoff_s` ahead;
//! 2. the controller turns the newest plan into set points and joint commands;
//! 3. the joints go to the robots through a [`JointLink`] (directly, or through FRI);
//!    each pad is commanded to the forward kinematics of the joints the link reports,
//!    with the commanded stiffness and damping;
//! 4. the world advances by one tick (many fine steps) and its judge watches.
//!
//! The system makes the models agree before the run: the pads start where the
//! scenario puts them, the controller's effective mass, stiffness clamp and damping
//! ratio are the world's, and the planner's robot bases, workspace and pad radius are
//! the layout's and the world's.

use std::time::Instant;

use estimation::RigidBodyState;
use iiwa_driver::JointVector;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::capture::{
    Capture, CaptureFace, CaptureModel, CaptureSettings, MeasuredObject, PoseHistory,
};
use super::control::{
    setpoint_from_sample, ContactAdjustment, ControlSettings, ControlTick, DualArmController,
};
use super::error::{PipelineError, Result};
use super::layout::{RobotLayout, JOINT2_HEIGHT_M};
use super::perception::{Perception, PerceptionSettings, PerceptionTimings};
use super::report::CatchReport;
use super::timeline::{PlanEvent, Timeline};
use super::worker::{Finished, PlannerWorker};
use crate::commands::{CommandsContext, CommandsFile};
use crate::plan::{ArmPlan, ContactChoice, ContactMode, Plan, PlanSample, PlanStats};
use crate::planner::{Planner, PlannerConfig, PlannerVariant};
use crate::scenario::ScenarioSetup;
use crate::world::{Outcome, PadCommand, World, WorldConfig, WorldLog};

/// Settings of a [`CatchingSystem`]; in JSON, missing fields keep their defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct SystemSettings {
    /// Motion-capture period (s). Default 0.004 (250 Hz).
    pub observe_period_s: f64,
    /// Re-plan on every new estimate before contact. Default true.
    pub replan: bool,
    /// No re-plan once the planned contact is closer than this (s). Default 0.03.
    pub replan_cutoff_s: f64,
    /// Run length (s); `None`: the scenario's duration. Default `None`.
    pub duration_s: Option<f64>,
    /// After first contact, move the plan's contact samples along the contact normals
    /// by the object's estimated deviation from its planned pose (see
    /// [`DualArmController::tick_following`]). Default true: the contact plan is open
    /// loop (re-plans stop at contact), and an object that drifts a few centimetres
    /// sideways would otherwise slip out of the squeeze.
    pub object_feedback: bool,
    /// Stiffness holding the pads before the first plan (N/m). Default 2000.
    pub hold_stiffness_n_m: f64,
    /// Extra squeeze per m/s of slip while in contact (N·s/m, ≥ 0): the plan assumes the
    /// pads move with the object from first contact, but they cannot follow a 1.9 m/s
    /// swing, so the object slides along the pads; each pad then presses harder, by
    /// this gain times the estimated tangential speed of its contact point relative to
    /// it, so that friction stops the slide before the pad runs off the face. Applies
    /// with [`Self::object_feedback`]. Default 50. 0 disables it.
    pub slip_squeeze_gain_ns_m: f64,
    /// Cap of that extra squeeze per pad (N, ≥ 0). Default 150.
    pub slip_squeeze_max_n: f64,
    /// While squeezing extra, the stiffness along the contact normal is at least this
    /// (N/m, on each world axis weighted by `n_axis²`), so that the extra force does not
    /// need a set point far inside the object: the aware plan's soft mode can be as
    /// compliant as 300 N/m, where 150 N would take a set point 0.5 m deep that the
    /// joint-speed limits reach only slowly. Default 2000.
    pub slip_squeeze_stiffness_n_m: f64,
    /// Before the run, plan the scenario's *nominal* throw (from
    /// [`crate::scenario::Scenario::nominal`], predicted to the end of the first
    /// `min_data_s` of data, with the pads at their start) and keep that solution as
    /// the stored initial guess of the first real plan, which then starts warm (the
    /// paper's stored initial guesses). Default true. The guess is computed before any
    /// measurement, so its cost is not part of the first-plan latency; it is reported
    /// as [`Timeline::stored_guess_ms`]. False: the first plan is a cold solve.
    pub stored_guess: bool,
    /// Run the planner on its own thread: the control loop submits an input when the
    /// planner is idle and applies each plan on the tick it arrives, so a tick never
    /// waits for a plan. Default false (the simulated world: plans apply at the time
    /// of their data, and runs are reproducible); true for real-time links such as
    /// FRI, where a tick that waits misses the robot's cycle.
    pub background_planning: bool,
    /// Post-contact capture: brake the measured object instead of following the
    /// open-loop contact plan ([`CaptureSettings`]). Default off.
    pub capture: CaptureSettings,
    /// Perception settings.
    pub perception: PerceptionSettings,
    /// Control settings (mass, stiffness clamp and damping ratio are overwritten by the
    /// world's).
    pub control: ControlSettings,
    /// Planner configuration (bases, workspace and pad radius are overwritten by the
    /// layout's and the world's).
    pub planner: PlannerConfig,
    /// The world (the judge). Default `WorldConfig::default()`.
    pub world: WorldConfig,
    /// Robot layout (pad start positions are overwritten by the scenario's).
    pub layout: RobotLayout,
}

impl Default for SystemSettings {
    fn default() -> Self {
        Self {
            observe_period_s: 0.004,
            replan: true,
            replan_cutoff_s: 0.03,
            duration_s: None,
            object_feedback: true,
            hold_stiffness_n_m: 2000.0,
            slip_squeeze_gain_ns_m: 50.0,
            slip_squeeze_max_n: 150.0,
            slip_squeeze_stiffness_n_m: 2000.0,
            stored_guess: true,
            background_planning: false,
            capture: CaptureSettings::default(),
            perception: PerceptionSettings::default(),
            control: ControlSettings::default(),
            planner: PlannerConfig::default(),
            world: WorldConfig::default(),
            layout: RobotLayout::default(),
        }
    }
}

impl SystemSettings {
    /// Checks the loop's own fields (the parts are validated when built).
    ///
    /// # Errors
    /// [`PipelineError::InvalidSetting`] naming the bad field.
    pub fn validate(&self) -> Result<()> {
        self.capture.validate()?;
        if !(self.observe_period_s.is_finite() && self.observe_period_s > 0.0) {
            return Err(PipelineError::setting(
                "observe_period_s",
                "must be positive",
            ));
        }
        if !(self.replan_cutoff_s.is_finite() && self.replan_cutoff_s >= 0.0) {
            return Err(PipelineError::setting("replan_cutoff_s", "must be >= 0"));
        }
        if let Some(d) = self.duration_s {
            if !(d.is_finite() && d > 0.0) {
                return Err(PipelineError::setting("duration_s", "must be positive"));
            }
        }
        for (name, v) in [
            ("slip_squeeze_gain_ns_m", self.slip_squeeze_gain_ns_m),
            ("slip_squeeze_max_n", self.slip_squeeze_max_n),
            (
                "slip_squeeze_stiffness_n_m",
                self.slip_squeeze_stiffness_n_m,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PipelineError::setting(name, "must be finite and >= 0"));
            }
        }
        if !(self.hold_stiffness_n_m.is_finite() && self.hold_stiffness_n_m > 0.0) {
            return Err(PipelineError::setting(
                "hold_stiffness_n_m",
                "must be positive",
            ));
        }
        Ok(())
    }
}

/// Where the planner runs.
#[derive(Debug)]
enum PlannerHost {
    /// In the control loop (the tick waits for the plan).
    Inline(Box<Planner>),
    /// On its own thread ([`SystemSettings::background_planning`]).
    Background(PlannerWorker),
}

impl PlannerHost {
    /// Primes the planner with the plan of `setup`'s nominal throw (see
    /// [`SystemSettings::stored_guess`]) and returns what that cost (ms). A nominal
    /// plan that does not converge leaves no guess (the first plan is then cold).
    fn store_nominal_guess(
        &mut self,
        perception: &Perception,
        setup: &ScenarioSetup,
    ) -> Result<f64> {
        let start = Instant::now();
        let nominal = setup.scenario.nominal();
        let t_ready = perception.settings().min_data_s;
        let state = perception.predict_state(0.0, &nominal.init.object_state, t_ready)?;
        let arms: Vec<_> = setup
            .init
            .pads
            .iter()
            .map(|p| crate::plan::ArmStart {
                position: p.position,
                velocity: p.velocity,
            })
            .collect();
        let input = perception.perceive_state(t_ready, &state, &arms)?.input;
        let primed = match self {
            Self::Inline(planner) => planner.prime(&input),
            Self::Background(worker) => worker.prime(input)?,
        };
        primed.map_err(|e| PipelineError::input("stored guess", e.to_string()))?;
        Ok(start.elapsed().as_secs_f64() * 1e3)
    }
}

/// Carries the joint commands to the robots and returns the joint positions they
/// report (the pads are driven to the forward kinematics of those).
pub trait JointLink {
    /// Sends `commands` (arm 0, arm 1; rad) for the tick at `t` (s) and returns the
    /// joint positions the robots report.
    ///
    /// # Errors
    /// Whatever the transport reports.
    fn exchange(&mut self, t: f64, commands: &[JointVector; 2]) -> Result<[JointVector; 2]>;
}

/// The robots take the commanded joints exactly (the simulated world's default).
#[derive(Debug, Clone, Copy, Default)]
pub struct DirectLink;

impl JointLink for DirectLink {
    fn exchange(&mut self, _t: f64, commands: &[JointVector; 2]) -> Result<[JointVector; 2]> {
        Ok(*commands)
    }
}

/// One arm's command as recorded for `commands.json` and the plots.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmRecord {
    /// Plan mode.
    pub mode: ContactMode,
    /// Desired set point `x_d` (m).
    pub desired: Vector3<f64>,
    /// Set point sent to the pad: FK of the reported joints (m).
    pub setpoint: Vector3<f64>,
    /// Commanded stiffness (N/m).
    pub stiffness: Vector3<f64>,
    /// Commanded damping (N s/m).
    pub damping: Vector3<f64>,
    /// Planned pad position (m).
    pub planned_position: Vector3<f64>,
    /// Planned force on the object (N).
    pub planned_force: Vector3<f64>,
}

/// One control tick as recorded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TickRecord {
    /// Time (s).
    pub t: f64,
    /// Arm 0, arm 1.
    pub arms: [ArmRecord; 2],
}

/// Everything a finished catch produced.
#[derive(Debug, Clone)]
pub struct CatchRun {
    /// The `catch.json` summary.
    pub report: CatchReport,
    /// The judge's verdict.
    pub outcome: Outcome,
    /// Module timings.
    pub timeline: Timeline,
    /// The world's log (object, pads, forces, set points, stiffness).
    pub log: WorldLog,
    /// The first plan.
    pub first_plan: Option<Plan>,
    /// The last plan followed.
    pub final_plan: Option<Plan>,
    /// Commands per tick.
    pub ticks: Vec<TickRecord>,
    /// Contacts chosen by perception (body frame).
    pub contacts: Vec<ContactChoice>,
    /// The settings used (after the system's alignment).
    pub settings: SystemSettings,
    /// The scenario run.
    pub setup: ScenarioSetup,
}

impl CatchRun {
    /// The `commands.json` of this run: one sample per control tick with the set point
    /// the pads were sent, the commanded stiffness and damping, the plan's mode,
    /// position and force at that tick.
    ///
    /// # Errors
    /// [`PipelineError::InvalidInput`] when the run made no plan or the file is invalid.
    pub fn commands(&self) -> Result<CommandsFile> {
        let plan = self
            .final_plan
            .as_ref()
            .ok_or_else(|| PipelineError::input("run", "no plan was made"))?;
        let mut setpoints = [Vec::new(), Vec::new()];
        let arms: Vec<ArmPlan> = (0..2)
            .map(|k| {
                let samples = self
                    .ticks
                    .iter()
                    .map(|tick| {
                        let a = &tick.arms[k];
                        setpoints[k].push(a.setpoint);
                        PlanSample {
                            t: tick.t,
                            mode: a.mode,
                            position: a.planned_position,
                            velocity: Vector3::zeros(),
                            acceleration: Vector3::zeros(),
                            force: a.planned_force,
                            stiffness: a.stiffness,
                        }
                    })
                    .collect();
                let contact = self.contacts.get(k);
                ArmPlan {
                    contact_point_body: contact.map_or_else(Vector3::zeros, |c| c.point_body),
                    contact_normal_body: contact.map_or_else(Vector3::zeros, |c| c.normal_body),
                    samples,
                }
            })
            .collect();
        let record = Plan {
            contact_time: plan.contact_time,
            arms,
            object: Vec::new(),
            stats: PlanStats::default(),
        };
        let init = &self.setup.init;
        let ctx = CommandsContext {
            t0: 0.0,
            dt_s: self.settings.control.dt_s,
            initial_state: init.object_state,
            body: init.body.clone(),
            environment: init.environment,
            world: self.settings.world.clone(),
            pads: init.pads,
            arm_names: ["arm0".to_owned(), "arm1".to_owned()],
        };
        CommandsFile::from_plan(&record, &ctx, &setpoints)
            .map_err(|e| PipelineError::input("commands", e.to_string()))
    }
}

/// Fraction of the object's normal deviation the pads follow: half keeps contact
/// through twice the drift a fixed squeeze tolerates while the squeeze still
/// centres the object (following fully leaves its position along the squeeze axis
/// uncontrolled, and it drifts).
const FOLLOW_GAIN: f64 = 0.5;

/// The catching system for one scenario run.
pub struct CatchingSystem<L: JointLink = DirectLink> {
    settings: SystemSettings,
    setup: ScenarioSetup,
    variant: PlannerVariant,
    world: World,
    perception: Perception,
    planner: PlannerHost,
    controller: DualArmController,
    link: L,
    rng: ChaCha8Rng,
    plan: Option<Plan>,
    first_plan: Option<Plan>,
    timeline: Timeline,
    ticks: Vec<TickRecord>,
    next_observation: f64,
    duration: f64,
    in_contact: bool,
    /// Motion-capture poses, for the capture's velocity fit.
    poses: PoseHistory,
    /// The braking reference once capture has started.
    capture: Option<Capture>,
    /// Perception timings of the input the background planner is working on.
    pending_timings: Option<PerceptionTimings>,
}

impl std::fmt::Debug for CatchingSystem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CatchingSystem")
            .field("scenario", &self.setup.scenario.name())
            .field("variant", &self.variant)
            .field("t", &self.world.time())
            .field("planned", &self.plan.is_some())
            .finish()
    }
}

impl CatchingSystem<DirectLink> {
    /// A system for `setup` with the planner `variant`, noise seed `seed`, the robots
    /// taking the commanded joints directly.
    ///
    /// # Errors
    /// Invalid settings, or a part that cannot be built.
    pub fn new(
        setup: &ScenarioSetup,
        variant: PlannerVariant,
        seed: u64,
        settings: SystemSettings,
    ) -> Result<Self> {
        Self::with_link(setup, variant, seed, settings, DirectLink)
    }
}

impl<L: JointLink> CatchingSystem<L> {
    /// As [`CatchingSystem::new`], with the joints going through `link`.
    ///
    /// # Errors
    /// Invalid settings, or a part that cannot be built.
    pub fn with_link(
        setup: &ScenarioSetup,
        variant: PlannerVariant,
        seed: u64,
        mut settings: SystemSettings,
        link: L,
    ) -> Result<Self> {
        settings.validate()?;
        settings.layout.pad_start = setup.init.pads.map(|p| p.position);
        settings.control.effective_mass_kg = settings.world.pad_mass_kg;
        settings.control.max_stiffness_n_m = settings.world.max_stiffness_n_m;
        settings.control.damping_ratio = settings.world.default_damping_ratio;
        settings.planner.robot_bases = settings.layout.bases.map(|b| b.translation.vector);
        settings.planner.joint2_height = JOINT2_HEIGHT_M;
        settings.planner.workspace_radius = settings.layout.workspace_radius_m;
        settings.planner.pad_radius = settings.world.pad_radius_m;
        let world = World::new(settings.world.clone(), setup.init.clone())
            .map_err(|e| PipelineError::input("world", e.to_string()))?;
        let perception = Perception::new(
            &setup.init.body,
            &setup.init.environment,
            &settings.layout,
            settings.perception,
        )?;
        let mut planner = if settings.background_planning {
            PlannerHost::Background(PlannerWorker::spawn(settings.planner.clone(), variant)?)
        } else {
            PlannerHost::Inline(Box::new(
                Planner::new(settings.planner.clone(), variant)
                    .map_err(|e| PipelineError::input("planner", e.to_string()))?,
            ))
        };
        let mut timeline = Timeline::default();
        if settings.stored_guess {
            // Only a speed-up: without a guess the first plan is cold.
            match planner.store_nominal_guess(&perception, setup) {
                Ok(ms) => timeline.stored_guess_ms = Some(ms),
                Err(e) => {
                    tracing::warn!(error = %e, "no stored guess: the first plan will be cold");
                }
            }
        }
        let controller = DualArmController::new(&settings.layout, settings.control)?;
        let duration = settings.duration_s.unwrap_or(setup.duration_s);
        Ok(Self {
            setup: setup.clone(),
            variant,
            world,
            perception,
            planner,
            controller,
            link,
            rng: ChaCha8Rng::seed_from_u64(seed),
            plan: None,
            first_plan: None,
            timeline,
            ticks: Vec::new(),
            next_observation: 0.0,
            duration,
            in_contact: false,
            poses: PoseHistory::default(),
            capture: None,
            pending_timings: None,
            settings,
        })
    }

    /// The settings after alignment with the world and layout.
    #[must_use]
    pub fn settings(&self) -> &SystemSettings {
        &self.settings
    }

    /// The world.
    #[must_use]
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Perception (filter, contacts, predictions).
    #[must_use]
    pub fn perception(&self) -> &Perception {
        &self.perception
    }

    /// The plan being followed.
    #[must_use]
    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// The timeline so far.
    #[must_use]
    pub fn timeline(&self) -> &Timeline {
        &self.timeline
    }

    /// The controller.
    #[must_use]
    pub fn controller(&self) -> &DualArmController {
        &self.controller
    }

    /// Whether the run has reached its duration.
    #[must_use]
    pub fn is_finished(&self) -> bool {
        self.world.time() >= self.duration - 1e-9
    }

    /// One control tick (see the module docs).
    ///
    /// # Errors
    /// Estimation, control, link or world errors. A planner error or a solve that did
    /// not converge is not an error: it is recorded and the previous plan kept.
    pub fn step(&mut self) -> Result<ControlTick> {
        self.collect_background_plan()?;
        let t = self.world.time();
        let dt = self.settings.control.dt_s;
        if t + 1e-9 >= self.next_observation {
            self.next_observation += self.settings.observe_period_s;
            self.observe_and_plan()?;
        }
        self.start_capture(t)?;
        let mut capture = self.capture.take();
        let tick = match (&self.plan, &mut capture) {
            (_, Some(capture)) => self.capture_tick(capture, t),
            (Some(plan), None) => {
                let adjust = if self.in_contact && self.settings.object_feedback {
                    self.contact_adjustments(plan, t)
                } else {
                    None
                };
                self.controller.tick_following(plan, t, adjust.as_ref())
            }
            (None, None) => {
                let mut hold = self.controller.hold_setpoints(t);
                for h in &mut hold {
                    h.stiffness = Vector3::repeat(self.settings.hold_stiffness_n_m);
                    h.damping = h.stiffness.map(|k| {
                        2.0 * self.settings.control.damping_ratio
                            * (self.settings.control.effective_mass_kg * k).sqrt()
                    });
                }
                let next = hold.map(|h| h.position);
                self.controller.track(t, hold, next)
            }
        };
        self.capture = capture;
        let tick = tick?;
        self.timeline.ik_ms.push(tick.ik_ms);
        let commands = [tick.arms[0].q_command, tick.arms[1].q_command];
        let reported = self.link.exchange(t, &commands)?;
        let mut arms = [None; 2];
        for (k, (arm, q)) in tick.arms.iter().zip(&reported).enumerate() {
            let kinematics = &self.controller.arms()[k];
            let setpoint = kinematics
                .pose(q, iiwa_driver::kinematics::EndFrame::Tool)
                .translation
                .vector;
            self.world
                .set_command(
                    k,
                    PadCommand {
                        setpoint,
                        stiffness: arm.setpoint.stiffness,
                        damping: Some(arm.setpoint.damping),
                    },
                )
                .map_err(|e| PipelineError::input("pad command", e.to_string()))?;
            arms[k] = Some(ArmRecord {
                mode: arm.setpoint.mode,
                desired: arm.setpoint.position,
                setpoint,
                stiffness: arm.setpoint.stiffness,
                damping: arm.setpoint.damping,
                planned_position: arm.setpoint.planned_position,
                planned_force: arm.setpoint.planned_force,
            });
        }
        if let [Some(a0), Some(a1)] = arms {
            self.ticks.push(TickRecord { t, arms: [a0, a1] });
        }
        self.world
            .advance_to(t + dt)
            .map_err(|e| PipelineError::input("world", e.to_string()))?;
        if !self.in_contact {
            let threshold = self.settings.world.contact_force_threshold_n;
            let touching = (0..2).any(|k| self.world.normal_force(k).is_ok_and(|f| f > threshold));
            if touching {
                self.in_contact = true;
                self.timeline.first_contact_t = Some(self.world.time());
            }
        }
        Ok(tick)
    }

    /// Starts the capture ([`SystemSettings::capture`]) when it is enabled, due and
    /// not yet running: `delay_s` after the first touch, with a plan (its contact
    /// faces) and a velocity fit of the poses since the touch.
    fn start_capture(&mut self, t: f64) -> Result<()> {
        let settings = self.settings.capture;
        if !settings.enabled || self.capture.is_some() {
            return Ok(());
        }
        let (Some(first), Some(plan)) = (self.timeline.first_contact_t, &self.plan) else {
            return Ok(());
        };
        if t < first + settings.delay_s {
            return Ok(());
        }
        let Some(object) = self.measured_object(t, first) else {
            return Ok(());
        };
        let (Some(a0), Some(a1)) = (plan.arms.first(), plan.arms.get(1)) else {
            return Ok(());
        };
        let faces = [a0, a1].map(|a| CaptureFace {
            point_body: a.contact_point_body,
            normal_body: a.contact_normal_body,
        });
        let mut pads = [Vector3::zeros(); 2];
        for (k, p) in pads.iter_mut().enumerate() {
            *p = self
                .world
                .pad_state(k)
                .map_err(|e| PipelineError::input("pad state", e.to_string()))?
                .position;
        }
        let model = CaptureModel {
            mass: self.setup.init.body.mass,
            friction: self.settings.planner.friction,
            pad_radius: self.settings.world.pad_radius_m,
            gravity: self.setup.init.body.gravity,
        };
        tracing::debug!(t, v = ?object.velocity, "capture starts");
        self.capture = Some(Capture::start(settings, t, pads, &object, faces, model)?);
        Ok(())
    }

    /// The object from the newest motion-capture pose, its velocity fitted to the poses
    /// since `since` within the capture's window, the position extrapolated to `t`.
    fn measured_object(&self, t: f64, since: f64) -> Option<MeasuredObject> {
        let (t_pose, position, orientation) = self.poses.latest()?;
        let velocity = self
            .poses
            .velocity_since(since, self.settings.capture.window_s)?;
        let window = self.settings.capture.window_s;
        Some(MeasuredObject {
            position: position + velocity * (t - t_pose).max(0.0),
            orientation,
            velocity,
            angular_velocity: self.poses.angular_velocity_since(since, window),
        })
    }

    /// One control tick on the capture's braking reference, at the newest measured
    /// pose of the object.
    fn capture_tick(&mut self, capture: &mut Capture, t: f64) -> Result<ControlTick> {
        let dt = self.settings.control.dt_s;
        let first = self
            .timeline
            .first_contact_t
            .unwrap_or(capture.start_time());
        let object = self
            .measured_object(t, first)
            .ok_or_else(|| PipelineError::input("capture", "no pose"))?;
        let control = *self.controller.settings();
        let mut pads = [Vector3::zeros(); 2];
        let mut pad_velocities = [Vector3::zeros(); 2];
        for k in 0..2 {
            let state = self
                .world
                .pad_state(k)
                .map_err(|e| PipelineError::input("pad state", e.to_string()))?;
            pads[k] = state.position;
            pad_velocities[k] = state.velocity;
        }
        let (now, next) = capture.advance(t, dt, &object, &pads, &pad_velocities);
        if tracing::enabled!(tracing::Level::TRACE) {
            tracing::trace!(
                t,
                object = ?object.position,
                v = ?object.velocity,
                reference = ?[now[0].position, now[1].position],
                force = ?[now[0].force, now[1].force],
                pads = ?pads,
                "capture"
            );
        }
        let sp = |s: &PlanSample| setpoint_from_sample(s, &control);
        let now = [sp(&now[0])?, sp(&now[1])?];
        let next = [sp(&next[0])?.position, sp(&next[1])?.position];
        self.controller.track(t, now, next)
    }

    /// Per arm, how its in-contact samples change: the normal part (along the planned
    /// contact normal) of the displacement of its contact point from the plan's object
    /// pose at `t` to the estimated one (the newest estimate), times [`FOLLOW_GAIN`],
    /// and the slip squeeze; `None` without an estimate or planned object samples.
    fn contact_adjustments(&self, plan: &Plan, t: f64) -> Option<[ContactAdjustment; 2]> {
        let estimate = self.perception.estimate()?;
        let planned = plan.object_pose_at(t)?;
        let s = &estimate.state;
        let measured = Isometry3::from_parts(Translation3::from(s.position), s.orientation);
        let mut adjust = [ContactAdjustment::default(); 2];
        for (k, adjust) in adjust.iter_mut().enumerate() {
            let arm = plan.arms.get(k)?;
            let point = nalgebra::Point3::from(arm.contact_point_body);
            let delta = measured.transform_point(&point) - planned.transform_point(&point);
            let normal = planned.rotation * arm.contact_normal_body;
            adjust.offset = normal * (normal.dot(&delta) * FOLLOW_GAIN);
            let contact_arm = measured.transform_point(&point).coords - s.position;
            let squeeze = self.slip_squeeze(k, s, &contact_arm, &normal);
            if squeeze > 0.0 {
                adjust.extra_force = normal * squeeze;
                adjust.min_stiffness =
                    normal.component_mul(&normal) * self.settings.slip_squeeze_stiffness_n_m;
            }
        }
        Some(adjust)
    }

    /// The extra squeeze of pad `k` (N, [`SystemSettings::slip_squeeze_gain_ns_m`]):
    /// gain times the tangential speed of its contact point (at `contact_arm` from the
    /// CoM of the estimated `state`) relative to the pad, capped. The pad's velocity is
    /// the measured one (here the world's pad state, on hardware the forward kinematics
    /// of the measured joints), as for the planner's arm starts.
    fn slip_squeeze(
        &self,
        k: usize,
        state: &RigidBodyState,
        contact_arm: &Vector3<f64>,
        normal: &Vector3<f64>,
    ) -> f64 {
        let Ok(pad) = self.world.pad_state(k) else {
            return 0.0;
        };
        let slip = state.linear_velocity + state.angular_velocity.cross(contact_arm) - pad.velocity;
        let tangential = slip - normal * normal.dot(&slip);
        let force = (self.settings.slip_squeeze_gain_ns_m * tangential.norm())
            .min(self.settings.slip_squeeze_max_n);
        if force.is_finite() {
            force
        } else {
            0.0
        }
    }

    /// Observes, and plans or re-plans when due.
    fn observe_and_plan(&mut self) -> Result<()> {
        let measurement = self.world.observe(&mut self.rng);
        self.timeline
            .first_measurement_t
            .get_or_insert(measurement.t);
        self.perception.observe(&measurement)?;
        self.poses.push(
            measurement.t,
            measurement.position,
            UnitQuaternion::from_quaternion(measurement.orientation),
        );
        self.timeline
            .estimation_ms
            .push(self.perception.last_update_ms());
        if !self.perception.is_ready() || self.in_contact {
            return Ok(());
        }
        if matches!(&self.planner, PlannerHost::Background(w) if w.is_busy()) {
            return Ok(());
        }
        if let Some(plan) = &self.plan {
            let too_close = plan.contact_time - measurement.t < self.settings.replan_cutoff_s;
            if !self.settings.replan || too_close {
                return Ok(());
            }
        }
        let starts: Vec<_> = (0..2)
            .filter_map(|k| self.world.pad_state(k).ok())
            .map(|p| crate::plan::ArmStart {
                position: p.position,
                velocity: p.velocity,
            })
            .collect();
        let perceived = self.perception.perceive(&starts)?;
        match &mut self.planner {
            PlannerHost::Inline(planner) => {
                let start = Instant::now();
                let result = planner.plan(&perceived.input);
                let done = Finished {
                    t0: perceived.input.t0,
                    result,
                    mmto_ms: start.elapsed().as_secs_f64() * 1e3,
                };
                self.accept(done, perceived.timings);
            }
            PlannerHost::Background(worker) => {
                if worker.submit(perceived.input)? {
                    self.pending_timings = Some(perceived.timings);
                }
            }
        }
        Ok(())
    }

    /// Applies a background plan that arrived since the last tick.
    fn collect_background_plan(&mut self) -> Result<()> {
        if let PlannerHost::Background(worker) = &mut self.planner {
            if let Some(done) = worker.poll()? {
                let timings = self.pending_timings.take().unwrap_or_default();
                self.accept(done, timings);
            }
        }
        Ok(())
    }

    /// Records a finished plan and makes it the one to follow when it converged (and,
    /// for a plan that arrives late from the background, the object is not yet in
    /// contact: the contact plan is then under way).
    fn accept(&mut self, done: Finished, timings: PerceptionTimings) {
        let accepted = match done.result {
            Ok(plan) if plan.stats.converged => Some(plan),
            Ok(plan) => {
                tracing::debug!(
                    t = done.t0,
                    iterations = plan.stats.iterations,
                    violation = plan.stats.violation,
                    "plan did not converge: kept the previous one"
                );
                None
            }
            Err(e) => {
                tracing::debug!(t = done.t0, error = %e, "planner error: kept the previous plan");
                None
            }
        };
        let accepted = accepted.filter(|_| !(self.in_contact && self.plan.is_some()));
        self.timeline.plans.push(PlanEvent {
            t: done.t0,
            perception: timings,
            mmto_ms: done.mmto_ms,
            warm: accepted.as_ref().is_some_and(|p| p.stats.warm),
            succeeded: accepted.is_some(),
            contact_time: accepted.as_ref().map(|p| p.contact_time),
        });
        if let Some(plan) = accepted {
            if self.first_plan.is_none() {
                self.first_plan = Some(plan.clone());
            }
            self.plan = Some(plan);
        }
    }

    /// Runs to the end and collects the results.
    ///
    /// # Errors
    /// As [`Self::step`].
    pub fn run(self) -> Result<CatchRun> {
        Ok(self.run_with_link()?.0)
    }

    /// As [`Self::run`], also handing the link back (e.g. for its statistics).
    ///
    /// # Errors
    /// As [`Self::step`].
    pub fn run_with_link(mut self) -> Result<(CatchRun, L)> {
        while !self.is_finished() {
            self.step()?;
        }
        Ok(self.finish_with_link())
    }

    /// The results so far.
    #[must_use]
    pub fn finish(self) -> CatchRun {
        self.finish_with_link().0
    }

    /// The results so far and the link.
    #[must_use]
    pub fn finish_with_link(mut self) -> (CatchRun, L) {
        let outcome = self.world.outcome();
        let report = CatchReport {
            scenario: self.setup.scenario.name().to_owned(),
            planner: self.variant.name().to_owned(),
            caught: outcome.caught,
            peak_force_n: outcome.peak_force_n,
            final_speed_m_s: outcome.final_speed_m_s,
            contact_speed_m_s: outcome.contact_speed_m_s,
            timing_ms: self.timeline.timing_ms(),
            replans: self.timeline.replan_count(),
            replan_ms_median: self.timeline.replan_ms_median(),
            max_joint_velocity_ratio: self.controller.max_velocity_ratio(),
        };
        let run = CatchRun {
            report,
            outcome,
            log: self.world.take_log(),
            timeline: self.timeline,
            first_plan: self.first_plan,
            final_plan: self.plan,
            ticks: self.ticks,
            contacts: self
                .perception
                .contacts()
                .map(<[_]>::to_vec)
                .unwrap_or_default(),
            settings: self.settings,
            setup: self.setup,
        };
        (run, self.link)
    }
}
