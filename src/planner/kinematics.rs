//! Rigid-body kinematics and the cd-DS step, generic over the scalar so the
//! same code records the NLP and evaluates guesses and outputs.
//!
//! Orientation inside the contact phase is `R = R_c R(Θ)`, with `R_c` the
//! predicted orientation at first contact and `Θ = (ψ, θ, φ)` ZYX Euler
//! angles of the rotation since then (they start at 0, far from the
//! `θ = ±90°` singularity whatever the object's attitude). `ω` is in the
//! body frame.

use hybrid_to::model::Scalar;

/// A 3-vector of scalars.
pub(crate) type V3<S> = [S; 3];
/// A 3×3 matrix of scalars, row-major.
pub(crate) type M3<S> = [[S; 3]; 3];

/// `R_z(ψ) R_y(θ) R_x(φ)` for `Θ = (ψ, θ, φ)`.
pub(crate) fn euler_rotation<S: Scalar>(euler: V3<S>) -> M3<S> {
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

/// `A B`.
pub(crate) fn mat_mul<S: Scalar>(a: &M3<S>, b: &M3<S>) -> M3<S> {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
    })
}

/// `A v`.
pub(crate) fn mat_vec<S: Scalar>(a: &M3<S>, v: &V3<S>) -> V3<S> {
    std::array::from_fn(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

/// `Aᵀ v`.
pub(crate) fn mat_t_vec<S: Scalar>(a: &M3<S>, v: &V3<S>) -> V3<S> {
    std::array::from_fn(|j| a[0][j] * v[0] + a[1][j] * v[1] + a[2][j] * v[2])
}

/// `a × b`.
pub(crate) fn cross<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `a · b`.
pub(crate) fn dot<S: Scalar>(a: &V3<S>, b: &V3<S>) -> S {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `a + b`.
pub(crate) fn add<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    std::array::from_fn(|i| a[i] + b[i])
}

/// `a − b`.
pub(crate) fn sub<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    std::array::from_fn(|i| a[i] - b[i])
}

/// `a s`.
pub(crate) fn scale<S: Scalar>(a: &V3<S>, s: S) -> V3<S> {
    std::array::from_fn(|i| a[i] * s)
}

/// ZYX Euler rates `Θ̇ = E(Θ)⁻¹ ω` for the body angular velocity `ω`.
pub(crate) fn euler_rates<S: Scalar>(euler: &V3<S>, omega: &V3<S>) -> V3<S> {
    let (theta, phi) = (euler[1], euler[2]);
    let (sphi, cphi) = (phi.sin(), phi.cos());
    let a = omega[1] * sphi + omega[2] * cphi;
    [
        a / theta.cos(),
        omega[1] * cphi - omega[2] * sphi,
        omega[0] + a * theta.tan(),
    ]
}

/// Body angular acceleration `I⁻¹ (τ − ω × I ω)` (constant inertia).
pub(crate) fn angular_acceleration<S: Scalar>(
    inertia: &[[f64; 3]; 3],
    inverse: &[[f64; 3]; 3],
    omega: &V3<S>,
    torque: &V3<S>,
) -> V3<S> {
    let lift = |m: &[[f64; 3]; 3], v: &V3<S>| -> V3<S> {
        std::array::from_fn(|i| v[0] * m[i][0] + v[1] * m[i][1] + v[2] * m[i][2])
    };
    let iw = lift(inertia, omega);
    let gyro = cross(omega, &iw);
    lift(inverse, &sub(torque, &gyro))
}

/// State of the cd-DS normal-force system at the start of an interval.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CdDsStep<S> {
    /// Normal force `F`, N.
    pub force: S,
    /// Its rate `Ḟ`, N/s.
    pub rate: S,
    /// `α`, 1/s.
    pub alpha: S,
    /// Target `F̄`, N.
    pub target: S,
    /// Interval `dT`, s.
    pub dt: S,
}

impl<S: Scalar> CdDsStep<S> {
    /// Exact solution of `F̈ + 2αḞ + α²F = α²F̄` after `dT`: `(F, Ḟ)`.
    pub fn advance(&self) -> (S, S) {
        let e = self.force - self.target;
        let q = self.rate + self.alpha * e;
        let decay = (-(self.alpha * self.dt)).exp();
        (
            self.target + (e + q * self.dt) * decay,
            (self.rate - self.alpha * q * self.dt) * decay,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_rotation_is_orthonormal_and_rates_match_finite_differences() {
        let e = [0.3_f64, -0.2, 0.7];
        let r = euler_rotation(e);
        let rtr = mat_mul(
            &r,
            &[
                [r[0][0], r[1][0], r[2][0]],
                [r[0][1], r[1][1], r[2][1]],
                [r[0][2], r[1][2], r[2][2]],
            ],
        );
        for (i, row) in rtr.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        // Advance R by a small body rotation and compare with the Euler rates.
        let w = [0.4, -0.3, 0.9];
        let h = 1e-6;
        let rates = euler_rates(&e, &w);
        let e2 = [
            e[0] + h * rates[0],
            e[1] + h * rates[1],
            e[2] + h * rates[2],
        ];
        let r2 = euler_rotation(e2);
        // R2 ≈ R (I + h [w]×)
        let skew = [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]];
        let expected = mat_mul(&r, &skew);
        for i in 0..3 {
            for j in 0..3 {
                let fd = (r2[i][j] - r[i][j]) / h;
                assert!((fd - expected[i][j]).abs() < 1e-5, "{i}{j}");
            }
        }
    }

    #[test]
    fn cd_ds_step_composes() {
        let s = CdDsStep {
            force: 0.0_f64,
            rate: 0.0,
            alpha: 12.0,
            target: 80.0,
            dt: 0.1,
        };
        let (f1, r1) = s.advance();
        let half = CdDsStep { dt: 0.05, ..s };
        let (fh, rh) = half.advance();
        let (f2, r2) = CdDsStep {
            force: fh,
            rate: rh,
            ..half
        }
        .advance();
        assert!((f1 - f2).abs() < 1e-10 && (r1 - r2).abs() < 1e-8);
        // Step response from rest: F = F̄ (1 − (1 + α t) e^{−α t}).
        let t = 0.1;
        let exact = 80.0 * (1.0 - (1.0 + 12.0 * t) * (-12.0 * t).exp());
        assert!((f1 - exact).abs() < 1e-10);
    }
}
