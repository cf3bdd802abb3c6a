//! Options of the active-set QP solver.

use super::QpError;

/// Options of [`super::ActiveSetQp`] (tolerances in the QP's units).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct ActiveSetSettings {
    /// Working-set changes (factorisations with a new working set) per
    /// solve before giving up. Default `50`.
    pub max_iter: usize,
    /// A row counts as violated (and enters the working set) beyond this,
    /// relative to `1 + |bound|`; also the feasibility tolerance of the
    /// result. Default `1e-9`.
    pub primal_tol: f64,
    /// A working row leaves when its multiplier has the wrong sign by more
    /// than this (relative to `1 + ‖q‖∞`); also the stationarity and sign
    /// tolerance of the result. Default `1e-9`.
    pub dual_tol: f64,
    /// Static regularisation `δ_c` of the working rows' pivots, relative to
    /// each row's largest entry (raised ×100, up to `1e-5`, after a zero
    /// pivot on a row). Default `1e-8`.
    pub constraint_regularization: f64,
    /// Static regularisation `ε` added to the Hessian diagonal of the
    /// factorised matrix only (with `δ_c` it makes the matrix quasi-definite
    /// where `H` is convex, so that the fixed pivot order meets no zero
    /// pivot on variables without curvature); iterative refinement removes
    /// it. Default `1e-8`.
    pub hessian_static_regularization: f64,
    /// First Hessian shift `δ_w` tried when the inertia is wrong. Default `1e-4`.
    pub hessian_regularization_initial: f64,
    /// Largest Hessian shift before giving up. Default `1e20`.
    pub hessian_regularization_max: f64,
    /// Iterative-refinement steps per solve (against the unregularised
    /// matrix; stops earlier when the residual stalls). Default `10`.
    pub refinement_steps: usize,
}

impl Default for ActiveSetSettings {
    fn default() -> Self {
        Self {
            max_iter: 50,
            primal_tol: 1e-9,
            dual_tol: 1e-9,
            constraint_regularization: 1e-8,
            hessian_static_regularization: 1e-8,
            hessian_regularization_initial: 1e-4,
            hessian_regularization_max: 1e20,
            refinement_steps: 10,
        }
    }
}

impl ActiveSetSettings {
    /// Checks every field's range.
    ///
    /// # Errors
    /// [`QpError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), QpError> {
        let positive = [
            ("primal_tol", self.primal_tol),
            ("dual_tol", self.dual_tol),
            ("constraint_regularization", self.constraint_regularization),
            (
                "hessian_static_regularization",
                self.hessian_static_regularization,
            ),
            (
                "hessian_regularization_initial",
                self.hessian_regularization_initial,
            ),
            (
                "hessian_regularization_max",
                self.hessian_regularization_max,
            ),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(QpError::InvalidSetting {
                    name,
                    reason: format!("must be finite and > 0, got {value}"),
                });
            }
        }
        if self.hessian_regularization_initial > self.hessian_regularization_max {
            return Err(QpError::InvalidSetting {
                name: "hessian_regularization_initial",
                reason: "must not exceed hessian_regularization_max".to_string(),
            });
        }
        if self.max_iter == 0 {
            return Err(QpError::InvalidSetting {
                name: "max_iter",
                reason: "must be at least 1".to_string(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_fields_are_named() {
        assert!(ActiveSetSettings::default().validate().is_ok());
        let s = ActiveSetSettings {
            dual_tol: -1.0,
            ..ActiveSetSettings::default()
        };
        assert!(matches!(
            s.validate(),
            Err(QpError::InvalidSetting {
                name: "dual_tol",
                ..
            })
        ));
        let s = ActiveSetSettings {
            max_iter: 0,
            ..ActiveSetSettings::default()
        };
        assert!(s.validate().is_err());
    }
}
