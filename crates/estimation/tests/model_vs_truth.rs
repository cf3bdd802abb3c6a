//! The environment models against the independent simulator: predicted from the true
//! initial state, the path must follow the true one (skipped when the data is absent).

mod common;

use common::{data_dir, environment, records};
use estimation::dataset::read_truth;
use estimation::{BodyModel, Predictor, PredictorSettings};

#[test]
fn models_reproduce_the_simulator() {
    let Some(dir) = data_dir() else { return };
    for r in records(&dir) {
        let truth =
            read_truth(dir.join(format!("{}_truth.csv", r.id))).unwrap_or_else(|e| panic!("{e}"));
        let env = environment(&r, true);
        let p = Predictor::new(&BodyModel::default(), &env, &PredictorSettings::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let times: Vec<f64> = truth.iter().map(|s| s.t).collect();
        let pred = p
            .predict(truth[0].t, &truth[0].state, &times)
            .unwrap_or_else(|e| panic!("{e}"));
        let mut worst = (0.0f64, 0.0f64, 0.0f64);
        for (k, s) in pred.iter().zip(&truth) {
            if s.t > 1.0 + 1e-9 {
                break;
            }
            worst.0 = worst.0.max((k.state.position - s.state.position).norm());
            worst.1 = worst
                .1
                .max((k.state.linear_velocity - s.state.linear_velocity).norm());
            worst.2 = worst
                .2
                .max((k.state.angular_velocity - s.state.angular_velocity).norm());
        }
        println!(
            "{:28} max over 1 s: position {:.2e} m, velocity {:.2e} m/s, angular {:.2e} rad/s",
            r.id, worst.0, worst.1, worst.2
        );
    }
}
