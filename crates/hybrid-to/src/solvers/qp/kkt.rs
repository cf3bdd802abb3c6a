//! The KKT matrix of the active-set QP: one symmetric pattern for every
//! working set, and the map from QP data to its entries.
//!
//! Order of the unknowns: `d` (`n`), one multiplier per constraint row
//! (`m`), one per bounded variable (`nb`). Entries (lower triangle): the
//! diagonal of `H` (always present, it carries `δ_w`), the off-diagonal
//! entries of `H`, the constraint rows' Jacobian entries and pivots, and
//! each bound row's unit entry and pivot.

use crate::linalg::SymmetricPattern;
use crate::nlp::SparsityPattern;

/// Where the QP data go in the KKT value array.
#[derive(Debug, Clone)]
pub(crate) struct KktLayout {
    pub(crate) n: usize,
    pub(crate) m: usize,
    /// Variables with a bound row, in row order.
    pub(crate) bounded: Vec<usize>,
    /// Bound row of each variable (`usize::MAX`: none).
    pub(crate) bound_row_of: Vec<usize>,
    pub(crate) pattern: SymmetricPattern,
    /// KKT entry of each Hessian entry (diagonal ones share the diagonal slot).
    pub(crate) hessian_slot: Vec<usize>,
    /// KKT entry of each constraint-Jacobian entry.
    pub(crate) jacobian_slot: Vec<usize>,
    /// Constraint row of each Jacobian entry.
    pub(crate) jacobian_row: Vec<usize>,
    /// Column of each Jacobian entry.
    pub(crate) jacobian_col: Vec<usize>,
    /// Pivot entry of each row (constraints, then bounds).
    pub(crate) pivot_slot: Vec<usize>,
    /// Unit entry of each bound row.
    pub(crate) bound_slot: Vec<usize>,
}

impl KktLayout {
    /// Lays out the pattern; `has_bound[j]` says whether variable `j` gets a
    /// bound row. Errors name the first inconsistency.
    pub(crate) fn new(
        n: usize,
        m: usize,
        hessian: &SparsityPattern,
        constraints: &SparsityPattern,
        has_bound: &[bool],
    ) -> Result<Self, String> {
        if hessian.nrows != n || hessian.ncols != n || hessian.rows.len() != hessian.cols.len() {
            return Err(format!(
                "Hessian pattern must be {n}x{n} with matching triplets"
            ));
        }
        if constraints.nrows != m
            || constraints.ncols != n
            || constraints.rows.len() != constraints.cols.len()
        {
            return Err(format!(
                "constraint pattern must be {m}x{n} with matching triplets"
            ));
        }
        if has_bound.len() != n {
            return Err(format!("{} bound flags for {n} variables", has_bound.len()));
        }
        let bounded: Vec<usize> = (0..n).filter(|&j| has_bound[j]).collect();
        let mut bound_row_of = vec![usize::MAX; n];
        for (k, &j) in bounded.iter().enumerate() {
            bound_row_of[j] = k;
        }
        let nb = bounded.len();
        let dim = n + m + nb;
        let mut rows: Vec<usize> = (0..n).collect();
        let mut cols: Vec<usize> = (0..n).collect();
        let mut hessian_slot = Vec::with_capacity(hessian.rows.len());
        for (k, (&r, &c)) in hessian.rows.iter().zip(&hessian.cols).enumerate() {
            if r >= n || c >= n || r < c {
                return Err(format!(
                    "Hessian entry {k} at ({r}, {c}) is out of range or not in the lower triangle"
                ));
            }
            if r == c {
                hessian_slot.push(r);
            } else {
                hessian_slot.push(rows.len());
                rows.push(r);
                cols.push(c);
            }
        }
        let mut jacobian_slot = Vec::with_capacity(constraints.rows.len());
        for (k, (&r, &c)) in constraints.rows.iter().zip(&constraints.cols).enumerate() {
            if r >= m || c >= n {
                return Err(format!(
                    "constraint entry {k} at ({r}, {c}) is out of range"
                ));
            }
            jacobian_slot.push(rows.len());
            rows.push(n + r);
            cols.push(c);
        }
        let mut pivot_slot = Vec::with_capacity(m + nb);
        for i in 0..m + nb {
            pivot_slot.push(rows.len());
            rows.push(n + i);
            cols.push(n + i);
        }
        let mut bound_slot = Vec::with_capacity(nb);
        for (k, &j) in bounded.iter().enumerate() {
            bound_slot.push(rows.len());
            rows.push(n + m + k);
            cols.push(j);
        }
        let pattern = SymmetricPattern { dim, rows, cols };
        pattern.validate().map_err(|e| e.to_string())?;
        Ok(Self {
            n,
            m,
            bounded,
            bound_row_of,
            pattern,
            hessian_slot,
            jacobian_slot,
            jacobian_row: constraints.rows.clone(),
            jacobian_col: constraints.cols.clone(),
            pivot_slot,
            bound_slot,
        })
    }

    /// Number of rows (constraints and bounds).
    pub(crate) fn rows(&self) -> usize {
        self.m + self.bounded.len()
    }

    /// Dimension of the KKT matrix.
    pub(crate) fn dim(&self) -> usize {
        self.pattern.dim
    }

    /// Writes the KKT values for the working set (`active[r]`): the
    /// factorised matrix into `values` (working pivots `−δ_c`) and the
    /// unregularised one into `exact` (working pivots `0`).
    pub(crate) fn fill(&self, input: &FillInput<'_>, values: &mut [f64], exact: &mut [f64]) {
        values.iter_mut().for_each(|v| *v = 0.0);
        for v in &mut values[..self.n] {
            *v = input.hessian_shift;
        }
        for (&slot, &h) in self.hessian_slot.iter().zip(input.hessian) {
            values[slot] += h;
        }
        for ((&slot, &row), &a) in self
            .jacobian_slot
            .iter()
            .zip(&self.jacobian_row)
            .zip(input.jacobian)
        {
            values[slot] = if input.active[row] { a } else { 0.0 };
        }
        for (k, &slot) in self.bound_slot.iter().enumerate() {
            values[slot] = if input.active[self.m + k] { 1.0 } else { 0.0 };
        }
        exact.copy_from_slice(values);
        for v in &mut values[..self.n] {
            *v += input.static_regularization;
        }
        // Each working row's pivot regularisation scales with its largest
        // entry (bound rows: 1), so that the factor's relative zero-pivot
        // test does not take a dependent row's `−δ_c` for zero.
        for &slot in &self.pivot_slot {
            values[slot] = 1.0;
        }
        for (&row, &a) in self.jacobian_row.iter().zip(input.jacobian) {
            let slot = self.pivot_slot[row];
            values[slot] = values[slot].max(a.abs());
        }
        for (r, &slot) in self.pivot_slot.iter().enumerate() {
            if input.active[r] {
                values[slot] *= -input.constraint_regularization;
                exact[slot] = 0.0;
            } else {
                values[slot] = -1.0;
                exact[slot] = -1.0;
            }
        }
    }
}

/// What [`KktLayout::fill`] reads.
pub(crate) struct FillInput<'a> {
    pub(crate) hessian: &'a [f64],
    pub(crate) jacobian: &'a [f64],
    pub(crate) active: &'a [bool],
    pub(crate) hessian_shift: f64,
    pub(crate) constraint_regularization: f64,
    /// Added to the factorised Hessian diagonal only.
    pub(crate) static_regularization: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_merges_the_hessian_diagonal_and_rejects_bad_entries() {
        let h = SparsityPattern {
            nrows: 2,
            ncols: 2,
            rows: vec![0, 1, 1],
            cols: vec![0, 0, 1],
        };
        let a = SparsityPattern {
            nrows: 1,
            ncols: 2,
            rows: vec![0, 0],
            cols: vec![0, 1],
        };
        let layout = KktLayout::new(2, 1, &h, &a, &[false, true]).expect("layout");
        assert_eq!(layout.dim(), 4);
        assert_eq!(layout.hessian_slot, vec![0, 2, 1]);
        assert_eq!(layout.rows(), 2);
        let mut upper = h.clone();
        upper.rows = vec![0, 0, 1];
        upper.cols = vec![0, 1, 1];
        assert!(KktLayout::new(2, 1, &upper, &a, &[false, true]).is_err());
        let mut repeated = a.clone();
        repeated.cols = vec![1, 1];
        assert!(KktLayout::new(2, 1, &h, &repeated, &[false, true]).is_err());
    }
}
