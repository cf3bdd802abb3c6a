//! Catching planner: cold plan and warm re-plan (t0 + 4 ms) on swing-like
//! and flying-like inputs (aware variant).

use criterion::{criterion_group, criterion_main, Criterion};
use estimation::{
    BodyModel, Environment, FreeFlight, Predictor, PredictorSettings, RigidBodyState, Tether,
};
use impact_catching::plan::{ArmStart, ContactChoice, PlanningInput};
use impact_catching::planner::{Planner, PlannerConfig, PlannerVariant};
use nalgebra::{UnitQuaternion, Vector3};
use std::time::{Duration, Instant};

fn contacts() -> Vec<ContactChoice> {
    [1.0, -1.0]
        .map(|s| ContactChoice {
            point_body: Vector3::new(0.275 * s, 0.0, 0.0),
            normal_body: Vector3::new(-s, 0.0, 0.0),
        })
        .to_vec()
}

fn arms(z: f64) -> Vec<ArmStart> {
    [0.5, -0.5]
        .map(|x| ArmStart {
            position: Vector3::new(x, 0.05, z),
            velocity: Vector3::zeros(),
        })
        .to_vec()
}

fn swing() -> Option<PlanningInput> {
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
    let predictor = Predictor::new(&body, &env, &PredictorSettings::default()).ok()?;
    let knots = predictor.predict_uniform(0.0, &release, 120, 0.01).ok()?;
    let bottom = knots
        .iter()
        .min_by(|a, b| a.state.position.z.total_cmp(&b.state.position.z))?
        .t;
    let start = predictor.predict(0.0, &release, &[bottom - 0.25]).ok()?;
    Some(PlanningInput {
        t0: bottom - 0.25,
        object_state: start.first()?.state,
        body,
        environment: env,
        contacts: contacts(),
        arms: arms(0.9),
        contact_time_guess: bottom,
    })
}

fn flying() -> PlanningInput {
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
        arms: arms(1.0),
        contact_time_guess: tau,
    }
}

/// The input 4 ms later, with the arms where the plan puts them.
fn shifted(input: &PlanningInput, planner: &mut Planner) -> Option<PlanningInput> {
    let plan = planner.plan(input).ok()?;
    let predictor = Predictor::new(
        &input.body,
        &input.environment,
        &PredictorSettings::default(),
    )
    .ok()?;
    let t1 = input.t0 + 0.004;
    let state = predictor
        .predict(input.t0, &input.object_state, &[t1])
        .ok()?;
    let arms = plan
        .arms
        .iter()
        .filter_map(|a| a.sample_at(t1))
        .map(|s| ArmStart {
            position: s.position,
            velocity: s.velocity,
        })
        .collect();
    Some(PlanningInput {
        t0: t1,
        object_state: state.first()?.state,
        arms,
        ..input.clone()
    })
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("planner");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    let cases: Vec<(&str, PlanningInput)> =
        [swing().map(|s| ("swing", s)), Some(("flying", flying()))]
            .into_iter()
            .flatten()
            .collect();
    for (name, input) in &cases {
        let Ok(mut planner) = Planner::new(PlannerConfig::default(), PlannerVariant::Aware) else {
            continue;
        };
        // First plan of a new planner: model compilation + cold solve.
        group.bench_function(format!("{name}_new_planner_first_plan"), |b| {
            b.iter(|| {
                Planner::new(PlannerConfig::default(), PlannerVariant::Aware)
                    .ok()
                    .and_then(|mut p| p.plan(input).ok())
                    .map(|p| p.stats.iterations)
            })
        });
        // Compile once; each measured plan is cold (reset) on the compiled model.
        let _ = planner.plan(input);
        group.bench_function(format!("{name}_cold"), |b| {
            b.iter(|| {
                planner.reset();
                planner.plan(input).map(|p| p.stats.iterations)
            })
        });
        let Some(next) = shifted(input, &mut planner) else {
            continue;
        };
        group.bench_function(format!("{name}_warm_4ms"), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    planner.reset();
                    let _ = planner.plan(input);
                    let start = Instant::now();
                    let _ = std::hint::black_box(planner.plan(&next));
                    total += start.elapsed();
                }
                total
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
