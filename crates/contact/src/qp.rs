//! The two-variable box-constrained QP of Algorithm 2 (eq. 13):
//! `min ½ Δᵀ Q Δ + gᵀ Δ  s.t.  lower ≤ Δ ≤ upper`, with `Q = JᵀJ` positive semi-definite.

use crate::error::ContactError;
use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// Which solver handles the single-contact QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum QpBackend {
    /// Exact active-set enumeration for two variables (interior stationary point, then the
    /// minimum on each of the four box edges). The default: the same answer as Clarabel
    /// (to Clarabel's tolerance) and about three orders of magnitude faster.
    #[default]
    ClosedForm,
    /// The Clarabel interior-point solver (kept to cross-check the closed form).
    Clarabel,
}

/// A two-variable QP with box bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxQp {
    /// The Hessian `Q` (symmetric positive semi-definite; only the upper triangle is read).
    pub hessian: Matrix2<f64>,
    /// The linear term `g`.
    pub gradient: Vector2<f64>,
    /// Lower bounds (each ≤ the matching upper bound).
    pub lower: Vector2<f64>,
    /// Upper bounds.
    pub upper: Vector2<f64>,
}

impl BoxQp {
    /// The objective `½ xᵀ Q x + gᵀ x`.
    pub fn objective(&self, x: &Vector2<f64>) -> f64 {
        0.5 * x.dot(&(self.symmetric() * x)) + self.gradient.dot(x)
    }

    /// Solves the QP with `backend`.
    ///
    /// # Errors
    /// [`ContactError::QpFailed`] when Clarabel does not report a solution, or when the data
    /// are not finite.
    pub fn solve(&self, backend: QpBackend) -> Result<Vector2<f64>, ContactError> {
        let finite = self.hessian.iter().all(|v| v.is_finite())
            && self.gradient.iter().all(|v| v.is_finite())
            && self
                .lower
                .iter()
                .chain(self.upper.iter())
                .all(|v| !v.is_nan());
        if !finite {
            return Err(ContactError::QpFailed {
                reason: "non-finite QP data".to_owned(),
            });
        }
        match backend {
            QpBackend::ClosedForm => Ok(self.solve_closed_form()),
            QpBackend::Clarabel => self.solve_clarabel(),
        }
    }

    fn symmetric(&self) -> Matrix2<f64> {
        let off = self.hessian[(0, 1)];
        Matrix2::new(self.hessian[(0, 0)], off, off, self.hessian[(1, 1)])
    }

    /// Exact minimiser for a convex two-variable box QP.
    ///
    /// If `Q` is non-singular and its stationary point lies in the box, that is the unique
    /// minimiser. Otherwise a minimiser lies on the boundary, and the minimum on each edge
    /// (one variable at a bound, the other a clamped 1-D minimiser) is exact, so the best of
    /// the four edge minima is a global minimiser.
    fn solve_closed_form(&self) -> Vector2<f64> {
        let q = self.symmetric();
        let det = q.determinant();
        let scale = q[(0, 0)].abs() + q[(1, 1)].abs();
        if det > 1e-14 * scale * scale {
            let x = Vector2::new(
                (-q[(1, 1)] * self.gradient[0] + q[(0, 1)] * self.gradient[1]) / det,
                (q[(1, 0)] * self.gradient[0] - q[(0, 0)] * self.gradient[1]) / det,
            );
            if (0..2).all(|i| x[i] >= self.lower[i] && x[i] <= self.upper[i]) {
                return x;
            }
        }
        let mut best = Vector2::zeros();
        let mut best_value = f64::INFINITY;
        for fixed in 0..2 {
            let free = 1 - fixed;
            for bound in [self.lower[fixed], self.upper[fixed]] {
                let linear = self.gradient[free] + q[(free, fixed)] * bound;
                let curvature = q[(free, free)];
                let value = if curvature > 0.0 {
                    -linear / curvature
                } else if linear > 0.0 {
                    self.lower[free]
                } else {
                    self.upper[free]
                };
                let mut x = Vector2::zeros();
                x[fixed] = bound;
                x[free] = value.clamp(self.lower[free], self.upper[free]);
                let f = self.objective(&x);
                if f < best_value {
                    best_value = f;
                    best = x;
                }
            }
        }
        best
    }

    fn solve_clarabel(&self) -> Result<Vector2<f64>, ContactError> {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::{
            DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
        };
        let failed = |reason: String| ContactError::QpFailed { reason };
        let q = self.symmetric();
        let p = CscMatrix::new(
            2,
            2,
            vec![0, 1, 3],
            vec![0, 0, 1],
            vec![q[(0, 0)], q[(0, 1)], q[(1, 1)]],
        );
        // x ≤ upper and -x ≤ -lower as A x + s = b, s ≥ 0.
        let a = CscMatrix::new(
            4,
            2,
            vec![0, 2, 4],
            vec![0, 2, 1, 3],
            vec![1.0, -1.0, 1.0, -1.0],
        );
        let b = [self.upper[0], self.upper[1], -self.lower[0], -self.lower[1]];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            // Tighter than the defaults (1e-8) so that weakly active bounds agree with the
            // exact closed form to 1e-6.
            .tol_gap_abs(1e-11)
            .tol_gap_rel(1e-11)
            .tol_feas(1e-11)
            .build()
            .map_err(|e| failed(e.to_string()))?;
        let cones = [NonnegativeConeT(4)];
        let mut solver = DefaultSolver::new(&p, self.gradient.as_slice(), &a, &b, &cones, settings)
            .map_err(|e| failed(e.to_string()))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                match solver.solution.x.as_slice() {
                    [x0, x1] => Ok(Vector2::new(*x0, *x1)),
                    other => Err(failed(format!(
                        "Clarabel returned {} variables",
                        other.len()
                    ))),
                }
            }
            status => Err(failed(format!("Clarabel status {status:?}"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn qp(h: [f64; 3], g: [f64; 2], bound: f64) -> BoxQp {
        BoxQp {
            hessian: Matrix2::new(h[0], h[1], h[1], h[2]),
            gradient: Vector2::new(g[0], g[1]),
            lower: Vector2::repeat(-bound),
            upper: Vector2::repeat(bound),
        }
    }

    #[test]
    fn interior_minimum_is_the_newton_step() {
        let p = qp([2.0, 0.5, 1.0], [-1.0, 0.2], 10.0);
        let x = p.solve(QpBackend::ClosedForm).unwrap();
        assert_relative_eq!(
            p.symmetric() * x + p.gradient,
            Vector2::zeros(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn singular_hessian_is_handled() {
        let p = qp([0.0, 0.0, 0.0], [1.0, -2.0], 0.5);
        let x = p.solve(QpBackend::ClosedForm).unwrap();
        assert_relative_eq!(x, Vector2::new(-0.5, 0.5), epsilon = 1e-15);
    }

    #[test]
    fn nan_data_is_an_error() {
        let p = qp([f64::NAN, 0.0, 1.0], [1.0, 0.0], 1.0);
        assert!(p.solve(QpBackend::ClosedForm).is_err());
    }

    proptest! {
        /// The closed form and Clarabel return the same minimiser on random convex QPs
        /// (J of full column rank, as in the search).
        #[test]
        fn closed_form_agrees_with_clarabel(
            j in proptest::collection::vec(-3.0..3.0f64, 10),
            e in proptest::collection::vec(-3.0..3.0f64, 5),
            bound in 0.01..1.0f64,
        ) {
            let jac = nalgebra::SMatrix::<f64, 5, 2>::from_column_slice(&j)
                + nalgebra::SMatrix::<f64, 5, 2>::from_row_slice(&[0.0, 0.0, 0.5, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0]);
            let res = nalgebra::SVector::<f64, 5>::from_column_slice(&e);
            let p = BoxQp {
                hessian: jac.transpose() * jac,
                gradient: jac.transpose() * res,
                lower: Vector2::repeat(-bound),
                upper: Vector2::repeat(bound),
            };
            let exact = p.solve(QpBackend::ClosedForm).unwrap();
            let ipm = p.solve(QpBackend::Clarabel).unwrap();
            prop_assert!((exact - ipm).norm() < 1e-6 * (1.0 + bound), "{exact} vs {ipm}");
            // Clarabel may sit a hair outside the box, hence the slack.
            prop_assert!(p.objective(&exact) <= p.objective(&ipm) + 1e-8 * (1.0 + p.objective(&ipm).abs()));
        }
    }
}
