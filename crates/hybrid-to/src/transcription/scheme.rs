//! Collocation schemes: the defect that ties two neighbouring knots.

use super::mode::Mode;
use crate::model::Scalar;

/// How the dynamics are enforced over an interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Collocation {
    /// `x₁ − x₀ − ΔT f(x₀, a, u₀) = 0` (first order).
    ExplicitEuler,
    /// `x₁ − x₀ − ΔT/2 (f₀ + f₁) = 0` (second order).
    #[default]
    Trapezoidal,
    /// Compressed Hermite–Simpson (fourth order in the state):
    /// `x₁ − x₀ − ΔT/6 (f₀ + 4 f_c + f₁) = 0` with the cubic's midpoint
    /// `x_c = (x₀ + x₁)/2 + ΔT/8 (f₀ − f₁)` and `u_c = (u₀ + u₁)/2`.
    HermiteSimpson,
}

/// The knot values an interval's defect reads.
pub(crate) struct IntervalArgs<'a, S> {
    pub x0: &'a [S],
    pub u0: &'a [S],
    pub x1: &'a [S],
    pub u1: &'a [S],
    pub a: &'a [S],
    pub dt: S,
}

impl Collocation {
    /// Writes the `nx` defect rows of one interval into `out`.
    pub(crate) fn defect<M: Mode, S: Scalar>(
        self,
        mode: &M,
        v: &IntervalArgs<'_, S>,
        out: &mut [S],
    ) {
        let nx = v.x0.len();
        let zero = S::from_f64(0.0);
        let mut f0 = vec![zero; nx];
        mode.dynamics(v.x0, v.a, v.u0, &mut f0);
        match self {
            Self::ExplicitEuler => {
                for i in 0..nx {
                    out[i] = v.x1[i] - v.x0[i] - v.dt * f0[i];
                }
            }
            Self::Trapezoidal => {
                let mut f1 = vec![zero; nx];
                mode.dynamics(v.x1, v.a, v.u1, &mut f1);
                let half = v.dt * 0.5;
                for i in 0..nx {
                    out[i] = v.x1[i] - v.x0[i] - half * (f0[i] + f1[i]);
                }
            }
            Self::HermiteSimpson => {
                let mut f1 = vec![zero; nx];
                mode.dynamics(v.x1, v.a, v.u1, &mut f1);
                let xc: Vec<S> = (0..nx)
                    .map(|i| (v.x0[i] + v.x1[i]) * 0.5 + v.dt * 0.125 * (f0[i] - f1[i]))
                    .collect();
                let uc: Vec<S> =
                    v.u0.iter()
                        .zip(v.u1)
                        .map(|(&a, &b)| (a + b) * 0.5)
                        .collect();
                let mut fc = vec![zero; nx];
                mode.dynamics(&xc, v.a, &uc, &mut fc);
                let sixth = v.dt / 6.0;
                for i in 0..nx {
                    out[i] = v.x1[i] - v.x0[i] - sixth * (f0[i] + fc[i] * 4.0 + f1[i]);
                }
            }
        }
    }

    /// Interpolates the state inside an interval at `s = (t − t₀)/ΔT ∈ [0, 1]`
    /// with the scheme's own interpolant: linear for Euler, the quadratic
    /// whose slope is linear between `f₀` and `f₁` for trapezoidal, the cubic
    /// Hermite for Hermite–Simpson.
    pub(crate) fn interpolate<M: Mode>(
        self,
        mode: &M,
        v: &IntervalArgs<'_, f64>,
        s: f64,
        out: &mut [f64],
    ) {
        let nx = v.x0.len();
        let s = s.clamp(0.0, 1.0);
        match self {
            Self::ExplicitEuler => {
                for ((o, a), b) in out.iter_mut().zip(v.x0).zip(v.x1) {
                    *o = a + s * (b - a);
                }
            }
            Self::Trapezoidal => {
                let mut f0 = vec![0.0; nx];
                let mut f1 = vec![0.0; nx];
                mode.dynamics(v.x0, v.a, v.u0, &mut f0);
                mode.dynamics(v.x1, v.a, v.u1, &mut f1);
                for i in 0..nx {
                    out[i] = v.x0[i] + v.dt * (s * f0[i] + 0.5 * s * s * (f1[i] - f0[i]));
                }
            }
            Self::HermiteSimpson => {
                let mut f0 = vec![0.0; nx];
                let mut f1 = vec![0.0; nx];
                mode.dynamics(v.x0, v.a, v.u0, &mut f0);
                mode.dynamics(v.x1, v.a, v.u1, &mut f1);
                let (s2, s3) = (s * s, s * s * s);
                let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
                let h10 = s3 - 2.0 * s2 + s;
                let h01 = -2.0 * s3 + 3.0 * s2;
                let h11 = s3 - s2;
                for i in 0..nx {
                    out[i] =
                        h00 * v.x0[i] + h10 * v.dt * f0[i] + h01 * v.x1[i] + h11 * v.dt * f1[i];
                }
            }
        }
    }
}
