//! The catching planner on swing-like and flying-like inputs: convergence,
//! the impact-aware properties, constraints at the solution, warm re-plans
//! and bad input.

use estimation::{
    BodyModel, Environment, FreeFlight, Predictor, PredictorSettings, RigidBodyState, Tether,
};
use impact_catching::plan::{ArmStart, ContactChoice, ContactMode, Plan, PlanningInput};
use impact_catching::planner::{
    PlanDetails, Planner, PlannerConfig, PlannerError, PlannerVariant, MAX_STIFFNESS,
};
use nalgebra::{UnitQuaternion, Vector3};

fn contacts() -> Vec<ContactChoice> {
    vec![
        ContactChoice {
            point_body: Vector3::new(0.275, 0.0, 0.0),
            normal_body: Vector3::new(-1.0, 0.0, 0.0),
        },
        ContactChoice {
            point_body: Vector3::new(-0.275, 0.0, 0.0),
            normal_body: Vector3::new(1.0, 0.0, 0.0),
        },
    ]
}

/// Pads at rest beside the object's CoM at contact `p`, 5 cm behind and above
/// it (reachable at the planner's 1 m/s pad speed bound).
fn arms_near(p: &Vector3<f64>) -> Vec<ArmStart> {
    [0.42, -0.42]
        .map(|x| ArmStart {
            position: Vector3::new(x, p.y + 0.05, p.z + 0.05),
            velocity: Vector3::zeros(),
        })
        .to_vec()
}

/// A box swinging on the default 3 m tether, released from rest at 20°,
/// planned 0.25 s before it passes the bottom (≈ 1.8 m/s).
fn swing_input() -> PlanningInput {
    swing_input_ahead(0.25)
}

/// As [`swing_input`], planned `lead` seconds before the bottom.
fn swing_input_ahead(lead: f64) -> PlanningInput {
    let tether = Tether::default();
    let body = BodyModel::default();
    let env = Environment::Tether(tether);
    let angle = 20_f64.to_radians();
    let reach = tether.length + tether.attachment.z;
    let release = RigidBodyState {
        position: tether.anchor + Vector3::new(0.0, angle.sin(), -angle.cos()) * reach,
        orientation: UnitQuaternion::from_euler_angles(-angle, 0.0, 0.0),
        linear_velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
    };
    let predictor = Predictor::new(&body, &env, &PredictorSettings::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let knots = predictor
        .predict_uniform(0.0, &release, 120, 0.01)
        .unwrap_or_else(|e| panic!("{e}"));
    // The bottom of the swing: the knot with the lowest CoM.
    let lowest = knots
        .iter()
        .min_by(|a, b| a.state.position.z.total_cmp(&b.state.position.z))
        .unwrap_or_else(|| panic!("no knots"));
    let (bottom, bottom_position) = (lowest.t, lowest.state.position);
    let t0 = bottom - lead;
    let start = predictor
        .predict(0.0, &release, &[t0])
        .unwrap_or_else(|e| panic!("{e}"));
    PlanningInput {
        t0,
        object_state: start[0].state,
        body,
        environment: env,
        contacts: contacts(),
        arms: arms_near(&bottom_position),
        contact_time_guess: bottom,
    }
}

/// A box thrown at the robots: at contact (0.25 s) it moves at 3.5 m/s
/// along −y and falls at 2 m/s, spinning at 0.5 rad/s about z.
fn flying_input() -> PlanningInput {
    let tau = 0.25;
    let pc = Vector3::new(0.0, 0.1, 0.9);
    let vc = Vector3::new(0.0, -3.5, -2.0);
    let g = Vector3::new(0.0, 0.0, -9.81);
    PlanningInput {
        t0: 0.0,
        object_state: RigidBodyState {
            position: pc - vc * tau + g * (0.5 * tau * tau),
            orientation: UnitQuaternion::identity(),
            linear_velocity: vc - g * tau,
            angular_velocity: Vector3::new(0.0, 0.0, 0.5),
        },
        body: BodyModel::default(),
        environment: Environment::FreeFlight(FreeFlight::default()),
        contacts: contacts(),
        arms: arms_near(&pc),
        contact_time_guess: tau,
    }
}

fn plan(variant: PlannerVariant, input: &PlanningInput) -> (Plan, PlanDetails) {
    let mut planner =
        Planner::new(PlannerConfig::default(), variant).unwrap_or_else(|e| panic!("{e}"));
    let plan = planner.plan(input).unwrap_or_else(|e| panic!("{e}"));
    let details = planner
        .last_details()
        .cloned()
        .unwrap_or_else(|| panic!("no details"));
    println!(
        "{} {:?} (n = {}, m = {}): {} it, {:.1} ms, J = {:.4}, viol {:.1e} (worst: {}); v_n {:?}, peak {:?}, K {:?}",
        variant.name(),
        input.environment,
        details.variables,
        details.constraints,
        plan.stats.iterations,
        plan.stats.solve_ms,
        plan.stats.objective,
        plan.stats.violation,
        details.worst_constraint,
        details.contact_normal_speed,
        details.peak_normal_force,
        details.stiffness
    );
    (plan, details)
}

fn check_solution(plan: &Plan, details: &PlanDetails, config: &PlannerConfig) {
    assert!(plan.stats.converged, "{:?}", plan.stats);
    assert!(plan.stats.violation < 1e-3, "{:?}", plan.stats);
    assert!(
        details.friction_ratio.iter().all(|r| *r <= 1.0 + 1e-4),
        "{details:?}"
    );
    assert!(
        details.workspace_excess.iter().all(|e| *e <= 1e-5),
        "{details:?}"
    );
    // The cone checked again from the plan's own samples and the object's attitude.
    for arm in &plan.arms {
        for s in arm.samples.iter().filter(|s| s.mode != ContactMode::Free) {
            let Some(obj) = plan.object.iter().find(|o| (o.t - s.t).abs() < 1e-12) else {
                panic!("no object sample at {}", s.t);
            };
            let n = obj.state.orientation * arm.contact_normal_body;
            let fnorm = s.force.dot(&n);
            let ft = (s.force - n * fnorm).norm();
            assert!(fnorm >= -1e-6, "{fnorm}");
            assert!(ft <= config.friction * fnorm + 1e-3, "{ft} vs {fnorm}");
        }
        for s in &arm.samples {
            assert!(s
                .stiffness
                .iter()
                .all(|k| *k > 0.0 && *k <= MAX_STIFFNESS + 1e-6));
        }
        let times: Vec<f64> = arm.samples.iter().map(|s| s.t).collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]));
    }
    // Object at rest at the end.
    let last = plan.object.last().map(|o| o.state).unwrap_or_default();
    assert!(last.linear_velocity.norm() < 1e-9);
    assert!(
        last.angular_velocity.norm() < 0.1,
        "{:?}",
        last.angular_velocity
    );
    assert!(details.contact_duration > 0.0);
}

#[test]
fn swing_aware_plan_converges_and_meets_the_constraints() {
    let input = swing_input();
    let (plan, details) = plan(PlannerVariant::Aware, &input);
    check_solution(&plan, &details, &PlannerConfig::default());
    for k in 0..2 {
        let [soft, stiff] = details.stiffness[k];
        assert!(soft <= stiff + 1e-6, "{soft} > {stiff}");
        assert!((2.0 - 1e-9..=MAX_STIFFNESS + 1e-6).contains(&soft));
        assert!(stiff <= MAX_STIFFNESS + 1e-6);
    }
    assert_eq!(plan.arms.len(), 2);
    assert!((plan.contact_time - input.contact_time_guess).abs() < 1e-12);
}

#[test]
fn flying_aware_plan_converges_and_meets_the_constraints() {
    let input = flying_input();
    let (plan, details) = plan(PlannerVariant::Aware, &input);
    check_solution(&plan, &details, &PlannerConfig::default());
    for k in 0..2 {
        assert!(details.stiffness[k][0] <= details.stiffness[k][1] + 1e-6);
    }
}

#[test]
fn aware_matches_velocities_and_plans_lower_peaks_than_agnostic() {
    for input in [swing_input(), flying_input()] {
        let (aware_plan, aware) = plan(PlannerVariant::Aware, &input);
        let (agnostic_plan, agnostic) = plan(PlannerVariant::Agnostic, &input);
        assert!(aware_plan.stats.converged && agnostic_plan.stats.converged);
        let speed = |d: &PlanDetails| {
            d.contact_normal_speed
                .iter()
                .fold(0.0_f64, |a, v| a.max(v.abs()))
        };
        assert!(
            speed(&aware) < 0.2 * speed(&agnostic),
            "aware {:?} vs agnostic {:?}",
            aware.contact_normal_speed,
            agnostic.contact_normal_speed
        );
        let peak = |d: &PlanDetails| {
            d.peak_normal_force
                .iter()
                .zip(&d.impact_peak_force)
                .fold(0.0_f64, |a, (f, i)| a.max(f.max(*i)))
        };
        assert!(peak(&aware) < peak(&agnostic), "{aware:?} vs {agnostic:?}");
    }
}

/// `input` moved to `t`: the object predicted there, the pads where `plan` has them.
/// The input's own environment model, as the pipeline predicts with it.
fn predictor_of(input: &PlanningInput) -> Predictor {
    Predictor::new(
        &input.body,
        &input.environment,
        &PredictorSettings::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn shifted_input(
    input: &PlanningInput,
    predictor: &Predictor,
    plan: &Plan,
    t: f64,
) -> PlanningInput {
    let state = predictor
        .predict(input.t0, &input.object_state, &[t])
        .unwrap_or_else(|e| panic!("{e}"))[0]
        .state;
    let arms = plan
        .arms
        .iter()
        .map(|a| {
            let s = a.sample_at(t).unwrap_or_else(|| panic!("no sample"));
            ArmStart {
                position: s.position,
                velocity: s.velocity,
            }
        })
        .collect();
    PlanningInput {
        t0: t,
        object_state: state,
        arms,
        ..input.clone()
    }
}

#[test]
fn warm_replan_after_4_ms_takes_fewer_iterations_than_cold() {
    for input in [swing_input(), flying_input()] {
        let mut planner = Planner::new(PlannerConfig::default(), PlannerVariant::Aware)
            .unwrap_or_else(|e| panic!("{e}"));
        let first = planner.plan(&input).unwrap_or_else(|e| panic!("{e}"));
        assert!(first.stats.converged && !first.stats.warm);
        let predictor = predictor_of(&input);
        let next = shifted_input(&input, &predictor, &first, input.t0 + 0.004);
        let warm = planner.plan(&next).unwrap_or_else(|e| panic!("{e}"));
        let mut cold_planner = Planner::new(PlannerConfig::default(), PlannerVariant::Aware)
            .unwrap_or_else(|e| panic!("{e}"));
        let cold = cold_planner.plan(&next).unwrap_or_else(|e| panic!("{e}"));
        println!(
            "warm {} it {:.1} ms, cold {} it {:.1} ms",
            warm.stats.iterations, warm.stats.solve_ms, cold.stats.iterations, cold.stats.solve_ms
        );
        assert!(warm.stats.warm && warm.stats.converged && cold.stats.converged);
        assert!(warm.stats.iterations < cold.stats.iterations);
        // Reset makes the next plan cold again.
        planner.reset();
        let again = planner.plan(&next).unwrap_or_else(|e| panic!("{e}"));
        assert!(!again.stats.warm && again.stats.converged);
        assert_eq!(again.stats.iterations, cold.stats.iterations);
    }
}

#[test]
fn a_graded_approach_puts_knots_near_contact_and_replans_warm() {
    let mut config = PlannerConfig::default();
    config.approach_step_ratio = 0.6;
    let input = swing_input();
    let mut planner =
        Planner::new(config.clone(), PlannerVariant::Aware).unwrap_or_else(|e| panic!("{e}"));
    let first = planner.plan(&input).unwrap_or_else(|e| panic!("{e}"));
    let details = planner
        .last_details()
        .cloned()
        .unwrap_or_else(|| panic!("no details"));
    check_solution(&first, &details, &config);
    // The approach samples sit on the geometric grid from t0 to the contact.
    let approach = input.contact_time_guess - input.t0;
    let scales = config.approach_step_scales();
    let free: Vec<f64> = first.arms[0]
        .samples
        .iter()
        .filter(|s| s.mode == ContactMode::Free)
        .map(|s| s.t)
        .collect();
    assert_eq!(free.len(), scales.len() + 1);
    let mut t = input.t0;
    for (k, scale) in scales.iter().enumerate() {
        assert!((free[k] - t).abs() < 1e-12, "knot {k}: {} vs {t}", free[k]);
        t += scale * approach / scales.len() as f64;
    }
    assert!((free[scales.len()] - input.contact_time_guess).abs() < 1e-12);
    let last_step = free[scales.len()] - free[scales.len() - 1];
    assert!(
        last_step < 0.25 * approach / scales.len() as f64,
        "{last_step}"
    );
    // A re-plan 4 ms later re-samples the previous approach on its own grid.
    let predictor = predictor_of(&input);
    let next = shifted_input(&input, &predictor, &first, input.t0 + 0.004);
    let warm = planner.plan(&next).unwrap_or_else(|e| panic!("{e}"));
    assert!(warm.stats.warm && warm.stats.converged, "{:?}", warm.stats);
    assert!(warm.stats.iterations < first.stats.iterations);
}

#[test]
fn bad_input_gives_typed_errors() {
    let mut planner = Planner::new(PlannerConfig::default(), PlannerVariant::Aware)
        .unwrap_or_else(|e| panic!("{e}"));
    let good = flying_input();
    let mut nan = good.clone();
    nan.object_state.linear_velocity.x = f64::NAN;
    assert!(matches!(
        planner.plan(&nan),
        Err(PlannerError::NonFiniteInput { .. })
    ));
    let mut one_arm = good.clone();
    one_arm.arms.pop();
    assert!(matches!(
        planner.plan(&one_arm),
        Err(PlannerError::WrongArmCount {
            what: "arms",
            got: 1
        })
    ));
    let mut three = good.clone();
    three.contacts.push(three.contacts[0]);
    assert!(matches!(
        planner.plan(&three),
        Err(PlannerError::WrongArmCount {
            what: "contacts",
            got: 3
        })
    ));
    let mut massless = good.clone();
    massless.body.mass = -1.0;
    assert!(matches!(
        planner.plan(&massless),
        Err(PlannerError::InvalidBody(_))
    ));
    let mut soon = good.clone();
    soon.contact_time_guess = soon.t0 + 0.001;
    assert!(matches!(
        planner.plan(&soon),
        Err(PlannerError::ContactTooSoon { .. })
    ));
    let mut zero_normal = good.clone();
    zero_normal.contacts[1].normal_body = Vector3::zeros();
    assert!(matches!(
        planner.plan(&zero_normal),
        Err(PlannerError::InvalidContact { arm: 1, .. })
    ));
    let mut config = PlannerConfig::default();
    config.desired_mass = 0.0;
    assert!(matches!(
        Planner::new(config, PlannerVariant::Aware),
        Err(PlannerError::InvalidConfig { .. })
    ));
}

/// On the conveyor the catch ends moving with the belt (issue #9 judges the speed
/// relative to it), and the hold keeps moving with it.
#[test]
fn conveyor_catch_ends_at_the_belt_velocity() {
    let setup = impact_catching::scenario::Scenario::Conveyor.nominal();
    let belt = match setup.init.environment {
        Environment::Conveyor(c) => c.belt_velocity,
        _ => panic!("the conveyor scenario has no belt"),
    };
    // 0.3 s before the box passes y = 0.45 (the catch target's y).
    let t0 = 0.5;
    let tc = t0 + 0.3;
    let mut state = setup.init.object_state;
    state.position += state.linear_velocity * t0;
    let contact_position = state.position + state.linear_velocity * (tc - t0);
    let input = PlanningInput {
        t0,
        object_state: state,
        body: setup.init.body.clone(),
        environment: setup.init.environment,
        contacts: contacts(),
        arms: arms_near(&contact_position),
        contact_time_guess: tc,
    };
    let (plan, details) = plan(PlannerVariant::Aware, &input);
    assert!(plan.stats.converged, "{:?}", plan.stats);
    assert!(
        details.worst_violation < 1e-3,
        "{}",
        details.worst_constraint
    );
    let contact_end = plan
        .object
        .iter()
        .rev()
        .nth(2)
        .map(|o| o.state.linear_velocity)
        .unwrap_or_default();
    assert!(
        (contact_end - belt).norm() < 1e-9,
        "{contact_end:?} vs {belt:?}"
    );
    for arm in &plan.arms {
        let last = arm.samples.last().unwrap_or_else(|| panic!("empty arm"));
        assert!((last.velocity - belt).norm() < 1e-9);
    }
}

#[test]
fn a_stored_guess_makes_the_first_real_plan_warm() {
    // Prime with the nominal throw, then plan a perturbed one (as noisy data would
    // give): the first real plan starts warm and converges in fewer iterations.
    let nominal = flying_input();
    let mut planner = Planner::new(PlannerConfig::default(), PlannerVariant::Aware)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(!planner.has_stored_guess());
    let primed = planner.prime(&nominal).unwrap_or_else(|e| panic!("{e}"));
    assert!(primed.converged);
    assert!(planner.has_stored_guess());
    assert!(planner.last_details().is_none(), "priming is not a plan");
    let mut actual = nominal.clone();
    actual.object_state.linear_velocity += Vector3::new(0.01, -0.02, 0.01);
    actual.object_state.position += Vector3::new(0.002, 0.0, -0.001);
    let first = planner.plan(&actual).unwrap_or_else(|e| panic!("{e}"));
    let mut cold_planner = Planner::new(PlannerConfig::default(), PlannerVariant::Aware)
        .unwrap_or_else(|e| panic!("{e}"));
    let cold = cold_planner.plan(&actual).unwrap_or_else(|e| panic!("{e}"));
    println!(
        "primed {} it; first plan warm {} it, cold {} it",
        primed.iterations, first.stats.iterations, cold.stats.iterations
    );
    assert!(first.stats.converged && first.stats.warm);
    assert!(!planner.has_stored_guess(), "the guess is used once");
    assert!(first.stats.iterations < cold.stats.iterations);
    assert!(
        (first.stats.objective - cold.stats.objective).abs()
            <= 1e-3 * cold.stats.objective.abs().max(1.0)
    );
    // Reset forgets the guess.
    planner.reset();
    assert!(!planner.has_stored_guess());
}

#[test]
fn an_unconverged_replan_keeps_the_last_plan_as_the_next_warm_start() {
    // Every re-plan gets one iteration: it stops at the limit, unconverged.
    let mut config = PlannerConfig::default();
    config.replan_max_iter = 1;
    let input = flying_input();
    let mut planner = Planner::new(config, PlannerVariant::Aware).unwrap_or_else(|e| panic!("{e}"));
    let first = planner.plan(&input).unwrap_or_else(|e| panic!("{e}"));
    assert!(first.stats.converged && !first.stats.warm);
    let mut next = input.clone();
    next.t0 += 0.004;
    next.object_state.position.x += 0.01;
    for _ in 0..2 {
        let replan = planner.plan(&next).unwrap_or_else(|e| panic!("{e}"));
        // Warm both times: the failed first re-plan did not make the second cold.
        assert!(
            replan.stats.warm && !replan.stats.converged,
            "{:?}",
            replan.stats
        );
    }
    let mut bad = PlannerConfig::default();
    bad.replan_max_iter = 0;
    assert!(bad.validate().is_err());
}

/// The largest excess `max(v, 0)² − (2 a g + m²)` of a pad's normal closing speed `v`
/// on its predicted face over the landing cap, at the approach knots of `plan` where the
/// object is within the guard distance of its contact position (gap `g` to the face).
fn landing_excess(plan: &Plan, config: &PlannerConfig) -> f64 {
    let nf = config.free_intervals;
    let Some(contact) = plan.object.get(nf) else {
        panic!("no contact state");
    };
    let (a, m) = (config.approach_deceleration, config.landing_speed_margin);
    let mut worst = f64::NEG_INFINITY;
    for arm in &plan.arms {
        let pad_body = arm.contact_point_body - arm.contact_normal_body * config.pad_radius;
        for knot in plan.object.iter().take(nf).skip(1) {
            let s = &knot.state;
            if (s.position - contact.state.position).norm() > config.approach_guard_distance {
                continue;
            }
            let pad = arm.sample_at(knot.t).unwrap_or_else(|| panic!("no sample"));
            let r = s.orientation * pad_body;
            let inward = s.orientation * arm.contact_normal_body;
            let face_velocity = s.linear_velocity + s.angular_velocity.cross(&r);
            let closing = inward.dot(&(pad.velocity - face_velocity)).max(0.0);
            let gap = -inward.dot(&(pad.position - (s.position + r)));
            worst = worst.max(closing * closing - (2.0 * a * gap.max(0.0) + m * m));
        }
    }
    worst
}

/// Plans `input`, then re-plans warm every 4 ms until `before_contact` seconds before
/// its contact time, each from the last kept plan's pad state; a re-plan is kept when
/// `keep(plan, its input)` says so. Returns the first and the last kept plan.
fn replan_every_4ms(
    config: &PlannerConfig,
    input: &PlanningInput,
    before_contact: f64,
    mut keep: impl FnMut(&Plan, &PlanningInput) -> bool,
) -> (Plan, Plan) {
    let mut planner =
        Planner::new(config.clone(), PlannerVariant::Aware).unwrap_or_else(|e| panic!("{e}"));
    let first = planner.plan(input).unwrap_or_else(|e| panic!("{e}"));
    let predictor = predictor_of(input);
    let mut plan = first.clone();
    let mut t = input.t0;
    while t + 0.004 < input.contact_time_guess - before_contact {
        t += 0.004;
        let next = shifted_input(input, &predictor, &plan, t);
        let replan = planner.plan(&next).unwrap_or_else(|e| panic!("{e}"));
        if keep(&replan, &next) {
            plan = replan;
        }
    }
    (first, plan)
}

/// Warm re-plans every 4 ms of a swing, from 0.6 s to 0.05 s before contact (the
/// pipeline's first plan comes 0.78 s ahead), each from the previous plan's pad state;
/// returns the last plan.
fn replanned_swing(config: &PlannerConfig) -> Plan {
    let (_, last) = replan_every_4ms(config, &swing_input_ahead(0.6), 0.05, |plan, _| {
        assert!(plan.stats.warm && plan.stats.converged, "{:?}", plan.stats);
        true
    });
    last
}

#[test]
fn warm_replans_land_under_the_closing_speed_cap() {
    let config = PlannerConfig::default();
    let capped = landing_excess(&replanned_swing(&config), &config);
    let mut open = config.clone();
    open.landing_speed_margin = 100.0;
    let uncapped = landing_excess(&replanned_swing(&open), &config);
    println!("landing excess with the cap {capped:.2e}, without {uncapped:.2e} (m/s)²");
    assert!(capped <= 1e-4, "{capped}");
    assert!(uncapped > 1e-3, "the cap never binds here: {uncapped}");
}

/// The thrown box of the `flying` scenario planned from `t0` with the pads at their
/// start, contacts on its body ±y faces (those facing the arms at contact, 0.65 s).
fn thrown_box_input(t0: f64) -> PlanningInput {
    let setup = impact_catching::scenario::Scenario::Flying.nominal();
    let init = &setup.init;
    let predictor = Predictor::new(&init.body, &init.environment, &PredictorSettings::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let start = predictor
        .predict(0.0, &init.object_state, &[t0])
        .unwrap_or_else(|e| panic!("{e}"));
    PlanningInput {
        t0,
        object_state: start[0].state,
        body: init.body.clone(),
        environment: init.environment,
        contacts: vec![
            ContactChoice {
                point_body: Vector3::new(0.0, -0.2, 0.0),
                normal_body: Vector3::y(),
            },
            ContactChoice {
                point_body: Vector3::new(0.0, 0.2, 0.0),
                normal_body: -Vector3::y(),
            },
        ],
        arms: init
            .pads
            .iter()
            .map(|p| ArmStart {
                position: p.position,
                velocity: p.velocity,
            })
            .collect(),
        contact_time_guess: 0.65,
    }
}

/// The deepest overlap (m) of a pad sphere with the object at the approach knots
/// before contact, from the plan's own object states (negative: clear by that much).
fn approach_overlap(plan: &Plan, input: &PlanningInput, config: &PlannerConfig) -> f64 {
    let half = input.body.dimensions * 0.5;
    let mut worst = f64::NEG_INFINITY;
    for knot in plan.object.iter().take(config.free_intervals).skip(1) {
        for arm in &plan.arms {
            let pad = arm.sample_at(knot.t).unwrap_or_else(|| panic!("no sample"));
            let s = &knot.state;
            let b = s.orientation.inverse() * (pad.position - s.position);
            let outside = b.abs() - half;
            let distance = if outside.max() <= 0.0 {
                outside.max()
            } else {
                outside.map(|d| d.max(0.0)).norm()
            };
            worst = worst.max(config.pad_radius - distance);
        }
    }
    worst
}

/// Warm re-plans every 4 ms of the thrown box from 0.3 s until 0.1 s before contact,
/// each from the previous converged plan's pad state; the deepest overlap over all of
/// them.
fn replanned_throw_overlap(config: &PlannerConfig) -> f64 {
    let input = thrown_box_input(0.3);
    let mut worst = f64::NEG_INFINITY;
    let (first, _) = replan_every_4ms(config, &input, 0.1, |plan, next| {
        if plan.stats.converged {
            worst = worst.max(approach_overlap(plan, next, config));
        }
        plan.stats.converged
    });
    worst.max(approach_overlap(&first, &input, config))
}

#[test]
fn approach_keeps_the_pads_out_of_a_thrown_box() {
    let mut config = PlannerConfig::default();
    config.max_pad_speed = 2.0;
    config.pad_radius = 0.04; // the world's
    let kept_out = replanned_throw_overlap(&config);
    config.avoid_object = false;
    let free = replanned_throw_overlap(&config);
    println!(
        "deepest pad overlap with the box: {kept_out:.4} m with avoidance, {free:.4} m without"
    );
    // The rounded box lets a pad graze an edge or corner by up to 0.47 ρ (formulation).
    let allowed = 0.47 * config.pad_radius;
    assert!(kept_out <= allowed + 1e-4, "{kept_out}");
    assert!(
        free > allowed + 5e-3,
        "without avoidance no pad goes deeper: {free}"
    );
}
