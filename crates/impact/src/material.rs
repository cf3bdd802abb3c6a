//! Contact parameters shared by all impact models.

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, ImpactError};

/// Material parameters of a contact.
///
/// Every model reads `restitution` and `friction`; only the compliant model
/// reads `stiffness_ratio`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ContactMaterial {
    /// Coefficient of restitution `e ∈ [0, 1]`, dimensionless. The compliant
    /// model reads it as Stronge's *energetic* coefficient (`e²` is the ratio
    /// of normal-spring energy released in restitution to energy stored in
    /// compression); the algebraic baselines as Newton's kinematic one (for a
    /// decoupled normal direction the two coincide). Default 0.5.
    pub restitution: f64,
    /// Coulomb friction coefficient `μ ≥ 0`, dimensionless. Default 0.3.
    pub friction: f64,
    /// Stiffness ratio `η₀ = √(K_n / K_t)` of the normal and tangential
    /// virtual springs, dimensionless, > 0. Default `√((2 − ν)/(2(1 − ν)))`
    /// with Poisson's ratio `ν = 0.3` (Mindlin's elastic contact), ≈ 1.102.
    pub stiffness_ratio: f64,
}

/// Mindlin's stiffness ratio `√(K_n/K_t) = √((2 − ν)/(2(1 − ν)))` for a
/// Poisson ratio `nu` in [0, 0.5).
pub fn mindlin_stiffness_ratio(nu: f64) -> f64 {
    ((2.0 - nu) / (2.0 * (1.0 - nu))).sqrt()
}

impl Default for ContactMaterial {
    fn default() -> Self {
        Self {
            restitution: 0.5,
            friction: 0.3,
            stiffness_ratio: mindlin_stiffness_ratio(0.3),
        }
    }
}

impl ContactMaterial {
    /// A validated material with restitution `e`, friction `mu` and stiffness
    /// ratio `eta0`.
    ///
    /// # Errors
    /// See [`ContactMaterial::validate`].
    pub fn new(e: f64, mu: f64, eta0: f64) -> Result<Self, ImpactError> {
        let m = Self {
            restitution: e,
            friction: mu,
            stiffness_ratio: eta0,
        };
        m.validate()?;
        Ok(m)
    }

    /// The same material with another coefficient of restitution.
    #[must_use]
    pub fn with_restitution(mut self, e: f64) -> Self {
        self.restitution = e;
        self
    }

    /// The same material with another friction coefficient.
    #[must_use]
    pub fn with_friction(mut self, mu: f64) -> Self {
        self.friction = mu;
        self
    }

    /// The same material with another stiffness ratio `η₀`.
    #[must_use]
    pub fn with_stiffness_ratio(mut self, eta0: f64) -> Self {
        self.stiffness_ratio = eta0;
        self
    }

    /// Checks the ranges.
    ///
    /// # Errors
    /// [`ImpactError::NotFinite`], [`ImpactError::RestitutionOutOfRange`],
    /// [`ImpactError::NegativeFriction`] or
    /// [`ImpactError::NonPositiveParameter`] (stiffness ratio).
    pub fn validate(&self) -> Result<(), ImpactError> {
        ensure_finite("restitution", self.restitution)?;
        ensure_finite("friction", self.friction)?;
        ensure_finite("stiffness ratio", self.stiffness_ratio)?;
        if !(0.0..=1.0).contains(&self.restitution) {
            return Err(ImpactError::RestitutionOutOfRange {
                e: self.restitution,
            });
        }
        if self.friction < 0.0 {
            return Err(ImpactError::NegativeFriction { mu: self.friction });
        }
        if self.stiffness_ratio <= 0.0 {
            return Err(ImpactError::NonPositiveParameter {
                name: "stiffness ratio",
                value: self.stiffness_ratio,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_checked() {
        assert!(ContactMaterial::default().validate().is_ok());
        assert!(matches!(
            ContactMaterial::new(1.1, 0.3, 1.0),
            Err(ImpactError::RestitutionOutOfRange { .. })
        ));
        assert!(matches!(
            ContactMaterial::new(-0.1, 0.3, 1.0),
            Err(ImpactError::RestitutionOutOfRange { .. })
        ));
        assert!(matches!(
            ContactMaterial::new(0.5, -0.3, 1.0),
            Err(ImpactError::NegativeFriction { .. })
        ));
        assert!(matches!(
            ContactMaterial::new(0.5, 0.3, 0.0),
            Err(ImpactError::NonPositiveParameter { .. })
        ));
        assert!(matches!(
            ContactMaterial::new(f64::NAN, 0.3, 1.0),
            Err(ImpactError::NotFinite { .. })
        ));
    }

    #[test]
    fn mindlin_ratio_for_incompressible_and_cork() {
        assert!((mindlin_stiffness_ratio(0.0) - 1.0).abs() < 1e-15);
        assert!(mindlin_stiffness_ratio(0.3) > 1.0);
    }
}
