//! Contact geometry and the cd-DS step, generic over the scalar so that the
//! same code records the NLP and evaluates the guess.

use super::params::{CONTACT_NORMALS, CONTACT_POINTS};
use hybrid_to::model::Scalar;

/// `R(Θ) = R_z(ψ) R_y(θ) R_x(φ)` (body → world) for `Θ = (ψ, θ, φ)`.
pub fn rotation<S: Scalar>(euler: [S; 3]) -> [[S; 3]; 3] {
    let [psi, theta, phi] = euler;
    let (sz, cz) = (psi.sin(), psi.cos());
    let (sy, cy) = (theta.sin(), theta.cos());
    let (sx, cx) = (phi.sin(), phi.cos());
    [
        [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
        [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
        [-sy, cy * sx, cy * cx],
    ]
}

/// `R v` for a constant body vector `v` (zeros fold away when recording).
pub fn rotate<S: Scalar>(r: &[[S; 3]; 3], v: [f64; 3]) -> [S; 3] {
    let row = |i: usize| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2];
    [row(0), row(1), row(2)]
}

/// World contact point `c_k = p + R r_k` of arm `k`.
pub fn contact_point<S: Scalar>(p: [S; 3], r: &[[S; 3]; 3], k: usize) -> [S; 3] {
    let d = rotate(r, CONTACT_POINTS[k]);
    [p[0] + d[0], p[1] + d[1], p[2] + d[2]]
}

/// World inward normal `n_k = R ν_k` of arm `k`.
pub fn contact_normal<S: Scalar>(r: &[[S; 3]; 3], k: usize) -> [S; 3] {
    rotate(r, CONTACT_NORMALS[k])
}

/// `a · b`.
pub fn dot<S: Scalar>(a: [S; 3], b: [S; 3]) -> S {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Body torque `Σ_k r_k × (Rᵀ F_k)` of the two contact forces.
pub fn contact_torque<S: Scalar>(r: &[[S; 3]; 3], forces: [[S; 3]; 2]) -> [S; 3] {
    let zero = S::from_f64(0.0);
    let mut tau = [zero; 3];
    for (k, f) in forces.iter().enumerate() {
        // Rᵀ F: columns of R dotted with F.
        let fb: [S; 3] = std::array::from_fn(|j| r[0][j] * f[0] + r[1][j] * f[1] + r[2][j] * f[2]);
        let rk = CONTACT_POINTS[k];
        tau[0] += fb[2] * rk[1] - fb[1] * rk[2];
        tau[1] += fb[0] * rk[2] - fb[2] * rk[0];
        tau[2] += fb[1] * rk[0] - fb[0] * rk[1];
    }
    tau
}

/// State of the cd-DS normal-force system at the start of an interval.
#[derive(Debug, Clone, Copy)]
pub struct CdDsStep<S> {
    /// Normal force `F` at the left knot, N.
    pub force: S,
    /// Its rate `Ḟ`, N/s.
    pub rate: S,
    /// `α`, 1/s.
    pub alpha: S,
    /// Target `F̄`, N.
    pub target: S,
    /// Interval duration `dT`, s.
    pub dt: S,
}

impl<S: Scalar> CdDsStep<S> {
    /// Exact solution of `F̈ + 2αḞ + α²F = α²F̄` after `dT`: `(Φ_F, Φ_Ḟ)`.
    pub fn advance(&self) -> (S, S) {
        let e = self.force - self.target;
        let q = self.rate + self.alpha * e;
        let decay = (-(self.alpha * self.dt)).exp();
        let phi_f = self.target + (e + q * self.dt) * decay;
        let phi_rate = (self.rate - self.alpha * q * self.dt) * decay;
        (phi_f, phi_rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_is_orthonormal() {
        let r = rotation([0.3_f64, -0.2, 0.7]);
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3).map(|l| r[l][i] * r[l][j]).sum();
                let expected = if i == j { 1.0 } else { 0.0 };
                assert!((d - expected).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn cd_ds_step_matches_fine_integration() {
        let step = CdDsStep {
            force: 3.0_f64,
            rate: -5.0,
            alpha: 12.0,
            target: 80.0,
            dt: 0.07,
        };
        let (f, fd) = step.advance();
        // RK4 of the second-order system.
        let (a, fbar) = (step.alpha, step.target);
        let rhs = |y: [f64; 2]| [y[1], a * a * (fbar - y[0]) - 2.0 * a * y[1]];
        let mut y = [step.force, step.rate];
        let steps = 10_000;
        let h = step.dt / steps as f64;
        for _ in 0..steps {
            let k1 = rhs(y);
            let k2 = rhs([y[0] + 0.5 * h * k1[0], y[1] + 0.5 * h * k1[1]]);
            let k3 = rhs([y[0] + 0.5 * h * k2[0], y[1] + 0.5 * h * k2[1]]);
            let k4 = rhs([y[0] + h * k3[0], y[1] + h * k3[1]]);
            for i in 0..2 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        assert!((f - y[0]).abs() < 1e-9, "{f} vs {}", y[0]);
        assert!((fd - y[1]).abs() < 1e-7, "{fd} vs {}", y[1]);
    }

    #[test]
    fn torque_of_opposite_tangential_forces_spins_about_z() {
        let r = rotation([0.0_f64, 0.0, 0.0]);
        let tau = contact_torque(&r, [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]);
        assert!((tau[2] - 0.55).abs() < 1e-15 && tau[0].abs() < 1e-15 && tau[1].abs() < 1e-15);
    }
}
