//! Transcribed problems solved by the interior-point method: the reference
//! IVPs against RK4, a minimum-time problem with a known optimum, the 1-D
//! impact-aware catch and warm starts.

use hybrid_to::model::{Bounds, ExprGraph, Scalar};
use hybrid_to::solvers::ipm::{IpmSettings, IpmSolver};
use hybrid_to::transcription::{
    Collocation, Dims, InitialGuess, Mode, Phase, Schedule, TranscriptionBuilder, Transition,
};
use hybrid_to::Nlp;

mod common;
use common::catch1d::{self, Catch1dParams, Planner};
use common::ivp;

fn solver() -> IpmSolver {
    let mut s = IpmSettings::default();
    s.tol = 1e-8;
    IpmSolver::new(s).expect("valid settings")
}

#[test]
fn swing_ivp_matches_the_pendulum_to_a_millimetre() {
    let graph = ExprGraph::new();
    let s0 = ivp::swing_state(20.0);
    let mut problem = ivp::swing_ivp(&graph, &s0);
    let sol = solver().solve(&mut problem);
    assert!(sol.status.is_solved(), "{:?}", sol.status);
    let traj = problem.trajectory_from(&sol).unwrap();
    let t = ivp::tether();
    let g = 9.81 / t.length;
    let sub = 100;
    let reference = ivp::rk4(
        [20f64.to_radians(), 0.0],
        ivp::DT / sub as f64,
        ivp::N * sub,
        sub,
        |y| [y[1], -g * y[0].sin()],
    );
    let mut worst: f64 = 0.0;
    for (x, th) in traj.phases[0].states.iter().zip(&reference) {
        let p = [
            t.anchor[0],
            t.anchor[1] + t.length * th[0].sin(),
            t.anchor[2] - t.length * th[0].cos(),
        ];
        let e = ((x[0] - p[0]).powi(2) + (x[1] - p[1]).powi(2) + (x[2] - p[2]).powi(2)).sqrt();
        worst = worst.max(e);
        // The tether constraint holds at every knot.
        assert!(t.length_residual(x).abs() < 1e-6);
    }
    assert!(worst < 1e-3, "max position error {worst} m");
}

#[test]
fn free_flight_ivp_matches_rk4() {
    let graph = ExprGraph::new();
    let s0 = ivp::free_flight_state();
    let mut problem = ivp::free_flight_ivp(&graph, &s0);
    let sol = solver().solve(&mut problem);
    assert!(sol.status.is_solved(), "{:?}", sol.status);
    let traj = problem.trajectory_from(&sol).unwrap();
    let body = common::reference_box();
    let sub = 100;
    let reference = ivp::rk4(s0, ivp::DT / sub as f64, ivp::N * sub, sub, |y| {
        let mut d = [0.0; 12];
        body.rhs(y, [0.0; 3], [0.0; 3], &mut d);
        d
    });
    let (mut pos, mut ang): (f64, f64) = (0.0, 0.0);
    for (x, r) in traj.phases[0].states.iter().zip(&reference) {
        for i in 0..3 {
            pos = pos.max((x[i] - r[i]).abs());
            ang = ang.max((x[3 + i] - r[3 + i]).abs());
        }
    }
    // Trapezoidal is exact for constant acceleration; rotation is second order.
    assert!(pos < 1e-9, "position error {pos}");
    assert!(ang < 1e-3, "orientation error {ang}");
}

/// `ẍ = u`, `|u| ≤ 1`: state `(x, v)`.
#[derive(Debug, Clone)]
struct DoubleIntegrator;

impl Mode for DoubleIntegrator {
    fn name(&self) -> String {
        "double-integrator".to_owned()
    }
    fn dynamics<S: Scalar>(&self, x: &[S], _a: &[S], u: &[S], xdot: &mut [S]) {
        xdot[0] = x[1];
        xdot[1] = u[0];
    }
}

#[test]
fn minimum_time_double_integrator_is_bang_bang_in_two_seconds() {
    // From rest at 0 to rest at 1 with |u| ≤ 1: T* = 2, u = +1 then −1.
    for scheme in [Collocation::Trapezoidal, Collocation::HermiteSimpson] {
        let graph = ExprGraph::new();
        let dims = Dims {
            nx: 2,
            nu: 1,
            na: 0,
        };
        let phase =
            |k| Phase::new(DoubleIntegrator, k, 0.01, 0.5).with_input_bounds(vec![-1.0], vec![1.0]);
        // A jump with no free component duplicates the switching knot (the
        // state stays continuous) so that each phase has its own input there:
        // the bang-bang switch is then represented exactly.
        let schedule = Schedule {
            dims,
            phases: vec![phase(10), phase(10)],
            transitions: vec![Transition::Jump { free: vec![] }],
        };
        let mut tb = TranscriptionBuilder::new(&graph, schedule, scheme).unwrap();
        for p in 0..2 {
            let dt = tb.dt_var(p).unwrap();
            tb.model()
                .add_cost_fn("duration", &[dt], 1, |v, out| out[0] = v[0] * 10.0)
                .unwrap();
        }
        let last = tb.layout().last();
        tb.knot_constraint(last, "arrive", &Bounds::equal(vec![1.0, 0.0]), |k, out| {
            out[0] = k.x[0];
            out[1] = k.x[1];
        })
        .unwrap();
        let mut problem = tb.build().unwrap();
        problem
            .set_initial_guess(&InitialGuess::Interpolate {
                start: vec![0.0, 0.0],
                end: vec![1.0, 0.0],
                input: vec![0.0],
            })
            .unwrap();
        problem
            .fix_state(problem.layout().first(), &[0.0, 0.0])
            .unwrap();
        let sol = solver().solve(&mut problem);
        assert!(sol.status.is_solved(), "{scheme:?}: {:?}", sol.status);
        let traj = problem.trajectory_from(&sol).unwrap();
        assert!(
            (traj.duration() - 2.0).abs() < 1e-6,
            "{scheme:?}: T = {}",
            traj.duration()
        );
        // Bang-bang: full acceleration in the first phase, full braking in the second.
        for u in &traj.phases[0].inputs {
            assert!(u[0] > 0.99, "{scheme:?}: {u:?}");
        }
        for u in &traj.phases[1].inputs {
            assert!(u[0] < -0.99, "{scheme:?}: {u:?}");
        }
        // The interpolant passes through the knots.
        let mid = problem.state_at(&traj, traj.phases[0].end()).unwrap();
        approx::assert_abs_diff_eq!(mid[0], 0.5, epsilon = 1e-6);
    }
}

#[test]
fn impact_aware_catch_has_the_lower_peak_force() {
    let params = Catch1dParams::default();
    let mut peaks = Vec::new();
    for planner in [Planner::Aware, Planner::Agnostic] {
        let graph = ExprGraph::new();
        let mut problem =
            catch1d::build(&graph, &params, planner, 4, Collocation::Trapezoidal).unwrap();
        let sol = solver().solve(&mut problem);
        assert!(sol.status.is_success(), "{planner:?}: {:?}", sol.status);
        let traj = problem.trajectory_from(&sol).unwrap();
        let s = catch1d::summarise(&traj, &params, planner);
        assert!(s.final_velocity_m_s.abs() < 1e-6, "{planner:?}: {s:?}");
        peaks.push(s);
    }
    let (aware, agnostic) = (peaks[0], peaks[1]);
    assert!(
        aware.peak_force_n < agnostic.peak_force_n,
        "{aware:?} vs {agnostic:?}"
    );
    // The aware plan matches the object's velocity before contact.
    assert!(
        aware.contact_relative_velocity_m_s.abs() < agnostic.contact_relative_velocity_m_s.abs()
    );
}

#[test]
fn warm_start_from_a_shifted_plan_converges_faster() {
    let graph = ExprGraph::new();
    let s0 = ivp::swing_state(20.0);
    let mut problem = ivp::swing_ivp(&graph, &s0);
    let mut ipm = solver();
    let cold = ipm.solve(&mut problem);
    assert!(cold.status.is_solved());
    let traj = problem.trajectory_from(&cold).unwrap();
    // Re-plan from the state one knot later, starting from the shifted plan.
    let s1: [f64; 12] = traj.phases[0].states[1].clone().try_into().unwrap();
    let t1 = traj.phases[0].inputs[1][0];
    problem
        .set_initial_guess(&InitialGuess::Shifted {
            previous: &traj,
            shift: ivp::DT,
        })
        .unwrap();
    let first = problem.layout().first();
    problem.fix_state(first, &s1).unwrap();
    problem.bound_input(first, &[t1], &[t1]).unwrap();
    let mut start = hybrid_to::Iterate::default();
    problem.initial_point(&mut start);
    let warm = ipm.solve_from(&mut problem, &start);
    assert!(warm.status.is_solved(), "{:?}", warm.status);
    assert!(
        warm.iterations <= cold.iterations,
        "warm {} vs cold {}",
        warm.iterations,
        cold.iterations
    );
}
