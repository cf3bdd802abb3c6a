//! Pairs of nodes that are pivoted together, and the fill-reducing order
//! that keeps each pair adjacent.
//!
//! A node whose diagonal is (numerically) zero, such as a constraint row or
//! a variable that enters only linearly, cannot be a 1×1 pivot before fill
//! has reached it. Pairing it with a neighbour (preferably another small
//! diagonal, e.g. a linear variable with a constraint it appears in) and
//! ordering the pair as one node of the compressed graph puts both in one
//! supernode, where Bunch–Kaufman pivoting can take the stable 2×2 pivot
//! `[d_x a; a d_c]` (`det ≈ −a² < 0`, one eigenvalue of each sign). This is
//! the compressed-graph ordering of Duff & Pralet (2005) restricted to the
//! pairs a KKT matrix needs.

use super::ordering::amd_order;
use super::{LinSolveError, SymmetricPattern};

/// Nodes whose diagonal is small: `|K_vv| ≤ threshold · max_j |K_vj|`.
pub(crate) fn small_diagonals(
    pattern: &SymmetricPattern,
    values: &[f64],
    threshold: f64,
) -> Vec<bool> {
    let n = pattern.dim;
    let mut diag = vec![0.0f64; n];
    let mut row_max = vec![0.0f64; n];
    for ((&r, &c), &v) in pattern.rows.iter().zip(&pattern.cols).zip(values) {
        if r >= n || c >= n {
            continue;
        }
        row_max[r] = row_max[r].max(v.abs());
        row_max[c] = row_max[c].max(v.abs());
        if r == c {
            diag[r] = v.abs();
        }
    }
    (0..n).map(|v| diag[v] <= threshold * row_max[v]).collect()
}

/// Groups of nodes to be pivoted together, for the nodes marked in
/// `needs_partner`: a greedy maximum-weight matching, first pairs of two
/// marked nodes (e.g. a linear variable and a constraint), then marked
/// nodes with any free neighbour, each pass taking the largest `|K_uv|`
/// first; a marked node left over joins the group of its largest
/// neighbour. Every node is in exactly one group.
pub(crate) fn pivot_groups(
    pattern: &SymmetricPattern,
    values: &[f64],
    needs_partner: &[bool],
) -> Vec<Vec<usize>> {
    let n = pattern.dim;
    let marked = |v: usize| needs_partner.get(v).copied().unwrap_or(false);
    let mut edges: Vec<(f64, usize, usize)> = pattern
        .rows
        .iter()
        .zip(&pattern.cols)
        .zip(values)
        .filter(|((&r, &c), &v)| r != c && r < n && c < n && v != 0.0 && (marked(r) || marked(c)))
        .map(|((&r, &c), &v)| (v.abs(), r, c))
        .collect();
    edges.sort_by(|x, y| y.0.total_cmp(&x.0));
    let mut partner: Vec<Option<usize>> = vec![None; n];
    for both_marked in [true, false] {
        for &(_, r, c) in &edges {
            if partner[r].is_some() || partner[c].is_some() {
                continue;
            }
            let take = if both_marked {
                marked(r) && marked(c)
            } else {
                marked(r) || marked(c)
            };
            if take {
                partner[r] = Some(c);
                partner[c] = Some(r);
            }
        }
    }
    // Leftover marked nodes attach to their largest neighbour that is not
    // itself left over (edges are sorted, so the first edge met is the
    // largest).
    let leftover: Vec<bool> = (0..n).map(|v| marked(v) && partner[v].is_none()).collect();
    let mut attach: Vec<Option<usize>> = vec![None; n];
    for &(_, r, c) in &edges {
        for (v, u) in [(r, c), (c, r)] {
            if leftover[v] && !leftover[u] && attach[v].is_none() {
                attach[v] = Some(u);
            }
        }
    }
    let mut group = vec![usize::MAX; n];
    let mut groups: Vec<Vec<usize>> = Vec::with_capacity(n);
    for v in 0..n {
        if group[v] != usize::MAX || attach[v].is_some() {
            continue;
        }
        group[v] = groups.len();
        let mut members = vec![v];
        if let Some(u) = partner[v] {
            group[u] = groups.len();
            members.push(u);
        }
        groups.push(members);
    }
    for v in 0..n {
        if let Some(u) = attach[v] {
            let g = group[u];
            if let Some(members) = groups.get_mut(g) {
                members.push(v);
                group[v] = g;
            }
        }
    }
    groups
}

/// AMD order of the graph in which every group is one node; the members of
/// a group come out adjacent (`perm[k]` = original index of pivot `k`).
///
/// # Errors
/// [`LinSolveError::Ordering`] if AMD fails.
pub(crate) fn grouped_amd_order(
    pattern: &SymmetricPattern,
    groups: &[Vec<usize>],
) -> Result<Vec<usize>, LinSolveError> {
    let n = pattern.dim;
    let mut group = vec![0usize; n];
    for (g, members) in groups.iter().enumerate() {
        for &v in members {
            if let Some(slot) = group.get_mut(v) {
                *slot = g;
            }
        }
    }
    let ng = groups.len();
    let mut edges: Vec<(usize, usize)> = pattern
        .rows
        .iter()
        .zip(&pattern.cols)
        .filter_map(|(&r, &c)| {
            let (gr, gc) = (*group.get(r)?, *group.get(c)?);
            (gr != gc).then_some((gr.max(gc), gr.min(gc)))
        })
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let mut compressed = SymmetricPattern {
        dim: ng,
        rows: (0..ng).collect(),
        cols: (0..ng).collect(),
    };
    for (r, c) in edges {
        compressed.rows.push(r);
        compressed.cols.push(c);
    }
    let order = amd_order(&compressed)?;
    let mut perm = Vec::with_capacity(n);
    for g in order {
        if let Some(members) = groups.get(g) {
            perm.extend_from_slice(members);
        }
    }
    let mut seen = vec![false; n];
    for &v in &perm {
        match seen.get_mut(v) {
            Some(s) if !*s => *s = true,
            _ => return Err(LinSolveError::Ordering("pivot groups overlap".to_owned())),
        }
    }
    if perm.len() != n {
        return Err(LinSolveError::Ordering(
            "pivot groups miss a node".to_owned(),
        ));
    }
    Ok(perm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_diagonals_pair_with_their_largest_neighbour() {
        // x0 (H = 2), x1 linear (0), c2 = x0 + 3 x1 (0 diagonal).
        let pattern = SymmetricPattern {
            dim: 3,
            rows: vec![0, 1, 2, 2, 2],
            cols: vec![0, 1, 2, 0, 1],
        };
        let values = [2.0, 0.0, 0.0, 1.0, 3.0];
        let small = small_diagonals(&pattern, &values, 1e-8);
        assert_eq!(small, vec![false, true, true]);
        let groups = pivot_groups(&pattern, &values, &small);
        assert_eq!(groups, vec![vec![0], vec![1, 2]]);
        let perm = grouped_amd_order(&pattern, &groups).unwrap();
        let pos = |v: usize| perm.iter().position(|&p| p == v).unwrap();
        assert_eq!(pos(1).abs_diff(pos(2)), 1);
    }
}
