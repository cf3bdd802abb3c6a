//! commands.json v1: schema, round trip, validation and replay in the world.

use estimation::{BodyModel, Environment, FreeFlight, RigidBodyState, Tether};
use impact_catching::commands::{replay, CommandsContext, CommandsError, CommandsFile, FORMAT_V1};
use impact_catching::plan::{ArmPlan, ContactMode, Plan, PlanSample, PlanStats};
use impact_catching::scenario::Scenario;
use impact_catching::world::{Failure, PadState, WorldConfig};
use nalgebra::Vector3;

const HALF_X: f64 = 0.275;

fn sample(
    t: f64,
    position: Vector3<f64>,
    force: Vector3<f64>,
    k: f64,
    mode: ContactMode,
) -> PlanSample {
    PlanSample {
        t,
        mode,
        position,
        velocity: Vector3::zeros(),
        acceleration: Vector3::zeros(),
        force,
        stiffness: Vector3::repeat(k),
    }
}

/// A box at rest at `centre`, each pad on its ±x face pressing with `force` N through a
/// stiffness `k` N/m via the set point `x + F/K`; a plan of two samples per arm.
fn hold_plan(
    centre: Vector3<f64>,
    force: f64,
    k: f64,
) -> (Plan, Vec<Vec<Vector3<f64>>>, [PadState; 2]) {
    let surface = HALF_X + WorldConfig::default().pad_radius_m;
    let mut arms = Vec::new();
    let mut setpoints = Vec::new();
    let mut pads = [PadState::default(); 2];
    for (arm, side) in [1.0, -1.0].into_iter().enumerate() {
        let x = centre + Vector3::new(side * surface, 0.0, 0.0);
        let f = Vector3::new(-side * force, 0.0, 0.0);
        let samples = vec![
            sample(10.0, x, f, k, ContactMode::Stiff),
            sample(12.0, x, f, k, ContactMode::Stiff),
        ];
        setpoints.push(samples.iter().map(|s| s.position + s.force / k).collect());
        arms.push(ArmPlan {
            contact_point_body: Vector3::new(side * HALF_X, 0.0, 0.0),
            contact_normal_body: Vector3::new(-side, 0.0, 0.0),
            samples,
        });
        if let Some(p) = pads.get_mut(arm) {
            *p = PadState::at_rest(x);
        }
    }
    let plan = Plan {
        contact_time: 10.0,
        arms,
        object: Vec::new(),
        stats: PlanStats::default(),
    };
    (plan, setpoints, pads)
}

fn context(centre: Vector3<f64>, pads: [PadState; 2], environment: Environment) -> CommandsContext {
    CommandsContext {
        t0: 10.0,
        dt_s: 0.002,
        initial_state: RigidBodyState {
            position: centre,
            ..RigidBodyState::default()
        },
        body: BodyModel::default(),
        environment,
        world: WorldConfig::default(),
        pads,
        arm_names: ["right".to_owned(), "left".to_owned()],
    }
}

fn hold_file(force: f64) -> CommandsFile {
    let centre = Vector3::new(0.0, 0.5, 0.6);
    let (plan, setpoints, pads) = hold_plan(centre, force, 2000.0);
    let ctx = context(centre, pads, Environment::FreeFlight(FreeFlight::default()));
    CommandsFile::from_plan(&plan, &ctx, &setpoints).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn json_round_trip_keeps_every_field() {
    let file = hold_file(80.0);
    let json = file.to_json().unwrap();
    let back = CommandsFile::from_json(&json).unwrap();
    assert_eq!(back, file);
    let dir = std::env::temp_dir().join(format!("commands-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("commands.json");
    file.write(&path).unwrap();
    assert_eq!(CommandsFile::read(&path).unwrap(), file);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn schema_uses_the_issue_names_and_units() {
    let v: serde_json::Value = serde_json::from_str(&hold_file(80.0).to_json().unwrap()).unwrap();
    assert_eq!(v["format"], FORMAT_V1);
    assert_eq!(v["gravity"], serde_json::json!([0.0, 0.0, -9.81]));
    assert_eq!(
        v["planned_contact_time_s"], 0.0,
        "t = 0 at the initial state"
    );
    assert_eq!(v["dt_s"], 0.002);
    let object = &v["object"];
    assert_eq!(object["mass_kg"], 4.2);
    assert_eq!(object["size_m"], serde_json::json!([0.55, 0.40, 0.42]));
    assert!((object["inertia_body"][0][0].as_f64().unwrap() - 0.117740).abs() < 1e-6);
    assert_eq!(
        object["initial_state"]["quaternion_wxyz"],
        serde_json::json!([1.0, 0.0, 0.0, 0.0])
    );
    for key in ["position", "velocity", "angular_velocity_world"] {
        assert!(object["initial_state"][key].is_array(), "{key}");
    }
    assert_eq!(object["environment"]["kind"], "free-flight");
    assert!(object["environment"].get("tether_anchor").is_none());
    for key in [
        "friction",
        "pad_radius_m",
        "pad_stiffness_n_m",
        "pad_damping_ratio",
    ] {
        assert!(v["contact"][key].is_number(), "{key}");
    }
    let arm = &v["arms"][0];
    assert_eq!(arm["name"], "right");
    for key in [
        "effective_mass_kg",
        "initial_position",
        "initial_velocity",
        "contact_point_body",
        "contact_normal_body",
    ] {
        assert!(!arm[key].is_null(), "{key}");
    }
    let s = &arm["samples"][1];
    assert_eq!(s["t_s"], 2.0);
    assert_eq!(s["mode"], "stiff");
    for key in [
        "setpoint",
        "stiffness_n_m",
        "damping_ns_m",
        "planned_position",
        "planned_force_n",
    ] {
        assert!(s[key].is_array(), "{key}");
    }
    // Setpoint = planned position + F/K: 80 N / 2000 N/m = 4 cm inside the face.
    let (x_s, x_p) = (
        s["setpoint"][0].as_f64().unwrap(),
        s["planned_position"][0].as_f64().unwrap(),
    );
    assert!((x_p - x_s - 0.04).abs() < 1e-12);
    // Damping written as the world's critical damping for 2000 N/m on 3 kg.
    assert!(
        (s["damping_ns_m"][2].as_f64().unwrap() - 2.0 * (2000.0_f64 * 3.0).sqrt()).abs() < 1e-9
    );
}

#[test]
fn tether_and_conveyor_environments_round_trip() {
    for scenario in [Scenario::Swing, Scenario::Conveyor] {
        let setup = scenario.nominal();
        let centre = setup.init.object_state.position;
        let (plan, setpoints, pads) = hold_plan(centre, 50.0, 1000.0);
        let mut ctx = context(centre, pads, setup.init.environment);
        ctx.initial_state = setup.init.object_state;
        let file = CommandsFile::from_plan(&plan, &ctx, &setpoints).unwrap();
        let back = CommandsFile::from_json(&file.to_json().unwrap()).unwrap();
        assert_eq!(
            back.object.environment.to_environment().unwrap(),
            setup.init.environment
        );
        let v: serde_json::Value = serde_json::from_str(&file.to_json().unwrap()).unwrap();
        let kind = if scenario == Scenario::Swing {
            "tether"
        } else {
            "conveyor"
        };
        assert_eq!(v["object"]["environment"]["kind"], kind);
    }
}

#[test]
fn bad_files_are_rejected() {
    let good = hold_file(80.0);
    let mut wrong = good.clone();
    wrong.format = "impact-catching/commands/v0".to_owned();
    assert!(matches!(
        wrong.validate(),
        Err(CommandsError::Format { .. })
    ));
    let mut one_arm = good.clone();
    one_arm.arms.truncate(1);
    assert!(one_arm.validate().is_err());
    let mut unordered = good.clone();
    if let Some(s) = unordered.arms.get_mut(0).and_then(|a| a.samples.get_mut(1)) {
        s.t_s = -1.0;
    }
    assert!(unordered.validate().is_err());
    let mut nan = good.clone();
    nan.object.mass_kg = f64::NAN;
    assert!(nan.validate().is_err());
    let mut no_rope = good.clone();
    no_rope.object.environment.kind = impact_catching::commands::EnvironmentKind::Tether;
    assert!(matches!(
        no_rope.validate(),
        Err(CommandsError::Invalid { .. })
    ));
    assert!(matches!(
        CommandsFile::from_json("{\"format\": 3}"),
        Err(CommandsError::Json(_))
    ));
    assert!(matches!(
        replay(&wrong, &WorldConfig::default()),
        Err(CommandsError::Format { .. })
    ));
    // A plan whose set points do not match its samples.
    let centre = Vector3::new(0.0, 0.5, 0.6);
    let (plan, mut setpoints, pads) = hold_plan(centre, 80.0, 2000.0);
    if let Some(s) = setpoints.get_mut(1) {
        s.pop();
    }
    let ctx = context(centre, pads, Environment::FreeFlight(FreeFlight::default()));
    assert!(CommandsFile::from_plan(&plan, &ctx, &setpoints).is_err());
    let mut dragged = ctx.clone();
    dragged.environment = Environment::FreeFlight(FreeFlight::with_drag(0.1));
    let (plan, setpoints, _) = hold_plan(centre, 80.0, 2000.0);
    assert!(matches!(
        CommandsFile::from_plan(&plan, &dragged, &setpoints),
        Err(CommandsError::Unrepresentable(_))
    ));
    let mut roped = ctx;
    roped.environment = Environment::Tether(Tether::new(Vector3::zeros(), 0.0, Vector3::zeros()));
    assert!(CommandsFile::from_plan(&plan, &roped, &setpoints).is_err());
}

/// Two pads squeezing a resting box with 80 N each (friction 2 x 40 N against 41 N of
/// weight) hold it: caught, the force is what was commanded, the box barely moves.
#[test]
fn replayed_hold_keeps_a_resting_box() {
    let file = hold_file(80.0);
    let r = replay(&file, &WorldConfig::default()).unwrap();
    let o = r.outcome;
    assert!(o.caught, "{o:?}");
    let last = r.log.samples.last().unwrap();
    assert!(
        last.t >= 2.0 + 0.5 - 1e-9,
        "ran past the last sample: {}",
        last.t
    );
    for arm in 0..2 {
        assert!(
            (last.normal_force_n[arm] - 80.0).abs() < 2.0,
            "{}",
            last.normal_force_n[arm]
        );
        // Each pad carries half the weight through friction.
        let vertical = last.contact_force_n[arm].z;
        assert!((vertical - 4.2 * 9.81 / 2.0).abs() < 0.5, "{vertical}");
    }
    let sag = 0.6 - last.object.position.z;
    assert!(
        sag > 0.0 && sag < 0.03,
        "the held box sags {sag} m (pad compliance and creep)"
    );
}

/// The same hold with 20 N per side (friction 20 N < 41 N weight) drops the box.
#[test]
fn replayed_weak_hold_drops_the_box() {
    let r = replay(&hold_file(20.0), &WorldConfig::default()).unwrap();
    assert_eq!(r.outcome.failure, Some(Failure::Dropped), "{:?}", r.outcome);
}
