//! The catching scenarios of the paper's Sec. VII: what the world starts from.
//!
//! Geometry (from the reference NLP, `mmto-reference/README.md` §3.2): robot bases at
//! `(±0.5, 0, 0)` facing +y, where the object comes from; joint-2 centres (workspace
//! centres) 0.36 m above the bases, workspace spheres of radius 0.8 m; pads start at rest at
//! `(±0.42, 0.60, 0.55)`, beside the path, just outside the box's ±x faces. Arm 0 is the
//! +x arm. The object is the paper's box: 4.2 kg, 0.55 x 0.40 x 0.42 m, uniform.
//!
//! | scenario | environment | nominal start (t = 0) | randomised ranges |
//! |---|---|---|---|
//! | `swing` (VII-B) | tether 3 m from (0, 0.45, 3.6) to the CoM | released from rest at 20° on the +y side, yaw −0.4 rad, body spin (0, 0, 0.5) rad/s (the reference scenario B swing); 1.88 m/s at the bottom (0, 0.45, 0.6) | release 20 ± 2° (1.70-2.07 m/s at the bottom), swing-plane azimuth ± 3°, yaw ± 0.1 rad, spin ± 0.1 rad/s per body axis |
//! | `tumble` (VII-D) | as swing | as swing, yaw −1.2 rad, body spin (0.4, 0.3, 2.0) rad/s (118 deg/s) | as swing, spin about body z uniform in [1.96, 2.4] rad/s (>= 112 deg/s), x/y spin ± 0.4 rad/s |
//! | `conveyor` (VII) | belt at z = 0.34 m (box CoM at the pads' 0.55 m), 0.5 m/s toward −y, μ = 0.5 | resting on its 0.55 x 0.40 face, carried at belt speed from (0, 1.1, 0.55) | belt speed 0.4-0.6 m/s, start y 1.0-1.2 m, x ± 0.02 m, yaw ± 5° |
//! | `flying` (VII-E) | free flight | thrown from (0, 2.7, 1.0) at (0, −3.5, 2.5) m/s, spin (0.3, 0.2, 2.0) rad/s (the reference IVP's nominal box); it crosses y = 0.45 at z = 0.58 moving at 3.5 m/s on y and 3.8 m/s on z | start ± (0.05, 0.1, 0.05) m, v_y −3.5 to −3.9 m/s, v_x ± 0.03 m/s, v_z aimed to cross y = 0.45 at z 0.50-0.65 m, spin ± 0.2 rad/s per axis |
//!
//! The paper gives no ranges; these are ours, chosen around its nominal figures so that a
//! catch stays geometrically possible ([`in_catch_zone`] is reached in every trial).

use std::fmt;
use std::str::FromStr;

use estimation::{BodyModel, Conveyor, Environment, FreeFlight, RigidBodyState, Tether};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::world::{PadState, WorldInit};

/// Robot base positions, world frame (m): arm 0, arm 1.
pub const ROBOT_BASES: [[f64; 3]; 2] = [[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]];
/// Joint-2 centres of the iiwa 14 (0.36 m above the bases): the workspace centres (m).
pub const WORKSPACE_CENTRES: [[f64; 3]; 2] = [[0.5, 0.0, 0.36], [-0.5, 0.0, 0.36]];
/// Radius of each arm's workspace sphere around its joint-2 centre (m).
pub const WORKSPACE_RADIUS_M: f64 = 0.8;
/// Pad start positions, at rest (m).
pub const PAD_START: [[f64; 3]; 2] = [[0.42, 0.60, 0.55], [-0.42, 0.60, 0.55]];

/// Tether anchor of the swinging scenarios (m).
const SWING_ANCHOR: [f64; 3] = [0.0, 0.45, 3.6];
/// Tether length (m).
const SWING_LENGTH_M: f64 = 3.0;
/// Belt top height (m).
const BELT_TOP_Z: f64 = 0.34;

/// Half-width of the catch zone in x (m): the CoM must pass between the arms this closely.
const CATCH_ZONE_HALF_WIDTH_M: f64 = 0.1;

/// Whether a CoM position is in the zone between the arms where a catch is geometrically
/// possible: `|x| <= 0.1 m`, `0 < y < 1 m`, `z > 0.2 m`, and within both workspace spheres.
#[must_use]
pub fn in_catch_zone(p: &Vector3<f64>) -> bool {
    let in_spheres = WORKSPACE_CENTRES
        .iter()
        .all(|c| (p - Vector3::from(*c)).norm() <= WORKSPACE_RADIUS_M);
    p.x.abs() <= CATCH_ZONE_HALF_WIDTH_M && p.y > 0.0 && p.y < 1.0 && p.z > 0.2 && in_spheres
}

/// An unknown scenario name.
#[derive(Debug, Error, PartialEq, Eq)]
#[error("unknown scenario `{0}` (expected conveyor, swing, tumble or flying)")]
pub struct ScenarioError(pub String);

/// The four object motions of the paper's experiments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scenario {
    /// Box carried on a conveyor belt toward the robots (Sec. VII).
    Conveyor,
    /// Box swinging on a 3 m tether, ~1.8 m/s at the bottom (Sec. VII-B).
    Swing,
    /// Tumbling swing, >= 112 deg/s (Sec. VII-D).
    Tumble,
    /// Thrown box in free flight, >= 3.5 m/s (Sec. VII-E).
    Flying,
}

impl Scenario {
    /// All scenarios.
    pub const ALL: [Scenario; 4] = [Self::Conveyor, Self::Swing, Self::Tumble, Self::Flying];

    /// The scenario's name as parsed and printed.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Conveyor => "conveyor",
            Self::Swing => "swing",
            Self::Tumble => "tumble",
            Self::Flying => "flying",
        }
    }

    /// The nominal set-up.
    #[must_use]
    pub fn nominal(self) -> ScenarioSetup {
        self.build(&Variation::default())
    }

    /// A randomised set-up, deterministic in `seed`, within the ranges of the module docs.
    #[must_use]
    pub fn randomised(self, seed: u64) -> ScenarioSetup {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        self.build(&Variation::draw(self, &mut rng))
    }

    fn build(self, v: &Variation) -> ScenarioSetup {
        let body = BodyModel::default();
        let (object_state, environment, duration_s) = match self {
            Self::Swing | Self::Tumble => {
                let spin = if self == Self::Swing {
                    Vector3::new(0.0, 0.0, 0.5)
                } else {
                    Vector3::new(0.4, 0.3, 2.0)
                } + v.spin;
                let yaw = if self == Self::Swing { -0.4 } else { -1.2 } + v.yaw;
                let (theta, az) = (
                    (20.0 + v.release_deg).to_radians(),
                    v.azimuth_deg.to_radians(),
                );
                let anchor = Vector3::from(SWING_ANCHOR);
                let offset = Vector3::new(
                    -az.sin() * theta.sin(),
                    az.cos() * theta.sin(),
                    -theta.cos(),
                );
                let orientation = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
                let state = RigidBodyState {
                    position: anchor + offset * SWING_LENGTH_M,
                    orientation,
                    linear_velocity: Vector3::zeros(),
                    angular_velocity: orientation * spin,
                };
                let tether = Tether::new(anchor, SWING_LENGTH_M, Vector3::zeros());
                (state, Environment::Tether(tether), 2.5)
            }
            Self::Conveyor => {
                let speed = 0.5 + v.belt_speed;
                let belt = Conveyor::new(BELT_TOP_Z, Vector3::new(0.0, -speed, 0.0));
                let config = crate::world::WorldConfig::default();
                let sink = body.mass * 9.81 / (4.0 * config.belt_stiffness_n_m);
                let state = RigidBodyState {
                    position: Vector3::new(v.offset.x, 1.1 + v.offset.y, BELT_TOP_Z + 0.21 - sink),
                    orientation: UnitQuaternion::from_euler_angles(0.0, 0.0, v.yaw),
                    linear_velocity: belt.belt_velocity,
                    angular_velocity: Vector3::zeros(),
                };
                (state, Environment::Conveyor(belt), 3.0)
            }
            Self::Flying => {
                let p0 = Vector3::new(0.0, 2.7, 1.0) + v.offset;
                let vy = -3.5 - v.throw_speed;
                let flight = (p0.y - 0.45) / -vy;
                let target_z = 0.579 + v.target_z;
                let vz = (target_z - p0.z + 0.5 * 9.81 * flight * flight) / flight;
                let state = RigidBodyState {
                    position: p0,
                    orientation: UnitQuaternion::identity(),
                    linear_velocity: Vector3::new(v.lateral_speed, vy, vz),
                    angular_velocity: Vector3::new(0.3, 0.2, 2.0) + v.spin,
                };
                (state, Environment::FreeFlight(FreeFlight::default()), 2.0)
            }
        };
        ScenarioSetup {
            scenario: self,
            init: WorldInit {
                object_state,
                body,
                environment,
                pads: PAD_START.map(|p| PadState::at_rest(Vector3::from(p))),
            },
            duration_s,
        }
    }
}

/// Offsets from the nominal set-up (all zero for the nominal one).
#[derive(Debug, Clone, Copy, Default)]
struct Variation {
    release_deg: f64,
    azimuth_deg: f64,
    yaw: f64,
    spin: Vector3<f64>,
    belt_speed: f64,
    offset: Vector3<f64>,
    throw_speed: f64,
    lateral_speed: f64,
    target_z: f64,
}

fn uniform<R: Rng>(rng: &mut R, half: f64) -> f64 {
    rng.random_range(-half..=half)
}

fn uniform3<R: Rng>(rng: &mut R, half: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        uniform(rng, half.x),
        uniform(rng, half.y),
        uniform(rng, half.z),
    )
}

impl Variation {
    fn draw<R: Rng>(scenario: Scenario, rng: &mut R) -> Self {
        let mut v = Self::default();
        match scenario {
            Scenario::Swing | Scenario::Tumble => {
                v.release_deg = uniform(rng, 2.0);
                v.azimuth_deg = uniform(rng, 3.0);
                v.yaw = uniform(rng, 0.1);
                v.spin = if scenario == Scenario::Swing {
                    uniform3(rng, Vector3::repeat(0.1))
                } else {
                    // Nominal (0.4, 0.3, 2.0): z in [1.96, 2.4], x, y within ± 0.4 of 0.
                    let xy = uniform3(rng, Vector3::new(0.4, 0.4, 0.0));
                    Vector3::new(xy.x - 0.4, xy.y - 0.3, rng.random_range(1.96..=2.4) - 2.0)
                };
            }
            Scenario::Conveyor => {
                v.belt_speed = uniform(rng, 0.1);
                v.offset = Vector3::new(uniform(rng, 0.02), uniform(rng, 0.1), 0.0);
                v.yaw = uniform(rng, 5.0_f64.to_radians());
            }
            Scenario::Flying => {
                v.offset = uniform3(rng, Vector3::new(0.05, 0.1, 0.05));
                v.throw_speed = rng.random_range(0.0..=0.4);
                v.lateral_speed = uniform(rng, 0.03);
                v.target_z = rng.random_range(-0.079..=0.071);
                v.spin = uniform3(rng, Vector3::repeat(0.2));
            }
        }
        v
    }
}

/// Everything a run of one scenario starts from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioSetup {
    /// Which scenario.
    pub scenario: Scenario,
    /// Object state, body, environment and pad start states at t = 0.
    pub init: WorldInit,
    /// Suggested run length (s): the object's passage through the workspace plus time to
    /// stop it and hold it for the judge.
    pub duration_s: f64,
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Scenario {
    type Err = ScenarioError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|sc| sc.name() == s)
            .ok_or_else(|| ScenarioError(s.to_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for s in Scenario::ALL {
            assert_eq!(s.to_string().parse::<Scenario>(), Ok(s));
        }
        assert!("juggling".parse::<Scenario>().is_err());
    }

    #[test]
    fn nominal_swing_is_the_reference_release() {
        let s = Scenario::Swing.nominal();
        let p = s.init.object_state.position;
        assert!(
            (p - Vector3::new(0.0, 1.476060, 0.780923)).norm() < 1e-6,
            "{p}"
        );
        let tumble = Scenario::Tumble.randomised(3);
        assert!(tumble.init.object_state.angular_velocity.norm() >= 112.0_f64.to_radians());
    }

    #[test]
    fn randomised_is_deterministic_and_varies() {
        let a = Scenario::Flying.randomised(7);
        assert_eq!(a, Scenario::Flying.randomised(7));
        assert_ne!(a, Scenario::Flying.randomised(8));
        assert!(a.init.object_state.linear_velocity.y <= -3.5);
    }
}
