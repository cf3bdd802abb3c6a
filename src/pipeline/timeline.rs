//! What each module cost, and when things happened.

use serde::{Deserialize, Serialize};

use super::perception::PerceptionTimings;

/// The median of `values` (mean of the middle two for an even count); 0 when empty.
/// Non-finite values are ignored.
#[must_use]
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match (v.get(n / 2), v.get((n.max(1) - 1) / 2)) {
        (Some(a), Some(b)) if n.is_multiple_of(2) => 0.5 * (a + b),
        (Some(a), _) => *a,
        _ => 0.0,
    }
}

/// The timings of `catch.json` (ms).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TimingMs {
    /// The EKF update that completed the first 0.1 s of data.
    pub estimation: f64,
    /// Prediction and knot selection of the first plan.
    pub prediction: f64,
    /// Contact selection (CD-SQP): the attempt that ran it, the first.
    pub contact_selection: f64,
    /// The MMTO solve of the first successful plan (cold unless earlier attempts
    /// failed).
    pub mmto: f64,
    /// Median dual-arm IK time per control tick.
    pub ik: f64,
    /// Latency of the first plan after the 0.1 s of data: estimation + prediction +
    /// contact selection + MMTO, summed over every attempt up to the first one that
    /// succeeded.
    pub first_plan_total: f64,
}

/// One plan (first or re-plan) and what it cost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanEvent {
    /// Simulated time of the estimate it started from (s).
    pub t: f64,
    /// Perception timings.
    pub perception: PerceptionTimings,
    /// MMTO solve time (ms).
    pub mmto_ms: f64,
    /// Whether the solve was warm-started.
    pub warm: bool,
    /// Whether the planner succeeded (a failed re-plan keeps the previous plan).
    pub succeeded: bool,
    /// Planned contact time (s), when it succeeded.
    pub contact_time: Option<f64>,
}

impl PlanEvent {
    /// Whole latency of this plan: perception plus MMTO (ms).
    #[must_use]
    pub fn total_ms(&self) -> f64 {
        self.perception.estimation_ms
            + self.perception.prediction_ms
            + self.perception.contact_selection_ms
            + self.mmto_ms
    }
}

/// The run's record of module costs.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Timeline {
    /// Every plan in order; the first is the first plan.
    pub plans: Vec<PlanEvent>,
    /// Wall-clock time of every EKF update (ms).
    pub estimation_ms: Vec<f64>,
    /// Wall-clock time of every IK tick (ms).
    pub ik_ms: Vec<f64>,
    /// Simulated time of the first measurement (s).
    pub first_measurement_t: Option<f64>,
    /// Simulated time of the first contact, if any (s).
    pub first_contact_t: Option<f64>,
    /// Wall-clock cost of the stored initial guess, computed before the run from the
    /// scenario's nominal throw (ms); `None` without one.
    #[serde(default)]
    pub stored_guess_ms: Option<f64>,
}

impl Timeline {
    /// The first successful plan.
    #[must_use]
    pub fn first_plan(&self) -> Option<&PlanEvent> {
        self.plans.iter().find(|p| p.succeeded)
    }

    /// Re-plans: every plan attempt after the first successful one.
    pub fn replans(&self) -> impl Iterator<Item = &PlanEvent> {
        let first = self.plans.iter().position(|p| p.succeeded);
        self.plans
            .iter()
            .enumerate()
            .filter(move |(i, _)| first.is_some_and(|f| *i > f))
            .map(|(_, p)| p)
    }

    /// Number of re-plans.
    #[must_use]
    pub fn replan_count(&self) -> usize {
        self.replans().count()
    }

    /// Median whole latency of a re-plan (perception + warm MMTO, ms).
    #[must_use]
    pub fn replan_ms_median(&self) -> f64 {
        let v: Vec<f64> = self.replans().map(PlanEvent::total_ms).collect();
        median(&v)
    }

    /// Median MMTO time of a re-plan alone (ms).
    #[must_use]
    pub fn replan_mmto_ms_median(&self) -> f64 {
        let v: Vec<f64> = self.replans().map(|p| p.mmto_ms).collect();
        median(&v)
    }

    /// The `timing_ms` block of `catch.json`.
    #[must_use]
    pub fn timing_ms(&self) -> TimingMs {
        let ik = median(&self.ik_ms);
        let first = self.plans.iter().position(|p| p.succeeded);
        match first.and_then(|i| Some((i, self.plans.get(i)?))) {
            Some((i, p)) => TimingMs {
                estimation: p.perception.estimation_ms,
                prediction: p.perception.prediction_ms,
                contact_selection: self
                    .plans
                    .iter()
                    .take(i + 1)
                    .map(|a| a.perception.contact_selection_ms)
                    .fold(0.0, f64::max),
                mmto: p.mmto_ms,
                ik,
                first_plan_total: self.plans.iter().take(i + 1).map(PlanEvent::total_ms).sum(),
            },
            None => TimingMs {
                ik,
                ..TimingMs::default()
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn event(t: f64, mmto_ms: f64, succeeded: bool) -> PlanEvent {
        PlanEvent {
            t,
            perception: PerceptionTimings {
                estimation_ms: 0.5,
                prediction_ms: 0.25,
                contact_selection_ms: if t == 0.1 { 1.0 } else { 0.0 },
            },
            mmto_ms,
            warm: t > 0.1,
            succeeded,
            contact_time: succeeded.then_some(0.6),
        }
    }

    #[test]
    fn median_of_odd_even_and_empty() {
        assert_eq!(median(&[]), 0.0);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&[f64::NAN, 5.0]), 5.0);
    }

    #[test]
    fn timeline_splits_first_plan_and_replans() {
        let timeline = Timeline {
            plans: vec![
                event(0.1, 6.0, true),
                event(0.104, 1.0, true),
                event(0.108, 3.0, false),
                event(0.112, 2.0, true),
            ],
            estimation_ms: vec![0.5; 4],
            ik_ms: vec![0.1, 0.3, 0.2],
            first_measurement_t: Some(0.0),
            first_contact_t: None,
            stored_guess_ms: None,
        };
        assert_eq!(timeline.replan_count(), 3);
        assert_eq!(timeline.replan_mmto_ms_median(), 2.0);
        assert!((timeline.replan_ms_median() - 2.75).abs() < 1e-12);
        let timing = timeline.timing_ms();
        assert_eq!(timing.mmto, 6.0);
        assert_eq!(timing.contact_selection, 1.0);
        assert!((timing.first_plan_total - 7.75).abs() < 1e-12);
        assert!((timing.ik - 0.2).abs() < 1e-12);
    }

    #[test]
    fn failed_first_attempt_is_not_the_first_plan() {
        let timeline = Timeline {
            plans: vec![event(0.1, 9.0, false), event(0.104, 5.0, true)],
            ..Timeline::default()
        };
        assert_eq!(timeline.first_plan().map(|p| p.t), Some(0.104));
        assert_eq!(timeline.replan_count(), 0);
        // The failed attempt's time counts in the latency; its CD-SQP is reported.
        let timing = timeline.timing_ms();
        assert_eq!(timing.mmto, 5.0);
        assert_eq!(timing.contact_selection, 1.0);
        assert!((timing.first_plan_total - (10.75 + 5.75)).abs() < 1e-12);
    }
}
