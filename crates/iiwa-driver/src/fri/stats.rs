//! Allocation-free running statistics for cycle timing.

use serde::{Deserialize, Serialize};

/// Count, mean, min and max of a stream of samples (Welford's mean).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunningStats {
    /// Samples seen.
    pub count: u64,
    /// Mean of the samples (0 when empty).
    pub mean: f64,
    /// Smallest sample (+∞ when empty; serialised as null).
    pub min: f64,
    /// Largest sample (−∞ when empty; serialised as null).
    pub max: f64,
}

impl Default for RunningStats {
    fn default() -> Self {
        Self {
            count: 0,
            mean: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        }
    }
}

impl RunningStats {
    /// Adds one sample.
    pub fn push(&mut self, x: f64) {
        self.count += 1;
        self.mean += (x - self.mean) / self.count as f64;
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }
}

/// Timing of a periodic stream: the period between arrivals and its jitter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PeriodStats {
    /// Time between consecutive events, s.
    pub period: RunningStats,
    /// |period − nominal|, s; its `max` is the maximum jitter.
    pub jitter: RunningStats,
}

impl PeriodStats {
    /// Records one inter-arrival time `dt` (s) against the nominal period (s).
    pub fn push(&mut self, dt: f64, nominal: f64) {
        self.period.push(dt);
        self.jitter.push((dt - nominal).abs());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_stats_mean_min_max() {
        let mut s = RunningStats::default();
        for x in [1.0, 2.0, 6.0] {
            s.push(x);
        }
        assert_eq!(s.count, 3);
        assert!((s.mean - 3.0).abs() < 1e-15);
        assert_eq!((s.min, s.max), (1.0, 6.0));
        let mut p = PeriodStats::default();
        p.push(0.0012, 0.001);
        p.push(0.0009, 0.001);
        assert!((p.jitter.max - 0.0002).abs() < 1e-12);
    }
}
