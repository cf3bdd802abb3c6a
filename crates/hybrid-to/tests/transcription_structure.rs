//! Structure of transcribed problems: layout, exact derivatives, guesses.

use hybrid_to::derivative_check::{check_derivatives, DerivativeCheckSettings};
use hybrid_to::model::ExprGraph;
use hybrid_to::transcription::{Collocation, InitialGuess, Transition};
use hybrid_to::Nlp;

mod common;
use common::catch1d::{build, Catch1dParams, Planner};

#[test]
fn jump_transitions_duplicate_the_boundary_knot() {
    let graph = ExprGraph::new();
    let aware = build(
        &graph,
        &Catch1dParams::default(),
        Planner::Aware,
        4,
        Collocation::Trapezoidal,
    )
    .unwrap();
    // free (5 knots) + soft (5, own first knot after the jump) + stiff (4 more, shared knot)
    assert_eq!(aware.layout().n_knots, 14);
    assert_eq!(aware.layout().phase_knots[1][0], 5);
    assert_eq!(aware.layout().phase_knots[2][0], 9);
    assert!(matches!(
        aware.schedule().transitions[0],
        Transition::Jump { .. }
    ));
}

#[test]
fn derivatives_of_every_scheme_agree_with_finite_differences() {
    for scheme in [
        Collocation::ExplicitEuler,
        Collocation::Trapezoidal,
        Collocation::HermiteSimpson,
    ] {
        for planner in [Planner::Aware, Planner::Agnostic] {
            let graph = ExprGraph::new();
            let mut problem = build(&graph, &Catch1dParams::default(), planner, 3, scheme).unwrap();
            let mut x = problem.start_point().x.clone();
            // A generic point: perturb deterministically off the guess.
            for (i, v) in x.iter_mut().enumerate() {
                *v += 0.01 * ((i * 7919) % 13) as f64;
            }
            let m = problem.m();
            let mut settings = DerivativeCheckSettings::default();
            settings.lambda = Some((0..m).map(|i| 0.3 + (i % 5) as f64 * 0.1).collect());
            let report = check_derivatives(&mut problem, &x, &settings).unwrap();
            assert!(
                report.passed,
                "{scheme:?} {planner:?}: {:?}",
                report.worst.first()
            );
        }
    }
}

#[test]
fn shifted_guess_reproduces_a_trajectory_when_not_shifted() {
    let graph = ExprGraph::new();
    let mut problem = build(
        &graph,
        &Catch1dParams::default(),
        Planner::Aware,
        4,
        Collocation::Trapezoidal,
    )
    .unwrap();
    let x = problem.start_point().x.clone();
    let traj = problem.trajectory(&x).unwrap();
    problem
        .set_initial_guess(&InitialGuess::Shifted {
            previous: &traj,
            shift: 0.0,
        })
        .unwrap();
    let again = problem.trajectory(&problem.start_point().x).unwrap();
    for (a, b) in traj.phases.iter().zip(&again.phases) {
        for (xa, xb) in a.states.iter().zip(&b.states) {
            for (u, v) in xa.iter().zip(xb) {
                approx::assert_abs_diff_eq!(u, v, epsilon = 1e-12);
            }
        }
    }
    let json = serde_json::to_string(&again).unwrap();
    let back: hybrid_to::transcription::Trajectory = serde_json::from_str(&json).unwrap();
    assert_eq!(back.phases.len(), 3);
    let _ = problem.dims();
}

#[test]
fn bad_schedules_are_typed_errors() {
    use hybrid_to::transcription::rigid_body::FreeFlight;
    use hybrid_to::transcription::{
        Dims, Phase, Schedule, TranscriptionBuilder, TranscriptionError,
    };
    let body = common::reference_box();
    let graph = ExprGraph::new();
    let dims = Dims {
        nx: 12,
        nu: 0,
        na: 0,
    };
    let empty: Schedule<FreeFlight> = Schedule::continuous(dims, vec![]);
    assert!(matches!(
        TranscriptionBuilder::new(&graph, empty, Collocation::Trapezoidal),
        Err(TranscriptionError::NoPhase)
    ));
    let zero = Schedule::continuous(dims, vec![Phase::fixed_dt(FreeFlight { body }, 0, 0.1)]);
    assert!(matches!(
        TranscriptionBuilder::new(&graph, zero, Collocation::Trapezoidal),
        Err(TranscriptionError::EmptyPhase { phase: 0 })
    ));
    let neg = Schedule::continuous(dims, vec![Phase::new(FreeFlight { body }, 3, -0.1, 0.1)]);
    assert!(matches!(
        TranscriptionBuilder::new(&graph, neg, Collocation::Trapezoidal),
        Err(TranscriptionError::InvalidBounds { .. })
    ));
    let nan = Schedule::continuous(
        dims,
        vec![Phase::new(FreeFlight { body }, 3, f64::NAN, 0.1)],
    );
    assert!(matches!(
        TranscriptionBuilder::new(&graph, nan, Collocation::Trapezoidal),
        Err(TranscriptionError::NonFinite { .. })
    ));
    let ok = Schedule::continuous(dims, vec![Phase::fixed_dt(FreeFlight { body }, 3, 0.1)]);
    let mut p = TranscriptionBuilder::new(&graph, ok, Collocation::Trapezoidal)
        .unwrap()
        .build()
        .unwrap();
    assert!(p.fix_state(p.layout().first(), &[0.0; 3]).is_err());
    assert!(p
        .fix_state(hybrid_to::transcription::KnotId(99), &[0.0; 12])
        .is_err());
    assert!(p.fix_state(p.layout().first(), &[f64::NAN; 12]).is_err());
}
