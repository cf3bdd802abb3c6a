//! A derivative checker for any [`Nlp`], in the spirit of Ipopt's
//! `derivative_test`: central finite differences at a point, compared with
//! the problem's gradient, Jacobian and Hessian of the Lagrangian.
//!
//! With step `h_j = step · max(1, |x_j|)` the central difference
//! `(φ(x + h_j e_j) - φ(x - h_j e_j)) / 2h_j` has error `O(h²)`:
//! - `∇f` from differences of `f`,
//! - column `j` of `J` from differences of `g`,
//! - column `j` of `∇²L` from differences of `∇L = σ ∇f + Jᵀ λ` (so the
//!   Hessian is checked against the problem's own first derivatives, which
//!   are checked first).
//!
//! Each entry's error is `|analytic - fd| / max(1, |fd|)`. Entries missing
//! from the declared sparsity (analytic value taken as 0) are reported
//! with `in_structure = false`, so a wrong structure is caught too.

use crate::nlp::{EvalError, EvalOutput, EvalRequest, HessianRequest, Nlp, NlpDims};
use thiserror::Error;

/// Settings of [`check_derivatives`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct DerivativeCheckSettings {
    /// Relative finite-difference step (default `1e-6`); the step on
    /// variable `j` is `step · max(1, |x_j|)`.
    pub step: f64,
    /// Largest accepted error (default `1e-5`, see the module docs).
    pub tolerance: f64,
    /// How many of the worst entries to report (default 10).
    pub max_reported: usize,
    /// Whether to check the Hessian (default `true`).
    pub check_hessian: bool,
    /// Objective factor `σ` of the Lagrangian (default 1).
    pub objective_factor: f64,
    /// Multipliers `λ` (length `m`); default `None` uses `λ_i = cos(1.3 i + 0.7)`.
    pub lambda: Option<Vec<f64>>,
}

impl Default for DerivativeCheckSettings {
    fn default() -> Self {
        Self {
            step: 1e-6,
            tolerance: 1e-5,
            max_reported: 10,
            check_hessian: true,
            objective_factor: 1.0,
            lambda: None,
        }
    }
}

impl DerivativeCheckSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`DerivativeCheckError::InvalidSettings`] for a non-positive or
    /// non-finite step or tolerance, or a non-finite `σ` or `λ`.
    pub fn validate(&self) -> Result<(), DerivativeCheckError> {
        let bad = |what: &str| {
            Err(DerivativeCheckError::InvalidSettings {
                what: what.to_owned(),
            })
        };
        if !(self.step.is_finite() && self.step > 0.0) {
            return bad("step must be finite and positive");
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad("tolerance must be finite and positive");
        }
        if !self.objective_factor.is_finite() {
            return bad("objective_factor must be finite");
        }
        if self
            .lambda
            .as_ref()
            .is_some_and(|l| l.iter().any(|v| !v.is_finite()))
        {
            return bad("lambda must be finite");
        }
        Ok(())
    }
}

/// Which derivative an entry belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum DerivativeKind {
    /// `∂f/∂x_col` (row is 0).
    Gradient,
    /// `∂g_row/∂x_col`.
    Jacobian,
    /// `∂²L/∂x_row ∂x_col`, `row ≥ col`.
    Hessian,
}

/// One compared entry.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DerivativeEntry {
    /// Which derivative.
    pub kind: DerivativeKind,
    /// Row index.
    pub row: usize,
    /// Column index.
    pub col: usize,
    /// The problem's value (0 when not in the structure).
    pub analytic: f64,
    /// The finite-difference estimate.
    pub finite_difference: f64,
    /// `|analytic - fd| / max(1, |fd|)`.
    pub error: f64,
    /// Whether the entry is in the declared sparsity pattern.
    pub in_structure: bool,
}

/// Outcome of [`check_derivatives`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DerivativeCheckReport {
    /// The worst entries, worst first (at most `max_reported`).
    pub worst: Vec<DerivativeEntry>,
    /// Largest gradient error.
    pub max_error_gradient: f64,
    /// Largest Jacobian error.
    pub max_error_jacobian: f64,
    /// Largest Hessian error (0 when not checked).
    pub max_error_hessian: f64,
    /// Number of entries above the tolerance.
    pub n_failed: usize,
    /// The tolerance used.
    pub tolerance: f64,
    /// Whether every entry is within the tolerance.
    pub passed: bool,
}

/// Why the check could not run.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DerivativeCheckError {
    /// The point or the multipliers have the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    WrongLength {
        /// Which vector.
        what: String,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// Invalid settings.
    #[error("invalid derivative-check settings: {what}")]
    InvalidSettings {
        /// What is wrong.
        what: String,
    },
    /// An evaluation failed (at `x` or a perturbed point).
    #[error(transparent)]
    Eval(#[from] EvalError),
}

/// Collects the worst entries.
struct Tally {
    worst: Vec<DerivativeEntry>,
    keep: usize,
    tolerance: f64,
    n_failed: usize,
    max: [f64; 3],
}

impl Tally {
    fn push(&mut self, entry: DerivativeEntry) {
        let k = entry.kind as usize;
        if entry.error > self.max[k] || entry.error.is_nan() {
            self.max[k] = if entry.error.is_nan() {
                f64::INFINITY
            } else {
                entry.error
            };
        }
        if entry.error.is_nan() || entry.error > self.tolerance {
            self.n_failed += 1;
        }
        if self.keep == 0 {
            return;
        }
        self.worst.push(entry);
        if self.worst.len() >= 2 * self.keep {
            self.trim();
        }
    }

    fn trim(&mut self) {
        let key = |e: &DerivativeEntry| {
            if e.error.is_nan() {
                f64::INFINITY
            } else {
                e.error
            }
        };
        self.worst.sort_by(|a, b| key(b).total_cmp(&key(a)));
        self.worst.truncate(self.keep);
    }

    fn compare(
        &mut self,
        kind: DerivativeKind,
        row: usize,
        col: usize,
        analytic: Option<f64>,
        fd: f64,
    ) {
        let a = analytic.unwrap_or(0.0);
        let error = (a - fd).abs() / fd.abs().max(1.0);
        self.push(DerivativeEntry {
            kind,
            row,
            col,
            analytic: a,
            finite_difference: fd,
            error,
            in_structure: analytic.is_some(),
        });
    }
}

/// Dense columns of a triplet matrix: for each column, `(row, value)`.
fn columns(ncols: usize, rows: &[usize], cols: &[usize], values: &[f64]) -> Vec<Vec<(usize, f64)>> {
    let mut out = vec![Vec::new(); ncols];
    for ((&r, &c), &v) in rows.iter().zip(cols).zip(values) {
        if let Some(col) = out.get_mut(c) {
            col.push((r, v));
        }
    }
    out
}

/// Gradient of the Lagrangian `σ ∇f + Jᵀ λ` from a first-order output
/// (`grad` has length `n`; out-of-range triplets are ignored).
pub fn lagrangian_gradient(
    dims: &NlpDims,
    out: &EvalOutput,
    sigma: f64,
    lambda: &[f64],
    grad: &mut [f64],
) {
    for (g, &df) in grad.iter_mut().zip(&out.gradient) {
        *g = sigma * df;
    }
    for ((&r, &c), &v) in dims
        .jacobian
        .rows
        .iter()
        .zip(&dims.jacobian.cols)
        .zip(&out.jacobian)
    {
        if let (Some(g), Some(&l)) = (grad.get_mut(c), lambda.get(r)) {
            *g += l * v;
        }
    }
}

/// Compares the derivatives of `nlp` at `x` with central finite differences.
///
/// Costs `2n` value evaluations and, with the Hessian, `2n` first-order
/// evaluations.
///
/// # Errors
/// [`DerivativeCheckError::WrongLength`], invalid settings, or the first
/// evaluation error.
///
/// # Example
/// ```
/// use hybrid_to::derivative_check::{check_derivatives, DerivativeCheckSettings};
/// let mut chain = hybrid_to::problems::hanging_chain(10)?;
/// let x: Vec<f64> = (0..44).map(|i| 0.1 * i as f64).collect();
/// let report = check_derivatives(&mut chain, &x, &DerivativeCheckSettings::default())?;
/// assert!(report.passed, "{report:?}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn check_derivatives<P: Nlp + ?Sized>(
    nlp: &mut P,
    x: &[f64],
    settings: &DerivativeCheckSettings,
) -> Result<DerivativeCheckReport, DerivativeCheckError> {
    settings.validate()?;
    let dims = nlp.dims();
    let (n, m) = (dims.n, dims.m);
    if x.len() != n {
        return Err(DerivativeCheckError::WrongLength {
            what: "x".to_owned(),
            expected: n,
            got: x.len(),
        });
    }
    let lambda: Vec<f64> = match &settings.lambda {
        Some(l) if l.len() != m => {
            return Err(DerivativeCheckError::WrongLength {
                what: "lambda".to_owned(),
                expected: m,
                got: l.len(),
            })
        }
        Some(l) => l.clone(),
        None => (0..m).map(|i| (1.3 * i as f64 + 0.7).cos()).collect(),
    };
    let sigma = settings.objective_factor;
    let mut base = EvalOutput::new(&dims);
    let full = EvalRequest {
        hessian: settings.check_hessian.then_some(HessianRequest {
            objective_factor: sigma,
            lambda: &lambda,
        }),
        ..EvalRequest::first_order()
    };
    nlp.eval(x, &full, &mut base)?;
    let jac_cols = columns(n, &dims.jacobian.rows, &dims.jacobian.cols, &base.jacobian);
    let hess_cols = columns(n, &dims.hessian.rows, &dims.hessian.cols, &base.hessian);

    let mut tally = Tally {
        worst: Vec::new(),
        keep: settings.max_reported,
        tolerance: settings.tolerance,
        n_failed: 0,
        max: [0.0; 3],
    };
    let mut plus = EvalOutput::new(&dims);
    let mut minus = EvalOutput::new(&dims);
    let mut xp = x.to_vec();
    let mut dense = vec![None; n.max(m)];
    let mut grad_plus = vec![0.0; n];
    let mut grad_minus = vec![0.0; n];
    let values_request = EvalRequest::values();
    let first_request = EvalRequest::first_order();
    for j in 0..n {
        let h = settings.step * x[j].abs().max(1.0);
        let request = if settings.check_hessian {
            &first_request
        } else {
            &values_request
        };
        xp[j] = x[j] + h;
        nlp.eval(&xp, request, &mut plus)?;
        xp[j] = x[j] - h;
        nlp.eval(&xp, request, &mut minus)?;
        xp[j] = x[j];
        let inv = 1.0 / (2.0 * h);

        tally.compare(
            DerivativeKind::Gradient,
            0,
            j,
            Some(base.gradient[j]),
            (plus.objective - minus.objective) * inv,
        );

        // Jacobian column j.
        for &(r, v) in &jac_cols[j] {
            if let Some(d) = dense.get_mut(r) {
                *d = Some(v);
            }
        }
        for (r, slot) in dense.iter_mut().enumerate().take(m) {
            let fd = (plus.constraints[r] - minus.constraints[r]) * inv;
            let analytic = slot.take();
            if analytic.is_some() || fd != 0.0 {
                tally.compare(DerivativeKind::Jacobian, r, j, analytic, fd);
            }
        }

        if settings.check_hessian {
            lagrangian_gradient(&dims, &plus, sigma, &lambda, &mut grad_plus);
            lagrangian_gradient(&dims, &minus, sigma, &lambda, &mut grad_minus);
            for &(r, v) in &hess_cols[j] {
                if let Some(d) = dense.get_mut(r) {
                    *d = Some(v);
                }
            }
            for r in j..n {
                let fd = (grad_plus[r] - grad_minus[r]) * inv;
                let analytic = dense[r].take();
                if analytic.is_some() || fd != 0.0 {
                    tally.compare(DerivativeKind::Hessian, r, j, analytic, fd);
                }
            }
        }
    }
    tally.trim();
    Ok(DerivativeCheckReport {
        passed: tally.n_failed == 0,
        worst: tally.worst,
        max_error_gradient: tally.max[0],
        max_error_jacobian: tally.max[1],
        max_error_hessian: tally.max[2],
        n_failed: tally.n_failed,
        tolerance: settings.tolerance,
    })
}
