//! Real-time iterations: convergence over repeated calls, tracking of a
//! problem whose initial condition changes through the bounds.

mod sqp_support;

use approx::assert_relative_eq;
use hybrid_to::{Iterate, SolveStatus, SqpError, SqpRti, SqpSettings, SqpSolver};
use sqp_support::{DiskRosenbrock, HandChain};

/// Calls `step` until the stored point is optimal; returns the calls needed.
fn run_to_convergence<N: hybrid_to::Nlp>(rti: &mut SqpRti<N>, max_calls: usize) -> usize {
    for call in 1..=max_calls {
        let report = rti.step();
        assert!(
            matches!(
                report.status,
                SolveStatus::MaxIterations | SolveStatus::Solved
            ),
            "call {call}: {:?}",
            report.status
        );
        if report.status == SolveStatus::Solved {
            return call;
        }
    }
    panic!("RTI did not converge in {max_calls} calls");
}

#[test]
fn rti_converges_on_the_disk_rosenbrock() {
    let mut rti = SqpRti::new(DiskRosenbrock, SqpSettings::default()).expect("set-up");
    // Full steps from (−1.2, 1): no globalisation, so start closer.
    rti.set_point(&Iterate::primal(vec![0.7, 0.7]))
        .expect("point");
    let calls = run_to_convergence(&mut rti, 50);
    let s = rti.solution();
    assert_eq!(s.status, SolveStatus::Solved);
    assert_relative_eq!(s.objective, 0.045_674_808_719_160_5, max_relative = 1e-7);
    println!("disk Rosenbrock: RTI converged after {calls} calls");
}

#[test]
fn rti_tracks_a_moving_chain_end_from_a_converged_plan() {
    let settings = SqpSettings::default();
    let solver = SqpSolver::new(settings.clone()).expect("settings");
    let cold = solver.solve(&mut HandChain { nh: 40, b: 3.0 });
    assert_eq!(cold.status, SolveStatus::Solved);
    let start = Iterate {
        x: cold.x.clone(),
        lambda: Some(cold.lambda.clone()),
        z_lower: Some(cold.z_lower.clone()),
        z_upper: Some(cold.z_upper.clone()),
    };
    let mut rti =
        SqpRti::with_start(HandChain { nh: 40, b: 3.0 }, &start, settings).expect("set-up");
    // The stored point is already optimal for the unchanged problem.
    assert_eq!(rti.step().status, SolveStatus::Solved);

    // Move the right end: the new value enters through the bounds only.
    for (k, b) in [2.9, 2.8, 2.7].into_iter().enumerate() {
        rti.problem_mut().b = b;
        let first = rti.step();
        assert_eq!(first.status, SolveStatus::MaxIterations, "move {k}");
        assert_eq!(first.iterations, 1);
        // The full step satisfies the new (linear) boundary condition exactly.
        assert_relative_eq!(rti.x()[4 * 40 + 1], b, epsilon = 1e-9);
        let calls = run_to_convergence(&mut rti, 20);
        let moved = solver.solve(&mut HandChain { nh: 40, b });
        assert_relative_eq!(
            rti.solution().objective,
            moved.objective,
            max_relative = 1e-8
        );
        println!("chain end moved to {b}: RTI re-converged after {calls} more calls");
        assert!(calls <= 8, "{calls} calls to re-converge");
    }
}

#[test]
fn rti_runs_the_configured_number_of_iterations() {
    let mut settings = SqpSettings::default();
    settings.rti_iterations = 3;
    let mut rti = SqpRti::new(HandChain { nh: 10, b: 3.0 }, settings).expect("set-up");
    let report = rti.step();
    assert_eq!(report.iterations, 3);
    assert_eq!(rti.total_iterations(), 3);
    let mut lambda = vec![0.0; 30];
    let mut zl = vec![0.0; 44];
    let mut zu = vec![0.0; 44];
    rti.multipliers_into(&mut lambda, &mut zl, &mut zu)
        .expect("sizes");
    assert!(lambda.iter().any(|v| *v != 0.0));
    assert!(rti
        .multipliers_into(&mut lambda[..3], &mut zl, &mut zu)
        .is_err());
}

#[test]
fn rti_set_up_rejects_bad_settings() {
    let settings = SqpSettings::default().with_tol(-1.0);
    assert!(matches!(
        SqpRti::new(DiskRosenbrock, settings),
        Err(SqpError::InvalidSetting { name: "tol", .. })
    ));
}
