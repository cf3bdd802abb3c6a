//! The catching pipeline of the paper's Fig. 3, end to end.
//!
//! # Problem
//! Given noisy 250 Hz poses `z_k = (p_k, q_k)` of a box moving in a known environment
//! (free flight, tether, conveyor), command two iiwa 14 arms so that their pads meet
//! the box at impact-aware contact points and stop it:
//!
//! ```text
//! z_k ─EKF→ x̂(t) ─predict→ {x(t_i)} ─argmin_i |p(t_i) − c_ws|→ x(t_c)
//!     ─CD-SQP→ (r_k, ν_k) ─MMTO→ {x_k(t), F_k(t), K_k(t)}
//!     ─x_d = x + F/K + (m ẍ + D ẋ)/K→ ─differential IK→ (q_k, K_k, D_k)
//! ```
//!
//! `c_ws` is the midpoint of the two arms' workspace centres (joint 2 of each arm).
//!
//! # Features
//! - [`perception`]: EKF + predictor (the scenario's environment model), knot
//!   selection, CD-SQP contact selection on the box mesh, each module timed, giving a
//!   [`PlanningInput`](crate::plan::PlanningInput).
//! - [`control`]: per-tick indirect force-control set points with the impedance
//!   feed-forward and a dual-arm IK with the iiwa 14's joint limits, reporting the
//!   joint-velocity ratio to the limits.
//! - [`system`]: the closed loop with the simulated world (observe at 250 Hz, first
//!   plan after 0.1 s, warm re-plans until contact, control at 1 kHz; in contact the
//!   pads follow the object's measured drift along the normals and press harder while
//!   it slides, see [`ContactAdjustment`]), its records, `catch.json` and
//!   `commands.json`; joints go through a [`JointLink`] (directly, or through FRI in
//!   the `catch_fri` example).
//! - [`timeline`]: per-module timings and the `timing_ms` block of `catch.json`.
//!
//! # Limitations
//! - The contact time and contacts are selected once, at the first plan, unless
//!   [`PerceptionSettings::refresh_on_replan`](perception::PerceptionSettings::refresh_on_replan) is set.
//! - The plan is not re-made in contact: after the first touch the pads follow the last
//!   plan, adjusted only along the contact normals.
//! - The feed-forward assumes the pad's effective mass is known
//!   ([`ControlSettings::effective_mass_kg`](control::ControlSettings::effective_mass_kg)).

pub mod capture;
pub mod control;
mod error;
pub mod layout;
pub mod perception;
pub mod report;
pub mod system;
pub mod timeline;
mod worker;

pub use capture::{Capture, CaptureSettings};
pub use control::{
    setpoint_from_sample, ArmCommand, CartesianSetpoint, ContactAdjustment, ControlSettings,
    ControlTick, DualArmController,
};
pub use error::{PipelineError, Result};
pub use layout::RobotLayout;
pub use perception::{
    facing_face_centres, nearest_knot, Perceived, Perception, PerceptionSettings, PerceptionTimings,
};
pub use report::CatchReport;
pub use system::{
    ArmRecord, CatchRun, CatchingSystem, DirectLink, JointLink, SystemSettings, TickRecord,
};
pub use timeline::{median, PlanEvent, Timeline, TimingMs};
