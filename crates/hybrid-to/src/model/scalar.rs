//! The scalar abstraction terms are written over: `f64` for plain values,
//! [`Sx`](super::Sx) for recording an expression graph.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real number as seen by a term: the arithmetic and elementary functions a
/// smooth model needs, implemented for `f64` and for the symbolic [`Sx`](super::Sx).
///
/// Write a term once as `fn eval<S: Scalar>(&self, x: &[S], out: &mut [S])`.
/// Constants enter through [`Scalar::from_f64`] or the mixed operators
/// (`x * 2.0`, `x + 1.0`; put the scalar on the left: `2.0 * x` does not
/// resolve in generic code).
///
/// There is no `min`, `max` or comparison: a term is recorded once, so a
/// value-dependent branch would freeze the branch taken at recording time.
/// `abs` is offered (its derivative is `sign(x)`, with `0` at `x = 0`).
pub trait Scalar:
    Copy
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + AddAssign<f64>
    + SubAssign<f64>
    + MulAssign<f64>
    + DivAssign<f64>
{
    /// The constant `value`.
    fn from_f64(value: f64) -> Self;
    /// `self^n` for an integer exponent.
    fn powi(self, n: i32) -> Self;
    /// `self^p` for a constant real exponent (domain `self > 0` unless `p` is integral).
    fn powf(self, p: f64) -> Self;
    /// `self^p` for a variable exponent (domain `self > 0`).
    fn pow(self, p: Self) -> Self;
    /// Square root (domain `self ≥ 0`, derivative infinite at 0).
    fn sqrt(self) -> Self;
    /// Natural exponential.
    fn exp(self) -> Self;
    /// Natural logarithm (domain `self > 0`).
    fn ln(self) -> Self;
    /// Base-10 logarithm (domain `self > 0`).
    fn log10(self) -> Self;
    /// Sine (radians).
    fn sin(self) -> Self;
    /// Cosine (radians).
    fn cos(self) -> Self;
    /// Tangent (radians).
    fn tan(self) -> Self;
    /// Arcsine (domain `[-1, 1]`, derivative infinite at the ends).
    fn asin(self) -> Self;
    /// Arccosine (domain `[-1, 1]`, derivative infinite at the ends).
    fn acos(self) -> Self;
    /// Arctangent.
    fn atan(self) -> Self;
    /// Four-quadrant arctangent of `self / x` (`self` is y), in `(-π, π]`.
    fn atan2(self, x: Self) -> Self;
    /// Hyperbolic sine.
    fn sinh(self) -> Self;
    /// Hyperbolic cosine.
    fn cosh(self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// Absolute value (not differentiable at 0; the derivative used there is 0).
    fn abs(self) -> Self;
    /// `self * self`.
    fn square(self) -> Self {
        self * self
    }
}

impl Scalar for f64 {
    fn from_f64(value: f64) -> Self {
        value
    }
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    fn powf(self, p: f64) -> Self {
        f64::powf(self, p)
    }
    fn pow(self, p: Self) -> Self {
        f64::powf(self, p)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
    fn ln(self) -> Self {
        f64::ln(self)
    }
    fn log10(self) -> Self {
        f64::log10(self)
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn tan(self) -> Self {
        f64::tan(self)
    }
    fn asin(self) -> Self {
        f64::asin(self)
    }
    fn acos(self) -> Self {
        f64::acos(self)
    }
    fn atan(self) -> Self {
        f64::atan(self)
    }
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    fn sinh(self) -> Self {
        f64::sinh(self)
    }
    fn cosh(self) -> Self {
        f64::cosh(self)
    }
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    fn abs(self) -> Self {
        f64::abs(self)
    }
}
