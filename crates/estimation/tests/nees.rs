//! Filter consistency: average NEES over Monte-Carlo runs on data generated from the
//! filter's own model (free flight plus the filter's white-acceleration process noise,
//! measurement noise as assumed) lies inside the 95 % chi-square band.

#[path = "common/synthetic.rs"]
mod synthetic;

use estimation::prelude::*;
use estimation::{block, ErrorVector};
use nalgebra::Matrix2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

const RUNS: usize = 60;
const SAMPLES: usize = 101; // 0.4 s

/// Wilson-Hilferty approximation of the chi-square quantile (accurate for large `k`).
fn chi2_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// Truth with process noise sampled from the filter's discrete `Q(dt)`.
fn noisy_truth(settings: &EkfSettings, seed: u64) -> Vec<(f64, RigidBodyState)> {
    let body = BodyModel::default();
    let p = Predictor::new(
        &body,
        &Environment::default(),
        &PredictorSettings::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dt: f64 = 0.004;
    let q = Matrix2::new(dt.powi(3) / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt);
    let l = q.cholesky().map(|c| c.l()).unwrap_or_else(Matrix2::zeros);
    let mut s = synthetic::throw_state();
    let mut out = vec![(0.0, s)];
    for k in 1..SAMPLES {
        s = p.predict(0.0, &s, &[dt]).unwrap_or_else(|e| panic!("{e}"))[0].state;
        let mut dx = ErrorVector::zeros();
        for (x0, v0, sigma) in [
            (
                block::POSITION,
                block::LINEAR_VELOCITY,
                settings.linear_acceleration_noise,
            ),
            (
                block::ORIENTATION,
                block::ANGULAR_VELOCITY,
                settings.angular_acceleration_noise,
            ),
        ] {
            for i in 0..3 {
                let n = nalgebra::Vector2::new(
                    StandardNormal.sample(&mut rng),
                    StandardNormal.sample(&mut rng),
                );
                let w = l * n * sigma;
                dx[x0 + i] = w[0];
                dx[v0 + i] = w[1];
            }
        }
        s = s.retract(&dx);
        out.push((k as f64 * dt, s));
    }
    out
}

#[test]
fn average_nees_is_inside_the_95_percent_band() {
    // The default settings: their (small) process noise is also injected into the truth.
    let settings = EkfSettings::default();
    // Inside the batch window (0.1 s, 0.2 s) and after it (0.4 s, EKF alone).
    let check = [25usize, 50, 100];
    let mut sums = [0.0; 3];
    for run in 0..RUNS {
        let truth = noisy_truth(&settings, 1000 + run as u64);
        let meas = synthetic::measure(
            &truth,
            settings.position_noise,
            settings.orientation_noise,
            5000 + run as u64,
        );
        let mut ekf = Ekf::new(&BodyModel::default(), &Environment::default(), &settings)
            .unwrap_or_else(|e| panic!("{e}"));
        for (k, m) in meas.iter().enumerate() {
            ekf.update(m).unwrap_or_else(|e| panic!("{e}"));
            if let Some(i) = check.iter().position(|&c| c == k) {
                let est = ekf
                    .estimate()
                    .copied()
                    .unwrap_or_else(|| panic!("initialised"));
                let e = truth[k].1.difference(&est.state);
                let info = est
                    .covariance
                    .try_inverse()
                    .unwrap_or_else(|| panic!("singular P"));
                sums[i] += (e.transpose() * info * e)[0];
            }
        }
    }
    let k = 12.0 * RUNS as f64;
    let (lo, hi) = (
        chi2_quantile(k, -1.959_964) / RUNS as f64,
        chi2_quantile(k, 1.959_964) / RUNS as f64,
    );
    for (i, s) in sums.iter().enumerate() {
        let avg = s / RUNS as f64;
        println!(
            "sample {}: average NEES {avg:.2} (band {lo:.2}..{hi:.2})",
            check[i]
        );
        assert!(
            avg > lo && avg < hi,
            "sample {}: average NEES {avg} outside [{lo}, {hi}]",
            check[i]
        );
    }
}
