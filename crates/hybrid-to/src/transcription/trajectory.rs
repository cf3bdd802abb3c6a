//! A solved (or guessed) trajectory: per-phase knots with time stamps.

use super::scheme::Collocation;
use crate::solution::SolveStatus;

/// One phase of a trajectory.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhaseTrajectory {
    /// The mode's name.
    pub mode: String,
    /// The phase's time step, s.
    pub dt: f64,
    /// The phase's attributes.
    pub attributes: Vec<f64>,
    /// Time stamps of the phase's knots, s (from the trajectory's start).
    pub times: Vec<f64>,
    /// States at the knots.
    pub states: Vec<Vec<f64>>,
    /// Inputs at the knots.
    pub inputs: Vec<Vec<f64>>,
}

impl PhaseTrajectory {
    /// Start time of the phase, s.
    pub fn start(&self) -> f64 {
        self.times.first().copied().unwrap_or(0.0)
    }

    /// End time of the phase, s.
    pub fn end(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// The interval containing `t` and the fraction `s ∈ [0, 1]` inside it.
    pub(crate) fn locate(&self, t: f64) -> (usize, f64) {
        let k = self.times.len().saturating_sub(1);
        if k == 0 || self.dt <= 0.0 {
            return (0, 0.0);
        }
        let rel = ((t - self.start()) / self.dt).clamp(0.0, k as f64);
        let j = (rel.floor() as usize).min(k - 1);
        (j, rel - j as f64)
    }
}

/// A trajectory and, when it came from a solve, the solver's statistics.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Trajectory {
    /// The collocation scheme it was transcribed with.
    pub scheme: Collocation,
    /// The phases in time order.
    pub phases: Vec<PhaseTrajectory>,
    /// Objective value, if this came from a solve.
    pub objective: Option<f64>,
    /// How the solve ended, if this came from a solve.
    pub status: Option<SolveStatus>,
    /// Solver iterations.
    pub iterations: usize,
    /// Solve wall time, s.
    pub solve_time_s: f64,
    /// Constraint multipliers of the NLP, in its row order.
    pub constraint_multipliers: Vec<f64>,
}

impl Trajectory {
    /// Total duration, s.
    pub fn duration(&self) -> f64 {
        self.phases.last().map(PhaseTrajectory::end).unwrap_or(0.0)
    }

    /// The phase active at `t` (the later one at a switching instant),
    /// clamped to the trajectory's span.
    pub fn phase_at(&self, t: f64) -> Option<usize> {
        if self.phases.is_empty() {
            return None;
        }
        let last = self.phases.len() - 1;
        Some(self.phases.iter().position(|p| t < p.end()).unwrap_or(last))
    }

    /// State and input at `t` by linear interpolation between knots, held
    /// outside the span. For the scheme's own (higher-order) state
    /// interpolant use
    /// [`TrajectoryProblem::state_at`](super::TrajectoryProblem::state_at).
    pub fn sample(&self, t: f64) -> Option<(Vec<f64>, Vec<f64>)> {
        let phase = &self.phases[self.phase_at(t)?];
        let (j, s) = phase.locate(t);
        let lerp = |a: &[f64], b: &[f64]| -> Vec<f64> {
            a.iter().zip(b).map(|(x, y)| x + s * (y - x)).collect()
        };
        let x0 = phase.states.get(j)?;
        let x1 = phase.states.get(j + 1).unwrap_or(x0);
        let u0 = phase.inputs.get(j)?;
        let u1 = phase.inputs.get(j + 1).unwrap_or(u0);
        Some((lerp(x0, x1), lerp(u0, u1)))
    }
}
