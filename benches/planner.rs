//! Catching planner (aware) on the inputs the pipeline really gives it: for each
//! nominal scenario, the perceived input after 0.1 s of noisy 250 Hz poses (the first
//! plan) and the input one sample (4 ms) later (the first re-plan).
//!
//! - `{scenario}_cold`: the first plan from the cold guess, model already compiled;
//! - `{scenario}_stored_guess`: the first plan warm from the stored guess (the plan of
//!   the nominal throw, as `SystemSettings::stored_guess` primes it before the run);
//! - `{scenario}_replan_4ms`: the first re-plan, 4 ms later, warm from that first plan
//!   (as in the loop; later re-plans, with the estimate settled, take fewer iterations).

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use impact_catching::pipeline::{
    ControlSettings, DualArmController, Perception, PerceptionSettings, RobotLayout,
};
use impact_catching::plan::{ArmStart, PlanningInput};
use impact_catching::planner::{Planner, PlannerConfig, PlannerVariant};
use impact_catching::scenario::Scenario;
use impact_catching::world::{PadCommand, World, WorldConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Inputs of one scenario: the stored-guess input (nominal throw, noise-free), the
/// first plan and the first re-plan.
struct Inputs {
    stored: PlanningInput,
    first: PlanningInput,
    replan: PlanningInput,
}

fn inputs(scenario: Scenario) -> Option<Inputs> {
    let setup = scenario.nominal();
    let mut world = World::new(WorldConfig::default(), setup.init.clone()).ok()?;
    for (k, pad) in setup.init.pads.iter().enumerate() {
        world
            .set_command(k, PadCommand::hold(pad.position, 2000.0))
            .ok()?;
    }
    let mut layout = RobotLayout::default();
    layout.pad_start = setup.init.pads.map(|p| p.position);
    let mut perception = Perception::new(
        &setup.init.body,
        &setup.init.environment,
        &layout,
        PerceptionSettings::default(),
    )
    .ok()?;
    let arms: Vec<ArmStart> = DualArmController::new(&layout, ControlSettings::default())
        .ok()?
        .arm_starts();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut i = 0;
    while !perception.is_ready() {
        world.advance_to(i as f64 * 0.004).ok()?;
        perception.observe(&world.observe(&mut rng)).ok()?;
        i += 1;
    }
    let first = perception.perceive(&arms).ok()?.input;
    world.advance_to(i as f64 * 0.004).ok()?;
    perception.observe(&world.observe(&mut rng)).ok()?;
    let replan = perception.perceive(&arms).ok()?.input;
    let t_ready = perception.settings().min_data_s;
    let state = perception
        .predict_state(0.0, &setup.init.object_state, t_ready)
        .ok()?;
    let stored = perception
        .perceive_state(t_ready, &state, &arms)
        .ok()?
        .input;
    Some(Inputs {
        stored,
        first,
        replan,
    })
}

fn config() -> PlannerConfig {
    let mut config = PlannerConfig::default();
    config.pad_radius = WorldConfig::default().pad_radius_m;
    config
}

/// Times `measured` after `prepare` on a fresh planner, `iters` times.
fn timed(
    iters: u64,
    prepare: impl Fn(&mut Planner),
    measured: impl Fn(&mut Planner) -> Option<usize>,
) -> Duration {
    let mut total = Duration::ZERO;
    let Ok(mut planner) = Planner::new(config(), PlannerVariant::Aware) else {
        return total;
    };
    for _ in 0..iters {
        planner.reset();
        prepare(&mut planner);
        let start = Instant::now();
        std::hint::black_box(measured(&mut planner));
        total += start.elapsed();
    }
    total
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("planner");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    for scenario in Scenario::ALL {
        let Some(inputs) = inputs(scenario) else {
            eprintln!("planner bench: no inputs for {scenario}");
            continue;
        };
        let plan = |p: &mut Planner, input: &PlanningInput| {
            p.plan(input).ok().map(|plan| plan.stats.iterations)
        };
        group.bench_function(format!("{scenario}_cold"), |b| {
            b.iter_custom(|iters| timed(iters, |_| {}, |p| plan(p, &inputs.first)));
        });
        group.bench_function(format!("{scenario}_stored_guess"), |b| {
            b.iter_custom(|iters| {
                timed(
                    iters,
                    |p| {
                        let _ = p.prime(&inputs.stored);
                    },
                    |p| plan(p, &inputs.first),
                )
            });
        });
        group.bench_function(format!("{scenario}_replan_4ms"), |b| {
            b.iter_custom(|iters| {
                timed(
                    iters,
                    |p| {
                        let _ = p.prime(&inputs.stored);
                        let _ = p.plan(&inputs.first);
                    },
                    |p| plan(p, &inputs.replan),
                )
            });
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
