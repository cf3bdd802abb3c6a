//! Joint position and per-cycle step limits applied to every outgoing command.

use serde::{Deserialize, Serialize};

use crate::error::{DriverError, Result};
use crate::kinematics::JointLimits;
use crate::JointVector;

/// What to do with a command that violates a limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum LimitPolicy {
    /// Clamp each joint into its position range and its per-cycle step (default).
    #[default]
    Clamp,
    /// Refuse the whole command and hold the previous one.
    Refuse,
}

/// What the limiter did to one command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LimitReport {
    /// Joints clamped to their position range.
    pub position_clamped: u8,
    /// Joints clamped to their per-cycle step.
    pub step_clamped: u8,
    /// The command was refused (policy `Refuse`, or a non-finite command) and
    /// the previous command held instead.
    pub refused: bool,
}

impl LimitReport {
    /// True when the command went out unchanged.
    pub fn is_clean(&self) -> bool {
        self.position_clamped == 0 && self.step_clamped == 0 && !self.refused
    }
}

/// Enforces `lower + margin ≤ q ≤ upper − margin` and
/// `|q − q_prev| ≤ velocity_scale · v_max · dt` per joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CommandLimiter {
    /// Joint limits (rad, rad/s).
    pub limits: JointLimits,
    /// Clamp or refuse.
    pub policy: LimitPolicy,
    /// Fraction of the velocity limit allowed per cycle, in (0, 1]. Default 0.95.
    pub velocity_scale: f64,
    /// Distance kept from the position limits, rad (≥ 0). Default 0.01 rad.
    pub position_margin: f64,
}

impl Default for CommandLimiter {
    fn default() -> Self {
        Self {
            limits: JointLimits::default(),
            policy: LimitPolicy::Clamp,
            velocity_scale: 0.95,
            position_margin: 0.01,
        }
    }
}

impl CommandLimiter {
    /// Checks the limits, the scale and the margin.
    ///
    /// # Errors
    /// `InvalidSetting` naming the bad field.
    pub fn validate(&self) -> Result<()> {
        self.limits.validate()?;
        if !(self.velocity_scale > 0.0 && self.velocity_scale <= 1.0) {
            return Err(DriverError::setting("velocity_scale", "must be in (0, 1]"));
        }
        let narrowest = (self.limits.upper - self.limits.lower).min();
        if !(self.position_margin >= 0.0 && 2.0 * self.position_margin < narrowest) {
            return Err(DriverError::setting(
                "position_margin",
                "must be ≥ 0 and leave a non-empty range",
            ));
        }
        Ok(())
    }

    /// Limits `desired` given the previous command and the cycle time `dt` (s).
    /// Returns the command to send and what was changed.
    pub fn apply(
        &self,
        previous: &JointVector,
        desired: &JointVector,
        dt: f64,
    ) -> (JointVector, LimitReport) {
        let mut report = LimitReport::default();
        if desired.iter().any(|x| !x.is_finite()) {
            report.refused = true;
            return (*previous, report);
        }
        let mut out = *desired;
        for i in 0..7 {
            let lo = self.limits.lower[i] + self.position_margin;
            let hi = self.limits.upper[i] - self.position_margin;
            if out[i] < lo || out[i] > hi {
                report.position_clamped += 1;
                out[i] = out[i].clamp(lo, hi);
            }
            let max_step = self.velocity_scale * self.limits.max_velocity[i] * dt.max(0.0);
            let step = out[i] - previous[i];
            if step.abs() > max_step {
                report.step_clamped += 1;
                out[i] = previous[i] + step.clamp(-max_step, max_step);
            }
        }
        if self.policy == LimitPolicy::Refuse && !report.is_clean() {
            report.refused = true;
            return (*previous, report);
        }
        (out, report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamps_position_and_step() {
        let l = CommandLimiter::default();
        let prev = JointVector::zeros();
        let mut want = JointVector::zeros();
        want[0] = 0.5; // far beyond one 1 ms step
        want[1] = -10.0; // beyond the position range too
        let (q, r) = l.apply(&prev, &want, 0.001);
        assert_eq!(r.step_clamped, 2);
        assert_eq!(r.position_clamped, 1);
        assert!((q[0] - 0.95 * 1.4835298642e-3).abs() < 1e-15);
        assert!((q[1] + 0.95 * 1.4835298642e-3).abs() < 1e-15);
    }

    #[test]
    fn refuse_holds_previous() {
        let l = CommandLimiter {
            policy: LimitPolicy::Refuse,
            ..CommandLimiter::default()
        };
        let prev = JointVector::repeat(0.1);
        let mut want = prev;
        want[3] += 1.0;
        let (q, r) = l.apply(&prev, &want, 0.001);
        assert!(r.refused);
        assert_eq!(q, prev);
        let (q, r) = l.apply(&prev, &JointVector::repeat(f64::NAN), 0.001);
        assert!(r.refused && q == prev);
        let (_, r) = l.apply(&prev, &prev, 0.001);
        assert!(r.is_clean());
    }
}
