//! The 1-D impact-aware catch (after Stouraitis et al., IROS 2020): a box
//! sliding at `v0` is caught by a compliant 1-D end-effector.
//!
//! State `x = (x_o, v_o, x_e, v_e, F, Ḟ)`: object and end-effector position
//! and velocity, contact force on the object (decelerating) and its rate.
//! Input `u = (a_e, F_in)`: end-effector acceleration and, for the
//! impact-agnostic plan only, a free contact force. Attributes
//! `a = (α, F̄)` per phase: the cd-DS rate and target force.
//!
//! - free: `ẋ_o = v_o, v̇_o = 0, ẋ_e = v_e, v̇_e = a_e`, no force;
//! - aware contact (soft, then stiff): the end-effector is coupled to the
//!   object (`x_e = x_o, v_e = v_o`), `v̇_o = −F/m_o`, and the force follows
//!   the critically damped cd-DS `F̈ = α² (F̄ − F) − 2α Ḟ` from `F = Ḟ = 0`;
//!   at the switch the relative velocity `Δv = v_o⁻ − v_e⁻` is an impact:
//!   a plastic momentum exchange with the end-effector's effective mass, whose
//!   impulse `m_red Δv` is penalised;
//! - agnostic contact (one phase): `v̇_o = −F_in/m_o` with `F_in ≥ 0` free,
//!   and the switch is not modelled (the object's velocity is continuous).
//!
//! Both plans are judged by the same physics: the planned force profile,
//! plus the impact peak of a stiff pad hit at the planned relative velocity,
//! `|Δv| √(k_pad m_red)` (undamped mass–spring contact, the paper's eq. 6).
#![allow(dead_code)]

use hybrid_to::model::{Bounds, ExprGraph, Scalar};
use hybrid_to::transcription::{
    Collocation, Dims, InitialGuess, KnotSelector, Mode, Phase, Schedule, TrajectoryProblem,
    TranscriptionBuilder, TranscriptionError, Transition,
};

/// Physical and planning parameters of the 1-D catch.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Catch1dParams {
    /// Object mass, kg.
    pub object_mass: f64,
    /// Initial object velocity, m/s (towards +x).
    pub v0: f64,
    /// Initial object position, m.
    pub x0_object: f64,
    /// Initial end-effector position, m.
    pub x0_effector: f64,
    /// End-effector effective (impedance) mass `M_d`, kg; `K = M_d α²`.
    pub effector_mass: f64,
    /// End-effector acceleration limit, m/s².
    pub max_acceleration: f64,
    /// Pad stiffness used to judge impacts, N/m.
    pub pad_stiffness: f64,
    /// Weight of `F²`, N⁻² s⁻¹.
    pub w_force: f64,
    /// Weight of `v_e²`.
    pub w_velocity: f64,
    /// Weight of `a_e²`.
    pub w_acceleration: f64,
    /// Weight of `K²`, (N/m)⁻² s⁻¹.
    pub w_stiffness: f64,
    /// Weight of the squared impact impulse, (N s)⁻².
    pub w_impulse: f64,
    /// cd-DS rate bounds `[α_min, α_max]`, 1/s.
    pub alpha_bounds: (f64, f64),
}

impl Default for Catch1dParams {
    fn default() -> Self {
        Self {
            object_mass: 4.2,
            v0: 2.0,
            x0_object: 0.0,
            x0_effector: 0.6,
            effector_mass: 2.0,
            max_acceleration: 40.0,
            pad_stiffness: 1e6,
            w_force: 1e-3,
            w_velocity: 1.0,
            w_acceleration: 1e-3,
            w_stiffness: 1e-7,
            w_impulse: 10.0,
            alpha_bounds: (1.0, 50.0),
        }
    }
}

impl Catch1dParams {
    /// Reduced mass of object and end-effector, kg.
    pub fn reduced_mass(&self) -> f64 {
        self.object_mass * self.effector_mass / (self.object_mass + self.effector_mass)
    }
}

/// The modes of the 1-D catch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Catch1dMode {
    /// Before contact.
    Free,
    /// In contact, force by the cd-DS (aware: soft or stiff).
    CdDs,
    /// In contact, force free (agnostic).
    FreeForce,
}

/// A mode with its object mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Catch1d {
    /// Which mode.
    pub mode: Catch1dMode,
    /// Object mass, kg.
    pub object_mass: f64,
    /// Name for the output.
    pub label: &'static str,
}

impl Mode for Catch1d {
    fn name(&self) -> String {
        self.label.to_owned()
    }

    fn dynamics<S: Scalar>(&self, x: &[S], a: &[S], u: &[S], xdot: &mut [S]) {
        let zero = S::from_f64(0.0);
        xdot[0] = x[1];
        xdot[2] = x[3];
        xdot[3] = u[0];
        match self.mode {
            Catch1dMode::Free => {
                xdot[1] = zero;
                xdot[4] = zero;
                xdot[5] = zero;
            }
            Catch1dMode::CdDs => {
                let (alpha, target) = (a[0], a[1]);
                xdot[1] = -(x[4] / self.object_mass);
                xdot[4] = x[5];
                xdot[5] = alpha * alpha * (target - x[4]) - alpha * x[5] * 2.0;
            }
            Catch1dMode::FreeForce => {
                xdot[1] = -(u[1] / self.object_mass);
                xdot[4] = zero;
                xdot[5] = zero;
            }
        }
    }
}

/// Which plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Planner {
    /// Free → soft → stiff with the cd-DS and the impact penalty.
    Aware,
    /// Free → one contact phase with a free force.
    Agnostic,
}

const INF: f64 = f64::INFINITY;

/// Transcribes the 1-D catch for `planner` with `knots` intervals per phase.
///
/// # Errors
/// What the transcription reports.
pub fn build(
    graph: &ExprGraph,
    params: &Catch1dParams,
    planner: Planner,
    knots: usize,
    scheme: Collocation,
) -> Result<TrajectoryProblem<Catch1d>, TranscriptionError> {
    let p = *params;
    let m = p.object_mass;
    let dims = Dims {
        nx: 6,
        nu: 2,
        na: 2,
    };
    let amax = p.max_acceleration;
    let no_force_state = (
        vec![-INF, -INF, -INF, -INF, 0.0, 0.0],
        vec![INF, INF, INF, INF, 0.0, 0.0],
    );
    let free = Phase::new(
        Catch1d {
            mode: Catch1dMode::Free,
            object_mass: m,
            label: "free",
        },
        knots,
        0.02,
        0.2,
    )
    .with_dt_initial(0.05)
    .with_state_bounds(no_force_state.0.clone(), no_force_state.1.clone())
    .with_input_bounds(vec![-amax, 0.0], vec![amax, 0.0])
    .with_attribute_bounds(vec![0.0, 0.0], vec![0.0, 0.0]);
    let (a_lo, a_hi) = p.alpha_bounds;
    let contact = |label, mode| {
        Phase::new(
            Catch1d {
                mode,
                object_mass: m,
                label,
            },
            knots,
            0.005,
            0.1,
        )
        .with_dt_initial(0.03)
        .with_input_bounds(
            vec![-amax, 0.0],
            vec![
                amax,
                if mode == Catch1dMode::FreeForce {
                    INF
                } else {
                    0.0
                },
            ],
        )
    };
    let (phases, transitions) = match planner {
        Planner::Aware => {
            let cd = |label| {
                contact(label, Catch1dMode::CdDs)
                    .with_attribute_bounds(vec![a_lo, 0.0], vec![a_hi, INF])
                    .with_attribute_initial(vec![10.0, 20.0])
            };
            (
                vec![free, cd("soft"), cd("stiff")],
                vec![
                    Transition::Jump { free: vec![1, 3] },
                    Transition::Continuous,
                ],
            )
        }
        Planner::Agnostic => (
            vec![
                free,
                contact("contact", Catch1dMode::FreeForce)
                    .with_state_bounds(no_force_state.0, no_force_state.1)
                    .with_attribute_bounds(vec![0.0, 0.0], vec![0.0, 0.0]),
            ],
            vec![Transition::Jump { free: vec![3] }],
        ),
    };
    let schedule = Schedule {
        dims,
        phases,
        transitions,
    };
    let n_phases = schedule.phases.len();
    let mut tb = TranscriptionBuilder::new(graph, schedule, scheme)?;

    // Free: the effector stays on its side of the object.
    tb.path_constraint(
        0,
        &KnotSelector::SkipFirst,
        "separation",
        &Bounds::new(vec![0.0], vec![INF]),
        |k, out| {
            out[0] = k.x[2] - k.x[0];
        },
    )?;
    // Contact: coupled.
    for ph in 1..n_phases {
        tb.path_constraint(
            ph,
            &KnotSelector::All,
            "coupling",
            &Bounds::zero(2),
            |k, out| {
                out[0] = k.x[2] - k.x[0];
                out[1] = k.x[3] - k.x[1];
            },
        )?;
    }
    // The switch.
    let mr = p.reduced_mass();
    let me = p.effector_mass;
    match planner {
        Planner::Aware => {
            // Plastic impact: momentum of object and effector is conserved.
            tb.transition_constraint(0, "impact", &Bounds::zero(1), |t, out| {
                let (b, a) = (t.before.x, t.after.x);
                out[0] = a[1] * (m + me) - (b[1] * m + b[3] * me);
            })?;
            tb.transition_cost(0, "impulse", 1, |t, out| {
                let dv = t.before.x[1] - t.before.x[3];
                out[0] = (dv * mr).square() * p.w_impulse;
            })?;
            // The cd-DS starts from rest at contact and settles within 5 % of
            // its target at the end of each mode.
            let first = tb.layout().knots_of(1)?[0];
            tb.bound_state(
                hybrid_to::transcription::KnotId(first),
                &[-INF, -INF, -INF, -INF, 0.0, 0.0],
                &[INF, INF, INF, INF, 0.0, 0.0],
            )?;
            for ph in 1..n_phases {
                tb.path_constraint(
                    ph,
                    &KnotSelector::Local(vec![knots]),
                    "settle",
                    &Bounds::new(vec![0.0, 0.0], vec![INF, INF]),
                    |k, out| {
                        out[0] = k.x[4] - k.a[1] * 0.95;
                        out[1] = k.a[1] * 1.05 - k.x[4];
                    },
                )?;
            }
            // Soft, then stiff: α_soft ≤ α_stiff.
            let (a1, a2) = (tb.attribute_vars(1)?[0], tb.attribute_vars(2)?[0]);
            tb.model().add_constraint_fn(
                "soft below stiff",
                &[a1, a2],
                Bounds::new(vec![0.0], vec![INF]),
                |v, out| {
                    out[0] = v[1] - v[0];
                },
            )?;
        }
        Planner::Agnostic => {
            tb.transition_constraint(0, "object continuity", &Bounds::zero(1), |t, out| {
                out[0] = t.after.x[1] - t.before.x[1];
            })?;
        }
    }
    // Costs.
    for ph in 0..n_phases {
        let md = p.effector_mass;
        tb.integral_cost(ph, "effort", 1, |k, out| {
            let force = match planner {
                Planner::Aware => k.x[4],
                Planner::Agnostic => k.u[1],
            };
            out[0] = force.square() * p.w_force
                + k.x[3].square() * p.w_velocity
                + k.u[0].square() * p.w_acceleration;
        })?;
        if planner == Planner::Aware && ph > 0 {
            tb.integral_cost(ph, "stiffness", 1, |k, out| {
                out[0] = (k.a[0].square() * md).square() * p.w_stiffness;
            })?;
        }
    }
    // The object is stopped at the end.
    let last = tb.layout().last();
    tb.knot_constraint(last, "stopped", &Bounds::zero(1), |k, out| out[0] = k.x[1])?;

    let mut problem = tb.build()?;
    let s0 = [p.x0_object, p.v0, p.x0_effector, 0.0, 0.0, 0.0];
    let stop = [p.x0_effector + 0.2, 0.0, p.x0_effector + 0.2, 0.0, 0.0, 0.0];
    problem.set_initial_guess(&InitialGuess::Interpolate {
        start: s0.to_vec(),
        end: stop.to_vec(),
        input: vec![0.0, 0.0],
    })?;
    problem.fix_state(problem.layout().first(), &s0)?;
    Ok(problem)
}

/// What a plan means physically.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PlanSummary {
    /// Peak of the planned contact force, N.
    pub planned_peak_force_n: f64,
    /// Relative velocity at contact (object minus effector), m/s.
    pub contact_relative_velocity_m_s: f64,
    /// Impact peak of the pad at that relative velocity, N.
    pub impact_peak_force_n: f64,
    /// Peak force the object feels: the larger of the two, N.
    pub peak_force_n: f64,
    /// Object velocity at the end, m/s.
    pub final_velocity_m_s: f64,
    /// Contact duration, s.
    pub contact_duration_s: f64,
}

/// Summarises a solved trajectory.
pub fn summarise(
    traj: &hybrid_to::transcription::Trajectory,
    params: &Catch1dParams,
    planner: Planner,
) -> PlanSummary {
    let free = &traj.phases[0];
    let before = free.states.last().cloned().unwrap_or_default();
    let dv = before[1] - before[3];
    let impact = dv.abs() * (params.pad_stiffness * params.reduced_mass()).sqrt();
    let mut peak: f64 = 0.0;
    for ph in &traj.phases[1..] {
        for (x, u) in ph.states.iter().zip(&ph.inputs) {
            let f = match planner {
                Planner::Aware => x[4],
                Planner::Agnostic => u[1],
            };
            peak = peak.max(f);
        }
    }
    let last = traj
        .phases
        .last()
        .and_then(|p| p.states.last())
        .cloned()
        .unwrap_or_default();
    PlanSummary {
        planned_peak_force_n: peak,
        contact_relative_velocity_m_s: dv,
        impact_peak_force_n: impact,
        peak_force_n: peak.max(impact),
        final_velocity_m_s: last[1],
        contact_duration_s: traj.duration() - free.end(),
    }
}
