//! Synthetic measurement records generated from the crate's own models.
#![allow(dead_code)]

use estimation::{
    BodyModel, Environment, PoseMeasurement, Predictor, PredictorSettings, RigidBodyState,
};
use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// A throw like the shared data's free flights.
pub fn throw_state() -> RigidBodyState {
    RigidBodyState {
        position: Vector3::new(0.05, -2.75, 1.1),
        orientation: UnitQuaternion::from_euler_angles(0.3, -0.8, 1.9),
        linear_velocity: Vector3::new(-0.1, 4.1, 3.6),
        angular_velocity: Vector3::new(0.9, -1.4, 2.0),
    }
}

/// The true states at `n` samples of 250 Hz.
pub fn truth(env: &Environment, start: &RigidBodyState, n: usize) -> Vec<(f64, RigidBodyState)> {
    let mut settings = PredictorSettings::default();
    settings.max_step = 0.001;
    let p = Predictor::new(&BodyModel::default(), env, &settings).unwrap_or_else(|e| panic!("{e}"));
    p.predict_uniform(0.0, start, n - 1, 0.004)
        .unwrap_or_else(|e| panic!("{e}"))
        .into_iter()
        .map(|k| (k.t, k.state))
        .collect()
}

/// Noisy measurements of `truth` (`sigma_p` m, `sigma_r` rad) with seed `seed`.
pub fn measure(
    truth: &[(f64, RigidBodyState)],
    sigma_p: f64,
    sigma_r: f64,
    seed: u64,
) -> Vec<PoseMeasurement> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let np = Normal::new(0.0, sigma_p).unwrap_or_else(|e| panic!("{e}"));
    let nr = Normal::new(0.0, sigma_r).unwrap_or_else(|e| panic!("{e}"));
    truth
        .iter()
        .map(|(t, s)| {
            let dp = Vector3::new(
                np.sample(&mut rng),
                np.sample(&mut rng),
                np.sample(&mut rng),
            );
            let dr = Vector3::new(
                nr.sample(&mut rng),
                nr.sample(&mut rng),
                nr.sample(&mut rng),
            );
            let q = UnitQuaternion::from_scaled_axis(dr) * s.orientation;
            PoseMeasurement::new(*t, s.position + dp, *q.quaternion())
        })
        .collect()
}
