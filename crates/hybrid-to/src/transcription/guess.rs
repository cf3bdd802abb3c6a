//! Initial guesses for a transcribed trajectory.

use super::trajectory::Trajectory;

/// Where the solver starts.
#[derive(Debug, Clone, PartialEq)]
pub enum InitialGuess<'a> {
    /// States interpolated linearly from `start` to `end` over the knots (in
    /// knot order), every input equal to `input`; time steps and attributes
    /// at their phases' initial values.
    Interpolate {
        /// State at the first knot.
        start: Vec<f64>,
        /// State at the last knot.
        end: Vec<f64>,
        /// Input at every knot.
        input: Vec<f64>,
    },
    /// Explicit states and inputs at every global knot.
    Knots {
        /// One state per knot.
        states: Vec<Vec<f64>>,
        /// One input per knot.
        inputs: Vec<Vec<f64>>,
    },
    /// A previous trajectory shifted in time, for re-planning: the knot at
    /// time `t` takes the previous trajectory's value at `t + shift`
    /// (held past its end); time steps and attributes are the previous
    /// ones. The phases must match.
    Shifted {
        /// The previous plan.
        previous: &'a Trajectory,
        /// How far time has advanced, s.
        shift: f64,
    },
}
