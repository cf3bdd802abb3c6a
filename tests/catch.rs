//! End-to-end catches in the simulated world: perception, the planner with warm
//! re-plans, indirect force control and dual-arm IK, judged by the world.

use impact_catching::pipeline::{CatchRun, CatchingSystem, SystemSettings};
use impact_catching::planner::PlannerVariant;
use impact_catching::scenario::Scenario;

fn catch(scenario: Scenario) -> CatchRun {
    let setup = scenario.nominal();
    CatchingSystem::new(&setup, PlannerVariant::Aware, 1, SystemSettings::default())
        .and_then(CatchingSystem::run)
        .unwrap_or_else(|e| panic!("{}: {e}", scenario.name()))
}

fn assert_caught(run: &CatchRun) {
    let r = &run.report;
    assert!(
        r.caught,
        "{} not caught: {:?}, peaks {:?} N, final speed {} m/s",
        r.scenario, run.outcome.failure, r.peak_force_n, r.final_speed_m_s
    );
    assert!(r.final_speed_m_s < 0.05);
    assert!(r.replans > 0, "no re-plan");
    assert!(run.timeline.first_plan().is_some_and(|p| p.t >= 0.1 - 1e-9));
    assert!(
        r.max_joint_velocity_ratio <= 1.0,
        "{}",
        r.max_joint_velocity_ratio
    );
    assert!(r.peak_force_n.iter().all(|f| *f > 0.0));
}

// A full catch re-plans every 4 ms until contact; in the debug profile the planner's
// solves make that take minutes, so the success tests run on demand:
// `cargo test --release -p impact-catching --test catch -- --ignored`.
#[test]
#[ignore = "slow in debug: a full catch with warm re-plans; run with --release --ignored"]
fn nominal_swing_is_caught_by_the_aware_planner() {
    assert_caught(&catch(Scenario::Swing));
}

#[test]
#[ignore = "slow in debug: a full catch with warm re-plans; run with --release --ignored"]
fn nominal_conveyor_box_is_caught_by_the_aware_planner() {
    assert_caught(&catch(Scenario::Conveyor));
}

/// Randomised swing 73 of `ablation` (seed 1073): the pads cannot follow the box, which
/// slides along them; with the planned squeeze alone (10-30 N) a pad ran off its face
/// and the box bounced back into it at 1.4 kN, with the slip squeeze it is caught.
#[test]
#[ignore = "slow in debug: two full catches with warm re-plans; run with --release --ignored"]
fn slip_squeeze_keeps_a_sliding_swing_between_the_pads() {
    let setup = Scenario::Swing.randomised(1073);
    let run = |settings: SystemSettings| {
        CatchingSystem::new(&setup, PlannerVariant::Aware, 1073, settings)
            .and_then(CatchingSystem::run)
            .unwrap_or_else(|e| panic!("{e}"))
    };
    assert_caught(&run(SystemSettings::default()));
    let mut settings = SystemSettings::default();
    settings.slip_squeeze_gain_ns_m = 0.0;
    let without = run(settings);
    assert!(
        !without.report.caught,
        "caught without the slip squeeze too"
    );
}

/// The nominal flying box (5.2 m/s at contact) with 2 m/s pads and the graded approach
/// grid: the pads touch early and the box slides through them, and after that the
/// open-loop contact plan drags it on (not stopped within 1 s); with the post-contact
/// capture the pads brake it and hold its CoM while it swings about the grip line.
#[test]
#[ignore = "slow in debug: two full catches with warm re-plans; run with --release --ignored"]
fn capture_stops_the_nominal_flying_box() {
    let setup = Scenario::Flying.nominal();
    let run = |capture: bool| {
        let mut settings = SystemSettings::default();
        settings.planner.max_pad_speed = 2.0;
        settings.planner.approach_step_ratio = 0.6;
        settings.capture.enabled = capture;
        CatchingSystem::new(&setup, PlannerVariant::Aware, 1, settings)
            .and_then(CatchingSystem::run)
            .unwrap_or_else(|e| panic!("{e}"))
    };
    assert_caught(&run(true));
    let without = run(false);
    assert!(!without.report.caught, "caught without the capture too");
}

/// The first 0.15 s of the swing catch: the first plan is made after 0.1 s of data
/// and followed; the report and the command file are complete.
#[test]
fn first_plan_is_made_after_0_1_s_and_reported() {
    let setup = Scenario::Swing.nominal();
    let mut settings = SystemSettings::default();
    settings.duration_s = Some(0.15);
    settings.replan = false;
    let run = CatchingSystem::new(&setup, PlannerVariant::Aware, 1, settings)
        .and_then(CatchingSystem::run)
        .unwrap_or_else(|e| panic!("{e}"));
    let first = run
        .timeline
        .first_plan()
        .unwrap_or_else(|| panic!("no plan"));
    assert!((first.t - 0.1).abs() < 0.0041, "first plan at {}", first.t);
    assert!(run.report.timing_ms.first_plan_total > 0.0);
    assert!(run.report.timing_ms.contact_selection > 0.0);
    assert_eq!(run.report.replans, 0);
    assert!(run.report.max_joint_velocity_ratio <= 1.0);
    // catch.json carries every field of issue #9 §5.
    let json: serde_json::Value =
        serde_json::from_str(&run.report.to_json().unwrap_or_else(|e| panic!("{e}")))
            .unwrap_or_else(|e| panic!("{e}"));
    for key in [
        "scenario",
        "planner",
        "caught",
        "peak_force_n",
        "final_speed_m_s",
        "contact_speed_m_s",
        "timing_ms",
        "replans",
        "replan_ms_median",
        "max_joint_velocity_ratio",
    ] {
        assert!(json.get(key).is_some(), "catch.json lacks {key}");
    }
    for key in [
        "estimation",
        "prediction",
        "contact_selection",
        "mmto",
        "ik",
        "first_plan_total",
    ] {
        assert!(
            json["timing_ms"]
                .get(key)
                .and_then(|v| v.as_f64())
                .is_some_and(|v| v >= 0.0),
            "timing_ms.{key}"
        );
    }
    assert_eq!(json["scenario"], "swing");
    assert_eq!(json["planner"], "aware");
    assert_eq!(json["peak_force_n"].as_array().map(Vec::len), Some(2));
    // commands.json is valid and one sample per tick.
    let commands = run.commands().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(commands.arms.len(), 2);
    assert_eq!(commands.arms[0].samples.len(), run.ticks.len());
}
