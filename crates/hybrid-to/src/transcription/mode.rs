//! What the user declares: sizes, modes, phases and transitions.

use super::TranscriptionError;
use crate::model::Scalar;

/// Sizes per knot, the same in every mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Dims {
    /// State dimension `nx`.
    pub nx: usize,
    /// Input dimension `nu` (per knot).
    pub nu: usize,
    /// Attribute dimension `na` (per phase, e.g. a stiffness parameter).
    pub na: usize,
}

/// A mode selects the dynamics that hold over a phase.
///
/// Usually a user enum (generic methods are not object-safe), e.g. the
/// paper's tuple of dynamics, control and planning mode. `dynamics` is
/// recorded symbolically once per interval and evaluated in `f64` when a
/// trajectory is interpolated, so it must not branch on values.
pub trait Mode: Clone + std::fmt::Debug {
    /// A short name for logs and serialised trajectories.
    fn name(&self) -> String;

    /// Continuous dynamics `ẋ = f(x, a, u)` for this mode
    /// (`x.len() = nx`, `a.len() = na`, `u.len() = nu`, `xdot.len() = nx`).
    fn dynamics<S: Scalar>(&self, x: &[S], a: &[S], u: &[S], xdot: &mut [S]);
}

/// Closed interval bounds with an initial value, for one scalar.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScalarRange {
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Initial guess (clamped into the bounds).
    pub initial: f64,
}

/// One phase: a mode held over some intervals with a variable time step.
#[derive(Debug, Clone, PartialEq)]
pub struct Phase<M> {
    /// The mode of every interval of the phase.
    pub mode: M,
    /// Number of intervals `K` (the phase has `K + 1` knots).
    pub intervals: usize,
    /// Time step per interval: bounds and initial value, s.
    pub dt: ScalarRange,
    /// State bounds at the phase's knots (`nx` each); unbounded if `None`.
    pub state_bounds: Option<(Vec<f64>, Vec<f64>)>,
    /// Input bounds at the phase's knots (`nu` each); unbounded if `None`.
    pub input_bounds: Option<(Vec<f64>, Vec<f64>)>,
    /// Attribute bounds (`na` each); unbounded if `None`.
    pub attribute_bounds: Option<(Vec<f64>, Vec<f64>)>,
    /// Attribute initial guess (`na`); zeros (clamped into the bounds) if `None`.
    pub attribute_initial: Option<Vec<f64>>,
}

impl<M> Phase<M> {
    /// A phase of `intervals` intervals with `ΔT ∈ [dt_lower, dt_upper]`
    /// starting from the midpoint.
    pub fn new(mode: M, intervals: usize, dt_lower: f64, dt_upper: f64) -> Self {
        Self {
            mode,
            intervals,
            dt: ScalarRange {
                lower: dt_lower,
                upper: dt_upper,
                initial: 0.5 * (dt_lower + dt_upper),
            },
            state_bounds: None,
            input_bounds: None,
            attribute_bounds: None,
            attribute_initial: None,
        }
    }

    /// A phase with a fixed time step (`ΔT = dt`).
    pub fn fixed_dt(mode: M, intervals: usize, dt: f64) -> Self {
        Self::new(mode, intervals, dt, dt)
    }

    /// Sets the initial time step.
    #[must_use]
    pub fn with_dt_initial(mut self, dt: f64) -> Self {
        self.dt.initial = dt;
        self
    }

    /// Bounds the state at every knot of the phase.
    #[must_use]
    pub fn with_state_bounds(mut self, lower: Vec<f64>, upper: Vec<f64>) -> Self {
        self.state_bounds = Some((lower, upper));
        self
    }

    /// Bounds the input at every knot of the phase.
    #[must_use]
    pub fn with_input_bounds(mut self, lower: Vec<f64>, upper: Vec<f64>) -> Self {
        self.input_bounds = Some((lower, upper));
        self
    }

    /// Bounds the phase's attributes.
    #[must_use]
    pub fn with_attribute_bounds(mut self, lower: Vec<f64>, upper: Vec<f64>) -> Self {
        self.attribute_bounds = Some((lower, upper));
        self
    }

    /// Sets the attributes' initial guess.
    #[must_use]
    pub fn with_attribute_initial(mut self, initial: Vec<f64>) -> Self {
        self.attribute_initial = Some(initial);
        self
    }
}

/// What happens at the switch between two consecutive phases.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Transition {
    /// The two phases share their boundary knot: the state is continuous.
    Continuous,
    /// Each phase has its own boundary knot (`x⁻` ends the first, `x⁺`
    /// starts the second); the state components listed in `free` may jump,
    /// all others are continuous (`x⁺_i = x⁻_i`). Add a transition
    /// constraint for a jump map (e.g. an impact law).
    Jump {
        /// State components that may jump (e.g. velocities at an impact).
        free: Vec<usize>,
    },
}

/// The mode schedule: phases in order and the transitions between them.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule<M> {
    /// Sizes per knot.
    pub dims: Dims,
    /// The phases in time order.
    pub phases: Vec<Phase<M>>,
    /// `phases.len() - 1` transitions; `transitions[p]` sits between phase
    /// `p` and `p + 1`.
    pub transitions: Vec<Transition>,
}

impl<M> Schedule<M> {
    /// A schedule with continuous transitions between all phases.
    pub fn continuous(dims: Dims, phases: Vec<Phase<M>>) -> Self {
        let transitions = vec![Transition::Continuous; phases.len().saturating_sub(1)];
        Self {
            dims,
            phases,
            transitions,
        }
    }

    /// Total number of intervals.
    pub fn intervals(&self) -> usize {
        self.phases.iter().map(|p| p.intervals).sum()
    }

    /// Checks sizes, bounds and counts.
    ///
    /// # Errors
    /// The first problem found, as a [`TranscriptionError`].
    pub fn validate(&self) -> Result<(), TranscriptionError> {
        if self.phases.is_empty() {
            return Err(TranscriptionError::NoPhase);
        }
        let expected = self.phases.len() - 1;
        if self.transitions.len() != expected {
            return Err(TranscriptionError::TransitionCount {
                phases: self.phases.len(),
                expected,
                got: self.transitions.len(),
            });
        }
        let d = self.dims;
        for (p, phase) in self.phases.iter().enumerate() {
            if phase.intervals == 0 {
                return Err(TranscriptionError::EmptyPhase { phase: p });
            }
            let dt = phase.dt;
            let what = || format!("time step of phase {p}");
            if !(dt.lower.is_finite() && dt.upper.is_finite() && dt.initial.is_finite()) {
                return Err(TranscriptionError::NonFinite { what: what() });
            }
            if dt.lower <= 0.0 || dt.lower > dt.upper {
                return Err(TranscriptionError::InvalidBounds {
                    what: what(),
                    reason: format!("need 0 < lower ≤ upper, got [{}, {}]", dt.lower, dt.upper),
                });
            }
            check_pair(
                &phase.state_bounds,
                d.nx,
                &format!("state bounds of phase {p}"),
            )?;
            check_pair(
                &phase.input_bounds,
                d.nu,
                &format!("input bounds of phase {p}"),
            )?;
            check_pair(
                &phase.attribute_bounds,
                d.na,
                &format!("attribute bounds of phase {p}"),
            )?;
            if let Some(a) = &phase.attribute_initial {
                check_len(a.len(), d.na, &format!("attribute guess of phase {p}"))?;
                if a.iter().any(|v| !v.is_finite()) {
                    return Err(TranscriptionError::NonFinite {
                        what: format!("attribute guess of phase {p}"),
                    });
                }
            }
        }
        for (t, tr) in self.transitions.iter().enumerate() {
            if let Transition::Jump { free } = tr {
                if let Some(&i) = free.iter().find(|&&i| i >= d.nx) {
                    return Err(TranscriptionError::OutOfRange {
                        what: format!("jumping state component of transition {t}"),
                        index: i,
                        count: d.nx,
                    });
                }
            }
        }
        Ok(())
    }
}

pub(crate) fn check_len(got: usize, expected: usize, what: &str) -> Result<(), TranscriptionError> {
    if got == expected {
        Ok(())
    } else {
        Err(TranscriptionError::WrongLength {
            what: what.to_owned(),
            expected,
            got,
        })
    }
}

pub(crate) fn check_bounds(
    lower: &[f64],
    upper: &[f64],
    what: &str,
) -> Result<(), TranscriptionError> {
    check_len(upper.len(), lower.len(), what)?;
    for (i, (&l, &u)) in lower.iter().zip(upper).enumerate() {
        if l.is_nan() || u.is_nan() || l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
            return Err(TranscriptionError::InvalidBounds {
                what: what.to_owned(),
                reason: format!("entry {i}: [{l}, {u}]"),
            });
        }
    }
    Ok(())
}

fn check_pair(
    pair: &Option<(Vec<f64>, Vec<f64>)>,
    dim: usize,
    what: &str,
) -> Result<(), TranscriptionError> {
    if let Some((l, u)) = pair {
        check_len(l.len(), dim, what)?;
        check_bounds(l, u, what)?;
    }
    Ok(())
}
