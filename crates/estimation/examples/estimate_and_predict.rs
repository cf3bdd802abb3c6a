//! # Estimate and predict
//!
//! Runs the EKF over a pose record, predicts the motion 0.5 s ahead from the estimate at
//! 0.1 s after the first sample, scores both against the truth and writes SVG plots and
//! `estimate_and_predict.json`. Without arguments it runs on a built-in synthetic throw.
//!
//! ```text
//! cargo run -p estimation --example estimate_and_predict -- \
//!     --measurements ../shared/data/trajectories/swing_top_20_spin_s01_meas_n1.csv \
//!     --truth ../shared/data/trajectories/swing_top_20_spin_s01_truth.csv --scenario tether \
//!     [--drag K] [--tether-anchor X,Y,Z --tether-length L --tether-attach X,Y,Z]
//!     [--belt-velocity X,Y,Z --belt-height Z] [--noise-pos M --noise-rot-deg D]
//!     [--batch-window S --accel-noise Q --angular-accel-noise Q] [--out DIR]
//! ```
//! Defaults: the paper's box (4.2 kg, 0.55 x 0.40 x 0.42 m), tether anchor (0, 0, 4.2) m,
//! length 3 m, attachment (0, 0, 0.21) m, belt height 0.8 m, belt velocity fitted to the
//! record's last 0.5 s (the box then rides on the belt), noise 1 mm / 0.5 deg, filter
//! batch window and process noise as `EkfSettings::default()`, out dir
//! `target/figures/estimate_and_predict`.

use std::path::PathBuf;

use anyhow::{anyhow, bail, Context, Result};
use estimation::dataset::{read_measurements, read_truth, TruthSample};
use estimation::evaluation::{evaluate, EvaluationReport, EvaluationSettings};
use estimation::prelude::*;
use nalgebra::{UnitQuaternion, Vector3};
use plotters::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

struct Args {
    measurements: Option<PathBuf>,
    truth: Option<PathBuf>,
    scenario: String,
    drag: f64,
    anchor: Vector3<f64>,
    length: f64,
    attach: Vector3<f64>,
    belt_velocity: Option<Vector3<f64>>,
    belt_height: f64,
    noise_pos: f64,
    noise_rot_deg: f64,
    batch_window: Option<f64>,
    accel_noise: Option<f64>,
    angular_accel_noise: Option<f64>,
    out: PathBuf,
}

fn vec3(s: &str) -> Result<Vector3<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z] => Ok(Vector3::new(*x, *y, *z)),
        _ => bail!("expected X,Y,Z, got {s}"),
    }
}

fn parse_args() -> Result<Args> {
    let mut a = Args {
        measurements: None,
        truth: None,
        scenario: "free-flight".into(),
        drag: 0.0,
        anchor: Vector3::new(0.0, 0.0, 4.2),
        length: 3.0,
        attach: Vector3::new(0.0, 0.0, 0.21),
        belt_velocity: None,
        belt_height: 0.8,
        noise_pos: 1e-3,
        noise_rot_deg: 0.5,
        batch_window: None,
        accel_noise: None,
        angular_accel_noise: None,
        out: PathBuf::from("target/figures/estimate_and_predict"),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| anyhow!("{flag} needs a value"));
        match flag.as_str() {
            "--measurements" => a.measurements = Some(value()?.into()),
            "--truth" => a.truth = Some(value()?.into()),
            "--scenario" => a.scenario = value()?,
            "--drag" => a.drag = value()?.parse()?,
            "--tether-anchor" => a.anchor = vec3(&value()?)?,
            "--tether-length" => a.length = value()?.parse()?,
            "--tether-attach" => a.attach = vec3(&value()?)?,
            "--belt-velocity" => a.belt_velocity = Some(vec3(&value()?)?),
            "--belt-height" => a.belt_height = value()?.parse()?,
            "--noise-pos" => a.noise_pos = value()?.parse()?,
            "--noise-rot-deg" => a.noise_rot_deg = value()?.parse()?,
            "--batch-window" => a.batch_window = Some(value()?.parse()?),
            "--accel-noise" => a.accel_noise = Some(value()?.parse()?),
            "--angular-accel-noise" => a.angular_accel_noise = Some(value()?.parse()?),
            "--out" => a.out = value()?.into(),
            other => bail!("unknown argument {other}"),
        }
    }
    Ok(a)
}

/// The built-in record: a tumbling throw like the paper's (Sec. VII-E), 0.8 s at 250 Hz.
fn synthetic_throw(
    noise_pos: f64,
    noise_rot: f64,
) -> Result<(Vec<PoseMeasurement>, Vec<TruthSample>)> {
    let start = RigidBodyState {
        position: Vector3::new(0.05, -2.75, 1.1),
        orientation: UnitQuaternion::from_euler_angles(0.3, -0.8, 1.9),
        linear_velocity: Vector3::new(-0.1, 4.1, 3.6),
        angular_velocity: Vector3::new(0.9, -1.4, 2.0),
    };
    let mut settings = PredictorSettings::default();
    settings.max_step = 0.001;
    let predictor = Predictor::new(&BodyModel::default(), &Environment::default(), &settings)?;
    let knots = predictor.predict_uniform(0.0, &start, 200, 0.004)?;
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let np = Normal::new(0.0, noise_pos)?;
    let nr = Normal::new(0.0, noise_rot)?;
    let mut meas = Vec::with_capacity(knots.len());
    for k in &knots {
        let dp = Vector3::from_fn(|_, _| np.sample(&mut rng));
        let dr = Vector3::from_fn(|_, _| nr.sample(&mut rng));
        let q = UnitQuaternion::from_scaled_axis(dr) * k.state.orientation;
        meas.push(PoseMeasurement::new(
            k.t,
            k.state.position + dp,
            *q.quaternion(),
        ));
    }
    let truth = knots
        .iter()
        .map(|k| TruthSample {
            t: k.t,
            state: k.state,
        })
        .collect();
    Ok((meas, truth))
}

/// Belt velocity from a straight-line fit of the horizontal positions over the last 0.5 s.
fn fitted_belt_velocity(meas: &[PoseMeasurement]) -> Vector3<f64> {
    let end = meas.last().map_or(0.0, |m| m.t);
    let tail: Vec<_> = meas.iter().filter(|m| m.t >= end - 0.5).collect();
    let n = tail.len() as f64;
    let tm = tail.iter().map(|m| m.t).sum::<f64>() / n;
    let pm: Vector3<f64> = tail.iter().map(|m| m.position).sum::<Vector3<f64>>() / n;
    let stt: f64 = tail.iter().map(|m| (m.t - tm).powi(2)).sum();
    let v: Vector3<f64> = tail
        .iter()
        .map(|m| (m.position - pm) * (m.t - tm))
        .sum::<Vector3<f64>>()
        / stt;
    Vector3::new(v.x, v.y, 0.0)
}

fn environment(a: &Args, meas: &[PoseMeasurement]) -> Result<Environment> {
    Ok(match a.scenario.as_str() {
        "free-flight" => Environment::FreeFlight(FreeFlight::with_drag(a.drag)),
        "tether" => Environment::Tether(Tether::new(a.anchor, a.length, a.attach)),
        "conveyor" => {
            let v = a
                .belt_velocity
                .unwrap_or_else(|| fitted_belt_velocity(meas));
            Environment::Conveyor(Conveyor::new(a.belt_height, v))
        }
        other => bail!("unknown scenario {other} (free-flight, tether or conveyor)"),
    })
}

fn plot_velocities(
    path: &std::path::Path,
    rep: &EvaluationReport,
    truth: &[TruthSample],
) -> Result<()> {
    let root = SVGBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(350);
    let t_end = rep.estimates.last().map_or(1.0, |e| e.t);
    for (area, angular) in [(top, false), (bottom, true)] {
        let pick = |s: &RigidBodyState| {
            if angular {
                s.angular_velocity
            } else {
                s.linear_velocity
            }
        };
        let values = truth
            .iter()
            .map(|s| pick(&s.state))
            .chain(rep.estimates.iter().map(|e| pick(&e.state)));
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v.min()), hi.max(v.max()))
        });
        let pad = 0.1 * (hi - lo).max(0.1);
        let title = if angular {
            "angular velocity (rad/s): estimate (solid) vs truth (dashed)"
        } else {
            "linear velocity (m/s): estimate (solid) vs truth (dashed)"
        };
        let mut chart = ChartBuilder::on(&area)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
        chart.configure_mesh().x_desc("t (s)").draw()?;
        for (axis, color) in [(0, RED), (1, GREEN), (2, BLUE)] {
            chart.draw_series(LineSeries::new(
                rep.estimates.iter().map(|e| (e.t, pick(&e.state)[axis])),
                color.stroke_width(2),
            ))?;
            chart.draw_series(DashedLineSeries::new(
                truth
                    .iter()
                    .filter(|s| s.t <= t_end)
                    .map(|s| (s.t, pick(&s.state)[axis])),
                4,
                4,
                color.mix(0.6).stroke_width(1),
            ))?;
        }
    }
    root.present()?;
    Ok(())
}

fn plot_paths(path: &std::path::Path, rep: &EvaluationReport, truth: &[TruthSample]) -> Result<()> {
    let root = SVGBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    let pts: Vec<(f64, f64)> = truth
        .iter()
        .map(|s| (s.state.position.y, s.state.position.z))
        .collect();
    let pred: Vec<(f64, f64)> = rep
        .prediction
        .iter()
        .map(|k| (k.state.position.y, k.state.position.z))
        .collect();
    let all = pts.iter().chain(&pred);
    let (y0, y1, z0, z1) = all.fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |a, p| (a.0.min(p.0), a.1.max(p.0), a.2.min(p.1), a.3.max(p.1)),
    );
    let (py, pz) = (0.05 * (y1 - y0).max(0.1), 0.05 * (z1 - z0).max(0.1));
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "side view y-z: true path (grey), prediction from the 0.1 s estimate (red)",
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d((y0 - py)..(y1 + py), (z0 - pz)..(z1 + pz))?;
    chart
        .configure_mesh()
        .x_desc("y (m)")
        .y_desc("z (m)")
        .draw()?;
    chart.draw_series(LineSeries::new(pts, BLACK.mix(0.4).stroke_width(2)))?;
    chart.draw_series(pred.iter().map(|p| Circle::new(*p, 3, RED.filled())))?;
    root.present()?;
    Ok(())
}

fn main() -> Result<()> {
    let a = parse_args()?;
    let noise_rot = a.noise_rot_deg.to_radians();
    let (meas, truth, label) = match &a.measurements {
        None => {
            let (m, t) = synthetic_throw(a.noise_pos, noise_rot)?;
            (m, Some(t), "built-in synthetic throw".to_owned())
        }
        Some(path) => {
            let m =
                read_measurements(path).with_context(|| format!("reading {}", path.display()))?;
            let t = a.truth.as_ref().map(read_truth).transpose()?;
            (m, t, path.display().to_string())
        }
    };
    let env = environment(&a, &meas)?;
    let body = BodyModel::default();
    let mut settings = EkfSettings::default().with_measurement_noise(a.noise_pos, noise_rot);
    if let Some(w) = a.batch_window {
        settings.batch_window = w;
    }
    if let Some(q) = a.accel_noise {
        settings.linear_acceleration_noise = q;
    }
    if let Some(q) = a.angular_accel_noise {
        settings.angular_acceleration_noise = q;
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    println!(
        "estimate_and_predict: {label}, {} samples, scenario {}",
        meas.len(),
        a.scenario
    );
    let Some(truth) = truth else {
        // Without truth: filter and predict only.
        let mut ekf = Ekf::new(&body, &env, &settings)?;
        let t_pred = meas.first().map_or(0.0, |m| m.t) + 0.1;
        let mut at_pred = None;
        for m in &meas {
            ekf.update(m)?;
            if at_pred.is_none() && m.t >= t_pred - 1e-9 {
                at_pred = ekf.estimate().copied();
            }
        }
        let est = at_pred.ok_or_else(|| anyhow!("the record is shorter than 0.1 s"))?;
        let predictor = Predictor::new(&body, &env, &PredictorSettings::default())?;
        let path = predictor.predict_uniform(est.t, &est.state, 50, 0.01)?;
        let stats = ekf.stats();
        let json = serde_json::json!({
            "velocity_errors": [], "prediction_error_m": null,
            "outliers_rejected": stats.outliers_rejected, "samples_used": stats.samples_used,
            "estimate_at_0.1_s": est.state, "prediction": path,
        });
        std::fs::write(
            a.out.join("estimate_and_predict.json"),
            serde_json::to_string_pretty(&json)?,
        )?;
        println!(
            "  estimate at {:.3} s: v = {:.3?} m/s, omega = {:.3?} rad/s (no truth given)",
            est.t,
            est.state.linear_velocity.as_slice(),
            est.state.angular_velocity.as_slice()
        );
        return Ok(());
    };
    let rep = evaluate(
        &body,
        &env,
        &settings,
        &EvaluationSettings::default(),
        &meas,
        &truth,
    )?;
    for e in &rep.velocity_errors {
        println!(
            "  t = {:.2} s: linear velocity error {:.4} m/s, angular {:.4} rad/s",
            e.t_s, e.linear_m_s, e.angular_rad_s
        );
    }
    println!(
        "  position predicted 0.5 s ahead from the 0.1 s estimate: error {:.4} m",
        rep.prediction_error_m
    );
    println!(
        "  samples used {}, outliers rejected {}",
        rep.samples_used, rep.outliers_rejected
    );
    plot_velocities(&a.out.join("velocities.svg"), &rep, &truth)?;
    plot_paths(&a.out.join("paths.svg"), &rep, &truth)?;
    let json = serde_json::json!({
        "velocity_errors": rep.velocity_errors, "prediction_error_m": rep.prediction_error_m,
        "outliers_rejected": rep.outliers_rejected, "samples_used": rep.samples_used,
        "rejected_times_s": rep.rejected_times, "environment": env,
    });
    std::fs::write(
        a.out.join("estimate_and_predict.json"),
        serde_json::to_string_pretty(&json)?,
    )?;
    println!(
        "  wrote {}/{{velocities.svg, paths.svg, estimate_and_predict.json}}",
        a.out.display()
    );
    if !rep.prediction_error_m.is_finite() {
        bail!("the prediction is not finite");
    }
    Ok(())
}
