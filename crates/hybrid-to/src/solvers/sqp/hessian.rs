//! The QP Hessian: the exact one made positive definite by a diagonal
//! shift, or a damped-BFGS approximation.

use super::qp::HessianPattern;
use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettings};

/// Factor by which `δ` grows after a failed trial when the last
/// iteration needed none (Ipopt's `κ̄⁺`).
const GROW_FIRST: f64 = 100.0;
/// Growth factor otherwise (Ipopt's `κ⁺`).
const GROW: f64 = 8.0;
/// Decrease of the remembered `δ` for the next iteration (Ipopt's `κ⁻`).
const SHRINK: f64 = 1.0 / 3.0;

/// Limits of the regularisation search.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RegularizationLimits {
    pub(crate) initial: f64,
    pub(crate) min: f64,
    pub(crate) max: f64,
}

/// Finds the smallest `δ` on Ipopt's ladder with `H + δI` positive definite,
/// testing by an `LDLᵀ` factorisation (AMD ordering, symbolic analysis once,
/// no allocation per test).
pub(crate) struct Convexifier {
    factor: Option<QDLDLFactorisation<f64>>,
    indices: Vec<usize>,
    base_diagonal: Vec<f64>,
    last_delta: f64,
    /// Factorisations done (statistics).
    pub(crate) factorizations: usize,
}

impl Convexifier {
    /// Symbolic analysis of `pattern`.
    pub(crate) fn new(pattern: &HessianPattern) -> Result<Self, String> {
        let n = pattern.colptr.len().saturating_sub(1);
        let matrix = CscMatrix::new(
            n,
            n,
            pattern.colptr.clone(),
            pattern.rowval.clone(),
            vec![1.0; pattern.nnz()],
        );
        let factor = if n == 0 {
            None
        } else {
            let settings = QDLDLSettings {
                logical: true,
                regularize_enable: false,
                ..QDLDLSettings::default()
            };
            Some(QDLDLFactorisation::new(&matrix, Some(settings)).map_err(|e| format!("{e:?}"))?)
        };
        Ok(Self {
            factor,
            indices: (0..pattern.nnz()).collect(),
            base_diagonal: vec![0.0; n],
            last_delta: 0.0,
            factorizations: 0,
        })
    }

    /// Whether the upper CSC `values` form a positive definite matrix.
    pub(crate) fn is_positive_definite(&mut self, values: &[f64]) -> bool {
        let Some(factor) = self.factor.as_mut() else {
            return true;
        };
        let n = self.base_diagonal.len();
        factor.update_values(&self.indices, values);
        self.factorizations += 1;
        factor.refactor().is_ok()
            && factor.positive_inertia() == n
            && factor.D.iter().all(|d| d.is_finite())
    }

    /// Adds `δ` to the diagonal of `values` (upper CSC values) in place and
    /// returns it, or `None` when even `limits.max` does not make it
    /// positive definite (or the values are not finite).
    pub(crate) fn convexify(
        &mut self,
        values: &mut [f64],
        diagonal: &[usize],
        limits: RegularizationLimits,
    ) -> Option<f64> {
        if self.factor.is_none() {
            return Some(0.0);
        }
        for (b, &p) in self.base_diagonal.iter_mut().zip(diagonal) {
            *b = values[p];
        }
        let mut delta = 0.0;
        loop {
            for (&b, &p) in self.base_diagonal.iter().zip(diagonal) {
                values[p] = b + delta;
            }
            if self.is_positive_definite(values) {
                self.last_delta = delta;
                return Some(delta);
            }
            for (&b, &p) in self.base_diagonal.iter().zip(diagonal) {
                values[p] = b;
            }
            delta = if delta == 0.0 {
                if self.last_delta == 0.0 {
                    limits.initial
                } else {
                    (SHRINK * self.last_delta).max(limits.min)
                }
            } else if self.last_delta == 0.0 {
                delta * GROW_FIRST
            } else {
                delta * GROW
            };
            if delta.is_nan() || delta > limits.max {
                return None;
            }
        }
    }
}

/// Dense damped-BFGS approximation `B` of the Lagrangian Hessian.
pub(crate) struct DampedBfgs {
    n: usize,
    /// Column-major `n × n`.
    b: Vec<f64>,
    bs: Vec<f64>,
    r: Vec<f64>,
    updated: bool,
    /// Updates skipped because of degenerate curvature (statistics).
    pub(crate) skipped: usize,
}

impl DampedBfgs {
    /// `B = I`.
    pub(crate) fn new(n: usize) -> Self {
        let mut s = Self {
            n,
            b: vec![0.0; n * n],
            bs: vec![0.0; n],
            r: vec![0.0; n],
            updated: false,
            skipped: 0,
        };
        s.reset();
        s
    }

    /// Back to the identity.
    pub(crate) fn reset(&mut self) {
        self.b.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..self.n {
            self.b[j * self.n + j] = 1.0;
        }
        self.updated = false;
    }

    /// Upper-triangle `(row, col)` pairs of the dense pattern, column by column.
    pub(crate) fn upper_pairs(n: usize) -> Vec<(usize, usize)> {
        (0..n).flat_map(|c| (0..=c).map(move |r| (r, c))).collect()
    }

    /// Writes `B`'s upper triangle in the order of [`Self::upper_pairs`].
    pub(crate) fn write_upper(&self, values: &mut [f64]) {
        let mut k = 0;
        for c in 0..self.n {
            for r in 0..=c {
                values[k] = self.b[c * self.n + r];
                k += 1;
            }
        }
    }

    /// Powell-damped update with step `s` and gradient change `y`.
    pub(crate) fn update(&mut self, s: &[f64], y: &[f64]) {
        let n = self.n;
        let sy: f64 = s.iter().zip(y).map(|(a, b)| a * b).sum();
        let ss: f64 = s.iter().map(|a| a * a).sum();
        if ss.is_nan() || ss <= 0.0 || !sy.is_finite() {
            self.skipped += 1;
            return;
        }
        if !self.updated && sy > 0.0 {
            // Nocedal & Wright (6.20): scale the initial identity.
            let yy: f64 = y.iter().map(|a| a * a).sum();
            let gamma = yy / sy;
            if gamma.is_finite() && gamma > 0.0 {
                for j in 0..n {
                    self.b[j * n + j] = gamma;
                }
            }
        }
        for i in 0..n {
            self.bs[i] = (0..n).map(|j| self.b[j * n + i] * s[j]).sum();
        }
        let sbs: f64 = s.iter().zip(&self.bs).map(|(a, b)| a * b).sum();
        if !sbs.is_finite() || sbs <= 0.0 {
            self.skipped += 1;
            return;
        }
        let theta = if sy >= 0.2 * sbs {
            1.0
        } else {
            0.8 * sbs / (sbs - sy)
        };
        for ((r, &yi), &bsi) in self.r.iter_mut().zip(y).zip(&self.bs) {
            *r = theta * yi + (1.0 - theta) * bsi;
        }
        let sr: f64 = s.iter().zip(&self.r).map(|(a, b)| a * b).sum();
        if sr.is_nan() || sr <= f64::EPSILON * sbs {
            self.skipped += 1;
            return;
        }
        for j in 0..n {
            for i in 0..n {
                self.b[j * n + i] += self.r[i] * self.r[j] / sr - self.bs[i] * self.bs[j] / sbs;
            }
        }
        self.updated = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> RegularizationLimits {
        RegularizationLimits {
            initial: 1e-4,
            min: 1e-20,
            max: 1e40,
        }
    }

    #[test]
    fn positive_definite_matrix_needs_no_shift() {
        // [[2, 1], [1, 2]] upper: col0 (0,0)=2; col1 (0,1)=1, (1,1)=2.
        let (p, _) = HessianPattern::from_upper_pairs(2, &[(0, 1)]);
        let mut c = Convexifier::new(&p).expect("symbolic");
        let mut v = vec![2.0, 1.0, 2.0];
        assert_eq!(c.convexify(&mut v, &p.diagonal, limits()), Some(0.0));
        assert_eq!(v, vec![2.0, 1.0, 2.0]);
    }

    #[test]
    fn indefinite_matrix_is_shifted_past_its_smallest_eigenvalue() {
        // [[1, 2], [2, 1]] has eigenvalues 3 and −1.
        let (p, _) = HessianPattern::from_upper_pairs(2, &[(0, 1)]);
        let mut c = Convexifier::new(&p).expect("symbolic");
        let mut v = vec![1.0, 2.0, 1.0];
        let delta = c.convexify(&mut v, &p.diagonal, limits()).expect("shift");
        assert!(delta > 1.0 && delta < 8.0 * 100.0, "delta = {delta}");
        assert_eq!(v[1], 2.0);
        assert!((v[0] - 1.0 - delta).abs() < 1e-12);
        // A singular matrix (zero) needs a positive shift too.
        let mut z = vec![0.0, 0.0, 0.0];
        assert!(c.convexify(&mut z, &p.diagonal, limits()).expect("shift") > 0.0);
        let mut nan = vec![f64::NAN, 0.0, 1.0];
        assert_eq!(c.convexify(&mut nan, &p.diagonal, limits()), None);
    }

    #[test]
    fn bfgs_satisfies_the_secant_equation_and_stays_positive_definite() {
        let mut b = DampedBfgs::new(2);
        let s = [1.0, 0.5];
        let y = [2.0, 1.5];
        b.update(&s, &y);
        // Undamped (sᵀy > 0.2 sᵀBs): B s = y.
        let bs0 = b.b[0] * s[0] + b.b[2] * s[1];
        let bs1 = b.b[1] * s[0] + b.b[3] * s[1];
        assert!((bs0 - y[0]).abs() < 1e-12 && (bs1 - y[1]).abs() < 1e-12);
        // Negative curvature is damped: B stays positive definite.
        b.update(&[1.0, 0.0], &[-1.0, 0.0]);
        let det = b.b[0] * b.b[3] - b.b[1] * b.b[2];
        assert!(b.b[0] > 0.0 && det > 0.0);
        let mut upper = vec![0.0; 3];
        b.write_upper(&mut upper);
        assert_eq!(upper[1], b.b[2]);
    }
}
