//! Random sparse symmetric matrices and dense references for the tests.

use super::{Inertia, SymmetricPattern};

/// A small deterministic generator (SplitMix64), so that the unit tests need
/// no extra dependency.
pub(crate) struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[-1, 1)`.
    pub fn signed(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64) < p
    }
}

/// A random KKT matrix `[H Aᵀ; A 0]` with `n` variables (`linear` of them
/// with a zero Hessian row) and `m` constraints, each constraint touching
/// its own variable (so `A` has full row rank) and a few random others.
pub(crate) fn random_kkt(
    rng: &mut Rng,
    n: usize,
    m: usize,
    linear: usize,
) -> (SymmetricPattern, Vec<f64>) {
    let dim = n + m;
    let mut p = SymmetricPattern {
        dim,
        rows: (0..dim).collect(),
        cols: (0..dim).collect(),
    };
    let mut values: Vec<f64> = (0..dim)
        .map(|i| {
            if i < n && i >= linear {
                1.0 + 2.0 * rng.signed()
            } else {
                0.0
            }
        })
        .collect();
    for i in linear..n {
        for j in linear..i {
            if rng.chance(0.15) {
                p.rows.push(i);
                p.cols.push(j);
                values.push(rng.signed());
            }
        }
    }
    for r in 0..m {
        let own = r % n;
        for j in 0..n {
            if j == own || rng.chance(0.1) {
                p.rows.push(n + r);
                p.cols.push(j);
                values.push(if j == own {
                    1.0 + rng.signed().abs()
                } else {
                    rng.signed()
                });
            }
        }
    }
    (p, values)
}

/// A random sparse symmetric matrix with random-sign diagonal (some zero).
pub(crate) fn random_symmetric(
    rng: &mut Rng,
    dim: usize,
    density: f64,
) -> (SymmetricPattern, Vec<f64>) {
    let mut p = SymmetricPattern {
        dim,
        rows: (0..dim).collect(),
        cols: (0..dim).collect(),
    };
    let mut values: Vec<f64> = (0..dim)
        .map(|_| {
            if rng.chance(0.2) {
                0.0
            } else {
                3.0 * rng.signed()
            }
        })
        .collect();
    for i in 0..dim {
        for j in 0..i {
            if rng.chance(density) {
                p.rows.push(i);
                p.cols.push(j);
                values.push(rng.signed());
            }
        }
    }
    (p, values)
}

/// The dense symmetric matrix.
pub(crate) fn dense(pattern: &SymmetricPattern, values: &[f64]) -> faer::Mat<f64> {
    let n = pattern.dim;
    let mut a = faer::Mat::<f64>::zeros(n, n);
    for ((&r, &c), &v) in pattern.rows.iter().zip(&pattern.cols).zip(values) {
        a[(r, c)] += v;
        if r != c {
            a[(c, r)] += v;
        }
    }
    a
}

/// Inertia from the dense eigenvalues, and the smallest `|λ|` relative to
/// the largest.
pub(crate) fn dense_inertia(pattern: &SymmetricPattern, values: &[f64]) -> (Inertia, f64) {
    let a = dense(pattern, values);
    let eig = a
        .as_ref()
        .self_adjoint_eigenvalues(faer::Side::Lower)
        .unwrap_or_default();
    let big = eig.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let small = eig.iter().fold(f64::INFINITY, |m, v| m.min(v.abs()));
    let inertia = Inertia {
        positive: eig.iter().filter(|&&v| v > 0.0).count(),
        negative: eig.iter().filter(|&&v| v < 0.0).count(),
        zero: 0,
    };
    (inertia, small / big.max(f64::MIN_POSITIVE))
}

/// `‖K x − b‖∞ / (‖K‖∞ ‖x‖∞ + ‖b‖∞)`.
pub(crate) fn relative_residual(
    pattern: &SymmetricPattern,
    values: &[f64],
    x: &[f64],
    b: &[f64],
) -> f64 {
    let mut kx = vec![0.0; pattern.dim];
    pattern.symmetric_matvec(values, x, &mut kx);
    let norm_inf = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let a = dense(pattern, values);
    let k_norm = (0..pattern.dim)
        .map(|i| (0..pattern.dim).map(|j| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0f64, f64::max);
    let r: Vec<f64> = kx.iter().zip(b).map(|(p, q)| p - q).collect();
    norm_inf(&r) / (k_norm * norm_inf(x) + norm_inf(b))
}
