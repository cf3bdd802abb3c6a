//! Interior-point solver on the whole visible Hock-Schittkowski set: the
//! time of one pass over all problems (models compiled beforehand).
//! `cargo bench -p hybrid-to --bench ipm_hs`

use criterion::{criterion_group, criterion_main, Criterion};
use hybrid_to::problems::hock_schittkowski::parse_document;
use hybrid_to::{IpmSettings, IpmSolver};
use std::path::PathBuf;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference/hock-schittkowski.md");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("note: {} not found, skipping", path.display());
        return;
    };
    let problems = parse_document(&text).expect("reference parses");
    let mut nlps: Vec<_> = problems
        .iter()
        .map(|p| p.nlp().expect("compiles"))
        .collect();
    let mut solver = IpmSolver::new(IpmSettings::default()).expect("settings");
    let (mut iters, mut solved) = (0, 0);
    for nlp in nlps.iter_mut() {
        let s = solver.solve(nlp);
        iters += s.iterations;
        solved += usize::from(s.status.is_solved());
    }
    println!(
        "HS set: {} problems, {solved} solved, {iters} iterations in total",
        nlps.len()
    );
    let mut group = c.benchmark_group("ipm_hs");
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    group.sample_size(10);
    group.bench_function("visible_set", |b| {
        b.iter(|| {
            for nlp in nlps.iter_mut() {
                std::hint::black_box(solver.solve(nlp));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
