//! Ready-made rigid-body modes: free flight and a tethered body, with ZYX
//! Euler angles, for prediction problems posed as initial value problems.
//!
//! State `s = (p, Θ, v, ω) ∈ R¹²`: CoM position `p` and velocity `v` in the
//! world frame, ZYX Euler angles `Θ = (ψ, θ, φ)` (yaw, pitch, roll; rotation
//! `R = R_z(ψ) R_y(θ) R_x(φ)`, body → world) and the angular velocity `ω` in
//! the body frame. With a world force `f` through the CoM and a body torque
//! `τ`:
//!
//! ```text
//! ṗ = v,   Θ̇ = E(Θ)⁻¹ ω,   v̇ = g + f/m,   ω̇ = I⁻¹ (τ − ω × (I ω))
//! A = ω_y sin φ + ω_z cos φ:   ψ̇ = A / cos θ,   θ̇ = ω_y cos φ − ω_z sin φ,   φ̇ = ω_x + A tan θ
//! ```
//!
//! The Euler rates are singular at `θ = ±π/2` (gimbal lock); the body's
//! inertia is principal (`I = diag(I_x, I_y, I_z)`).

use super::mode::Mode;
use crate::model::Scalar;

/// Mass properties and gravity of a rigid body.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RigidBodyParams {
    /// Mass, kg.
    pub mass: f64,
    /// Principal moments of inertia about the CoM, kg m².
    pub inertia: [f64; 3],
    /// Gravity, m/s² (world frame).
    pub gravity: [f64; 3],
}

impl RigidBodyParams {
    /// A uniform box of `size = (a, b, c)` m along the body axes.
    pub fn uniform_box(mass: f64, size: [f64; 3]) -> Self {
        let [a, b, c] = size;
        Self {
            mass,
            inertia: [
                mass * (b * b + c * c) / 12.0,
                mass * (a * a + c * c) / 12.0,
                mass * (a * a + b * b) / 12.0,
            ],
            gravity: [0.0, 0.0, -9.81],
        }
    }

    /// `ṡ` for a world force `f` through the CoM and a body torque `tau`.
    pub fn rhs<S: Scalar>(&self, s: &[S], f: [S; 3], tau: [S; 3], sdot: &mut [S]) {
        let (theta, phi) = (s[4], s[5]);
        let (wx, wy, wz) = (s[9], s[10], s[11]);
        let (sp, cp) = (phi.sin(), phi.cos());
        let (tt, ct) = (theta.tan(), theta.cos());
        let a = wy * sp + wz * cp;
        for i in 0..3 {
            sdot[i] = s[6 + i];
            sdot[6 + i] = f[i] / self.mass + self.gravity[i];
        }
        sdot[3] = a / ct;
        sdot[4] = wy * cp - wz * sp;
        sdot[5] = wx + a * tt;
        let [ix, iy, iz] = self.inertia;
        // ω × (I ω)
        let c = [
            wy * (wz * iz) - wz * (wy * iy),
            wz * (wx * ix) - wx * (wz * iz),
            wx * (wy * iy) - wy * (wx * ix),
        ];
        sdot[9] = (tau[0] - c[0]) / ix;
        sdot[10] = (tau[1] - c[1]) / iy;
        sdot[11] = (tau[2] - c[2]) / iz;
    }
}

/// Ballistic flight with torque-free rotation (`nx = 12`, `nu = 0`, `na = 0`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FreeFlight {
    /// The body.
    pub body: RigidBodyParams,
}

impl Mode for FreeFlight {
    fn name(&self) -> String {
        "free-flight".to_owned()
    }

    fn dynamics<S: Scalar>(&self, x: &[S], _a: &[S], _u: &[S], xdot: &mut [S]) {
        let z = S::from_f64(0.0);
        self.body.rhs(x, [z; 3], [z; 3], xdot);
    }
}

/// A body whose CoM hangs from a fixed anchor on an inextensible tether
/// (`nx = 12`, `nu = 1`: the tension `T ≥ 0`, an algebraic variable, `na = 0`).
/// The tether force `−T (p − p_c)/L` acts through the CoM, so rotation is
/// torque-free. Pair it with the path constraint `‖p − p_c‖² − L² = 0`
/// ([`Tether::length_residual`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Tether {
    /// The body.
    pub body: RigidBodyParams,
    /// Anchor point `p_c`, m (world).
    pub anchor: [f64; 3],
    /// Tether length `L`, m.
    pub length: f64,
}

impl Tether {
    /// `‖p − p_c‖² − L²` for a state `x`.
    pub fn length_residual<S: Scalar>(&self, x: &[S]) -> S {
        let mut r = S::from_f64(-self.length * self.length);
        for (&xi, &ci) in x.iter().zip(&self.anchor) {
            r += (xi - ci).square();
        }
        r
    }

    /// The tension consistent with a state (index-3 DAE):
    /// `T = m (‖v‖² + g · (p − p_c)) / L` (centripetal balance, `g` the gravity vector).
    pub fn consistent_tension(&self, x: &[f64]) -> f64 {
        let v2: f64 = (6..9).map(|i| x[i] * x[i]).sum();
        let gd: f64 = (0..3)
            .map(|i| self.body.gravity[i] * (x[i] - self.anchor[i]))
            .sum();
        self.body.mass * (v2 + gd) / self.length
    }
}

impl Mode for Tether {
    fn name(&self) -> String {
        "tether".to_owned()
    }

    fn dynamics<S: Scalar>(&self, x: &[S], _a: &[S], u: &[S], xdot: &mut [S]) {
        let z = S::from_f64(0.0);
        let k = u[0] / self.length;
        let f = [
            -(k * (x[0] - self.anchor[0])),
            -(k * (x[1] - self.anchor[1])),
            -(k * (x[2] - self.anchor[2])),
        ];
        self.body.rhs(x, f, [z; 3], xdot);
    }
}
