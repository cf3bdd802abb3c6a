//! The catching pipeline on the nominal swing (aware planner): the first plan after
//! 0.1 s of data (last EKF update + prediction + knot and contact selection + cold
//! MMTO) and one full loop step (EKF update + warm re-plan + one dual-arm control tick).

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use estimation::PoseMeasurement;
use impact_catching::pipeline::{
    ControlSettings, DualArmController, Perception, PerceptionSettings, RobotLayout,
};
use impact_catching::planner::{Planner, PlannerConfig, PlannerVariant};
use impact_catching::scenario::Scenario;
use impact_catching::world::{PadCommand, World, WorldConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// 0.3 s of 250 Hz measurements of the nominal swing, pads holding still.
fn measurements() -> Option<Vec<PoseMeasurement>> {
    let setup = Scenario::Swing.nominal();
    let mut world = World::new(WorldConfig::default(), setup.init.clone()).ok()?;
    for (k, pad) in setup.init.pads.iter().enumerate() {
        world
            .set_command(k, PadCommand::hold(pad.position, 2000.0))
            .ok()?;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut out = Vec::new();
    for i in 0..75 {
        world.advance_to(i as f64 * 0.004).ok()?;
        out.push(world.observe(&mut rng));
    }
    Some(out)
}

struct Parts {
    perception: Perception,
    layout: RobotLayout,
    config: PlannerConfig,
}

fn parts() -> Option<Parts> {
    let setup = Scenario::Swing.nominal();
    let mut layout = RobotLayout::default();
    layout.pad_start = setup.init.pads.map(|p| p.position);
    let perception = Perception::new(
        &setup.init.body,
        &setup.init.environment,
        &layout,
        PerceptionSettings::default(),
    )
    .ok()?;
    let mut config = PlannerConfig::default();
    config.pad_radius = WorldConfig::default().pad_radius_m;
    Some(Parts {
        perception,
        layout,
        config,
    })
}

fn bench(c: &mut Criterion) {
    let (Some(data), Some(parts)) = (measurements(), parts()) else {
        eprintln!("pipeline bench: set-up failed");
        return;
    };
    // Perception fed up to (not including) the sample that completes 0.1 s.
    let mut primed = parts.perception.clone();
    let mut next = 0;
    for m in &data {
        if primed.data_span_s() >= 0.1 - 0.004 - 1e-9 && primed.estimate().is_some() {
            break;
        }
        if primed.observe(m).is_err() {
            eprintln!("pipeline bench: EKF rejected a sample");
            return;
        }
        next += 1;
    }
    let Ok(controller) = DualArmController::new(&parts.layout, ControlSettings::default()) else {
        eprintln!("pipeline bench: controller set-up failed");
        return;
    };
    let arms = controller.arm_starts();
    let mut group = c.benchmark_group("pipeline");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    group.bench_function("first_plan_swing", |b| {
        b.iter_batched(
            || {
                (
                    primed.clone(),
                    Planner::new(parts.config.clone(), PlannerVariant::Aware).ok(),
                )
            },
            |(mut perception, planner)| {
                let plan = planner.and_then(|mut planner| {
                    perception.observe(data.get(next)?).ok()?;
                    let perceived = perception.perceive(&arms).ok()?;
                    planner.plan(&perceived.input).ok()
                });
                std::hint::black_box(plan)
            },
            BatchSize::PerIteration,
        );
    });
    group.bench_function("step_swing", |b| {
        b.iter_batched(
            || {
                let mut perception = primed.clone();
                let mut planner = Planner::new(parts.config.clone(), PlannerVariant::Aware).ok()?;
                perception.observe(data.get(next)?).ok()?;
                let plan = planner.plan(&perception.perceive(&arms).ok()?.input).ok()?;
                let controller =
                    DualArmController::new(&parts.layout, ControlSettings::default()).ok()?;
                Some((perception, planner, plan, controller))
            },
            |state| {
                let (mut perception, mut planner, _, mut controller) = state?;
                let m = data.get(next + 1)?;
                perception.observe(m).ok()?;
                let plan = planner.plan(&perception.perceive(&arms).ok()?.input).ok()?;
                let tick = controller.tick(&plan, m.t).ok()?;
                std::hint::black_box(Some(tick))
            },
            BatchSize::PerIteration,
        );
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
