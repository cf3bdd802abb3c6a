//! Symmetric sparsity patterns given as triplets of one triangle.

use super::LinSolveError;

/// A symmetric `dim × dim` pattern: entry `k` is `(rows[k], cols[k])`, one
/// triangle only (either; `(i, j)` and `(j, i)` name the same entry and must
/// not both appear). Values passed to a factor follow this entry order.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SymmetricPattern {
    /// Matrix dimension.
    pub dim: usize,
    /// Row index of each entry.
    pub rows: Vec<usize>,
    /// Column index of each entry.
    pub cols: Vec<usize>,
}

impl SymmetricPattern {
    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.rows.len()
    }

    /// Checks sizes and index ranges, and that no entry appears twice.
    ///
    /// # Errors
    /// [`LinSolveError::InvalidPattern`] describing the first problem.
    pub fn validate(&self) -> Result<(), LinSolveError> {
        if self.rows.len() != self.cols.len() {
            return Err(LinSolveError::InvalidPattern(format!(
                "{} row indices but {} column indices",
                self.rows.len(),
                self.cols.len()
            )));
        }
        let mut seen = std::collections::HashSet::with_capacity(self.rows.len());
        for (k, (&r, &c)) in self.rows.iter().zip(&self.cols).enumerate() {
            if r >= self.dim || c >= self.dim {
                return Err(LinSolveError::InvalidPattern(format!(
                    "entry {k} at ({r}, {c}) outside a {0}x{0} matrix",
                    self.dim
                )));
            }
            if !seen.insert((r.max(c), r.min(c))) {
                return Err(LinSolveError::InvalidPattern(format!(
                    "entry {k} at ({r}, {c}) appears twice"
                )));
            }
        }
        Ok(())
    }

    /// Adjacency lists of the off-diagonal graph (both directions).
    pub(crate) fn adjacency(&self) -> Vec<Vec<usize>> {
        let mut adj = vec![Vec::new(); self.dim];
        for (&r, &c) in self.rows.iter().zip(&self.cols) {
            if r != c {
                if let Some(list) = adj.get_mut(r) {
                    list.push(c);
                }
                if let Some(list) = adj.get_mut(c) {
                    list.push(r);
                }
            }
        }
        adj
    }

    /// `y = K x` for the symmetric matrix with these entries and `values`.
    /// Out-of-range data is ignored (callers validate first).
    pub fn symmetric_matvec(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for ((&r, &c), &v) in self.rows.iter().zip(&self.cols).zip(values) {
            let (Some(&xc), Some(&xr)) = (x.get(c), x.get(r)) else {
                continue;
            };
            if let Some(yr) = y.get_mut(r) {
                *yr += v * xc;
            }
            if r != c {
                if let Some(yc) = y.get_mut(c) {
                    *yc += v * xr;
                }
            }
        }
    }
}
