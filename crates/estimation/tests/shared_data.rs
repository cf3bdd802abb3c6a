//! Accuracy over the shared MuJoCo trajectories (skipped when the data is absent).

mod common;

use common::{data_dir, records, run};

#[test]
fn print_table() {
    let Some(dir) = data_dir() else { return };
    for r in records(&dir) {
        for variant in ["meas_n1", "meas_n3", "meas_n1_outliers", "meas_n1_drop2pct"] {
            let rep = run(&dir, &r, variant, false);
            let v: Vec<String> = rep
                .velocity_errors
                .iter()
                .map(|e| format!("{:.4}/{:.3}", e.linear_m_s, e.angular_rad_s))
                .collect();
            println!(
                "{:28} {:18} {:?} pred {:.4} out {}",
                r.id, variant, v, rep.prediction_error_m, rep.outliers_rejected
            );
        }
    }
}
