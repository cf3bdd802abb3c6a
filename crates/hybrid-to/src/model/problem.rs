//! The built model: derivative structure, compiled tapes and the [`Nlp`]
//! implementation.

use super::builder::{CustomRecord, ProblemBuilder, TermId, TermKind, TermSource, VarBlockId};
use super::diff::Differentiator;
use super::error::ModelError;
use super::expr::{GraphData, Node};
use super::tape::Tape;
use crate::nlp::{
    EvalError, EvalOutput, EvalRequest, Iterate, Nlp, NlpBounds, NlpDims, SparsityPattern,
};
use std::ops::Range;

/// Sizes of the compiled model, for reports and benchmarks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct ModelStats {
    /// Number of variables.
    pub n: usize,
    /// Number of constraints.
    pub m: usize,
    /// Nodes in the expression graph after differentiation (CSE'd).
    pub graph_nodes: usize,
    /// Instructions of the values tape (`f`, `g`).
    pub values_instructions: usize,
    /// Instructions of the first-order tape (`f`, `g`, `∇f`, `J`).
    pub first_order_instructions: usize,
    /// Instructions of the full tape (`f`, `g`, `∇f`, `J`, `∇²L`).
    pub full_instructions: usize,
    /// Work-array length of the full tape.
    pub full_work_len: usize,
    /// Runs of one operation in the full tape (the evaluator's inner loops).
    pub full_runs: usize,
    /// Structural non-zeros of the Jacobian.
    pub jacobian_nnz: usize,
    /// Structural non-zeros of the Hessian's lower triangle.
    pub hessian_nnz: usize,
}

/// A custom term with its placement into the global structure.
struct CustomSlot {
    record: CustomRecord,
    cost: bool,
    first_row: usize,
    dim: usize,
    /// Local Jacobian structure.
    jac: Vec<(usize, usize)>,
    /// Global Jacobian position (constraint) of each local entry.
    jac_pos: Vec<usize>,
    /// Global Hessian position of each local entry and its multiplicity
    /// (2 for an off-diagonal local entry landing on the diagonal).
    hess_pos: Vec<(usize, f64)>,
    x: Vec<f64>,
    out: Vec<f64>,
    jac_values: Vec<f64>,
    hess_values: Vec<f64>,
    weights: Vec<f64>,
}

/// A compiled tape with its reusable work array.
struct CompiledTape {
    tape: Tape,
    work: Vec<f64>,
}

impl CompiledTape {
    fn new(tape: Tape) -> Self {
        let work = tape.work();
        Self { tape, work }
    }
    fn value(&self, output: usize) -> f64 {
        self.tape
            .outputs
            .get(output)
            .and_then(|&s| self.work.get(s as usize))
            .copied()
            .unwrap_or(f64::NAN)
    }

    /// Output slots `range` of the tape (empty when out of range).
    fn slots(&self, range: Range<usize>) -> &[u32] {
        self.tape.outputs.get(range).unwrap_or(&[])
    }
}

/// An NLP built from terms, with exact derivatives from compiled tapes.
///
/// Structure orders: Jacobian entries row-major (by row, then column);
/// Hessian lower-triangle entries column-major (by column, then row).
pub struct Problem {
    n: usize,
    m: usize,
    x_lower: Vec<f64>,
    x_upper: Vec<f64>,
    x_init: Vec<f64>,
    g_lower: Vec<f64>,
    g_upper: Vec<f64>,
    jacobian: SparsityPattern,
    hessian: SparsityPattern,
    blocks: Vec<super::builder::BlockInfo>,
    terms: Vec<super::builder::TermInfo>,
    /// Sorted variables each term reads (for naming a non-finite entry).
    term_vars: Vec<Vec<u32>>,
    /// Owning term of each constraint row.
    row_term: Vec<usize>,
    // Tape output layout: [f, symbolic rows..., grad..., jac..., hess...];
    // the values tape has [f, symbolic rows..., cost outputs...].
    sym_rows: Vec<usize>,
    grad_vars: Vec<usize>,
    jac_pos: Vec<usize>,
    hess_pos: Vec<usize>,
    /// (term, output index in values tape) of each symbolic cost output.
    cost_outputs: Vec<(usize, usize)>,
    values: CompiledTape,
    first: CompiledTape,
    full: CompiledTape,
    params: Vec<f64>,
    customs: Vec<CustomSlot>,
    /// Whether custom terms add to the Jacobian / Hessian (then buffers are
    /// zeroed before scattering).
    custom_jac: bool,
    custom_hess: bool,
    /// Every Jacobian (Hessian) entry is symbolic and `jac_pos` (`hess_pos`)
    /// is `0, 1, 2, ...`: the tape outputs are copied straight over.
    jac_in_order: bool,
    hess_in_order: bool,
    stats: ModelStats,
    /// [`Nlp::structure_id`]: the structure is fixed when the problem is
    /// compiled.
    structure_id: u64,
}

impl std::fmt::Debug for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Problem")
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// Sorted variables reachable from `roots`.
fn variables_of(g: &GraphData, roots: &[u32], seen: &mut Vec<u32>, stamp: u32) -> Vec<u32> {
    if seen.len() < g.nodes.len() {
        seen.resize(g.nodes.len(), 0);
    }
    let mut vars = Vec::new();
    let mut stack: Vec<u32> = roots
        .iter()
        .copied()
        .filter(|&r| g.depends[r as usize])
        .collect();
    while let Some(v) = stack.pop() {
        if seen[v as usize] == stamp {
            continue;
        }
        seen[v as usize] = stamp;
        match g.nodes[v as usize] {
            Node::Var(i) => vars.push(i),
            Node::Unary(_, a) | Node::Powi(a, _) => stack.push(a),
            Node::Binary(_, a, b) => {
                stack.push(a);
                stack.push(b);
            }
            Node::Const(_) | Node::Param(_) => {}
        }
    }
    vars.sort_unstable();
    vars
}

impl Problem {
    pub(crate) fn from_builder(b: ProblemBuilder<'_>) -> Result<Self, ModelError> {
        let graph = b.graph;
        if graph.is_poisoned() {
            return Err(ModelError::ForeignExpression {
                term: "<graph>".to_owned(),
            });
        }
        let n = b.x_init.len();
        let m = b.g_lower.len();
        if u32::try_from(m + 1).is_err() {
            return Err(ModelError::TooLarge {
                what: "more than 2^32 constraints".to_owned(),
            });
        }
        let mut g = graph.data.borrow_mut();
        let mut diff = Differentiator::default();

        // Objective and symbolic constraint rows.
        let mut row_term = vec![0usize; m];
        let mut row_node: Vec<Option<u32>> = vec![None; m];
        let mut cost_nodes: Vec<(usize, u32)> = Vec::new();
        for (t, info) in b.terms.iter().enumerate() {
            match (info.kind, &info.source) {
                (TermKind::Cost, TermSource::Symbolic(ids)) => {
                    cost_nodes.extend(ids.iter().map(|&id| (t, id)));
                }
                (TermKind::Constraint { first_row, dim }, src) => {
                    row_term[first_row..first_row + dim].fill(t);
                    if let TermSource::Symbolic(ids) = src {
                        for (k, &id) in ids.iter().enumerate() {
                            row_node[first_row + k] = Some(id);
                        }
                    }
                }
                (TermKind::Cost, TermSource::Custom(_)) => {}
            }
        }
        let mut f = g.constant(0.0);
        for &(_, id) in &cost_nodes {
            f = g.add(f, id);
        }
        let sym_rows: Vec<usize> = (0..m).filter(|&r| row_node[r].is_some()).collect();

        // Gradient of f.
        let mut entries = Vec::new();
        diff.gradient(&mut g, f, &mut entries);
        let grad_vars: Vec<usize> = entries.iter().map(|&(j, _)| j as usize).collect();
        let grad_nodes: Vec<u32> = entries.iter().map(|&(_, e)| e).collect();

        // Jacobian rows: (row, col, node or custom).
        let mut jac_sym: Vec<(usize, usize, u32)> = Vec::new();
        for &r in &sym_rows {
            if let Some(id) = row_node[r] {
                diff.gradient(&mut g, id, &mut entries);
                jac_sym.extend(entries.iter().map(|&(j, e)| (r, j as usize, e)));
            }
        }

        // Lagrangian L = σ f + Σ λ_i g_i; parameter 0 is σ, 1 + i is λ_i.
        let sigma = g.param(0);
        let mut lag = g.mul(sigma, f);
        for &r in &sym_rows {
            if let Some(id) = row_node[r] {
                let lambda = g.param(1 + r as u32);
                let t = g.mul(lambda, id);
                lag = g.add(lag, t);
            }
        }
        let mut lag_grad = Vec::new();
        diff.gradient(&mut g, lag, &mut lag_grad);
        let mut hess_sym: Vec<(usize, usize, u32)> = Vec::new();
        for &(j, dj) in &lag_grad {
            diff.gradient(&mut g, dj, &mut entries);
            hess_sym.extend(
                entries
                    .iter()
                    .filter(|&&(k, _)| k <= j)
                    .map(|&(k, e)| (j as usize, k as usize, e)),
            );
        }
        if g.poisoned {
            return Err(ModelError::TooLarge {
                what: "more than 2^32 expression nodes".to_owned(),
            });
        }

        // Custom terms: their structures in global indices.
        let mut customs: Vec<CustomSlot> = Vec::new();
        let mut jac_all: Vec<(usize, usize, Option<u32>)> =
            jac_sym.iter().map(|&(r, c, e)| (r, c, Some(e))).collect();
        let mut hess_all: Vec<(usize, usize, Option<u32>)> =
            hess_sym.iter().map(|&(r, c, e)| (r, c, Some(e))).collect();
        for record in b.customs {
            let info = &b.terms[record.term];
            let (cost, first_row, dim) = match info.kind {
                TermKind::Cost => (true, 0, record.function.dim()),
                TermKind::Constraint { first_row, dim } => (false, first_row, dim),
            };
            let jac = record.function.jacobian_structure();
            if !cost {
                jac_all.extend(
                    jac.iter()
                        .map(|&(r, c)| (first_row + r, record.vars[c], None)),
                );
            }
            let hess = record.function.hessian_structure();
            hess_all.extend(hess.iter().map(|&(r, c)| {
                let (gr, gc) = (record.vars[r], record.vars[c]);
                (gr.max(gc), gr.min(gc), None)
            }));
            let nv = record.vars.len();
            customs.push(CustomSlot {
                x: vec![0.0; nv],
                out: vec![0.0; dim],
                jac_values: vec![0.0; jac.len()],
                hess_values: vec![0.0; hess.len()],
                weights: vec![0.0; dim],
                jac,
                jac_pos: Vec::new(),
                hess_pos: Vec::new(),
                record,
                cost,
                first_row,
                dim,
            });
        }
        let custom_jac = customs.iter().any(|c| !c.cost && !c.jac.is_empty());
        let custom_hess = customs.iter().any(|c| !c.hess_values.is_empty());

        // Global orders: Jacobian row-major, Hessian column-major; merge duplicates.
        jac_all.sort_unstable_by_key(|&(r, c, _)| (r, c));
        hess_all.sort_unstable_by_key(|&(r, c, _)| (c, r));
        let (jacobian, jac_pos, jac_nodes) = assemble(m, n, &jac_all);
        let (hessian, hess_pos, hess_nodes) = assemble(n, n, &hess_all);
        for c in &mut customs {
            if !c.cost {
                c.jac_pos = c
                    .jac
                    .iter()
                    .map(|&(r, col)| position(&jacobian, c.first_row + r, c.record.vars[col], true))
                    .collect();
            }
            c.hess_pos = c
                .record
                .function
                .hessian_structure()
                .iter()
                .map(|&(r, col)| {
                    let (gr, gc) = (c.record.vars[r], c.record.vars[col]);
                    let mult = if r != col && gr == gc { 2.0 } else { 1.0 };
                    (position(&hessian, gr.max(gc), gr.min(gc), false), mult)
                })
                .collect();
        }

        // Tapes.
        let mut values_out = vec![f];
        values_out.extend(sym_rows.iter().filter_map(|&r| row_node[r]));
        let cost_outputs: Vec<(usize, usize)> = cost_nodes
            .iter()
            .enumerate()
            .map(|(k, &(t, _))| (t, values_out.len() + k))
            .collect();
        values_out.extend(cost_nodes.iter().map(|&(_, id)| id));
        let mut first_out = vec![f];
        first_out.extend(sym_rows.iter().filter_map(|&r| row_node[r]));
        first_out.extend_from_slice(&grad_nodes);
        first_out.extend_from_slice(&jac_nodes);
        let mut full_out = first_out.clone();
        full_out.extend_from_slice(&hess_nodes);
        let n_params = m + 1;
        let values = CompiledTape::new(Tape::compile(&g, &values_out, n, n_params));
        let first = CompiledTape::new(Tape::compile(&g, &first_out, n, n_params));
        let full = CompiledTape::new(Tape::compile(&g, &full_out, n, n_params));

        // Variables of each term, for error reports.
        let mut seen = Vec::new();
        let term_vars: Vec<Vec<u32>> = b
            .terms
            .iter()
            .enumerate()
            .map(|(t, info)| match &info.source {
                TermSource::Symbolic(ids) => variables_of(&g, ids, &mut seen, t as u32 + 1),
                TermSource::Custom(i) => {
                    let mut v: Vec<u32> = customs
                        .get(*i)
                        .map(|c| c.record.vars.iter().map(|&x| x as u32).collect())
                        .unwrap_or_default();
                    v.sort_unstable();
                    v
                }
            })
            .collect();

        let stats = ModelStats {
            n,
            m,
            graph_nodes: g.nodes.len(),
            values_instructions: values.tape.len(),
            first_order_instructions: first.tape.len(),
            full_instructions: full.tape.len(),
            full_work_len: full.tape.work_len(),
            full_runs: full.tape.runs(),
            jacobian_nnz: jacobian.nnz(),
            hessian_nnz: hessian.nnz(),
        };
        drop(g);
        let jac_in_order = in_order(&jac_pos, jacobian.nnz());
        let hess_in_order = in_order(&hess_pos, hessian.nnz());
        Ok(Self {
            n,
            m,
            x_lower: b.x_lower,
            x_upper: b.x_upper,
            x_init: b.x_init,
            g_lower: b.g_lower,
            g_upper: b.g_upper,
            jacobian,
            hessian,
            blocks: b.blocks,
            terms: b.terms,
            term_vars,
            row_term,
            sym_rows,
            grad_vars,
            jac_pos,
            hess_pos,
            cost_outputs,
            values,
            first,
            full,
            params: vec![0.0; n_params],
            customs,
            custom_jac,
            custom_hess,
            jac_in_order,
            hess_in_order,
            stats,
            structure_id: crate::nlp::new_structure_id(),
        })
    }

    /// Sizes of the compiled model.
    pub fn stats(&self) -> ModelStats {
        self.stats
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of constraints.
    pub fn m(&self) -> usize {
        self.m
    }

    /// Global index range of a block in `x`, `None` for a foreign id.
    pub fn block_range(&self, block: VarBlockId) -> Option<Range<usize>> {
        self.blocks.get(block.0).map(|b| b.offset..b.offset + b.len)
    }

    /// The values of `block` inside a full point `x`.
    pub fn block_values<'a>(&self, block: VarBlockId, x: &'a [f64]) -> Option<&'a [f64]> {
        self.block_range(block).and_then(|r| x.get(r))
    }

    /// Name of a term, `None` for a foreign id.
    pub fn term_name(&self, term: TermId) -> Option<&str> {
        self.terms.get(term.0).map(|t| t.name.as_str())
    }

    /// Constraint rows of a term (`None` for a cost or a foreign id).
    pub fn term_rows(&self, term: TermId) -> Option<Range<usize>> {
        match self.terms.get(term.0)?.kind {
            TermKind::Constraint { first_row, dim } => Some(first_row..first_row + dim),
            TermKind::Cost => None,
        }
    }

    fn non_finite(&self, term: usize, quantity: &str, x: &[f64]) -> EvalError {
        EvalError::NonFinite {
            term: self
                .terms
                .get(term)
                .map(|t| t.name.clone())
                .unwrap_or_default(),
            quantity: quantity.to_owned(),
            x: x.to_vec(),
        }
    }

    /// The first term whose variables include all of `vars` (and is a cost
    /// when `cost_only`).
    fn term_touching(&self, vars: &[usize], cost_only: bool) -> usize {
        self.terms
            .iter()
            .enumerate()
            .find(|(t, info)| {
                (!cost_only || info.kind == TermKind::Cost)
                    && vars
                        .iter()
                        .all(|&v| self.term_vars[*t].binary_search(&(v as u32)).is_ok())
            })
            .map(|(t, _)| t)
            .unwrap_or(0)
    }

    /// Names the term behind a non-finite output: first a term whose value
    /// is not finite, else the first term that reads the entry's variables.
    fn diagnose(&mut self, x: &[f64], quantity: &str, index: usize) -> EvalError {
        self.values.tape.run(x, &self.params, &mut self.values.work);
        for &(t, k) in &self.cost_outputs {
            if !self.values.value(k).is_finite() {
                return self.non_finite(t, "value", x);
            }
        }
        for (k, &r) in self.sym_rows.iter().enumerate() {
            if !self.values.value(1 + k).is_finite() {
                return self.non_finite(self.row_term[r], "value", x);
            }
        }
        let term = match quantity {
            "value" => self.term_touching(&[], true),
            "constraint" => self.row_term.get(index).copied().unwrap_or(0),
            "gradient" => self.term_touching(&[index], true),
            "jacobian" => self
                .jacobian
                .rows
                .get(index)
                .and_then(|&r| self.row_term.get(r))
                .copied()
                .unwrap_or(0),
            _ => {
                let r = self.hessian.rows.get(index).copied().unwrap_or(0);
                let c = self.hessian.cols.get(index).copied().unwrap_or(0);
                self.term_touching(&[r, c], false)
            }
        };
        let quantity = if quantity == "constraint" {
            "value"
        } else {
            quantity
        };
        self.non_finite(term, quantity, x)
    }

    fn eval_customs(
        &mut self,
        x: &[f64],
        request: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        let want_values = request.objective || request.constraints;
        let want_first = request.gradient || request.jacobian;
        for c in &mut self.customs {
            let term = c.record.term;
            let name = || {
                self.terms
                    .get(term)
                    .map(|t| t.name.clone())
                    .unwrap_or_default()
            };
            for (xi, &v) in c.x.iter_mut().zip(&c.record.vars) {
                *xi = x[v];
            }
            let user = |message: String| EvalError::User {
                term: name(),
                message,
            };
            let non_finite = |quantity: &str| EvalError::NonFinite {
                term: name(),
                quantity: quantity.to_owned(),
                x: x.to_vec(),
            };
            if want_values {
                c.record.function.value(&c.x, &mut c.out).map_err(user)?;
                if c.out.iter().any(|v| !v.is_finite()) {
                    return Err(non_finite("value"));
                }
                if c.cost {
                    out.objective += c.out.iter().sum::<f64>();
                } else {
                    out.constraints[c.first_row..c.first_row + c.dim].copy_from_slice(&c.out);
                }
            }
            if want_first && !c.jac.is_empty() {
                c.record
                    .function
                    .jacobian(&c.x, &mut c.jac_values)
                    .map_err(user)?;
                if c.jac_values.iter().any(|v| !v.is_finite()) {
                    return Err(non_finite(if c.cost { "gradient" } else { "jacobian" }));
                }
                if c.cost {
                    for (&(_, col), &v) in c.jac.iter().zip(&c.jac_values) {
                        out.gradient[c.record.vars[col]] += v;
                    }
                } else {
                    for (&p, &v) in c.jac_pos.iter().zip(&c.jac_values) {
                        out.jacobian[p] += v;
                    }
                }
            }
            if let Some(h) = request.hessian {
                if c.hess_values.is_empty() {
                    continue;
                }
                for (k, w) in c.weights.iter_mut().enumerate() {
                    *w = if c.cost {
                        h.objective_factor
                    } else {
                        h.lambda[c.first_row + k]
                    };
                }
                c.record
                    .function
                    .hessian(&c.x, &c.weights, &mut c.hess_values)
                    .map_err(user)?;
                if c.hess_values.iter().any(|v| !v.is_finite()) {
                    return Err(non_finite("hessian"));
                }
                for (&(p, mult), &v) in c.hess_pos.iter().zip(&c.hess_values) {
                    out.hessian[p] += mult * v;
                }
            }
        }
        Ok(())
    }

    fn check_finite(
        &mut self,
        x: &[f64],
        request: &EvalRequest<'_>,
        out: &EvalOutput,
    ) -> Result<(), EvalError> {
        let bad = crate::nlp::first_non_finite;
        let found = if request.objective && !out.objective.is_finite() {
            Some(("value", 0))
        } else if let Some(i) = request.constraints.then(|| bad(&out.constraints)).flatten() {
            Some(("constraint", i))
        } else if let Some(i) = request.gradient.then(|| bad(&out.gradient)).flatten() {
            Some(("gradient", i))
        } else if let Some(i) = request.jacobian.then(|| bad(&out.jacobian)).flatten() {
            Some(("jacobian", i))
        } else {
            request
                .hessian
                .and_then(|_| bad(&out.hessian))
                .map(|i| ("hessian", i))
        };
        match found {
            Some((quantity, index)) => Err(self.diagnose(x, quantity, index)),
            None => Ok(()),
        }
    }
}

/// Merges sorted `(row, col, node)` triplets into a pattern; returns the
/// pattern, the position of each symbolic entry and its node.
fn assemble(
    nrows: usize,
    ncols: usize,
    sorted: &[(usize, usize, Option<u32>)],
) -> (SparsityPattern, Vec<usize>, Vec<u32>) {
    let mut pattern = SparsityPattern::empty(nrows, ncols);
    let mut pos = Vec::new();
    let mut nodes = Vec::new();
    for (k, &(r, c, node)) in sorted.iter().enumerate() {
        let new = k == 0 || (sorted[k - 1].0, sorted[k - 1].1) != (r, c);
        if new {
            pattern.rows.push(r);
            pattern.cols.push(c);
        }
        if let Some(node) = node {
            pos.push(pattern.nnz() - 1);
            nodes.push(node);
        }
    }
    (pattern, pos, nodes)
}

/// Position of `(r, c)` in a pattern sorted row-major (`row_major`) or column-major.
fn position(p: &SparsityPattern, r: usize, c: usize, row_major: bool) -> usize {
    let key = |k: usize| {
        if row_major {
            (p.rows[k], p.cols[k])
        } else {
            (p.cols[k], p.rows[k])
        }
    };
    let target = if row_major { (r, c) } else { (c, r) };
    let (mut lo, mut hi) = (0, p.nnz());
    while lo < hi {
        let mid = (lo + hi) / 2;
        if key(mid) < target {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Copies the tape outputs `slots` to their `positions` in `out`: straight
/// over when `in_order`, else scattered (after zeroing when custom terms
/// add to `out` later).
fn copy_entries(
    work: &[f64],
    slots: &[u32],
    positions: &[usize],
    (in_order, custom): (bool, bool),
    out: &mut [f64],
) {
    if in_order {
        Tape::gather(work, slots, out);
    } else {
        if custom {
            out.iter_mut().for_each(|v| *v = 0.0);
        }
        Tape::scatter(work, slots, positions, out);
    }
}

/// True when `positions` is `0, 1, ..., len − 1`.
fn in_order(positions: &[usize], len: usize) -> bool {
    positions.len() == len && positions.iter().enumerate().all(|(k, &p)| k == p)
}

fn resize(v: &mut Vec<f64>, len: usize) {
    if v.len() != len {
        v.resize(len, 0.0);
    }
}

impl Nlp for Problem {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: self.n,
            m: self.m,
            jacobian: self.jacobian.clone(),
            hessian: self.hessian.clone(),
        }
    }

    fn structure_id(&self) -> Option<u64> {
        Some(self.structure_id)
    }

    /// No symbolic gradient entry (the cost terms folded to a constant)
    /// and no custom cost term.
    fn objective_is_constant(&self) -> bool {
        self.grad_vars.is_empty() && !self.customs.iter().any(|c| c.cost)
    }

    /// `eval` ends with a finiteness check of every requested output
    /// (custom terms included), which names the offending term.
    fn outputs_checked_finite(&self) -> bool {
        true
    }

    fn bounds(&self, out: &mut NlpBounds) {
        out.x_lower.clone_from(&self.x_lower);
        out.x_upper.clone_from(&self.x_upper);
        out.g_lower.clone_from(&self.g_lower);
        out.g_upper.clone_from(&self.g_upper);
    }

    fn initial_point(&self, out: &mut Iterate) {
        out.x.clone_from(&self.x_init);
        out.lambda = None;
        out.z_lower = None;
        out.z_upper = None;
    }

    fn eval(
        &mut self,
        x: &[f64],
        request: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        if x.len() != self.n {
            return Err(EvalError::WrongLength {
                expected: self.n,
                got: x.len(),
            });
        }
        if let Some(h) = request.hessian {
            if h.lambda.len() != self.m {
                return Err(EvalError::WrongLength {
                    expected: self.m,
                    got: h.lambda.len(),
                });
            }
            self.params[0] = h.objective_factor;
            self.params[1..].copy_from_slice(h.lambda);
        }
        resize(&mut out.gradient, self.n);
        resize(&mut out.constraints, self.m);
        resize(&mut out.jacobian, self.jacobian.nnz());
        resize(&mut out.hessian, self.hessian.nnz());
        let first_order = request.gradient || request.jacobian;
        let tape = if request.hessian.is_some() {
            &mut self.full
        } else if first_order {
            &mut self.first
        } else {
            &mut self.values
        };
        tape.tape.run(x, &self.params, &mut tape.work);
        let tape = &*tape;
        if request.objective {
            out.objective = tape.value(0);
        }
        let work = &tape.work;
        if request.constraints {
            let slots = tape.slots(1..1 + self.sym_rows.len());
            Tape::scatter(work, slots, &self.sym_rows, &mut out.constraints);
        }
        let base = 1 + self.sym_rows.len();
        if request.gradient {
            out.gradient.iter_mut().for_each(|g| *g = 0.0);
            let slots = tape.slots(base..base + self.grad_vars.len());
            Tape::scatter(work, slots, &self.grad_vars, &mut out.gradient);
        }
        let base = base + self.grad_vars.len();
        if request.jacobian {
            let slots = tape.slots(base..base + self.jac_pos.len());
            let order = (self.jac_in_order, self.custom_jac);
            copy_entries(work, slots, &self.jac_pos, order, &mut out.jacobian);
        }
        let base = base + self.jac_pos.len();
        if request.hessian.is_some() {
            let slots = tape.slots(base..base + self.hess_pos.len());
            let order = (self.hess_in_order, self.custom_hess);
            copy_entries(work, slots, &self.hess_pos, order, &mut out.hessian);
        }
        if !self.customs.is_empty() {
            self.eval_customs(x, request, out)?;
        }
        self.check_finite(x, request, out)
    }
}
