//! The problem as the IPM core sees it: cached dimensions and bounds, an
//! evaluation that checks finiteness, and gradient-based scaling.

use crate::linalg::max_abs;
use crate::nlp::{
    first_non_finite, EvalError, EvalOutput, EvalRequest, HessianRequest, Nlp, NlpBounds, NlpDims,
};

/// What the IPM core iterates on: the user's problem behind scaling, or
/// the restoration problem built on top of it.
pub(crate) trait IpmProblem {
    /// Sizes and sparsity (cached).
    fn dims(&self) -> &NlpDims;
    /// Bounds (cached, in the scaled space).
    fn bounds(&self) -> &NlpBounds;
    /// Evaluates at `x`; non-finite results are errors naming the quantity.
    fn eval(
        &mut self,
        x: &[f64],
        request: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError>;
    /// For the restoration problem: the objective of the problem being
    /// restored at the last point whose values were evaluated.
    fn restored_objective(&self) -> Option<f64> {
        None
    }
}

/// The user's problem with `f̃ = s_f f` and `g̃_i = s_i g_i`.
pub(crate) struct ScaledNlp<'a> {
    nlp: &'a mut dyn Nlp,
    dims: NlpDims,
    bounds: NlpBounds,
    /// Objective scale `s_f`.
    pub objective_scale: f64,
    /// Constraint scales `s_i`.
    pub constraint_scale: Vec<f64>,
    lambda_buffer: Vec<f64>,
    /// Every scale is 1 (nothing to apply).
    unit_scaling: bool,
}

impl<'a> ScaledNlp<'a> {
    /// Wraps `nlp` with unit scaling.
    pub fn new(nlp: &'a mut dyn Nlp, dims: NlpDims, bounds: NlpBounds) -> Self {
        let m = dims.m;
        Self {
            nlp,
            dims,
            bounds,
            objective_scale: 1.0,
            constraint_scale: vec![1.0; m],
            lambda_buffer: vec![0.0; m],
            unit_scaling: true,
        }
    }

    /// Whether the user's problem promises a constant objective
    /// ([`Nlp::objective_is_constant`]).
    pub fn objective_is_constant(&self) -> bool {
        self.nlp.objective_is_constant()
    }

    /// Gives back the structure passed to [`ScaledNlp::new`].
    pub fn into_dims(self) -> NlpDims {
        self.dims
    }

    /// Ipopt's gradient-based scaling: each of `f` and `g_i` is scaled so
    /// that its largest gradient entry at `x` is at most `max_gradient`
    /// (never scaled up). Evaluates first derivatives at `x`.
    pub fn set_gradient_scaling(
        &mut self,
        x: &[f64],
        max_gradient: f64,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        self.eval(x, &EvalRequest::first_order(), out)?;
        let g_max = out.gradient.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        self.objective_scale = if g_max > max_gradient {
            max_gradient / g_max
        } else {
            1.0
        };
        let row_max = row_maxima(self.dims.m, &self.dims.jacobian.rows, &out.jacobian);
        for (i, rm) in row_max.iter().enumerate() {
            let s = if *rm > max_gradient {
                max_gradient / rm
            } else {
                1.0
            };
            self.constraint_scale[i] *= s;
            self.bounds.g_lower[i] *= s;
            self.bounds.g_upper[i] *= s;
        }
        self.unit_scaling =
            self.objective_scale == 1.0 && self.constraint_scale.iter().all(|&s| s == 1.0);
        Ok(())
    }
}

/// Largest `|value|` of each of `m` rows. Entries of one row usually come
/// together (row-major Jacobians), so the running maximum stays in a
/// register until the row changes.
fn row_maxima(m: usize, rows: &[usize], values: &[f64]) -> Vec<f64> {
    let mut row_max = vec![0.0f64; m];
    let mut current = (usize::MAX, 0.0f64);
    let flush = |(r, v): (usize, f64), row_max: &mut [f64]| {
        if let Some(rm) = row_max.get_mut(r) {
            *rm = rm.max(v);
        }
    };
    for (&r, v) in rows.iter().zip(values) {
        if r != current.0 {
            flush(current, &mut row_max);
            current = (r, 0.0);
        }
        current.1 = max_abs(current.1, *v);
    }
    flush(current, &mut row_max);
    row_max
}

impl ScaledNlp<'_> {
    /// Applies the scaling to the requested parts of an unscaled
    /// evaluation (the Hessian is scaled through its request).
    pub fn scale_output(&self, request: &EvalRequest<'_>, out: &mut EvalOutput) {
        if self.unit_scaling {
            return;
        }
        let sf = self.objective_scale;
        if request.objective {
            out.objective *= sf;
        }
        if request.gradient {
            out.gradient.iter_mut().for_each(|g| *g *= sf);
        }
        if request.constraints {
            for (g, s) in out.constraints.iter_mut().zip(&self.constraint_scale) {
                *g *= s;
            }
        }
        if request.jacobian {
            for (v, &r) in out.jacobian.iter_mut().zip(&self.dims.jacobian.rows) {
                *v *= self.constraint_scale.get(r).copied().unwrap_or(1.0);
            }
        }
    }
}

/// Returns an error naming the first non-finite entry of `values`.
pub(crate) fn check_finite(
    values: &[f64],
    what: &str,
    quantity: &str,
    x: &[f64],
) -> Result<(), EvalError> {
    match first_non_finite(values) {
        None => Ok(()),
        Some(k) => Err(EvalError::NonFinite {
            term: format!("{what}[{k}]"),
            quantity: quantity.to_string(),
            x: x.to_vec(),
        }),
    }
}

/// Checks every requested output of an evaluation for finiteness.
pub(crate) fn check_outputs(
    x: &[f64],
    request: &EvalRequest<'_>,
    out: &EvalOutput,
) -> Result<(), EvalError> {
    if request.objective {
        check_finite(&[out.objective], "objective", "value", x)?;
    }
    if request.gradient {
        check_finite(&out.gradient, "objective gradient", "gradient", x)?;
    }
    if request.constraints {
        check_finite(&out.constraints, "constraint", "value", x)?;
    }
    if request.jacobian {
        check_finite(&out.jacobian, "jacobian entry", "jacobian", x)?;
    }
    if request.hessian.is_some() {
        check_finite(&out.hessian, "hessian entry", "hessian", x)?;
    }
    Ok(())
}

impl IpmProblem for ScaledNlp<'_> {
    fn dims(&self) -> &NlpDims {
        &self.dims
    }

    fn bounds(&self) -> &NlpBounds {
        &self.bounds
    }

    fn eval(
        &mut self,
        x: &[f64],
        request: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        let hessian = match request.hessian {
            Some(h) => {
                for ((b, l), s) in self
                    .lambda_buffer
                    .iter_mut()
                    .zip(h.lambda)
                    .zip(&self.constraint_scale)
                {
                    *b = l * s;
                }
                Some(HessianRequest {
                    objective_factor: h.objective_factor * self.objective_scale,
                    lambda: &self.lambda_buffer,
                })
            }
            None => None,
        };
        let scaled_request = EvalRequest {
            hessian,
            ..*request
        };
        self.nlp.eval(x, &scaled_request, out)?;
        if out.gradient.len() != self.dims.n
            || out.constraints.len() != self.dims.m
            || out.jacobian.len() != self.dims.jacobian.nnz()
            || out.hessian.len() != self.dims.hessian.nnz()
        {
            return Err(EvalError::User {
                term: "evaluation buffers".to_string(),
                message: "the problem resized its output buffers".to_string(),
            });
        }
        // A problem that checks its own outputs has already failed on a
        // non-finite one.
        if !self.nlp.outputs_checked_finite() {
            check_outputs(x, request, out)?;
        }
        self.scale_output(request, out);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::row_maxima;

    #[test]
    fn row_maxima_in_any_entry_order() {
        let rows = [0, 0, 2, 1, 0, 2];
        let values = [1.0, -3.0, 0.5, -2.0, 2.5, -4.0];
        assert_eq!(row_maxima(4, &rows, &values), vec![3.0, 2.0, 4.0, 0.0]);
        assert_eq!(row_maxima(2, &[], &[]), vec![0.0, 0.0]);
    }
}
