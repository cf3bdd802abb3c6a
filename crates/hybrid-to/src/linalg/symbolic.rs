//! Symbolic steps shared by the factorisations: the permuted upper
//! triangle with the map from input entries to its slots, and the
//! elimination tree with the column counts of `L`.

use super::SymmetricPattern;

/// Marks "no parent" in an elimination tree.
pub(crate) const NONE: usize = usize::MAX;

/// The upper triangle of `P K Pᵀ` in compressed columns (row indices of a
/// column unsorted, duplicates impossible for a validated pattern).
#[derive(Debug, Clone, Default)]
pub(crate) struct PermutedUpper {
    /// Column pointers (`n + 1`).
    pub colptr: Vec<usize>,
    /// Row index of each slot (`≤` its column).
    pub rowidx: Vec<usize>,
    /// Slot of each input entry.
    pub entry_slot: Vec<usize>,
}

impl PermutedUpper {
    /// Permutes a validated `pattern` by `iperm` (`iperm[v]` = position of
    /// original node `v`).
    pub fn new(pattern: &SymmetricPattern, iperm: &[usize]) -> Self {
        let n = pattern.dim;
        let mut count = vec![0usize; n + 1];
        let mut targets = Vec::with_capacity(pattern.nnz());
        for (&r, &c) in pattern.rows.iter().zip(&pattern.cols) {
            let (i, j) = (iperm[r], iperm[c]);
            let (row, col) = (i.min(j), i.max(j));
            count[col + 1] += 1;
            targets.push((row, col));
        }
        for j in 0..n {
            count[j + 1] += count[j];
        }
        let colptr = count.clone();
        let mut rowidx = vec![0; pattern.nnz()];
        let mut entry_slot = vec![0; pattern.nnz()];
        let mut next = count;
        for (k, &(row, col)) in targets.iter().enumerate() {
            let slot = next[col];
            next[col] += 1;
            rowidx[slot] = row;
            entry_slot[k] = slot;
        }
        Self {
            colptr,
            rowidx,
            entry_slot,
        }
    }

    /// Matrix dimension.
    pub fn dim(&self) -> usize {
        self.colptr.len().saturating_sub(1)
    }

    /// Elimination tree (`parent[j]`, [`NONE`] at roots) and the number of
    /// entries below the diagonal in each column of `L` (QDLDL's `etree`).
    pub fn elimination_tree(&self) -> (Vec<usize>, Vec<usize>) {
        let n = self.dim();
        let mut work = vec![NONE; n];
        let mut counts = vec![0usize; n];
        let mut parent = vec![NONE; n];
        for j in 0..n {
            work[j] = j;
            for &row in &self.rowidx[self.colptr[j]..self.colptr[j + 1]] {
                let mut i = row;
                if i == j {
                    continue;
                }
                while work[i] != j {
                    if parent[i] == NONE {
                        parent[i] = j;
                    }
                    counts[i] += 1;
                    work[i] = j;
                    i = parent[i];
                    if i == NONE {
                        break;
                    }
                }
            }
        }
        (parent, counts)
    }
}
