//! The compliant model's integration converges under step halving.

mod common;

use common::*;
use impact::prelude::*;
use impact::{analysis, ImpulseAnalysisSetup};
use proptest::prelude::*;

fn with_steps(n: usize) -> ImpactModel {
    ImpactModel::Compliant(
        CompliantSettings::default()
            .with_steps_per_quarter_period(n)
            .with_trace(false),
    )
}

fn relative_change(kin: &CollisionKinematics, mat: &ContactMaterial, n: usize) -> f64 {
    let coarse = with_steps(n).solve(kin, mat).expect("coarse");
    let fine = with_steps(2 * n).solve(kin, mat).expect("fine");
    (coarse.impulse - fine.impulse).norm() / fine.impulse.norm()
}

proptest! {
    #[test]
    fn halving_the_default_step_converges(kin in approaching_collision(), mat in material()) {
        let default_n = CompliantSettings::default().steps_per_quarter_period;
        let change = relative_change(&kin, &mat, default_n);
        // Sticking and non-turning slip converge at fourth order (≈1e-9);
        // slipping with a turning slip direction at first order, measured
        // ≤ 1.7e-3 at the default step over 1463 random 3D collisions.
        prop_assert!(change < 5e-3, "relative change {change:e}");
    }

    #[test]
    fn planar_impacts_meet_1e_4_under_step_halving(
        mass in 0.2..10.0_f64,
        moments in (0.01..1.0_f64, 0.01..1.0_f64, 0.01..1.0_f64),
        (rx, rz) in (-0.4..0.4_f64, -0.4..-0.01_f64),
        (vx, vz) in (-3.0..3.0_f64, -3.0..-0.05_f64),
        wy in -3.0..3.0_f64,
        mat in material(),
    ) {
        // Motion in the x-z plane of a body symmetric about it: the slip
        // direction cannot turn, only reverse.
        let body = RigidBody::new(mass, nalgebra::Matrix3::from_diagonal(
            &nalgebra::Vector3::new(moments.0, moments.1, moments.2)), nalgebra::Isometry3::identity()).expect("body");
        let frame = ContactFrame::from_normal_and_tangent(nalgebra::Vector3::z(), nalgebra::Vector3::x()).expect("frame");
        let kin = CollisionKinematics::new(body, nalgebra::Vector3::new(rx, 0.0, rz), frame,
            nalgebra::Vector3::new(vx, 0.0, vz), nalgebra::Vector3::new(0.0, wy, 0.0)).expect("kinematics");
        prop_assume!(kin.normal_velocity() < -0.01);
        let default_n = CompliantSettings::default().steps_per_quarter_period;
        let change = relative_change(&kin, &mat, default_n);
        prop_assert!(change < 1e-4, "relative change {change:e}");
    }
}

#[test]
fn fig8_cases_converge_at_fourth_order() {
    let setup = ImpulseAnalysisSetup::default();
    let mat = setup.material;
    for angle in &setup.inclinations_deg {
        let kin = setup.inclination_case(*angle).unwrap();
        let c16 = relative_change(&kin, &mat, 16);
        let c32 = relative_change(&kin, &mat, 32);
        assert!(c32 < 1e-7, "{angle} deg: {c32:e}");
        // Fourth order: each halving shrinks the change by ~2^4 or more.
        assert!(
            c32 < c16 / 8.0 || c32 < 1e-12,
            "{angle} deg: {c16:e} -> {c32:e}"
        );
    }
    for offset in &setup.location_offsets_m {
        let kin = setup.location_case(*offset, 0.2).unwrap();
        if kin.normal_velocity() < 0.0 {
            assert!(relative_change(&kin, &mat, 32) < 1e-6);
        }
    }
    let _ = analysis::inclination_sweep(&setup).unwrap();
}
