//! `commands.json` v1: what the catching system commanded, so that any simulator (ours
//! included) can replay it (issue #9, section 5).
//!
//! # Format `impact-catching/commands/v1`
//! ```text
//! {"format": "impact-catching/commands/v1",
//!  "dt_s": sample period of the arm samples (s),
//!  "gravity": [0, 0, -9.81],
//!  "planned_contact_time_s": planned first contact (s),
//!  "object": {"mass_kg", "size_m": [a, b, c], "inertia_body": [[3x3]] (row-major),
//!             "initial_state": {"position", "quaternion_wxyz", "velocity", "angular_velocity_world"},
//!             "environment": {"kind": "free-flight" | "tether" | "conveyor",
//!                             "tether_anchor", "tether_length_m", "tether_attach_body",
//!                             "belt_velocity", "belt_top_z", "belt_friction"}},
//!  "contact": {"friction", "pad_radius_m", "pad_stiffness_n_m", "pad_damping_ratio"},
//!  "arms": [{"name", "effective_mass_kg", "initial_position", "initial_velocity",
//!            "contact_point_body", "contact_normal_body",
//!            "samples": [{"t_s", "mode": "free" | "soft" | "stiff", "setpoint",
//!                         "stiffness_n_m": [kx, ky, kz], "damping_ns_m": [dx, dy, dz],
//!                         "planned_position", "planned_force_n"}, ...]}, ...]}
//! ```
//! Conventions: world frame, z up, SI units; t = 0 at the object's initial state. The box
//! is centred at its CoM with body axes along `size_m`; the quaternion is Hamilton,
//! body-to-world, w first. Positions are pad centres. Each pad is a sphere with an
//! isotropic effective mass (sensor and pad included), gravity-compensated, driven by
//! `F = K (setpoint - x) - D x'` with `D` on the pad's absolute velocity; samples are
//! linearly interpolated and held before the first and after the last. `planned_force_n`
//! is the force the pad exerts on the object. The tether is a massless inextensible rope
//! from the world anchor to the body attachment point (body frame, from the CoM); the belt
//! is a horizontal, unbounded plane at `belt_top_z`. Only the fields of the environment's
//! kind are written. The contact law (ours): `F_n = max(0, k d + c d')`,
//! `c = 2 pad_damping_ratio sqrt(k m_red)`, `m_red` the reduced mass of pad and object, and
//! regularised Coulomb friction with coefficient `friction`. Success is judged on the CoM
//! speed (relative to the belt on the conveyor) staying below 0.05 m/s from some time within
//! 1 s of first contact to the end, with no contact lost.
//!
//! # Limitations
//! v1 has no field for air drag: a free-flight environment with drag is rejected by the
//! writer rather than silently dropped.

use std::path::Path;

use estimation::{BodyModel, Conveyor, Environment, FreeFlight, RigidBodyState, Tether};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::plan::{ContactMode, Plan};
use crate::world::{
    Outcome, PadCommand, PadState, World, WorldConfig, WorldError, WorldInit, WorldLog,
};

/// The format tag of this version.
pub const FORMAT_V1: &str = "impact-catching/commands/v1";

/// Replays run this long after the later of the last sample and the end of the judge's
/// stop window after the planned contact (s), so that a hold is seen to last.
pub const REPLAY_TAIL_S: f64 = 0.5;

/// What can go wrong reading, writing, building or replaying a command file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CommandsError {
    /// File I/O.
    #[error("i/o: {0}")]
    Io(#[from] std::io::Error),
    /// Malformed JSON or wrong field types.
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
    /// Another format tag.
    #[error("unsupported format `{found}` (expected `{FORMAT_V1}`)")]
    Format {
        /// The tag in the file.
        found: String,
    },
    /// A field is missing, non-finite or out of range.
    #[error("invalid `{field}`: {reason}")]
    Invalid {
        /// The field.
        field: String,
        /// Why.
        reason: String,
    },
    /// Something v1 cannot express.
    #[error("not representable in v1: {0}")]
    Unrepresentable(String),
    /// The world rejected the replay's set-up or diverged.
    #[error("world: {0}")]
    World(#[from] WorldError),
}

fn invalid(field: &str, reason: impl Into<String>) -> CommandsError {
    CommandsError::Invalid {
        field: field.to_owned(),
        reason: reason.into(),
    }
}

/// The object's initial state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InitialState {
    /// CoM position (m).
    pub position: [f64; 3],
    /// Body-to-world rotation, Hamilton, `[w, x, y, z]`.
    pub quaternion_wxyz: [f64; 4],
    /// CoM velocity (m/s).
    pub velocity: [f64; 3],
    /// Angular velocity, world frame (rad/s).
    pub angular_velocity_world: [f64; 3],
}

/// The environment kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnvironmentKind {
    /// Ballistic flight.
    FreeFlight,
    /// A rope from a world anchor.
    Tether,
    /// A moving belt.
    Conveyor,
}

/// The environment; only the fields of its kind are present.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EnvironmentSpec {
    /// Which environment.
    pub kind: EnvironmentKind,
    /// Rope anchor, world (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tether_anchor: Option<[f64; 3]>,
    /// Rope length (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tether_length_m: Option<f64>,
    /// Rope attachment, body frame from the CoM (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tether_attach_body: Option<[f64; 3]>,
    /// Belt velocity, world, horizontal (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub belt_velocity: Option<[f64; 3]>,
    /// Height of the belt's top surface (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub belt_top_z: Option<f64>,
    /// Friction coefficient between box and belt.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub belt_friction: Option<f64>,
}

/// The object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectSpec {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Edge lengths along the body axes (m).
    pub size_m: [f64; 3],
    /// Inertia about the CoM, body frame, row-major (kg m^2).
    pub inertia_body: [[f64; 3]; 3],
    /// State at t = 0.
    pub initial_state: InitialState,
    /// Environment before (and during) contact.
    pub environment: EnvironmentSpec,
}

/// The pad-object contact parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactSpec {
    /// Coulomb friction coefficient pad-object.
    pub friction: f64,
    /// Pad sphere radius (m).
    pub pad_radius_m: f64,
    /// Pad normal contact stiffness (N/m).
    pub pad_stiffness_n_m: f64,
    /// Pad contact damping ratio (relative to the reduced mass).
    pub pad_damping_ratio: f64,
}

/// One commanded sample of one arm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CommandSample {
    /// Time (s, t = 0 at the object's initial state).
    pub t_s: f64,
    /// Planned contact mode.
    pub mode: ContactMode,
    /// Impedance set point, pad centre (m).
    pub setpoint: [f64; 3],
    /// Stiffness per world axis (N/m).
    pub stiffness_n_m: [f64; 3],
    /// Damping per world axis (N s/m).
    pub damping_ns_m: [f64; 3],
    /// Planned pad-centre position (m).
    pub planned_position: [f64; 3],
    /// Planned force of the pad on the object (N).
    pub planned_force_n: [f64; 3],
}

/// One arm's commands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmCommands {
    /// Arm name.
    pub name: String,
    /// Isotropic effective mass of the pad (kg).
    pub effective_mass_kg: f64,
    /// Pad centre at t = 0 (m).
    pub initial_position: [f64; 3],
    /// Pad velocity at t = 0 (m/s).
    pub initial_velocity: [f64; 3],
    /// Planned contact point, body frame from the CoM (m).
    pub contact_point_body: [f64; 3],
    /// Planned contact normal into the object, body frame.
    pub contact_normal_body: [f64; 3],
    /// Samples, increasing in time.
    pub samples: Vec<CommandSample>,
}

/// A complete `commands.json` v1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandsFile {
    /// [`FORMAT_V1`].
    pub format: String,
    /// Sample period of the arm samples (s).
    pub dt_s: f64,
    /// Gravity (m/s^2).
    pub gravity: [f64; 3],
    /// Planned time of first contact (s).
    pub planned_contact_time_s: f64,
    /// The object.
    pub object: ObjectSpec,
    /// The contact parameters.
    pub contact: ContactSpec,
    /// Two arms (arm 0, arm 1).
    pub arms: Vec<ArmCommands>,
}

/// What [`CommandsFile::from_plan`] needs besides the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandsContext {
    /// Time of `initial_state` on the plan's clock (s); subtracted from the sample times.
    pub t0: f64,
    /// Sample period of the arm samples (s).
    pub dt_s: f64,
    /// Object state at `t0`.
    pub initial_state: RigidBodyState,
    /// Object model.
    pub body: BodyModel,
    /// Environment.
    pub environment: Environment,
    /// The world the commands are for: contact parameters, pad mass, stiffness clamp and
    /// the damping ratio of the written damping `D = 2 zeta sqrt(K m)`.
    pub world: WorldConfig,
    /// Pad states at `t0` (arm 0, arm 1).
    pub pads: [PadState; 2],
    /// Arm names (arm 0, arm 1).
    pub arm_names: [String; 2],
}

/// The result of a replay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    /// The judge's verdict.
    pub outcome: Outcome,
    /// The world's log.
    pub log: WorldLog,
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn finite_all<'a>(
    field: &str,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), CommandsError> {
    if values.into_iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(invalid(field, "not finite"))
    }
}

fn positive(field: &str, x: f64) -> Result<(), CommandsError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("{x} is not positive")))
    }
}

fn environment_spec(environment: &Environment) -> Result<EnvironmentSpec, CommandsError> {
    let mut spec = EnvironmentSpec {
        kind: EnvironmentKind::FreeFlight,
        tether_anchor: None,
        tether_length_m: None,
        tether_attach_body: None,
        belt_velocity: None,
        belt_top_z: None,
        belt_friction: None,
    };
    match environment {
        Environment::FreeFlight(f) => {
            if f.drag_coefficient != 0.0 {
                return Err(CommandsError::Unrepresentable("air drag".to_owned()));
            }
        }
        Environment::Tether(t) => {
            spec.kind = EnvironmentKind::Tether;
            spec.tether_anchor = Some(arr(&t.anchor));
            spec.tether_length_m = Some(t.length);
            spec.tether_attach_body = Some(arr(&t.attachment));
        }
        Environment::Conveyor(c) => {
            spec.kind = EnvironmentKind::Conveyor;
            spec.belt_velocity = Some(arr(&c.belt_velocity));
            spec.belt_top_z = Some(c.belt_height);
            spec.belt_friction = Some(c.friction_coefficient);
        }
        _ => {
            return Err(CommandsError::Unrepresentable(
                "environment variant".to_owned(),
            ))
        }
    }
    Ok(spec)
}

impl EnvironmentSpec {
    /// The environment in the shared vocabulary.
    ///
    /// # Errors
    /// [`CommandsError::Invalid`] when a field of the kind is missing or out of range.
    pub fn to_environment(&self) -> Result<Environment, CommandsError> {
        fn need<T: Copy>(field: &str, x: Option<T>) -> Result<T, CommandsError> {
            x.ok_or_else(|| invalid(field, "missing for this environment kind"))
        }
        let environment = match self.kind {
            EnvironmentKind::FreeFlight => Environment::FreeFlight(FreeFlight::default()),
            EnvironmentKind::Tether => Environment::Tether(Tether::new(
                need("tether_anchor", self.tether_anchor)?.into(),
                need("tether_length_m", self.tether_length_m)?,
                need("tether_attach_body", self.tether_attach_body)?.into(),
            )),
            EnvironmentKind::Conveyor => {
                let mut belt = Conveyor::new(
                    need("belt_top_z", self.belt_top_z)?,
                    need("belt_velocity", self.belt_velocity)?.into(),
                );
                belt.friction_coefficient = need("belt_friction", self.belt_friction)?;
                Environment::Conveyor(belt)
            }
        };
        environment
            .validate()
            .map_err(|e| invalid("environment", e.to_string()))?;
        Ok(environment)
    }
}

/// Linear interpolation of the samples at `t`, held outside; `cursor` speeds up
/// monotone queries.
fn command_at(samples: &[CommandSample], t: f64, cursor: &mut usize) -> Option<PadCommand> {
    let first = samples.first()?;
    let last = samples.last()?;
    let hold = |s: &CommandSample| PadCommand {
        setpoint: s.setpoint.into(),
        stiffness: s.stiffness_n_m.into(),
        damping: Some(s.damping_ns_m.into()),
    };
    if t <= first.t_s {
        return Some(hold(first));
    }
    if t >= last.t_s {
        return Some(hold(last));
    }
    while samples.get(*cursor + 1).is_some_and(|s| s.t_s <= t) {
        *cursor += 1;
    }
    while *cursor > 0 && samples.get(*cursor).is_some_and(|s| s.t_s > t) {
        *cursor -= 1;
    }
    let (a, b) = (samples.get(*cursor)?, samples.get(*cursor + 1)?);
    let span = b.t_s - a.t_s;
    let w = if span > 0.0 { (t - a.t_s) / span } else { 0.0 };
    let lerp = |x: &[f64; 3], y: &[f64; 3]| {
        let (x, y) = (Vector3::from(*x), Vector3::from(*y));
        x + (y - x) * w
    };
    Some(PadCommand {
        setpoint: lerp(&a.setpoint, &b.setpoint),
        stiffness: lerp(&a.stiffness_n_m, &b.stiffness_n_m),
        damping: Some(lerp(&a.damping_ns_m, &b.damping_ns_m)),
    })
}

impl CommandsFile {
    /// The command file of `plan`: per arm, one sample per plan sample with the caller's
    /// `setpoints` (one per sample, e.g. from indirect force control), the plan's stiffness
    /// clamped to the world's limit and the damping `D = 2 zeta sqrt(K m)` the world would
    /// use. Times are shifted so that `ctx.t0` becomes 0.
    ///
    /// # Errors
    /// [`CommandsError::Invalid`] for a plan without two arms, mismatched set-point counts,
    /// empty or unordered samples or non-finite data; [`CommandsError::Unrepresentable`]
    /// for drag.
    pub fn from_plan(
        plan: &Plan,
        ctx: &CommandsContext,
        setpoints: &[Vec<Vector3<f64>>],
    ) -> Result<Self, CommandsError> {
        ctx.world.validate()?;
        ctx.body.validate().map_err(WorldError::from)?;
        if plan.arms.len() != 2 || setpoints.len() != 2 {
            return Err(invalid(
                "arms",
                "need exactly two arms and two set-point lists",
            ));
        }
        let mass = ctx.world.pad_mass_kg;
        let zeta = ctx.world.default_damping_ratio;
        let mut arms = Vec::with_capacity(2);
        for (((arm, points), pad), name) in plan
            .arms
            .iter()
            .zip(setpoints)
            .zip(&ctx.pads)
            .zip(&ctx.arm_names)
        {
            if arm.samples.len() != points.len() {
                return Err(invalid(
                    "setpoints",
                    format!(
                        "{} set points for {} samples",
                        points.len(),
                        arm.samples.len()
                    ),
                ));
            }
            let samples = arm
                .samples
                .iter()
                .zip(points)
                .map(|(s, x)| {
                    let k = s
                        .stiffness
                        .map(|k| k.clamp(0.0, ctx.world.max_stiffness_n_m));
                    CommandSample {
                        t_s: s.t - ctx.t0,
                        mode: s.mode,
                        setpoint: arr(x),
                        stiffness_n_m: arr(&k),
                        damping_ns_m: arr(&k.map(|k| 2.0 * zeta * (k * mass).sqrt())),
                        planned_position: arr(&s.position),
                        planned_force_n: arr(&s.force),
                    }
                })
                .collect();
            arms.push(ArmCommands {
                name: name.clone(),
                effective_mass_kg: mass,
                initial_position: arr(&pad.position),
                initial_velocity: arr(&pad.velocity),
                contact_point_body: arr(&arm.contact_point_body),
                contact_normal_body: arr(&arm.contact_normal_body),
                samples,
            });
        }
        let s = &ctx.initial_state;
        let q = s.orientation.quaternion();
        let inertia = ctx.body.inertia.unwrap_or_else(|| {
            let d = ctx.body.dimensions.component_mul(&ctx.body.dimensions);
            Matrix3::from_diagonal(&Vector3::new(d.y + d.z, d.x + d.z, d.x + d.y))
                * (ctx.body.mass / 12.0)
        });
        let file = Self {
            format: FORMAT_V1.to_owned(),
            dt_s: ctx.dt_s,
            gravity: arr(&ctx.body.gravity),
            planned_contact_time_s: plan.contact_time - ctx.t0,
            object: ObjectSpec {
                mass_kg: ctx.body.mass,
                size_m: arr(&ctx.body.dimensions),
                inertia_body: [0, 1, 2].map(|r| [0, 1, 2].map(|c| inertia[(r, c)])),
                initial_state: InitialState {
                    position: arr(&s.position),
                    quaternion_wxyz: [q.w, q.i, q.j, q.k],
                    velocity: arr(&s.linear_velocity),
                    angular_velocity_world: arr(&s.angular_velocity),
                },
                environment: environment_spec(&ctx.environment)?,
            },
            contact: ContactSpec {
                friction: ctx.world.friction,
                pad_radius_m: ctx.world.pad_radius_m,
                pad_stiffness_n_m: ctx.world.pad_contact_stiffness_n_m,
                pad_damping_ratio: ctx.world.pad_contact_damping_ratio,
            },
            arms,
        };
        file.validate()?;
        Ok(file)
    }

    /// Checks the format tag, two arms, non-empty samples increasing in time, positive
    /// masses, sizes, periods and stiffnesses, non-negative gains and finite numbers.
    ///
    /// # Errors
    /// [`CommandsError::Format`] or [`CommandsError::Invalid`] naming the first bad field.
    pub fn validate(&self) -> Result<(), CommandsError> {
        if self.format != FORMAT_V1 {
            return Err(CommandsError::Format {
                found: self.format.clone(),
            });
        }
        positive("dt_s", self.dt_s)?;
        finite_all("gravity", &self.gravity)?;
        finite_all("planned_contact_time_s", [&self.planned_contact_time_s])?;
        let o = &self.object;
        positive("mass_kg", o.mass_kg)?;
        for s in o.size_m {
            positive("size_m", s)?;
        }
        finite_all("inertia_body", o.inertia_body.iter().flatten())?;
        let st = &o.initial_state;
        finite_all(
            "initial_state",
            st.position
                .iter()
                .chain(&st.quaternion_wxyz)
                .chain(&st.velocity)
                .chain(&st.angular_velocity_world),
        )?;
        let norm = st.quaternion_wxyz.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(invalid("quaternion_wxyz", format!("norm {norm} is not 1")));
        }
        let c = &self.contact;
        positive("pad_radius_m", c.pad_radius_m)?;
        positive("pad_stiffness_n_m", c.pad_stiffness_n_m)?;
        if !(c.friction.is_finite() && c.friction >= 0.0) {
            return Err(invalid("friction", "must be >= 0"));
        }
        if !(c.pad_damping_ratio.is_finite() && c.pad_damping_ratio >= 0.0) {
            return Err(invalid("pad_damping_ratio", "must be >= 0"));
        }
        if self.arms.len() != 2 {
            return Err(invalid(
                "arms",
                format!("{} arms, expected 2", self.arms.len()),
            ));
        }
        for arm in &self.arms {
            positive("effective_mass_kg", arm.effective_mass_kg)?;
            finite_all(
                "arm vectors",
                arm.initial_position
                    .iter()
                    .chain(&arm.initial_velocity)
                    .chain(&arm.contact_point_body)
                    .chain(&arm.contact_normal_body),
            )?;
            if arm.samples.is_empty() {
                return Err(invalid("samples", format!("arm `{}` has none", arm.name)));
            }
            let mut previous = f64::NEG_INFINITY;
            for s in &arm.samples {
                finite_all(
                    "sample",
                    [&s.t_s]
                        .into_iter()
                        .chain(&s.setpoint)
                        .chain(&s.stiffness_n_m)
                        .chain(&s.damping_ns_m)
                        .chain(&s.planned_position)
                        .chain(&s.planned_force_n),
                )?;
                if s.t_s < previous {
                    return Err(invalid(
                        "t_s",
                        format!("arm `{}`: not increasing", arm.name),
                    ));
                }
                previous = s.t_s;
                if s.stiffness_n_m
                    .iter()
                    .chain(&s.damping_ns_m)
                    .any(|x| *x < 0.0)
                {
                    return Err(invalid("stiffness_n_m/damping_ns_m", "must be >= 0"));
                }
            }
        }
        self.object.environment.to_environment()?;
        Ok(())
    }

    /// Pretty-printed JSON.
    ///
    /// # Errors
    /// [`CommandsError::Json`] (not expected for valid data).
    pub fn to_json(&self) -> Result<String, CommandsError> {
        Ok(serde_json::to_string_pretty(self)?)
    }

    /// Parses and validates JSON.
    ///
    /// # Errors
    /// [`CommandsError::Json`] for malformed text, otherwise as [`CommandsFile::validate`].
    pub fn from_json(text: &str) -> Result<Self, CommandsError> {
        let file: Self = serde_json::from_str(text)?;
        file.validate()?;
        Ok(file)
    }

    /// Writes the file to `path`.
    ///
    /// # Errors
    /// [`CommandsError::Io`] or [`CommandsError::Json`].
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), CommandsError> {
        std::fs::write(path, self.to_json()?)?;
        Ok(())
    }

    /// Reads and validates the file at `path`.
    ///
    /// # Errors
    /// [`CommandsError::Io`], then as [`CommandsFile::from_json`].
    pub fn read(path: impl AsRef<Path>) -> Result<Self, CommandsError> {
        Self::from_json(&std::fs::read_to_string(path)?)
    }

    /// The world's initial conditions described by the file.
    ///
    /// # Errors
    /// As [`CommandsFile::validate`].
    pub fn world_init(&self) -> Result<WorldInit, CommandsError> {
        self.validate()?;
        let o = &self.object;
        let st = &o.initial_state;
        let [w, x, y, z] = st.quaternion_wxyz;
        let mut body = BodyModel::uniform_cuboid(o.mass_kg, o.size_m.into());
        body.inertia = Some(Matrix3::from_fn(|r, c| {
            o.inertia_body
                .get(r)
                .and_then(|row| row.get(c))
                .copied()
                .unwrap_or(0.0)
        }));
        body.gravity = self.gravity.into();
        let pads = [0, 1].map(|i| {
            self.arms
                .get(i)
                .map_or_else(PadState::default, |a| PadState {
                    position: a.initial_position.into(),
                    velocity: a.initial_velocity.into(),
                })
        });
        Ok(WorldInit {
            object_state: RigidBodyState {
                position: st.position.into(),
                orientation: UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
                linear_velocity: st.velocity.into(),
                angular_velocity: st.angular_velocity_world.into(),
            },
            body,
            environment: o.environment.to_environment()?,
            pads,
        })
    }

    /// `base` with the file's contact parameters.
    #[must_use]
    pub fn world_config(&self, base: &WorldConfig) -> WorldConfig {
        let mut c = base.clone();
        c.friction = self.contact.friction;
        c.pad_radius_m = self.contact.pad_radius_m;
        c.pad_contact_stiffness_n_m = self.contact.pad_stiffness_n_m;
        c.pad_contact_damping_ratio = self.contact.pad_damping_ratio;
        c
    }
}

/// Runs the world (`config`, with the file's contact parameters and pad masses) from the
/// file's initial state with each pad driven by its interpolated samples, held before the
/// first and after the last, until [`REPLAY_TAIL_S`] after the later of the last sample
/// and `planned_contact_time_s + stop_window_s`; returns the judge's verdict and the log.
///
/// # Errors
/// [`CommandsError::Invalid`]/[`CommandsError::Format`] for a bad file,
/// [`CommandsError::World`] for a bad config or a diverging run.
pub fn replay(file: &CommandsFile, config: &WorldConfig) -> Result<Replay, CommandsError> {
    let init = file.world_init()?;
    let config = file.world_config(config);
    let masses = [0, 1].map(|i| file.arms.get(i).map_or(0.0, |a| a.effective_mass_kg));
    let mut world = World::with_pad_masses(config, init, masses)?;
    let last_sample = file
        .arms
        .iter()
        .filter_map(|a| a.samples.last().map(|s| s.t_s))
        .fold(0.0_f64, f64::max);
    let end =
        last_sample.max(file.planned_contact_time_s + world.config().stop_window_s) + REPLAY_TAIL_S;
    let mut cursors = [0usize; 2];
    while world.time() < end {
        let t = world.time();
        for (arm, (commands, cursor)) in file.arms.iter().zip(cursors.iter_mut()).enumerate() {
            if let Some(cmd) = command_at(&commands.samples, t, cursor) {
                world.set_command(arm, cmd)?;
            }
        }
        world.step()?;
    }
    Ok(Replay {
        outcome: world.outcome(),
        log: world.take_log(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, x: f64) -> CommandSample {
        CommandSample {
            t_s: t,
            mode: ContactMode::Free,
            setpoint: [x, 0.0, 0.0],
            stiffness_n_m: [100.0 * x; 3],
            damping_ns_m: [0.0; 3],
            planned_position: [x, 0.0, 0.0],
            planned_force_n: [0.0; 3],
        }
    }

    #[test]
    fn interpolation_holds_and_interpolates() {
        let s = vec![sample(0.0, 1.0), sample(1.0, 2.0), sample(2.0, 4.0)];
        let mut cursor = 0;
        let at = |t: f64, c: &mut usize| command_at(&s, t, c).map(|c| c.setpoint.x);
        assert_eq!(at(-1.0, &mut cursor), Some(1.0));
        assert_eq!(at(0.5, &mut cursor), Some(1.5));
        assert_eq!(at(1.5, &mut cursor), Some(3.0));
        assert_eq!(at(0.25, &mut cursor), Some(1.25), "going back in time");
        assert_eq!(at(9.0, &mut cursor), Some(4.0));
        assert!(command_at(&[], 0.0, &mut cursor).is_none());
    }
}
