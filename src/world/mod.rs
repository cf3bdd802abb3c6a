//! The simulated world that judges the catching system (issue #9, section 4).
//!
//! Neither the planner nor the estimator sees inside it: they get noisy poses from
//! [`World::observe`] and drive the pads through [`World::set_command`].
//!
//! # Model
//! * **Object**: a rigid cuboid (mass `m`, body inertia `I`, half extents `h`) under gravity
//!   with torque-free Euler dynamics, orientation a unit quaternion integrated on SO(3)
//!   (see [`object`](self) docs in the source: symplectic Euler in translation, exact
//!   angular-momentum balance and a midpoint rotation, renormalised every step).
//! * **Environment** ([`estimation::Environment`]): free flight with optional quadratic
//!   drag; a tether (massless rope as a stiff damped *unilateral* spring, `T = max(0, k e +
//!   c e')` for stretch `e > 0`, slack otherwise); a conveyor belt (unbounded plane at
//!   `belt_top_z` moving at `belt_velocity`, penalty contact at the 8 box corners with
//!   regularised Coulomb friction relative to the belt).
//! * **Pads**: two spheres of radius `r` and isotropic effective mass `m_p`,
//!   gravity-compensated, `m_p x'' = K (x_s - x) - D x' + F_c` per axis with `K` clamped to
//!   the iiwa's 5000 N/m and `D = 2 zeta sqrt(K m_p)` unless commanded (implicit in `K`, `D`).
//! * **Pad-object contact**: sphere against oriented box (closest point, penetration
//!   `delta`), `F_n = max(0, k delta + c delta')` with `c = 2 zeta_c sqrt(k m_red)`,
//!   `m_red = m m_p / (m + m_p)`, and regularised Coulomb friction (linearly implicit, see
//!   [`contact`](self) docs). Forces act on both bodies; the object also gets the torque.
//!   A contact starting inside a step acts for the fraction of the step spent in contact,
//!   and the damper uses the penetration rate extrapolated half a step (symplectic Euler's
//!   velocities lag its positions), so peak forces converge in the step.
//! * **Motion capture**: `(p + n_p, Exp(n_r) q)`, Gaussian, 1 mm and 0.5 deg by default,
//!   sampled whenever the caller asks (the pipeline asks at 250 Hz).
//! * **Judge** ([`Outcome`]): caught when stopped (< 0.05 m/s relative to the belt on the
//!   conveyor) within 1 s of first contact to the end of the run, no pad losing contact for
//!   more than 20 ms after the first 0.1 s, not dropped.
//!
//! All parameters are in [`WorldConfig`], with units, defaults and reasons.
//!
//! # Limitations
//! * Pads do not collide with each other, with the belt or with the rope; the rope does not
//!   touch the box except at its attachment.
//! * Friction is regularised (a held object creeps below `friction_regularisation_m_s`),
//!   not a stick-slip model; there is no rolling or torsional friction at the pads.
//! * The box is a perfect cuboid; the corner contacts against the belt are the only
//!   contact points there (no edge-face contact beyond corners).
//! * Arms are point masses under impedance: no joint limits, kinematics or torque limits.

mod config;
mod contact;
mod environment;
mod error;
mod judge;
mod log;
mod object;
mod pad;
mod sensor;

pub use config::WorldConfig;
pub use error::WorldError;
pub use judge::{Failure, Outcome};
pub use log::{LogSample, WorldLog};
pub use pad::{PadCommand, PadState};

use estimation::{BodyModel, Environment, PoseMeasurement, RigidBodyState};
use nalgebra::Vector3;
use rand::Rng;
use serde::{Deserialize, Serialize};

use contact::{normal_force, sphere_box, Friction};
use environment::EnvironmentModel;
use judge::{Judge, StepObservation};
use object::RigidBox;
use pad::Pad;

/// Initial conditions of a run (t = 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldInit {
    /// Object state at t = 0.
    pub object_state: RigidBodyState,
    /// Object mass, inertia (uniform cuboid if `None`), size and gravity.
    pub body: BodyModel,
    /// What holds or carries the object besides the pads.
    pub environment: Environment,
    /// Pad states at t = 0 (arm 0, arm 1).
    pub pads: [PadState; 2],
}

/// The simulated world: object, environment, two pads, contacts, sensor, log and judge.
#[derive(Debug, Clone)]
pub struct World {
    config: WorldConfig,
    steps: u64,
    object: RigidBox,
    environment: EnvironmentModel,
    pads: [Pad; 2],
    pad_contact_damping: [f64; 2],
    /// Penetration rate of each pad contact at the previous step (None when apart).
    previous_rate: [Option<f64>; 2],
    contact_force: [Vector3<f64>; 2],
    normal_force: [f64; 2],
    judge: Judge,
    log: WorldLog,
    next_log: f64,
}

fn arm_index(arm: usize) -> Result<usize, WorldError> {
    if arm < 2 {
        Ok(arm)
    } else {
        Err(WorldError::InvalidArm { arm })
    }
}

impl World {
    /// A world in the initial conditions `init` with parameters `config`; both pads start
    /// with zero stiffness at their initial positions until commanded.
    ///
    /// # Errors
    /// [`WorldError::InvalidParameter`] for a bad config, [`WorldError::Model`] for a bad
    /// body or environment, [`WorldError::NonFinite`] for non-finite states,
    /// [`WorldError::UnsupportedEnvironment`] for an environment the world cannot simulate.
    pub fn new(config: WorldConfig, init: WorldInit) -> Result<Self, WorldError> {
        let masses = [config.pad_mass_kg; 2];
        Self::with_pad_masses(config, init, masses)
    }

    /// As [`World::new`] with a separate effective mass per pad (kg).
    pub(crate) fn with_pad_masses(
        config: WorldConfig,
        init: WorldInit,
        pad_masses: [f64; 2],
    ) -> Result<Self, WorldError> {
        config.validate()?;
        if pad_masses.iter().any(|m| !(m.is_finite() && *m > 0.0)) {
            return Err(WorldError::invalid("effective_mass_kg", "must be positive"));
        }
        let object = RigidBox::new(&init.body, &init.object_state)?;
        let environment = EnvironmentModel::new(&init.environment, object.mass, &config)?;
        let [p0, p1] = init.pads;
        let pads = [Pad::new(pad_masses[0], p0)?, Pad::new(pad_masses[1], p1)?];
        let damping = |mp: f64| {
            let reduced = object.mass * mp / (object.mass + mp);
            2.0 * config.pad_contact_damping_ratio
                * (config.pad_contact_stiffness_n_m * reduced).sqrt()
        };
        let pad_contact_damping = [damping(pad_masses[0]), damping(pad_masses[1])];
        let mut world = Self {
            judge: Judge::new(&config),
            next_log: 0.0,
            config,
            steps: 0,
            object,
            environment,
            pads,
            pad_contact_damping,
            previous_rate: [None; 2],
            contact_force: [Vector3::zeros(); 2],
            normal_force: [0.0; 2],
            log: WorldLog::default(),
        };
        world.record();
        Ok(world)
    }

    /// The parameters.
    #[must_use]
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// Simulated time (s).
    #[must_use]
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.config.dt_s
    }

    /// The object's true state.
    #[must_use]
    pub fn object_state(&self) -> RigidBodyState {
        self.object.state()
    }

    /// The object's body-frame inertia actually simulated (kg m^2).
    #[must_use]
    pub fn object_inertia(&self) -> nalgebra::Matrix3<f64> {
        self.object.inertia_body()
    }

    /// Kinetic energy of object and pads (J).
    #[must_use]
    pub fn kinetic_energy(&self) -> f64 {
        self.object.kinetic_energy() + self.pads.iter().map(Pad::kinetic_energy).sum::<f64>()
    }

    /// The state of pad `arm` (0 or 1).
    ///
    /// # Errors
    /// [`WorldError::InvalidArm`] for another index.
    pub fn pad_state(&self, arm: usize) -> Result<PadState, WorldError> {
        let arm = arm_index(arm)?;
        self.pads
            .get(arm)
            .map(|p| p.state)
            .ok_or(WorldError::InvalidArm { arm })
    }

    /// The force pad `arm` exerted on the object during the last step (normal plus
    /// friction, world frame, N).
    ///
    /// # Errors
    /// [`WorldError::InvalidArm`] for another index.
    pub fn contact_force(&self, arm: usize) -> Result<Vector3<f64>, WorldError> {
        let arm = arm_index(arm)?;
        self.contact_force
            .get(arm)
            .copied()
            .ok_or(WorldError::InvalidArm { arm })
    }

    /// The normal contact force of pad `arm` during the last step (N).
    ///
    /// # Errors
    /// [`WorldError::InvalidArm`] for another index.
    pub fn normal_force(&self, arm: usize) -> Result<f64, WorldError> {
        let arm = arm_index(arm)?;
        self.normal_force
            .get(arm)
            .copied()
            .ok_or(WorldError::InvalidArm { arm })
    }

    /// Commands pad `arm`: set point, stiffness (clamped to the iiwa limit) and damping
    /// (critically damped by default). Holds until the next command.
    ///
    /// # Errors
    /// [`WorldError::InvalidArm`], [`WorldError::NonFinite`] or
    /// [`WorldError::InvalidParameter`] (negative stiffness or damping); the pad keeps its
    /// previous command then.
    pub fn set_command(&mut self, arm: usize, command: PadCommand) -> Result<(), WorldError> {
        let arm = arm_index(arm)?;
        command.validate()?;
        let (max_k, zeta) = (
            self.config.max_stiffness_n_m,
            self.config.default_damping_ratio,
        );
        let pad = self
            .pads
            .get_mut(arm)
            .ok_or(WorldError::InvalidArm { arm })?;
        pad.command(&command, max_k, zeta);
        Ok(())
    }

    /// A motion-capture sample of the object's pose now, with the configured noise.
    pub fn observe<R: Rng + ?Sized>(&self, rng: &mut R) -> PoseMeasurement {
        sensor::measure(
            rng,
            self.time(),
            &self.object.state(),
            self.config.noise_position_m,
            self.config.noise_orientation_rad,
        )
    }

    /// The log so far (one sample per `log_interval_s`, the first at t = 0).
    #[must_use]
    pub fn log(&self) -> &WorldLog {
        &self.log
    }

    /// Takes the log out of the world, leaving it empty.
    pub fn take_log(&mut self) -> WorldLog {
        std::mem::take(&mut self.log)
    }

    /// The judge's verdict on the run so far.
    #[must_use]
    pub fn outcome(&self) -> Outcome {
        self.judge.outcome()
    }

    /// Advances by `duration` (s), rounded to whole steps (at least one for a positive
    /// duration).
    ///
    /// # Errors
    /// [`WorldError::InvalidParameter`] for a negative or non-finite duration,
    /// [`WorldError::Diverged`] if the state stops being finite.
    pub fn advance(&mut self, duration: f64) -> Result<(), WorldError> {
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(WorldError::invalid("duration", format!("{duration} s")));
        }
        let steps = (duration / self.config.dt_s).round() as u64;
        let steps = if duration > 0.0 { steps.max(1) } else { 0 };
        for _ in 0..steps {
            self.step()?;
        }
        Ok(())
    }

    /// Advances until `t` (s), rounded to whole steps; nothing if `t` is not ahead.
    ///
    /// # Errors
    /// As [`World::advance`].
    pub fn advance_to(&mut self, t: f64) -> Result<(), WorldError> {
        if !t.is_finite() {
            return Err(WorldError::non_finite("target time"));
        }
        self.advance((t - self.time()).max(0.0))
    }

    /// One integration step of `dt_s`.
    ///
    /// # Errors
    /// [`WorldError::Diverged`] if the state stops being finite.
    pub fn step(&mut self) -> Result<(), WorldError> {
        let h = self.config.dt_s;
        let radius = self.config.pad_radius_m;
        let object = &self.object;
        let contacts = self.pads.each_ref().map(|pad| {
            sphere_box(
                &pad.state.position,
                radius,
                &object.position,
                &object.orientation,
                &object.half_extents,
            )
        });
        let (corners, n_corners) = self.environment.belt_corners(object);
        let belt = corners.get(..n_corners).unwrap_or(&[]);
        let share = n_corners + contacts.iter().flatten().count();
        let mut wrench = self.environment.wrench(object, belt, share, h);
        let friction = Friction {
            mu: self.config.friction,
            v_eps: self.config.friction_regularisation_m_s,
            h,
        };
        let mut on_pad = [Vector3::zeros(); 2];
        let mut normal = [0.0; 2];
        let mut approach = [None; 2];
        for (arm, contact) in contacts.iter().enumerate() {
            let (Some(c), Some(pad)) = (contact, self.pads.get(arm)) else {
                continue;
            };
            let relative = pad.state.velocity - object.point_velocity(&c.lever);
            let rate = -c.normal.dot(&relative);
            let inverse_pad = 1.0 / pad.mass;
            // Time-centred damping: in symplectic Euler the velocity lags the position by
            // half a step, so the damper uses the rate extrapolated to the position's time,
            // `rate + (rate - previous rate) / 2` (the plain rate once contact begins).
            // Without it the damper (and the peak force) is markedly less accurate in h.
            let damping = self.pad_contact_damping.get(arm).copied().unwrap_or(0.0);
            let previous = self
                .previous_rate
                .get(arm)
                .copied()
                .flatten()
                .unwrap_or(rate);
            let centred_rate = 1.5 * rate - 0.5 * previous;
            // A contact that starts within this step acts for the part of it spent in
            // contact (penetration / (rate h)); this removes the onset's grid-phase error.
            let onset = if rate > 0.0 && c.depth < rate * h {
                c.depth / (rate * h)
            } else {
                1.0
            };
            let k = self.config.pad_contact_stiffness_n_m;
            let f_n = onset * normal_force(k, damping, c.depth, centred_rate);
            let slip = -(relative - c.normal * c.normal.dot(&relative));
            let f_t = friction.force(&slip, f_n, |t| {
                share as f64 * object.inverse_mass_along(&c.lever, t) + inverse_pad
            });
            let force = -c.normal * f_n + f_t;
            wrench.add_at(&force, &c.lever);
            on_pad[arm] = -force;
            normal[arm] = f_n;
            approach[arm] = Some(rate);
        }
        self.previous_rate = approach;
        self.object.step(h, &wrench.force, &wrench.torque);
        for (pad, force) in self.pads.iter_mut().zip(on_pad.iter()) {
            pad.step(h, force);
        }
        self.steps += 1;
        self.contact_force = on_pad.map(|f| -f);
        self.normal_force = normal;
        let finite = self.object.is_finite()
            && self.pads.iter().all(|p| {
                p.state
                    .position
                    .iter()
                    .chain(p.state.velocity.iter())
                    .all(|x| x.is_finite())
            });
        if !finite {
            return Err(WorldError::Diverged { t: self.time() });
        }
        let frame = if self.config.judge_relative_to_belt {
            self.environment.reference_velocity()
        } else {
            Vector3::zeros()
        };
        let speed = (self.object.velocity - frame).norm();
        self.judge.observe(StepObservation {
            t: self.time(),
            normal_force: normal,
            approach_speed: approach,
            speed,
            angular_speed: self.object.angular_velocity().norm(),
            height: self.object.position.z,
        });
        if self.time() >= self.next_log - 0.5 * h {
            self.record();
        }
        Ok(())
    }

    fn record(&mut self) {
        let [a, b] = &self.pads;
        self.log.samples.push(LogSample {
            t: self.time(),
            object: self.object.state(),
            pads: [a.state, b.state],
            contact_force_n: self.contact_force,
            normal_force_n: self.normal_force,
            setpoint: [a.setpoint, b.setpoint],
            stiffness_n_m: [a.stiffness, b.stiffness],
        });
        self.next_log = self.time() + self.config.log_interval_s;
    }
}
