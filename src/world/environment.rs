//! What acts on the object besides gravity and the pads: air drag, a rope, a belt.
//!
//! * Free flight: quadratic drag `F = -K |v| v` at the CoM ([`estimation::FreeFlight`]).
//! * Tether: a massless rope from the world anchor to the body attachment point, modelled
//!   as a stiff, damped, unilateral spring along the rope: with stretch
//!   `e = |a - anchor| - L` and its rate `e'`, tension `T = max(0, k e + c e')` when
//!   `e > 0`, zero otherwise (the rope goes slack, it never pushes); `c = 2 zeta sqrt(k m)`.
//! * Conveyor: an unbounded horizontal plane at `belt_top_z` moving at `belt_velocity`.
//!   Each of the box's 8 corners below the plane gets a penalty force
//!   `max(0, k d + c d')` up (`c = 2 zeta sqrt(k m/4)`) and regularised Coulomb friction
//!   against its velocity relative to the belt.

use estimation::Environment;
use nalgebra::Vector3;

use super::config::WorldConfig;
use super::contact::{normal_force, Friction};
use super::error::WorldError;
use super::object::RigidBox;

/// A resolved environment with the world's contact parameters.
#[derive(Debug, Clone)]
pub(crate) enum EnvironmentModel {
    Free {
        drag: f64,
    },
    Tether {
        anchor: Vector3<f64>,
        length: f64,
        attachment: Vector3<f64>,
        stiffness: f64,
        damping: f64,
    },
    Belt {
        top_z: f64,
        velocity: Vector3<f64>,
        friction: f64,
        v_eps: f64,
        stiffness: f64,
        damping: f64,
    },
}

/// Force and torque about the CoM, world frame.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Wrench {
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
}

impl Wrench {
    /// Adds `force` applied at world offset `lever` from the CoM.
    pub fn add_at(&mut self, force: &Vector3<f64>, lever: &Vector3<f64>) {
        self.force += force;
        self.torque += lever.cross(force);
    }
}

/// Box corners as sign patterns.
const CORNERS: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [-1.0, 1.0, 1.0],
    [1.0, 1.0, 1.0],
];

/// A box corner below the belt surface.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BeltCorner {
    /// Offset from the CoM, world (m).
    pub lever: Vector3<f64>,
    /// Depth below the belt surface (m).
    pub depth: f64,
}

impl EnvironmentModel {
    /// Resolves `environment` for a body of `mass` with the world's parameters.
    pub fn new(
        environment: &Environment,
        mass: f64,
        config: &WorldConfig,
    ) -> Result<Self, WorldError> {
        environment.validate()?;
        match environment {
            Environment::FreeFlight(f) => Ok(Self::Free {
                drag: f.drag_coefficient,
            }),
            Environment::Tether(t) => Ok(Self::Tether {
                anchor: t.anchor,
                length: t.length,
                attachment: t.attachment,
                stiffness: config.tether_stiffness_n_m,
                damping: 2.0
                    * config.tether_damping_ratio
                    * (config.tether_stiffness_n_m * mass).sqrt(),
            }),
            Environment::Conveyor(c) => Ok(Self::Belt {
                top_z: c.belt_height,
                velocity: Vector3::new(c.belt_velocity.x, c.belt_velocity.y, 0.0),
                friction: c.friction_coefficient,
                v_eps: config.friction_regularisation_m_s,
                stiffness: config.belt_stiffness_n_m,
                damping: 2.0
                    * config.belt_damping_ratio
                    * (config.belt_stiffness_n_m * mass / 4.0).sqrt(),
            }),
            _ => Err(WorldError::UnsupportedEnvironment),
        }
    }

    /// The belt's velocity (zero for the other environments): the frame the judge
    /// measures the object's speed in.
    pub fn reference_velocity(&self) -> Vector3<f64> {
        match self {
            Self::Belt { velocity, .. } => *velocity,
            _ => Vector3::zeros(),
        }
    }

    /// Corners below the belt (none for the other environments), and how many.
    pub fn belt_corners(&self, body: &RigidBox) -> ([BeltCorner; 8], usize) {
        let mut out = [BeltCorner {
            lever: Vector3::zeros(),
            depth: 0.0,
        }; 8];
        let mut n = 0;
        if let Self::Belt { top_z, .. } = self {
            let rotation = body.orientation.to_rotation_matrix();
            let half = body.half_extents;
            for signs in CORNERS {
                let local = Vector3::new(signs[0] * half.x, signs[1] * half.y, signs[2] * half.z);
                let lever = rotation * local;
                let depth = top_z - (body.position.z + lever.z);
                if depth > 0.0 {
                    if let Some(slot) = out.get_mut(n) {
                        *slot = BeltCorner { lever, depth };
                        n += 1;
                    }
                }
            }
        }
        (out, n)
    }

    /// The environment's wrench on `body`. `corners` are the belt corners from
    /// [`Self::belt_corners`]; `share` is the number of frictional contacts on the body.
    pub fn wrench(&self, body: &RigidBox, corners: &[BeltCorner], share: usize, h: f64) -> Wrench {
        let mut w = Wrench::default();
        match self {
            Self::Free { drag } => {
                w.force = -body.velocity * (*drag * body.velocity.norm());
            }
            Self::Tether {
                anchor,
                length,
                attachment,
                stiffness,
                damping,
            } => {
                let lever = body.orientation * attachment;
                let rope = body.position + lever - anchor;
                let distance = rope.norm();
                let stretch = distance - length;
                if stretch > 0.0 && distance > 0.0 {
                    let direction = rope / distance;
                    let rate = direction.dot(&body.point_velocity(&lever));
                    let tension = normal_force(*stiffness, *damping, stretch, rate);
                    w.add_at(&(-direction * tension), &lever);
                }
            }
            Self::Belt {
                velocity,
                friction,
                v_eps,
                stiffness,
                damping,
                ..
            } => {
                let fr = Friction {
                    mu: *friction,
                    v_eps: *v_eps,
                    h,
                };
                let share = share.max(1) as f64;
                for corner in corners {
                    let point_velocity = body.point_velocity(&corner.lever);
                    let f_n = normal_force(*stiffness, *damping, corner.depth, -point_velocity.z);
                    let mut slip = point_velocity - velocity;
                    slip.z = 0.0;
                    let f_t = fr.force(&slip, f_n, |t| {
                        share * body.inverse_mass_along(&corner.lever, t)
                    });
                    w.add_at(&(Vector3::new(0.0, 0.0, f_n) + f_t), &corner.lever);
                }
            }
        }
        w
    }
}
