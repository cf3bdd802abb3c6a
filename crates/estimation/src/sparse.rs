//! Products of square error-state matrices (12 x 12, or 6 x 6 on a decoupled half) that skip
//! the zero entries of one factor.
//!
//! The flow Jacobians are often sparse (free flight: no coupling between `(p, v)` and
//! `(theta, omega)`, identity and `h I` blocks, 45 of 144 entries non-zero), while the
//! covariance is dense; the tether's Jacobian is dense and takes the dense kernel.
//! Every kernel here is a sum of column updates `acc += a[:, k] * s` (12 contiguous entries
//! of the column-major storage, which the compiler vectorises) over the non-zero scalars `s`
//! of the sparse factor, listed once per call without branches ([`Pattern`]), so the cost
//! is `12 nnz` multiply-adds. Results equal the dense products up to the order of
//! summation (a skipped term is an exact `0 * x`; only a non-finite `x` would differ, and
//! the filter rejects non-finite states).

use nalgebra::SMatrix;

/// A square `N x N` matrix.
pub(crate) type Square<const N: usize> = SMatrix<f64, N, N>;

/// Positions of the non-zero entries of each row (or column) of an `N x N` matrix.
pub(crate) struct Pattern<const N: usize> {
    len: [usize; N],
    index: [[usize; N]; N],
}

impl<const N: usize> Pattern<N> {
    /// Non-zero columns of each row of `a`.
    pub(crate) fn rows(a: &Square<N>) -> Self {
        Self::build(&a.transpose())
    }

    /// Non-zero rows of each column of `a`, by branch-free compaction.
    fn build(a: &Square<N>) -> Self {
        let mut len = [0; N];
        let mut index = [[0; N]; N];
        for ((n, idx), col) in len
            .iter_mut()
            .zip(index.iter_mut())
            .zip(a.as_slice().chunks_exact(N))
        {
            let mut count = 0;
            for (k, x) in col.iter().enumerate() {
                idx[count.min(N - 1)] = k;
                count += usize::from(*x != 0.0);
            }
            *n = count;
        }
        Self { len, index }
    }

    fn line(&self, line: usize) -> &[usize] {
        let n = self.len.get(line).copied().unwrap_or(0);
        self.index
            .get(line)
            .and_then(|idx| idx.get(..n))
            .unwrap_or(&[])
    }
}

/// `acc += col * s` over one column.
#[inline(always)]
fn axpy<const N: usize>(acc: &mut [f64; N], col: &[f64], s: f64) {
    for (a, c) in acc.iter_mut().zip(col) {
        *a += c * s;
    }
}

/// Column `k` of `a`.
#[inline(always)]
fn column<const N: usize>(a: &Square<N>, k: usize) -> &[f64] {
    a.as_slice().get(N * k..N * k + N).unwrap_or(&[])
}

/// Column `j` of `a b^T`, skipping the zeros of `b` (`rows` = [`Pattern::rows`]`(b)`).
#[inline(always)]
fn column_of_product_transposed<const N: usize>(
    a: &Square<N>,
    b: &Square<N>,
    rows: &Pattern<N>,
    j: usize,
) -> [f64; N] {
    let mut acc = [0.0; N];
    for &k in rows.line(j) {
        axpy(&mut acc, column(a, k), b[(j, k)]);
    }
    acc
}

/// `a * b^T`, skipping the zero entries of `b`; `rows` = [`Pattern::rows`]`(b)`.
pub(crate) fn mul_transposed<const N: usize>(
    a: &Square<N>,
    b: &Square<N>,
    rows: &Pattern<N>,
) -> Square<N> {
    let mut out = Square::<N>::zeros();
    for (j, out_col) in out.as_mut_slice().chunks_exact_mut(N).enumerate() {
        out_col.copy_from_slice(&column_of_product_transposed(a, b, rows, j));
    }
    out
}

/// `f p f^T` for symmetric `p`, skipping the zero entries of `f`; exactly symmetric.
///
/// `g = f p = (p f^T)^T` is formed column by column of `p f^T` and stored transposed; then
/// `f p f^T = g f^T`. Two products by `f^T`, each `12 nnz(f)` multiply-adds.
pub(crate) fn congruence<const N: usize>(f: &Square<N>, p: &Square<N>) -> Square<N> {
    // Mostly non-zero (the tether): the branch-free dense loops are faster.
    let nnz: usize = f.iter().map(|x| usize::from(*x != 0.0)).sum();
    if nnz * 3 > 2 * N * N {
        return congruence_dense(f, p);
    }
    let rows = Pattern::rows(f);
    let mut g = Square::<N>::zeros();
    for j in 0..N {
        let col = column_of_product_transposed(p, f, &rows, j);
        for (i, x) in col.iter().enumerate() {
            g[(j, i)] = *x;
        }
    }
    let mut out = mul_transposed(&g, f, &rows);
    symmetrise(&mut out);
    out
}

/// `f p f^T` for symmetric `p` and dense `f` (no zero test); exactly symmetric.
///
/// From `N = 10` on: the rows of `g = f p` are sums of columns of `p` (its rows, `p` being
/// symmetric), and `(g f^T)[i, j]` is the dot product of rows `i` of `g` and `j` of `f`:
/// only the lower triangle is formed (`N (N + 1) / 2` dot products instead of `N^2` column
/// updates), then mirrored. Below, two products of column updates (cheaper there).
pub(crate) fn congruence_dense<const N: usize>(f: &Square<N>, p: &Square<N>) -> Square<N> {
    let mut out = Square::<N>::zeros();
    congruence_dense_into(f, p, &mut out);
    out
}

/// [`congruence_dense`] written into `out` (every entry), so that the result is not moved
/// on return.
pub(crate) fn congruence_dense_into<const N: usize>(
    f: &Square<N>,
    p: &Square<N>,
    out: &mut Square<N>,
) {
    if N < 10 {
        // Small (the 6 x 6 halves): two products of column updates are cheaper.
        let g = mul_dense(f, p);
        *out = mul_dense(&g, &f.transpose());
        symmetrise(out);
        return;
    }
    let f_rows: [[f64; N]; N] = std::array::from_fn(|j| std::array::from_fn(|k| f[(j, k)]));
    congruence_lower_into(&f_rows, f, p, out);
    mirror_lower(out);
}

/// The lower triangle (diagonal included) of `f p f^T` into `out` (`N >= 10`, `p`
/// symmetric; the entries above the diagonal are not written), given `f` also by rows.
///
/// `h = p f^T` (= `(f p)^T`) by column updates: column j of h is the sum of the columns of
/// p weighted by row j of f. Then `f h` on the lower triangle, two columns at a time
/// ([`lower_pair`], which forms the two columns of `h` it needs). On x86-64 CPUs with AVX2 and FMA (detected at run time) the same
/// loops run compiled for them, with fused multiply-adds ([`crate::simd`]); the result
/// differs from the portable SSE2 one by round-off only.
pub(crate) fn congruence_lower_into<const N: usize>(
    f_rows: &[[f64; N]; N],
    f: &Square<N>,
    p: &Square<N>,
    out: &mut Square<N>,
) {
    crate::simd::run(CongruenceLower { f_rows, f, p, out });
}

/// The arguments of [`congruence_lower_into`], as a [`crate::simd::Kernel`].
struct CongruenceLower<'a, const N: usize> {
    f_rows: &'a [[f64; N]; N],
    f: &'a Square<N>,
    p: &'a Square<N>,
    out: &'a mut Square<N>,
}

impl<const N: usize> crate::simd::Kernel for CongruenceLower<'_, N> {
    type Output = ();

    #[inline(always)]
    fn run<const FUSED: bool>(self) {
        congruence_lower_with::<N, FUSED>(self.f_rows, self.f, self.p, self.out);
    }
}

/// [`congruence_lower_into`] with plain (`FUSED = false`, the portable path) or fused
/// multiply-adds.
#[inline(always)]
pub(crate) fn congruence_lower_with<const N: usize, const FUSED: bool>(
    f_rows: &[[f64; N]; N],
    f: &Square<N>,
    p: &Square<N>,
    out: &mut Square<N>,
) {
    lower_pair::<N, 0, FUSED>(f_rows, f, p, out);
    lower_pair::<N, 2, FUSED>(f_rows, f, p, out);
    lower_pair::<N, 4, FUSED>(f_rows, f, p, out);
    lower_pair::<N, 6, FUSED>(f_rows, f, p, out);
    lower_pair::<N, 8, FUSED>(f_rows, f, p, out);
    lower_pair::<N, 10, FUSED>(f_rows, f, p, out);
    for j in 12..N {
        let h_j = h_column::<N, FUSED>(p, f_rows.get(j));
        for i in j..N {
            out[(i, j)] = (0..N).fold(0.0, |acc, k| mul_add::<FUSED>(acc, f[(i, k)], h_j[k]));
        }
    }
}

/// Column `j` of `h = p f^T` given row `j` of `f` (zeros for `None`): the sum of the
/// columns of `p` weighted by it.
#[inline(always)]
fn h_column<const N: usize, const FUSED: bool>(
    p: &Square<N>,
    f_row: Option<&[f64; N]>,
) -> [f64; N] {
    let mut acc = [0.0; N];
    if let Some(f_row) = f_row {
        for (p_col, &s) in p.as_slice().chunks_exact(N).zip(f_row) {
            axpy_with::<N, FUSED>(&mut acc, p_col, s);
        }
    }
    acc
}

/// `acc + a b`: fused (one rounding) when `FUSED`, which only code compiled with the FMA
/// instructions enabled ([`crate::simd`]) asks for (elsewhere `mul_add` is a library
/// call); otherwise the plain product and sum.
#[inline(always)]
pub(crate) fn mul_add<const FUSED: bool>(acc: f64, a: f64, b: f64) -> f64 {
    if FUSED {
        a.mul_add(b, acc)
    } else {
        acc + a * b
    }
}

/// `acc += col * s`, plain or fused ([`mul_add`]).
#[inline(always)]
fn axpy_with<const N: usize, const FUSED: bool>(acc: &mut [f64; N], col: &[f64], s: f64) {
    for (a, c) in acc.iter_mut().zip(col) {
        *a = mul_add::<FUSED>(*a, *c, s);
    }
}

/// Copies the lower triangle of `a` onto the upper one (exactly symmetric).
pub(crate) fn mirror_lower<const N: usize>(a: &mut Square<N>) {
    for j in 0..N {
        for i in (j + 1)..N {
            a[(j, i)] = a[(i, j)];
        }
    }
}

/// Copies the strict upper triangle of `a` onto the lower one (the diagonal is kept).
pub(crate) fn mirror_upper<const N: usize>(a: &mut Square<N>) {
    for j in 0..N {
        for i in (j + 1)..N {
            a[(i, j)] = a[(j, i)];
        }
    }
}

/// Columns `J` and `J + 1` of `a h` (`h = p f^T`, its two columns formed here from rows
/// `J`, `J + 1` of `f`: no `N x N` matrix `h` is stored) from row `J` on, as column updates
/// `acc += a[:, k] h[k, j]` over the rows `J..N` only. `J` is a constant so that the row
/// range is fixed at compile time (vectorised, no bounds to test); nothing for `J >= N`.
/// Column `J + 1`'s entry in row `J` lies above the diagonal and is not written.
#[inline(always)]
fn lower_pair<const N: usize, const J: usize, const FUSED: bool>(
    f_rows: &[[f64; N]; N],
    a: &Square<N>,
    p: &Square<N>,
    out: &mut Square<N>,
) {
    if J >= N {
        return;
    }
    let (b0, b1) = (
        h_column::<N, FUSED>(p, f_rows.get(J)),
        h_column::<N, FUSED>(p, f_rows.get(J + 1)),
    );
    let mut acc0 = [0.0; N];
    let mut acc1 = [0.0; N];
    for ((a_col, &s0), &s1) in a.as_slice().chunks_exact(N).zip(&b0).zip(&b1) {
        let (Some(lo0), Some(lo1), Some(rows)) =
            (acc0.get_mut(J..), acc1.get_mut(J..), a_col.get(J..))
        else {
            continue;
        };
        for ((x0, x1), y) in lo0.iter_mut().zip(lo1.iter_mut()).zip(rows) {
            *x0 = mul_add::<FUSED>(*x0, *y, s0);
            *x1 = mul_add::<FUSED>(*x1, *y, s1);
        }
    }
    let o = out.as_mut_slice();
    if let (Some(dst), Some(src)) = (o.get_mut(N * J + J..N * J + N), acc0.get(J..)) {
        dst.copy_from_slice(src);
    }
    if let (Some(dst), Some(src)) = (
        o.get_mut(N * (J + 1) + J + 1..N * (J + 2)),
        acc1.get(J + 1..),
    ) {
        dst.copy_from_slice(src);
    }
}

/// `a * b`, dense: every column of the product is a sum of columns of `a`.
fn mul_dense<const N: usize>(a: &Square<N>, b: &Square<N>) -> Square<N> {
    let mut out = Square::<N>::zeros();
    for (out_col, b_col) in out
        .as_mut_slice()
        .chunks_exact_mut(N)
        .zip(b.as_slice().chunks_exact(N))
    {
        let mut acc = [0.0; N];
        for (a_col, &s) in a.as_slice().chunks_exact(N).zip(b_col) {
            axpy(&mut acc, a_col, s);
        }
        out_col.copy_from_slice(&acc);
    }
    out
}

/// `a <- (a + a^T) / 2`.
pub(crate) fn symmetrise<const N: usize>(a: &mut Square<N>) {
    for j in 0..N {
        for i in (j + 1)..N {
            let m = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = m;
            a[(j, i)] = m;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::Covariance;

    #[test]
    fn sparse_products_equal_dense_ones() {
        let a = Covariance::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let mut b = Covariance::from_fn(|i, j| (i as f64 - j as f64) * 0.1);
        b.fixed_view_mut::<3, 3>(3, 6).fill(0.0);
        b.fixed_view_mut::<3, 3>(9, 0).fill(0.0);
        let p = a * a.transpose();
        assert!(
            (mul_transposed(&a, &b, &Pattern::rows(&b)) - a * b.transpose())
                .abs()
                .max()
                < 1e-12
        );
        let c = congruence(&b, &p);
        assert!((c - b * p * b.transpose()).abs().max() < 1e-10);
        assert_eq!(c, c.transpose());
        let d = congruence_dense(&b, &p);
        assert!((d - b * p * b.transpose()).abs().max() < 1e-10);
        assert_eq!(d, d.transpose());
        let mut s = a;
        symmetrise(&mut s);
        assert_eq!(s, s.transpose());
        assert!((s - (a + a.transpose()) * 0.5).abs().max() < 1e-15);
        // Zero and identity factors.
        let z = Covariance::zeros();
        assert_eq!(mul_transposed(&a, &z, &Pattern::rows(&z)), z);
        let id = Covariance::identity();
        assert_eq!(mul_transposed(&a, &id, &Pattern::rows(&id)), a);
        assert_eq!(congruence(&id, &p), {
            let mut q = p;
            symmetrise(&mut q);
            q
        });
    }
}
