//! Transcription benchmarks: the reference prediction IVPs (cold and warm),
//! the 1-D impact-aware catch, and a three-phase problem at growing N.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use hybrid_to::model::ExprGraph;
use hybrid_to::solvers::ipm::{IpmSettings, IpmSolver};
use hybrid_to::transcription::Collocation;
use hybrid_to::{Iterate, Nlp};
use std::time::Duration;

#[path = "../tests/common/mod.rs"]
mod common;
use common::catch1d::{self, Catch1dParams, Planner};
use common::ivp;

fn solver() -> IpmSolver {
    let mut s = IpmSettings::default();
    s.tol = 1e-8;
    IpmSolver::new(s).expect("valid settings")
}

fn ivp_benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("ivp");
    group
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20);

    let graph = ExprGraph::new();
    let s0 = ivp::swing_state(20.0);
    let mut swing = ivp::swing_ivp(&graph, &s0);
    let mut ipm = solver();
    let cold = ipm.solve(&mut swing);
    eprintln!(
        "swing IVP cold: {:?}, {} iterations",
        cold.status, cold.iterations
    );
    group.bench_function("swing_cold", |b| b.iter(|| ipm.solve(&mut swing)));
    // Warm: the nominal solution as primal-dual start for a perturbed release (20.5°).
    let s1 = ivp::swing_state(20.5);
    let mut swing_warm = ivp::swing_ivp(&graph, &s1);
    let start = Iterate {
        x: cold.x.clone(),
        lambda: Some(cold.lambda.clone()),
        z_lower: Some(cold.z_lower.clone()),
        z_upper: Some(cold.z_upper.clone()),
    };
    let warm = ipm.solve_from(&mut swing_warm, &start);
    eprintln!(
        "swing IVP warm: {:?}, {} iterations",
        warm.status, warm.iterations
    );
    group.bench_function("swing_warm", |b| {
        b.iter(|| ipm.solve_from(&mut swing_warm, &start))
    });

    let ff0 = ivp::free_flight_state();
    let mut free = ivp::free_flight_ivp(&graph, &ff0);
    let fcold = ipm.solve(&mut free);
    eprintln!(
        "free-flight IVP cold: {:?}, {} iterations",
        fcold.status, fcold.iterations
    );
    group.bench_function("free_flight_cold", |b| b.iter(|| ipm.solve(&mut free)));
    group.finish();
}

fn catch_benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("mmto_1d");
    group
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(10);
    let params = Catch1dParams::default();
    for planner in [Planner::Aware, Planner::Agnostic] {
        let graph = ExprGraph::new();
        let mut problem =
            catch1d::build(&graph, &params, planner, 4, Collocation::Trapezoidal).expect("builds");
        let mut ipm = solver();
        let s = ipm.solve(&mut problem);
        eprintln!(
            "mmto_1d {planner:?}: {:?}, {} iterations",
            s.status, s.iterations
        );
        group.bench_function(format!("{planner:?}").to_lowercase(), |b| {
            b.iter(|| ipm.solve(&mut problem))
        });
    }
    group.finish();

    // Scaling: the three-phase aware catch with N = 3K intervals.
    let mut group = c.benchmark_group("three_phase_scaling");
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(10);
    for n in [12usize, 24, 48, 96, 192, 384] {
        let graph = ExprGraph::new();
        let mut problem = catch1d::build(
            &graph,
            &params,
            Planner::Aware,
            n / 3,
            Collocation::Trapezoidal,
        )
        .expect("builds");
        let mut ipm = solver();
        let s = ipm.solve(&mut problem);
        eprintln!(
            "three-phase N = {n}: n = {}, {:?}, {} iterations",
            problem.dims().n,
            s.status,
            s.iterations
        );
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| ipm.solve(&mut problem))
        });
    }
    group.finish();
}

criterion_group!(benches, ivp_benches, catch_benches);
criterion_main!(benches);
