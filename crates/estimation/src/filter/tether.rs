//! The tether-aware filter step on the constraint's 10-dimensional tangent space.
//!
//! A taut tether imposes `c(x) = (|a - anchor| - L, n . da/dt) = 0`, so the error state of a
//! state on the constraint lies in the tangent space `C dx = 0` (`C = dc/dx`, 2 x 12): ten
//! degrees of freedom, not twelve. The filter carries the covariance there exactly (a
//! perfect constraint, no pseudo-measurement noise):
//!
//! * Coordinates: with `k` the axis along which the tether direction `n` is largest
//!   (`|n_k| >= 1/sqrt(3)`), the errors `dp_k` and `dv_k` are eliminated: `dx = T delta`,
//!   `delta` the other ten error coordinates and the two eliminated ones
//!   `(dp_k, dv_k) = -C_d^-1 C_kept delta` (`C_d`, the 2 x 2 block of `C` on them, is
//!   `[[n_k, 0], [., n_k]]`, so `det C_d = n_k^2 >= 1/3`). The covariance is
//!   `P = T Sigma T^T`; `Sigma` is simply the kept 10 x 10 block of `P`.
//! * Propagation: the flow Jacobian `F` (including the projection's Jacobian) maps the
//!   tangent space at `x` into the one at `x'` (`C(x') F = 0`, because the projection lands
//!   on the constraint), so `F P F^T = T' F_r Sigma F_r^T T'^T` with `F_r = S F T` (`S` picks
//!   the kept rows): a 10 x 10 congruence. The white process noise `Q` does not respect the
//!   constraint; it is conditioned on `C(x') dx = 0`:
//!   `Q_c = Q - Q C^T (C Q C^T)^-1 C Q`, which together equals conditioning
//!   `F P F^T + Q` on the constraint.
//!   One integration step (the 250 Hz case) does not form a 12 x 12 Jacobian at all: the
//!   flow keeps the constraint, so it maps tangent spaces into tangent spaces and the
//!   tangent coordinates obey `d delta / dt = A_r delta` with `A_r = S A T` (`S` is a
//!   fixed selection). `F_r = I + h A_r + (h A_r)^2 / 2` with `A_r` at the step's
//!   midpoint (`T` there: the mean of the bases at both ends), the same second order as
//!   the 12 x 12 `S J_p (I + hA + (hA)^2 / 2) T` it replaces (both 4e-6 from central
//!   differences of the step, 2e-7 apart; `tests` below). Of `A_r`, only the two kept
//!   velocity rows and the three angular-velocity rows are dynamic; the kinematic rows
//!   are unit rows and `[omega]x` (see [`reduced_step_map`]).
//! * Pose update on `Sigma` with `H_r = H T` (five unit rows and the row of `dp_k`), by
//!   six sequential scalar updates (the measurement noise is diagonal).
//! * The corrected state is projected onto the constraint and `Sigma` carried over: the
//!   kept coordinates unchanged, the eliminated ones re-derived from the constraint at the
//!   new state (`P <- Pi P Pi^T`, `Pi = I - E (C E)^-1 C` with `E` selecting `dp_k, dv_k`:
//!   the oblique projection onto the new tangent space; like the usual EKF, the covariance
//!   is not transported through the correction otherwise).
//!
//! * Representation: after a tether update the filter keeps `(state, basis, Sigma)`
//!   ([`TangentCovariance`]) as its covariance; the next update starts from that `Sigma`
//!   (no gather from the 12 x 12 matrix) and the 12 x 12 `T Sigma T^T` is formed only when
//!   the estimate is read (`Ekf::estimate`, once per update).
//! * The dynamic rows of `A_r` come from the acceleration Jacobian in factored form
//!   (`dynamics::TetherRates`: geometric 3 x 3 blocks plus rank-1 terms through the
//!   tension gradient), so the gradient is contracted with `T` once instead of forming the
//!   eight 3 x 3 blocks of `A` first.
//!
//! Every step equals the dense 12 x 12 computation (conditioning with zero noise, Joseph
//! form, `Pi`) up to round-off (`filter::tests`). The model is a rigid rod (bilateral): a slack
//! rope is not modelled (see the crate's limitations); a body whose rope goes slack
//! produces large innovations, which the gate rejects, and after `max_consecutive_outliers`
//! the filter re-initialises from the rejected samples.

use nalgebra::SMatrix;

use super::settings::EkfSettings;
use super::{pose_residual, Estimate};
use crate::dynamics::{midpoint, Dynamics, TetherRates, SHORT_STEP};
use crate::environment::Environment;
use crate::error::{EstimationError, Result};
use crate::measurement::ValidPose;
use crate::simd::Kernel;
use crate::sparse::{congruence_lower_into, mirror_lower, mirror_upper, mul_add, Square};
use crate::state::{block, Covariance, ErrorVector, RigidBodyState};

/// Dimension of the constraint's tangent space.
pub(super) const NT: usize = 10;

/// A covariance on the tangent coordinates `delta`.
pub(super) type Tangent = Square<NT>;

/// The kept error coordinates when eliminating `dp_k`, `dv_k`, for `k = 0, 1, 2`.
const KEPT: [[usize; NT]; 3] = [
    [1, 2, 3, 4, 5, 7, 8, 9, 10, 11],
    [0, 2, 3, 4, 5, 6, 8, 9, 10, 11],
    [0, 1, 3, 4, 5, 6, 7, 9, 10, 11],
];

/// The two axes other than `k`, for `k = 0, 1, 2`.
const KEPT_AXES: [[usize; 2]; 3] = [[1, 2], [0, 2], [0, 1]];

/// Jacobian of the tether's constraint residuals (2 x 12).
type ConstraintJacobian = SMatrix<f64, 2, 12>;

/// The tangent space of the constraint at a state, in eliminated coordinates.
#[derive(Debug, Clone, Copy)]
pub(super) struct TangentBasis {
    /// The eliminated axis `k` (the kept coordinates are `KEPT[k]`; not stored, so that
    /// the basis, which the filter moves a few times per update, stays small).
    axis: usize,
    /// Row `j` of `T` for the eliminated coordinate `dropped()[j]`.
    eliminated: [[f64; NT]; 2],
}

impl TangentBasis {
    /// The axis along which the tether direction (first three entries of `C`'s length row)
    /// is largest.
    pub(super) fn axis_of(c: &ConstraintJacobian) -> usize {
        (0..3)
            .max_by(|&a, &b| c[(0, a)].abs().total_cmp(&c[(0, b)].abs()))
            .unwrap_or(2)
    }

    /// The basis eliminating `dp_axis` and `dv_axis`; `None` when they cannot be solved
    /// for (never for a finite state on a tether of positive length).
    pub(super) fn new(c: &ConstraintJacobian, axis: usize) -> Option<Self> {
        let mut basis = Self {
            axis,
            eliminated: [[0.0; NT]; 2],
        };
        basis.set(c, axis)?;
        Some(basis)
    }

    /// Makes this the basis of [`TangentBasis::new`] in place (no 168-byte move);
    /// `None` when that is `None` (this basis is then not valid).
    pub(super) fn set(&mut self, c: &ConstraintJacobian, axis: usize) -> Option<()> {
        self.axis = axis;
        match axis {
            0 => eliminated_rows::<0>(c, &mut self.eliminated),
            1 => eliminated_rows::<1>(c, &mut self.eliminated),
            2 => eliminated_rows::<2>(c, &mut self.eliminated),
            _ => None,
        }
    }

    /// The eliminated axis.
    pub(super) fn axis(&self) -> usize {
        self.axis
    }

    /// The kept error coordinates, in the order of the tangent coordinates.
    fn kept(&self) -> &'static [usize; NT] {
        KEPT.get(self.axis).unwrap_or(&KEPT[2])
    }

    fn dropped(&self) -> [usize; 2] {
        [
            block::POSITION + self.axis,
            block::LINEAR_VELOCITY + self.axis,
        ]
    }

    /// `Sigma = S P S^T`, the kept block of `p` (the covariance of `delta` when `p` lies on
    /// this tangent space).
    pub(super) fn gather(&self, p: &Covariance) -> Tangent {
        match self.axis {
            0 => gather_on::<0>(p),
            1 => gather_on::<1>(p),
            _ => gather_on::<2>(p),
        }
    }

    /// `P = T Sigma T^T` (exactly symmetric for a symmetric `sigma`). In the order kept,
    /// eliminated: `[[Sigma, Sigma M^T], [M Sigma, M Sigma M^T]]` (`M`: the eliminated rows
    /// of `T`), scattered to the error coordinates.
    #[cfg(test)]
    fn expand(&self, sigma: &Tangent) -> Covariance {
        let mut p = Covariance::zeros();
        self.expand_into(sigma, &mut p);
        p
    }

    /// [`TangentBasis::expand`] into `p` (every entry written).
    pub(super) fn expand_into(&self, sigma: &Tangent, p: &mut Covariance) {
        match self.axis {
            0 => expand_on::<0>(&self.eliminated, sigma, p),
            1 => expand_on::<1>(&self.eliminated, sigma, p),
            _ => expand_on::<2>(&self.eliminated, sigma, p),
        }
    }

    /// `S M T` for a 12 x 12 map `m` (a flow Jacobian including the projection's) from
    /// this tangent space into the error space at a state whose basis eliminates the same
    /// axis. Column by column: `(M T)[:, b]` is three columns of `m`, its kept rows
    /// gathered.
    pub(super) fn reduce(&self, m: &Covariance) -> Tangent {
        match self.axis {
            0 => reduce_on::<0>(&self.eliminated, m),
            1 => reduce_on::<1>(&self.eliminated, m),
            _ => reduce_on::<2>(&self.eliminated, m),
        }
    }

    /// The rows of the reduced rate matrix `A_r = S A T_mid` that are not fixed by the
    /// kinematics: the kept velocity axes (two rows of `d acc / dx`) and the three rows of
    /// `d alpha / dx`, each over the ten tangent coordinates. `T_mid` is the basis halfway
    /// along the step, the mean of this one and `next`'s (both eliminate the same axis;
    /// the basis is smooth in the state, so the mean is the midpoint's to `O(h^2)`).
    /// Row `i` of `A T` is `A[i, kept] + A[i, dp_k] m_0 + A[i, dv_k] m_1` (`m`: the
    /// eliminated rows of `T_mid`); with `A`'s rows in the factored form of
    /// [`TetherRates`], the tension gradient is contracted with `T` once.
    fn rate_rows(&self, next: &Self, rates: &TetherRates) -> [[f64; NT]; 5] {
        let mut m = [[0.0; NT]; 2];
        for ((m_r, a), b) in m.iter_mut().zip(&self.eliminated).zip(&next.eliminated) {
            for ((x, a), b) in m_r.iter_mut().zip(a).zip(b) {
                *x = 0.5 * (a + b);
            }
        }
        match self.axis {
            0 => rate_rows_on::<0>(&m, rates),
            1 => rate_rows_on::<1>(&m, rates),
            _ => rate_rows_on::<2>(&m, rates),
        }
    }

    /// `T delta`.
    pub(super) fn tangent(&self, delta: &[f64; NT]) -> ErrorVector {
        let mut dx = ErrorVector::zeros();
        for (&i, d) in self.kept().iter().zip(delta) {
            dx[i] = *d;
        }
        for (&i, m) in self.dropped().iter().zip(&self.eliminated) {
            dx[i] = m.iter().zip(delta).map(|(a, b)| a * b).sum();
        }
        dx
    }

    /// Adds `S Q_c S^T` to the lower triangle of `sigma` (the upper one is not read) and
    /// mirrors it: the process noise conditioned on `C dx = 0` (`c` at the
    /// predicted state), on the kept coordinates; `None` (and `sigma` unchanged) if
    /// `C Q C^T` is singular. `Q` is given by its
    /// diagonal `q.diagonal` and the entries `q.coupling[a] = Q[a, partner(a)]` with
    /// `partner(a) = (a + 6) % 12` (position with velocity, attitude with angular velocity:
    /// the white-acceleration noise couples nothing else). The eliminated pair
    /// `(dp_k, dv_k)` is a pair of partners, so every kept coordinate's partner is kept.
    ///
    /// `Q_c = Q - U G^-1 U^T` with `U = Q C^T`, `G = C Q C^T` (2 x 2): the rank-2 term by
    /// column updates of the kept rows of `U` on the lower triangle, then mirrored (exactly
    /// symmetric). The kept coordinates are sorted
    /// `(p, theta, v, omega)` with the same axes, so the partner of slot `i` is `i +- 5`.
    pub(super) fn add_conditioned_noise(
        &self,
        sigma: &mut Tangent,
        q: &ProcessNoise,
        c: &ConstraintJacobian,
    ) -> Option<()> {
        let mut qc = [[0.0_f64; 2]; 12];
        for (a, row) in qc.iter_mut().enumerate() {
            let partner = (a + 6) % 12;
            for (r, x) in row.iter_mut().enumerate() {
                *x = q.diagonal[a] * c[(r, a)] + q.coupling[a] * c[(r, partner)];
            }
        }
        let mut g = nalgebra::Matrix2::<f64>::zeros();
        for (a, row) in qc.iter().enumerate() {
            for r in 0..2 {
                for s in 0..2 {
                    g[(r, s)] += c[(r, a)] * row[s];
                }
            }
        }
        let g_inv = g.try_inverse()?;
        let (g00, g01, g11) = (
            g_inv[(0, 0)],
            0.5 * (g_inv[(0, 1)] + g_inv[(1, 0)]),
            g_inv[(1, 1)],
        );
        let u: [[f64; NT]; 2] = match self.axis {
            0 => kept_rows::<0>(&qc),
            1 => kept_rows::<1>(&qc),
            _ => kept_rows::<2>(&qc),
        };
        let mut v = [[0.0; NT]; 2];
        for (i, (a, b)) in u[0].iter().zip(&u[1]).enumerate() {
            v[0][i] = g00 * a + g01 * b;
            v[1][i] = g01 * a + g11 * b;
        }
        // On and below the diagonal, then mirrored.
        for (j, col) in sigma.as_mut_slice().chunks_exact_mut(NT).enumerate() {
            let (v0, v1) = (v[0][j], v[1][j]);
            let (Some(lower), Some(u0), Some(u1)) =
                (col.get_mut(j..), u[0].get(j..), u[1].get(j..))
            else {
                continue;
            };
            for ((x, a), b) in lower.iter_mut().zip(u0).zip(u1) {
                *x -= a * v0 + b * v1;
            }
        }
        for (i, &ci) in self.kept().iter().enumerate() {
            sigma[(i, i)] += q.diagonal[ci];
            if i >= 5 {
                sigma[(i, i - 5)] += q.coupling[ci];
            }
        }
        mirror_lower(sigma);
        Some(())
    }

    /// The gated pose update of `sigma` in place, by six sequential scalar updates on the
    /// tangent coordinates (the measurement noise is diagonal, so they equal the joint
    /// update): `H_r = H T` has five unit rows (the kept position axes and the attitude)
    /// and, for the eliminated position axis, the row `m_0` of `T` giving `dp_axis`. Each
    /// scalar update with row `h`, variance `v` and residual `e = r_a - h delta` is
    /// `s = h Sigma h^T + v`, `delta += Sigma h^T e / s`, `Sigma -= (Sigma h^T)(Sigma h^T)^T / s`
    /// (on the lower triangle, mirrored at the end: exactly symmetric); the squared
    /// Mahalanobis distance of the pose is the sum of `e^2 / s`. No square roots, and
    /// `Sigma h^T` is a column of `Sigma` for the unit rows.
    ///
    /// Returns whether the pose passed the gate `gate` (`sigma` is changed only then), its
    /// squared distance and the correction `delta`; `None` (and `sigma` unchanged) when an
    /// innovation variance is not positive or the distance is not finite.
    ///
    /// Compiled for AVX2 with fused multiply-adds when the CPU has them ([`crate::simd`]).
    pub(super) fn pose_update(
        &self,
        sigma: &mut Tangent,
        r: &[f64; 6],
        variances: &[f64; 6],
        gate: f64,
    ) -> Option<(bool, f64, [f64; NT])> {
        crate::simd::run(PoseUpdate {
            basis: self,
            sigma,
            r,
            variances,
            gate,
        })
    }

    /// [`TangentBasis::pose_update`] with plain (`FUSED = false`) or fused multiply-adds.
    #[inline(always)]
    fn pose_update_with<const FUSED: bool>(
        &self,
        sigma: &mut Tangent,
        r: &[f64; 6],
        variances: &[f64; 6],
        gate: f64,
    ) -> Option<(bool, f64, [f64; NT])> {
        // In place on the lower triangle of `sigma`: its strict upper triangle keeps the
        // prior, so when the pose is gated or an update fails the prior is restored from it
        // and the diagonal kept here (no copy of the matrix).
        let diagonal: [f64; NT] = std::array::from_fn(|i| sigma[(i, i)]);
        let work = &mut sigma.data.0;
        let fused = match self.axis {
            0 => sequential_pose_update::<0, FUSED>(&self.eliminated[0], work, r, variances),
            1 => sequential_pose_update::<1, FUSED>(&self.eliminated[0], work, r, variances),
            _ => sequential_pose_update::<2, FUSED>(&self.eliminated[0], work, r, variances),
        };
        let restore = |sigma: &mut Tangent| {
            mirror_upper(sigma);
            for (i, d) in diagonal.iter().enumerate() {
                sigma[(i, i)] = *d;
            }
        };
        let Some((d2, delta)) = fused else {
            restore(sigma);
            return None;
        };
        if d2 > gate {
            restore(sigma);
            return Some((false, d2, delta));
        }
        mirror_lower(sigma);
        Some((true, d2, delta))
    }
}

/// The eliminated rows of [`TangentBasis`] for the axis `K`, written into `rows`:
/// `-C_d^-1 C_kept` with `C_d` the 2 x 2 block of `c` on `(dp_K, dv_K)`; `None` (and `rows`
/// partly written) when `C_d` is (nearly) singular or an entry is not finite. `c` is read from its column-major storage at fixed offsets.
fn eliminated_rows<const K: usize>(
    c: &ConstraintJacobian,
    rows: &mut [[f64; NT]; 2],
) -> Option<()> {
    let kept = KEPT.get(K).copied().unwrap_or(KEPT[2]);
    let c: &[f64; 24] = c.as_slice().try_into().ok()?;
    let (dp, dv) = (2 * (block::POSITION + K), 2 * (block::LINEAR_VELOCITY + K));
    let (a, d) = (c.get(dp).copied()?, c.get(dp + 1).copied()?);
    let (b, e) = (c.get(dv).copied()?, c.get(dv + 1).copied()?);
    let det = a * e - b * d;
    if !(det.abs() > 1e-6 && det.is_finite()) {
        return None;
    }
    let inv = 1.0 / det;
    let mut sum = 0.0;
    for (col, &i) in kept.iter().enumerate() {
        let (u0, u1) = (c[2 * i], c[2 * i + 1]);
        let (m0, m1) = (-(e * u0 - b * u1) * inv, -(a * u1 - d * u0) * inv);
        rows[0][col] = m0;
        rows[1][col] = m1;
        sum += m0 + m1;
    }
    // A NaN or infinity in any entry makes the sum non-finite.
    sum.is_finite().then_some(())
}

/// [`TangentBasis::pose_update`] for the eliminated axis `K` on the columns `work` of the
/// symmetric covariance (on return only the lower triangle, `work[j][i]` for `i >= j`, is
/// the update's; the strict upper triangle is neither written nor read after the first
/// row, so it still holds the prior). The eliminated row first, while `work` is still the full symmetric
/// matrix (its `Sigma m_0` reads whole columns); then the unit rows, whose columns are
/// read from the lower triangle.
#[inline(always)]
fn sequential_pose_update<const K: usize, const FUSED: bool>(
    m0: &[f64; NT],
    work: &mut [[f64; NT]; NT],
    r: &[f64; 6],
    variances: &[f64; 6],
) -> Option<(f64, [f64; NT])> {
    let mut delta = [0.0; NT];
    let mut d2 = 0.0;
    // The eliminated position axis: Sigma m_0 from the full columns.
    let mut ph = [0.0; NT];
    for (col, &m) in work.iter().zip(m0) {
        for (acc, x) in ph.iter_mut().zip(col) {
            *acc = mul_add::<FUSED>(*acc, *x, m);
        }
    }
    let scalar = |a: usize, ph: &[f64; NT]| Scalar {
        s: ph_dot(ph, a, K, m0) + variances[a],
        r: r[a],
    };
    if !scalar(K, &ph).fuse::<FUSED>(work, &ph, 0.0, &mut delta, &mut d2) {
        return None;
    }
    // The unit rows: measured coordinate a is kept slot a below K, a - 1 above (the
    // attitude, 3..6, at slots 2..5).
    for a in (0..6).filter(|&a| a != K) {
        let slot = if a < K { a } else { a - 1 };
        // Column `slot` of the symmetric matrix from its lower triangle: row `slot` of the
        // columns before it, then the column itself from the diagonal on.
        // (The whole column, then the entries above the diagonal: a variable-length
        // slice copy would be a `memcpy` call.)
        let mut ph = work.get(slot).copied().unwrap_or([0.0; NT]);
        for (x, col) in ph.iter_mut().zip(work.iter()).take(slot) {
            *x = col.get(slot).copied().unwrap_or(0.0);
        }
        let hx = delta[slot];
        if !scalar(a, &ph).fuse::<FUSED>(work, &ph, hx, &mut delta, &mut d2) {
            return None;
        }
    }
    d2.is_finite().then_some((d2, delta))
}

/// One scalar measurement: its innovation variance `h Sigma h^T + v` and its residual.
struct Scalar {
    s: f64,
    r: f64,
}

impl Scalar {
    /// Fuses the measurement whose `Sigma h^T` is `ph` and whose prediction from the
    /// correction so far is `hx` into the lower triangle of `work`, `delta` and `d2`;
    /// `false` (nothing changed) when the variance is not positive.
    #[inline(always)]
    fn fuse<const FUSED: bool>(
        &self,
        work: &mut [[f64; NT]; NT],
        ph: &[f64; NT],
        hx: f64,
        delta: &mut [f64; NT],
        d2: &mut f64,
    ) -> bool {
        if !(self.s > 0.0 && self.s.is_finite()) {
            return false;
        }
        let inv = 1.0 / self.s;
        let e = self.r - hx;
        *d2 += e * e * inv;
        let gain = e * inv;
        for (x, p) in delta.iter_mut().zip(ph) {
            *x = mul_add::<FUSED>(*x, *p, gain);
        }
        for (j, w) in work.iter_mut().enumerate() {
            let c = ph[j] * inv;
            if let (Some(lower), Some(p)) = (w.get_mut(j..), ph.get(j..)) {
                for (x, y) in lower.iter_mut().zip(p) {
                    *x = mul_add::<FUSED>(*x, -*y, c);
                }
            }
        }
        true
    }
}

/// `h Sigma h^T` for the measured coordinate `a` given `ph = Sigma h^T`: the entry of its
/// kept slot, or `m_0 . ph` for the eliminated position axis `k`.
#[inline(always)]
fn ph_dot(ph: &[f64; NT], a: usize, k: usize, m0: &[f64; NT]) -> f64 {
    if a == k {
        return ph.iter().zip(m0).map(|(x, m)| x * m).sum();
    }
    let slot = if a < k { a } else { a - 1 };
    ph.get(slot).copied().unwrap_or(0.0)
}

/// [`TangentBasis::expand_into`] for the eliminated axis `K` (a compile-time constant, so
/// every scattered entry has a fixed offset).
fn expand_on<const K: usize>(eliminated: &[[f64; NT]; 2], sigma: &Tangent, p: &mut Covariance) {
    // u_r = Sigma m_r: the cross-covariances of the eliminated coordinates.
    let mut u = [[0.0; NT]; 2];
    for (u_r, m_r) in u.iter_mut().zip(eliminated) {
        for (col, &m) in sigma.as_slice().chunks_exact(NT).zip(m_r) {
            for (acc, s) in u_r.iter_mut().zip(col) {
                *acc += s * m;
            }
        }
    }
    let dot = |a: &[f64; NT], b: &[f64; NT]| -> f64 { a.iter().zip(b).map(|(x, y)| x * y).sum() };
    let (m0, m1) = (&eliminated[0], &eliminated[1]);
    let cross = dot(m0, &u[1]);
    let corner = [[dot(m0, &u[0]), cross], [cross, dot(m1, &u[1])]];
    let kept = KEPT.get(K).copied().unwrap_or(KEPT[2]);
    // A column of P: the kept entries in their three runs around the eliminated rows K
    // and 6 + K (fixed lengths K, 5, 5 - K), and the two eliminated entries.
    let out = p.as_mut_slice();
    let mut write = |col: usize, kept_entries: &[f64], at_d0: f64, at_d1: f64| {
        let (Some(dst), Some(src)) = (out.get_mut(12 * col..12 * col + 12), kept_entries.get(..NT))
        else {
            return;
        };
        let (head, rest) = dst.split_at_mut(K);
        head.copy_from_slice(&src[..K]);
        let (mid, tail) = rest.split_at_mut(6);
        mid[0] = at_d0;
        mid[1..].copy_from_slice(&src[K..K + 5]);
        tail[0] = at_d1;
        tail[1..].copy_from_slice(&src[K + 5..]);
    };
    for (j, col) in sigma.as_slice().chunks_exact(NT).enumerate() {
        write(kept[j], col, u[0][j], u[1][j]);
    }
    write(block::POSITION + K, &u[0], corner[0][0], corner[0][1]);
    write(
        block::LINEAR_VELOCITY + K,
        &u[1],
        corner[1][0],
        corner[1][1],
    );
}

/// [`TangentBasis::rate_rows`] for the eliminated axis `K`, with `m` the eliminated rows of
/// the midpoint basis: `(d lambda) T` once, then each row's geometric part in tangent
/// coordinates minus its direction's entry times it.
fn rate_rows_on<const K: usize>(m: &[[f64; NT]; 2], rates: &TetherRates) -> [[f64; NT]; 5] {
    let axes = KEPT_AXES.get(K).copied().unwrap_or([0, 1]);
    let mut gradient = [0.0; 12];
    for (chunk, g) in gradient.chunks_exact_mut(3).zip(&rates.tension_gradient) {
        chunk.copy_from_slice(g.as_slice());
    }
    let dl = in_tangent::<K>(m, &gradient);
    let [g_p, g_t] = &rates.acc_geometry;
    let [h_p, h_t, h_w] = &rates.alpha_geometry;
    let zero = nalgebra::Matrix3::zeros();
    // Row `i` of the geometric blocks `[b_p, b_theta, 0, b_omega]` in tangent coordinates:
    // their velocity block is zero, so only `dp_K` of the eliminated pair contributes
    // (`a[kept] + a[dp_K] m_0`), and the kept velocity slots 5, 6 hold `a[dp_K] m_0` alone.
    let row = |b_p: &nalgebra::Matrix3<f64>,
               b_theta: &nalgebra::Matrix3<f64>,
               b_omega: &nalgebra::Matrix3<f64>,
               i: usize,
               direction: f64| {
        let mut geometric = [0.0; NT];
        geometric[0] = b_p[(i, axes[0])];
        geometric[1] = b_p[(i, axes[1])];
        for c in 0..3 {
            geometric[2 + c] = b_theta[(i, c)];
            geometric[7 + c] = b_omega[(i, c)];
        }
        let at_p = b_p[(i, K)];
        let mut out = [0.0; NT];
        for (((o, g), m0), d) in out.iter_mut().zip(&geometric).zip(&m[0]).zip(&dl) {
            *o = (g + at_p * m0) - direction * d;
        }
        out
    };
    let (n, y) = (&rates.acc_direction, &rates.alpha_direction);
    [
        row(g_p, g_t, &zero, axes[0], n[axes[0]]),
        row(g_p, g_t, &zero, axes[1], n[axes[1]]),
        row(h_p, h_t, h_w, 0, y[0]),
        row(h_p, h_t, h_w, 1, y[1]),
        row(h_p, h_t, h_w, 2, y[2]),
    ]
}

/// A row `a` of a map on the error coordinates composed with `T` (eliminated axis `K`,
/// `m` the eliminated rows of `T`): `a[kept] + a[dp_K] m_0 + a[dv_K] m_1`.
#[inline(always)]
fn in_tangent<const K: usize>(m: &[[f64; NT]; 2], a: &[f64; 12]) -> [f64; NT] {
    let kept = KEPT.get(K).copied().unwrap_or(KEPT[2]);
    let (at_p, at_v) = (a[K], a[6 + K]);
    let mut out = [0.0; NT];
    for (((o, &c), m0), m1) in out.iter_mut().zip(&kept).zip(&m[0]).zip(&m[1]) {
        *o = a[c] + at_p * m0 + at_v * m1;
    }
    out
}

/// The kept rows of the 12 x 2 matrix `a`, transposed (2 x 10), for the eliminated axis `K`.
fn kept_rows<const K: usize>(a: &[[f64; 2]; 12]) -> [[f64; NT]; 2] {
    let kept = KEPT.get(K).copied().unwrap_or(KEPT[2]);
    let mut out = [[0.0; NT]; 2];
    for (j, &k) in kept.iter().enumerate() {
        out[0][j] = a[k][0];
        out[1][j] = a[k][1];
    }
    out
}

/// [`TangentBasis::gather`] for the eliminated axis `K`.
fn gather_on<const K: usize>(p: &Covariance) -> Tangent {
    let kept = KEPT.get(K).copied().unwrap_or(KEPT[2]);
    Tangent::from_fn(|i, j| p[(kept[i], kept[j])])
}

/// [`TangentBasis::reduce`] for the eliminated axis `K`.
fn reduce_on<const K: usize>(eliminated: &[[f64; NT]; 2], m: &Covariance) -> Tangent {
    let (d0, d1) = (block::POSITION + K, block::LINEAR_VELOCITY + K);
    let kept = KEPT.get(K).copied().unwrap_or(KEPT[2]);
    let slice = m.as_slice();
    let column = |k: usize| slice.get(12 * k..12 * k + 12).unwrap_or(&[]);
    let (c0, c1) = (column(d0), column(d1));
    let mut out = Tangent::zeros();
    for (b, out_col) in out.as_mut_slice().chunks_exact_mut(NT).enumerate() {
        let (m0, m1) = (eliminated[0][b], eliminated[1][b]);
        let mut g = [0.0; 12];
        for (((x, a), u), v) in g.iter_mut().zip(column(kept[b])).zip(c0).zip(c1) {
            *x = a + u * m0 + v * m1;
        }
        for (o, &i) in out_col.iter_mut().zip(&kept) {
            *o = g.get(i).copied().unwrap_or(0.0);
        }
    }
    out
}

/// The step map on the tangent coordinates, `F_r = I + h A_r + (h A_r)^2 / 2`, from the
/// dynamic rows `b` of `A_r` ([`TangentBasis::rate_rows`]) and `W = [omega]x` at the
/// midpoint, by rows and as a matrix.
///
/// In the kept order `(p_a, p_b, theta, v_a, v_b, omega)` the kinematic rows of `A_r` are
/// fixed: `d(dp_a)/dt = dv_a` (the kept position rows of `A T` are the kept velocity rows
/// of `T`, unit rows) and `d(dtheta)/dt = W dtheta + domega`, so
/// `A_r = [[0, 0, 0, I_2, 0], [0, W, 0, 0, I_3], [b]]` and `A_r^2` has the rows `b[0..2]`,
/// `[0, W^2, 0, 0, W] + b[2..5]` and `b A_r` with
/// `(b A_r)[r, c] = sum_l b[r, 5 + l] b[l, c] + [c in theta] (b[r, theta] W)[c]
/// + [c >= 5] b[r, c - 5]`: 5 x 5 x 10 multiply-adds instead of a 12 x 12 product.
fn reduced_step_map(
    b: &[[f64; NT]; 5],
    w: &nalgebra::Matrix3<f64>,
    h: f64,
) -> ([[f64; NT]; NT], Tangent) {
    let h2 = 0.5 * h * h;
    let mut rows = [[0.0; NT]; NT];
    // rows = A_r^2, then F_r = I + h A_r + h2 rows.
    rows[0] = b[0];
    rows[1] = b[1];
    let w2 = w * w;
    for i in 0..3 {
        let row = &mut rows[2 + i];
        *row = b[2 + i];
        for j in 0..3 {
            row[2 + j] += w2[(i, j)];
            row[7 + j] += w[(i, j)];
        }
    }
    for (r, b_row) in b.iter().enumerate() {
        let mut acc = [0.0; NT];
        for (l, b_l) in b.iter().enumerate() {
            let s = b_row[5 + l];
            for (a, x) in acc.iter_mut().zip(b_l) {
                *a += s * x;
            }
        }
        for c in 0..3 {
            acc[2 + c] += b_row[2] * w[(0, c)] + b_row[3] * w[(1, c)] + b_row[4] * w[(2, c)];
        }
        for c in 5..NT {
            acc[c] += b_row[c - 5];
        }
        rows[5 + r] = acc;
    }
    // + h A_r, into the rows of A_r^2 scaled.
    let mut phi = [[0.0; NT]; NT];
    for (p_row, sq) in phi.iter_mut().zip(&rows) {
        for (x, y) in p_row.iter_mut().zip(sq) {
            *x = h2 * y;
        }
    }
    for (r, b_row) in b.iter().enumerate() {
        for (x, y) in phi[5 + r].iter_mut().zip(b_row) {
            *x += h * y;
        }
    }
    phi[0][5] += h;
    phi[1][6] += h;
    for i in 0..3 {
        for j in 0..3 {
            phi[2 + i][2 + j] += h * w[(i, j)];
        }
        phi[2 + i][7 + i] += h;
    }
    for (i, row) in phi.iter_mut().enumerate() {
        row[i] += 1.0;
    }
    (phi, Tangent::from_fn(|i, j| phi[i][j]))
}

/// The white-acceleration process noise `Q(dt)` by its non-zero entries.
#[derive(Debug, Clone, Copy)]
pub(super) struct ProcessNoise {
    /// `Q[a, a]`.
    pub diagonal: [f64; 12],
    /// `Q[a, (a + 6) % 12]`.
    pub coupling: [f64; 12],
}

/// The tether filter's covariance as it carries it: on the tangent coordinates of the
/// constraint at `state` (`P = T Sigma T^T`, [`TangentCovariance::expand`]). After a tether
/// update this is the filter's covariance; the 12 x 12 one is formed when it is read.
///
/// It holds two slots of a basis and a 10 x 10 covariance: the current one, and the one the
/// next update writes its own into (then the roles swap), so that an update neither zeroes
/// a new matrix nor copies its result into the filter, and a failed update leaves the
/// covariance as it was.
#[derive(Debug, Clone, Copy)]
pub(super) struct TangentCovariance {
    /// The state whose tangent space this is.
    state: RigidBodyState,
    /// `slots[current]` holds the basis at `state` and the covariance; the other is
    /// scratch space.
    slots: [TangentSlot; 2],
    current: usize,
}

/// A tangent basis and a covariance on it.
#[derive(Debug, Clone, Copy)]
pub(super) struct TangentSlot {
    basis: TangentBasis,
    sigma: Tangent,
}

impl TangentCovariance {
    /// The tangent covariance of `est` (on the constraint), gathered from its 12 x 12
    /// covariance; `None` when no basis can be formed.
    fn gather(dynamics: &Dynamics, est: &Estimate) -> Option<Self> {
        let c = dynamics.constraint_jacobian(&est.state)?;
        let basis = TangentBasis::new(&c, TangentBasis::axis_of(&c))?;
        let slot = TangentSlot {
            basis,
            sigma: basis.gather(&est.covariance),
        };
        Some(Self {
            state: est.state,
            slots: [slot; 2],
            current: 0,
        })
    }

    /// The current slot.
    fn slot(&self) -> &TangentSlot {
        self.slots.get(self.current).unwrap_or(&self.slots[0])
    }

    /// The current slot (read) and the scratch slot (written), apart.
    fn split(&mut self) -> (&TangentSlot, &mut TangentSlot) {
        let [a, b] = &mut self.slots;
        match self.current {
            0 => (a, b),
            _ => (b, a),
        }
    }

    /// Makes the scratch slot the current one, at `state`.
    fn commit(&mut self, state: RigidBodyState) {
        self.state = state;
        self.current = 1 - self.current.min(1);
    }

    /// `P = T Sigma T^T`.
    pub(super) fn expand(&self) -> Covariance {
        let slot = self.slot();
        let mut p = Covariance::zeros();
        slot.basis.expand_into(&slot.sigma, &mut p);
        p
    }
}

/// What a tether step reads of the filter (borrowed apart from its estimate, which the
/// update changes in place).
pub(super) struct TetherStep<'a> {
    /// The model.
    pub dynamics: &'a Dynamics,
    /// The filter settings.
    pub settings: &'a EkfSettings,
}

impl TetherStep<'_> {
    /// The process noise over `dt` (the entries of [`Ekf::add_process_noise`]).
    fn process_noise(&self, dt: f64) -> ProcessNoise {
        let qa = self.settings.linear_acceleration_noise.powi(2);
        let qw = self.settings.angular_acceleration_noise.powi(2);
        let (d1, d2, d3) = (dt, dt * dt / 2.0, dt * dt * dt / 3.0);
        // Coordinates 0..3 position, 3..6 attitude, 6..9 velocity, 9..12 angular velocity.
        let q = |a: usize| if a % 6 < 3 { qa } else { qw };
        ProcessNoise {
            diagonal: std::array::from_fn(|a| q(a) * if a < 6 { d3 } else { d1 }),
            coupling: std::array::from_fn(|a| q(a) * d2),
        }
    }

    /// The prediction on the tangent space from `est`'s time and state, with the basis and
    /// tangent covariance `start` there: the state at `t`, with the basis there and the
    /// covariance of its tangent coordinates written into `out` (an out-parameter: the
    /// matrices are not moved through return values). `None` without a tether or when
    /// a basis cannot be formed.
    fn predict(
        &self,
        est: &Estimate,
        start: &TangentSlot,
        t: f64,
        out: &mut TangentSlot,
    ) -> Option<RigidBodyState> {
        let TangentSlot { basis: next, sigma } = out;
        let TangentSlot {
            basis,
            sigma: start,
        } = start;
        let Environment::Tether(tether) = self.dynamics.environment() else {
            return None;
        };
        let dt = t - est.t;
        let (n, h) = self.dynamics.steps(dt);
        let (state, c_next, f_rows, flow) = if n == 1 && h <= SHORT_STEP {
            // One step: the reduced rate matrix at the midpoint, F_r = exp(h A_r) to
            // second order on the tangent coordinates.
            let raw = self.dynamics.rk4(&est.state, h);
            let (state, c_next) = self.dynamics.project_with_constraint(&raw)?;
            next.set(&c_next, basis.axis())?;
            let mid = midpoint(&est.state, &raw);
            let rates = self.dynamics.tether_rates_on(tether, &mid);
            let rows = basis.rate_rows(next, &rates);
            let (f_rows, flow) = reduced_step_map(&rows, &mid.angular_velocity.cross_matrix(), h);
            (state, c_next, f_rows, flow)
        } else {
            let (state, f) = self.dynamics.flow_with_jacobian(&est.state, dt);
            let c_next = self.dynamics.constraint_jacobian(&state)?;
            next.set(&c_next, basis.axis())?;
            let flow = basis.reduce(&f);
            let f_rows = std::array::from_fn(|i| std::array::from_fn(|j| flow[(i, j)]));
            (state, c_next, f_rows, flow)
        };
        // The lower triangle; the noise below completes and mirrors it.
        congruence_lower_into(&f_rows, &flow, start, sigma);
        next.add_conditioned_noise(sigma, &self.process_noise(dt), &c_next)?;
        Some(state)
    }

    /// The tether's propagation on the tangent space (see the module documentation);
    /// `None` without a tether or when a basis cannot be formed (then the caller
    /// propagates the full covariance).
    pub(super) fn propagate(
        &self,
        est: &Estimate,
        cached: Option<&TangentCovariance>,
        t: f64,
    ) -> Option<Estimate> {
        let gathered;
        let start = match cached {
            Some(cached) if cached.state == est.state => cached,
            _ => {
                gathered = TangentCovariance::gather(self.dynamics, est)?;
                &gathered
            }
        };
        let mut slot = *start.slot();
        let state = self.predict(est, start.slot(), t, &mut slot)?;
        let mut out = Estimate {
            t,
            state,
            covariance: Covariance::zeros(),
        };
        slot.basis.expand_into(&slot.sigma, &mut out.covariance);
        Some(out)
    }

    /// One tether update of `est` in place: prediction to the pose's time, gated pose
    /// update on the tangent space, projection of the state (the covariance expressed on
    /// the tangent space there). Returns whether the pose was fused (otherwise `est` is the
    /// prediction) and its squared Mahalanobis distance. The new covariance is written
    /// into `cache` only (as the tangent covariance at the new state, `est.covariance` is
    /// not touched: the filter forms `T Sigma T^T` when it is read); `cache` is also the
    /// start's tangent covariance when it lies at `est.state`.
    ///
    /// # Errors
    /// [`EstimationError::NumericalFailure`] when no basis can be formed (a non-finite
    /// state) or the innovation covariance is not positive definite; `est` and `cache`
    /// are then unchanged.
    pub(super) fn update(
        &self,
        est: &mut Estimate,
        cache: &mut Option<TangentCovariance>,
        pose: &ValidPose,
    ) -> Result<(bool, f64)> {
        match cache {
            Some(cached) if cached.state == est.state => self.update_in_place(est, cached, pose),
            _ => {
                let mut fresh = TangentCovariance::gather(self.dynamics, est)
                    .ok_or_else(|| failure("tether tangent space"))?;
                let outcome = self.update_in_place(est, &mut fresh, pose)?;
                *cache = Some(fresh);
                Ok(outcome)
            }
        }
    }

    /// [`TetherStep::update`] from the tangent covariance `tc` at `est.state`: the new
    /// covariance is written into `tc`'s scratch buffer, which becomes the covariance when
    /// the update succeeds (`tc` is unchanged otherwise).
    fn update_in_place(
        &self,
        est: &mut Estimate,
        tc: &mut TangentCovariance,
        pose: &ValidPose,
    ) -> Result<(bool, f64)> {
        let (start, slot) = tc.split();
        let predicted = self
            .predict(est, start, pose.t, slot)
            .ok_or_else(|| failure("tether tangent space"))?;
        let (r, variances) = pose_residual(self.settings, &predicted, pose);
        let (accepted, d2, delta) = slot
            .basis
            .pose_update(
                &mut slot.sigma,
                &r,
                &variances,
                self.settings.gate_threshold,
            )
            .ok_or_else(|| failure("innovation variance"))?;
        if !accepted {
            est.t = pose.t;
            est.state = predicted;
            tc.commit(predicted);
            return Ok((false, d2));
        }
        let corrected = predicted.retract(&slot.basis.tangent(&delta));
        // The basis at the projected state, in place of the predicted one (no longer
        // needed); the slot only becomes the covariance on success.
        let axis = slot.basis.axis();
        // (The pair by reference: moving the constraint Jacobian out would copy it.)
        let projected = self.dynamics.project_with_constraint(&corrected);
        let state = match &projected {
            Some(pair) => slot.basis.set(&pair.1, axis).map(|()| pair.0),
            None => None,
        }
        .ok_or_else(|| failure("tether tangent space"))?;
        if !state.is_finite() {
            return Err(failure("state update"));
        }
        est.t = pose.t;
        est.state = state;
        tc.commit(state);
        Ok((true, d2))
    }
}

/// A numerical failure of the tether step `step`.
fn failure(step: &str) -> EstimationError {
    EstimationError::NumericalFailure {
        step: step.to_owned(),
    }
}

/// [`TangentBasis::pose_update`]'s arguments, as a [`Kernel`].
struct PoseUpdate<'a> {
    basis: &'a TangentBasis,
    sigma: &'a mut Tangent,
    r: &'a [f64; 6],
    variances: &'a [f64; 6],
    gate: f64,
}

impl Kernel for PoseUpdate<'_> {
    type Output = Option<(bool, f64, [f64; NT])>;

    #[inline(always)]
    fn run<const FUSED: bool>(self) -> Self::Output {
        self.basis
            .pose_update_with::<FUSED>(self.sigma, self.r, self.variances, self.gate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_spans_the_null_space_of_the_constraint() {
        let c = ConstraintJacobian::from_fn(|i, j| {
            ((i * 7 + j * 3) % 5) as f64 * 0.1 - 0.2
                + if j == 2 { 0.9 } else { 0.0 }
                + if i == 1 && j == 8 { 0.9 } else { 0.0 }
        });
        let axis = TangentBasis::axis_of(&c);
        assert_eq!(axis, 2);
        let Some(basis) = TangentBasis::new(&c, axis) else {
            panic!("no basis");
        };
        for k in 0..NT {
            let mut delta = [0.0; NT];
            delta[k] = 1.0;
            let dx = basis.tangent(&delta);
            assert!((c * dx).norm() < 1e-14, "column {k}");
        }
        // T Sigma T^T read back on the kept block is Sigma; it lies in the null space.
        let a = Tangent::from_fn(|i, j| ((i * 5 + j * 11) % 7) as f64 - 3.0);
        let sigma = a * a.transpose();
        let p = basis.expand(&sigma);
        assert_eq!(p, p.transpose());
        assert!((basis.gather(&p) - sigma).abs().max() < 1e-15);
        assert!((c * p).abs().max() < 1e-12 * p.abs().max());
        // Singular eliminated block: no basis.
        let mut bad = c;
        for j in [axis, 6 + axis] {
            bad[(0, j)] = 0.0;
            bad[(1, j)] = 0.0;
        }
        assert!(TangentBasis::new(&bad, axis).is_none());
        // The conditioned process noise equals the dense formula on the kept block.
        let q = ProcessNoise {
            diagonal: std::array::from_fn(|a| 1e-3 * (1.0 + a as f64)),
            coupling: std::array::from_fn(|a| 2e-4 * (1.0 + (a % 6) as f64)),
        };
        let q_full = Covariance::from_fn(|i, j| match (i == j, (i + 6) % 12 == j) {
            (true, _) => q.diagonal[i],
            (_, true) => q.coupling[i],
            _ => 0.0,
        });
        let g = c * q_full * c.transpose();
        let dense = q_full
            - q_full * c.transpose() * g.try_inverse().unwrap_or_else(SMatrix::zeros) * c * q_full;
        let mut got = Tangent::zeros();
        let Some(()) = basis.add_conditioned_noise(&mut got, &q, &c) else {
            panic!("C Q C^T singular");
        };
        assert!((got - basis.gather(&dense)).abs().max() < 1e-15);
        assert_eq!(got, got.transpose());
    }

    /// The sequential scalar pose update equals the joint Kalman update with `H_r = H T`
    /// (distance, correction, covariance), for each eliminated axis; a gated pose leaves
    /// `sigma` unchanged.
    #[test]
    fn sequential_pose_update_equals_the_joint_update() {
        let a = Tangent::from_fn(|i, j| ((i * 5 + j * 11) % 7) as f64 * 0.1 - 0.3);
        let sigma = a * a.transpose() * 1e-4 + Tangent::identity() * 1e-6;
        let r = [1e-3, -2e-3, 5e-4, 3e-3, -1e-3, 2e-3];
        let variances = [1e-6, 1e-6, 1e-6, 7.6e-5, 7.6e-5, 7.6e-5];
        for axis in 0..3 {
            let c = ConstraintJacobian::from_fn(|i, j| {
                ((i * 7 + j * 3) % 5) as f64 * 0.1 - 0.2
                    + if j == axis || (i == 1 && j == 6 + axis) {
                        0.9
                    } else {
                        0.0
                    }
            });
            let Some(basis) = TangentBasis::new(&c, axis) else {
                panic!("no basis");
            };
            // H_r: the position and attitude rows of T.
            let mut h = SMatrix::<f64, 6, NT>::zeros();
            for k in 0..NT {
                let mut delta = [0.0; NT];
                delta[k] = 1.0;
                let dx = basis.tangent(&delta);
                for m in 0..6 {
                    h[(m, k)] = dx[m];
                }
            }
            let rm = SMatrix::<f64, 6, 6>::from_diagonal(&nalgebra::SVector::from(variances));
            let s_inv = (h * sigma * h.transpose() + rm)
                .try_inverse()
                .unwrap_or_else(SMatrix::zeros);
            let gain = sigma * h.transpose() * s_inv;
            let rv = nalgebra::SVector::<f64, 6>::from(r);
            let d2 = (rv.transpose() * s_inv * rv)[(0, 0)];
            let expected = sigma - gain * h * sigma;
            let mut got = sigma;
            let Some((accepted, got_d2, delta)) = basis.pose_update(&mut got, &r, &variances, 1e9)
            else {
                panic!("update failed");
            };
            assert!(accepted);
            assert!((got_d2 - d2).abs() < 1e-9 * d2, "{got_d2} vs {d2}");
            let dx = gain * rv;
            for k in 0..NT {
                assert!((delta[k] - dx[k]).abs() < 1e-9 * dx.abs().max());
            }
            assert!((got - expected).abs().max() < 1e-9 * sigma.abs().max());
            assert_eq!(got, got.transpose());
            // The portable instance, called directly, agrees with the dispatched one (fused
            // on CPUs with AVX2 + FMA) to round-off.
            let mut portable = sigma;
            let Some((_, portable_d2, portable_delta)) =
                basis.pose_update_with::<false>(&mut portable, &r, &variances, 1e9)
            else {
                panic!("portable update failed");
            };
            assert!((portable_d2 - got_d2).abs() <= 1e-12 * d2);
            for k in 0..NT {
                assert!((portable_delta[k] - delta[k]).abs() <= 1e-12 * dx.abs().max());
            }
            assert!((portable - got).abs().max() <= 1e-12 * sigma.abs().max());
            assert_eq!(portable, portable.transpose());
            let mut gated = sigma;
            let Some((accepted, _, _)) = basis.pose_update(&mut gated, &r, &variances, 0.5 * d2)
            else {
                panic!("update failed");
            };
            assert!(!accepted);
            assert_eq!(gated, sigma);
            // A non-positive innovation variance in the last scalar update (after five
            // applied ones): no update, `sigma` restored exactly.
            let mut bad = variances;
            bad[5] = -1.0;
            let mut failed = sigma;
            assert!(basis.pose_update(&mut failed, &r, &bad, 1e9).is_none());
            assert_eq!(failed, sigma);
        }
    }

    /// The reduced step map `I + h A_r + (h A_r)^2 / 2` equals central differences of one
    /// 4 ms step (RK4 and the projection) in tangent coordinates, and the previous
    /// formulation (`S J_p Phi T`, the 12 x 12 second-order step Jacobian times the
    /// projection's), both to their truncation error, over a swing with an off-centre
    /// attachment and spin.
    #[test]
    fn reduced_step_map_equals_central_differences_of_the_step() {
        use crate::body::BodyModel;
        use crate::environment::Tether;
        use nalgebra::{UnitQuaternion, Vector3};
        let tether = Tether::new(
            Vector3::new(0.0, 0.0, 4.2),
            3.0,
            Vector3::new(0.08, -0.05, 0.21),
        );
        let h = 0.004;
        let Ok(d) = Dynamics::new(&BodyModel::default(), &Environment::Tether(tether), h) else {
            panic!("invalid model");
        };
        let orientation = UnitQuaternion::from_euler_angles(0.3, -0.25, 0.8);
        let start = d.project(&RigidBodyState {
            position: tether.anchor + Vector3::new(0.2, -0.5, -1.0).normalize() * 3.0
                - orientation * tether.attachment,
            orientation,
            linear_velocity: Vector3::new(0.3, 1.5, -0.4),
            angular_velocity: Vector3::new(0.4, -0.3, 2.2),
        });
        let raw = d.rk4(&start, h);
        let end = d.project(&raw);
        let mid = midpoint(&start, &raw);
        let (Some(c), Some(c_end), Some(rates)) = (
            d.constraint_jacobian(&start),
            d.constraint_jacobian(&end),
            d.tether_rates_at(&mid),
        ) else {
            panic!("no constraint");
        };
        let (Some(basis), Some(next)) = (
            TangentBasis::new(&c, TangentBasis::axis_of(&c)),
            TangentBasis::new(&c_end, TangentBasis::axis_of(&c)),
        ) else {
            panic!("no basis");
        };
        let (rows, got) = reduced_step_map(
            &basis.rate_rows(&next, &rates),
            &mid.angular_velocity.cross_matrix(),
            h,
        );
        assert_eq!(Tangent::from_fn(|i, j| rows[i][j]), got);
        let eps = 1e-6;
        let kept_error = |delta: &[f64; NT]| -> [f64; NT] {
            let x = d.project(&d.rk4(&start.retract(&basis.tangent(delta)), h));
            let dx = x.difference(&end);
            basis.kept().map(|i| dx[i])
        };
        let mut numeric = Tangent::zeros();
        for j in 0..NT {
            let (mut plus, mut minus) = ([0.0; NT], [0.0; NT]);
            plus[j] = eps;
            minus[j] = -eps;
            let (a, b) = (kept_error(&plus), kept_error(&minus));
            for i in 0..NT {
                numeric[(i, j)] = (a[i] - b[i]) / (2.0 * eps);
            }
        }
        let scale = numeric.abs().max();
        let err = (got - numeric).abs().max();
        let (raw_12, phi) = d.smooth_step_with_jacobian(&start, h);
        let previous = basis.reduce(&(d.projection_jacobian(&raw_12) * phi));
        let previous_err = (previous - numeric).abs().max();
        let gap = (got - previous).abs().max();
        // Measured: 4.1e-6 (the previous formulation 4.0e-6, in the same entry: the
        // second-order truncation), the two 1.9e-7 apart.
        assert!(err < 1e-5 * scale, "against central differences: {err:e}");
        assert!(err < 1.1 * previous_err, "{err:e} vs {previous_err:e}");
        assert!(gap < 1e-6 * scale, "against S J_p Phi T: {gap:e}");
        // Not the identity: the step moves the tangent coordinates.
        assert!((got - Tangent::identity()).abs().max() > 1e-3);
    }
}
