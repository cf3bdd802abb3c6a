//! The reference prediction IVPs (mmto-reference README, section 2) built
//! with the transcription: sizes and check values at the cold guess.

use hybrid_to::model::ExprGraph;
use hybrid_to::transcription::rigid_body::{FreeFlight, RigidBodyParams, Tether};
use hybrid_to::transcription::{
    Collocation, Dims, InitialGuess, KnotSelector, Phase, Schedule, TranscriptionBuilder,
};
use hybrid_to::{EvalOutput, EvalRequest, Nlp, NlpBounds};

mod common;
use common::{max_violation, reference_box};

#[test]
fn free_flight_ivp_matches_reference_check_values() {
    let body = reference_box();
    let s0 = [0.0, 2.7, 1.0, 0.0, 0.0, 0.0, 0.0, -3.5, 2.5, 0.3, 0.2, 2.0];
    let graph = ExprGraph::new();
    let dims = Dims {
        nx: 12,
        nu: 0,
        na: 0,
    };
    let schedule = Schedule::continuous(dims, vec![Phase::fixed_dt(FreeFlight { body }, 60, 0.03)]);
    let tb = TranscriptionBuilder::new(&graph, schedule, Collocation::Trapezoidal).unwrap();
    let mut problem = tb.build().unwrap();
    problem
        .set_initial_guess(&InitialGuess::Interpolate {
            start: s0.to_vec(),
            end: s0.to_vec(),
            input: vec![],
        })
        .unwrap();
    problem.fix_state(problem.layout().first(), &s0).unwrap();
    assert_eq!(problem.m(), 720);
    let (f, viol) = max_violation(&mut problem);
    assert_eq!(f, 0.0);
    approx::assert_relative_eq!(viol, 0.2943, max_relative = 1e-9);
}

#[test]
fn swing_ivp_matches_reference_check_values() {
    let body = reference_box();
    let tether = Tether {
        body,
        anchor: [0.0, 0.45, 3.60],
        length: 3.0,
    };
    let a = 20f64.to_radians();
    let mut s0 = [0.0; 12];
    s0[1] = 0.45 + 3.0 * a.sin();
    s0[2] = 3.60 - 3.0 * a.cos();
    let t0 = tether.consistent_tension(&s0);
    approx::assert_relative_eq!(t0, 38.717215, max_relative = 1e-6);
    let graph = ExprGraph::new();
    let dims = Dims {
        nx: 12,
        nu: 1,
        na: 0,
    };
    let schedule = Schedule::continuous(dims, vec![Phase::fixed_dt(tether, 60, 0.03)]);
    let mut tb = TranscriptionBuilder::new(&graph, schedule, Collocation::Trapezoidal).unwrap();
    tb.path_constraint(
        0,
        &KnotSelector::SkipFirst,
        "tether",
        &hybrid_to::model::Bounds::zero(1),
        |k, out| {
            out[0] = tether.length_residual(k.x);
        },
    )
    .unwrap();
    let mut problem = tb.build().unwrap();
    problem
        .set_initial_guess(&InitialGuess::Interpolate {
            start: s0.to_vec(),
            end: s0.to_vec(),
            input: vec![t0],
        })
        .unwrap();
    let first = problem.layout().first();
    problem.fix_state(first, &s0).unwrap();
    problem.bound_input(first, &[t0], &[t0]).unwrap();
    assert_eq!(problem.m(), 780);
    let (f, viol) = max_violation(&mut problem);
    assert_eq!(f, 0.0);
    approx::assert_relative_eq!(viol, 0.0945862, max_relative = 1e-6);
}

#[test]
fn bounds_of_fixed_knot_are_equal() {
    let body = RigidBodyParams::uniform_box(4.2, [0.55, 0.40, 0.42]);
    let graph = ExprGraph::new();
    let dims = Dims {
        nx: 12,
        nu: 0,
        na: 0,
    };
    let schedule = Schedule::continuous(dims, vec![Phase::fixed_dt(FreeFlight { body }, 3, 0.1)]);
    let mut problem = TranscriptionBuilder::new(&graph, schedule, Collocation::HermiteSimpson)
        .unwrap()
        .build()
        .unwrap();
    let s0 = [1.0; 12];
    problem.fix_state(problem.layout().first(), &s0).unwrap();
    let mut b = NlpBounds::default();
    problem.bounds(&mut b);
    assert_eq!(&b.x_lower[..12], &s0);
    assert_eq!(&b.x_upper[..12], &s0);
    let mut out = EvalOutput::new(&problem.dims());
    let x = problem.start_point().x.clone();
    problem
        .eval(&x, &EvalRequest::first_order(), &mut out)
        .unwrap();
}
