//! Benchmarks: one EKF measurement update and predicting 60 knots (1.8 s).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use estimation::prelude::*;
use nalgebra::{UnitQuaternion, Vector3};

/// CPU time this thread has run, ns (Linux `/proc/thread-self/schedstat`): unlike
/// criterion's wall-clock figures it excludes time spent descheduled, which matters on the
/// shared, oversubscribed machine.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Prints the mean on-CPU and wall time per call of `f`, called in rounds of `n` until at
/// least 0.5 s have passed (after `n / 10` warm-up calls). The scheduler updates the
/// thread's CPU time only at ticks and switches (a few ms), so a long run keeps that
/// granularity below 1 %.
fn report_cpu_time(name: &str, n: u32, mut f: impl FnMut()) {
    for _ in 0..n / 10 {
        f();
    }
    let (Some(t0), wall) = (thread_cpu_ns(), std::time::Instant::now()) else {
        return;
    };
    let mut calls = 0u64;
    while wall.elapsed() < Duration::from_millis(500) {
        for _ in 0..n {
            f();
        }
        calls += u64::from(n);
    }
    if let Some(t1) = thread_cpu_ns() {
        println!(
            "cpu-time {name}: {:.3} us/call on CPU ({:.3} us/call wall), {calls} calls",
            (t1 - t0) as f64 / calls as f64 / 1e3,
            wall.elapsed().as_secs_f64() / calls as f64 * 1e6
        );
    }
}

fn throw() -> RigidBodyState {
    RigidBodyState {
        position: Vector3::new(0.05, -2.75, 1.1),
        orientation: UnitQuaternion::from_euler_angles(0.3, -0.8, 1.9),
        linear_velocity: Vector3::new(-0.1, 4.1, 3.6),
        angular_velocity: Vector3::new(0.9, -1.4, 2.0),
    }
}

fn swing() -> RigidBodyState {
    // Hanging 20 deg off the vertical towards -y with the top-face centre on the tether.
    let n = Vector3::new(
        0.0,
        -(20.0f64).to_radians().sin(),
        -(20.0f64).to_radians().cos(),
    );
    let orientation = UnitQuaternion::rotation_between(&-Vector3::z(), &n)
        .unwrap_or_else(UnitQuaternion::identity);
    RigidBodyState {
        position: Vector3::new(0.0, 0.0, 4.2) + n * 3.0 + n * 0.21,
        orientation,
        linear_velocity: Vector3::zeros(),
        angular_velocity: orientation * Vector3::new(0.2, 0.1, 2.5),
    }
}

/// A filter that has run through its batch window, fed a ballistic path.
fn running_filter(env: &Environment, start: &RigidBodyState) -> (Ekf, Vec<PoseMeasurement>) {
    let body = BodyModel::default();
    let predictor =
        Predictor::new(&body, env, &PredictorSettings::default()).unwrap_or_else(|e| panic!("{e}"));
    let path = predictor
        .predict_uniform(0.0, start, 120, 0.004)
        .unwrap_or_else(|e| panic!("{e}"));
    let meas: Vec<PoseMeasurement> = path
        .iter()
        .map(|k| PoseMeasurement::from_pose(k.t, &k.state.pose()))
        .collect();
    let mut ekf = Ekf::new(&body, env, &EkfSettings::default()).unwrap_or_else(|e| panic!("{e}"));
    for m in meas.iter().take(100) {
        ekf.update(m).unwrap_or_else(|e| panic!("{e}"));
    }
    (ekf, meas)
}

fn bench_filter(c: &mut Criterion) {
    let mut g = c.benchmark_group("ekf");
    g.warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    for (name, env, start) in [
        ("update_free_flight", Environment::default(), throw()),
        (
            "update_tether",
            Environment::Tether(Tether::default()),
            swing(),
        ),
    ] {
        let (ekf, meas) = running_filter(&env, &start);
        let next = meas[100];
        // The clone is part of this figure; it is measured alone just below.
        report_cpu_time(&format!("ekf/{name} (incl. clone)"), 20_000, || {
            let mut f = ekf.clone();
            let _ = black_box(f.update(&next));
        });
        report_cpu_time(&format!("ekf/{name} clone only"), 20_000, || {
            black_box(ekf.clone());
        });
        g.bench_function(name, |b| {
            b.iter_batched_ref(
                || ekf.clone(),
                |f| black_box(f.update(&next)),
                BatchSize::SmallInput,
            )
        });
    }
    g.finish();
}

fn bench_predictor(c: &mut Criterion) {
    let mut g = c.benchmark_group("predict_60_knots");
    g.warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    let body = BodyModel::default();
    let times: Vec<f64> = (0..=60).map(|k| k as f64 * 0.03).collect();
    for (name, env, start) in [
        ("free_flight", Environment::default(), throw()),
        ("tether", Environment::Tether(Tether::default()), swing()),
    ] {
        let p = Predictor::new(&body, &env, &PredictorSettings::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let mut out = Vec::with_capacity(61);
        report_cpu_time(&format!("predict_60_knots/{name}"), 2_000, || {
            let _ = black_box(p.predict_into(0.0, &start, &times, &mut out));
        });
        g.bench_function(name, |b| {
            b.iter(|| black_box(p.predict_into(0.0, &start, &times, &mut out)))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_filter, bench_predictor);
criterion_main!(benches);
