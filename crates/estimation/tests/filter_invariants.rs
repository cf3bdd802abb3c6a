//! Property tests of the filter: unit quaternion, symmetric positive semi-definite
//! covariance, the tether constraint (state and covariance) kept by the tether-aware filter.

#[path = "common/synthetic.rs"]
mod synthetic;

use estimation::prelude::*;
use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;

fn check_estimate(e: &Estimate) -> Result<(), TestCaseError> {
    prop_assert!((e.state.orientation.quaternion().norm() - 1.0).abs() < 1e-12);
    let p = &e.covariance;
    prop_assert!((p - p.transpose()).abs().max() <= 1e-12 * p.abs().max());
    let eig = p.symmetric_eigenvalues();
    prop_assert!(
        eig.iter().all(|l| *l >= -1e-12 * p.abs().max()),
        "eigenvalues {eig:?}"
    );
    Ok(())
}

/// Every estimate of a short filtered record of `env` from `start` (1 mm / 0.5 deg).
fn filtered(env: &Environment, start: &RigidBodyState, seed: u64) -> Vec<Estimate> {
    let truth = synthetic::truth(env, start, 40);
    let meas = synthetic::measure(&truth, 1e-3, 0.5f64.to_radians(), seed);
    let mut settings = EkfSettings::default();
    settings.batch_window = 0.06;
    let mut ekf = Ekf::new(&BodyModel::default(), env, &settings).unwrap_or_else(|e| panic!("{e}"));
    meas.iter()
        .filter_map(|m| {
            ekf.update(m).unwrap_or_else(|e| panic!("{e}"));
            ekf.estimate().copied()
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]
    #[test]
    fn free_flight_filter_keeps_its_invariants(
        vx in -1.0f64..1.0, vy in 2.0f64..5.0, vz in 1.0f64..4.0,
        wx in -4.0f64..4.0, wy in -4.0f64..4.0, wz in -4.0f64..4.0,
        roll in -3.0f64..3.0, pitch in -1.5f64..1.5, seed in 0u64..1000,
    ) {
        let start = RigidBodyState {
            position: Vector3::new(0.0, -2.7, 1.1),
            orientation: UnitQuaternion::from_euler_angles(roll, pitch, 0.3),
            linear_velocity: Vector3::new(vx, vy, vz),
            angular_velocity: Vector3::new(wx, wy, wz),
        };
        for e in filtered(&Environment::default(), &start, seed) {
            check_estimate(&e)?;
        }
    }

    #[test]
    fn tether_filter_stays_on_the_constraint(
        wx in -0.5f64..0.5, wy in -0.5f64..0.5, wz in -3.0f64..3.0,
        angle in 0.2f64..0.55, seed in 0u64..1000,
    ) {
        let tether = Tether::default();
        let n = Vector3::new(0.0, -angle.sin(), -angle.cos());
        let orientation = UnitQuaternion::rotation_between(&-Vector3::z(), &n).unwrap_or_else(UnitQuaternion::identity);
        let start = RigidBodyState {
            position: tether.anchor + n * 3.0 - orientation * tether.attachment,
            orientation,
            linear_velocity: Vector3::zeros(),
            angular_velocity: orientation * Vector3::new(wx, wy, wz),
        };
        for e in filtered(&Environment::Tether(tether), &start, seed) {
            check_estimate(&e)?;
            let rw = e.state.orientation * tether.attachment;
            let a = e.state.position + rw;
            prop_assert!(((a - tether.anchor).norm() - tether.length).abs() < 1e-6);
            // The covariance lies on the constraint's tangent space: the tether length
            // (gradient [n, r x n, 0, 0]) has no variance.
            let n = (a - tether.anchor).normalize();
            let mut grad = estimation::ErrorVector::zeros();
            grad.fixed_rows_mut::<3>(estimation::block::POSITION).copy_from(&n);
            grad.fixed_rows_mut::<3>(estimation::block::ORIENTATION).copy_from(&rw.cross(&n));
            let var = (grad.transpose() * e.covariance * grad)[(0, 0)];
            prop_assert!(var.abs() <= 1e-12 * e.covariance.abs().max(), "length variance {var:e}");
        }
    }
}
