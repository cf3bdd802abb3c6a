//! Cost of one second of simulated time at the default 0.1 ms step (10 000 steps):
//! free flight, a tethered box held between both pads (two pad contacts and the rope),
//! and a box riding the conveyor (four belt corners). Short runs: the machine is shared.

use criterion::{criterion_group, criterion_main, Criterion};
use impact_catching::scenario::Scenario;
use impact_catching::world::{PadCommand, PadState, World, WorldConfig, WorldInit};
use nalgebra::Vector3;
use std::hint::black_box;
use std::time::Duration;

fn parked(mut init: WorldInit) -> WorldInit {
    init.pads = [
        PadState::at_rest(Vector3::new(5.0, 0.0, 0.5)),
        PadState::at_rest(Vector3::new(-5.0, 0.0, 0.5)),
    ];
    init
}

/// The swing's box hanging at the bottom, squeezed by both pads with 80 N.
fn held() -> Option<World> {
    let mut init = Scenario::Swing.nominal().init;
    let centre = Vector3::new(0.0, 0.45, 0.6);
    init.object_state.position = centre;
    init.object_state.orientation = nalgebra::UnitQuaternion::identity();
    init.object_state.angular_velocity = Vector3::zeros();
    let config = WorldConfig::default();
    let surface = 0.275 + config.pad_radius_m;
    init.pads =
        [1.0, -1.0].map(|s| PadState::at_rest(centre + Vector3::new(s * surface, 0.0, 0.0)));
    let mut world = World::new(config, init).ok()?;
    for (arm, s) in [1.0, -1.0].into_iter().enumerate() {
        let setpoint = centre + Vector3::new(s * (surface - 0.04), 0.0, 0.0);
        world
            .set_command(arm, PadCommand::hold(setpoint, 2000.0))
            .ok()?;
    }
    Some(world)
}

fn free_flight() -> Option<World> {
    World::new(
        WorldConfig::default(),
        parked(Scenario::Flying.nominal().init),
    )
    .ok()
}

fn conveyor() -> Option<World> {
    World::new(
        WorldConfig::default(),
        parked(Scenario::Conveyor.nominal().init),
    )
    .ok()
}

/// A world factory.
type Make = fn() -> Option<World>;

fn bench(c: &mut Criterion) {
    let cases: [(&str, Make); 3] = [
        ("free_flight", free_flight),
        ("tether_two_pads_holding", held),
        ("conveyor_riding", conveyor),
    ];
    let mut group = c.benchmark_group("world_1s_at_0.1ms");
    group
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(10);
    for (name, make) in cases {
        group.bench_function(name, |b| {
            b.iter(|| {
                let Some(mut world) = make() else {
                    return;
                };
                let ok = world.advance(1.0).is_ok();
                black_box((ok, world.object_state()));
            });
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
