//! Ipopt's reformulation: one slack per inequality row, so that the
//! constraints become `c(w) = 0` and every inequality a bound on `w`.
//!
//! `w = (x, s)`; row `i` reads `g_i(x) − g_l,i = 0` (equality rows) or
//! `g_i(x) − s_k = 0` with `g_l,i ≤ s_k ≤ g_u,i` (inequality rows).

use crate::nlp::NlpBounds;

const NONE: usize = usize::MAX;

/// Index bookkeeping of `w` and the (relaxed) bounds on it.
#[derive(Debug, Clone, Default)]
pub(crate) struct Layout {
    /// Number of variables `n`.
    pub n: usize,
    /// Number of slacks.
    pub ns: usize,
    /// `n + ns`.
    pub nw: usize,
    /// Slack index in `w` of each row, `NONE` for equality rows.
    pub row_slack: Vec<usize>,
    /// Right-hand side of equality rows (0 for inequality rows).
    pub row_target: Vec<f64>,
    /// Relaxed lower bounds of `w` (`-∞` where absent).
    pub lower: Vec<f64>,
    /// Relaxed upper bounds of `w` (`+∞` where absent).
    pub upper: Vec<f64>,
    /// Original (unrelaxed) bounds of `w`, for reporting violations.
    pub lower_exact: Vec<f64>,
    /// Original upper bounds of `w`.
    pub upper_exact: Vec<f64>,
    /// Finite lower bound (and not fixed).
    pub has_lower: Vec<bool>,
    /// Finite upper bound (and not fixed).
    pub has_upper: Vec<bool>,
    /// Variables with `x_l = x_u`, held at that value.
    pub fixed: Vec<bool>,
}

impl Layout {
    /// Builds the layout from validated bounds.
    pub fn new(bounds: &NlpBounds, relax: f64) -> Self {
        let n = bounds.x_lower.len();
        let m = bounds.g_lower.len();
        let mut row_slack = vec![NONE; m];
        let mut row_target = vec![0.0; m];
        let mut lower = bounds.x_lower.clone();
        let mut upper = bounds.x_upper.clone();
        let mut fixed = vec![false; n];
        for i in 0..n {
            fixed[i] = lower[i] == upper[i];
        }
        let mut ns = 0;
        for r in 0..m {
            let (gl, gu) = (bounds.g_lower[r], bounds.g_upper[r]);
            if gl == gu {
                row_target[r] = gl;
            } else {
                row_slack[r] = n + ns;
                ns += 1;
                lower.push(gl);
                upper.push(gu);
            }
        }
        let nw = n + ns;
        let lower_exact = lower.clone();
        let upper_exact = upper.clone();
        let mut has_lower = vec![false; nw];
        let mut has_upper = vec![false; nw];
        for i in 0..nw {
            let is_fixed = i < n && fixed[i];
            has_lower[i] = lower[i].is_finite() && !is_fixed;
            has_upper[i] = upper[i].is_finite() && !is_fixed;
            if has_lower[i] {
                lower[i] -= relax * lower[i].abs().max(1.0);
            }
            if has_upper[i] {
                upper[i] += relax * upper[i].abs().max(1.0);
            }
        }
        Self {
            n,
            ns,
            nw,
            row_slack,
            row_target,
            lower,
            upper,
            lower_exact,
            upper_exact,
            has_lower,
            has_upper,
            fixed,
        }
    }

    /// True for a fixed variable (indices `≥ n` are never fixed).
    pub fn is_fixed(&self, i: usize) -> bool {
        self.fixed.get(i).copied().unwrap_or(false)
    }

    /// Moves `w[i]` strictly inside its bounds (Ipopt's `bound_push` /
    /// `bound_frac` rule).
    pub fn push_inside(&self, w: &mut [f64], push: f64, frac: f64) {
        for (i, wi) in w.iter_mut().enumerate().take(self.nw) {
            if self.is_fixed(i) {
                *wi = self.lower_exact[i];
                continue;
            }
            let (l, u) = (self.lower[i], self.upper[i]);
            match (self.has_lower[i], self.has_upper[i]) {
                (true, true) => {
                    let pl = (push * l.abs().max(1.0)).min(frac * (u - l));
                    let pu = (push * u.abs().max(1.0)).min(frac * (u - l));
                    if l + pl > u - pu {
                        *wi = 0.5 * (l + u);
                    } else {
                        *wi = wi.clamp(l + pl, u - pu);
                    }
                }
                (true, false) => *wi = wi.max(l + push * l.abs().max(1.0)),
                (false, true) => *wi = wi.min(u - push * u.abs().max(1.0)),
                (false, false) => {}
            }
        }
    }
}
