//! The controller's session state machine and connection-quality estimate.
//!
//! Quality comes from the age of the newest answer, in cycles: with
//! `age = seq_now − newest reflected counter` and multiplier `m`,
//! `age ≤ m` is EXCELLENT, `≤ m + L` GOOD, `≤ m + 2L` FAIR, else POOR
//! (`L` = `lateness_cycles`; no answer yet is POOR).
//!
//! States advance MONITORING_WAIT → MONITORING_READY → COMMANDING_WAIT →
//! COMMANDING_ACTIVE after the configured number of consecutive GOOD-or-better
//! cycles in each, and fall back to MONITORING_WAIT as soon as quality drops
//! below GOOD. IDLE is entered only at the end of the session.

use serde::{Deserialize, Serialize};

use crate::error::{DriverError, Result};
use crate::fri::proto::{ConnectionQuality, SessionState};

/// Timing of the session state machine, in FRI cycles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct SessionSettings {
    /// Extra cycles an answer may be late before quality drops below GOOD. Default 3.
    pub lateness_cycles: u32,
    /// GOOD cycles in MONITORING_WAIT before MONITORING_READY. Default 20.
    pub ready_cycles: u32,
    /// GOOD cycles in MONITORING_READY before COMMANDING_WAIT (the robot
    /// application starting its FRI motion). Default 20.
    pub command_start_cycles: u32,
    /// GOOD cycles in COMMANDING_WAIT before COMMANDING_ACTIVE. Default 20.
    pub commanding_wait_cycles: u32,
    /// Re-enter commanding after a drop once quality recovers. Default true.
    pub recommand_after_drop: bool,
}

impl Default for SessionSettings {
    fn default() -> Self {
        Self {
            lateness_cycles: 3,
            ready_cycles: 20,
            command_start_cycles: 20,
            commanding_wait_cycles: 20,
            recommand_after_drop: true,
        }
    }
}

impl SessionSettings {
    /// Checks that the lateness allowance is at least one cycle.
    ///
    /// # Errors
    /// `InvalidSetting`.
    pub fn validate(&self) -> Result<()> {
        if self.lateness_cycles == 0 {
            return Err(DriverError::setting("lateness_cycles", "must be ≥ 1"));
        }
        Ok(())
    }
}

/// The state machine.
#[derive(Clone, Debug)]
pub(crate) struct Session {
    settings: SessionSettings,
    multiplier: u32,
    pub(crate) state: SessionState,
    good_streak: u32,
    dropped: bool,
}

impl Session {
    pub(crate) fn new(settings: SessionSettings, multiplier: u32) -> Self {
        Self {
            settings,
            multiplier: multiplier.max(1),
            state: SessionState::MonitoringWait,
            good_streak: 0,
            dropped: false,
        }
    }

    /// Quality from the newest answer's age in cycles (`None`: no answer yet).
    pub(crate) fn quality(&self, age: Option<u32>) -> ConnectionQuality {
        let m = self.multiplier;
        let l = self.settings.lateness_cycles;
        match age {
            None => ConnectionQuality::Poor,
            Some(a) if a <= m => ConnectionQuality::Excellent,
            Some(a) if a <= m + l => ConnectionQuality::Good,
            Some(a) if a <= m + 2 * l => ConnectionQuality::Fair,
            Some(_) => ConnectionQuality::Poor,
        }
    }

    /// Whether an answer of this age counts as late.
    pub(crate) fn is_late(&self, age: u32) -> bool {
        age > self.multiplier + self.settings.lateness_cycles
    }

    /// Advances one cycle given the current quality; returns the new state.
    pub(crate) fn advance(&mut self, quality: ConnectionQuality) -> SessionState {
        let good = quality >= ConnectionQuality::Good;
        if !good {
            self.good_streak = 0;
            if self.state != SessionState::MonitoringWait {
                if self.state.is_commanding() {
                    self.dropped = true;
                }
                self.state = SessionState::MonitoringWait;
            }
            return self.state;
        }
        self.good_streak += 1;
        let s = &self.settings;
        let next = match self.state {
            SessionState::MonitoringWait if self.good_streak >= s.ready_cycles => {
                Some(SessionState::MonitoringReady)
            }
            SessionState::MonitoringReady
                if self.good_streak >= s.command_start_cycles
                    && (!self.dropped || s.recommand_after_drop) =>
            {
                Some(SessionState::CommandingWait)
            }
            SessionState::CommandingWait if self.good_streak >= s.commanding_wait_cycles => {
                Some(SessionState::CommandingActive)
            }
            _ => None,
        };
        if let Some(n) = next {
            self.state = n;
            self.good_streak = 0;
        }
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walks_up_and_drops_back() {
        let mut s = Session::new(
            SessionSettings {
                ready_cycles: 2,
                command_start_cycles: 2,
                commanding_wait_cycles: 2,
                ..SessionSettings::default()
            },
            1,
        );
        let mut seen = vec![];
        for _ in 0..6 {
            seen.push(s.advance(ConnectionQuality::Excellent));
        }
        assert_eq!(seen.last(), Some(&SessionState::CommandingActive));
        assert_eq!(
            s.advance(ConnectionQuality::Fair),
            SessionState::MonitoringWait
        );
        assert_eq!(s.quality(None), ConnectionQuality::Poor);
        assert_eq!(s.quality(Some(1)), ConnectionQuality::Excellent);
        assert_eq!(s.quality(Some(4)), ConnectionQuality::Good);
        assert_eq!(s.quality(Some(7)), ConnectionQuality::Fair);
        assert_eq!(s.quality(Some(8)), ConnectionQuality::Poor);
    }
}
