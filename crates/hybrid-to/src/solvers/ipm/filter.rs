//! The filter of Wächter & Biegler (2006) and its acceptance tests.

/// Constants of the filter line search (Ipopt's defaults).
pub(crate) const GAMMA_THETA: f64 = 1e-5;
pub(crate) const GAMMA_PHI: f64 = 1e-8;
pub(crate) const DELTA: f64 = 1.0;
pub(crate) const S_THETA: f64 = 1.1;
pub(crate) const S_PHI: f64 = 2.3;
pub(crate) const ETA_PHI: f64 = 1e-8;
pub(crate) const GAMMA_ALPHA: f64 = 0.05;
pub(crate) const KAPPA_SOC: f64 = 0.99;

/// Pairs `(θ, φ)` a trial point must improve on in at least one measure.
#[derive(Debug, Clone, Default)]
pub(crate) struct Filter {
    entries: Vec<(f64, f64)>,
}

impl Filter {
    /// Empty filter with room for `capacity` entries.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            entries: Vec::with_capacity(capacity),
        }
    }

    /// Removes all entries.
    pub fn clear(&mut self) {
        self.entries.clear();
    }

    /// True when `(theta, phi)` is not dominated by any entry.
    pub fn acceptable(&self, theta: f64, phi: f64) -> bool {
        self.entries.iter().all(|&(t, p)| theta < t || phi < p)
    }

    /// Adds the margin-shifted pair for the point `(theta, phi)`, dropping
    /// entries it dominates.
    pub fn augment(&mut self, theta: f64, phi: f64) {
        let t = (1.0 - GAMMA_THETA) * theta;
        let p = phi - GAMMA_PHI * theta;
        self.entries.retain(|&(et, ep)| et < t || ep < p);
        self.entries.push((t, p));
    }
}

/// The data of one line search that the acceptance test needs.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LineSearchPoint {
    /// Constraint violation at the current point.
    pub theta: f64,
    /// Barrier objective at the current point.
    pub phi: f64,
    /// Directional derivative of the barrier objective.
    pub grad_phi_d: f64,
    /// Upper limit on the violation of trial points.
    pub theta_max: f64,
    /// Violation below which the Armijo (f-type) test applies.
    pub theta_min: f64,
}

impl LineSearchPoint {
    /// The switching condition: the step promises enough decrease of φ
    /// compared to θ.
    pub fn switching(&self, alpha: f64) -> bool {
        self.grad_phi_d < 0.0
            && alpha * (-self.grad_phi_d).powf(S_PHI) > DELTA * self.theta.powf(S_THETA)
    }

    /// Accepts a trial point: `Some(augment_filter)` or `None`.
    pub fn accept(&self, filter: &Filter, alpha: f64, theta_t: f64, phi_t: f64) -> Option<bool> {
        if !(theta_t.is_finite() && phi_t.is_finite()) || theta_t > self.theta_max {
            return None;
        }
        if !filter.acceptable(theta_t, phi_t) {
            return None;
        }
        let round_off = 10.0 * f64::EPSILON * self.phi.abs();
        if self.theta <= self.theta_min && self.switching(alpha) {
            let armijo = phi_t - self.phi - round_off <= ETA_PHI * alpha * self.grad_phi_d;
            return armijo.then_some(false);
        }
        let enough = theta_t <= (1.0 - GAMMA_THETA) * self.theta
            || phi_t - round_off <= self.phi - GAMMA_PHI * self.theta;
        enough.then_some(true)
    }

    /// Smallest step before the line search gives up (restoration).
    pub fn alpha_min(&self) -> f64 {
        let a = if self.grad_phi_d < 0.0 {
            let base = GAMMA_THETA.min(GAMMA_PHI * self.theta / -self.grad_phi_d);
            if self.theta <= self.theta_min {
                base.min(DELTA * self.theta.powf(S_THETA) / (-self.grad_phi_d).powf(S_PHI))
            } else {
                base
            }
        } else {
            GAMMA_THETA
        };
        (GAMMA_ALPHA * a).max(1e-16)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_rejects_dominated_points() {
        let mut f = Filter::default();
        f.augment(1.0, 1.0);
        assert!(!f.acceptable(2.0, 2.0));
        assert!(f.acceptable(0.5, 2.0));
        assert!(f.acceptable(2.0, 0.5));
    }

    #[test]
    fn armijo_applies_when_feasible_and_switching() {
        let p = LineSearchPoint {
            theta: 0.0,
            phi: 1.0,
            grad_phi_d: -1.0,
            theta_max: 1e4,
            theta_min: 1e-4,
        };
        let f = Filter::default();
        assert_eq!(p.accept(&f, 1.0, 0.0, 0.5), Some(false));
        assert_eq!(p.accept(&f, 1.0, 0.0, 1.0), None);
    }
}
