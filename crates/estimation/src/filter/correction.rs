//! The gated pose correction of an `N`-dimensional error state, in place (`H = [I_M 0]`,
//! or a general `H`).
//!
//! With `S = P[0..M, 0..M] + R = L L^T` (Cholesky), `W^T = L^-1 H P` (M x N) and
//! `y = L^-1 r`: the squared Mahalanobis distance is `|y|^2`, the correction
//! `K r = W y` and the updated covariance `P - K H P = P - W W^T`, the square-root form
//! of the Kalman update (exactly symmetric, no inverse). Because `H` selects the first `M`
//! error coordinates, `H P` is a copy and every product works on `N`-vectors.
//!
//!
//! The full filter uses `N = 12, M = 6` (position and attitude measured). When the
//! covariance has no correlation between translation `(p, v)` and rotation
//! `(theta, omega)` the update splits exactly into two independent `N = 6, M = 3` updates
//! (the innovation covariance is then block diagonal), about a quarter of the work.

use crate::sparse::Square;

/// An innovation, factorised: computed before deciding whether to apply it.
pub(super) struct Innovation<const N: usize, const M: usize> {
    l: [[f64; M]; M],
    inv_diag: [f64; M],
    hp: [[f64; N]; M],
    y: [f64; M],
    /// Squared Mahalanobis distance `r^T S^-1 r`.
    pub d2: f64,
}

/// Lower Cholesky factor `l` of the M x M matrix `s` (lower triangle read) and the
/// reciprocals of its diagonal; `None` unless `s` is positive definite. Inlined into its
/// one caller so that the factor is not moved through the return value.
#[inline(always)]
fn cholesky<const M: usize>(s: &[[f64; M]; M]) -> Option<([[f64; M]; M], [f64; M])> {
    let mut l = [[0.0; M]; M];
    let mut inv_diag = [0.0; M];
    for i in 0..M {
        for j in 0..=i {
            let mut sum = s[i][j];
            for (a, b) in l[i].iter().zip(&l[j]).take(j) {
                sum -= a * b;
            }
            if i == j {
                if !(sum > 0.0 && sum.is_finite()) {
                    return None;
                }
                l[i][i] = sum.sqrt();
                inv_diag[i] = 1.0 / l[i][i];
            } else {
                l[i][j] = sum * inv_diag[j];
            }
        }
    }
    Some((l, inv_diag))
}

/// `acc += x * s`.
#[inline(always)]
fn axpy<const N: usize>(acc: &mut [f64; N], x: &[f64; N], s: f64) {
    for (a, v) in acc.iter_mut().zip(x) {
        *a += v * s;
    }
}

/// `P[i, j] -= sum_k wt[k][i] wt[k][j]` for the columns `j = J, J + 1` and the rows
/// `i >= j` (column updates over the rows `J..N`; `J` a constant so that the range is fixed
/// at compile time). Nothing for `J >= N`; the strict upper triangle is not written.
#[inline(always)]
fn downdate_pair<const N: usize, const M: usize, const J: usize>(
    p: &mut Square<N>,
    wt: &[[f64; N]; M],
) {
    if J >= N {
        return;
    }
    let mut acc0 = [0.0; N];
    let mut acc1 = [0.0; N];
    for w in wt {
        let (s0, s1) = (
            w.get(J).copied().unwrap_or(0.0),
            w.get(J + 1).copied().unwrap_or(0.0),
        );
        let (Some(lo0), Some(lo1), Some(rows)) = (acc0.get_mut(J..), acc1.get_mut(J..), w.get(J..))
        else {
            continue;
        };
        for ((x0, x1), y) in lo0.iter_mut().zip(lo1.iter_mut()).zip(rows) {
            *x0 += y * s0;
            *x1 += y * s1;
        }
    }
    let o = p.as_mut_slice();
    if let (Some(dst), Some(src)) = (o.get_mut(N * J + J..N * J + N), acc0.get(J..)) {
        for (x, a) in dst.iter_mut().zip(src) {
            *x -= a;
        }
    }
    if let (Some(dst), Some(src)) = (
        o.get_mut(N * (J + 1) + J + 1..N * (J + 2)),
        acc1.get(J + 1..),
    ) {
        for (x, a) in dst.iter_mut().zip(src) {
            *x -= a;
        }
    }
}

impl<const N: usize, const M: usize> Innovation<N, M> {
    /// The innovation of residual `r` (measured minus predicted) with measurement
    /// variances `variances` for the symmetric covariance `p`; `None` when its covariance
    /// is not positive definite or the distance is not finite.
    pub(super) fn new(p: &Square<N>, r: &[f64; M], variances: &[f64; M]) -> Option<Self> {
        // Columns 0..M of the symmetric P, i.e. its first M rows: H P.
        let mut hp = [[0.0; N]; M];
        for (row, col) in hp.iter_mut().zip(p.as_slice().chunks_exact(N)) {
            row.copy_from_slice(col);
        }
        let mut s = [[0.0; M]; M];
        for (s_row, hp_row) in s.iter_mut().zip(&hp) {
            for (x, h) in s_row.iter_mut().zip(hp_row) {
                *x = *h;
            }
        }
        Self::from_rows(hp, s, r, variances)
    }

    /// The innovation of a general measurement matrix `H` (M x N), given `H P` (`hp`, rows)
    /// and `H P H^T` (`s`, lower triangle read), for the same residual and variances.
    pub(super) fn from_rows(
        hp: [[f64; N]; M],
        mut s: [[f64; M]; M],
        r: &[f64; M],
        variances: &[f64; M],
    ) -> Option<Self> {
        for (i, s_row) in s.iter_mut().enumerate() {
            s_row[i] += variances[i];
        }
        let (l, inv_diag) = cholesky(&s)?;
        let mut y = [0.0; M];
        for i in 0..M {
            let mut sum = r[i];
            for k in 0..i {
                sum -= l[i][k] * y[k];
            }
            y[i] = sum * inv_diag[i];
        }
        let d2: f64 = y.iter().map(|v| v * v).sum();
        d2.is_finite().then_some(Self {
            l,
            inv_diag,
            hp,
            y,
            d2,
        })
    }

    /// Applies the update to `p` (the covariance given to [`Innovation::new`]) and returns
    /// the state correction `K r`.
    pub(super) fn apply(&self, p: &mut Square<N>) -> [f64; N] {
        // W^T = L^-1 H P, row by row: all N columns at once.
        let mut wt = [[0.0; N]; M];
        for i in 0..M {
            let mut row = self.hp[i];
            for (wt_k, l_ik) in wt.iter().zip(&self.l[i]).take(i) {
                axpy(&mut row, wt_k, -l_ik);
            }
            for v in &mut row {
                *v *= self.inv_diag[i];
            }
            wt[i] = row;
        }
        let mut dx = [0.0; N];
        for (wt_row, yk) in wt.iter().zip(&self.y) {
            axpy(&mut dx, wt_row, *yk);
        }
        // P - W W^T on and below the diagonal, two columns at a time over the rows from the
        // diagonal on, then mirrored: exactly symmetric, about 60 % of the full product.
        downdate_pair::<N, M, 0>(p, &wt);
        downdate_pair::<N, M, 2>(p, &wt);
        downdate_pair::<N, M, 4>(p, &wt);
        downdate_pair::<N, M, 6>(p, &wt);
        downdate_pair::<N, M, 8>(p, &wt);
        downdate_pair::<N, M, 10>(p, &wt);
        for j in 12..N {
            for i in j..N {
                p[(i, j)] -= wt.iter().map(|w| w[i] * w[j]).sum::<f64>();
            }
        }
        for j in 0..N {
            for i in (j + 1)..N {
                p[(j, i)] = p[(i, j)];
            }
        }
        dx
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::{Covariance, ErrorVector};
    use nalgebra::{SMatrix, SVector};

    const M: usize = 6;
    const N: usize = 12;

    /// The textbook Kalman update with the Joseph form, dense.
    fn reference(p: &Covariance, r: &[f64; M], var: &[f64; M]) -> (ErrorVector, Covariance, f64) {
        let mut h = SMatrix::<f64, M, N>::zeros();
        for i in 0..M {
            h[(i, i)] = 1.0;
        }
        let rm = SMatrix::<f64, M, M>::from_diagonal(&SVector::from_row_slice(var));
        let s = h * p * h.transpose() + rm;
        let s_inv = s.try_inverse().unwrap_or_else(SMatrix::zeros);
        let k = p * h.transpose() * s_inv;
        let rv = SVector::<f64, M>::from_row_slice(r);
        let ikh = Covariance::identity() - k * h;
        let pj = ikh * p * ikh.transpose() + k * rm * k.transpose();
        (k * rv, pj, (rv.transpose() * s_inv * rv)[(0, 0)])
    }

    #[test]
    fn equals_the_joseph_form_kalman_update() {
        let a = Covariance::from_fn(|i, j| (((i * 5 + j * 11) % 7) as f64 - 3.0) * 0.01);
        let p0 = a * a.transpose() + Covariance::identity() * 1e-6;
        let r = [1e-3, -2e-3, 5e-4, 0.004, -0.002, 0.001];
        let var = [1e-6, 1e-6, 1e-6, 7.6e-5, 7.6e-5, 7.6e-5];
        let mut p = p0;
        let Some(innovation) = Innovation::<N, M>::new(&p, &r, &var) else {
            panic!("not positive definite");
        };
        let dx = ErrorVector::from(innovation.apply(&mut p));
        let d2 = innovation.d2;
        let (dx_ref, p_ref, d2_ref) = reference(&p0, &r, &var);
        assert!((dx - dx_ref).abs().max() <= 1e-9 * dx_ref.abs().max());
        assert!((p - p_ref).abs().max() <= 1e-9 * p_ref.abs().max());
        assert!((d2 - d2_ref).abs() <= 1e-9 * d2_ref);
        assert_eq!(p, p.transpose());
        // Not positive definite: no innovation.
        assert!(Innovation::<N, M>::new(&-p0, &r, &[0.0; M]).is_none());
        // A covariance without translation-rotation correlation: the two 6-state halves
        // (p, v) and (theta, omega) updated separately give the full update.
        let t = [0, 1, 2, 6, 7, 8];
        let q = [3, 4, 5, 9, 10, 11];
        let mut split = p0;
        for &i in &t {
            for &j in &q {
                split[(i, j)] = 0.0;
                split[(j, i)] = 0.0;
            }
        }
        let half = |idx: &[usize; 6]| SMatrix::<f64, 6, 6>::from_fn(|i, j| split[(idx[i], idx[j])]);
        let (mut pt, mut pr) = (half(&t), half(&q));
        let it = Innovation::<6, 3>::new(&pt, &[r[0], r[1], r[2]], &[var[0]; 3]);
        let ir = Innovation::<6, 3>::new(&pr, &[r[3], r[4], r[5]], &[var[3]; 3]);
        let (Some(it), Some(ir)) = (it, ir) else {
            panic!("halves not positive definite");
        };
        let (dxt, dxr) = (it.apply(&mut pt), ir.apply(&mut pr));
        let (dx_ref, p_ref, d2_ref) = reference(&split, &r, &var);
        assert!((it.d2 + ir.d2 - d2_ref).abs() <= 1e-9 * d2_ref);
        for a in 0..6 {
            assert!((dxt[a] - dx_ref[t[a]]).abs() <= 1e-9 * dx_ref.abs().max());
            assert!((dxr[a] - dx_ref[q[a]]).abs() <= 1e-9 * dx_ref.abs().max());
            for b in 0..6 {
                assert!((pt[(a, b)] - p_ref[(t[a], t[b])]).abs() <= 1e-9 * p_ref.abs().max());
                assert!((pr[(a, b)] - p_ref[(q[a], q[b])]).abs() <= 1e-9 * p_ref.abs().max());
                assert!(p_ref[(t[a], q[b])].abs() <= 1e-15);
            }
        }
    }
}
