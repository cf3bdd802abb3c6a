//! Impact-aware bimanual catching of large-momentum objects.
//!
//! The root package assembles the workspace crates into the catching system of the
//! reference paper (Fig. 3): noisy 250 Hz poses `z_k` of a box moving in a known
//! environment go through an EKF and a predictor to the state `x(t_c)` at the knot
//! nearest the arms' catch target; CD-SQP picks the contacts `(r_k, ν_k)` there; an
//! impact-aware multi-mode trajectory optimisation (free → soft → stiff) plans each
//! pad's motion, force and stiffness, re-planned warm on every new estimate until
//! contact; indirect force control (`x_d = x + F/K` plus the impedance feed-forward)
//! and a dual-arm differential IK turn the plan into joint commands and stiffness for
//! two iiwa 14 arms, which a simulated world (the judge) or the FRI driver executes.
//!
//! - [`pipeline`]: the closed loop ([`pipeline::CatchingSystem`]), perception,
//!   control, timings, `catch.json`.
//! - [`planner`]: the catching MMTO, impact-aware and impact-agnostic, with its
//!   documented, serialisable [`planner::PlannerConfig`].
//! - [`world`]: the simulated judge (rigid box, tether / belt / free flight, two
//!   impedance-driven pads, compliant contacts with friction, motion-capture noise).
//! - [`scenario`]: the paper's conveyor, swing, tumble and flying boxes, nominal and
//!   randomised.
//! - [`commands`]: `commands.json` (what was commanded, for other simulators) and its
//!   replay; [`mmto_reference`]: the paper's MMTO as the exact reference NLP.
//!
//! # Example
//!
//! One randomised swing with the impact-aware planner, judged by the world:
//!
//! ```no_run
//! use impact_catching::pipeline::{CatchingSystem, SystemSettings};
//! use impact_catching::planner::PlannerVariant;
//! use impact_catching::scenario::Scenario;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let setup = Scenario::Swing.randomised(1042);
//! let run = CatchingSystem::new(&setup, PlannerVariant::Aware, 1042, SystemSettings::default())?
//!     .run()?;
//! println!(
//!     "caught: {}, peak forces {:.0} / {:.0} N, re-plans {} at {:.2} ms median",
//!     run.report.caught,
//!     run.report.peak_force_n[0],
//!     run.report.peak_force_n[1],
//!     run.report.replans,
//!     run.report.replan_ms_median,
//! );
//! # Ok(())
//! # }
//! ```
//!
//! # Limitations
//! - The contact plan is open loop: re-plans stop at contact, and the pads follow the
//!   last plan adjusted along the contact normals and by the slip squeeze.
//! - The world's pads are spheres without torsional friction: a box gripped off its
//!   centre can spin about the line through both contacts (the tumbling and flying
//!   boxes are not caught; see the README).

pub use contact;
pub use estimation;
pub use hybrid_to;
pub use iiwa_driver;
pub use impact;

pub mod commands;
pub mod mmto_reference;
pub mod pipeline;
pub mod plan;
pub mod planner;
pub mod scenario;
pub mod world;
