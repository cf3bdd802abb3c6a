//! `catch.json`: the summary of one catch (issue #9 §5).

use serde::{Deserialize, Serialize};

use super::timeline::TimingMs;

/// The contents of `catch.json`, field for field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CatchReport {
    /// Scenario name (`conveyor`, `swing`, `tumble`, `flying`).
    pub scenario: String,
    /// Planner variant (`aware`, `agnostic`).
    pub planner: String,
    /// The judge's verdict.
    pub caught: bool,
    /// Peak normal contact force per arm (N).
    pub peak_force_n: [f64; 2],
    /// Object speed at the end of the run (m/s; relative to the belt on the conveyor).
    pub final_speed_m_s: f64,
    /// Object speed at first contact (m/s).
    pub contact_speed_m_s: f64,
    /// Module timings (ms).
    pub timing_ms: TimingMs,
    /// Number of re-plans after the first plan.
    pub replans: usize,
    /// Median re-plan latency: EKF update + prediction + warm MMTO (ms).
    pub replan_ms_median: f64,
    /// Largest commanded joint velocity over its limit, over all ticks and joints.
    pub max_joint_velocity_ratio: f64,
}

impl CatchReport {
    /// The JSON text.
    ///
    /// # Errors
    /// Only if serialisation fails (non-finite numbers are written as `null`).
    pub fn to_json(&self) -> serde_json::Result<String> {
        serde_json::to_string_pretty(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn has_exactly_the_issue_fields() {
        let report = CatchReport {
            scenario: "flying".into(),
            planner: "aware".into(),
            caught: true,
            peak_force_n: [10.0, 12.0],
            final_speed_m_s: 0.01,
            contact_speed_m_s: 3.6,
            timing_ms: TimingMs::default(),
            replans: 3,
            replan_ms_median: 1.5,
            max_joint_velocity_ratio: 0.8,
        };
        let value: serde_json::Value =
            serde_json::from_str(&report.to_json().unwrap_or_default()).unwrap_or_default();
        let mut keys: Vec<&str> = value
            .as_object()
            .map(|o| o.keys().map(String::as_str).collect())
            .unwrap_or_default();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "caught",
                "contact_speed_m_s",
                "final_speed_m_s",
                "max_joint_velocity_ratio",
                "peak_force_n",
                "planner",
                "replan_ms_median",
                "replans",
                "scenario",
                "timing_ms"
            ]
        );
        let mut timing: Vec<&str> = value["timing_ms"]
            .as_object()
            .map(|o| o.keys().map(String::as_str).collect())
            .unwrap_or_default();
        timing.sort_unstable();
        assert_eq!(
            timing,
            [
                "contact_selection",
                "estimation",
                "first_plan_total",
                "ik",
                "mmto",
                "prediction"
            ]
        );
    }
}
