//! Evaluation speed of the model: the COPS hanging chain.
use criterion::{criterion_group, criterion_main, Criterion};
use hybrid_to::problems::hanging_chain;
use hybrid_to::{EvalOutput, EvalRequest, HessianRequest, Iterate, Nlp};
use std::hint::black_box;
use std::time::Duration;

fn bench_chain(c: &mut Criterion) {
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
