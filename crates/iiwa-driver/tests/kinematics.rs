//! Kinematics against the check values of iiwa14.md and finite differences.

use iiwa_driver::kinematics::{ArmKinematics, EndFrame, SerialChain};
use iiwa_driver::JointVector;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

fn deg(q: [f64; 7]) -> JointVector {
    JointVector::from(q.map(|d| d * std::f64::consts::PI / 180.0))
}

struct Check {
    q_deg: [f64; 7],
    p_mm: [f64; 3],
    r: [[f64; 3]; 3],
    wrist_mm: [f64; 3],
}

fn checks() -> Vec<Check> {
    vec![
        Check {
            q_deg: [0.0; 7],
            p_mm: [0.0, 0.0, 1306.0],
            r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            wrist_mm: [0.0, 0.0, 1180.0],
        },
        Check {
            q_deg: [0.0, 90.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            p_mm: [946.0, 0.0, 360.0],
            r: [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]],
            wrist_mm: [820.0, 0.0, 360.0],
        },
        Check {
            q_deg: [0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0],
            p_mm: [610.0, 0.0, 597.731],
            r: [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]],
            wrist_mm: [610.0, 0.0, 723.731],
        },
        Check {
            q_deg: [10.0, -20.0, 30.0, -40.0, 50.0, 60.0, -70.0],
            p_mm: [-45.921, 243.792, 1135.365],
            r: [
                [0.864260, -0.488722, 0.119183],
                [-0.037517, 0.173642, 0.984094],
                [-0.501644, -0.854985, 0.131736],
            ],
            wrist_mm: [-60.938, 119.796, 1118.766],
        },
        Check {
            q_deg: [-45.0, 60.0, -120.0, 90.0, 150.0, -100.0, 170.0],
            p_mm: [624.335, -117.363, 506.532],
            r: [
                [-0.906141, 0.109479, 0.408563],
                [-0.235797, -0.932652, -0.273055],
                [0.351153, -0.343764, 0.870929],
            ],
            wrist_mm: [572.856, -82.958, 396.795],
        },
    ]
}

#[test]
fn flange_matches_the_five_check_values() {
    let arm = ArmKinematics::iiwa14().unwrap();
    for (k, c) in checks().iter().enumerate() {
        let q = deg(c.q_deg);
        let pj = arm.pose_jacobian(&q, EndFrame::Flange);
        let p = pj.position * 1000.0;
        for i in 0..3 {
            // Printed to 3 decimals (µm): 0.1 mm tolerance is the spec, we hold 1 µm + rounding.
            assert!(
                (p[i] - c.p_mm[i]).abs() < 1.0e-3,
                "check {}: p[{i}] = {} vs {}",
                k + 1,
                p[i],
                c.p_mm[i]
            );
            for j in 0..3 {
                assert!(
                    (pj.rotation[(i, j)] - c.r[i][j]).abs() < 1.0e-6,
                    "check {}: R[{i}][{j}] = {} vs {}",
                    k + 1,
                    pj.rotation[(i, j)],
                    c.r[i][j]
                );
            }
        }
        // Orientation error as an angle, the 1e-4 rad criterion.
        // The printed matrix has 6 digits: orthonormalise it before taking an angle.
        let printed = Matrix3::from_fn(|i, j| c.r[i][j]);
        let guess = nalgebra::Rotation3::from_matrix_unchecked(printed);
        let r_ref = *nalgebra::Rotation3::from_matrix_eps(&printed, 1e-15, 100, guess).matrix();
        let err = iiwa_driver::kinematics::rotation_error(&pj.rotation, &r_ref).norm();
        assert!(err < 1.0e-4, "check {}: rotation error {err}", k + 1);
        // Wrist = flange − 0.126 m along the flange z axis.
        let wrist = (pj.position - pj.rotation.column(2) * 0.126) * 1000.0;
        for i in 0..3 {
            assert!(
                (wrist[i] - c.wrist_mm[i]).abs() < 1.0e-3,
                "check {} wrist",
                k + 1
            );
        }
        // pose() agrees with the raw fields.
        let iso = arm.pose(&q, EndFrame::Flange);
        assert!((iso.translation.vector - pj.position).norm() < 1e-12);
    }
}

#[test]
fn quaternion_of_generic_check_value() {
    let arm = ArmKinematics::iiwa14().unwrap();
    let iso = arm.pose(
        &deg([10.0, -20.0, 30.0, -40.0, 50.0, 60.0, -70.0]),
        EndFrame::Flange,
    );
    let qt = iso.rotation.quaternion();
    let expected = [0.736485, -0.624276, 0.210740, 0.153162];
    let sign = qt.w.signum();
    for (a, b) in [qt.w, qt.i, qt.j, qt.k].iter().zip(expected) {
        assert!((a * sign - b).abs() < 1e-6);
    }
}

#[test]
fn base_and_tool_frames_compose() {
    let base = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 0.1),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7),
    );
    let tool = Isometry3::from_parts(
        Translation3::new(0.0, 0.02, 0.15),
        UnitQuaternion::from_euler_angles(0.0, 0.3, 0.0),
    );
    let plain = ArmKinematics::iiwa14().unwrap();
    let arm = plain.clone().with_base(base).with_tool(tool);
    let q = deg([10.0, -20.0, 30.0, -40.0, 50.0, 60.0, -70.0]);
    let expected = base * plain.pose(&q, EndFrame::Flange) * tool;
    let got = arm.pose(&q, EndFrame::Tool);
    assert!((expected.translation.vector - got.translation.vector).norm() < 1e-12);
    assert!(expected.rotation.angle_to(&got.rotation) < 1e-9);
}

#[test]
fn jacobian_rank_drops_at_stretched_elbow() {
    let arm = ArmKinematics::iiwa14().unwrap();
    let sv = |q: JointVector| {
        let j = arm.pose_jacobian(&q, EndFrame::Flange).jacobian;
        let s = (j * j.transpose()).symmetric_eigenvalues();
        s.iter()
            .cloned()
            .fold(f64::INFINITY, f64::min)
            .max(0.0)
            .sqrt()
    };
    assert!(sv(deg([10.0, 30.0, 20.0, 0.0, 40.0, 50.0, 0.0])) < 1e-9);
    assert!(sv(deg([10.0, 30.0, 20.0, -40.0, 40.0, 50.0, 0.0])) > 1e-3);
}

#[test]
fn shipped_urdf_limits_and_names() {
    let chain = SerialChain::iiwa14().unwrap();
    assert_eq!(chain.joint_names().len(), 7);
    assert!((chain.limits().upper[6] - 175f64.to_radians()).abs() < 1e-9);
    assert!((chain.limits().max_velocity[3] - 75f64.to_radians()).abs() < 1e-9);
}

#[test]
fn broken_urdf_is_a_typed_error() {
    assert!(SerialChain::from_urdf_str("<robot", "base", "tip").is_err());
    let r = SerialChain::from_urdf_str(iiwa_driver::kinematics::IIWA14_URDF, "base", "iiwa_link_4");
    assert!(matches!(r, Err(iiwa_driver::DriverError::Urdf { .. })));
    let r = SerialChain::from_urdf_str(iiwa_driver::kinematics::IIWA14_URDF, "base", "nope");
    assert!(r.is_err());
}

#[test]
fn axis_folding_handles_general_axes() {
    // The "all frames parallel" description with axes ±y: same flange pose.
    let urdf = r#"<robot name="p">
      <link name="b"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
      <link name="l5"/><link name="l6"/><link name="l7"/><link name="f"/>
      <joint name="j1" type="revolute"><parent link="b"/><child link="l1"/><origin xyz="0 0 0.1575"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
      <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2025"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
      <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0 0 0.2045"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
      <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/><origin xyz="0 0 0.2155"/><axis xyz="0 -1 0"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
      <joint name="j5" type="revolute"><parent link="l4"/><child link="l5"/><origin xyz="0 0 0.1845"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
      <joint name="j6" type="revolute"><parent link="l5"/><child link="l6"/><origin xyz="0 0 0.2155"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
      <joint name="j7" type="revolute"><parent link="l6"/><child link="l7"/><origin xyz="0 0 0.081"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
      <joint name="jf" type="fixed"><parent link="l7"/><child link="f"/><origin xyz="0 0 0.045"/></joint>
    </robot>"#;
    let parallel = ArmKinematics::new(
        SerialChain::from_urdf_str(urdf, "b", "f").unwrap(),
        Isometry3::identity(),
        Isometry3::identity(),
    );
    let arm = ArmKinematics::iiwa14().unwrap();
    let q = deg([-45.0, 60.0, -120.0, 90.0, 150.0, -100.0, 170.0]);
    let a = arm.pose_jacobian(&q, EndFrame::Flange);
    let b = parallel.pose_jacobian(&q, EndFrame::Flange);
    assert!((a.position - b.position).norm() < 1e-12);
    assert!((a.rotation - b.rotation).norm() < 1e-12);
    assert!((a.jacobian - b.jacobian).norm() < 1e-12);
}

fn joint_vector() -> impl Strategy<Value = JointVector> {
    proptest::array::uniform7(-2.0f64..2.0).prop_map(JointVector::from)
}

proptest! {
    #[test]
    fn jacobian_matches_finite_differences(q in joint_vector(), use_tool in any::<bool>()) {
        let arm = ArmKinematics::iiwa14().unwrap().with_tool(Isometry3::from_parts(
            Translation3::new(0.05, -0.02, 0.2),
            UnitQuaternion::from_euler_angles(0.4, 0.1, -0.3),
        ));
        let frame = if use_tool { EndFrame::Tool } else { EndFrame::Flange };
        let pj = arm.pose_jacobian(&q, frame);
        let h = 1e-6;
        for i in 0..7 {
            let mut qp = q;
            let mut qm = q;
            qp[i] += h;
            qm[i] -= h;
            let a = arm.pose_jacobian(&qp, frame);
            let b = arm.pose_jacobian(&qm, frame);
            let dp: Vector3<f64> = (a.position - b.position) / (2.0 * h);
            // ω from dR Rᵀ (skew part).
            let dr = (a.rotation - b.rotation) / (2.0 * h) * pj.rotation.transpose();
            let w = Vector3::new(dr[(2, 1)] - dr[(1, 2)], dr[(0, 2)] - dr[(2, 0)], dr[(1, 0)] - dr[(0, 1)]) * 0.5;
            for k in 0..3 {
                prop_assert!((pj.jacobian[(k, i)] - dp[k]).abs() < 1e-6);
                prop_assert!((pj.jacobian[(k + 3, i)] - w[k]).abs() < 1e-6);
            }
        }
    }
}
