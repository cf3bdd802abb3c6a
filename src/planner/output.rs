//! Turns a solution into a [`Plan`] (samples at the knots) and the
//! planner's own figures ([`PlanDetails`]).

use super::config::PlannerConfig;
use super::formulation::{norm2, Symbols};
use super::input::Prepared;
use super::kinematics::{euler_rotation, mat_mul, mat_vec};
use super::layout::Layout;
use super::PlannerVariant;
use crate::plan::{ArmPlan, ContactMode, ObjectSample, Plan, PlanSample, PlanStats};
use estimation::RigidBodyState;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Figures of a plan beyond [`Plan`], for diagnostics, tests and ablations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct PlanDetails {
    /// Planner variant that produced the plan.
    pub variant: PlannerVariant,
    /// Decision variables of the NLP (parameters excluded).
    pub variables: usize,
    /// Constraints of the NLP.
    pub constraints: usize,
    /// Per arm: planned normal approach speed of pad vs contact point at
    /// first contact (m/s; positive = approaching).
    pub contact_normal_speed: [f64; 2],
    /// Per arm: tangential relative speed at first contact (m/s).
    pub contact_tangential_speed: [f64; 2],
    /// Per arm: largest planned normal force (N).
    pub peak_normal_force: [f64; 2],
    /// Per arm: impact peak force implied by the normal approach speed on
    /// the configured pad (N), from the impact crate's mass-spring-damper.
    pub impact_peak_force: [f64; 2],
    /// Per arm: `[soft, stiff]` commanded stiffness (N/m).
    pub stiffness: [[f64; 2]; 2],
    /// Per arm: the largest friction-cone ratio `|f_t| / (μ F_N)` (≤ 1 when
    /// the cone holds).
    pub friction_ratio: [f64; 2],
    /// Per arm: the largest `|x − c_w| − R_w` over the knots (m; ≤ 0 inside).
    pub workspace_excess: [f64; 2],
    /// Duration of the contact phases (s).
    pub contact_duration: f64,
    /// Object speed and angular speed at the last knot (m/s, rad/s).
    pub final_speed: [f64; 2],
    /// The constraint (term name) with the largest bound violation at the
    /// returned point: what a failed solve could not meet.
    pub worst_constraint: String,
    /// Its violation (constraint units).
    pub worst_violation: f64,
}

/// How long after the last contact knot the plan's hold extends (s).
const HOLD_HORIZON_S: f64 = 2.0;

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn m3(a: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a[i][j])
}

/// Everything [`assemble`] needs besides the solution.
pub(crate) struct OutputContext<'a> {
    pub config: &'a PlannerConfig,
    pub layout: &'a Layout,
    pub prep: &'a Prepared,
    pub constraints: usize,
}

fn stiffness(ctx: &OutputContext<'_>, sym: &Symbols<'_, f64>, k: usize, mode: usize) -> f64 {
    match ctx.layout.alpha[k][mode] {
        Some(a) => ctx.config.desired_mass * sym.at(a).powi(2),
        None => ctx.config.agnostic_stiffness,
    }
}

/// The plan and details of solution `x`.
pub(crate) fn assemble(
    ctx: &OutputContext<'_>,
    x: &[f64],
    stats: PlanStats,
) -> (Plan, PlanDetails) {
    let l = ctx.layout;
    let prep = ctx.prep;
    let sym = Symbols {
        x: x.to_vec(),
        layout: l,
    };
    let aware = l.variant == PlannerVariant::Aware;
    let impact_peak_per_speed = ctx.config.impact_peak_per_speed().unwrap_or(0.0);
    // Contact knot times.
    let mut times = vec![prep.contact_time];
    for j in 0..l.nc {
        let last = times.last().copied().unwrap_or(prep.contact_time);
        times.push(last + sym.dt(j));
    }
    let mut arms = Vec::with_capacity(2);
    let mut details = PlanDetails {
        variant: l.variant,
        variables: l.decision_variables(),
        constraints: ctx.constraints,
        contact_normal_speed: [0.0; 2],
        contact_tangential_speed: [0.0; 2],
        peak_normal_force: [0.0; 2],
        impact_peak_force: [0.0; 2],
        stiffness: [[0.0; 2]; 2],
        friction_ratio: [0.0; 2],
        workspace_excess: [f64::NEG_INFINITY; 2],
        contact_duration: times.last().copied().unwrap_or(prep.contact_time) - prep.contact_time,
        final_speed: [0.0; 2],
        worst_constraint: String::new(),
        worst_violation: 0.0,
    };
    let centres = ctx.config.workspace_centres();
    for (k, centre) in centres.iter().enumerate() {
        let k_soft = stiffness(ctx, &sym, k, 0);
        let k_stiff = stiffness(ctx, &sym, k, 1);
        details.stiffness[k] = [k_soft, k_stiff];
        let (vn, vt) = sym.impact_velocity(k);
        details.contact_normal_speed[k] = vn;
        details.contact_tangential_speed[k] = norm2(&vt).sqrt();
        details.impact_peak_force[k] = vn.max(0.0) * impact_peak_per_speed;
        let mut samples = Vec::with_capacity(l.nf + l.nc + 2);
        let free_k = ctx.config.approach_stiffness;
        let mut note_workspace = |p: &Vector3<f64>| {
            let e = (p - centre).norm() - ctx.config.workspace_radius;
            details.workspace_excess[k] = details.workspace_excess[k].max(e);
        };
        for n in 0..=l.nf {
            let (xe, ve) = sym.pad_free(k, n);
            let acc = if n < l.nf {
                (v3(sym.pad_free(k, n + 1).1) - v3(ve)) / prep.approach_step(n)
            } else {
                Vector3::zeros()
            };
            if n > 0 && n < l.nf {
                note_workspace(&v3(xe));
            }
            samples.push(PlanSample {
                t: prep.approach_time(n),
                mode: ContactMode::Free,
                position: v3(xe),
                velocity: v3(ve),
                acceleration: acc,
                force: Vector3::zeros(),
                stiffness: Vector3::repeat(free_k),
            });
        }
        for j in 0..=l.nc {
            let (xe, ve) = sym.pad(k, j);
            let t = times.get(j).copied().unwrap_or(prep.contact_time);
            let mode_index = l.phase_of(j.min(l.nc.saturating_sub(1)));
            let mode = if !aware || mode_index == 1 {
                ContactMode::Stiff
            } else {
                ContactMode::Soft
            };
            let acc = if j < l.nc {
                (v3(sym.pad(k, j + 1).1) - v3(ve)) / sym.dt(j)
            } else {
                Vector3::zeros()
            };
            let s = sym.state(j);
            let r = sym.rotation(&s);
            let force = sym
                .body_force(k, j)
                .map_or(Vector3::zeros(), |(fb, fnorm)| {
                    details.peak_normal_force[k] = details.peak_normal_force[k].max(fnorm);
                    let tangential = (norm2(&fb) - fnorm * fnorm).max(0.0).sqrt();
                    if fnorm > 1e-6 {
                        let ratio = tangential / (ctx.config.friction * fnorm);
                        details.friction_ratio[k] = details.friction_ratio[k].max(ratio);
                    }
                    v3(mat_vec(&r, &fb))
                });
            if j > 0 {
                note_workspace(&v3(xe));
            }
            samples.push(PlanSample {
                t,
                mode,
                position: v3(xe),
                velocity: v3(ve),
                acceleration: acc,
                force,
                stiffness: Vector3::repeat(if mode == ContactMode::Soft {
                    k_soft
                } else {
                    k_stiff
                }),
            });
        }
        // Hold: once the object is at rest the stiffness ramps up to the hold
        // value, so that the pads keep it still (a stiffer grip adds no impact
        // once nothing moves).
        // On the conveyor the hold keeps moving with the belt, for
        // `HOLD_HORIZON_S` (after that the last sample is held).
        if let Some(last) = samples.last().copied() {
            // Stiffer only across the contact normal: along it the squeeze stays
            // soft, so that a centimetre of position error does not open the
            // contact (at 3000 N/m a 30 N squeeze is only 1 cm deep).
            let end = sym.state(l.nc);
            let normal =
                m3(&sym.rotation(&end)) * prep.contacts.get(k).map_or(Vector3::x(), |c| c.normal);
            let hold = Vector3::from_fn(|axis, _| {
                let across = 1.0 - normal[axis] * normal[axis];
                last.stiffness[axis].max(ctx.config.hold_stiffness * across)
            });
            let v = prep.final_velocity;
            for dt in [ctx.config.hold_ramp_time, HOLD_HORIZON_S] {
                samples.push(PlanSample {
                    t: last.t + dt,
                    position: last.position + v * dt,
                    velocity: v,
                    acceleration: Vector3::zeros(),
                    stiffness: hold,
                    ..last
                });
            }
        }
        let c = prep.contacts.get(k);
        arms.push(ArmPlan {
            contact_point_body: c.map_or(Vector3::zeros(), |c| c.point),
            contact_normal_body: c.map_or(Vector3::x(), |c| c.normal),
            samples,
        });
    }
    // Object: predicted approach, then the planned contact motion.
    let mut object: Vec<ObjectSample> = prep
        .approach
        .iter()
        .enumerate()
        .take(l.nf)
        .map(|(n, s)| ObjectSample {
            t: prep.approach_time(n),
            state: *s,
        })
        .collect();
    for j in 0..=l.nc {
        let s = sym.state(j);
        let r = m3(&mat_mul(&sym.rot_c(), &euler_rotation([s[3], s[4], s[5]])));
        let orientation =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        let omega_body = Vector3::new(s[9], s[10], s[11]);
        let state = RigidBodyState {
            position: Vector3::new(s[0], s[1], s[2]),
            orientation,
            linear_velocity: Vector3::new(s[6], s[7], s[8]),
            angular_velocity: r * omega_body,
        };
        if j == l.nc {
            details.final_speed = [state.linear_velocity.norm(), omega_body.norm()];
        }
        object.push(ObjectSample {
            t: times.get(j).copied().unwrap_or(prep.contact_time),
            state,
        });
    }
    // The object held through the stiffness ramp (see the arms' hold).
    if let Some(last) = object.last().copied() {
        for dt in [ctx.config.hold_ramp_time, HOLD_HORIZON_S] {
            let mut state = last.state;
            state.position += prep.final_velocity * dt;
            object.push(ObjectSample {
                t: last.t + dt,
                state,
            });
        }
    }
    let plan = Plan {
        contact_time: prep.contact_time,
        arms,
        object,
        stats,
    };
    (plan, details)
}
