//! Fill-reducing orderings for KKT matrices.
//!
//! AMD (faer's implementation) minimises fill but knows nothing about the
//! two blocks of a KKT matrix. A factorisation with 1×1 pivots needs each
//! dual node (a constraint row, zero or `−δ_c` on the diagonal) to be
//! eliminated after the primal nodes it couples to, so that its pivot is a
//! Schur complement `−A H⁻¹ Aᵀ` rather than zero. [`block_respecting_order`]
//! keeps the AMD order but postpones each dual node until all its primal
//! neighbours are eliminated, and each *deferred* primal node (one whose
//! diagonal turned out zero, e.g. a variable that enters only linearly)
//! until all its dual neighbours are.

use super::{LinSolveError, SymmetricPattern};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::amd;
use faer::sparse::SymbolicSparseColMatRef;

/// Role of a node of the KKT graph in the elimination order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NodeClass {
    /// A primal node: eliminated in AMD order.
    #[default]
    Primal,
    /// A dual (constraint) node: after all its [`NodeClass::Primal`] neighbours.
    Dual,
    /// A primal node with a (numerically) zero diagonal: after all its
    /// [`NodeClass::Dual`] neighbours.
    DeferredPrimal,
}

/// AMD order of `pattern` (`perm[k]` = original index of the k-th pivot).
///
/// # Errors
/// [`LinSolveError::Ordering`] if faer's AMD fails (index overflow).
pub fn amd_order(pattern: &SymmetricPattern) -> Result<Vec<usize>, LinSolveError> {
    let n = pattern.dim;
    if n == 0 {
        return Ok(Vec::new());
    }
    // Upper-triangular CSC of the pattern, sorted, no duplicates.
    let mut cols: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (&r, &c) in pattern.rows.iter().zip(&pattern.cols) {
        let (i, j) = (r.min(c), r.max(c));
        if let Some(col) = cols.get_mut(j) {
            col.push(i);
        }
    }
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0usize);
    for col in &mut cols {
        col.sort_unstable();
        col.dedup();
        row_idx.extend_from_slice(col);
        col_ptr.push(row_idx.len());
    }
    let symbolic = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
    let mut perm = vec![0usize; n];
    let mut perm_inv = vec![0usize; n];
    let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(n, row_idx.len()))
        .map_err(|e| LinSolveError::Ordering(format!("{e:?}")))?;
    amd::order(
        &mut perm,
        &mut perm_inv,
        symbolic,
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .map_err(|e| LinSolveError::Ordering(format!("{e:?}")))?;
    Ok(perm)
}

/// Reorders `base` (a permutation) so that dual nodes follow their primal
/// neighbours and deferred primal nodes follow their dual neighbours,
/// otherwise keeping `base`'s relative order.
pub fn block_respecting_order(
    base: &[usize],
    adjacency: &[Vec<usize>],
    classes: &[NodeClass],
) -> Vec<usize> {
    let n = base.len();
    let class = |v: usize| classes.get(v).copied().unwrap_or_default();
    let is_prerequisite = |before: NodeClass, after: NodeClass| {
        matches!(
            (before, after),
            (NodeClass::Primal, NodeClass::Dual) | (NodeClass::Dual, NodeClass::DeferredPrimal)
        )
    };
    let mut remaining = vec![0usize; n];
    for (v, rem) in remaining.iter_mut().enumerate() {
        if let Some(nbs) = adjacency.get(v) {
            *rem = nbs
                .iter()
                .filter(|&&u| is_prerequisite(class(u), class(v)))
                .count();
        }
    }
    let mut waiting = vec![false; n];
    let mut emitted = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut stack = Vec::new();
    for &v in base {
        if v >= n || emitted[v] {
            continue;
        }
        if remaining[v] > 0 {
            waiting[v] = true;
            continue;
        }
        stack.push(v);
        while let Some(p) = stack.pop() {
            if emitted[p] {
                continue;
            }
            emitted[p] = true;
            order.push(p);
            for &u in adjacency.get(p).map(Vec::as_slice).unwrap_or(&[]) {
                if u < n && is_prerequisite(class(p), class(u)) {
                    remaining[u] = remaining[u].saturating_sub(1);
                    if remaining[u] == 0 && waiting[u] && !emitted[u] {
                        stack.push(u);
                    }
                }
            }
        }
    }
    // Anything left (cannot happen for a valid permutation) goes last.
    for v in 0..n {
        if !emitted[v] {
            order.push(v);
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_nodes_follow_their_primal_neighbours() {
        // Arrow: node 0 (dual) couples to 1, 2, 3 (primal).
        let adjacency = vec![vec![1, 2, 3], vec![0], vec![0], vec![0]];
        let classes = [
            NodeClass::Dual,
            NodeClass::Primal,
            NodeClass::Primal,
            NodeClass::Primal,
        ];
        let order = block_respecting_order(&[0, 1, 2, 3], &adjacency, &classes);
        assert_eq!(order, vec![1, 2, 3, 0]);
    }

    #[test]
    fn amd_gives_a_permutation() {
        let pattern = SymmetricPattern {
            dim: 4,
            rows: vec![0, 1, 2, 3, 1, 2, 3],
            cols: vec![0, 1, 2, 3, 0, 0, 0],
        };
        let mut perm = amd_order(&pattern).unwrap();
        perm.sort_unstable();
        assert_eq!(perm, vec![0, 1, 2, 3]);
    }
}
