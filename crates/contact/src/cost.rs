//! The contact-selection cost of eq. 12.
//!
//! For K contacts with points `p_k` and unit normals `n_k`,
//!
//! ```text
//! e_k = [ w1 (n_k · v_k),  w2 (p_k − p_o),  w3 Σ_{j ∈ adj(k)} (n_k · n_j − cos(2π/K)) ] ∈ R⁵,
//! e   = Σ_k e_kᵀ e_k,
//! ```
//!
//! where `p_o` is the centre of mass and `v_k` the velocity the contact meets: the CoM velocity
//! `v_o` (the paper's form, the default) or the rigid-body point velocity `v_o + ω × (p_k − p_o)`
//! when an angular velocity is given. Adjacency `adj(k)`: none for K = 1, the other contact for
//! K = 2, the ring neighbours `k ± 1 (mod K)` for K ≥ 3.

use nalgebra::{Point3, SVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::ContactError;

/// The residual `e_k` of one contact.
pub type Residual = SVector<f64, 5>;

/// Weights of eq. 12 (dimensionless as used; the terms carry s/m, 1 and 1 units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct CostWeights {
    /// Impulse term (Hypothesis 1): `w1 (n · v)`. Default 2.
    pub w1: f64,
    /// Centre-of-mass distance term (Hypothesis 2): `w2 (p − p_o)`. Default 2.
    pub w2: f64,
    /// Coordination term: `w3 Σ (n_k · n_j − cos 2π/K)`. Default 1.
    pub w3: f64,
}

impl Default for CostWeights {
    fn default() -> Self {
        Self {
            w1: 2.0,
            w2: 2.0,
            w3: 1.0,
        }
    }
}

impl CostWeights {
    /// Weights with the given values.
    pub fn new(w1: f64, w2: f64, w3: f64) -> Self {
        Self { w1, w2, w3 }
    }

    /// Checks that every weight is finite and non-negative.
    ///
    /// # Errors
    /// [`ContactError::InvalidSetting`] naming the bad weight.
    pub fn validate(&self) -> Result<(), ContactError> {
        for (name, value) in [("w1", self.w1), ("w2", self.w2), ("w3", self.w3)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ContactError::InvalidSetting {
                    name,
                    value,
                    requirement: "must be finite and >= 0",
                });
            }
        }
        Ok(())
    }
}

/// The contacts adjacent to contact `k` among `count`: none, the other one, or the ring
/// neighbours.
pub fn adjacent(k: usize, count: usize) -> impl Iterator<Item = usize> {
    let (a, b) = match count {
        0 | 1 => (None, None),
        2 => (Some(1 - k.min(1)), None),
        _ => (Some((k + count - 1) % count), Some((k + 1) % count)),
    };
    a.into_iter().chain(b)
}

/// Everything eq. 12 needs besides the contact points and normals, in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CostModel {
    /// The weights.
    pub weights: CostWeights,
    /// Centre of mass `p_o` (m).
    pub center_of_mass: Point3<f64>,
    /// CoM linear velocity `v_o` (m/s).
    pub linear_velocity: Vector3<f64>,
    /// Angular velocity `ω` (rad/s); `None` uses the CoM velocity for every contact.
    pub angular_velocity: Option<Vector3<f64>>,
}

impl CostModel {
    /// The velocity contact point `p` meets: `v_o`, or `v_o + ω × (p − p_o)`.
    pub fn point_velocity(&self, p: &Point3<f64>) -> Vector3<f64> {
        match self.angular_velocity {
            Some(w) => self.linear_velocity + w.cross(&(p - self.center_of_mass)),
            None => self.linear_velocity,
        }
    }

    /// `cos(2π/K)`, the target of the coordination term.
    pub fn coordination_target(count: usize) -> f64 {
        (std::f64::consts::TAU / count.max(1) as f64).cos()
    }

    /// The residual `e_k`; `points` and `normals` hold all K contacts.
    pub fn residual(&self, k: usize, points: &[Point3<f64>], normals: &[Vector3<f64>]) -> Residual {
        let w = &self.weights;
        let (Some(p), Some(n)) = (points.get(k), normals.get(k)) else {
            return Residual::zeros();
        };
        let target = Self::coordination_target(normals.len());
        let coordination: f64 = adjacent(k, normals.len())
            .filter_map(|j| normals.get(j))
            .map(|nj| n.dot(nj) - target)
            .sum();
        let offset = w.w2 * (p - self.center_of_mass);
        Residual::new(
            w.w1 * n.dot(&self.point_velocity(p)),
            offset.x,
            offset.y,
            offset.z,
            w.w3 * coordination,
        )
    }

    /// The total cost `e = Σ_k e_kᵀ e_k`.
    ///
    /// # Example
    /// ```
    /// use contact::{CostModel, CostWeights};
    /// use nalgebra::{Point3, Vector3};
    /// let model = CostModel {
    ///     weights: CostWeights::default(),
    ///     center_of_mass: Point3::origin(),
    ///     linear_velocity: Vector3::new(1.0, 0.0, 0.0),
    ///     angular_velocity: None,
    /// };
    /// // Two contacts on the ±y faces of the unit cube: only the CoM term remains.
    /// let points = [Point3::new(0.0, 0.5, 0.0), Point3::new(0.0, -0.5, 0.0)];
    /// let normals = [Vector3::y(), -Vector3::y()];
    /// approx::assert_relative_eq!(model.cost(&points, &normals), 2.0 * 4.0 * 0.25, epsilon = 1e-12);
    /// ```
    pub fn cost(&self, points: &[Point3<f64>], normals: &[Vector3<f64>]) -> f64 {
        (0..points.len().min(normals.len()))
            .map(|k| self.residual(k, points, normals).norm_squared())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adjacency_is_empty_single_or_ring() {
        assert_eq!(adjacent(0, 1).count(), 0);
        assert_eq!(adjacent(0, 2).collect::<Vec<_>>(), vec![1]);
        assert_eq!(adjacent(1, 2).collect::<Vec<_>>(), vec![0]);
        assert_eq!(adjacent(0, 4).collect::<Vec<_>>(), vec![3, 1]);
        assert_eq!(adjacent(3, 4).collect::<Vec<_>>(), vec![2, 0]);
    }

    #[test]
    fn rotation_adds_the_point_velocity() {
        let model = CostModel {
            weights: CostWeights::default(),
            center_of_mass: Point3::origin(),
            linear_velocity: Vector3::zeros(),
            angular_velocity: Some(Vector3::z()),
        };
        let v = model.point_velocity(&Point3::new(1.0, 0.0, 0.0));
        approx::assert_relative_eq!(v, Vector3::y(), epsilon = 1e-15);
    }

    #[test]
    fn opposite_normals_zero_the_coordination_term_for_two_contacts() {
        let model = CostModel {
            weights: CostWeights::default(),
            center_of_mass: Point3::origin(),
            linear_velocity: Vector3::zeros(),
            angular_velocity: None,
        };
        let points = [Point3::origin(), Point3::origin()];
        let r = model.residual(0, &points, &[Vector3::x(), -Vector3::x()]);
        approx::assert_relative_eq!(r[4], 0.0, epsilon = 1e-15);
        let r = model.residual(0, &points, &[Vector3::x(), Vector3::x()]);
        approx::assert_relative_eq!(r[4], 2.0, epsilon = 1e-15);
    }

    #[test]
    fn negative_weight_is_rejected() {
        assert!(CostWeights::new(1.0, -1.0, 1.0).validate().is_err());
        assert!(CostWeights::default().validate().is_ok());
    }
}
