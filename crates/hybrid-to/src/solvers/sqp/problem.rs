//! The problem as the SQP iterations see it: validated structure, bound
//! classification and the gradient-based scaling.

use crate::nlp::{NlpBounds, NlpDims};

/// Which sides of a bound pair are finite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum BoundKind {
    /// Both infinite.
    Free,
    /// Only the lower one finite.
    Lower,
    /// Only the upper one finite.
    Upper,
    /// Both finite and different.
    Both,
    /// Both finite and equal (an equality).
    Fixed,
}

impl BoundKind {
    /// Classifies `l ≤ v ≤ u`.
    pub(crate) fn of(lower: f64, upper: f64) -> Self {
        match (lower.is_finite(), upper.is_finite()) {
            (false, false) => Self::Free,
            (true, false) => Self::Lower,
            (false, true) => Self::Upper,
            (true, true) if lower == upper => Self::Fixed,
            (true, true) => Self::Both,
        }
    }

    /// Has a finite lower side (and is not an equality).
    pub(crate) fn has_lower(self) -> bool {
        matches!(self, Self::Lower | Self::Both)
    }

    /// Has a finite upper side (and is not an equality).
    pub(crate) fn has_upper(self) -> bool {
        matches!(self, Self::Upper | Self::Both)
    }
}

/// Checks sizes, index ranges and uniqueness of the sparsity patterns.
pub(crate) fn validate_dims(dims: &NlpDims) -> Result<(), String> {
    let (n, m) = (dims.n, dims.m);
    let jac = &dims.jacobian;
    if jac.nrows != m || jac.ncols != n || jac.rows.len() != jac.cols.len() {
        return Err(format!(
            "Jacobian pattern is {}x{} with {} rows / {} cols entries, expected {m}x{n}",
            jac.nrows,
            jac.ncols,
            jac.rows.len(),
            jac.cols.len()
        ));
    }
    let hess = &dims.hessian;
    if hess.nrows != n || hess.ncols != n || hess.rows.len() != hess.cols.len() {
        return Err(format!(
            "Hessian pattern is {}x{} with {} rows / {} cols entries, expected {n}x{n}",
            hess.nrows,
            hess.ncols,
            hess.rows.len(),
            hess.cols.len()
        ));
    }
    for (k, (&r, &c)) in jac.rows.iter().zip(&jac.cols).enumerate() {
        if r >= m || c >= n {
            return Err(format!("Jacobian entry {k} at ({r}, {c}) is out of range"));
        }
    }
    for (k, (&r, &c)) in hess.rows.iter().zip(&hess.cols).enumerate() {
        if r >= n || c >= n || r < c {
            return Err(format!(
                "Hessian entry {k} at ({r}, {c}) is out of range or not in the lower triangle"
            ));
        }
    }
    check_unique("Jacobian", &jac.rows, &jac.cols)?;
    check_unique("Hessian", &hess.rows, &hess.cols)
}

fn check_unique(what: &str, rows: &[usize], cols: &[usize]) -> Result<(), String> {
    let mut pairs: Vec<(usize, usize)> = rows.iter().copied().zip(cols.iter().copied()).collect();
    pairs.sort_unstable();
    match pairs.windows(2).find(|w| w[0] == w[1]) {
        Some(w) => Err(format!("{what} entry ({}, {}) is repeated", w[0].0, w[0].1)),
        None => Ok(()),
    }
}

/// Checks bound sizes and consistency (`l ≤ u`, no NaN).
pub(crate) fn validate_bounds(bounds: &NlpBounds, n: usize, m: usize) -> Result<(), String> {
    let sizes = [
        ("x_lower", bounds.x_lower.len(), n),
        ("x_upper", bounds.x_upper.len(), n),
        ("g_lower", bounds.g_lower.len(), m),
        ("g_upper", bounds.g_upper.len(), m),
    ];
    for (name, got, expected) in sizes {
        if got != expected {
            return Err(format!("{name} has length {got}, expected {expected}"));
        }
    }
    let pairs = [
        ("variable", &bounds.x_lower, &bounds.x_upper),
        ("constraint", &bounds.g_lower, &bounds.g_upper),
    ];
    for (what, lower, upper) in pairs {
        for (i, (&l, &u)) in lower.iter().zip(upper.iter()).enumerate() {
            if l.is_nan() || u.is_nan() || l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
                return Err(format!("{what} {i} has inconsistent bounds [{l}, {u}]"));
            }
        }
    }
    Ok(())
}

/// Moves `x` into the box, `push` relative to the bound magnitude and the
/// box width (Ipopt's `bound_push` = `bound_frac` rule); `push = 0` projects.
pub(crate) fn push_into_bounds(x: &mut [f64], lower: &[f64], upper: &[f64], push: f64) {
    for ((xi, &l), &u) in x.iter_mut().zip(lower).zip(upper) {
        if l == u {
            *xi = l;
            continue;
        }
        let width = u - l;
        if l.is_finite() {
            let margin = (push * l.abs().max(1.0)).min(push * width);
            if *xi < l + margin {
                *xi = l + margin;
            }
        }
        if u.is_finite() {
            let margin = (push * u.abs().max(1.0)).min(push * width);
            if *xi > u - margin {
                *xi = u - margin;
            }
        }
    }
}

/// Objective and per-constraint scale factors (`≤ 1`).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Scaling {
    /// Objective factor `s_f`.
    pub(crate) objective: f64,
    /// Constraint factors `s_g` (`m`).
    pub(crate) constraints: Vec<f64>,
}

impl Scaling {
    /// No scaling.
    pub(crate) fn identity(m: usize) -> Self {
        Self {
            objective: 1.0,
            constraints: vec![1.0; m],
        }
    }

    /// Ipopt's gradient-based scaling from the gradient and Jacobian at the
    /// start point: `s = min(1, max_gradient / ‖∇·‖∞)`.
    pub(crate) fn gradient_based(
        &mut self,
        max_gradient: f64,
        gradient: &[f64],
        jac_rows: &[usize],
        jacobian: &[f64],
    ) {
        let gmax = gradient.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        self.objective = factor(max_gradient, gmax);
        self.constraints.iter_mut().for_each(|s| *s = 0.0);
        for (&r, &v) in jac_rows.iter().zip(jacobian) {
            if let Some(s) = self.constraints.get_mut(r) {
                *s = s.max(v.abs());
            }
        }
        for s in &mut self.constraints {
            *s = factor(max_gradient, *s);
        }
    }
}

fn factor(max_gradient: f64, norm: f64) -> f64 {
    if norm > max_gradient {
        max_gradient / norm
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nlp::SparsityPattern;

    #[test]
    fn bound_kinds() {
        assert_eq!(
            BoundKind::of(f64::NEG_INFINITY, f64::INFINITY),
            BoundKind::Free
        );
        assert_eq!(BoundKind::of(1.0, 1.0), BoundKind::Fixed);
        assert_eq!(BoundKind::of(0.0, 1.0), BoundKind::Both);
        assert!(BoundKind::of(0.0, f64::INFINITY).has_lower());
        assert!(BoundKind::of(f64::NEG_INFINITY, 0.0).has_upper());
    }

    #[test]
    fn repeated_and_upper_triangle_entries_are_rejected() {
        let mut dims = NlpDims {
            n: 2,
            m: 1,
            jacobian: SparsityPattern {
                nrows: 1,
                ncols: 2,
                rows: vec![0, 0],
                cols: vec![1, 1],
            },
            hessian: SparsityPattern::empty(2, 2),
        };
        assert!(validate_dims(&dims).is_err());
        dims.jacobian.cols = vec![0, 1];
        assert!(validate_dims(&dims).is_ok());
        dims.hessian.rows = vec![0];
        dims.hessian.cols = vec![1];
        assert!(validate_dims(&dims).is_err());
    }

    #[test]
    fn inconsistent_bounds_are_rejected() {
        let mut b = NlpBounds::unbounded(2, 1);
        assert!(validate_bounds(&b, 2, 1).is_ok());
        b.x_lower[1] = 2.0;
        b.x_upper[1] = 1.0;
        assert!(validate_bounds(&b, 2, 1).is_err());
        assert!(validate_bounds(&NlpBounds::unbounded(2, 1), 3, 1).is_err());
    }

    #[test]
    fn push_moves_points_inside() {
        let mut x = [-5.0, 0.0, 3.0];
        push_into_bounds(&mut x, &[0.0, 0.0, 1.0], &[1.0, f64::INFINITY, 1.0], 1e-2);
        assert_eq!(x, [0.01, 0.01, 1.0]);
    }

    #[test]
    fn scaling_caps_large_gradients() {
        let mut s = Scaling::identity(2);
        s.gradient_based(100.0, &[1000.0, 1.0], &[0, 1], &[5.0, -400.0]);
        assert_eq!(s.objective, 0.1);
        assert_eq!(s.constraints, vec![1.0, 0.25]);
    }
}
