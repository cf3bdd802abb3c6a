//! SQP benchmarks on the hanging chain (model-built, N = 100): cold and warm
//! solves, and one real-time iteration with the active-set QP solver and
//! with Clarabel (its solver reused or rebuilt per QP). The visible HS set
//! is in `ipm_hs`.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use hybrid_to::problems::hanging_chain;
use hybrid_to::solvers::sqp::QpSolverKind;
use hybrid_to::{Iterate, SqpRti, SqpSettings, SqpSolver};
use std::time::{Duration, Instant};

fn configure<'a>(
    c: &'a mut Criterion,
    name: &str,
) -> criterion::BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut group = c.benchmark_group(name);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    group.sample_size(20);
    group
}

/// The converged primal-dual point of the chain.
fn converged_chain(n: usize) -> Option<Iterate> {
    let mut chain = hanging_chain(n).ok()?;
    let s = SqpSolver::new(SqpSettings::default())
        .ok()?
        .solve(&mut chain);
    s.status.is_solved().then_some(Iterate {
        x: s.x,
        lambda: Some(s.lambda),
        z_lower: Some(s.z_lower),
        z_upper: Some(s.z_upper),
    })
}

fn bench_chain(c: &mut Criterion) {
    let n = 100;
    let fresh = || hanging_chain(n).expect("chain");
    let Some(optimum) = converged_chain(n) else {
        eprintln!("note: chain did not solve, skipping");
        return;
    };
    let mut group = configure(c, "sqp_chain100");
    let solver = SqpSolver::new(SqpSettings::default()).expect("settings");
    group.bench_function("solve_cold", |b| {
        b.iter_batched_ref(fresh, |nlp| solver.solve(nlp), BatchSize::SmallInput)
    });
    // Warm start from a perturbed optimum (the slopes moved by 1e-3).
    let mut perturbed = optimum.clone();
    for u in perturbed.x.iter_mut().take(n + 1) {
        *u += 1e-3;
    }
    group.bench_function("solve_warm", |b| {
        b.iter_batched_ref(
            fresh,
            |nlp| solver.solve_from(nlp, &perturbed),
            BatchSize::SmallInput,
        )
    });
    // One RTI step from the perturbed optimum (set_point outside the timing).
    let variants = [
        ("rti_step_active_set", QpSolverKind::ActiveSet, true),
        ("rti_step_clarabel", QpSolverKind::Clarabel, true),
        ("rti_step_clarabel_rebuilt", QpSolverKind::Clarabel, false),
    ];
    for (name, qp, reuse) in variants {
        let mut settings = SqpSettings::default().with_qp_solver(qp);
        settings.qp_reuse = reuse;
        let Ok(mut rti) = SqpRti::with_start(fresh(), &perturbed, settings) else {
            continue;
        };
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    if rti.set_point(&perturbed).is_err() {
                        break;
                    }
                    let t = Instant::now();
                    let report = rti.step();
                    total += t.elapsed();
                    std::hint::black_box(report);
                }
                total
            })
        });
    }
    group.finish();
    // Where an RTI step's time goes (printed, not timed by criterion).
    if let Ok(mut rti) = SqpRti::with_start(fresh(), &perturbed, SqpSettings::default()) {
        for call in 0..8 {
            if rti.set_point(&perturbed).is_err() {
                break;
            }
            let r = rti.step();
            eprintln!(
                "chain{n} RTI step {call}: {:?} total, {:?} evaluations, {:?} convexification + QP, \
                 {} QP iterations, status {:?}, delta {:e}, rho {:e}",
                r.elapsed,
                r.evaluation,
                r.qp_solve,
                r.qp_iterations,
                r.status,
                r.regularization,
                r.active_set_weight
            );
        }
    }
}

criterion_group!(benches, bench_chain);
criterion_main!(benches);
