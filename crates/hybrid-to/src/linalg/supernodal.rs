//! Supernodal left-looking `L D Lᵀ` with Bunch–Kaufman pivoting inside each
//! supernode, on a fill-reducing order that keeps zero-diagonal nodes next
//! to a partner (see [`super::pairing`]).

use super::pairing::{grouped_amd_order, pivot_groups, small_diagonals};
use super::panel::{factor_panel, PanelOut, PanelResult, Pivot};
use super::symbolic::{PermutedUpper, NONE};
use super::{Inertia, LinSolveError, SymmetricFactor, SymmetricPattern};
use std::cell::RefCell;

/// Settings of [`SupernodalLdlt`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct SupernodalSettings {
    /// Relative zero-pivot threshold: a pivot candidate block whose largest
    /// entry is `≤ tol · max_j |K_kj|` is zero. Default `1e-13`.
    pub zero_pivot_tolerance: f64,
    /// A node whose diagonal is `≤ pair_threshold · max_j |K_kj|` (at the
    /// first factorisation after an analysis) is ordered next to a partner
    /// so that a 2×2 pivot is available. Default `1e-6`.
    pub pair_threshold: f64,
    /// Relaxed supernodes: a column joins its parent's supernode when the
    /// explicit zeros this adds stay below `relax_zeros` entries or below
    /// `relax_fraction` of the supernode's entries. Defaults 16 and 0.25.
    pub relax_zeros: usize,
    /// See [`Self::relax_zeros`].
    pub relax_fraction: f64,
    /// Widest supernode (columns). Default 96.
    pub max_width: usize,
}

impl Default for SupernodalSettings {
    fn default() -> Self {
        Self {
            zero_pivot_tolerance: 1e-13,
            pair_threshold: 1e-6,
            relax_zeros: 16,
            relax_fraction: 0.25,
            max_width: 96,
        }
    }
}

impl SupernodalSettings {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`LinSolveError::InvalidSettings`] naming the first bad field.
    pub fn validate(&self) -> Result<(), LinSolveError> {
        let finite_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !(self.zero_pivot_tolerance.is_finite() && self.zero_pivot_tolerance > 0.0) {
            return Err(LinSolveError::InvalidSettings("zero_pivot_tolerance"));
        }
        if !finite_nonneg(self.pair_threshold) {
            return Err(LinSolveError::InvalidSettings("pair_threshold"));
        }
        if !finite_nonneg(self.relax_fraction) || self.relax_fraction >= 1.0 {
            return Err(LinSolveError::InvalidSettings("relax_fraction"));
        }
        if self.max_width == 0 {
            return Err(LinSolveError::InvalidSettings("max_width"));
        }
        Ok(())
    }
}

/// Rounds of grouping the nodes that could not be moved next to a partner.
const MAX_ORDER_ROUNDS: usize = 4;
/// Zero pivots repaired by re-ordering within one factorisation.
const MAX_REPAIRS: usize = 4;
/// Zero pivots repaired by re-ordering between two analyses.
const MAX_REPAIRS_PER_ANALYSIS: usize = 16;

/// One descendant's contribution to a supernode: rows `p1..p2` of the
/// descendant's off-diagonal part fall in the target's columns.
#[derive(Debug, Clone, Copy)]
struct Update {
    source: usize,
    p1: usize,
    p2: usize,
    /// Start in `Structure::relative` of the target-local rows of the
    /// source's off-diagonal rows `p1..`.
    rel: usize,
}

/// The symbolic factor: order, supernodes, storage layout.
#[derive(Debug, Clone, Default)]
struct Structure {
    n: usize,
    perm: Vec<usize>,
    /// First column of each supernode (`ns + 1` entries).
    start: Vec<usize>,
    /// Rows of each supernode: its own columns, then the rows below.
    rows_ptr: Vec<usize>,
    rows: Vec<usize>,
    /// Offsets of each panel in the `L` values and in the `L₂₁ D` values.
    val_ptr: Vec<usize>,
    ld_ptr: Vec<usize>,
    /// Updates into each supernode, by source ascending.
    upd_ptr: Vec<usize>,
    updates: Vec<Update>,
    /// Target-local row of each row an update touches (see [`Update::rel`]).
    relative: Vec<usize>,
    /// Slot in the `L` values of each input entry.
    entry_slot: Vec<usize>,
    /// Original (row, column) of each input entry, for the row maxima.
    entry_rows: Vec<(usize, usize)>,
    /// Largest panel height.
    max_rows: usize,
}

impl Structure {
    fn supernodes(&self) -> usize {
        self.start.len().saturating_sub(1)
    }
}

/// Sparse `P K Pᵀ = L D Lᵀ` with `D` block diagonal (1×1 and 2×2 blocks):
/// a supernodal left-looking factorisation with dense panel kernels and
/// Bunch–Kaufman pivoting inside each supernode.
///
/// Why: the inertia read from `D` is exact (Sylvester's law, 2×2 blocks
/// counted by the signs of their eigenvalues) without a static
/// regularisation, because zero-diagonal nodes (constraint rows, variables
/// that enter only linearly) are ordered next to a partner and pivoted
/// with it as a 2×2 block; and the dense kernels over supernodes do fewer
/// indirect accesses than a simplicial factor.
///
/// The order is chosen at the first [`SymmetricFactor::factor`] after
/// [`SymmetricFactor::analyse`], because which diagonals are zero is known
/// only from values. Later factorisations reuse it.
///
/// Limitation: pivots are searched only inside a supernode; a zero pivot
/// that has no partner there is reported as singular (`zero > 0`).
#[derive(Debug, Clone, Default)]
pub struct SupernodalLdlt {
    settings: SupernodalSettings,
    pattern: SymmetricPattern,
    analysed: bool,
    ordered: bool,
    factored: bool,
    s: Structure,
    row_max: Vec<f64>,
    values: Vec<f64>,
    ld: Vec<f64>,
    local_perm: Vec<usize>,
    pivots: Vec<Pivot>,
    d_inv_diag: Vec<f64>,
    d_inv_off: Vec<f64>,
    thresholds: Vec<f64>,
    column: Vec<f64>,
    scratch: RefCell<(Vec<f64>, Vec<f64>)>,
    zero_pivot_node: Option<usize>,
    two_by_two: usize,
    /// Nodes that must share a supernode with a neighbour.
    needs_partner: Vec<bool>,
    /// Whether the last zero pivot had no partner in its supernode.
    zero_pivot_isolated: bool,
    /// Re-orderings left to the zero-pivot repair until the next analysis
    /// (a singular matrix must not trigger one per factorisation).
    repairs_left: usize,
    orderings: usize,
}

impl SupernodalLdlt {
    /// A backend with default settings.
    pub fn new() -> Self {
        Self::default()
    }

    /// A backend with `settings`.
    ///
    /// # Errors
    /// [`LinSolveError::InvalidSettings`].
    pub fn with_settings(settings: SupernodalSettings) -> Result<Self, LinSolveError> {
        settings.validate()?;
        Ok(Self {
            settings,
            ..Self::default()
        })
    }

    /// Forgets the order: the next factorisation chooses the pairs and the
    /// order again from its values (use when the zero pattern of the
    /// diagonal changed, e.g. after a zero pivot).
    pub fn reorder(&mut self) {
        self.ordered = false;
        self.factored = false;
    }

    /// The original index of the zero pivot that stopped the last
    /// factorisation, if it stopped.
    pub fn zero_pivot_node(&self) -> Option<usize> {
        self.zero_pivot_node
    }

    /// Stored entries of `L` below the diagonal, explicit zeros of the
    /// supernodes included (0 before the first factorisation).
    pub fn factor_nnz(&self) -> usize {
        let s = &self.s;
        (0..s.supernodes())
            .map(|k| {
                let w = s.start[k + 1] - s.start[k];
                let nrows = s.rows_ptr[k + 1] - s.rows_ptr[k];
                w * nrows - w * (w + 1) / 2
            })
            .sum()
    }

    /// Number of supernodes (0 before the first factorisation).
    pub fn supernode_count(&self) -> usize {
        self.s.supernodes()
    }

    /// Orders computed since construction (one per analysis, plus one per
    /// zero pivot repaired by pairing).
    pub fn orderings(&self) -> usize {
        self.orderings
    }

    /// Number of 2×2 pivots in the last factorisation.
    pub fn two_by_two_pivots(&self) -> usize {
        self.two_by_two
    }

    /// Pivot groups, order and supernodal structure for `values`.
    ///
    /// AMD on the graph of the pivot groups (pairs only for nodes that met
    /// a zero pivot before, see `needs_partner`). A small-diagonal node that
    /// this order eliminates before all of its neighbours would meet a zero
    /// pivot alone; it is moved to just before its first neighbour (its
    /// parent in the elimination tree: no fill changes, because no earlier
    /// node touches it) and kept in that neighbour's supernode, where the
    /// Bunch–Kaufman pivoting can take the 2×2 pivot.
    fn order(&mut self, values: &[f64]) -> Result<(), LinSolveError> {
        let pattern = &self.pattern;
        let n = pattern.dim;
        let small = small_diagonals(pattern, values, self.settings.pair_threshold);
        let adjacency = pattern.adjacency();
        let mut iperm = vec![0; n];
        let mut round = 0;
        let (groups, group_of, amd, moved, mut keys) = loop {
            round += 1;
            let groups = pivot_groups(pattern, values, &self.needs_partner);
            let amd = grouped_amd_order(pattern, &groups)?;
            for (k, &v) in amd.iter().enumerate() {
                iperm[v] = k;
            }
            let mut group_of = vec![0usize; n];
            for (g, members) in groups.iter().enumerate() {
                for &v in members {
                    group_of[v] = g;
                }
            }
            let alone = |v: usize| groups.get(group_of[v]).is_some_and(|g| g.len() == 1);
            let mut moved = vec![false; n];
            let mut target_taken = vec![false; n];
            let mut keys: Vec<(usize, usize)> = (0..n).map(|k| (2 * k + 1, k)).collect();
            let mut needs_more = false;
            for (k, &v) in amd.iter().enumerate() {
                let first = adjacency[v].iter().map(|&u| iperm[u]).min();
                let Some(p) = first.filter(|&p| p > k && small[v] && alone(v)) else {
                    continue;
                };
                // Moving next to a group, or next to a node another one was
                // already moved to, would make a singular block: give the
                // node a partner of its own instead.
                if alone(amd[p]) && !target_taken[p] && !moved[amd[p]] {
                    keys[k] = (2 * p, k);
                    moved[v] = true;
                    target_taken[p] = true;
                } else if round < MAX_ORDER_ROUNDS {
                    self.needs_partner[v] = true;
                    needs_more = true;
                }
            }
            if !needs_more {
                break (groups, group_of, amd, moved, keys);
            }
        };
        let _ = &groups;
        keys.sort_unstable();
        let perm: Vec<usize> = keys.iter().map(|&(_, k)| amd[k]).collect();
        for (k, &v) in perm.iter().enumerate() {
            iperm[v] = k;
        }
        let joins_next: Vec<bool> = (0..n)
            .map(|k| k + 1 < n && (moved[perm[k]] || group_of[perm[k]] == group_of[perm[k + 1]]))
            .collect();
        let upper = PermutedUpper::new(pattern, &iperm);
        let (parent, counts) = upper.elimination_tree();
        let start = self.partition(&parent, &counts, &joins_next);
        self.s = build_structure(pattern, &upper, perm, start);
        let n_vals = *self.s.val_ptr.last().unwrap_or(&0);
        let n_ld = *self.s.ld_ptr.last().unwrap_or(&0);
        self.values = vec![0.0; n_vals];
        self.ld = vec![0.0; n_ld];
        self.local_perm = vec![0; n];
        self.pivots = vec![Pivot::Single; n];
        self.d_inv_diag = vec![0.0; n];
        self.d_inv_off = vec![0.0; n];
        self.thresholds = vec![0.0; n];
        self.column = vec![0.0; self.s.max_rows];
        self.scratch = RefCell::new((vec![0.0; n], vec![0.0; self.s.max_rows]));
        self.ordered = true;
        self.orderings += 1;
        Ok(())
    }

    /// Writes `values` into the panels and the row maxima.
    fn assemble(&mut self, values: &[f64]) {
        self.row_max.iter_mut().for_each(|m| *m = 0.0);
        self.values.iter_mut().for_each(|v| *v = 0.0);
        for ((&slot, &(r, c)), &v) in self.s.entry_slot.iter().zip(&self.s.entry_rows).zip(values) {
            self.values[slot] += v;
            self.row_max[r] = self.row_max[r].max(v.abs());
            self.row_max[c] = self.row_max[c].max(v.abs());
        }
    }

    /// Splits the elimination order into supernodes: chains `j → j + 1` of
    /// the elimination tree, merged while the explicit zeros stay small;
    /// pivot groups are never split (`joins_next[k]`: position `k + 1` is
    /// in the group of `k`).
    fn partition(&self, parent: &[usize], counts: &[usize], joins_next: &[bool]) -> Vec<usize> {
        let n = parent.len();
        let cfg = &self.settings;
        let mut start = vec![0];
        let mut f = 0;
        let mut zeros = 0usize;
        for j in 0..n {
            let next = j + 1;
            if next >= n {
                break;
            }
            let w = next - f;
            let chain = parent[j] == next;
            let forced = joins_next[j];
            let grow = 1 + counts[next] - counts[j].min(1 + counts[next]);
            let new_zeros = zeros + grow * w;
            let stored = (w + 1) * (w + 1 + counts[next]);
            let relaxed = chain
                && w < cfg.max_width
                && (new_zeros <= cfg.relax_zeros
                    || (new_zeros as f64) <= cfg.relax_fraction * stored as f64);
            if forced || relaxed {
                zeros = new_zeros;
            } else {
                start.push(next);
                f = next;
                zeros = 0;
            }
        }
        if n > 0 {
            start.push(n);
        }
        start
    }

    /// The numeric factorisation over the supernodes.
    fn numeric(&mut self) -> Inertia {
        let s = &self.s;
        let mut inertia = Inertia::default();
        self.two_by_two = 0;
        for sn in 0..s.supernodes() {
            let (f, l) = (s.start[sn], s.start[sn + 1]);
            let w = l - f;
            let nrows = s.rows_ptr[sn + 1] - s.rows_ptr[sn];
            let (done, rest) = self.values.split_at_mut(s.val_ptr[sn]);
            let panel = &mut rest[..nrows * w];
            for u in &s.updates[s.upd_ptr[sn]..s.upd_ptr[sn + 1]] {
                let d = u.source;
                let wd = s.start[d + 1] - s.start[d];
                let d_rows = &s.rows[s.rows_ptr[d] + wd..s.rows_ptr[d + 1]];
                let off_d = d_rows.len();
                let l_d = &done[s.val_ptr[d]..s.val_ptr[d] + (off_d + wd) * wd];
                let ld_d = &self.ld[s.ld_ptr[d]..s.ld_ptr[d] + off_d * wd];
                let rel = &s.relative[u.rel..u.rel + off_d - u.p1];
                if wd == 1 {
                    // One source column: scatter the scaled column directly.
                    for j in u.p1..u.p2 {
                        let col = d_rows[j] - f;
                        let coef = l_d[1 + j];
                        let target = &mut panel[col * nrows..(col + 1) * nrows];
                        for (&r, &x) in rel[j - u.p1..].iter().zip(&ld_d[j..]) {
                            target[r] -= coef * x;
                        }
                    }
                    continue;
                }
                for j in u.p1..u.p2 {
                    let col = d_rows[j] - f;
                    let buf = &mut self.column[..off_d - j];
                    buf.iter_mut().for_each(|v| *v = 0.0);
                    for t in 0..wd {
                        let coef = l_d[wd + j + t * (off_d + wd)];
                        if coef == 0.0 {
                            continue;
                        }
                        let src = &ld_d[t * off_d + j..(t + 1) * off_d];
                        for (b, &x) in buf.iter_mut().zip(src) {
                            *b += coef * x;
                        }
                    }
                    let target = &mut panel[col * nrows..(col + 1) * nrows];
                    for (&r, &b) in rel[j - u.p1..].iter().zip(buf.iter()) {
                        target[r] -= b;
                    }
                }
            }
            for i in 0..w {
                self.thresholds[i] =
                    self.settings.zero_pivot_tolerance * self.row_max[s.perm[f + i]];
            }
            let out = PanelOut {
                local_perm: &mut self.local_perm[f..l],
                pivots: &mut self.pivots[f..l],
                d_inv_diag: &mut self.d_inv_diag[f..l],
                d_inv_off: &mut self.d_inv_off[f..l],
                ld: &mut self.ld[s.ld_ptr[sn]..s.ld_ptr[sn + 1]],
            };
            match factor_panel(panel, nrows, w, &self.thresholds[..w], out) {
                PanelResult::Done { positive, negative } => {
                    inertia.positive += positive;
                    inertia.negative += negative;
                }
                PanelResult::Zero {
                    local,
                    isolated,
                    positive,
                    negative,
                } => {
                    inertia.positive += positive;
                    inertia.negative += negative;
                    inertia.zero += 1;
                    self.zero_pivot_node = Some(s.perm[f + local]);
                    self.zero_pivot_isolated = isolated;
                    return inertia;
                }
            }
            self.two_by_two += self.pivots[f..l]
                .iter()
                .filter(|p| **p == Pivot::PairFirst)
                .count();
        }
        inertia
    }
}

/// Row structures, storage offsets, update lists and entry slots for the
/// supernodes starting at `start`.
fn build_structure(
    pattern: &SymmetricPattern,
    upper: &PermutedUpper,
    perm: Vec<usize>,
    start: Vec<usize>,
) -> Structure {
    let n = pattern.dim;
    let ns = start.len().saturating_sub(1);
    let mut super_of = vec![0usize; n];
    for sn in 0..ns {
        for c in start[sn]..start[sn + 1] {
            super_of[c] = sn;
        }
    }
    // Lower triangle by columns: lower[c] = rows j > c with K_jc ≠ 0.
    let mut lower_ptr = vec![0usize; n + 1];
    for j in 0..n {
        for &i in &upper.rowidx[upper.colptr[j]..upper.colptr[j + 1]] {
            if i < j {
                lower_ptr[i + 1] += 1;
            }
        }
    }
    for c in 0..n {
        lower_ptr[c + 1] += lower_ptr[c];
    }
    let mut lower = vec![0usize; lower_ptr[n]];
    let mut next = lower_ptr.clone();
    for j in 0..n {
        for &i in &upper.rowidx[upper.colptr[j]..upper.colptr[j + 1]] {
            if i < j {
                lower[next[i]] = j;
                next[i] += 1;
            }
        }
    }
    // Row structure of each supernode: its columns, then the union of its
    // columns' entries and its children's rows below it.
    let mut mark = vec![NONE; n];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); ns];
    let mut rows_ptr = vec![0usize];
    let mut rows: Vec<usize> = Vec::new();
    let mut below = Vec::new();
    for sn in 0..ns {
        let (f, l) = (start[sn], start[sn + 1]);
        below.clear();
        for c in f..l {
            for &r in &lower[lower_ptr[c]..lower_ptr[c + 1]] {
                if r >= l && mark[r] != sn {
                    mark[r] = sn;
                    below.push(r);
                }
            }
        }
        for &child in &children[sn] {
            let wc = start[child + 1] - start[child];
            for &r in &rows[rows_ptr[child] + wc..rows_ptr[child + 1]] {
                if r >= l && mark[r] != sn {
                    mark[r] = sn;
                    below.push(r);
                }
            }
        }
        below.sort_unstable();
        rows.extend(f..l);
        rows.extend_from_slice(&below);
        rows_ptr.push(rows.len());
        if let Some(&first) = below.first() {
            children[super_of[first]].push(sn);
        }
    }
    // Storage and updates.
    let mut val_ptr = vec![0usize];
    let mut ld_ptr = vec![0usize];
    let mut per_target: Vec<Vec<Update>> = vec![Vec::new(); ns];
    let mut max_rows = 0;
    for sn in 0..ns {
        let w = start[sn + 1] - start[sn];
        let nrows = rows_ptr[sn + 1] - rows_ptr[sn];
        max_rows = max_rows.max(nrows);
        val_ptr.push(val_ptr[sn] + nrows * w);
        ld_ptr.push(ld_ptr[sn] + (nrows - w) * w);
        let off = &rows[rows_ptr[sn] + w..rows_ptr[sn + 1]];
        let mut p = 0;
        while p < off.len() {
            let target = super_of[off[p]];
            let p1 = p;
            while p < off.len() && super_of[off[p]] == target {
                p += 1;
            }
            per_target[target].push(Update {
                source: sn,
                p1,
                p2: p,
                rel: 0,
            });
        }
    }
    let mut upd_ptr = vec![0usize];
    let mut updates = Vec::new();
    let mut relative = Vec::new();
    for (target, list) in per_target.into_iter().enumerate() {
        let target_rows = &rows[rows_ptr[target]..rows_ptr[target + 1]];
        for mut u in list {
            let w = start[u.source + 1] - start[u.source];
            let off = &rows[rows_ptr[u.source] + w..rows_ptr[u.source + 1]];
            u.rel = relative.len();
            relative.extend(
                off[u.p1..]
                    .iter()
                    .map(|r| target_rows.binary_search(r).unwrap_or(0)),
            );
            updates.push(u);
        }
        upd_ptr.push(updates.len());
    }
    // Slot of each input entry: lower position (row j, column i) for the
    // permuted upper entry (i, j).
    let mut col_of_slot = vec![0usize; upper.rowidx.len()];
    for j in 0..n {
        for slot in upper.colptr[j]..upper.colptr[j + 1] {
            col_of_slot[slot] = j;
        }
    }
    let entry_slot = upper
        .entry_slot
        .iter()
        .map(|&slot| {
            let (i, j) = (upper.rowidx[slot], col_of_slot[slot]);
            let sn = super_of[i];
            let sn_rows = &rows[rows_ptr[sn]..rows_ptr[sn + 1]];
            let local_row = sn_rows.binary_search(&j).unwrap_or(0);
            val_ptr[sn] + (i - start[sn]) * sn_rows.len() + local_row
        })
        .collect();
    let entry_rows = pattern
        .rows
        .iter()
        .zip(&pattern.cols)
        .map(|(&r, &c)| (r, c))
        .collect();
    Structure {
        n,
        perm,
        start,
        rows_ptr,
        rows,
        val_ptr,
        ld_ptr,
        upd_ptr,
        updates,
        relative,
        entry_slot,
        entry_rows,
        max_rows,
    }
}

impl SymmetricFactor for SupernodalLdlt {
    fn analyse(&mut self, pattern: &SymmetricPattern) -> Result<(), LinSolveError> {
        pattern.validate()?;
        self.settings.validate()?;
        self.pattern = pattern.clone();
        self.analysed = true;
        self.ordered = false;
        self.factored = false;
        self.row_max = vec![0.0; pattern.dim];
        self.needs_partner = vec![false; pattern.dim];
        self.repairs_left = MAX_REPAIRS_PER_ANALYSIS;
        Ok(())
    }

    fn factor(&mut self, values: &[f64]) -> Result<Inertia, LinSolveError> {
        if !self.analysed {
            return Err(LinSolveError::NotFactored("factor called before analyse"));
        }
        if values.len() != self.pattern.nnz() {
            return Err(LinSolveError::WrongLength {
                expected: self.pattern.nnz(),
                got: values.len(),
            });
        }
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(LinSolveError::NonFinite(k));
        }
        self.factored = false;
        self.zero_pivot_node = None;
        if !self.ordered {
            self.order(values)?;
        }
        let mut repairs = 0;
        loop {
            self.assemble(values);
            let inertia = self.numeric();
            // A zero pivot at a node without a partner: give it one and
            // order again (kept for later factorisations).
            if let Some(v) = self.zero_pivot_node.filter(|_| inertia.zero > 0) {
                let budget = repairs < MAX_REPAIRS && self.repairs_left > 0;
                if budget && self.zero_pivot_isolated && !self.needs_partner[v] {
                    self.needs_partner[v] = true;
                    repairs += 1;
                    self.repairs_left -= 1;
                    self.zero_pivot_node = None;
                    self.order(values)?;
                    continue;
                }
            }
            self.factored = inertia.zero == 0;
            return Ok(inertia);
        }
    }

    fn solve_in_place(&self, rhs: &mut [f64]) -> Result<(), LinSolveError> {
        if !self.factored {
            return Err(LinSolveError::NotFactored("no non-singular factorisation"));
        }
        let s = &self.s;
        if rhs.len() != s.n {
            return Err(LinSolveError::WrongLength {
                expected: s.n,
                got: rhs.len(),
            });
        }
        let mut guard = self.scratch.borrow_mut();
        let (x, xs) = &mut *guard;
        for (xk, &p) in x.iter_mut().zip(&s.perm) {
            *xk = rhs[p];
        }
        // Forward: L y = P b, supernode by supernode.
        for sn in 0..s.supernodes() {
            let (f, l) = (s.start[sn], s.start[sn + 1]);
            let w = l - f;
            let rows = &s.rows[s.rows_ptr[sn]..s.rows_ptr[sn + 1]];
            let nrows = rows.len();
            let panel = &self.values[s.val_ptr[sn]..s.val_ptr[sn + 1]];
            if w == 1 {
                let xk = x[f];
                for (&r, &v) in rows[1..].iter().zip(&panel[1..]) {
                    x[r] -= v * xk;
                }
                continue;
            }
            let lp = &self.local_perm[f..l];
            let piv = &self.pivots[f..l];
            for i in 0..w {
                xs[i] = x[f + lp[i]];
            }
            for k in 0..w {
                let first = if piv[k] == Pivot::PairFirst {
                    k + 2
                } else {
                    k + 1
                };
                let xk = xs[k];
                let col = &panel[k * nrows..(k + 1) * nrows];
                for i in first..w {
                    xs[i] -= col[i] * xk;
                }
            }
            for i in 0..w {
                x[f + lp[i]] = xs[i];
            }
            for k in 0..w {
                let xk = xs[k];
                let col = &panel[k * nrows + w..(k + 1) * nrows];
                for (&r, &v) in rows[w..].iter().zip(col) {
                    x[r] -= v * xk;
                }
            }
        }
        // Backward: D z = y, then Lᵀ x = z.
        for sn in (0..s.supernodes()).rev() {
            let (f, l) = (s.start[sn], s.start[sn + 1]);
            let w = l - f;
            let rows = &s.rows[s.rows_ptr[sn]..s.rows_ptr[sn + 1]];
            let nrows = rows.len();
            let panel = &self.values[s.val_ptr[sn]..s.val_ptr[sn + 1]];
            if w == 1 {
                let mut xk = x[f] * self.d_inv_diag[f];
                for (&r, &v) in rows[1..].iter().zip(&panel[1..]) {
                    xk -= v * x[r];
                }
                x[f] = xk;
                continue;
            }
            let lp = &self.local_perm[f..l];
            let piv = &self.pivots[f..l];
            let (dd, doff) = (&self.d_inv_diag[f..l], &self.d_inv_off[f..l]);
            for i in 0..w {
                xs[i] = x[f + lp[i]];
            }
            let mut k = 0;
            while k < w {
                if piv[k] == Pivot::PairFirst {
                    let (a, b) = (xs[k], xs[k + 1]);
                    xs[k] = dd[k] * a + doff[k] * b;
                    xs[k + 1] = doff[k] * a + dd[k + 1] * b;
                    k += 2;
                } else {
                    xs[k] *= dd[k];
                    k += 1;
                }
            }
            for k in 0..w {
                let col = &panel[k * nrows..(k + 1) * nrows];
                let mut acc = 0.0;
                for (&r, &v) in rows[w..].iter().zip(&col[w..]) {
                    acc += v * x[r];
                }
                xs[k] -= acc;
            }
            for k in (0..w).rev() {
                let first = if piv[k] == Pivot::PairFirst {
                    k + 2
                } else {
                    k + 1
                };
                let col = &panel[k * nrows..(k + 1) * nrows];
                let mut acc = 0.0;
                for i in first..w {
                    acc += col[i] * xs[i];
                }
                xs[k] -= acc;
            }
            for i in 0..w {
                x[f + lp[i]] = xs[i];
            }
        }
        for (xk, &p) in x.iter().zip(&s.perm) {
            rhs[p] = *xk;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::test_support::{
        dense_inertia, random_kkt, random_symmetric, relative_residual, Rng,
    };

    /// Factorises and, for a usable factor of a well-conditioned matrix,
    /// checks the inertia against the dense eigenvalues and the residual.
    fn check(pattern: &SymmetricPattern, values: &[f64], f: &mut SupernodalLdlt) -> Inertia {
        f.analyse(pattern).unwrap();
        let inertia = f.factor(values).unwrap();
        let (exact, gap) = dense_inertia(pattern, values);
        if gap > 1e-8 && inertia.zero == 0 {
            assert_eq!(inertia, exact, "gap {gap:e}");
            let b: Vec<f64> = (0..pattern.dim).map(|i| (i as f64 * 0.7).sin()).collect();
            let mut x = b.clone();
            f.solve_in_place(&mut x).unwrap();
            let res = relative_residual(pattern, values, &x, &b);
            assert!(res < 1e-12, "residual {res:e}");
        }
        inertia
    }

    #[test]
    fn random_kkt_matrices_have_exact_inertia_and_small_residuals() {
        let mut rng = Rng::new(7);
        let mut stopped = 0;
        for trial in 0..40 {
            let n = 10 + trial % 23;
            let m = 1 + (trial * 7) % n;
            let linear = (trial * 3) % (m + 1);
            let (p, v) = random_kkt(&mut rng, n, m, linear);
            let mut f = SupernodalLdlt::new();
            let inertia = check(&p, &v, &mut f);
            if inertia.zero > 0 {
                // Pivoting stays inside supernodes: a zero pivot is
                // possible on a non-singular matrix, but must be rare.
                stopped += 1;
                assert!(
                    m + linear > n,
                    "trial {trial}: stopped on a mildly constrained KKT"
                );
            }
        }
        assert!(stopped <= 2, "{stopped} of 40 stopped");
    }

    #[test]
    fn random_indefinite_matrices_agree_with_dense_eigenvalues() {
        let mut rng = Rng::new(11);
        let mut checked = 0;
        for trial in 0..60 {
            let (p, v) = random_symmetric(&mut rng, 5 + trial % 40, 0.15);
            let mut f = SupernodalLdlt::new();
            if check(&p, &v, &mut f).zero == 0 {
                checked += 1;
            }
        }
        assert!(checked > 40, "only {checked} factorisations succeeded");
    }

    #[test]
    fn narrow_supernodes_give_the_same_answer() {
        let mut rng = Rng::new(3);
        let (p, v) = random_kkt(&mut rng, 40, 25, 12);
        let settings = SupernodalSettings {
            relax_zeros: 0,
            relax_fraction: 0.0,
            max_width: 1,
            ..SupernodalSettings::default()
        };
        let mut f = SupernodalLdlt::with_settings(settings).unwrap();
        assert_eq!(check(&p, &v, &mut f).zero, 0);
        assert!(f.two_by_two_pivots() > 0);
    }

    #[test]
    fn refactorisation_reuses_the_order() {
        let mut rng = Rng::new(5);
        let (p, v) = random_kkt(&mut rng, 30, 12, 6);
        let mut f = SupernodalLdlt::new();
        let first = check(&p, &v, &mut f);
        let scaled: Vec<f64> = v.iter().map(|x| 2.0 * x).collect();
        assert_eq!(f.factor(&scaled).unwrap(), first);
        let negated: Vec<f64> = v.iter().map(|x| -x).collect();
        let flipped = f.factor(&negated).unwrap();
        assert_eq!(
            (flipped.positive, flipped.negative),
            (first.negative, first.positive)
        );
    }

    /// The pattern of a full 2×2 matrix (lower triangle).
    fn full_two_by_two() -> SymmetricPattern {
        SymmetricPattern {
            dim: 2,
            rows: vec![0, 1, 1],
            cols: vec![0, 0, 1],
        }
    }

    #[test]
    fn singular_matrices_report_a_zero_pivot() {
        // Two identical rows: [1 1; 1 1].
        let p = full_two_by_two();
        let mut f = SupernodalLdlt::new();
        f.analyse(&p).unwrap();
        let inertia = f.factor(&[1.0, 1.0, 1.0]).unwrap();
        assert_eq!(inertia.zero, 1);
        assert!(f.zero_pivot_node().is_some());
        assert!(matches!(
            f.solve_in_place(&mut [1.0, 1.0]),
            Err(LinSolveError::NotFactored(_))
        ));
        // An all-zero matrix.
        let inertia = f.factor(&[0.0, 0.0, 0.0]).unwrap();
        assert_eq!(inertia.zero, 1);
    }

    #[test]
    fn bad_input_gets_typed_errors() {
        let p = full_two_by_two();
        let mut f = SupernodalLdlt::new();
        assert!(matches!(
            f.factor(&[1.0; 3]),
            Err(LinSolveError::NotFactored(_))
        ));
        f.analyse(&p).unwrap();
        assert!(matches!(
            f.factor(&[1.0; 2]),
            Err(LinSolveError::WrongLength {
                expected: 3,
                got: 2
            })
        ));
        assert_eq!(
            f.factor(&[1.0, f64::NAN, 1.0]),
            Err(LinSolveError::NonFinite(1))
        );
        assert!(f.factor(&[2.0, 1.0, 1.0]).unwrap().is(2, 0));
        assert!(matches!(
            f.solve_in_place(&mut [1.0; 3]),
            Err(LinSolveError::WrongLength { .. })
        ));
        let bad = SymmetricPattern {
            dim: 1,
            rows: vec![0, 1],
            cols: vec![0, 0],
        };
        assert!(matches!(
            f.analyse(&bad),
            Err(LinSolveError::InvalidPattern(_))
        ));
        let settings = SupernodalSettings {
            zero_pivot_tolerance: f64::NAN,
            ..SupernodalSettings::default()
        };
        assert!(SupernodalLdlt::with_settings(settings).is_err());
    }
}
