//! Loading the shared trajectory set and building each record's environment.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use estimation::dataset::{read_measurements, read_truth};
use estimation::evaluation::{evaluate, EvaluationReport, EvaluationSettings};
use estimation::{BodyModel, Conveyor, EkfSettings, Environment, FreeFlight, Tether};
use nalgebra::Vector3;
use serde_json::Value;

/// The shared data folder, or `None` (with a printed note) when it is absent.
pub fn data_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/trajectories");
    if dir.join("manifest.json").exists() {
        Some(dir)
    } else {
        eprintln!(
            "note: {} not found, skipping the data-driven test",
            dir.display()
        );
        None
    }
}

/// One trajectory of the manifest.
pub struct Record {
    pub id: String,
    pub scenario: String,
    pub params: Value,
}

pub fn records(dir: &Path) -> Vec<Record> {
    let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap_or_default();
    let manifest: Value = serde_json::from_str(&text).unwrap_or(Value::Null);
    manifest["trajectories"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|t| Record {
                    id: t["id"].as_str().unwrap_or_default().to_owned(),
                    scenario: t["scenario"].as_str().unwrap_or_default().to_owned(),
                    params: t["params"].clone(),
                })
                .collect()
        })
        .unwrap_or_default()
}

fn vec3(v: &Value) -> Vector3<f64> {
    Vector3::new(
        v[0].as_f64().unwrap_or(f64::NAN),
        v[1].as_f64().unwrap_or(f64::NAN),
        v[2].as_f64().unwrap_or(f64::NAN),
    )
}

/// The environment model for a record; `with_drag` enables the drag model of `ff_drag_*`.
pub fn environment(record: &Record, with_drag: bool) -> Environment {
    let p = &record.params;
    match record.scenario.as_str() {
        s if s.starts_with("swing") => Environment::Tether(Tether::new(
            vec3(&p["anchor_world"]),
            p["tether_length"].as_f64().unwrap_or(f64::NAN),
            vec3(&p["attach_body"]),
        )),
        s if s.starts_with("conveyor") => {
            let speed = p["belt_speed"].as_f64().unwrap_or(f64::NAN);
            let mut c = Conveyor::new(
                p["belt_top_z"].as_f64().unwrap_or(f64::NAN),
                vec3(&p["belt_direction"]) * speed,
            );
            c.friction_coefficient = p["friction"].as_f64().unwrap_or(f64::NAN);
            Environment::Conveyor(c)
        }
        _ if with_drag && record.id.starts_with("ff_drag") => {
            Environment::FreeFlight(FreeFlight::with_drag(0.2))
        }
        _ => Environment::FreeFlight(FreeFlight::default()),
    }
}

/// Runs one record with one measurement variant (`meas_n1`, `meas_n3`, ...).
pub fn run(dir: &Path, record: &Record, variant: &str, with_drag: bool) -> EvaluationReport {
    let meas = read_measurements(dir.join(format!("{}_{variant}.csv", record.id)))
        .unwrap_or_else(|e| panic!("{e}"));
    let truth =
        read_truth(dir.join(format!("{}_truth.csv", record.id))).unwrap_or_else(|e| panic!("{e}"));
    let settings = if variant.contains("n3") {
        EkfSettings::default().with_measurement_noise(3e-3, 1.5_f64.to_radians())
    } else {
        EkfSettings::default()
    };
    evaluate(
        &BodyModel::default(),
        &environment(record, with_drag),
        &settings,
        &EvaluationSettings::default(),
        &meas,
        &truth,
    )
    .unwrap_or_else(|e| panic!("{}: {e}", record.id))
}

pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
