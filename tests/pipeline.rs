//! Integration tests of the pipeline's perception and control halves, each on its own:
//! perception on a simulated noisy swing, control following a hand-made plan.

use estimation::{
    BodyModel, Environment, PoseMeasurement, Predictor, PredictorSettings, RigidBodyState, Tether,
};
use impact_catching::pipeline::{
    setpoint_from_sample, ControlSettings, DualArmController, Perception, PerceptionSettings,
    RobotLayout, SystemSettings,
};
use impact_catching::plan::{ArmPlan, ArmStart, ContactMode, Plan, PlanSample, PlanStats};
use nalgebra::{Point3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The reference swing (mmto-reference §2b): anchor (0, 0.45, 3.6), 3 m, released from
/// rest at 20° on the +y side, CoM attached.
fn swing() -> (Environment, RigidBodyState) {
    let anchor = Vector3::new(0.0, 0.45, 3.6);
    let tether = Tether::new(anchor, 3.0, Vector3::zeros());
    let angle = 20f64.to_radians();
    let start = RigidBodyState {
        position: anchor + 3.0 * Vector3::new(0.0, angle.sin(), -angle.cos()),
        orientation: UnitQuaternion::from_euler_angles(0.0, 0.0, -0.1),
        ..RigidBodyState::default()
    };
    (Environment::Tether(tether), start)
}

/// Truth at 250 Hz over `duration` s with 1 mm / 0.5° noise.
fn measurements(
    environment: &Environment,
    start: &RigidBodyState,
    duration: f64,
    seed: u64,
) -> (Vec<PoseMeasurement>, Predictor) {
    let mut settings = PredictorSettings::default();
    settings.max_step = 0.001;
    let truth = Predictor::new(&BodyModel::default(), environment, &settings)
        .unwrap_or_else(|e| panic!("{e}"));
    let times: Vec<f64> = (0..=(duration * 250.0).round() as usize)
        .map(|k| k as f64 * 0.004)
        .collect();
    let knots = truth
        .predict(0.0, start, &times)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pos = Normal::new(0.0, 1e-3).unwrap_or_else(|e| panic!("{e}"));
    let rot = Normal::new(0.0, 0.5f64.to_radians()).unwrap_or_else(|e| panic!("{e}"));
    let m = knots
        .iter()
        .map(|k| {
            let dp = Vector3::from_fn(|_, _| pos.sample(&mut rng));
            let dr = Vector3::from_fn(|_, _| rot.sample(&mut rng));
            let q = UnitQuaternion::from_scaled_axis(dr) * k.state.orientation;
            PoseMeasurement::new(k.t, k.state.position + dp, *q.quaternion())
        })
        .collect();
    (m, truth)
}

#[test]
fn perception_on_a_swing_gives_surface_contacts_and_a_contact_time() {
    let (environment, start) = swing();
    let (data, truth) = measurements(&environment, &start, 0.2, 7);
    let layout = RobotLayout::default();
    let body = BodyModel::default();
    let mut perception =
        Perception::new(&body, &environment, &layout, PerceptionSettings::default())
            .unwrap_or_else(|e| panic!("{e}"));
    let mut fed = 0;
    for m in &data {
        perception.observe(m).unwrap_or_else(|e| panic!("{e}"));
        fed += 1;
        if perception.is_ready() {
            break;
        }
    }
    // 0.1 s of data at 250 Hz: 26 samples.
    assert_eq!(fed, 26);
    let arms: Vec<ArmStart> = layout
        .pad_start
        .iter()
        .map(|p| ArmStart {
            position: *p,
            velocity: Vector3::zeros(),
        })
        .collect();
    let perceived = perception.perceive(&arms).unwrap_or_else(|e| panic!("{e}"));
    let input = &perceived.input;
    assert!((input.t0 - 0.1).abs() < 1e-9);
    assert_eq!(input.contacts.len(), 2);
    assert!(perceived.search_status.is_some());

    // The contact time is after the lead time and at the bottom of the swing: the
    // catch target (0, 0.45, 0.56) lies right below the bottom (0, 0.45, 0.6), reached
    // a quarter period after the release from rest, (π/2) sqrt(L/g) = 0.869 s (0.875 s
    // with the 20° amplitude's period correction).
    let t_c = input.contact_time_guess;
    assert!(t_c >= input.t0 + 0.15, "{t_c}");
    assert!((t_c - 0.875).abs() < 0.02, "{t_c}");
    let truth_at = truth
        .predict(0.0, &start, &[t_c])
        .unwrap_or_else(|e| panic!("{e}"));
    let error = (truth_at[0].state.position - perceived.knot.state.position).norm();
    assert!(
        error < 0.02,
        "prediction off by {error} m at the contact time"
    );

    // Contacts lie on the box surface, on opposite faces, arm 0 on the +x side.
    let half = body.dimensions * 0.5;
    for c in &input.contacts {
        let ratio = c.point_body.component_div(&half).abs().max();
        assert!(
            (ratio - 1.0).abs() < 1e-6,
            "{:?} is not on the surface",
            c.point_body
        );
        assert!((c.normal_body.norm() - 1.0).abs() < 1e-9);
        // The inward normal points from the surface towards the CoM.
        assert!(c.normal_body.dot(&c.point_body) < 0.0);
    }
    assert!(
        input.contacts[0]
            .normal_body
            .dot(&input.contacts[1].normal_body)
            < -0.9
    );
    let pose = perceived.knot.state.pose();
    let world = |p: &Vector3<f64>| pose.transform_point(&Point3::from(*p)).coords;
    assert!(world(&input.contacts[0].point_body).x > world(&input.contacts[1].point_body).x);

    // A re-plan keeps contact time and contacts and skips the search.
    let next = data.get(fed).unwrap_or_else(|| panic!("more data"));
    perception.observe(next).unwrap_or_else(|e| panic!("{e}"));
    let again = perception.perceive(&arms).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(again.input.contacts, input.contacts);
    assert_eq!(again.input.contact_time_guess, t_c);
    assert!(again.search_status.is_none());
    assert!(again.input.t0 > input.t0);

    // From the true state instead of the estimate (a nominal throw for a stored
    // guess): the same contact time and nearly the same contacts, and the re-plan
    // memory above is untouched.
    let at_ready = truth
        .predict(0.0, &start, &[0.1])
        .unwrap_or_else(|e| panic!("{e}"));
    let nominal = perception
        .perceive_state(0.1, &at_ready[0].state, &arms)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!((nominal.input.contact_time_guess - t_c).abs() < 1e-9);
    for (a, b) in nominal.input.contacts.iter().zip(&input.contacts) {
        assert!((a.point_body - b.point_body).norm() < 0.02);
    }
    assert_eq!(nominal.input.object_state, at_ready[0].state);
    let third = perception.perceive(&arms).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        third.search_status.is_none(),
        "perceive_state kept the memory"
    );
    assert_eq!(third.input.contacts, input.contacts);
    assert!(perception.predict_state(0.2, &start, 0.1).is_err());
}

/// A plan that moves each pad 0.15 m towards the centre line with a smooth profile
/// over 0.4 s, then ramps a push of 20 N along -x/+x at 1000 N/m over 0.1 s.
fn hand_made_plan(layout: &RobotLayout) -> Plan {
    let duration = 0.4;
    let arms = layout
        .pad_start
        .iter()
        .enumerate()
        .map(|(k, start)| {
            let sign = if k == 0 { -1.0 } else { 1.0 };
            let travel = Vector3::new(0.15 * sign, -0.05, 0.05);
            let samples = (0..=60)
                .map(|i| {
                    let t = i as f64 * 0.01;
                    let s = (t / duration).min(1.0);
                    // Minimum-jerk profile.
                    let (p, v, a) = (
                        10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5),
                        (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / duration,
                        (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)) / duration.powi(2),
                    );
                    let in_contact = t > duration;
                    PlanSample {
                        t,
                        mode: if in_contact {
                            ContactMode::Stiff
                        } else {
                            ContactMode::Free
                        },
                        position: start + travel * p,
                        velocity: travel * v,
                        acceleration: travel * a,
                        force: Vector3::new(
                            20.0 * sign * ((t - duration) / 0.1).clamp(0.0, 1.0),
                            0.0,
                            0.0,
                        ),
                        stiffness: Vector3::repeat(1000.0),
                    }
                })
                .collect();
            ArmPlan {
                contact_point_body: Vector3::zeros(),
                contact_normal_body: Vector3::new(sign, 0.0, 0.0),
                samples,
            }
        })
        .collect();
    Plan {
        contact_time: duration,
        arms,
        object: Vec::new(),
        stats: PlanStats::default(),
    }
}

#[test]
fn control_follows_a_hand_made_plan_within_limits() {
    let layout = RobotLayout::default();
    let settings = ControlSettings::default();
    let mut controller =
        DualArmController::new(&layout, settings).unwrap_or_else(|e| panic!("{e}"));
    let plan = hand_made_plan(&layout);
    let mut worst: f64 = 0.0;
    let mut worst_t = 0.0;
    for i in 0..600 {
        let t = i as f64 * settings.dt_s;
        let tick = controller.tick(&plan, t).unwrap_or_else(|e| panic!("{e}"));
        assert!(tick.ik_ok);
        // The commanded joints reach the set point one tick ahead.
        for (k, arm) in tick.arms.iter().enumerate() {
            let Some(sample) = plan.arms[k].sample_at(t + settings.dt_s) else {
                panic!("plan sample");
            };
            let wanted = setpoint_from_sample(&sample, &settings)
                .unwrap_or_else(|e| panic!("{e}"))
                .position;
            let error = (arm.reached - wanted).norm();
            if error > worst {
                worst = error;
                worst_t = t;
            }
            assert!(arm.velocity_ratio <= 1.0 + 1e-9);
        }
    }
    // The set point leads the plan by the feed-forward (m ẍ + D ẋ)/K, whose rate jumps
    // with the minimum-jerk start; the joint acceleration limits bound how fast the IK
    // follows, so the transient error is a few mm, and the static one vanishes.
    assert!(worst < 0.01, "tracking error {worst} m at t = {worst_t} s");
    assert!(controller.max_velocity_ratio() > 0.0);
    assert!(controller.max_velocity_ratio() <= settings.ik.velocity_scale + 1e-6);
    // In contact the set point sits F/K = 2 cm inside the object from the planned pad,
    // and the joints reach it.
    let end = controller
        .tick(&plan, 0.6)
        .unwrap_or_else(|e| panic!("{e}"));
    let static_error = (end.arms[0].reached - end.arms[0].setpoint.position).norm();
    assert!(static_error < 1e-3, "{static_error}");
    let offset = end.arms[0].setpoint.position - end.arms[0].setpoint.planned_position;
    assert!((offset.x + 0.02).abs() < 1e-9, "{offset}");
}

proptest! {
    /// The set point balances the pad model `m ẍ = K (x_d − x) − D ẋ − F` whenever the
    /// offset is not clipped.
    #[test]
    fn setpoint_balances_the_impedance(
        f in proptest::array::uniform3(-100.0f64..100.0),
        v in proptest::array::uniform3(-2.0f64..2.0),
        a in proptest::array::uniform3(-20.0f64..20.0),
        k in proptest::array::uniform3(500.0f64..5000.0),
    ) {
        let settings = ControlSettings::default();
        let sample = PlanSample {
            t: 0.0,
            mode: ContactMode::Soft,
            position: Vector3::new(0.1, 0.2, 0.3),
            velocity: Vector3::from(v),
            acceleration: Vector3::from(a),
            force: Vector3::from(f),
            stiffness: Vector3::from(k),
        };
        let sp = setpoint_from_sample(&sample, &settings).unwrap_or_else(|e| panic!("{e}"));
        if !sp.offset_clipped {
            let residual = (sp.position - sample.position).component_mul(&sp.stiffness)
                - sp.damping.component_mul(&sample.velocity)
                - sample.force
                - sample.acceleration * settings.effective_mass_kg;
            prop_assert!(residual.norm() < 1e-8 * (1.0 + sample.force.norm()));
        } else {
            prop_assert!((sp.position - sample.position).norm() <= settings.max_setpoint_offset_m + 1e-12);
        }
    }
}

/// Paces the loop like a robot link: each tick takes `period` of wall-clock time.
struct PacedLink {
    period: std::time::Duration,
    ticks: usize,
}

impl impact_catching::pipeline::JointLink for PacedLink {
    fn exchange(
        &mut self,
        _t: f64,
        commands: &[iiwa_driver::JointVector; 2],
    ) -> impact_catching::pipeline::Result<[iiwa_driver::JointVector; 2]> {
        std::thread::sleep(self.period);
        self.ticks += 1;
        Ok(*commands)
    }
}

#[test]
fn background_planning_never_blocks_a_tick_and_its_plans_take_over() {
    use impact_catching::pipeline::CatchingSystem;
    use impact_catching::planner::PlannerVariant;
    use impact_catching::scenario::Scenario;
    let setup = Scenario::Conveyor.nominal();
    let mut settings = SystemSettings::default();
    settings.background_planning = true;
    settings.duration_s = Some(0.5);
    let link = PacedLink {
        period: std::time::Duration::from_millis(1),
        ticks: 0,
    };
    let mut system = CatchingSystem::with_link(&setup, PlannerVariant::Aware, 3, settings, link)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut slowest_tick = std::time::Duration::ZERO;
    let mut planned_at = None;
    while !system.is_finished() {
        let started = std::time::Instant::now();
        system.step().unwrap_or_else(|e| panic!("{e}"));
        slowest_tick = slowest_tick.max(started.elapsed());
        if planned_at.is_none() && system.plan().is_some() {
            planned_at = Some(system.world().time());
        }
    }
    let (run, link) = system.finish_with_link();
    assert_eq!(link.ticks, 500);
    let first = run
        .timeline
        .first_plan()
        .unwrap_or_else(|| panic!("no plan arrived"));
    // The first plan is from the estimate at 0.1 s and arrives no earlier than one
    // tick later (the tick that submitted it did not wait for it).
    assert!((first.t - 0.1).abs() < 1e-9, "{}", first.t);
    let arrived = planned_at.unwrap_or_else(|| panic!("never followed"));
    assert!(arrived > first.t, "applied at {arrived} s");
    assert!(run.timeline.plans.len() >= 2, "no re-plan finished");
    assert!(run.timeline.plans.iter().all(|p| p.mmto_ms.is_finite()));
    println!(
        "first plan from t = {:.3} s applied at {arrived:.3} s; {} plans; slowest tick {slowest_tick:?}",
        first.t,
        run.timeline.plans.len()
    );
}

#[test]
fn system_settings_read_from_partial_json_and_are_checked() {
    let parsed: SystemSettings = serde_json::from_str(r#"{"slip_squeeze_gain_ns_m": 0.0}"#)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut expected = SystemSettings::default();
    expected.slip_squeeze_gain_ns_m = 0.0;
    assert_eq!(parsed, expected);
    assert!(parsed.validate().is_ok());
    let mut bad = SystemSettings::default();
    bad.slip_squeeze_max_n = f64::NAN;
    assert!(bad.validate().is_err());
    bad = SystemSettings::default();
    bad.slip_squeeze_stiffness_n_m = -1.0;
    assert!(bad.validate().is_err());
    // Nested settings of the root package are partial too.
    let nested: SystemSettings = serde_json::from_str(
        r#"{"perception": {"min_data_s": 0.12}, "control": {"damping_ratio": 0.9},
            "planner": {"max_pad_speed": 1.5}, "layout": {}}"#,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let mut expected = SystemSettings::default();
    expected.perception.min_data_s = 0.12;
    expected.control.damping_ratio = 0.9;
    expected.planner.max_pad_speed = 1.5;
    assert_eq!(nested, expected);
}
