//! Everything the IPM core needs for one problem structure, allocated once.

use super::filter::Filter;
use super::kkt::Kkt;
use super::layout::Layout;
use super::log::IterationRecord;
use crate::linalg::LinSolveError;
use crate::nlp::{EvalOutput, NlpBounds, NlpDims};
use std::time::Duration;

/// Iterate, evaluations, directions and the KKT system of one problem.
pub(crate) struct Workspace {
    pub dims: NlpDims,
    /// The [`crate::Nlp::structure_id`] of the last problem solved with it.
    pub structure_id: Option<u64>,
    pub layout: Layout,
    pub kkt: Kkt,
    /// Primal iterate `w = (x, s)`.
    pub w: Vec<f64>,
    /// Constraint multipliers.
    pub y: Vec<f64>,
    /// Lower / upper bound multipliers over `w` (0 where no bound).
    pub zl: Vec<f64>,
    pub zu: Vec<f64>,
    /// Evaluation at the current point, and its residual `c(w)`.
    pub cur: EvalOutput,
    pub c: Vec<f64>,
    /// `cur.hessian` is not the Hessian at the current `w` and `y` (the
    /// derivatives after a step leave it for the next factorisation).
    pub hessian_stale: bool,
    /// Trial point, its evaluation and residual.
    pub w_trial: Vec<f64>,
    pub trial: EvalOutput,
    pub c_trial: Vec<f64>,
    /// Second-order-correction residual.
    pub c_soc: Vec<f64>,
    /// Search direction `[Δw; Δy]` and the bound-multiplier steps.
    pub dir: Vec<f64>,
    pub dzl: Vec<f64>,
    pub dzu: Vec<f64>,
    /// Second-order-correction direction.
    pub dir_soc: Vec<f64>,
    /// `Σ` over `w`.
    pub sigma: Vec<f64>,
    /// Gradient of the barrier objective over `w`.
    pub grad_phi: Vec<f64>,
    /// `Aᵀ y` over `w`.
    pub aty: Vec<f64>,
    pub filter: Filter,
    /// KKT-error references of the adaptive barrier globalisation.
    pub kkt_refs: Vec<f64>,
    pub log: Vec<IterationRecord>,
    pub eval_time: Duration,
    pub linear_time: Duration,
    /// Objective and constraint scales (1 for the restoration problem).
    pub objective_scale: f64,
    pub constraint_scale: Vec<f64>,
    /// Workspace of the restoration problem, created on first use.
    pub resto: Option<Box<Workspace>>,
}

impl Workspace {
    /// Allocates for `dims` (structure identifier `id`) with the bound
    /// structure of `bounds`.
    pub fn new(
        dims: &NlpDims,
        id: Option<u64>,
        bounds: &NlpBounds,
        relax: f64,
    ) -> Result<Self, LinSolveError> {
        let layout = Layout::new(bounds, relax);
        let kkt = Kkt::new(dims, &layout)?;
        let (nw, m) = (layout.nw, dims.m);
        let dim = kkt.dim();
        Ok(Self {
            dims: dims.clone(),
            structure_id: id,
            layout,
            kkt,
            w: vec![0.0; nw],
            y: vec![0.0; m],
            zl: vec![0.0; nw],
            zu: vec![0.0; nw],
            cur: EvalOutput::new(dims),
            c: vec![0.0; m],
            hessian_stale: true,
            w_trial: vec![0.0; nw],
            trial: EvalOutput::new(dims),
            c_trial: vec![0.0; m],
            c_soc: vec![0.0; m],
            dir: vec![0.0; dim],
            dzl: vec![0.0; nw],
            dzu: vec![0.0; nw],
            dir_soc: vec![0.0; dim],
            sigma: vec![0.0; nw],
            grad_phi: vec![0.0; nw],
            aty: vec![0.0; nw],
            filter: Filter::with_capacity(64),
            kkt_refs: Vec::with_capacity(8),
            log: Vec::with_capacity(256),
            eval_time: Duration::ZERO,
            linear_time: Duration::ZERO,
            objective_scale: 1.0,
            constraint_scale: vec![1.0; m],
            resto: None,
        })
    }

    /// True when this workspace fits a problem with `dims` and `bounds`.
    pub fn fits(&self, dims: &NlpDims, id: Option<u64>, bounds: &NlpBounds, relax: f64) -> bool {
        self.fitting_layout(dims, id, bounds, relax).is_some()
    }

    /// The layout of `bounds` when this workspace fits a problem with
    /// `dims` and `bounds` (to install it without building it twice).
    pub fn fitting_layout(
        &self,
        dims: &NlpDims,
        id: Option<u64>,
        bounds: &NlpBounds,
        relax: f64,
    ) -> Option<Layout> {
        if !self.same_structure(dims, id) {
            return None;
        }
        let other = Layout::new(bounds, relax);
        let fits = other.row_slack == self.layout.row_slack
            && other.has_lower == self.layout.has_lower
            && other.has_upper == self.layout.has_upper
            && other.fixed == self.layout.fixed;
        fits.then_some(other)
    }

    /// True when this workspace was built for the structure `dims`: by the
    /// problem's structure identifier when both have one, else by comparing
    /// the patterns.
    pub fn same_structure(&self, dims: &NlpDims, id: Option<u64>) -> bool {
        match (id, self.structure_id) {
            (Some(a), Some(b)) if a == b => true,
            _ => &self.dims == dims,
        }
    }

    /// Installs new bound values (same structure) for a re-solve.
    pub fn set_bounds(&mut self, bounds: &NlpBounds, relax: f64) {
        self.layout = Layout::new(bounds, relax);
    }
}

impl Workspace {
    /// `Jᵀ y` over every column, fixed ones included (for their multipliers), in
    /// one pass over the Jacobian's entries (a pass per fixed column cost more than
    /// the final iteration of a warm re-plan with a few hundred parameters).
    pub fn aty_full(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.dims.n];
        let jacobian = &self.dims.jacobian;
        for ((&r, &c), &v) in jacobian
            .rows
            .iter()
            .zip(&jacobian.cols)
            .zip(&self.cur.jacobian)
        {
            if let (Some(slot), Some(y)) = (out.get_mut(c), self.y.get(r)) {
                *slot += v * y;
            }
        }
        out
    }
}
