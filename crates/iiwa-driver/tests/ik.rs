//! Differential IK: limits are never exceeded, reachable targets converge,
//! singular and unreachable targets degrade gracefully.

use iiwa_driver::ik::{ArmIkInput, ArmTarget, DifferentialIk, IkSettings};
use iiwa_driver::kinematics::{ArmKinematics, DualArmKinematics, EndFrame, JointLimits};
use iiwa_driver::{DriverError, JointVector};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use proptest::prelude::*;

const DT: f64 = 0.005;

fn home() -> JointVector {
    JointVector::from([0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0].map(f64::to_radians))
}

fn single(arm: ArmKinematics) -> DifferentialIk {
    DifferentialIk::new(vec![arm], IkSettings::default()).unwrap()
}

fn input(q: JointVector, target: ArmTarget) -> ArmIkInput {
    ArmIkInput {
        q,
        previous_velocity: JointVector::zeros(),
        rest: home(),
        target,
    }
}

/// Runs `cycles` IK cycles, feeding each command back as the next state, and
/// checks every command against the limits. Returns the final input and the
/// position errors seen.
fn roll_out(ik: &mut DifferentialIk, mut inp: ArmIkInput, cycles: usize) -> (ArmIkInput, Vec<f64>) {
    let limits: JointLimits = *ik.arms()[0].limits();
    let mut out = [Default::default()];
    let mut errors = Vec::new();
    for _ in 0..cycles {
        let report = ik.solve_into(&[inp], DT, &mut out).unwrap();
        assert!(report.status.is_ok(), "{report:?}");
        let o = &out[0];
        assert_within_limits(&limits, &inp, o.q_command, o.velocity);
        errors.push(o.position_error);
        inp.previous_velocity = o.velocity;
        inp.q = o.q_command;
    }
    (inp, errors)
}

fn assert_within_limits(
    limits: &JointLimits,
    inp: &ArmIkInput,
    q_cmd: JointVector,
    v: JointVector,
) {
    for i in 0..7 {
        assert!(q_cmd[i].is_finite() && v[i].is_finite());
        assert!(
            q_cmd[i] >= limits.lower[i] && q_cmd[i] <= limits.upper[i],
            "joint {i}: {}",
            q_cmd[i]
        );
        assert!(
            v[i].abs() <= limits.max_velocity[i] + 1e-9,
            "joint {i} speed {}",
            v[i]
        );
        let inside = inp.q[i] > limits.lower[i] + 0.02 && inp.q[i] < limits.upper[i] - 0.02;
        if inside {
            let acc = (v[i] - inp.previous_velocity[i]) / DT;
            assert!(
                acc.abs() <= limits.max_acceleration[i] * (1.0 + 1e-9),
                "joint {i} accel {acc}"
            );
        }
    }
}

#[test]
fn converges_on_a_reachable_pose() {
    let arm = ArmKinematics::iiwa14().unwrap();
    let mut goal = home();
    goal[0] += 0.4;
    goal[1] -= 0.3;
    goal[3] += 0.5;
    goal[5] -= 0.4;
    let target = ArmTarget::pose(arm.pose(&goal, EndFrame::Tool));
    let mut ik = single(arm.clone());
    let (last, errors) = roll_out(&mut ik, input(home(), target), 600);
    let pose = arm.pose(&last.q, EndFrame::Tool);
    assert!(
        (pose.translation.vector - target.pose.translation.vector).norm() < 1e-4,
        "{:?}",
        errors.last()
    );
    assert!(pose.rotation.angle_to(&target.pose.rotation) < 1e-3);
}

#[test]
fn stretched_singular_start_stays_finite_and_bounded() {
    // q = 0: the arm stands straight up, Jacobian rank 3; the target lies
    // beyond reach straight above. With the rest posture equal to the start,
    // only the task acts: the step stays finite, damped and bounded.
    let arm = ArmKinematics::iiwa14().unwrap();
    let mut ik = single(arm.clone());
    let up = Isometry3::translation(0.0, 0.0, 1.6);
    let mut start = input(JointVector::zeros(), ArmTarget::position(up));
    start.rest = JointVector::zeros();
    let (last, errors) = roll_out(&mut ik, start, 200);
    assert!(errors.iter().all(|e| e.is_finite()));
    assert!(*errors.last().unwrap() <= errors[0] + 1e-9);
    let mut out = [Default::default()];
    ik.solve_into(&[last], DT, &mut out).unwrap();
    assert!(out[0].damping > IkSettings::default().base_damping);
    assert!(out[0].min_singular_value < 1e-6);
}

#[test]
fn rest_posture_pulls_out_of_the_stretched_singularity() {
    // From q = 0 a target straight below the flange needs the elbow to bend,
    // which the task gradient alone cannot start (its z row is zero). The
    // null-space rest term bends the arm and the task then converges.
    let arm = ArmKinematics::iiwa14().unwrap();
    let mut ik = single(arm.clone());
    let below = Isometry3::translation(0.0, 0.0, 1.15);
    let (last, _) = roll_out(
        &mut ik,
        input(JointVector::zeros(), ArmTarget::position(below)),
        800,
    );
    let p = arm.pose(&last.q, EndFrame::Tool).translation.vector;
    assert!((p - below.translation.vector).norm() < 1e-3, "{p:?}");
}

#[test]
fn unreachable_target_is_approached_without_breaking_limits() {
    let arm = ArmKinematics::iiwa14().unwrap();
    let far = Isometry3::translation(3.0, 0.5, 0.8);
    let mut ik = single(arm.clone());
    let (last, errors) = roll_out(&mut ik, input(home(), ArmTarget::position(far)), 800);
    let reach = 1.306 - 0.36; // shoulder to flange when stretched
    let shoulder = nalgebra::Vector3::new(0.0, 0.0, 0.36);
    let dist = (far.translation.vector - shoulder).norm();
    let final_err =
        (arm.pose(&last.q, EndFrame::Tool).translation.vector - far.translation.vector).norm();
    assert!(final_err < errors[0]);
    assert!(
        final_err < dist - reach + 0.05,
        "final error {final_err}, bound {}",
        dist - reach
    );
}

#[test]
fn both_arms_in_one_call() {
    let dual = DualArmKinematics::side_by_side().unwrap();
    let mut ik = DifferentialIk::new(
        vec![dual.left.clone(), dual.right.clone()],
        IkSettings::default(),
    )
    .unwrap();
    let mut goals = [home(), home()];
    goals[0][0] += 0.3;
    goals[1][0] -= 0.3;
    goals[1][3] += 0.3;
    let mut inputs = [0, 1].map(|a| {
        input(
            home(),
            ArmTarget::pose(dual.arms()[a].pose(&goals[a], EndFrame::Tool)),
        )
    });
    for _ in 0..600 {
        let (out, report) = ik.solve_dual(&inputs, DT).unwrap();
        assert!(report.status.is_ok());
        for a in 0..2 {
            inputs[a].previous_velocity = out[a].velocity;
            inputs[a].q = out[a].q_command;
        }
    }
    for (arm, inp) in dual.arms().iter().zip(&inputs) {
        let p = arm.pose(&inp.q, EndFrame::Tool);
        assert!((p.translation.vector - inp.target.pose.translation.vector).norm() < 1e-4);
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let mut ik = single(ArmKinematics::iiwa14().unwrap());
    let good = input(
        home(),
        ArmTarget::pose(Isometry3::translation(0.5, 0.0, 0.5)),
    );
    let mut out = [Default::default(), Default::default()];
    assert!(matches!(
        ik.solve_into(&[good, good], DT, &mut out),
        Err(DriverError::InvalidArgument { .. })
    ));
    let mut nan = good;
    nan.q[2] = f64::NAN;
    assert!(ik.solve_into(&[nan], DT, &mut out[..1]).is_err());
    assert!(ik.solve_into(&[good], 0.0, &mut out[..1]).is_err());
    let mut bad_w = good;
    bad_w.target.weights[0] = -1.0;
    assert!(ik.solve_into(&[bad_w], DT, &mut out[..1]).is_err());
    assert!(DifferentialIk::new(vec![], IkSettings::default()).is_err());
}

fn in_limits() -> impl Strategy<Value = JointVector> {
    let l = JointLimits::default();
    proptest::array::uniform7(0.0f64..1.0).prop_map(move |u| {
        JointVector::from_fn(|i, _| l.lower[i] + u[i] * (l.upper[i] - l.lower[i]))
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn never_commands_beyond_limits(
        q in in_limits(),
        v in proptest::array::uniform7(-1.0f64..1.0),
        p in proptest::array::uniform3(-1.5f64..1.5),
        rpy in proptest::array::uniform3(-3.0f64..3.0),
    ) {
        let arm = ArmKinematics::iiwa14().unwrap();
        let limits = *arm.limits();
        let mut ik = single(arm);
        let target = Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2] + 0.5),
            UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
        );
        let mut inp = input(q, ArmTarget::pose(target));
        inp.previous_velocity = JointVector::from_fn(|i, _| v[i] * limits.max_velocity[i] * 0.5);
        let mut out = [Default::default()];
        for _ in 0..20 {
            ik.solve_into(&[inp], DT, &mut out).unwrap();
            let o = out[0];
            for i in 0..7 {
                prop_assert!(o.q_command[i] >= limits.lower[i] && o.q_command[i] <= limits.upper[i]);
                prop_assert!(o.velocity[i].abs() <= limits.max_velocity[i] + 1e-9);
            }
            inp.previous_velocity = o.velocity;
            inp.q = o.q_command;
        }
    }

    #[test]
    fn converges_on_random_reachable_targets(delta in proptest::array::uniform7(-0.4f64..0.4)) {
        let arm = ArmKinematics::iiwa14().unwrap();
        let goal = home() + JointVector::from(delta);
        let target = ArmTarget::pose(arm.pose(&goal, EndFrame::Tool));
        let mut ik = single(arm.clone());
        let mut inp = input(home(), target);
        let mut out = [Default::default()];
        for _ in 0..500 {
            ik.solve_into(&[inp], DT, &mut out).unwrap();
            inp.previous_velocity = out[0].velocity;
            inp.q = out[0].q_command;
        }
        let pose = arm.pose(&inp.q, EndFrame::Tool);
        prop_assert!((pose.translation.vector - target.pose.translation.vector).norm() < 1e-3);
        prop_assert!(pose.rotation.angle_to(&target.pose.rotation) < 1e-2);
    }
}
