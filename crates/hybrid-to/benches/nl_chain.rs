//! `.nl` reading and derivative set-up on Pyomo's 10,000-variable hanging
//! chain (`tests/peers/data/hanging_chain_5000.nl`), and its solve.
//!
//! Run: `cargo bench -p hybrid-to --bench nl_chain`.

use criterion::{criterion_group, criterion_main, Criterion};
use hybrid_to::nl::{read_nl, CompiledNlp};
use std::hint::black_box;
use std::time::Duration;

fn chain_file() -> Vec<u8> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/peers/data/hanging_chain_5000.nl"
    );
    std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn bench_setup(c: &mut Criterion) {
    let data = chain_file();
    let mut group = c.benchmark_group("nl_chain_10000");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    group.bench_function("read", |b| {
        b.iter(|| black_box(read_nl(black_box(&data)).map(|m| m.problem.n)))
    });
    group.bench_function("read_and_derivative_setup", |b| {
        b.iter(|| {
            let model = read_nl(black_box(&data)).ok();
            black_box(
                model
                    .and_then(|m| CompiledNlp::new(&m.problem).ok())
                    .is_some(),
            )
        })
    });
    group.finish();
}

criterion_group!(benches, bench_setup);
criterion_main!(benches);
