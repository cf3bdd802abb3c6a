//! Multi-mode trajectory optimisation: modes, phases, transitions and
//! collocation transcription into an NLP.
//!
//! # The problem
//! A trajectory is a sequence of *phases* `p = 0 … P-1`. Phase `p` holds one
//! *mode* `M_p` over `K_p` intervals; its knots carry a state `x ∈ R^nx` and
//! an input `u ∈ R^nu`, and the phase carries attributes `a_p ∈ R^na` (e.g. a
//! stiffness parameter) and a time step `ΔT_p ∈ [ΔT_l, ΔT_u]` shared by its
//! intervals (phase-based parameterisation: the phase lasts `K_p ΔT_p`, and
//! both `ΔT_p` and `a_p` are decision variables). Per interval the mode's
//! dynamics `ẋ = f_M(x, a, u)` are enforced by a collocation defect:
//!
//! ```text
//! explicit Euler    x₁ − x₀ − ΔT f₀                                 = 0
//! trapezoidal       x₁ − x₀ − ΔT/2 (f₀ + f₁)                         = 0
//! Hermite–Simpson   x₁ − x₀ − ΔT/6 (f₀ + 4 f_c + f₁)                 = 0,
//!                   x_c = (x₀ + x₁)/2 + ΔT/8 (f₀ − f₁),  u_c = (u₀ + u₁)/2
//! ```
//!
//! Between phases a [`Transition`] decides what happens at the switch:
//! `Continuous` shares the boundary knot; `Jump` gives each side its own knot
//! and ties only the listed components together, so that, e.g., velocities
//! may jump at an impact (the paper's eq. 23: the acceleration integration is
//! skipped at a free → contact switch).
//!
//! Costs and constraints attach to knots (path constraints, point
//! constraints at a given knot), to phases (integral costs, by the
//! trapezoidal rule with the phase's `ΔT`), to transitions (functions of the
//! two boundary knots) or to the whole trajectory (any variables, through
//! [`TranscriptionBuilder::model`]).
//!
//! # Use
//! 1. Describe the schedule: [`Dims`], [`Phase`]s and [`Transition`]s in a
//!    [`Schedule`], and pick a [`Collocation`] scheme.
//! 2. [`TranscriptionBuilder::new`] creates the variables and records the
//!    dynamics; add terms with its methods; [`TranscriptionBuilder::build`]
//!    gives a [`TrajectoryProblem`], an [`Nlp`](crate::Nlp).
//! 3. Set the initial guess ([`InitialGuess`]: interpolation, explicit
//!    knots, or a previous [`Trajectory`] shifted in time), solve with any
//!    solver of the crate, and read the result back as a [`Trajectory`]
//!    (time stamps per knot, interpolation at any `t`, serde JSON).
//!
//! The NLP keeps the block-banded structure of the transcription: every
//! term reads the variables of one or two neighbouring knots (plus its
//! phase's `ΔT` and attributes), so the Jacobian and Hessian stay sparse.
//!
//! # Limitations
//! - `nx`, `nu` and `na` are the same in every mode; a mode that does not
//!   use an input pins it with bounds (e.g. zero force in free flight).
//!   Fixed variables stay in the NLP: the solvers handle `x_l = x_u`.
//! - Dynamics and terms are recorded once (see [`crate::model`]): they must
//!   not branch on values.

mod builder;
mod guess;
mod layout;
mod mode;
mod problem;
pub mod rigid_body;
mod scheme;
mod trajectory;

pub use builder::{KnotArgs, KnotSelector, TranscriptionBuilder, TransitionArgs};
pub use guess::InitialGuess;
pub use layout::{KnotId, KnotVars, Layout};
pub use mode::{Dims, Mode, Phase, ScalarRange, Schedule, Transition};
pub use problem::TrajectoryProblem;
pub use scheme::Collocation;
pub use trajectory::{PhaseTrajectory, Trajectory};

use crate::model::ModelError;
use thiserror::Error;

/// What can go wrong while describing or transcribing a trajectory.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TranscriptionError {
    /// The schedule has no phase.
    #[error("the schedule has no phase")]
    NoPhase,
    /// A phase has no interval.
    #[error("phase {phase} has no interval")]
    EmptyPhase {
        /// Index of the phase.
        phase: usize,
    },
    /// A vector has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    WrongLength {
        /// What was given.
        what: String,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// Bounds are crossed, NaN, or a time step is not positive.
    #[error("invalid {what}: {reason}")]
    InvalidBounds {
        /// Which bounds.
        what: String,
        /// Why they are invalid.
        reason: String,
    },
    /// A phase, knot or transition index does not exist.
    #[error("{what} {index} does not exist (there are {count})")]
    OutOfRange {
        /// What was indexed.
        what: String,
        /// The index given.
        index: usize,
        /// How many there are.
        count: usize,
    },
    /// A value is NaN or infinite where a finite one is needed.
    #[error("{what} is not finite")]
    NonFinite {
        /// What was given.
        what: String,
    },
    /// The number of transitions does not match the phases.
    #[error("{phases} phases need {expected} transitions, got {got}")]
    TransitionCount {
        /// Number of phases.
        phases: usize,
        /// Transitions expected (`phases - 1`).
        expected: usize,
        /// Transitions given.
        got: usize,
    },
    /// The underlying model rejected a term.
    #[error(transparent)]
    Model(#[from] ModelError),
}
