//! The whole visible Hock-Schittkowski set: the time of one pass over all
//! problems (models compiled beforehand) with the interior-point solver and
//! with the SQP solver (active-set QPs, Clarabel QPs, damped BFGS).
//! Prints, before timing, how many problems each solver solved and its
//! iterations in total. `cargo bench -p hybrid-to --bench ipm_hs`

use criterion::{criterion_group, criterion_main, Criterion};
use hybrid_to::problems::hock_schittkowski::parse_document;
use hybrid_to::solvers::sqp::QpSolverKind;
use hybrid_to::{HessianMode, IpmSettings, IpmSolver, Nlp, Solution, SqpSettings, SqpSolver};
use std::path::PathBuf;
use std::time::Duration;

/// One pass over the set: (solved, iterations, summed solve time).
fn pass<N: Nlp>(
    nlps: &mut [N],
    mut solve: impl FnMut(&mut N) -> Solution,
) -> (usize, usize, Duration) {
    let (mut solved, mut iters, mut time) = (0, 0, Duration::ZERO);
    for nlp in nlps.iter_mut() {
        let s = solve(nlp);
        solved += usize::from(s.status.is_success());
        iters += s.iterations;
        time += s.timings.total;
    }
    (solved, iters, time)
}

fn bench(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference/hock-schittkowski.md");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("note: {} not found, skipping", path.display());
        return;
    };
    let Ok(problems) = parse_document(&text) else {
        eprintln!("note: the HS file did not parse, skipping");
        return;
    };
    let mut nlps: Vec<_> = problems.iter().filter_map(|p| p.nlp().ok()).collect();
    let mut group = c.benchmark_group("hs_set");
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    group.sample_size(10);

    let Ok(mut ipm) = IpmSolver::new(IpmSettings::default()) else {
        return;
    };
    let (solved, iters, time) = pass(&mut nlps, |nlp| ipm.solve(nlp));
    println!(
        "HS set, IPM: {} problems, {solved} solved, {iters} iterations, {time:?} summed",
        nlps.len()
    );
    group.bench_function("ipm", |b| {
        b.iter(|| {
            for nlp in nlps.iter_mut() {
                std::hint::black_box(ipm.solve(nlp));
            }
        })
    });

    let variants = [
        (
            "sqp_active_set",
            HessianMode::Exact,
            QpSolverKind::ActiveSet,
        ),
        ("sqp_clarabel", HessianMode::Exact, QpSolverKind::Clarabel),
        (
            "sqp_damped_bfgs",
            HessianMode::DampedBfgs,
            QpSolverKind::Clarabel,
        ),
    ];
    for (name, hessian, qp) in variants {
        let settings = SqpSettings::default()
            .with_hessian(hessian)
            .with_qp_solver(qp);
        let Ok(sqp) = SqpSolver::new(settings) else {
            continue;
        };
        let (solved, iters, time) = pass(&mut nlps, |nlp| sqp.solve(nlp));
        println!("HS set, {name}: {solved} solved, {iters} iterations, {time:?} summed");
        group.bench_function(name, |b| {
            b.iter(|| {
                for nlp in nlps.iter_mut() {
                    std::hint::black_box(sqp.solve(nlp));
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
