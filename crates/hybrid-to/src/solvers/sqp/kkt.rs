//! KKT error measures and constraint violations (on the scaled problem).

use crate::solution::KktErrors;

/// Ipopt's `s_max`: multipliers above this average size relax the dual and
/// complementarity measures.
const MULTIPLIER_SCALE_MAX: f64 = 100.0;

/// Violation of `l ≤ v ≤ u` (zero inside).
pub(crate) fn violation(v: f64, l: f64, u: f64) -> f64 {
    if v < l {
        l - v
    } else if v > u {
        v - u
    } else {
        0.0
    }
}

/// l1 violation of the constraints `l ≤ g ≤ u`.
pub(crate) fn l1_violation(g: &[f64], lower: &[f64], upper: &[f64]) -> f64 {
    g.iter()
        .zip(lower.iter().zip(upper))
        .map(|(&v, (&l, &u))| violation(v, l, u))
        .sum()
}

/// Max violation of the constraints `l ≤ g ≤ u`.
pub(crate) fn max_violation(g: &[f64], lower: &[f64], upper: &[f64]) -> f64 {
    g.iter()
        .zip(lower.iter().zip(upper))
        .fold(0.0, |a, (&v, (&l, &u))| a.max(violation(v, l, u)))
}

/// Complementarity of a multiplier `mult` (`> 0`: upper side active,
/// `< 0`: lower side) with `l ≤ v ≤ u`; a multiplier on an infinite side
/// counts in full.
fn complementarity(mult: f64, v: f64, l: f64, u: f64) -> f64 {
    if l == u {
        0.0
    } else if mult > 0.0 {
        if u.is_finite() {
            (mult * (u - v)).abs()
        } else {
            mult
        }
    } else if mult < 0.0 {
        if l.is_finite() {
            (mult * (v - l)).abs()
        } else {
            -mult
        }
    } else {
        0.0
    }
}

/// Everything [`kkt_errors`] reads.
pub(crate) struct KktInput<'a> {
    pub(crate) gradient: &'a [f64],
    pub(crate) jacobian: &'a [f64],
    pub(crate) jac_rows: &'a [usize],
    pub(crate) jac_cols: &'a [usize],
    pub(crate) constraints: &'a [f64],
    pub(crate) g_lower: &'a [f64],
    pub(crate) g_upper: &'a [f64],
    pub(crate) x: &'a [f64],
    pub(crate) x_lower: &'a [f64],
    pub(crate) x_upper: &'a [f64],
    pub(crate) lambda: &'a [f64],
    pub(crate) z_lower: &'a [f64],
    pub(crate) z_upper: &'a [f64],
}

/// KKT errors with Ipopt's multiplier-based scaling of the overall error;
/// `work` (`n`) receives the Lagrangian gradient.
pub(crate) fn kkt_errors(k: &KktInput<'_>, work: &mut [f64]) -> KktErrors {
    work.copy_from_slice(k.gradient);
    for ((&r, &c), &v) in k.jac_rows.iter().zip(k.jac_cols).zip(k.jacobian) {
        work[c] += v * k.lambda[r];
    }
    for ((w, &zl), &zu) in work.iter_mut().zip(k.z_lower).zip(k.z_upper) {
        *w += zu - zl;
    }
    let dual = work.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let primal = max_violation(k.constraints, k.g_lower, k.g_upper)
        .max(max_violation(k.x, k.x_lower, k.x_upper));
    let mut compl = 0.0_f64;
    for (i, &lam) in k.lambda.iter().enumerate() {
        compl = compl.max(complementarity(
            lam,
            k.constraints[i],
            k.g_lower[i],
            k.g_upper[i],
        ));
    }
    for j in 0..k.x.len() {
        // A bound multiplier is the "upper" (z_u) or "lower" (−z_l) side.
        let (l, u, v) = (k.x_lower[j], k.x_upper[j], k.x[j]);
        compl = compl.max(complementarity(k.z_upper[j], v, l, u));
        compl = compl.max(complementarity(-k.z_lower[j], v, l, u));
        compl = compl
            .max((-k.z_upper[j]).max(0.0))
            .max((-k.z_lower[j]).max(0.0));
    }
    let count = k.lambda.len() + 2 * k.x.len();
    let sum: f64 = k.lambda.iter().map(|v| v.abs()).sum::<f64>()
        + k.z_lower.iter().map(|v| v.abs()).sum::<f64>()
        + k.z_upper.iter().map(|v| v.abs()).sum::<f64>();
    let s_d = if count == 0 {
        1.0
    } else {
        (sum / count as f64).max(MULTIPLIER_SCALE_MAX) / MULTIPLIER_SCALE_MAX
    };
    KktErrors {
        primal_infeasibility: primal,
        dual_infeasibility: dual,
        complementarity: compl,
        overall: (dual / s_d).max(primal).max(compl / s_d),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn violations() {
        assert_eq!(violation(2.0, 0.0, 1.0), 1.0);
        assert_eq!(violation(-1.0, 0.0, f64::INFINITY), 1.0);
        assert_eq!(violation(0.5, 0.0, 1.0), 0.0);
        assert_eq!(l1_violation(&[2.0, -1.0], &[0.0, 0.0], &[1.0, 1.0]), 2.0);
    }

    /// min x² s.t. x ≥ 1: KKT at x = 1 with λ = −2 (lower side active).
    #[test]
    fn kkt_of_a_known_optimum_is_zero() {
        let mut work = [0.0];
        let k = KktInput {
            gradient: &[2.0],
            jacobian: &[1.0],
            jac_rows: &[0],
            jac_cols: &[0],
            constraints: &[1.0],
            g_lower: &[1.0],
            g_upper: &[f64::INFINITY],
            x: &[1.0],
            x_lower: &[f64::NEG_INFINITY],
            x_upper: &[f64::INFINITY],
            lambda: &[-2.0],
            z_lower: &[0.0],
            z_upper: &[0.0],
        };
        let e = kkt_errors(&k, &mut work);
        assert_eq!(e.overall, 0.0);
        // The wrong sign is a complementarity error.
        let wrong = KktInput {
            lambda: &[2.0],
            gradient: &[-2.0],
            ..k
        };
        let e = kkt_errors(&wrong, &mut work);
        assert_eq!(e.dual_infeasibility, 0.0);
        assert_eq!(e.complementarity, 2.0);
    }
}
