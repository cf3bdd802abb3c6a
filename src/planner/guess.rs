//! Cold guess and the shifted warm start.

use super::config::PlannerConfig;
use super::input::Prepared;
use super::layout::Layout;
use super::PlannerVariant;
use crate::plan::PlanningInput;
use nalgebra::Vector3;

/// `α` of the cold guess (1/s).
const ALPHA_GUESS: f64 = 10.0;

fn put(x: &mut [f64], at: usize, values: &[f64]) {
    for (i, v) in values.iter().enumerate() {
        if let Some(slot) = x.get_mut(at + i) {
            *slot = *v;
        }
    }
}

/// Writes the parameter block into `x`.
pub(crate) fn set_parameters(x: &mut [f64], layout: &Layout, params: &[f64]) {
    put(x, layout.params, params);
    fit_landing_slacks(x, layout);
}

/// Sets each landing-cap slack to what the guess's closing speed needs, so that a warm
/// start from a plan made without the cap (a cold first plan) or with another face
/// prediction starts feasible in those rows instead of far outside them.
fn fit_landing_slacks(x: &mut [f64], layout: &Layout) {
    let v3 = |x: &[f64], at: usize| {
        x.get(at..at + 3)
            .map_or(Vector3::zeros(), Vector3::from_column_slice)
    };
    for (k, slacks) in layout.landing_slack.iter().enumerate() {
        for (i, &slack) in slacks.iter().enumerate() {
            let (Some(&xa), Some(&va)) = (layout.pad_x[k].get(i), layout.pad_v[k].get(i)) else {
                continue;
            };
            let plane = layout.plane(k, i + 1);
            let normal = v3(x, plane + 3);
            let closing = normal.dot(&(v3(x, va) - v3(x, plane + 6))).max(0.0);
            let gap = -normal.dot(&(v3(x, xa) - v3(x, plane)));
            let (slope, offset) = match x.get(plane + 9..plane + 11) {
                Some(&[a, b]) => (a, b),
                _ => continue,
            };
            let need = closing * closing - slope * gap - offset;
            if let Some(s) = x.get_mut(slack) {
                *s = need.max(0.0);
            }
        }
    }
}

/// A t-independent interpolation: pads straight to the contact point, the
/// object decelerating uniformly to rest, forces from the cd-DS step
/// response towards what stopping needs.
pub(crate) fn cold_guess(
    config: &PlannerConfig,
    layout: &Layout,
    prep: &Prepared,
    input: &PlanningInput,
    params: &[f64],
) -> Vec<f64> {
    let mut x = vec![0.0; layout.n];
    set_parameters(&mut x, layout, params);
    let [dl, du] = config.contact_dt_bounds;
    let dt = 0.05_f64.clamp(dl, du);
    for &d in &layout.dt {
        put(&mut x, d, &[dt]);
    }
    let total = dt * layout.nc as f64;
    let contact = prep.approach.last().copied().unwrap_or(input.object_state);
    let (p, v, w) = (contact.position, contact.linear_velocity, prep.omega_body);
    let approach_time = prep.dt_free * layout.nf as f64;
    for k in 0..2 {
        let c = prep.contacts.get(k).map_or(Vector3::zeros(), |c| c.pad);
        let target = p + prep.rotation * c;
        let point_velocity = v + prep.rotation * w.cross(&c);
        let start = input.arms.get(k).map_or(target, |a| a.position);
        let mean_velocity = (target - start) / approach_time;
        for n in 1..=layout.nf {
            let s = prep.approach_offset(n) / prep.approach_offset(layout.nf);
            if let Some(&at) = layout.pad_x[k].get(n - 1) {
                let xe = start + (target - start) * s;
                put(&mut x, at, xe.as_slice());
            }
            if let Some(&at) = layout.pad_v[k].get(n - 1) {
                let ve = if n == layout.nf {
                    point_velocity
                } else {
                    mean_velocity
                };
                let vmax = config.max_pad_speed;
                let ve = ve.map(|c| c.clamp(-vmax, vmax));
                put(&mut x, at, ve.as_slice());
            }
        }
    }
    // Uniform deceleration from the contact velocity to the final one.
    let vf = prep.final_velocity;
    for j in 1..=layout.nc {
        let tau = j as f64 * dt;
        let travelled = tau - tau * tau / (2.0 * total);
        let left = 1.0 - tau / total;
        let pos = p + vf * tau + (v - vf) * travelled;
        let euler = w * travelled;
        if j == layout.nc {
            put(&mut x, layout.final_pose, pos.as_slice());
            put(&mut x, layout.final_pose + 3, &[euler.z, euler.y, euler.x]);
            put(&mut x, layout.final_pose + 6, &[0.0; 3]);
        } else if let Some(&at) = layout.state.get(j - 1) {
            let vel = vf + (v - vf) * left;
            let om = w * left;
            let s = [
                pos.x, pos.y, pos.z, euler.z, euler.y, euler.x, vel.x, vel.y, vel.z, om.x, om.y,
                om.z,
            ];
            put(&mut x, at, &s);
        }
        if let Some(Some(at)) = layout.tension.get(j) {
            put(&mut x, *at, &[prep.tension]);
        }
    }
    // Normal force: stop in `total` plus, when nothing else carries it, the weight.
    let m = prep.structure.mass;
    let g = Vector3::from(prep.structure.gravity).norm();
    let unsupported = if prep.tension > 0.0 { 0.0 } else { m * g };
    let push = ((m * v.norm() / total).max(1.0) + unsupported) / (2.0 * config.friction);
    let aware = layout.variant == PlannerVariant::Aware;
    for k in 0..2 {
        for j in 0..=layout.nc {
            let tau = j as f64 * dt;
            let decay = (-ALPHA_GUESS * tau).exp();
            let (f, fd) = if aware {
                (
                    push * (1.0 - (1.0 + ALPHA_GUESS * tau) * decay),
                    push * ALPHA_GUESS * ALPHA_GUESS * tau * decay,
                )
            } else {
                (push, 0.0)
            };
            if let Some(Some(at)) = layout.force[k].get(j) {
                put(&mut x, *at, &[f, 0.0, 0.0]);
            }
            if let Some(Some(at)) = layout.rate[k].get(j) {
                put(&mut x, *at, &[fd / super::formulation::RATE_SCALE]);
            }
        }
        for mode in 0..2 {
            if let Some(at) = layout.alpha[k][mode] {
                put(
                    &mut x,
                    at,
                    &[ALPHA_GUESS.clamp(config.alpha_bounds[0], config.alpha_bounds[1])],
                );
            }
            if let Some(at) = layout.target[k][mode] {
                put(&mut x, at, &[push]);
            }
        }
    }
    fit_landing_slacks(&mut x, layout);
    x
}

/// The previous solution moved to a new `t0`: approach knots re-sampled
/// (linearly, in absolute time) from the previous approach, the contact part
/// kept (it is anchored at the contact time), parameters replaced.
pub(crate) fn shifted_guess(
    layout: &Layout,
    previous: &[f64],
    grid: &PreviousApproach<'_>,
    prep: &Prepared,
    params: &[f64],
) -> Vec<f64> {
    let mut x = previous.to_vec();
    x.resize(layout.n, 0.0);
    let sample = |group: &[usize], start: Vector3<f64>, last: Option<Vector3<f64>>, t: f64| {
        // Knot values of the previous approach (knot 0 = the old start).
        let mut knots = vec![start];
        for &at in group {
            let v = previous
                .get(at..at + 3)
                .map_or(start, Vector3::from_column_slice);
            knots.push(v);
        }
        if let Some(l) = last {
            knots.push(l);
        }
        let s = ((t - grid.t0) / grid.dt_free).max(0.0);
        let (i, w) = locate(grid.offsets, s, knots.len());
        let a = knots.get(i).copied().unwrap_or(start);
        let b = knots.get(i + 1).copied().unwrap_or(a);
        a + (b - a) * w
    };
    let old_param = |at: usize| {
        previous
            .get(layout.params + at..layout.params + at + 3)
            .map_or(Vector3::zeros(), Vector3::from_column_slice)
    };
    for k in 0..2 {
        let arm = layout.arm(k) - layout.params;
        let x0 = old_param(arm + super::layout::param::XE0);
        let v0 = old_param(arm + super::layout::param::VE0);
        let contact_point = {
            let c = prep.contacts.get(k).map_or(Vector3::zeros(), |c| c.pad);
            let s = prep.approach.last();
            s.map_or(Vector3::zeros(), |s| {
                s.position + s.orientation.to_rotation_matrix().into_inner() * c
            })
        };
        for n in 1..layout.nf {
            let t = prep.approach_time(n);
            if let Some(&at) = layout.pad_x[k].get(n - 1) {
                let v = sample(&layout.pad_x[k], x0, Some(contact_point), t);
                put(&mut x, at, v.as_slice());
            }
            if let Some(&at) = layout.pad_v[k].get(n - 1) {
                let v = sample(&layout.pad_v[k], v0, None, t);
                put(&mut x, at, v.as_slice());
            }
        }
    }
    move_contact_states(&mut x, layout, previous, params);
    set_parameters(&mut x, layout, params);
    x
}

/// The approach grid of the previous solve.
pub(crate) struct PreviousApproach<'a> {
    /// Its `t0` (s).
    pub t0: f64,
    /// Its mean approach step (s).
    pub dt_free: f64,
    /// Its knots in units of `dt_free` from `t0`.
    pub offsets: &'a [f64],
}

/// The interval `[offsets[i], offsets[i + 1]]` holding `s` among the first `len`
/// knots and the fraction `w ∈ [0, 1]` of the way through it (clamped at both ends).
/// For the equal grid `0, 1, …` this is `(⌊s⌋, s − ⌊s⌋)`.
fn locate(offsets: &[f64], s: f64, len: usize) -> (usize, f64) {
    let last = len.min(offsets.len()).saturating_sub(2);
    let i = offsets
        .iter()
        .take(last + 1)
        .rposition(|&o| o <= s)
        .unwrap_or(0);
    let (a, b) = (
        offsets.get(i).copied().unwrap_or(s),
        offsets.get(i + 1).copied().unwrap_or(s),
    );
    let w = if b > a { (s - a) / (b - a) } else { 0.0 };
    (i, w.clamp(0.0, 1.0))
}

/// Moves the previous contact-phase object states with the change of the predicted
/// state at contact (positions and velocities are world-frame, the angular velocity
/// body-frame; the attitude is relative to the contact rotation, so it stays): a
/// prediction that moved by `Δp`, `Δv` moves the knot at `τ` after contact by
/// `Δp + Δv τ`. Without this the new contact state and the old first knots disagree
/// by the whole change, which the dynamics rows divide by a ~10 ms step (a 1 cm
/// change of prediction is a 0.8 violation, and a warm start that has to undo it).
fn move_contact_states(x: &mut [f64], layout: &Layout, previous: &[f64], params: &[f64]) {
    let delta = |at: usize| -> Vector3<f64> {
        let old = previous
            .get(layout.params + at..layout.params + at + 3)
            .map_or(Vector3::zeros(), Vector3::from_column_slice);
        let new = params
            .get(at..at + 3)
            .map_or(old, Vector3::from_column_slice);
        new - old
    };
    let (dp, dv, dw) = (
        delta(super::layout::param::POS),
        delta(super::layout::param::VEL),
        delta(super::layout::param::OMEGA),
    );
    let dt_of = |j: usize| {
        let phase = layout.phase_of(j);
        layout
            .dt
            .get(phase)
            .and_then(|&i| previous.get(i))
            .copied()
            .unwrap_or(0.0)
    };
    let mut tau = 0.0;
    for j in 1..=layout.nc {
        tau += dt_of(j - 1);
        let shift = dp + dv * tau;
        let (at, omega_at, velocity_at) = if j == layout.nc {
            (layout.final_pose, layout.final_pose + 6, None)
        } else {
            let Some(&at) = layout.state.get(j - 1) else {
                continue;
            };
            (at, at + 9, Some(at + 6))
        };
        add_to(x, at, &shift);
        if let Some(v) = velocity_at {
            add_to(x, v, &dv);
        }
        add_to(x, omega_at, &dw);
    }
}

fn add_to(x: &mut [f64], at: usize, v: &Vector3<f64>) {
    if let Some(slots) = x.get_mut(at..at + 3) {
        for (slot, d) in slots.iter_mut().zip(v.iter()) {
            *slot += d;
        }
    }
}
