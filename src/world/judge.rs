//! The judge: did the pads catch the object?
//!
//! A catch succeeds (issue #9) when, after a first contact,
//! * the object's CoM speed (relative to the belt on the conveyor, unless
//!   `judge_relative_to_belt` is off) stays below
//!   `stop_speed_m_s` from some time within `stop_window_s` of first contact to the end of
//!   the run;
//! * neither pad loses contact for longer than `max_contact_gap_s` after the first
//!   `contact_grace_s` of contact (a pad touches while its normal force exceeds
//!   `contact_force_threshold_n`; gaps are resolved to one step, and an open gap at the end
//!   of the run counts);
//! * the object is not dropped.
//!
//! A lost object is *dropped* when its CoM ends more than `drop_distance_m` below its height
//! at first contact, otherwise it *bounced off*. The verdict is on the run so far: run the
//! world for at least `stop_window_s` after first contact before trusting a success.

use serde::{Deserialize, Serialize};

use super::config::WorldConfig;

/// Why a catch failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Failure {
    /// No pad ever touched the object.
    NoContact,
    /// Contact was lost and the object fell.
    Dropped,
    /// Contact was lost without the object falling (it bounced off or slipped away).
    BouncedOff,
    /// Contact held, but the object was not stopped within the window.
    NotStopped,
}

/// The judge's verdict on a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Success: contact, stopped in time, no contact lost, not dropped.
    pub caught: bool,
    /// Why not, when not caught.
    pub failure: Option<Failure>,
    /// Time of first contact of either pad (s).
    pub first_contact_time: Option<f64>,
    /// Peak normal contact force per arm over the run (N).
    pub peak_force_n: [f64; 2],
    /// Relative normal approach speed at first touch, max over arms (m/s; 0 without contact).
    pub contact_speed_m_s: f64,
    /// Object CoM speed at the end (relative to the belt on the conveyor) (m/s).
    pub final_speed_m_s: f64,
    /// Object angular speed at the end (rad/s). Not part of the success test, which
    /// judges the CoM: a box held at two point contacts can still turn about the line
    /// through them, and this says how fast it does.
    pub final_angular_speed_rad_s: f64,
    /// Time from which the speed stayed below the threshold to the end (s), if it does at
    /// the end.
    pub stopped_time: Option<f64>,
    /// Whether a pad lost contact for longer than the tolerated gap after the grace time.
    pub contact_lost: bool,
    /// Longest contact gap of either pad after the grace time (s).
    pub longest_contact_gap_s: f64,
    /// Simulated duration of the run (s).
    pub duration_s: f64,
}

/// What the judge sees after each step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StepObservation {
    /// Time of the forces and state (s).
    pub t: f64,
    /// Normal contact force per arm (N).
    pub normal_force: [f64; 2],
    /// Penetration rate per arm when overlapping (m/s), `None` when apart.
    pub approach_speed: [Option<f64>; 2],
    /// Object speed in the judge's frame (m/s).
    pub speed: f64,
    /// Object angular speed (rad/s).
    pub angular_speed: f64,
    /// Object CoM height (m).
    pub height: f64,
}

/// Running judge state, updated every step.
#[derive(Debug, Clone)]
pub(crate) struct Judge {
    config: WorldConfig,
    first_contact: Option<(f64, f64)>,
    touch_speed: [Option<f64>; 2],
    peak: [f64; 2],
    last_touch: [Option<f64>; 2],
    longest_gap: f64,
    last_fast: Option<f64>,
    first_time: Option<f64>,
    last: Option<StepObservation>,
}

impl Judge {
    pub fn new(config: &WorldConfig) -> Self {
        Self {
            config: config.clone(),
            first_contact: None,
            touch_speed: [None; 2],
            peak: [0.0; 2],
            last_touch: [None; 2],
            longest_gap: 0.0,
            last_fast: None,
            first_time: None,
            last: None,
        }
    }

    fn window_start(&self) -> Option<f64> {
        self.first_contact
            .map(|(t, _)| t + self.config.contact_grace_s)
    }

    fn gap_to(&self, arm: usize, t: f64) -> f64 {
        match self.window_start() {
            Some(w) if t > w => {
                let since = self
                    .last_touch
                    .get(arm)
                    .copied()
                    .flatten()
                    .unwrap_or(w)
                    .max(w);
                t - since
            }
            _ => 0.0,
        }
    }

    pub fn observe(&mut self, obs: StepObservation) {
        self.first_time.get_or_insert(obs.t);
        for arm in 0..2 {
            let (force, approach) = (obs.normal_force[arm], obs.approach_speed[arm]);
            self.peak[arm] = self.peak[arm].max(force);
            if self.touch_speed[arm].is_none() {
                self.touch_speed[arm] = approach;
            }
            if force > self.config.contact_force_threshold_n {
                if self.first_contact.is_none() {
                    self.first_contact = Some((obs.t, obs.height));
                }
                let gap = self.gap_to(arm, obs.t);
                self.longest_gap = self.longest_gap.max(gap);
                self.last_touch[arm] = Some(obs.t);
            }
        }
        if obs.speed >= self.config.stop_speed_m_s {
            self.last_fast = Some(obs.t);
        }
        self.last = Some(obs);
    }

    /// The verdict at the current time.
    pub fn outcome(&self) -> Outcome {
        let c = &self.config;
        let (t_end, final_speed, final_spin, height) =
            self.last.map_or((0.0, 0.0, 0.0, 0.0), |o| {
                (o.t, o.speed, o.angular_speed, o.height)
            });
        let longest_gap = (0..2).fold(self.longest_gap, |g, arm| g.max(self.gap_to(arm, t_end)));
        let contact_lost = longest_gap > c.max_contact_gap_s;
        let stopped_time = if final_speed < c.stop_speed_m_s {
            Some(match self.last_fast {
                Some(t) => t + c.dt_s,
                None => self.first_time.unwrap_or(0.0),
            })
        } else {
            None
        };
        let contact_speed = self
            .touch_speed
            .iter()
            .flatten()
            .fold(0.0_f64, |a, b| a.max(*b));
        let failure = match self.first_contact {
            None => Some(Failure::NoContact),
            Some((_, z0)) if contact_lost => Some(if height < z0 - c.drop_distance_m {
                Failure::Dropped
            } else {
                Failure::BouncedOff
            }),
            Some((t0, _)) => match stopped_time {
                Some(ts) if ts <= t0 + c.stop_window_s => None,
                _ => Some(Failure::NotStopped),
            },
        };
        Outcome {
            caught: failure.is_none(),
            failure,
            first_contact_time: self.first_contact.map(|(t, _)| t),
            peak_force_n: self.peak,
            contact_speed_m_s: contact_speed,
            final_speed_m_s: final_speed,
            final_angular_speed_rad_s: final_spin,
            stopped_time,
            contact_lost,
            longest_contact_gap_s: longest_gap,
            duration_s: t_end,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(t: f64, f: [f64; 2], speed: f64, height: f64) -> StepObservation {
        StepObservation {
            t,
            normal_force: f,
            approach_speed: [Some(1.0), Some(0.5)],
            speed,
            angular_speed: 0.0,
            height,
        }
    }

    #[test]
    fn held_and_stopped_is_a_catch() {
        let mut j = Judge::new(&WorldConfig::default());
        for i in 0..2000 {
            let t = i as f64 * 1e-3;
            let f = if t >= 0.5 { [80.0, 80.0] } else { [0.0, 0.0] };
            let speed = if t < 0.8 { 1.0 } else { 0.01 };
            j.observe(obs(t, f, speed, 0.6));
        }
        let o = j.outcome();
        assert!(o.caught, "{o:?}");
        assert_eq!(o.first_contact_time, Some(0.5));
        assert_eq!(o.contact_speed_m_s, 1.0);
        assert!((o.stopped_time.unwrap() - 0.8).abs() < 1e-3);
    }

    #[test]
    fn a_box_turning_between_the_pads_is_caught_and_its_spin_reported() {
        let mut j = Judge::new(&WorldConfig::default());
        for i in 0..2000 {
            let t = i as f64 * 1e-3;
            let f = if t >= 0.5 { [80.0, 80.0] } else { [0.0, 0.0] };
            let speed = if t < 0.8 { 1.0 } else { 0.01 };
            j.observe(StepObservation {
                angular_speed: 3.0 + t,
                ..obs(t, f, speed, 0.6)
            });
        }
        let o = j.outcome();
        assert!(o.caught, "the success test judges the CoM: {o:?}");
        assert!((o.final_angular_speed_rad_s - 4.999).abs() < 1e-9, "{o:?}");
    }

    #[test]
    fn a_gap_after_the_grace_time_is_contact_lost() {
        let mut j = Judge::new(&WorldConfig::default());
        for i in 0..2000 {
            let t = i as f64 * 1e-3;
            let gap = (0.8..0.83).contains(&t);
            let f = if t >= 0.5 && !gap {
                [80.0, 80.0]
            } else {
                [0.0, 0.0]
            };
            j.observe(obs(t, f, 0.0, 0.6));
        }
        let o = j.outcome();
        assert!(o.contact_lost && !o.caught);
        assert_eq!(o.failure, Some(Failure::BouncedOff));
        assert!(
            (o.longest_contact_gap_s - 0.031).abs() < 1.5e-3,
            "{}",
            o.longest_contact_gap_s
        );
    }
}
