//! Rigid-body state estimation from pose measurements and motion prediction under
//! environment models (challenge C1 of the impact-aware bimanual catching paper).
//!
//! # Problem
//! The state is `x = (p, q, v, omega)`: COM position `p` (world, m), body-to-world unit
//! quaternion `q`, COM velocity `v` (m/s) and **world-frame** angular velocity `omega`
//! (rad/s), with `dq/dt = 1/2 (0, omega) (x) q`. Its error is the 12-vector
//! `dx = (dp, dtheta, dv, domega)` with `q = Exp(dtheta) q_hat` (left, world frame).
//!
//! Dynamics (body of mass `m`, body-frame inertia `I`, gravity `g`):
//! * free flight: `m dv/dt = m g - K |v| v` (optional drag), torque-free Euler
//!   `I dw_b/dt = -w_b x I w_b` in the body frame (constant `omega` if `I` is unknown);
//! * tether: `m dv/dt = m g - lambda n`, `I_w domega/dt = -omega x I_w omega - lambda r x n`
//!   with `r = R a_b` the attachment lever, `n` the unit tether direction and the tension
//!   `lambda` from `d^2/dt^2 |p + r - anchor|^2 = 0`;
//! * conveyor: free flight above the belt; in contact a soft (critically damped) vertical
//!   contact, Coulomb sliding towards the belt velocity and Coulomb yaw friction
//!   ([`Conveyor`]).
//!
//! Measurements are `z_k = (p + n_p, Exp(n_r) q)` at arbitrary increasing times, with
//! `n_p ~ N(0, sigma_p^2 I)`, `n_r ~ N(0, sigma_r^2 I)`.
//!
//! # Features
//! * [`Ekf`]: error-state EKF on SO(3) whose process model *is* the environment model
//!   (tether-aware for swings), initialised by a Gauss-Newton fit of the model to the first
//!   samples (covariance `(J^T W J)^-1`), refitted over a short batch window (default
//!   0.25 s) so that the early estimates are the maximum-likelihood ones,
//!   chi-square gating and outlier counting, typed rejection of bad timestamps and
//!   non-unit or non-finite quaternions (renormalised when close), gaps bridged by
//!   prediction and quaternion sign flips ignored.
//! * [`Predictor`]: the future trajectory at requested knot times (fixed-step RK4 with
//!   quaternion renormalisation; the tether constraint restored by projection each step).
//! * Speed: on x86-64 CPUs with AVX2 and FMA (detected at run time) the filter's dense
//!   covariance kernels (the tether's 10 x 10 congruence and its pose update) run compiled
//!   for them with fused multiply-adds; elsewhere the portable SSE2 code runs, and the two
//!   agree to round-off (about 1e-15 relative).
//! * [`dataset`]: readers for the shared CSV trajectory format.
//! * [`evaluation`]: scoring a run against ground truth, and the Cramer-Rao bound of a
//!   ballistic fit ([`evaluation::BallisticBound`]) that limits the free-flight accuracy.
//!
//! # Limitations
//! * Inertia, mass, drag coefficient, tether geometry and belt parameters are known
//!   inputs, not estimated.
//! * The tether is a rigid rod: a slack rope (negative tension) is not modelled.
//! * The conveyor contact model is a compact approximation (decoupled sliding and yaw
//!   friction, no lift-off after landing, uniform pressure); it is not a contact solver.
//! * After the batch window the EKF linearises once per measurement (no iterations).
//! * In the batch window the model is treated as deterministic: process noise only enters
//!   the covariance, not the fit. Keep the window short when the model is approximate.
//! * An outlier inside the first `init_samples` is found only if the model fit of those
//!   samples exposes it (worst residual above the gate).

mod body;
pub mod dataset;
mod dynamics;
mod environment;
mod error;
pub mod evaluation;
mod filter;
mod measurement;
mod predictor;
mod simd;
mod sparse;
mod state;

pub use body::BodyModel;
pub use environment::{Conveyor, Environment, FreeFlight, Tether};
pub use error::{EstimationError, Result};
pub use filter::settings::{EkfSettings, CHI2_6DOF_999};
pub use filter::{Ekf, Estimate, FilterStats, UpdateOutcome};
pub use measurement::PoseMeasurement;
pub use predictor::{Predictor, PredictorSettings, TrajectoryKnot};
pub use state::{block, Covariance, ErrorVector, RigidBodyState};

/// The common imports.
pub mod prelude {
    pub use crate::{
        BodyModel, Conveyor, Ekf, EkfSettings, Environment, Estimate, EstimationError, FreeFlight,
        PoseMeasurement, Predictor, PredictorSettings, RigidBodyState, Tether, TrajectoryKnot,
        UpdateOutcome,
    };
}
