//! SQP benchmarks: the visible Hock-Schittkowski set, the hanging chain
//! (model-built, N = 100) cold and warm, and one real-time iteration on it
//! with Clarabel's solver reused or rebuilt per QP.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use hybrid_to::problems::hanging_chain;
use hybrid_to::problems::hock_schittkowski::parse_document;
use hybrid_to::{HessianMode, Iterate, SqpRti, SqpSettings, SqpSolver};
use std::path::PathBuf;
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

fn bench_hs(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference/hock-schittkowski.md");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("note: {} not found, skipping the HS bench", path.display());
        return;
    };
    let Ok(problems) = parse_document(&text) else {
        eprintln!("note: the HS file did not parse, skipping");
        return;
    };
    let mut nlps: Vec<_> = problems.iter().filter_map(|p| p.nlp().ok()).collect();
    let mut group = configure(c, "sqp_hs_set");
    for mode in [HessianMode::Exact, HessianMode::DampedBfgs] {
        let solver = SqpSolver::new(SqpSettings::default().with_hessian(mode)).expect("settings");
        // Where the time goes (one pass, printed).
        let (mut total, mut eval, mut qp) = (Duration::ZERO, Duration::ZERO, Duration::ZERO);
        for nlp in nlps.iter_mut() {
            let s = solver.solve(nlp);
            total += s.timings.total;
            eval += s.timings.evaluation;
            qp += s.timings.linear_solve;
        }
        eprintln!(
            "HS set {mode:?}: total {total:?}, evaluations {eval:?}, QP + factorisations {qp:?}"
        );
        group.bench_function(format!("{mode:?}"), |b| {
            b.iter(|| {
                nlps.iter_mut()
                    .map(|nlp| solver.solve(nlp).iterations)
                    .sum::<usize>()
            })
        });
    }
    group.finish();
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
    for reuse in [true, false] {
        let mut settings = SqpSettings::default();
        settings.qp_reuse = reuse;
        let Ok(mut rti) = SqpRti::with_start(fresh(), &perturbed, settings) else {
            continue;
        };
        let name = if reuse {
            "rti_step"
        } else {
            "rti_step_qp_rebuilt"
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

criterion_group!(benches, bench_hs, bench_chain);
criterion_main!(benches);
