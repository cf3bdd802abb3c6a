//! Evaluation speed of the model on the COPS hanging chain: one full
//! evaluation (f, ∇f, g, J, ∇²L), first order, values, and the build.
//! Before timing, each size is solved by a Newton iteration on its KKT
//! conditions (test support, not a crate solver) and its optimal energy is
//! printed, with the tape statistics.
use criterion::{criterion_group, criterion_main, Criterion};
use hybrid_to::problems::hanging_chain;
use hybrid_to::{EvalOutput, EvalRequest, HessianRequest, Iterate, Nlp};
use std::hint::black_box;
use std::time::Duration;

#[path = "../tests/model_support/mod.rs"]
mod model_support;

fn report_optima() {
    for n in [100usize, 200, 400, 800, 1600] {
        let Ok(mut chain) = hanging_chain(n) else {
            continue;
        };
        let stats = chain.stats();
        match model_support::kkt_newton(&mut chain, 300, 1e-9) {
            Ok(r) => println!(
                "hanging chain N = {n}: f* = {:.8} ({} Newton iterations, KKT residual {:.1e}); {stats:?}",
                r.objective, r.iterations, r.residual
            ),
            Err(e) => println!("hanging chain N = {n}: Newton failed: {e}"),
        }
    }
}

fn bench_chain(c: &mut Criterion) {
    report_optima();
    let mut group = c.benchmark_group("model_eval");
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    group.sample_size(30);
    for n in [100usize, 800, 1600] {
        let Ok(mut chain) = hanging_chain(n) else {
            continue;
        };
        let dims = chain.dims();
        let mut start = Iterate::default();
        chain.initial_point(&mut start);
        let lambda: Vec<f64> = (0..dims.m).map(|i| 1.0 + 0.01 * i as f64).collect();
        let mut out = EvalOutput::new(&dims);
        let full = EvalRequest {
            hessian: Some(HessianRequest {
                objective_factor: 1.0,
                lambda: &lambda,
            }),
            ..EvalRequest::first_order()
        };
        group.bench_function(format!("chain_{n}_full"), |b| {
            b.iter(|| chain.eval(black_box(&start.x), &full, &mut out))
        });
        group.bench_function(format!("chain_{n}_first_order"), |b| {
            b.iter(|| chain.eval(black_box(&start.x), &EvalRequest::first_order(), &mut out))
        });
        group.bench_function(format!("chain_{n}_values"), |b| {
            b.iter(|| chain.eval(black_box(&start.x), &EvalRequest::values(), &mut out))
        });
    }
    group.bench_function("chain_800_build", |b| {
        b.iter(|| hanging_chain(black_box(800)))
    });
    group.finish();
}

criterion_group!(benches, bench_chain);
criterion_main!(benches);
