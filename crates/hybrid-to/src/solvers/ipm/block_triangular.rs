//! A square sparse Jacobian in block-triangular form, factorised block by
//! block with dense LU (partial pivoting): the linear algebra of the
//! square-system Newton path ([`super::square`]).
//!
//! A transcribed initial value problem has as many constraints as free
//! variables, and its Jacobian, with rows and columns permuted, is block
//! lower triangular with one small block per time step (the collocation
//! equations of step `k` involve the unknowns of knots `k` and `k + 1`,
//! and knot 0 is fixed). The symbolic analysis finds that form for any
//! square pattern, as KLU does:
//! 1. a maximum transversal (a perfect row-to-column matching, by
//!    augmenting paths) puts a structurally non-zero entry on each
//!    diagonal position; without one the matrix is structurally singular;
//! 2. Tarjan's strongly connected components of the matched graph are the
//!    diagonal blocks, found in an order in which every block depends only
//!    on earlier ones.
//!
//! `J Δx = r` is then a forward sweep over the blocks and `Jᵀ y = q` a
//! backward one; each diagonal block is a small dense LU. When the largest
//! block exceeds [`MAX_BLOCK`] (a boundary value problem, say) the form
//! does not pay and the analysis declines.

/// Largest diagonal block the dense block LU accepts.
pub(crate) const MAX_BLOCK: usize = 64;
/// A pivot at most this fraction of its block's largest entry counts as zero.
const PIVOT_TOLERANCE: f64 = 1e-13;

use crate::linalg::max_abs;

const NONE: usize = usize::MAX;

/// Calls `$f::<N>($args)` with the block size as a compile-time constant
/// for blocks of up to 8 rows (`N = 0`: any size, read at run time). The
/// kernels are the same code either way, so the arithmetic (and every
/// result bit) is the same; a known size lets the compiler unroll the
/// loops of the small blocks a transcription produces and drop their index
/// checks.
macro_rules! by_block_size {
    ($size:expr, $f:ident($($arg:expr),* $(,)?)) => {
        match $size {
            1 => $f::<1>($($arg),*),
            2 => $f::<2>($($arg),*),
            3 => $f::<3>($($arg),*),
            4 => $f::<4>($($arg),*),
            5 => $f::<5>($($arg),*),
            6 => $f::<6>($($arg),*),
            7 => $f::<7>($($arg),*),
            8 => $f::<8>($($arg),*),
            _ => $f::<0>($($arg),*),
        }
    };
}

/// One diagonal block: its rows, the columns matched to them and its dense
/// storage.
#[derive(Debug, Clone)]
struct Block {
    rows: Vec<usize>,
    cols: Vec<usize>,
    /// Offset of the row-major `size × size` matrix in the dense storage.
    offset: usize,
}

/// The entries below the block diagonal by row, rows in block order (row
/// `t` of the block starting at position `p` is row `p + t`): the Jacobian
/// entry and its (local) column in an earlier block; `value` is gathered
/// at each factorisation. By row, the forward sweep sums each row's
/// couplings in a register.
#[derive(Debug, Clone, Default)]
struct Couplings {
    /// Range of row `i` (block order): `row_start[i]..row_start[i + 1]`.
    row_start: Vec<usize>,
    entry: Vec<usize>,
    col: Vec<usize>,
    value: Vec<f64>,
}

impl Couplings {
    /// `Σ value · x[column]` over the couplings of row `i` (block order), in
    /// four partial sums (a single sum is one long chain of dependent
    /// additions, which is what bounded the forward sweep).
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let range = self.row_start[i]..self.row_start[i + 1];
        let (cols, values) = (&self.col[range.clone()], &self.value[range]);
        let mut lanes = [0.0f64; 4];
        let mut cs = cols.chunks_exact(4);
        let mut vs = values.chunks_exact(4);
        for (c, v) in (&mut cs).zip(&mut vs) {
            for k in 0..4 {
                lanes[k] += v[k] * x[c[k]];
            }
        }
        let tail: f64 = cs
            .remainder()
            .iter()
            .zip(vs.remainder())
            .map(|(&c, &v)| v * x[c])
            .sum();
        (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) + tail
    }

    /// `(earlier column, value)` of the couplings of row `i` (block order).
    fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let range = self.row_start[i]..self.row_start[i + 1];
        self.col[range.clone()]
            .iter()
            .zip(&self.value[range])
            .map(|(&c, &v)| (c, v))
    }
}

/// The block-triangular structure and factor of a square Jacobian.
#[derive(Debug, Clone)]
pub(crate) struct BlockTriangular {
    /// Number of rows (= free columns).
    dim: usize,
    blocks: Vec<Block>,
    /// Number of Jacobian entries of the analysed pattern.
    nnz: usize,
    /// `(Jacobian entry, position in dense)` of the block-diagonal entries.
    dense_map: Vec<(usize, usize)>,
    couplings: Couplings,
    dense: Vec<f64>,
    pivots: Vec<usize>,
    /// `1 / U_kk` of every block, in block order (multiplying is much
    /// cheaper than dividing in the sweeps).
    inv_diag: Vec<f64>,
    work: Vec<f64>,
    /// Numeric factorisations since the last reset.
    pub factorizations: usize,
    /// Solves (either direction) since the last reset.
    pub solves: usize,
}

impl BlockTriangular {
    /// Analyses the pattern of an `m × n` Jacobian (`rows`, `cols`) whose
    /// columns with `fixed[c]` are left out. `None` when the free part is not
    /// square, is structurally singular, or has a block larger than
    /// [`MAX_BLOCK`].
    pub fn analyse(m: usize, rows: &[usize], cols: &[usize], fixed: &[bool]) -> Option<Self> {
        let mut local_col = vec![NONE; fixed.len()];
        let mut free = 0;
        for (c, &f) in fixed.iter().enumerate() {
            if !f {
                local_col[c] = free;
                free += 1;
            }
        }
        if free != m || m == 0 || rows.len() != cols.len() {
            return None;
        }
        // Row-wise adjacency over local columns.
        let mut row_ptr = vec![0usize; m + 1];
        for (&r, &c) in rows.iter().zip(cols) {
            if r >= m || c >= fixed.len() {
                return None;
            }
            if local_col[c] != NONE {
                row_ptr[r + 1] += 1;
            }
        }
        for r in 0..m {
            row_ptr[r + 1] += row_ptr[r];
        }
        let mut fill = row_ptr.clone();
        let mut adj = vec![0usize; row_ptr[m]];
        for (&r, &c) in rows.iter().zip(cols) {
            let lc = local_col[c];
            if lc != NONE {
                adj[fill[r]] = lc;
                fill[r] += 1;
            }
        }
        let col_of_row = maximum_matching(m, &row_ptr, &adj)?;
        let mut row_of_col = vec![NONE; m];
        for (r, &c) in col_of_row.iter().enumerate() {
            row_of_col[c] = r;
        }
        let components = strong_components(m, &row_ptr, &adj, &row_of_col);
        if components.iter().any(|c| c.len() > MAX_BLOCK) {
            return None;
        }
        let mut block_of_row = vec![0usize; m];
        let mut position = vec![0usize; m];
        let mut blocks = Vec::with_capacity(components.len());
        let mut offset = 0;
        for (b, rows_b) in components.into_iter().enumerate() {
            for (t, &r) in rows_b.iter().enumerate() {
                block_of_row[r] = b;
                position[r] = t;
            }
            let size = rows_b.len();
            let cols_b = rows_b.iter().map(|&r| col_of_row[r]).collect();
            blocks.push(Block {
                rows: rows_b,
                cols: cols_b,
                offset,
            });
            offset += size * size;
        }
        // Position of each block's first row in block order.
        let mut first = Vec::with_capacity(blocks.len());
        let mut next = 0;
        for b in &blocks {
            first.push(next);
            next += b.rows.len();
        }
        let mut dense_map = Vec::with_capacity(rows.len());
        let mut below: Vec<(usize, usize, usize)> = Vec::new();
        for (e, (&r, &c)) in rows.iter().zip(cols).enumerate() {
            let lc = local_col[c];
            if lc == NONE {
                continue;
            }
            let owner = row_of_col[lc];
            let (b, t) = (block_of_row[r], position[r]);
            if block_of_row[owner] == b {
                let size = blocks[b].rows.len();
                dense_map.push((e, blocks[b].offset + t * size + position[owner]));
            } else {
                below.push((first[b] + t, e, lc));
            }
        }
        below.sort_unstable();
        let mut couplings = Couplings {
            row_start: vec![0; m + 1],
            ..Couplings::default()
        };
        for &(i, e, lc) in &below {
            couplings.row_start[i + 1] += 1;
            couplings.entry.push(e);
            couplings.col.push(lc);
        }
        for i in 0..m {
            couplings.row_start[i + 1] += couplings.row_start[i];
        }
        couplings.value = vec![0.0; couplings.entry.len()];
        let largest = blocks.iter().map(|b| b.rows.len()).max().unwrap_or(0);
        Some(Self {
            dim: m,
            blocks,
            nnz: rows.len(),
            dense_map,
            couplings,
            dense: vec![0.0; offset],
            pivots: vec![0; m],
            inv_diag: vec![0.0; m],
            work: vec![0.0; largest],
            factorizations: 0,
            solves: 0,
        })
    }

    /// Size of the square system.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Entries of the unit lower factors of all blocks below their diagonals.
    pub fn factor_nnz(&self) -> usize {
        self.blocks
            .iter()
            .map(|b| b.rows.len() * (b.rows.len() - 1) / 2)
            .sum()
    }

    /// Number of diagonal blocks.
    #[cfg(test)]
    pub fn block_count(&self) -> usize {
        self.blocks.len()
    }

    /// Factorises the blocks for Jacobian values `jac` (the analysed
    /// pattern's order). False when a block is numerically singular.
    pub fn factor(&mut self, jac: &[f64]) -> bool {
        self.factorizations += 1;
        if jac.len() != self.nnz {
            return false;
        }
        self.dense.iter_mut().for_each(|v| *v = 0.0);
        for &(e, k) in &self.dense_map {
            self.dense[k] += jac[e];
        }
        let c = &mut self.couplings;
        for (v, &e) in c.value.iter_mut().zip(&c.entry) {
            *v = jac[e];
        }
        let mut start = 0;
        for b in &self.blocks {
            let size = b.rows.len();
            let a = &mut self.dense[b.offset..b.offset + size * size];
            let pivots = &mut self.pivots[start..start + size];
            let inv_diag = &mut self.inv_diag[start..start + size];
            if !by_block_size!(size, dense_lu(a, size, pivots, inv_diag)) {
                return false;
            }
            start += size;
        }
        true
    }

    /// Solves `J dx = r` (`r` by row, `dx` by local column) with the last
    /// factorisation.
    pub fn solve(&mut self, r: &[f64], dx: &mut [f64]) {
        self.solves += 1;
        let mut start = 0;
        for b in &self.blocks {
            let size = b.rows.len();
            let rhs = &mut self.work[..size];
            for (t, (v, &row)) in rhs.iter_mut().zip(&b.rows).enumerate() {
                *v = r[row] - self.couplings.row_dot(start + t, dx);
            }
            let a = &self.dense[b.offset..b.offset + size * size];
            let range = start..start + size;
            let (pivots, inv_diag) = (&self.pivots[range.clone()], &self.inv_diag[range]);
            by_block_size!(size, lu_solve(a, pivots, inv_diag, rhs));
            for (&v, &c) in rhs.iter().zip(&b.cols) {
                dx[c] = v;
            }
            start += size;
        }
    }

    /// Solves `Jᵀ y = q` (`q` by local column, overwritten; `y` by row)
    /// with the last factorisation.
    pub fn solve_transposed(&mut self, q: &mut [f64], y: &mut [f64]) {
        self.solves += 1;
        let mut end = self.dim;
        for b in self.blocks.iter().rev() {
            let size = b.rows.len();
            let start = end - size;
            let rhs = &mut self.work[..size];
            for (v, &c) in rhs.iter_mut().zip(&b.cols) {
                *v = q[c];
            }
            let a = &self.dense[b.offset..b.offset + size * size];
            let (pivots, inv_diag) = (&self.pivots[start..end], &self.inv_diag[start..end]);
            by_block_size!(size, lu_solve_transposed(a, pivots, inv_diag, rhs));
            for (t, (&v, &row)) in rhs.iter().zip(&b.rows).enumerate() {
                y[row] = v;
                for (c, coupling) in self.couplings.row(start + t) {
                    q[c] -= coupling * v;
                }
            }
            end = start;
        }
    }
}

/// A row-to-column perfect matching by depth-first augmenting paths
/// (iterative), after a greedy pass; `None` if there is none.
fn maximum_matching(m: usize, row_ptr: &[usize], adj: &[usize]) -> Option<Vec<usize>> {
    let mut col_of_row = vec![NONE; m];
    let mut row_of_col = vec![NONE; m];
    for r in 0..m {
        if let Some(&c) = adj[row_ptr[r]..row_ptr[r + 1]]
            .iter()
            .find(|&&c| row_of_col[c] == NONE)
        {
            col_of_row[r] = c;
            row_of_col[c] = r;
        }
    }
    let mut visited = vec![NONE; m];
    // Stack of (row, next adjacency index).
    let mut stack: Vec<(usize, usize)> = Vec::new();
    for root in 0..m {
        if col_of_row[root] != NONE {
            continue;
        }
        stack.clear();
        stack.push((root, row_ptr[root]));
        let mut found = NONE;
        while let Some(&mut (r, ref mut next)) = stack.last_mut() {
            if *next == row_ptr[r + 1] {
                stack.pop();
                continue;
            }
            let c = adj[*next];
            *next += 1;
            if visited[c] == root {
                continue;
            }
            visited[c] = root;
            let owner = row_of_col[c];
            if owner == NONE {
                found = c;
                break;
            }
            stack.push((owner, row_ptr[owner]));
        }
        if found == NONE {
            return None;
        }
        // Flip the path: each row on the stack takes the column the row
        // above it gave up (the top row the free column).
        let mut c = found;
        while let Some((r, _)) = stack.pop() {
            let previous = col_of_row[r];
            col_of_row[r] = c;
            row_of_col[c] = r;
            c = previous;
        }
    }
    Some(col_of_row)
}

/// Tarjan's strongly connected components of the graph with an edge
/// `r → row_of_col[c]` for every entry `(r, c)`, iteratively; each
/// component comes after every component it depends on.
fn strong_components(
    m: usize,
    row_ptr: &[usize],
    adj: &[usize],
    row_of_col: &[usize],
) -> Vec<Vec<usize>> {
    let mut index = vec![NONE; m];
    let mut low = vec![0usize; m];
    let mut on_stack = vec![false; m];
    let mut stack: Vec<usize> = Vec::new();
    let mut call: Vec<(usize, usize)> = Vec::new();
    let mut components = Vec::new();
    let mut counter = 0;
    for root in 0..m {
        if index[root] != NONE {
            continue;
        }
        call.push((root, row_ptr[root]));
        index[root] = counter;
        low[root] = counter;
        counter += 1;
        stack.push(root);
        on_stack[root] = true;
        while let Some(&mut (v, ref mut next)) = call.last_mut() {
            if *next < row_ptr[v + 1] {
                let w = row_of_col[adj[*next]];
                *next += 1;
                if index[w] == NONE {
                    index[w] = counter;
                    low[w] = counter;
                    counter += 1;
                    stack.push(w);
                    on_stack[w] = true;
                    call.push((w, row_ptr[w]));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
                continue;
            }
            call.pop();
            if let Some(&(parent, _)) = call.last() {
                low[parent] = low[parent].min(low[v]);
            }
            if low[v] == index[v] {
                let mut component = Vec::new();
                while let Some(w) = stack.pop() {
                    on_stack[w] = false;
                    component.push(w);
                    if w == v {
                        break;
                    }
                }
                component.sort_unstable();
                components.push(component);
            }
        }
    }
    components
}

/// In-place LU with partial pivoting of the row-major `n × n` matrix `a`
/// (`P a = L U`, unit `L` below the diagonal); `pivots[k]` is the row
/// swapped with `k`, `inv_diag[k]` the reciprocal of `U_kk` (the sweeps
/// multiply by it). False on a (relatively) zero pivot or wrong lengths.
///
/// `N > 0` is the size known at compile time (it must equal `n`); `N = 0`
/// reads it from `n`.
#[inline(always)]
fn dense_lu<const N: usize>(
    a: &mut [f64],
    n: usize,
    pivots: &mut [usize],
    inv_diag: &mut [f64],
) -> bool {
    let n = if N == 0 { n } else { N };
    if a.len() != n * n || pivots.len() != n || inv_diag.len() != n {
        return false;
    }
    let scale = a.iter().fold(0.0f64, |s, &v| max_abs(s, v));
    if !(scale.is_finite() && scale > 0.0) {
        return false;
    }
    let tiny = PIVOT_TOLERANCE * scale;
    for k in 0..n {
        // Partial pivoting down column `k` (the first largest entry), over
        // whole rows so that the loop needs no index checks.
        let (mut p, mut best) = (k, 0.0);
        for (i, row) in a[k * n..].chunks_exact(n).enumerate() {
            let v = row[k].abs();
            if v > best {
                best = v;
                p = k + i;
            }
        }
        if best <= tiny {
            return false;
        }
        pivots[k] = p;
        if p != k {
            let (top, bottom) = a.split_at_mut(p * n);
            top[k * n..k * n + n].swap_with_slice(&mut bottom[..n]);
        }
        let (upper, lower) = a.split_at_mut((k + 1) * n);
        let pivot_row = &upper[k * n..k * n + n];
        let inv = 1.0 / pivot_row[k];
        inv_diag[k] = inv;
        let pivot_tail = &pivot_row[k + 1..];
        for row in lower.chunks_exact_mut(n) {
            let (head, tail) = row.split_at_mut(k + 1);
            let l = head[k] * inv;
            head[k] = l;
            if l != 0.0 {
                for (x, &u) in tail.iter_mut().zip(pivot_tail) {
                    *x -= l * u;
                }
            }
        }
    }
    true
}

/// Solves `a x = b` in place with the factor of [`dense_lu`] and the
/// reciprocals of its pivots (`N` as in [`dense_lu`]).
#[inline(always)]
fn lu_solve<const N: usize>(a: &[f64], pivots: &[usize], inv_diag: &[f64], b: &mut [f64]) {
    let n = if N == 0 { pivots.len() } else { N };
    if a.len() != n * n || pivots.len() != n || inv_diag.len() != n || b.len() != n {
        return;
    }
    for k in 0..n {
        b.swap(k, pivots[k]);
    }
    for i in 1..n {
        let row = &a[i * n..i * n + i];
        let s: f64 = row.iter().zip(&b[..i]).map(|(l, x)| l * x).sum();
        b[i] -= s;
    }
    for i in (0..n).rev() {
        let row = &a[i * n..(i + 1) * n];
        let s: f64 = row[i + 1..]
            .iter()
            .zip(&b[i + 1..])
            .map(|(u, x)| u * x)
            .sum();
        b[i] = (b[i] - s) * inv_diag[i];
    }
}

/// Solves `aᵀ x = b` in place with the factor of [`dense_lu`] and the
/// reciprocals of its pivots (`aᵀ = Uᵀ Lᵀ P`; `N` as in [`dense_lu`]).
#[inline(always)]
fn lu_solve_transposed<const N: usize>(
    a: &[f64],
    pivots: &[usize],
    inv_diag: &[f64],
    b: &mut [f64],
) {
    let n = if N == 0 { pivots.len() } else { N };
    if a.len() != n * n || pivots.len() != n || inv_diag.len() != n || b.len() != n {
        return;
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s * inv_diag[i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s;
    }
    for k in (0..n).rev() {
        b.swap(k, pivots[k]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 5×6 Jacobian (column 2 fixed) that is block lower triangular
    /// after permutation: blocks {rows 3}, {rows 0, 4}, {rows 1, 2}.
    fn example() -> (Vec<usize>, Vec<usize>, Vec<f64>, Vec<bool>) {
        let entries = [
            (0, 0, 2.0),
            (0, 1, 1.0),
            (0, 2, 7.0),
            (1, 3, 1.0),
            (1, 4, 3.0),
            (1, 0, -1.0),
            (2, 3, 4.0),
            (2, 4, 1.0),
            (3, 5, 5.0),
            (4, 0, 1.0),
            (4, 1, -2.0),
            (4, 5, 1.0),
        ];
        let rows = entries.iter().map(|e| e.0).collect();
        let cols = entries.iter().map(|e| e.1).collect();
        let vals = entries.iter().map(|e| e.2).collect();
        (
            rows,
            cols,
            vals,
            vec![false, false, true, false, false, false],
        )
    }

    /// The free part as a dense row-major matrix (local columns).
    fn dense(rows: &[usize], cols: &[usize], vals: &[f64], fixed: &[bool]) -> Vec<f64> {
        let local: Vec<Option<usize>> = fixed
            .iter()
            .scan(0, |next, &f| {
                let l = (!f).then_some(*next);
                *next += usize::from(!f);
                Some(l)
            })
            .collect();
        let n = fixed.iter().filter(|&&f| !f).count();
        let mut a = vec![0.0; n * n];
        for ((&r, &c), &v) in rows.iter().zip(cols).zip(vals) {
            if let Some(l) = local[c] {
                a[r * n + l] += v;
            }
        }
        a
    }

    #[test]
    fn solves_both_directions_through_the_blocks() {
        let (rows, cols, vals, fixed) = example();
        let mut f = BlockTriangular::analyse(5, &rows, &cols, &fixed).expect("square");
        assert_eq!(f.block_count(), 3);
        assert!(f.factor(&vals));
        let a = dense(&rows, &cols, &vals, &fixed);
        let b = [1.0, -2.0, 0.5, 3.0, 4.0];
        let mut x = [0.0; 5];
        f.solve(&b, &mut x);
        for i in 0..5 {
            let ax: f64 = (0..5).map(|j| a[i * 5 + j] * x[j]).sum();
            assert!((ax - b[i]).abs() < 1e-12, "row {i}: {ax} vs {}", b[i]);
        }
        let mut q = b;
        let mut y = [0.0; 5];
        f.solve_transposed(&mut q, &mut y);
        for j in 0..5 {
            let aty: f64 = (0..5).map(|i| a[i * 5 + j] * y[i]).sum();
            assert!((aty - b[j]).abs() < 1e-12, "column {j}: {aty} vs {}", b[j]);
        }
    }

    /// The kernels specialised to a compile-time size compute the same bits
    /// as the run-time-size ones.
    #[test]
    fn fixed_size_kernels_match_the_dynamic_ones_bitwise() {
        fn check<const N: usize>() {
            let a0: Vec<f64> = (0..N * N)
                .map(|k| ((k * 7 + 3) % 11) as f64 - 4.7 + if k % (N + 1) == 0 { 0.3 } else { 0.0 })
                .collect();
            let (mut a_fixed, mut a_dyn) = (a0.clone(), a0);
            let (mut p_fixed, mut p_dyn) = (vec![0; N], vec![0; N]);
            let (mut d_fixed, mut d_dyn) = (vec![0.0; N], vec![0.0; N]);
            let ok_fixed = dense_lu::<N>(&mut a_fixed, N, &mut p_fixed, &mut d_fixed);
            let ok_dyn = dense_lu::<0>(&mut a_dyn, N, &mut p_dyn, &mut d_dyn);
            assert_eq!(ok_fixed, ok_dyn);
            assert!(ok_fixed, "N = {N}: test matrix must be regular");
            assert_eq!(p_fixed, p_dyn);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a_fixed), bits(&a_dyn));
            let b0: Vec<f64> = (0..N).map(|i| 1.0 + 0.37 * i as f64).collect();
            let (mut b_fixed, mut b_dyn) = (b0.clone(), b0.clone());
            lu_solve::<N>(&a_fixed, &p_fixed, &d_fixed, &mut b_fixed);
            lu_solve::<0>(&a_dyn, &p_dyn, &d_dyn, &mut b_dyn);
            assert_eq!(bits(&b_fixed), bits(&b_dyn));
            let (mut t_fixed, mut t_dyn) = (b0.clone(), b0);
            lu_solve_transposed::<N>(&a_fixed, &p_fixed, &d_fixed, &mut t_fixed);
            lu_solve_transposed::<0>(&a_dyn, &p_dyn, &d_dyn, &mut t_dyn);
            assert_eq!(bits(&t_fixed), bits(&t_dyn));
        }
        check::<1>();
        check::<2>();
        check::<3>();
        check::<5>();
        check::<7>();
        check::<8>();
    }

    #[test]
    fn declines_non_square_and_singular_patterns() {
        let (rows, cols, mut vals, mut fixed) = example();
        assert!(BlockTriangular::analyse(4, &rows, &cols, &fixed).is_none());
        fixed[2] = false;
        assert!(BlockTriangular::analyse(5, &rows, &cols, &fixed).is_none());
        fixed[2] = true;
        // Structurally singular: columns 3 and 4 only in rows 1 and 2, and
        // row 2 dropped from them.
        let keep: Vec<usize> = (0..rows.len()).filter(|&k| rows[k] != 2).collect();
        let r2: Vec<usize> = keep.iter().map(|&k| rows[k]).collect();
        let c2: Vec<usize> = keep.iter().map(|&k| cols[k]).collect();
        assert!(BlockTriangular::analyse(5, &r2, &c2, &fixed).is_none());
        // Numerically singular block {1, 2}: rows made parallel.
        let mut f = BlockTriangular::analyse(5, &rows, &cols, &fixed).expect("square");
        vals[6] = 1.0;
        vals[7] = 3.0;
        vals[5] = 0.0;
        assert!(!f.factor(&vals));
    }
}
