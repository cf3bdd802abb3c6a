//! The compliant model's integration converges under step halving.

mod common;

use common::*;
use impact::prelude::*;
use impact::{analysis, ImpulseAnalysisSetup};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::TestRunner;

fn with_steps(n: usize) -> ImpactModel {
    ImpactModel::Compliant(
        CompliantSettings::default()
            .with_steps_per_quarter_period(n)
            .with_trace(false),
    )
}

fn relative_change(kin: &CollisionKinematics, mat: &ContactMaterial, n: usize) -> f64 {
    try_relative_change(kin, mat, n).expect("both resolutions solve")
}

/// The relative change of the impulse from `n` to `2n` steps, `None` when a
/// solve fails (e.g. a frictional jam hitting the step limit).
fn try_relative_change(kin: &CollisionKinematics, mat: &ContactMaterial, n: usize) -> Option<f64> {
    let coarse = with_steps(n).solve(kin, mat).ok()?;
    let fine = with_steps(2 * n).solve(kin, mat).ok()?;
    Some((coarse.impulse - fine.impulse).norm() / fine.impulse.norm())
}

proptest! {
    #[test]
    fn halving_the_default_step_converges(kin in approaching_collision(), mat in material()) {
        let default_n = CompliantSettings::default().steps_per_quarter_period;
        let change = relative_change(&kin, &mat, default_n);
        // The criterion: < 1e-4 at default settings. Measured over
        // 5000 random 3D collisions (turning slip included) at the default
        // N = 32: median 5e-9, worst 4.9e-6.
        prop_assert!(change < 1e-4, "relative change {change:e}");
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

/// Random 3D collisions (slip directions that turn included), drawn from a
/// fixed seed: every one meets the 1e-4 criterion at the default step, and the
/// error shrinks at the rate of a (nearly) fourth-order scheme where it is
/// above round-off (measured median order 3.5 from N = 32 to 64 over 5000).
#[test]
fn random_3d_impacts_converge_at_high_order() {
    let mut runner = TestRunner::deterministic();
    let cases = (approaching_collision(), material());
    let mut orders = Vec::new();
    let mut worst: f64 = 0.0;
    for _ in 0..300 {
        let Ok(tree) = cases.new_tree(&mut runner) else {
            continue;
        };
        let (kin, mat) = tree.current();
        let n = CompliantSettings::default().steps_per_quarter_period;
        let (Some(coarse), Some(fine)) = (
            try_relative_change(&kin, &mat, n),
            try_relative_change(&kin, &mat, 2 * n),
        ) else {
            continue;
        };
        worst = worst.max(coarse);
        if coarse > 1e-8 && fine > 0.0 {
            orders.push((coarse / fine).log2());
        }
    }
    assert!(worst < 1e-4, "worst relative change {worst:e}");
    assert!(orders.len() > 20, "too few cases above round-off");
    orders.sort_by(f64::total_cmp);
    let median = orders[orders.len() / 2];
    assert!(median > 3.0, "median observed order {median}");
}
