//! Where each knot of each phase lives in the NLP.

use super::mode::{Schedule, Transition};
use super::TranscriptionError;

/// A global knot index (`0 … n_knots - 1`, in time order).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct KnotId(pub usize);

/// The global knots of every phase.
///
/// A continuous transition shares its boundary knot between the two phases;
/// a jump gives each side its own knot, at the same time instant.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Layout {
    /// `phase_knots[p][j]` is the global knot of local knot `j` of phase `p`
    /// (`j = 0 … K_p`).
    pub phase_knots: Vec<Vec<usize>>,
    /// Number of global knots.
    pub n_knots: usize,
}

impl Layout {
    /// Lays out the knots of a schedule.
    pub fn new<M>(schedule: &Schedule<M>) -> Self {
        let mut phase_knots = Vec::with_capacity(schedule.phases.len());
        let mut next = 0usize;
        for (p, phase) in schedule.phases.iter().enumerate() {
            let first = if p == 0 {
                next
            } else {
                match schedule.transitions[p - 1] {
                    Transition::Continuous => next - 1,
                    Transition::Jump { .. } => next,
                }
            };
            let knots: Vec<usize> = (first..=first + phase.intervals).collect();
            next = first + phase.intervals + 1;
            phase_knots.push(knots);
        }
        Self {
            phase_knots,
            n_knots: next,
        }
    }

    /// Number of phases.
    pub fn n_phases(&self) -> usize {
        self.phase_knots.len()
    }

    /// The global knots of phase `p`.
    ///
    /// # Errors
    /// [`TranscriptionError::OutOfRange`] for an unknown phase.
    pub fn knots_of(&self, p: usize) -> Result<&[usize], TranscriptionError> {
        self.phase_knots
            .get(p)
            .map(Vec::as_slice)
            .ok_or(TranscriptionError::OutOfRange {
                what: "phase".to_owned(),
                index: p,
                count: self.phase_knots.len(),
            })
    }

    /// The first knot of the trajectory.
    pub fn first(&self) -> KnotId {
        KnotId(0)
    }

    /// The last knot of the trajectory.
    pub fn last(&self) -> KnotId {
        KnotId(self.n_knots.saturating_sub(1))
    }

    /// The phase that owns knot `k` for its time stamp and guess: the first
    /// phase containing it.
    pub fn phase_of(&self, k: usize) -> Option<usize> {
        self.phase_knots.iter().position(|ks| ks.contains(&k))
    }
}

/// The NLP variable indices of one knot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KnotVars {
    /// State variables (`nx`).
    pub x: Vec<crate::model::VarId>,
    /// Input variables (`nu`).
    pub u: Vec<crate::model::VarId>,
}
