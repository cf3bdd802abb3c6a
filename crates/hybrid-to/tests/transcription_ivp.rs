//! The reference prediction IVPs (mmto-reference README, section 2) built
//! with the transcription: sizes and check values at the cold guess.

use hybrid_to::model::ExprGraph;
use hybrid_to::transcription::rigid_body::FreeFlight;
use hybrid_to::transcription::{Collocation, Dims, Phase, Schedule, TranscriptionBuilder};
use hybrid_to::{EvalOutput, EvalRequest, Nlp, NlpBounds};

mod common;
use common::{ivp, max_violation, reference_box};

#[test]
fn free_flight_ivp_matches_reference_check_values() {
    let graph = ExprGraph::new();
    let mut problem = ivp::free_flight_ivp(&graph, &ivp::free_flight_state());
    assert_eq!(problem.m(), 720);
    let (f, viol) = max_violation(&mut problem);
    assert_eq!(f, 0.0);
    approx::assert_relative_eq!(viol, 0.2943, max_relative = 1e-9);
}

#[test]
fn swing_ivp_matches_reference_check_values() {
    let s0 = ivp::swing_state(20.0);
    approx::assert_relative_eq!(
        ivp::tether().consistent_tension(&s0),
        38.717215,
        max_relative = 1e-6
    );
    let graph = ExprGraph::new();
    let mut problem = ivp::swing_ivp(&graph, &s0);
    assert_eq!(problem.m(), 780);
    let (f, viol) = max_violation(&mut problem);
    assert_eq!(f, 0.0);
    approx::assert_relative_eq!(viol, 0.0945862, max_relative = 1e-6);
}

#[test]
fn bounds_of_fixed_knot_are_equal() {
    let graph = ExprGraph::new();
    let dims = Dims {
        nx: 12,
        nu: 0,
        na: 0,
    };
    let schedule = Schedule::continuous(
        dims,
        vec![Phase::fixed_dt(
            FreeFlight {
                body: reference_box(),
            },
            3,
            0.1,
        )],
    );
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
    assert!(out.constraints.iter().all(|g| g.is_finite()));
}
