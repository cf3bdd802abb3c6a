//! Fixtures shared by the transcription tests.
#![allow(dead_code)]

pub mod catch1d;
pub mod ivp;

use hybrid_to::transcription::rigid_body::RigidBodyParams;
use hybrid_to::{EvalOutput, EvalRequest, Nlp, NlpBounds};

/// The reference box: 4.2 kg, 0.55 × 0.40 × 0.42 m, uniform.
pub fn reference_box() -> RigidBodyParams {
    RigidBodyParams::uniform_box(4.2, [0.55, 0.40, 0.42])
}

/// Objective and max constraint/bound violation at the start point.
pub fn max_violation(problem: &mut impl Nlp) -> (f64, f64) {
    let mut it = hybrid_to::Iterate::default();
    problem.initial_point(&mut it);
    violation_at(problem, &it.x)
}

/// Objective and max constraint/bound violation at `x`.
pub fn violation_at(problem: &mut impl Nlp, x: &[f64]) -> (f64, f64) {
    let dims = problem.dims();
    let mut b = NlpBounds::default();
    problem.bounds(&mut b);
    let mut out = EvalOutput::new(&dims);
    problem.eval(x, &EvalRequest::values(), &mut out).unwrap();
    let mut v: f64 = 0.0;
    for (i, g) in out.constraints.iter().enumerate() {
        v = v.max(b.g_lower[i] - g).max(g - b.g_upper[i]);
    }
    for (i, xi) in x.iter().enumerate() {
        v = v.max(b.x_lower[i] - xi).max(xi - b.x_upper[i]);
    }
    (out.objective, v)
}
