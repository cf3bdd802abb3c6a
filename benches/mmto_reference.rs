//! Reference MMTO, aware A: cold solve from the §3.6 guess, primal-dual
//! warm solve of the first perturbed state from the nominal solution, and
//! one SQP real-time iteration for that perturbed state from the nominal
//! solution (active-set QPs, and Clarabel QPs for comparison), and RTI
//! tracking: the state moves by 1/20 of that perturbation per call and each
//! call continues from the previous call's point.
//! Short runs: the machine is shared.

use criterion::{criterion_group, criterion_main, Criterion};
use hybrid_to::solvers::sqp::QpSolverKind;
use hybrid_to::{IpmSettings, IpmSolver, Solution, SqpRti, SqpSettings};
use impact_catching::mmto_reference::{warm_start_settings, ReferenceMmto, Scenario, Variant};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// The first perturbed state of aware A (reference-solution.json).
const PERTURBED: [f64; 12] = [
    0.001250954666,
    0.71363013801,
    0.614014856902,
    -0.1054958562,
    -0.003996674302,
    0.007471068908,
    -0.01746732634,
    -0.868002564549,
    -0.065964532735,
    -0.001282601886,
    -0.007878702927,
    0.491137024484,
];

fn bench(c: &mut Criterion) {
    let Ok(mut mmto) = ReferenceMmto::new(Variant::Aware, Scenario::A) else {
        return;
    };
    let (Ok(mut cold), Ok(mut warm)) = (
        IpmSolver::new(IpmSettings::default()),
        IpmSolver::new(warm_start_settings(1e-8)),
    ) else {
        return;
    };
    let mut group = c.benchmark_group("mmto_reference_aware_A");
    group
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20);
    group.bench_function("ipm_cold", |b| {
        b.iter(|| black_box(cold.solve(&mut mmto).objective))
    });
    let nominal = cold.solve(&mut mmto);
    if mmto.set_initial_state(PERTURBED).is_err() {
        return;
    }
    let start = mmto.warm_start(&nominal);
    group.bench_function("ipm_warm_primal_dual", |b| {
        b.iter(|| black_box(warm.solve_from(&mut mmto, &start).objective))
    });
    for (name, qp) in [
        ("sqp_rti_step", QpSolverKind::ActiveSet),
        ("sqp_rti_step_clarabel", QpSolverKind::Clarabel),
    ] {
        bench_rti(&mut group, name, qp, &nominal);
    }
    bench_rti_tracking(&mut group, &nominal);
    group.finish();
}

/// The state on the segment from the nominal state towards [`PERTURBED`]:
/// a triangle wave of period 40 calls, 1/20 of the segment per call.
fn tracked_state(call: u64) -> [f64; 12] {
    let nominal = Scenario::A.initial_state();
    let phase = call % 40;
    let t = if phase <= 20 { phase } else { 40 - phase } as f64 / 20.0;
    let mut s = nominal;
    for ((si, &n), &p) in s.iter_mut().zip(&nominal).zip(&PERTURBED) {
        *si = n + t * (p - n);
    }
    s
}

/// Real-time iterations in a loop: one call per new state, warm from the
/// previous call (no reset).
fn bench_rti_tracking(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    nominal: &Solution,
) {
    let Ok(mmto) = ReferenceMmto::new(Variant::Aware, Scenario::A) else {
        return;
    };
    let start = mmto.warm_start(nominal);
    let Ok(mut rti) = SqpRti::with_start(mmto, &start, SqpSettings::default()) else {
        eprintln!("RTI tracking: set-up failed");
        return;
    };
    let mut call = 0_u64;
    for _ in 0..40 {
        call += 1;
        if rti
            .problem_mut()
            .set_initial_state(tracked_state(call))
            .is_err()
        {
            return;
        }
        let r = rti.step();
        if call.is_multiple_of(10) {
            eprintln!(
                "RTI tracking call {call}: {:?} total, {:?} evaluation, {:?} QP, {} QP iterations, {:?}, KKT {:.2e}, step {:.2e}",
                r.elapsed, r.evaluation, r.qp_solve, r.qp_iterations, r.status, r.kkt.overall, r.step_norm
            );
        }
    }
    group.bench_function("sqp_rti_tracking_step", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                call += 1;
                if rti
                    .problem_mut()
                    .set_initial_state(tracked_state(call))
                    .is_err()
                {
                    break;
                }
                let t = Instant::now();
                black_box(rti.step());
                total += t.elapsed();
            }
            total
        })
    });
}

/// One real-time iteration for the perturbed state, each from the nominal
/// primal-dual solution (reset outside the timing).
fn bench_rti(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    qp: QpSolverKind,
    nominal: &Solution,
) {
    let Ok(mmto) = ReferenceMmto::new(Variant::Aware, Scenario::A) else {
        return;
    };
    let start = mmto.warm_start(nominal);
    let settings = SqpSettings::default().with_qp_solver(qp);
    let Ok(mut rti) = SqpRti::with_start(mmto, &start, settings) else {
        eprintln!("{name}: RTI set-up failed");
        return;
    };
    if rti.problem_mut().set_initial_state(PERTURBED).is_err() {
        return;
    }
    let from = rti.problem().warm_start(nominal);
    // Where a step's time goes (printed, not timed by criterion).
    for call in 0..3 {
        if rti.set_point(&from).is_err() {
            return;
        }
        let r = rti.step();
        eprintln!(
            "{name} {call}: {:?} total, {:?} evaluation, {:?} QP, {} QP iterations, {:?}, step {:.3e}, shift {:e}",
            r.elapsed, r.evaluation, r.qp_solve, r.qp_iterations, r.status, r.step_norm, r.regularization
        );
    }
    group.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                if rti.set_point(&from).is_err() {
                    break;
                }
                let t = Instant::now();
                black_box(rti.step());
                total += t.elapsed();
            }
            total
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
