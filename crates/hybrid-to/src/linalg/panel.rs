//! Dense Bunch–Kaufman factorisation of one supernode's panel.
//!
//! The panel is `nrows × w`, column-major: rows `0..w` are the supernode's
//! diagonal block (symmetric), rows `w..` the block below it. Pivots are
//! chosen inside the diagonal block (intranode pivoting) with the
//! Bunch–Kaufman rule, so that a zero diagonal paired with its constraint
//! in the same block is taken as a stable 2×2 pivot.

/// Bunch–Kaufman's `α = (1 + √17) / 8`, which bounds the element growth.
const ALPHA: f64 = 0.640_388_203_202_208;

/// Kind of pivot at a position of the elimination order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum Pivot {
    /// A 1×1 pivot.
    #[default]
    Single,
    /// The first row of a 2×2 pivot (the next position is its second).
    PairFirst,
    /// The second row of a 2×2 pivot.
    PairSecond,
}

/// Per-panel outputs, all indexed by the post-pivot local position.
pub(crate) struct PanelOut<'a> {
    /// Pre-pivot local index of each post-pivot position.
    pub local_perm: &'a mut [usize],
    /// Kind of each pivot.
    pub pivots: &'a mut [Pivot],
    /// `D⁻¹` diagonal (1×1: `1/d`; 2×2: the two diagonal entries of the
    /// inverse block).
    pub d_inv_diag: &'a mut [f64],
    /// `D⁻¹` off-diagonal of a 2×2 block, stored at its first position.
    pub d_inv_off: &'a mut [f64],
    /// `L₂₁ D` of the rows below the block (`(nrows − w) × w`, column-major).
    pub ld: &'a mut [f64],
}

/// Counts of pivots by sign, or where the factorisation stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PanelResult {
    /// All pivots non-zero: numbers of positive and negative eigenvalues.
    Done {
        /// Positive pivots.
        positive: usize,
        /// Negative pivots.
        negative: usize,
    },
    /// A zero pivot at this pre-pivot local index; counts before it.
    Zero {
        /// Pre-pivot local index of the zero pivot.
        local: usize,
        /// True when the block offered no partner (no non-zero coupling
        /// of the pivot to the rest of the block).
        isolated: bool,
        /// Positive pivots before it.
        positive: usize,
        /// Negative pivots before it.
        negative: usize,
    },
}

/// Swaps positions `a < b` of the diagonal block (rows and columns) in
/// lower-triangular storage; the rows below the block swap columns.
fn swap(p: &mut [f64], nrows: usize, a: usize, b: usize) {
    if a == b {
        return;
    }
    for j in 0..a {
        p.swap(a + j * nrows, b + j * nrows);
    }
    p.swap(a + a * nrows, b + b * nrows);
    for i in a + 1..b {
        p.swap(i + a * nrows, b + i * nrows);
    }
    for i in b + 1..nrows {
        p.swap(i + a * nrows, i + b * nrows);
    }
}

/// Factorises the panel in place: afterwards column `k` below the pivot
/// holds `L` (unit diagonal implied, and for a 2×2 pivot the entry under
/// its first column holds the block's off-diagonal, not `L`).
/// `zero_threshold[i]` is the zero-pivot threshold of pre-pivot local index
/// `i`.
pub(crate) fn factor_panel(
    p: &mut [f64],
    nrows: usize,
    w: usize,
    zero_threshold: &[f64],
    out: PanelOut<'_>,
) -> PanelResult {
    let off = nrows - w;
    if w == 1 {
        return factor_single(p, zero_threshold[0], out);
    }
    // Only the lower triangle of the diagonal block is read or written.
    for (i, lp) in out.local_perm.iter_mut().enumerate() {
        *lp = i;
    }
    let (mut positive, mut negative) = (0, 0);
    let mut k = 0;
    while k < w {
        let akk = p[k + k * nrows].abs();
        let (mut lambda, mut r) = (0.0f64, k);
        for i in k + 1..w {
            let v = p[i + k * nrows].abs();
            if v > lambda {
                lambda = v;
                r = i;
            }
        }
        let threshold = zero_threshold[out.local_perm[k]];
        if akk.max(lambda) <= threshold || akk.max(lambda) == 0.0 {
            return PanelResult::Zero {
                local: out.local_perm[k],
                isolated: lambda == 0.0,
                positive,
                negative,
            };
        }
        let two_by_two = if akk >= ALPHA * lambda {
            false
        } else {
            let mut sigma = 0.0f64;
            for j in k..r {
                sigma = sigma.max(p[r + j * nrows].abs());
            }
            for i in r + 1..w {
                sigma = sigma.max(p[i + r * nrows].abs());
            }
            if akk * sigma >= ALPHA * lambda * lambda {
                false
            } else if p[r + r * nrows].abs() >= ALPHA * sigma {
                swap(p, nrows, k, r);
                out.local_perm.swap(k, r);
                false
            } else {
                swap(p, nrows, k + 1, r);
                out.local_perm.swap(k + 1, r);
                true
            }
        };
        if two_by_two {
            let a = p[k + k * nrows];
            let b = p[k + 1 + k * nrows];
            let c = p[k + 1 + (k + 1) * nrows];
            let det = a * c - b * b;
            let (ia, ib, ic) = (c / det, -b / det, a / det);
            if det < 0.0 {
                positive += 1;
                negative += 1;
            } else if a > 0.0 {
                positive += 2;
            } else {
                negative += 2;
            }
            out.pivots[k] = Pivot::PairFirst;
            out.pivots[k + 1] = Pivot::PairSecond;
            out.d_inv_diag[k] = ia;
            out.d_inv_off[k] = ib;
            out.d_inv_diag[k + 1] = ic;
            out.d_inv_off[k + 1] = 0.0;
            for j in k + 2..w {
                let (pj, qj) = (p[j + k * nrows], p[j + (k + 1) * nrows]);
                let (m0, m1) = (ia * pj + ib * qj, ib * pj + ic * qj);
                let (ck, rest) = p.split_at_mut(j * nrows);
                let (col_k, col_k1) = ck[k * nrows..].split_at(nrows);
                let col_j = &mut rest[..nrows];
                for i in j..nrows {
                    col_j[i] -= col_k[i] * m0 + col_k1[i] * m1;
                }
            }
            for i in w..nrows {
                out.ld[(i - w) + k * off] = p[i + k * nrows];
                out.ld[(i - w) + (k + 1) * off] = p[i + (k + 1) * nrows];
            }
            for i in k + 2..nrows {
                let (pi, qi) = (p[i + k * nrows], p[i + (k + 1) * nrows]);
                p[i + k * nrows] = ia * pi + ib * qi;
                p[i + (k + 1) * nrows] = ib * pi + ic * qi;
            }
            k += 2;
        } else {
            let d = p[k + k * nrows];
            let inv = 1.0 / d;
            if d > 0.0 {
                positive += 1;
            } else {
                negative += 1;
            }
            out.pivots[k] = Pivot::Single;
            out.d_inv_diag[k] = inv;
            out.d_inv_off[k] = 0.0;
            for j in k + 1..w {
                let m = p[j + k * nrows] * inv;
                let (ck, rest) = p.split_at_mut(j * nrows);
                let col_k = &ck[k * nrows..k * nrows + nrows];
                let col_j = &mut rest[..nrows];
                for i in j..nrows {
                    col_j[i] -= col_k[i] * m;
                }
            }
            for i in w..nrows {
                out.ld[(i - w) + k * off] = p[i + k * nrows];
            }
            for i in k + 1..nrows {
                p[i + k * nrows] *= inv;
            }
            k += 1;
        }
    }
    PanelResult::Done { positive, negative }
}

/// [`factor_panel`] for a one-column panel.
fn factor_single(p: &mut [f64], zero_threshold: f64, out: PanelOut<'_>) -> PanelResult {
    out.local_perm[0] = 0;
    out.pivots[0] = Pivot::Single;
    out.d_inv_off[0] = 0.0;
    let d = p[0];
    if d.abs() <= zero_threshold || d == 0.0 {
        return PanelResult::Zero {
            local: 0,
            isolated: true,
            positive: 0,
            negative: 0,
        };
    }
    let inv = 1.0 / d;
    out.d_inv_diag[0] = inv;
    out.ld.copy_from_slice(&p[1..]);
    p[1..].iter_mut().for_each(|v| *v *= inv);
    if d > 0.0 {
        PanelResult::Done {
            positive: 1,
            negative: 0,
        }
    } else {
        PanelResult::Done {
            positive: 0,
            negative: 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_diagonal_block_takes_a_two_by_two_pivot() {
        // [0 1; 1 0] over a row [2 3] below.
        let mut p = vec![0.0, 1.0, 2.0, 0.0, 0.0, 3.0];
        let (mut lp, mut pv) = (vec![0; 2], vec![Pivot::Single; 2]);
        let (mut dd, mut doff, mut ld) = (vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
        let out = PanelOut {
            local_perm: &mut lp,
            pivots: &mut pv,
            d_inv_diag: &mut dd,
            d_inv_off: &mut doff,
            ld: &mut ld,
        };
        let result = factor_panel(&mut p, 3, 2, &[1e-13; 2], out);
        assert_eq!(
            result,
            PanelResult::Done {
                positive: 1,
                negative: 1
            }
        );
        assert_eq!(pv, vec![Pivot::PairFirst, Pivot::PairSecond]);
        // L21 = [2 3] D⁻¹ with D⁻¹ = [0 1; 1 0]: [3 2].
        assert!((p[2] - 3.0).abs() < 1e-15 && (p[5] - 2.0).abs() < 1e-15);
        assert_eq!(ld, vec![2.0, 3.0]);
    }
}
