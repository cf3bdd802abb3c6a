//! Predictor properties: RK4 accuracy, tether constraint, knot handling.

use estimation::prelude::*;
use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;

fn swing(attach: Vector3<f64>, spin: Vector3<f64>, angle: f64) -> (Tether, RigidBodyState) {
    let tether = Tether::new(Vector3::new(0.0, 0.0, 4.2), 3.0, attach);
    let n = Vector3::new(0.0, -angle.sin(), -angle.cos());
    let orientation = UnitQuaternion::rotation_between(&-Vector3::z(), &n)
        .unwrap_or_else(UnitQuaternion::identity);
    let state = RigidBodyState {
        position: tether.anchor + n * 3.0 - orientation * attach,
        orientation,
        linear_velocity: Vector3::zeros(),
        angular_velocity: spin,
    };
    (tether, state)
}

fn with_step(step: f64) -> PredictorSettings {
    let mut s = PredictorSettings::default();
    s.max_step = step;
    s
}

#[test]
fn default_step_matches_a_fine_reference() {
    // Default 30 ms steps against 0.5 ms steps over 2 s: the documented RK4 accuracy.
    let (tether, start) = swing(
        Vector3::new(0.08, -0.05, 0.21),
        Vector3::new(0.3, -0.2, 2.8),
        0.5,
    );
    let body = BodyModel::default();
    for env in [
        Environment::Tether(tether),
        Environment::FreeFlight(FreeFlight::with_drag(0.2)),
    ] {
        let coarse = Predictor::new(&body, &env, &PredictorSettings::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let fine =
            Predictor::new(&body, &env, &with_step(0.0005)).unwrap_or_else(|e| panic!("{e}"));
        let times: Vec<f64> = (0..=60).map(|k| k as f64 * 2.0 / 60.0).collect();
        let a = coarse
            .predict(0.0, &start, &times)
            .unwrap_or_else(|e| panic!("{e}"));
        let b = fine
            .predict(0.0, &start, &times)
            .unwrap_or_else(|e| panic!("{e}"));
        let worst = |f: &dyn Fn(&RigidBodyState, &RigidBodyState) -> f64| {
            a.iter()
                .zip(&b)
                .map(|(x, y)| f(&x.state, &y.state))
                .fold(0.0, f64::max)
        };
        let position = worst(&|x, y| (x.position - y.position).norm());
        let state = worst(&|x, y| x.difference(y).norm());
        println!("{env:?}: max position difference {position:.2e} m, error-state norm {state:.2e}");
        assert!(position < 5e-6 && state < 5e-4, "{position} {state}");
    }
}

#[test]
fn bad_knots_are_typed_errors() {
    let p = Predictor::new(
        &BodyModel::default(),
        &Environment::default(),
        &PredictorSettings::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let s = RigidBodyState::default();
    assert!(matches!(
        p.predict(1.0, &s, &[0.5]),
        Err(EstimationError::TimeBeforeStart { .. })
    ));
    assert!(matches!(
        p.predict(0.0, &s, &[0.5, 0.2]),
        Err(EstimationError::BadKnot { index: 1, .. })
    ));
    assert!(matches!(
        p.predict(0.0, &s, &[f64::NAN]),
        Err(EstimationError::BadKnot { index: 0, .. })
    ));
    let mut bad = s;
    bad.linear_velocity.x = f64::INFINITY;
    assert!(matches!(
        p.predict(0.0, &bad, &[0.5]),
        Err(EstimationError::NonFiniteState)
    ));
    assert!(Predictor::new(
        &BodyModel::default(),
        &Environment::default(),
        &with_step(0.0)
    )
    .is_err());
}

#[test]
fn tethered_energy_is_conserved() {
    let body = BodyModel::default();
    let inertia = body.inertia.unwrap_or_default();
    let (tether, start) = swing(
        Vector3::new(0.0, 0.0, 0.21),
        Vector3::new(0.2, 0.1, 2.5),
        0.5,
    );
    let p = Predictor::new(
        &body,
        &Environment::Tether(tether),
        &PredictorSettings::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let energy = |s: &RigidBodyState| {
        let wb = s.orientation.inverse() * s.angular_velocity;
        0.5 * body.mass * s.linear_velocity.norm_squared()
            + 0.5 * wb.dot(&(inertia * wb))
            + body.mass * 9.81 * s.position.z
    };
    let knots = p
        .predict_uniform(0.0, &start, 60, 2.0 / 60.0)
        .unwrap_or_else(|e| panic!("{e}"));
    let e0 = energy(&start);
    for k in &knots {
        assert!(
            (energy(&k.state) - e0).abs() < 1e-6 * e0.abs(),
            "t = {}: {} vs {e0}",
            k.t,
            energy(&k.state)
        );
    }
}

proptest! {
    #[test]
    fn tether_constraint_holds_over_two_seconds(
        ax in -0.1f64..0.1, ay in -0.1f64..0.1, az in 0.0f64..0.21,
        wx in -3.0f64..3.0, wy in -3.0f64..3.0, wz in -3.0f64..3.0,
        angle in 0.1f64..0.6,
    ) {
        let attach = Vector3::new(ax, ay, az);
        let (tether, start) = swing(attach, Vector3::new(wx, wy, wz), angle);
        let p = Predictor::new(&BodyModel::default(), &Environment::Tether(tether), &PredictorSettings::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let knots = p.predict_uniform(0.0, &start, 60, 2.0 / 60.0).unwrap_or_else(|e| panic!("{e}"));
        for k in &knots {
            let a = k.state.position + k.state.orientation * attach;
            prop_assert!(((a - tether.anchor).norm() - tether.length).abs() < 1e-6);
            let a_dot = k.state.linear_velocity + k.state.angular_velocity.cross(&(k.state.orientation * attach));
            prop_assert!((a - tether.anchor).dot(&a_dot).abs() < 1e-6);
            prop_assert!((k.state.orientation.quaternion().norm() - 1.0).abs() < 1e-12);
        }
    }
}
