//! The per-iteration record (Ipopt's iteration table).

/// One row of the iteration table, as Ipopt prints it.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct IterationRecord {
    /// Iteration number (restoration iterations included).
    pub iter: usize,
    /// Unscaled objective (in restoration: the restoration objective).
    pub objective: f64,
    /// Scaled constraint violation (max-norm).
    pub inf_pr: f64,
    /// Scaled dual infeasibility (max-norm).
    pub inf_du: f64,
    /// Barrier parameter.
    pub mu: f64,
    /// Max-norm of the primal step.
    pub step_norm: f64,
    /// Primal regularisation `δ_w` (0 if none).
    pub regularisation: f64,
    /// Dual step length.
    pub alpha_du: f64,
    /// Primal step length.
    pub alpha_pr: f64,
    /// Line-search trials.
    pub ls: usize,
    /// Iteration of the restoration phase.
    pub restoration: bool,
}

impl IterationRecord {
    /// Emits the record through `tracing` (INFO if `loud`, else DEBUG).
    pub(crate) fn emit(&self, loud: bool) {
        let lg = |v: f64| {
            if v > 0.0 {
                v.log10()
            } else {
                f64::NEG_INFINITY
            }
        };
        let tag = if self.restoration { "r" } else { " " };
        let line = format!(
            "{:4}{tag} {:+.7e} {:.2e} {:.2e} {:5.1} {:.2e} {:5.1} {:.2e} {:.2e} {:2}",
            self.iter,
            self.objective,
            self.inf_pr,
            self.inf_du,
            lg(self.mu),
            self.step_norm,
            lg(self.regularisation),
            self.alpha_du,
            self.alpha_pr,
            self.ls
        );
        if loud {
            tracing::info!(target: "hybrid_to::ipm", "{line}");
        } else {
            tracing::debug!(target: "hybrid_to::ipm", "{line}");
        }
    }
}

/// The header matching [`IterationRecord::emit`].
pub(crate) fn emit_header(loud: bool) {
    let h = "iter    objective    inf_pr   inf_du lg(mu)  ||d||  lg(rg) alpha_du alpha_pr ls";
    if loud {
        tracing::info!(target: "hybrid_to::ipm", "{h}");
    } else {
        tracing::debug!(target: "hybrid_to::ipm", "{h}");
    }
}
