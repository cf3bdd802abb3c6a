//! The filter's handling of bad input, sign flips, gaps and outliers.

#[path = "common/synthetic.rs"]
mod synthetic;

use estimation::prelude::*;
use nalgebra::Vector3;

fn running_filter(n: usize) -> (Ekf, Vec<PoseMeasurement>) {
    let env = Environment::default();
    let truth = synthetic::truth(&env, &synthetic::throw_state(), 200);
    let meas = synthetic::measure(&truth, 1e-3, 0.5_f64.to_radians(), 7);
    let mut ekf = Ekf::new(&BodyModel::default(), &env, &EkfSettings::default())
        .unwrap_or_else(|e| panic!("{e}"));
    for m in meas.iter().take(n) {
        ekf.update(m).unwrap_or_else(|e| panic!("{e}"));
    }
    (ekf, meas)
}

#[test]
fn bad_timestamps_are_typed_errors_and_leave_the_state_untouched() {
    let (mut ekf, meas) = running_filter(20);
    let before = *ekf.estimate().unwrap_or_else(|| panic!("initialised"));
    let stats = ekf.stats();
    let duplicate = meas[19];
    assert!(matches!(
        ekf.update(&duplicate),
        Err(EstimationError::NonIncreasingTime { .. })
    ));
    assert!(matches!(
        ekf.update(&meas[5]),
        Err(EstimationError::NonIncreasingTime { .. })
    ));
    let mut nan = meas[20];
    nan.position.x = f64::NAN;
    assert!(matches!(
        ekf.update(&nan),
        Err(EstimationError::NonFiniteMeasurement { .. })
    ));
    let mut far = meas[20];
    far.orientation *= 1.5;
    assert!(matches!(
        ekf.update(&far),
        Err(EstimationError::NonUnitQuaternion { .. })
    ));
    assert_eq!(
        *ekf.estimate().unwrap_or_else(|| panic!("initialised")),
        before
    );
    assert_eq!(ekf.stats(), stats);
    // A slightly non-unit quaternion is renormalised and accepted.
    let mut close = meas[20];
    close.orientation *= 1.002;
    assert!(matches!(
        ekf.update(&close),
        Ok(UpdateOutcome::Accepted { .. })
    ));
}

#[test]
fn errors_before_initialisation_do_not_count() {
    let (mut ekf, meas) = running_filter(1);
    assert!(ekf.estimate().is_none());
    assert!(matches!(
        ekf.predict_to(1.0),
        Err(EstimationError::NotInitialised { .. })
    ));
    assert!(matches!(
        ekf.update(&meas[0]),
        Err(EstimationError::NonIncreasingTime { .. })
    ));
    let need = ekf.settings().init_samples;
    for (k, m) in meas.iter().enumerate().take(need - 1).skip(1) {
        let outcome = ekf.update(m).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(outcome, UpdateOutcome::Buffered { have: k + 1, need });
    }
    assert!(matches!(
        ekf.update(&meas[need - 1]),
        Ok(UpdateOutcome::Initialised)
    ));
}

#[test]
fn quaternion_sign_flips_change_nothing() {
    let (mut a, meas) = running_filter(0);
    let (mut b, _) = running_filter(0);
    for (k, m) in meas.iter().enumerate().take(120) {
        a.update(m).unwrap_or_else(|e| panic!("{e}"));
        let mut flipped = *m;
        if k % 3 == 1 {
            flipped.orientation = -flipped.orientation;
        }
        b.update(&flipped).unwrap_or_else(|e| panic!("{e}"));
    }
    let (ea, eb) = (a.estimate().copied(), b.estimate().copied());
    let (ea, eb) = (
        ea.unwrap_or_else(|| panic!("a")),
        eb.unwrap_or_else(|| panic!("b")),
    );
    assert!(ea.state.difference(&eb.state).norm() < 1e-9);
}

#[test]
fn gaps_are_bridged_by_prediction() {
    let (mut ekf, meas) = running_filter(50);
    // Skip 40 samples (0.16 s), then continue.
    let outcome = ekf.update(&meas[90]).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        matches!(outcome, UpdateOutcome::Accepted { .. }),
        "{outcome:?}"
    );
    let truth = synthetic::truth(&Environment::default(), &synthetic::throw_state(), 200);
    let est = ekf
        .estimate()
        .copied()
        .unwrap_or_else(|| panic!("initialised"));
    assert!((est.state.position - truth[90].1.position).norm() < 3e-3);
    assert!((est.state.linear_velocity - truth[90].1.linear_velocity).norm() < 0.03);
}

#[test]
fn a_long_gap_starts_a_new_track() {
    let (mut ekf, meas) = running_filter(30);
    let mut late = meas[31];
    late.t += 5.0;
    let outcome = ekf.update(&late).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        matches!(outcome, UpdateOutcome::Buffered { have: 1, .. }),
        "{outcome:?}"
    );
    assert!(ekf.estimate().is_none());
    let p = Predictor::new(
        &BodyModel::default(),
        &Environment::default(),
        &PredictorSettings::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let far = p.predict(0.0, &RigidBodyState::default(), &[1e12]);
    assert!(matches!(far, Err(EstimationError::InvalidParameter { .. })));
}

#[test]
fn every_large_outlier_is_rejected_and_counted() {
    let (mut ekf, meas) = running_filter(0);
    let mut expected = 0;
    for (k, m) in meas.iter().enumerate() {
        let mut m = *m;
        let is_outlier = k > 10 && k % 17 == 0;
        if is_outlier {
            m.position += Vector3::new(0.03, -0.03, 0.0287); // 5 cm
            expected += 1;
        }
        let outcome = ekf.update(&m).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            matches!(outcome, UpdateOutcome::RejectedOutlier { .. }),
            is_outlier,
            "sample {k}: {outcome:?}"
        );
    }
    assert_eq!(ekf.stats().outliers_rejected, expected);
    assert_eq!(ekf.stats().samples_used, meas.len() - expected);
}

#[test]
fn recovers_from_a_lost_track() {
    let (mut ekf, meas) = running_filter(30);
    // The object is suddenly 30 cm away (e.g. a re-identification): after the configured
    // number of rejections the filter re-initialises and tracks again.
    for m in meas.iter().skip(30) {
        let mut m = *m;
        m.position.z += 0.3;
        ekf.update(&m).unwrap_or_else(|e| panic!("{e}"));
    }
    assert_eq!(ekf.stats().reinitialisations, 1);
    let est = ekf
        .estimate()
        .copied()
        .unwrap_or_else(|| panic!("initialised"));
    let last = meas[meas.len() - 1];
    assert!((est.state.position - (last.position + Vector3::z() * 0.3)).norm() < 0.01);
}

#[test]
fn invalid_settings_are_rejected() {
    let body = BodyModel::default();
    let env = Environment::default();
    let edits: [fn(&mut EkfSettings); 4] = [
        |s| s.position_noise = 0.0,
        |s| s.init_samples = 1,
        |s| s.gate_threshold = f64::NAN,
        |s| s.linear_acceleration_noise = -1.0,
    ];
    for edit in edits {
        let mut s = EkfSettings::default();
        edit(&mut s);
        assert!(matches!(
            Ekf::new(&body, &env, &s),
            Err(EstimationError::InvalidParameter { .. })
        ));
    }
    let mut short = Tether::default();
    short.length = -1.0;
    let tether = Environment::Tether(short);
    assert!(Ekf::new(&body, &tether, &EkfSettings::default()).is_err());
    let mut no_inertia = BodyModel::default();
    no_inertia.inertia = None;
    assert!(Ekf::new(
        &no_inertia,
        &Environment::Tether(Tether::default()),
        &EkfSettings::default()
    )
    .is_err());
    assert!(Ekf::new(&no_inertia, &env, &EkfSettings::default()).is_ok());
}

/// A rope that goes slack: the tether model is a rigid rod (it assumes the tether taut),
/// so a body tossed towards the anchor, which then flies freely inside the sphere, is a
/// model mismatch. The filter must stay well-defined: every update succeeds, the estimate
/// stays finite and on the constraint with a finite symmetric covariance, and the mismatch
/// shows as gated outliers and re-initialisations.
#[test]
fn a_slack_tether_is_a_detected_mismatch_not_a_failure() {
    let tether = Tether::default();
    let body = BodyModel::default();
    // Hanging straight down (attachment on the sphere), tossed up towards the anchor.
    let start = RigidBodyState {
        position: tether.anchor - Vector3::z() * tether.length - tether.attachment,
        linear_velocity: Vector3::new(0.3, 0.2, 2.5),
        ..RigidBodyState::default()
    };
    let truth = synthetic::truth(&Environment::default(), &start, 200);
    let inside = truth.iter().filter(|(_, s)| {
        (s.position + s.orientation * tether.attachment - tether.anchor).norm()
            < tether.length - 0.05
    });
    assert!(inside.count() > 100, "the rope must go slack");
    let meas = synthetic::measure(&truth, 1e-3, 0.5_f64.to_radians(), 11);
    let env = Environment::Tether(tether);
    let mut ekf = Ekf::new(&body, &env, &EkfSettings::default()).unwrap_or_else(|e| panic!("{e}"));
    for m in &meas {
        ekf.update(m).unwrap_or_else(|e| panic!("{e}"));
        if let Some(e) = ekf.estimate() {
            assert!(e.state.is_finite());
            let a = e.state.position + e.state.orientation * tether.attachment;
            assert!(((a - tether.anchor).norm() - tether.length).abs() < 1e-6);
            let p = &e.covariance;
            assert!(p.iter().all(|x| x.is_finite()));
            assert!((p - p.transpose()).abs().max() <= 1e-12 * p.abs().max());
        }
    }
    let stats = ekf.stats();
    println!("slack rope over 0.8 s, 200 samples: {stats:?}");
    assert!(
        stats.outliers_rejected > 0 && stats.reinitialisations > 0,
        "{stats:?}"
    );
}
