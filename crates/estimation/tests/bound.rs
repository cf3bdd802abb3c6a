//! The free-flight estimate at 0.1 s against the Cramer-Rao bound of the data.
//!
//! Monte-Carlo over synthetic throws of the crate's own model (exactly ballistic and
//! torque-free, no process noise) measured at 250 Hz with 1 mm / 0.5 deg noise: the median
//! and RMS linear-velocity error at 0.1 s after the first sample, and of the position
//! predicted 0.5 s ahead from there, lie within 15-20 % of the bound (the estimator is
//! efficient; nothing unbiased does better), see `evaluation::BallisticBound`.

#[path = "common/synthetic.rs"]
mod synthetic;

use estimation::evaluation::BallisticBound;
use estimation::prelude::*;

const RUNS: u64 = 150;
/// Samples up to 0.1 s at 250 Hz.
const WINDOW: usize = 26;
const HORIZON: f64 = 0.5;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    0.5 * (v[(n - 1) / 2] + v[n / 2])
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn free_flight_estimate_attains_the_cramer_rao_bound() {
    let env = Environment::default();
    let body = BodyModel::default();
    // Truth to 0.6 s (the prediction's end).
    let truth = synthetic::truth(&env, &synthetic::throw_state(), 151);
    let times: Vec<f64> = truth.iter().take(WINDOW).map(|(t, _)| *t).collect();
    let bound = BallisticBound::new(&times, 1e-3, HORIZON).unwrap_or_else(|e| panic!("{e}"));
    let predictor = Predictor::new(&body, &env, &PredictorSettings::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let (mut lin, mut pred) = (Vec::new(), Vec::new());
    for seed in 0..RUNS {
        let meas = synthetic::measure(&truth, 1e-3, 0.5_f64.to_radians(), 7_000 + seed);
        let mut ekf =
            Ekf::new(&body, &env, &EkfSettings::default()).unwrap_or_else(|e| panic!("{e}"));
        for m in meas.iter().take(WINDOW) {
            ekf.update(m).unwrap_or_else(|e| panic!("{e}"));
        }
        let est = *ekf.estimate().unwrap_or_else(|| panic!("not initialised"));
        let (t_end, true_end) = truth[WINDOW - 1];
        assert!((est.t - t_end).abs() < 1e-12);
        lin.push((est.state.linear_velocity - true_end.linear_velocity).norm());
        let p = predictor
            .predict(est.t, &est.state, &[est.t + HORIZON])
            .unwrap_or_else(|e| panic!("{e}"));
        let (t_pred, true_pred) = truth[WINDOW - 1 + 125];
        assert!((p[0].t - t_pred).abs() < 1e-9);
        pred.push((p[0].state.position - true_pred.position).norm());
    }
    let ratios = [
        median(lin.clone()) / bound.velocity_median,
        rms(&lin) / (3f64.sqrt() * bound.velocity_sd),
        median(pred.clone()) / bound.prediction_median,
        rms(&pred) / (3f64.sqrt() * bound.prediction_sd),
    ];
    println!(
        "bound: velocity sd {:.5} m/s per axis (median |e| {:.5}), prediction sd {:.5} m \
         (median |e| {:.5}); filter / bound: median velocity {:.3}, RMS velocity {:.3}, \
         median prediction {:.3}, RMS prediction {:.3}",
        bound.velocity_sd,
        bound.velocity_median,
        bound.prediction_sd,
        bound.prediction_median,
        ratios[0],
        ratios[1],
        ratios[2],
        ratios[3]
    );
    // With 150 draws the sample median scatters by ~4.5 % and the RMS by ~3.4 % (1 sigma);
    // an efficient estimator stays well inside these bands, a 20 % loss would not.
    for (what, r) in [
        "median velocity",
        "RMS velocity",
        "median prediction",
        "RMS prediction",
    ]
    .iter()
    .zip(ratios)
    {
        assert!(r > 0.8 && r < 1.2, "{what}: {r:.3} x the bound");
    }
}
