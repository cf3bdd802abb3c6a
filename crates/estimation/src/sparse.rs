//! Products of 12 x 12 error-state matrices by 3 x 3 blocks, skipping zero blocks.
//!
//! The flow Jacobians are block-sparse (free flight: no coupling between `(p, v)` and
//! `(theta, omega)`; the tether's position and attitude rows have two blocks each), so
//! skipping the zero 3 x 3 blocks of one factor cuts the covariance propagation's cost
//! severalfold. Results equal the dense products (a skipped term is an exact `0 * x`; only a
//! non-finite `x` would differ, and the filter rejects non-finite states).

use nalgebra::Matrix3;

use crate::state::Covariance;

/// Bit `4 i + k` set when the 3 x 3 block `(i, k)` of `a` has a non-zero entry.
pub(crate) fn block_mask(a: &Covariance) -> u16 {
    let mut mask = 0;
    for i in 0..4 {
        for k in 0..4 {
            if a.fixed_view::<3, 3>(3 * i, 3 * k).iter().any(|x| *x != 0.0) {
                mask |= 1 << (4 * i + k);
            }
        }
    }
    mask
}

fn block(a: &Covariance, i: usize, k: usize) -> Matrix3<f64> {
    a.fixed_view::<3, 3>(3 * i, 3 * k).into_owned()
}

fn has_block(mask: u16, i: usize, k: usize) -> bool {
    mask & (1 << (4 * i + k)) != 0
}

/// `a * b` where `mask` is (a superset of) [`block_mask`]`(a)`.
pub(crate) fn mul_masked(a: &Covariance, mask: u16, b: &Covariance) -> Covariance {
    let mut out = Covariance::zeros();
    for i in 0..4 {
        for k in 0..4 {
            if has_block(mask, i, k) {
                let mut dst = out.fixed_rows_mut::<3>(3 * i);
                dst += block(a, i, k) * b.fixed_rows::<3>(3 * k);
            }
        }
    }
    out
}

/// `f p f^T` for symmetric `p`, skipping the zero blocks of `f`; exactly symmetric.
pub(crate) fn congruence(f: &Covariance, p: &Covariance) -> Covariance {
    let mask = block_mask(f);
    let g = mul_masked(f, mask, p);
    let mut out = Covariance::zeros();
    for i in 0..4 {
        for j in 0..=i {
            let mut acc = Matrix3::zeros();
            for k in 0..4 {
                if has_block(mask, j, k) {
                    acc += block(&g, i, k) * block(f, j, k).transpose();
                }
            }
            if i == j {
                acc = (acc + acc.transpose()) * 0.5;
            }
            out.fixed_view_mut::<3, 3>(3 * i, 3 * j).copy_from(&acc);
            if i != j {
                out.fixed_view_mut::<3, 3>(3 * j, 3 * i)
                    .copy_from(&acc.transpose());
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_products_equal_dense_ones() {
        let a = Covariance::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let mut b = Covariance::from_fn(|i, j| (i as f64 - j as f64) * 0.1);
        b.fixed_view_mut::<3, 3>(3, 6).fill(0.0);
        b.fixed_view_mut::<3, 3>(9, 0).fill(0.0);
        assert_eq!(block_mask(&b).count_ones(), 14);
        let p = a * a.transpose();
        assert!((mul_masked(&b, block_mask(&b), &a) - b * a).abs().max() < 1e-12);
        let c = congruence(&b, &p);
        assert!((c - b * p * b.transpose()).abs().max() < 1e-10);
        assert_eq!(c, c.transpose());
    }
}
