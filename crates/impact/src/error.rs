//! The crate's single error type.

use thiserror::Error;

/// Everything that can go wrong when the crate is fed bad input or when a
/// numerical integration cannot finish.
///
/// Each variant names the offending quantity, so callers can report it.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ImpactError {
    /// A scalar or vector input contains NaN or an infinity.
    #[error("{name} is not finite")]
    NotFinite {
        /// Which input was not finite.
        name: &'static str,
    },
    /// The mass of the body is zero or negative.
    #[error("mass must be positive, got {mass} kg")]
    NonPositiveMass {
        /// The rejected mass in kg.
        mass: f64,
    },
    /// The body-frame inertia is not symmetric positive definite.
    #[error("inertia is not symmetric positive definite (asymmetry {asymmetry:e}, smallest eigenvalue {min_eigenvalue:e} kg m^2)")]
    InertiaNotSpd {
        /// Largest absolute difference between the matrix and its transpose.
        asymmetry: f64,
        /// Smallest eigenvalue of the symmetric part, in kg m^2.
        min_eigenvalue: f64,
    },
    /// A direction vector (normal, tangent, velocity direction) has zero length.
    #[error("{name} has zero length")]
    ZeroDirection {
        /// Which direction was degenerate.
        name: &'static str,
    },
    /// The user-supplied contact tangents are not orthonormal to the normal.
    #[error("contact frame is not orthonormal (worst deviation {deviation:e})")]
    FrameNotOrthonormal {
        /// Largest deviation of the frame's Gram matrix from the identity.
        deviation: f64,
    },
    /// The coefficient of friction is negative.
    #[error("friction coefficient must be >= 0, got {mu}")]
    NegativeFriction {
        /// The rejected coefficient.
        mu: f64,
    },
    /// The coefficient of restitution is outside [0, 1].
    #[error("coefficient of restitution must lie in [0, 1], got {e}")]
    RestitutionOutOfRange {
        /// The rejected coefficient.
        e: f64,
    },
    /// A parameter that must be strictly positive is not.
    #[error("{name} must be positive, got {value}")]
    NonPositiveParameter {
        /// Which parameter was rejected.
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A parameter is outside the range the algorithm supports.
    #[error("{name} = {value} is outside its valid range {range}")]
    ParameterOutOfRange {
        /// Which parameter was rejected.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// Human-readable valid range.
        range: &'static str,
    },
    /// The compliant impact integration hit its step limit before the
    /// normal spring relaxed.
    #[error("compliant impact did not finish within {max_steps} steps")]
    StepLimit {
        /// The step budget that was exhausted.
        max_steps: usize,
    },
    /// The algebraic Newton-Coulomb model found no slipping solution: the
    /// normal impulse would have to be negative (a Painleve-type jam).
    #[error("Newton-Coulomb model jams: the slipping normal impulse has no positive solution (denominator {denominator:e})")]
    NewtonJam {
        /// The normal entry of K (n - mu s) that is not positive.
        denominator: f64,
    },
}

/// Returns an error when `value` is NaN or infinite.
pub(crate) fn ensure_finite(name: &'static str, value: f64) -> Result<(), ImpactError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ImpactError::NotFinite { name })
    }
}

/// Returns an error when any entry of `values` is NaN or infinite.
pub(crate) fn ensure_all_finite<'a>(
    name: &'static str,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), ImpactError> {
    if values.into_iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ImpactError::NotFinite { name })
    }
}

/// Returns an error unless `value` is finite and strictly positive.
pub(crate) fn ensure_positive(name: &'static str, value: f64) -> Result<(), ImpactError> {
    ensure_finite(name, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(ImpactError::NonPositiveParameter { name, value })
    }
}
