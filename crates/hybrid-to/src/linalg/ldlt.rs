//! Simplicial up-looking `L D Lᵀ` factorisation with 1×1 pivots (the QDLDL
//! algorithm), on a block-respecting AMD order.

use super::ordering::{amd_order, block_respecting_order, NodeClass};
use super::symbolic::{PermutedUpper, NONE};
use super::{max_abs, Inertia, LinSolveError, SymmetricFactor, SymmetricPattern};
use std::cell::RefCell;

/// Sparse `P K Pᵀ = L D Lᵀ` with a unit lower-triangular `L` and a diagonal
/// `D`. See the [module docs](super) for the design and its limitation.
#[derive(Debug, Clone, Default)]
pub struct SimplicialLdlt {
    n: usize,
    classes: Vec<NodeClass>,
    /// Relative zero-pivot threshold: `|d_k| ≤ tol · max_j |K_kj|` is zero.
    zero_pivot_tolerance: f64,
    analysed: bool,
    factored: bool,
    /// `perm[k]` = original index of pivot `k`; `iperm` its inverse.
    perm: Vec<usize>,
    iperm: Vec<usize>,
    /// Permuted strict upper triangle in CSC; `a_values` holds its entries,
    /// then the diagonal (pivot `k` at `a_colptr[n] + k`; zero where the
    /// pattern has no diagonal entry).
    a_colptr: Vec<usize>,
    a_rowidx: Vec<usize>,
    a_values: Vec<f64>,
    /// Slot in `a_values` of each input entry.
    entry_slot: Vec<usize>,
    /// The slots in `a_values` of row `k` of the permuted matrix (both
    /// triangles): `pivot_slots[pivot_slots_ptr[k]..pivot_slots_ptr[k + 1]]`,
    /// for the row maximum of the zero-pivot test.
    pivot_slots_ptr: Vec<usize>,
    pivot_slots: Vec<usize>,
    /// Largest `|K_ij|` of the current values: a pivot above the tolerance
    /// times it needs no row maximum.
    largest: f64,
    etree: Vec<usize>,
    l_colptr: Vec<usize>,
    l_rowidx: Vec<usize>,
    /// Column of each stored entry of `L` (the forward solve runs over all
    /// entries in one loop).
    l_colidx: Vec<usize>,
    l_values: Vec<f64>,
    d: Vec<f64>,
    d_inv: Vec<f64>,
    /// Row structure of `L`, computed once by the symbolic analysis: the
    /// columns `c` with `L_kc ≠ 0` of row `k` (in elimination order) are
    /// `row_cols[row_ptr[k]..row_ptr[k + 1]]`, and `row_slots` holds where
    /// each entry `L_kc` is stored. The numeric factorisation then needs no
    /// elimination-tree walk and no per-column bookkeeping.
    row_ptr: Vec<usize>,
    row_cols: Vec<usize>,
    row_slots: Vec<usize>,
    /// `l_colptr[c]` of each entry of `row_cols` (where column `c` starts).
    row_starts: Vec<usize>,
    // Numeric workspace.
    y_values: Vec<f64>,
    scratch: RefCell<Vec<f64>>,
    zero_pivot_node: Option<usize>,
}

impl SimplicialLdlt {
    /// A backend with the default zero-pivot tolerance `1e-13` and all nodes
    /// primal (plain AMD order).
    pub fn new() -> Self {
        Self {
            zero_pivot_tolerance: 1e-13,
            ..Self::default()
        }
    }

    /// Declares the role of each node for the ordering; takes effect at the
    /// next [`SymmetricFactor::analyse`].
    pub fn set_node_classes(&mut self, classes: Vec<NodeClass>) {
        self.classes = classes;
    }

    /// Marks primal node `node` as deferred (eliminated after its dual
    /// neighbours); returns true if that changed anything (a re-analysis is
    /// then needed).
    pub fn defer(&mut self, node: usize) -> bool {
        match self.classes.get_mut(node) {
            Some(c @ NodeClass::Primal) => {
                *c = NodeClass::DeferredPrimal;
                true
            }
            _ => false,
        }
    }

    /// The original index of the zero pivot that stopped the last
    /// factorisation, if it stopped.
    pub fn zero_pivot_node(&self) -> Option<usize> {
        self.zero_pivot_node
    }

    /// Number of stored entries of `L` (below the diagonal).
    pub fn factor_nnz(&self) -> usize {
        self.l_rowidx.len()
    }

    /// Builds the permuted upper triangle and the map from entries to slots.
    fn build_permuted(&mut self, pattern: &SymmetricPattern) {
        let upper = PermutedUpper::new(pattern, &self.iperm);
        // The diagonal goes to its own slots after the strict upper part,
        // so that the numeric scatter needs no test for it.
        let n = self.n;
        let mut off_slot = vec![NONE; upper.rowidx.len()];
        self.a_colptr = Vec::with_capacity(n + 1);
        self.a_colptr.push(0);
        self.a_rowidx = Vec::with_capacity(upper.rowidx.len());
        let mut diagonal_slot = vec![NONE; upper.rowidx.len()];
        for k in 0..n {
            for slot in upper.colptr[k]..upper.colptr[k + 1] {
                let row = upper.rowidx[slot];
                if row == k {
                    diagonal_slot[slot] = k;
                } else {
                    off_slot[slot] = self.a_rowidx.len();
                    self.a_rowidx.push(row);
                }
            }
            self.a_colptr.push(self.a_rowidx.len());
        }
        let off = self.a_rowidx.len();
        self.entry_slot = upper
            .entry_slot
            .iter()
            .map(|&slot| match diagonal_slot[slot] {
                NONE => off_slot[slot],
                k => off + k,
            })
            .collect();
        self.a_values = vec![0.0; off + n];
        // Row k's slots, both triangles.
        let pivots = || {
            let pairs = pattern.rows.iter().zip(&pattern.cols).zip(&self.entry_slot);
            pairs.map(|((&r, &c), &slot)| (self.iperm[r], self.iperm[c], slot))
        };
        let mut count = vec![0usize; n + 1];
        for (i, j, _) in pivots() {
            count[i + 1] += 1;
            if i != j {
                count[j + 1] += 1;
            }
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let mut slots = vec![0; count[n]];
        let mut next = count.clone();
        for (i, j, slot) in pivots() {
            slots[next[i]] = slot;
            next[i] += 1;
            if i != j {
                slots[next[j]] = slot;
                next[j] += 1;
            }
        }
        self.pivot_slots_ptr = count;
        self.pivot_slots = slots;
        let (etree, lnz) = upper.elimination_tree();
        self.etree = etree;
        self.l_colptr = Vec::with_capacity(self.n + 1);
        self.l_colptr.push(0);
        for &c in &lnz {
            let last = self.l_colptr.last().copied().unwrap_or(0);
            self.l_colptr.push(last + c);
        }
    }

    /// Storage of `L` and the numeric workspace.
    fn symbolic(&mut self) {
        let n = self.n;
        let total = self.l_colptr.last().copied().unwrap_or(0);
        self.l_rowidx = vec![0; total];
        self.l_colidx = Vec::with_capacity(total);
        for (c, w) in self.l_colptr.windows(2).enumerate() {
            self.l_colidx.extend(std::iter::repeat_n(c, w[1] - w[0]));
        }
        self.l_values = vec![0.0; total];
        self.d = vec![0.0; n];
        self.d_inv = vec![0.0; n];
        self.y_values = vec![0.0; n];
        self.scratch = RefCell::new(vec![0.0; n]);
        self.row_structure();
    }

    /// The row structure of `L` (see `row_ptr`) and its row indices, by
    /// the elimination-tree walk of the up-looking algorithm (QDLDL's
    /// order, so the numeric factorisation does its arithmetic in the same
    /// order as the walk would).
    fn row_structure(&mut self) {
        let n = self.n;
        let mut used = vec![false; n];
        let mut stack = vec![0usize; n];
        let mut pattern = vec![0usize; n];
        let mut next_slot: Vec<usize> = self.l_colptr[..n].to_vec();
        self.row_ptr = Vec::with_capacity(n + 1);
        self.row_ptr.push(0);
        self.row_cols = Vec::with_capacity(self.l_rowidx.len());
        self.row_slots = Vec::with_capacity(self.l_rowidx.len());
        self.row_starts = Vec::with_capacity(self.l_rowidx.len());
        for k in 0..n {
            let mut count_y = 0;
            for &b in &self.a_rowidx[self.a_colptr[k]..self.a_colptr[k + 1]] {
                if used[b] {
                    continue;
                }
                used[b] = true;
                stack[0] = b;
                let mut count_e = 1;
                let mut next = self.etree[b];
                while next != NONE && next < k {
                    if used[next] {
                        break;
                    }
                    used[next] = true;
                    stack[count_e] = next;
                    count_e += 1;
                    next = self.etree[next];
                }
                while count_e > 0 {
                    count_e -= 1;
                    pattern[count_y] = stack[count_e];
                    count_y += 1;
                }
            }
            for &c in pattern[..count_y].iter().rev() {
                used[c] = false;
                let slot = next_slot[c];
                self.l_rowidx[slot] = k;
                next_slot[c] = slot + 1;
                self.row_cols.push(c);
                self.row_slots.push(slot);
                self.row_starts.push(self.l_colptr[c]);
            }
            self.row_ptr.push(self.row_cols.len());
        }
    }

    /// The numeric up-looking factorisation; stops at the first zero pivot.
    ///
    /// The arrays are borrowed as separate slices so that the compiler can
    /// keep their pointers in registers across the scatter loops.
    fn numeric(&mut self) -> Inertia {
        let n = self.n;
        let mut inertia = Inertia::default();
        let a_colptr = &self.a_colptr[..];
        let a_rowidx = &self.a_rowidx[..];
        let (a_values, a_diagonal) = self.a_values.split_at(a_rowidx.len());
        let l_rowidx = &self.l_rowidx[..];
        let l_values = &mut self.l_values[..];
        let (row_ptr, row_cols, row_slots, row_starts) = (
            &self.row_ptr[..],
            &self.row_cols[..],
            &self.row_slots[..],
            &self.row_starts[..],
        );
        let d = &mut self.d[..];
        let d_inv = &mut self.d_inv[..];
        let y = &mut self.y_values[..];
        y.iter_mut().for_each(|v| *v = 0.0);
        for (k, &diagonal) in a_diagonal.iter().enumerate().take(n) {
            // Scatter column k of A into y (the diagonal into d_k).
            let mut dk = 0.0 + diagonal;
            let range = a_colptr[k]..a_colptr[k + 1];
            for (&b, &v) in a_rowidx[range.clone()].iter().zip(&a_values[range]) {
                y[b] += v;
            }
            // Sparse triangular solve for row k of L, along its known
            // structure.
            let row = row_ptr[k]..row_ptr[k + 1];
            let entries = row_cols[row.clone()]
                .iter()
                .zip(&row_slots[row.clone()])
                .zip(&row_starts[row]);
            for ((&c, &slot), &start) in entries {
                let y_c = y[c];
                y[c] = 0.0;
                for (&r, &l) in l_rowidx[start..slot].iter().zip(&l_values[start..slot]) {
                    y[r] -= l * y_c;
                }
                let l = y_c * d_inv[c];
                l_values[slot] = l;
                dk -= y_c * l;
            }
            d[k] = dk;
            // |d_k| ≤ tol · max_j |K_kj|, with the row maximum only taken
            // when |d_k| is that small against the largest entry (the same
            // test: the row maximum is at most the largest entry).
            let tol = self.zero_pivot_tolerance;
            let small = dk.abs() <= tol * self.largest && {
                let row = self.pivot_slots_ptr[k]..self.pivot_slots_ptr[k + 1];
                let row_max = self.pivot_slots[row]
                    .iter()
                    .fold(0.0f64, |m, &slot| max_abs(m, self.a_values[slot]));
                dk.abs() <= tol * row_max
            };
            if small || dk == 0.0 || !dk.is_finite() {
                inertia.zero += 1;
                self.zero_pivot_node = Some(self.perm[k]);
                return inertia;
            }
            if dk > 0.0 {
                inertia.positive += 1;
            } else {
                inertia.negative += 1;
            }
            d_inv[k] = 1.0 / dk;
        }
        inertia
    }
}

impl SimplicialLdlt {
    /// The pivot order: `permutation()[k]` is the original index of pivot
    /// `k` (valid after [`SymmetricFactor::analyse`]).
    pub fn permutation(&self) -> &[usize] {
        &self.perm
    }

    /// Solves `(P K Pᵀ) z = c` in place for `c` given in pivot order
    /// (`c[k]` belongs to original index `permutation()[k]`): the
    /// triangular solves of [`SymmetricFactor::solve_in_place`] without its
    /// two permutations, for callers that keep their vectors in pivot order.
    ///
    /// # Errors
    /// Wrong length, or no usable factorisation.
    pub fn solve_permuted_in_place(&self, x: &mut [f64]) -> Result<(), LinSolveError> {
        self.check_solvable(x.len())?;
        self.solve_pivot_order(x);
        Ok(())
    }

    fn check_solvable(&self, len: usize) -> Result<(), LinSolveError> {
        if !self.factored {
            return Err(LinSolveError::NotFactored("no non-singular factorisation"));
        }
        if len != self.n {
            return Err(LinSolveError::WrongLength {
                expected: self.n,
                got: len,
            });
        }
        Ok(())
    }

    /// `L D Lᵀ z = x` in place, `x` in pivot order (length checked).
    fn solve_pivot_order(&self, x: &mut [f64]) {
        // Local slices: the column loops then keep their pointers in
        // registers instead of reloading them through `self`.
        let (colptr, rowidx, values) = (&self.l_colptr[..], &self.l_rowidx[..], &self.l_values[..]);
        // Forward, column after column as one loop over the entries: the
        // entries of column c come after those of every earlier column, so
        // x[c] is final when they are reached (the same arithmetic, in the
        // same order, as a loop per column).
        let entries = rowidx.iter().zip(&self.l_colidx).zip(values);
        for ((&r, &c), &l) in entries {
            let xc = x[c];
            x[r] -= l * xc;
        }
        for (xi, di) in x.iter_mut().zip(&self.d_inv) {
            *xi *= di;
        }
        for i in (0..self.n).rev() {
            let mut xi = x[i];
            let range = colptr[i]..colptr[i + 1];
            for (&r, &l) in rowidx[range.clone()].iter().zip(&values[range]) {
                xi -= l * x[r];
            }
            x[i] = xi;
        }
    }
}

impl SymmetricFactor for SimplicialLdlt {
    fn analyse(&mut self, pattern: &SymmetricPattern) -> Result<(), LinSolveError> {
        pattern.validate()?;
        self.analysed = false;
        self.factored = false;
        self.n = pattern.dim;
        if self.zero_pivot_tolerance <= 0.0 {
            self.zero_pivot_tolerance = 1e-13;
        }
        self.classes.resize(self.n, NodeClass::Primal);
        let amd = amd_order(pattern)?;
        self.perm = block_respecting_order(&amd, &pattern.adjacency(), &self.classes);
        self.iperm = vec![0; self.n];
        for (k, &v) in self.perm.iter().enumerate() {
            self.iperm[v] = k;
        }
        self.build_permuted(pattern);
        self.symbolic();
        self.analysed = true;
        Ok(())
    }

    fn factor(&mut self, values: &[f64]) -> Result<Inertia, LinSolveError> {
        if !self.analysed {
            return Err(LinSolveError::NotFactored("factor called before analyse"));
        }
        if values.len() != self.entry_slot.len() {
            return Err(LinSolveError::WrongLength {
                expected: self.entry_slot.len(),
                got: values.len(),
            });
        }
        self.factored = false;
        self.zero_pivot_node = None;
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(LinSolveError::NonFinite(k));
        }
        let mut largest = 0.0f64;
        for (&v, &slot) in values.iter().zip(&self.entry_slot) {
            self.a_values[slot] = v;
            largest = max_abs(largest, v);
        }
        self.largest = largest;
        let inertia = self.numeric();
        self.factored = inertia.zero == 0;
        Ok(inertia)
    }

    fn solve_in_place(&self, rhs: &mut [f64]) -> Result<(), LinSolveError> {
        self.check_solvable(rhs.len())?;
        let mut scratch = self.scratch.borrow_mut();
        let x = scratch.as_mut_slice();
        for (xk, &p) in x.iter_mut().zip(&self.perm) {
            *xk = rhs[p];
        }
        self.solve_pivot_order(x);
        for (&xk, &p) in x.iter().zip(&self.perm) {
            rhs[p] = xk;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kkt_example() -> (SymmetricPattern, Vec<f64>) {
        // [ 4 1 | 1 ]
        // [ 1 3 | 1 ]
        // [ 1 1 | 0 ]   one constraint: inertia (2, 1, 0)
        let pattern = SymmetricPattern {
            dim: 3,
            rows: vec![0, 1, 1, 2, 2, 2],
            cols: vec![0, 0, 1, 0, 1, 2],
        };
        (pattern, vec![4.0, 1.0, 3.0, 1.0, 1.0, 0.0])
    }

    #[test]
    fn solves_an_indefinite_kkt_system_and_reads_inertia() {
        let (pattern, values) = kkt_example();
        let mut f = SimplicialLdlt::new();
        f.set_node_classes(vec![NodeClass::Primal, NodeClass::Primal, NodeClass::Dual]);
        f.analyse(&pattern).unwrap();
        let inertia = f.factor(&values).unwrap();
        assert!(inertia.is(2, 1), "{inertia:?}");
        let x_true = [1.0, -2.0, 0.5];
        let mut b = vec![0.0; 3];
        pattern.symmetric_matvec(&values, &x_true, &mut b);
        f.solve_in_place(&mut b).unwrap();
        for (a, e) in b.iter().zip(x_true) {
            assert!((a - e).abs() < 1e-12);
        }
    }

    #[test]
    fn zero_pivot_is_reported_as_singular() {
        let pattern = SymmetricPattern {
            dim: 2,
            rows: vec![0, 1],
            cols: vec![0, 1],
        };
        let mut f = SimplicialLdlt::new();
        f.analyse(&pattern).unwrap();
        let inertia = f.factor(&[1.0, 0.0]).unwrap();
        assert_eq!(inertia.zero, 1);
        assert!(f.solve_in_place(&mut [1.0, 1.0]).is_err());
    }

    #[test]
    fn pivot_order_solve_matches_the_permuted_solve() {
        let (pattern, values) = kkt_example();
        let mut f = SimplicialLdlt::new();
        f.analyse(&pattern).unwrap();
        f.factor(&values).unwrap();
        let b = [0.3, -1.0, 2.0];
        let mut x = b;
        f.solve_in_place(&mut x).unwrap();
        let perm = f.permutation().to_vec();
        let mut z: Vec<f64> = perm.iter().map(|&p| b[p]).collect();
        f.solve_permuted_in_place(&mut z).unwrap();
        for (k, &p) in perm.iter().enumerate() {
            assert_eq!(z[k].to_bits(), x[p].to_bits());
        }
        assert!(f.solve_permuted_in_place(&mut [0.0; 2]).is_err());
    }

    #[test]
    fn zero_pivot_test_is_relative_to_the_pivot_row() {
        // A pivot far below the largest entry but not below its own row is
        // not zero; one below its own row's scale is.
        let pattern = SymmetricPattern {
            dim: 3,
            rows: vec![0, 1, 2, 2],
            cols: vec![0, 1, 2, 1],
        };
        let mut f = SimplicialLdlt::new();
        f.analyse(&pattern).unwrap();
        let inertia = f.factor(&[1e12, 1e-6, 4e-6, 1e-6]).unwrap();
        assert!(inertia.is(3, 0), "{inertia:?}");
        let inertia = f.factor(&[1e12, 1.0, 1.0 + 1e-15, 1.0]).unwrap();
        assert_eq!(inertia.zero, 1, "{inertia:?}");
        assert_eq!(f.zero_pivot_node().map(|n| n >= 1), Some(true));
    }

    #[test]
    fn rejects_bad_input() {
        let bad = SymmetricPattern {
            dim: 2,
            rows: vec![0, 2],
            cols: vec![0, 1],
        };
        assert!(SimplicialLdlt::new().analyse(&bad).is_err());
        let (pattern, _) = kkt_example();
        let mut f = SimplicialLdlt::new();
        f.analyse(&pattern).unwrap();
        assert!(f.factor(&[1.0; 5]).is_err());
        assert!(f.factor(&[f64::NAN, 0.0, 1.0, 1.0, 1.0, 1.0]).is_err());
    }
}
