//! Physics checks of the simulated world: energy, rope, pads, belt, contacts, judge, errors.

use estimation::{BodyModel, Conveyor, Environment, FreeFlight, RigidBodyState, Tether};
use impact_catching::scenario::{in_catch_zone, Scenario};
use impact_catching::world::{
    Failure, PadCommand, PadState, World, WorldConfig, WorldError, WorldInit,
};
use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Pads parked far from everything.
fn parked() -> [PadState; 2] {
    [
        PadState::at_rest(Vector3::new(5.0, 0.0, 0.5)),
        PadState::at_rest(Vector3::new(-5.0, 0.0, 0.5)),
    ]
}

fn weightless() -> BodyModel {
    let mut body = BodyModel::default();
    body.gravity = Vector3::zeros();
    body
}

fn free() -> Environment {
    Environment::FreeFlight(FreeFlight::default())
}

fn state(position: Vector3<f64>, velocity: Vector3<f64>) -> RigidBodyState {
    RigidBodyState {
        position,
        linear_velocity: velocity,
        ..RigidBodyState::default()
    }
}

fn world(init: WorldInit) -> World {
    World::new(WorldConfig::default(), init).unwrap_or_else(|e| panic!("{e}"))
}

fn mechanical_energy(w: &World, body: &BodyModel) -> f64 {
    let s = w.object_state();
    w.kinetic_energy() - body.mass * body.gravity.dot(&s.position)
}

/// Free flight with spin, no contact: total energy is conserved to 1e-7 relative over 1.5 s
/// (translation is exact under gravity; the midpoint rotation errs at second order).
#[test]
fn free_flight_conserves_energy() {
    let mut setup = Scenario::Flying.nominal();
    setup.init.pads = parked();
    let body = setup.init.body.clone();
    let mut w = world(setup.init);
    let e0 = mechanical_energy(&w, &body);
    let mut worst: f64 = 0.0;
    for _ in 0..150 {
        w.advance(0.01).unwrap();
        worst = worst.max((mechanical_energy(&w, &body) - e0).abs());
    }
    assert!(worst <= 1e-7 * e0, "energy drift {worst} J of {e0} J");
    assert_eq!(w.outcome().failure, Some(Failure::NoContact));
}

/// The nominal swing keeps the rope within 1 mm of its 3 m length (taut: stretch under
/// tension ~0.3 mm) and reaches the pendulum's bottom speed of 1.884 m/s within 1 %.
#[test]
fn tether_keeps_its_length_and_swings_like_a_pendulum() {
    let mut setup = Scenario::Swing.nominal();
    setup.init.pads = parked();
    let Environment::Tether(tether) = setup.init.environment else {
        panic!("swing is tethered");
    };
    let mut w = world(setup.init);
    let (mut worst, mut top_speed): (f64, f64) = (0.0, 0.0);
    for _ in 0..2000 {
        w.advance(1e-3).unwrap();
        let s = w.object_state();
        let rope = s.position + s.orientation * tether.attachment - tether.anchor;
        worst = worst.max((rope.norm() - tether.length).abs());
        top_speed = top_speed.max(s.linear_velocity.norm());
    }
    assert!(worst < 1e-3, "rope length error {worst} m");
    let expected = (2.0 * 9.81 * 3.0 * (1.0 - 20.0_f64.to_radians().cos())).sqrt();
    assert!(
        (top_speed - expected).abs() < 0.01 * expected,
        "{top_speed} vs {expected}"
    );
}

/// A rope goes slack: a box thrown up toward the anchor flies ballistically.
#[test]
fn slack_tether_does_not_push() {
    let anchor = Vector3::new(0.0, 0.0, 3.0);
    let tether = Tether::new(anchor, 2.0, Vector3::zeros());
    let start = Vector3::new(0.0, 0.0, 1.0);
    let v0 = Vector3::new(0.0, 0.3, 2.0);
    let mut w = world(WorldInit {
        object_state: state(start, v0),
        body: BodyModel::default(),
        environment: Environment::Tether(tether),
        pads: parked(),
    });
    w.advance(0.3).unwrap();
    let t: f64 = 0.3;
    let ballistic = start + v0 * t + Vector3::new(0.0, 0.0, -9.81) * (0.5 * t * t);
    assert!((w.object_state().position - ballistic).norm() < 1e-9);
}

/// A pad out of contact converges to its set point without overshoot (critical damping).
#[test]
fn pad_converges_to_its_setpoint() {
    let mut w = world(WorldInit {
        object_state: state(Vector3::new(0.0, 3.0, 0.5), Vector3::zeros()),
        body: weightless(),
        environment: free(),
        pads: [PadState::at_rest(Vector3::new(0.42, 0.6, 0.55)); 2],
    });
    let target = Vector3::new(0.3, 0.5, 0.7);
    w.set_command(0, PadCommand::hold(target, 2000.0)).unwrap();
    w.advance(0.5).unwrap();
    let pad = w.pad_state(0).unwrap();
    assert!((pad.position - target).norm() < 1e-5, "{}", pad.position);
    assert!(pad.velocity.norm() < 1e-3);
    // Arm 1 was never commanded: zero stiffness, it stays where it was.
    assert!((w.pad_state(1).unwrap().position - Vector3::new(0.42, 0.6, 0.55)).norm() < 1e-12);
}

/// A box dropped onto a moving belt lands, stops bouncing and is carried at belt speed.
#[test]
fn dropped_box_comes_to_belt_speed() {
    let belt = Conveyor::new(0.3, Vector3::new(0.0, -0.5, 0.0));
    let start = Vector3::new(0.0, 1.0, 0.3 + 0.21 + 0.05);
    let mut s = state(start, Vector3::new(0.1, 0.0, 0.0));
    s.orientation = UnitQuaternion::from_euler_angles(0.05, -0.03, 0.3);
    s.angular_velocity = Vector3::new(0.0, 0.0, 0.5);
    let mut w = world(WorldInit {
        object_state: s,
        body: BodyModel::default(),
        environment: Environment::Conveyor(belt),
        pads: parked(),
    });
    w.advance(1.5).unwrap();
    let s = w.object_state();
    let slip = s.linear_velocity - belt.belt_velocity;
    assert!(slip.norm() < 2e-3, "slip {slip}");
    assert!(
        s.angular_velocity.norm() < 1e-2,
        "spin {}",
        s.angular_velocity
    );
    assert!(
        (s.position.z - 0.51).abs() < 1e-3,
        "rests at {}",
        s.position.z
    );
    assert!(
        (w.outcome().final_speed_m_s) < 2e-3,
        "judged relative to the belt"
    );
}

/// Two pads squeezing a weightless box with the indirect-force-control set point
/// `x_d = x + F/K` settle at the commanded normal force, and it is caught.
#[test]
fn indirect_force_set_point_gives_the_commanded_force() {
    let config = WorldConfig::default();
    let surface = 0.275 + config.pad_radius_m;
    let mut w = world(WorldInit {
        object_state: state(Vector3::new(0.0, 0.5, 0.55), Vector3::zeros()),
        body: weightless(),
        environment: free(),
        pads: [
            PadState::at_rest(Vector3::new(surface, 0.5, 0.55)),
            PadState::at_rest(Vector3::new(-surface, 0.5, 0.55)),
        ],
    });
    let (k, force) = (2000.0, 60.0);
    w.set_command(
        0,
        PadCommand::hold(Vector3::new(surface - force / k, 0.5, 0.55), k),
    )
    .unwrap();
    w.set_command(
        1,
        PadCommand::hold(Vector3::new(-surface + force / k, 0.5, 0.55), k),
    )
    .unwrap();
    w.advance(1.0).unwrap();
    // The set point ignores the pad's own compression f/k_c, so the force settles at
    // F / (1 + K/k_c) = 59.88 N: within 0.2 % of the command.
    let expected = force / (1.0 + k / config.pad_contact_stiffness_n_m);
    for arm in 0..2 {
        let f = w.normal_force(arm).unwrap();
        assert!(
            (f - expected).abs() < 1e-3,
            "arm {arm}: {f} N vs {expected} N"
        );
    }
    assert!(w.object_state().position.x.abs() < 1e-6);
    assert!(w.outcome().caught, "{:?}", w.outcome());
}

/// Peak contact force of a box hitting an impedance-held pad at 2 m/s converges as the step
/// shrinks: 0.2 ms vs 0.1 ms vs 0.05 ms, monotonically and at first order (the difference
/// halves with the step; measured 2262, 2209, 2185 N, Richardson limit ~2161 N).
#[test]
fn contact_peak_force_converges_with_the_step() {
    let peak = |dt: f64| {
        let config = WorldConfig::with_dt(dt);
        let pad = Vector3::new(0.5, 0.0, 0.0);
        let mut w = World::new(
            config,
            WorldInit {
                object_state: state(Vector3::new(0.0, 0.0, 0.0), Vector3::new(2.0, 0.0, 0.0)),
                body: weightless(),
                environment: free(),
                pads: [
                    PadState::at_rest(pad),
                    PadState::at_rest(Vector3::new(-5.0, 0.0, 0.0)),
                ],
            },
        )
        .unwrap();
        w.set_command(0, PadCommand::hold(pad, 1000.0)).unwrap();
        w.advance(0.3).unwrap();
        w.outcome().peak_force_n[0]
    };
    let (coarse, mid, fine) = (peak(2e-4), peak(1e-4), peak(5e-5));
    let (d1, d2) = ((coarse - mid).abs(), (mid - fine).abs());
    println!("peak force at 0.2 / 0.1 / 0.05 ms: {coarse:.1} / {mid:.1} / {fine:.1} N");
    assert!(
        fine > 1000.0,
        "a 2 m/s impact on a stiff pad peaks above 1 kN: {fine}"
    );
    assert!(
        coarse > mid && mid > fine,
        "not monotone: {coarse} {mid} {fine}"
    );
    let ratio = d1 / d2;
    assert!(
        (1.5..3.0).contains(&ratio),
        "not first order: {coarse} {mid} {fine}"
    );
    // Richardson: the 0.1 ms peak is within 5 % of the dt -> 0 limit.
    let limit = 2.0 * fine - mid;
    assert!(
        (mid - limit).abs() < 0.05 * limit,
        "0.1 ms: {mid} N, limit {limit} N"
    );
}

/// A box bounces off a stiff pad: the judge says bounced off.
#[test]
fn judge_flags_a_bounce_off() {
    let pad = Vector3::new(0.5, 0.0, 0.0);
    let mut w = world(WorldInit {
        object_state: state(Vector3::zeros(), Vector3::new(2.0, 0.0, 0.0)),
        body: weightless(),
        environment: free(),
        pads: [
            PadState::at_rest(pad),
            PadState::at_rest(Vector3::new(-5.0, 0.0, 0.0)),
        ],
    });
    w.set_command(0, PadCommand::hold(pad, 5000.0)).unwrap();
    w.advance(1.5).unwrap();
    let o = w.outcome();
    assert!(w.object_state().linear_velocity.x < -0.1, "it came back");
    assert!(!o.caught && o.contact_lost);
    assert_eq!(o.failure, Some(Failure::BouncedOff));
    assert!(
        (o.contact_speed_m_s - 2.0).abs() < 0.01,
        "{}",
        o.contact_speed_m_s
    );
}

/// Pads that squeeze too weakly (friction < weight) let the box slide out: dropped.
#[test]
fn judge_flags_a_drop() {
    let config = WorldConfig::default();
    let surface = 0.275 + config.pad_radius_m;
    let mut w = world(WorldInit {
        object_state: state(Vector3::new(0.0, 0.5, 0.8), Vector3::zeros()),
        body: BodyModel::default(),
        environment: free(),
        pads: [
            PadState::at_rest(Vector3::new(surface, 0.5, 0.8)),
            PadState::at_rest(Vector3::new(-surface, 0.5, 0.8)),
        ],
    });
    // 10 N per side, mu = 0.5: 10 N of friction against 41 N of weight.
    let k = 1000.0;
    w.set_command(
        0,
        PadCommand::hold(Vector3::new(surface - 0.01, 0.5, 0.8), k),
    )
    .unwrap();
    w.set_command(
        1,
        PadCommand::hold(Vector3::new(-surface + 0.01, 0.5, 0.8), k),
    )
    .unwrap();
    w.advance(1.0).unwrap();
    let o = w.outcome();
    assert!(w.object_state().position.z < 0.5, "it fell");
    assert_eq!(o.failure, Some(Failure::Dropped), "{o:?}");
    assert!(o.first_contact_time.is_some_and(|t| t < 1e-3));
}

/// Bad input is a typed error, never a panic.
#[test]
fn bad_input_is_rejected() {
    let good = || WorldInit {
        object_state: state(Vector3::zeros(), Vector3::zeros()),
        body: BodyModel::default(),
        environment: free(),
        pads: parked(),
    };
    let mut nan = good();
    nan.object_state.position.x = f64::NAN;
    assert!(matches!(
        World::new(WorldConfig::default(), nan),
        Err(WorldError::NonFinite { .. })
    ));
    let mut massless = good();
    massless.body.mass = 0.0;
    assert!(matches!(
        World::new(WorldConfig::default(), massless),
        Err(WorldError::Model(_))
    ));
    let mut negative = good();
    negative.body.mass = -4.2;
    assert!(World::new(WorldConfig::default(), negative).is_err());
    let mut pad_nan = good();
    pad_nan.pads[1].velocity.y = f64::INFINITY;
    assert!(World::new(WorldConfig::default(), pad_nan).is_err());
    let mut rope = good();
    rope.environment = Environment::Tether(Tether::new(Vector3::zeros(), -1.0, Vector3::zeros()));
    assert!(World::new(WorldConfig::default(), rope).is_err());
    for dt in [0.0, -1e-4, f64::NAN] {
        assert!(matches!(
            World::new(WorldConfig::with_dt(dt), good()),
            Err(WorldError::InvalidParameter { .. })
        ));
    }
    let mut w = world(good());
    assert!(matches!(
        w.pad_state(2),
        Err(WorldError::InvalidArm { arm: 2 })
    ));
    assert!(w.contact_force(7).is_err());
    assert!(w
        .set_command(2, PadCommand::hold(Vector3::zeros(), 1.0))
        .is_err());
    let nan_cmd = PadCommand::hold(Vector3::new(f64::NAN, 0.0, 0.0), 1.0);
    assert!(matches!(
        w.set_command(0, nan_cmd),
        Err(WorldError::NonFinite { .. })
    ));
    assert!(w
        .set_command(0, PadCommand::hold(Vector3::zeros(), -1.0))
        .is_err());
    let mut damped = PadCommand::hold(Vector3::zeros(), 1.0);
    damped.damping = Some(Vector3::new(0.0, -1.0, 0.0));
    assert!(w.set_command(0, damped).is_err());
    assert!(w.advance(-1.0).is_err());
    assert!(w.advance(f64::NAN).is_err());
    assert!(w.advance_to(f64::INFINITY).is_err());
}

/// Motion-capture noise has the configured standard deviations (1 mm, 0.5 deg).
#[test]
fn observation_noise_matches_the_config() {
    let mut setup = Scenario::Swing.nominal();
    setup.init.pads = parked();
    let truth = setup.init.object_state;
    let w = world(setup.init);
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let n = 4000;
    let (mut sp, mut sr) = (0.0, 0.0);
    for _ in 0..n {
        let m = w.observe(&mut rng);
        sp += (m.position - truth.position).norm_squared();
        let q = UnitQuaternion::from_quaternion(m.orientation);
        sr += (q * truth.orientation.inverse())
            .scaled_axis()
            .norm_squared();
    }
    let sigma_p = (sp / (3.0 * n as f64)).sqrt();
    let sigma_r = (sr / (3.0 * n as f64)).sqrt();
    assert!((sigma_p - 1e-3).abs() < 0.05e-3, "{sigma_p}");
    assert!(
        (sigma_r - 0.5_f64.to_radians()).abs() < 0.05 * 0.5_f64.to_radians(),
        "{sigma_r}"
    );
}

/// Every scenario, nominal and randomised, brings the object through the zone between the
/// arms where a catch is possible.
#[test]
fn scenarios_pass_between_the_arms() {
    for scenario in Scenario::ALL {
        for seed in [None, Some(1), Some(2), Some(3), Some(4), Some(5)] {
            let mut setup = seed.map_or_else(|| scenario.nominal(), |s| scenario.randomised(s));
            setup.init.pads = parked();
            let mut config = WorldConfig::with_dt(2e-4);
            config.log_interval_s = 0.01;
            let mut w = World::new(config, setup.init).unwrap();
            let mut reached = false;
            while w.time() < setup.duration_s && !reached {
                w.advance(0.01).unwrap();
                reached = in_catch_zone(&w.object_state().position);
            }
            assert!(
                reached,
                "{scenario} seed {seed:?} never reaches the catch zone"
            );
        }
    }
}

/// The conveyor box rides the belt at belt speed until something stops it.
#[test]
fn conveyor_box_is_carried() {
    let mut setup = Scenario::Conveyor.nominal();
    setup.init.pads = parked();
    let Environment::Conveyor(belt) = setup.init.environment else {
        panic!("conveyor");
    };
    let mut w = world(setup.init);
    w.advance(1.0).unwrap();
    let s = w.object_state();
    assert!((s.linear_velocity - belt.belt_velocity).norm() < 1e-3);
    assert!(
        (s.position.y - (1.1 - 0.5)).abs() < 2e-3,
        "{}",
        s.position.y
    );
}

fn passive_collision(speed: f64, angle: f64, yaw: f64, offset: f64) -> (f64, f64) {
    let pad = Vector3::new(0.45, offset, 0.0);
    let velocity = Vector3::new(angle.cos(), angle.sin(), 0.0) * speed;
    let mut s = state(Vector3::zeros(), velocity);
    s.orientation = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
    let mut w = world(WorldInit {
        object_state: s,
        body: weightless(),
        environment: free(),
        pads: [
            PadState::at_rest(pad),
            PadState::at_rest(Vector3::new(-5.0, 0.0, 0.0)),
        ],
    });
    let before = w.kinetic_energy();
    w.advance(0.4).unwrap();
    (before, w.kinetic_energy())
}

proptest! {
    /// A free pad (zero stiffness, at rest) hit by the box never creates kinetic energy.
    #[test]
    fn passive_collision_never_creates_energy(
        speed in 0.2..4.0_f64,
        angle in -0.5..0.5_f64,
        yaw in -0.4..0.4_f64,
        offset in -0.15..0.15_f64,
    ) {
        let (before, after) = passive_collision(speed, angle, yaw, offset);
        prop_assert!(after <= before * (1.0 + 1e-9), "{before} J -> {after} J");
    }
}

/// A scripted grasp on the conveyor: when the box reaches the pads they squeeze it with
/// 80 N each and hold their y position. The box stops in the world frame while the belt
/// slides under it (friction 2 x 40 N > 21 N of belt drag): caught when judged in the
/// world frame, not stopped under the belt-relative rule.
#[test]
fn conveyor_grasp_is_judged_in_the_configured_frame() {
    let run = |relative_to_belt: bool| {
        let setup = Scenario::Conveyor.nominal();
        let mut config = WorldConfig::default();
        config.judge_relative_to_belt = relative_to_belt;
        let surface = 0.275 + config.pad_radius_m;
        let mut w = World::new(config, setup.init).unwrap();
        while w.object_state().position.y > 0.62 {
            w.advance(1e-3).unwrap();
        }
        let z = w.object_state().position.z;
        for (arm, side) in [1.0, -1.0].into_iter().enumerate() {
            let setpoint = Vector3::new(side * (surface - 0.04), 0.6, z);
            w.set_command(arm, PadCommand::hold(setpoint, 2000.0))
                .unwrap();
        }
        w.advance(2.0).unwrap();
        (w.outcome(), w.object_state().linear_velocity.norm())
    };
    let (world_frame, speed) = run(false);
    assert!(speed < 0.01, "held still: {speed} m/s");
    assert!(world_frame.caught, "{world_frame:?}");
    let (belt_frame, _) = run(true);
    assert_eq!(belt_frame.failure, Some(Failure::NotStopped));
    assert!((belt_frame.final_speed_m_s - 0.5).abs() < 0.01);
}
