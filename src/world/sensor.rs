//! Motion capture: the object's pose with Gaussian noise.
//!
//! `z = (p + n_p, Exp(n_r) q)` with `n_p ~ N(0, sigma_p^2 I)` and `n_r ~ N(0, sigma_r^2 I)`
//! (a world-frame rotation vector), the model the estimator assumes.

use estimation::{PoseMeasurement, RigidBodyState};
use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::StandardNormal;

fn gaussian<R: Rng + ?Sized>(rng: &mut R, sigma: f64) -> Vector3<f64> {
    let mut draw = || -> f64 { rng.sample::<f64, _>(StandardNormal) * sigma };
    Vector3::new(draw(), draw(), draw())
}

/// A noisy pose of `state` at time `t`.
pub(crate) fn measure<R: Rng + ?Sized>(
    rng: &mut R,
    t: f64,
    state: &RigidBodyState,
    sigma_position: f64,
    sigma_rotation: f64,
) -> PoseMeasurement {
    let position = state.position + gaussian(rng, sigma_position);
    let rotation =
        UnitQuaternion::from_scaled_axis(gaussian(rng, sigma_rotation)) * state.orientation;
    PoseMeasurement::new(t, position, *rotation.quaternion())
}
